"""One study trial: a profile text, an object, a seed → a flat result row (the Ray task).

Everything a trial needs travels in its :class:`TrialSpec` (plain data, pickled to the Ray
worker); the worker imports the testbed and the bindings itself. A trial that raises returns
a row with ``error`` set and score 0 instead of raising: a bad point must not stop a study.
"""

from __future__ import annotations

import dataclasses
import os
import socket
import time
import traceback
import zlib
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, Dict, Optional, Tuple

import numpy as np

#: Result columns after the identity and the parameters, in file order.
RESULT_COLUMNS = (
    "score",
    "dropped_in",
    "drop_time_s",
    "max_slip_mm",
    "max_slip_deg",
    "grip_closed_total_N",
    "grip_held_total_N",
    "max_penetration_mm",
    "contacts_closed",
    "position_offset_mm",
    "size_factor",
    "mass_kg",
    "friction",
    "sim_time_s",
    "wall_time_s",
    "cpu_time_s",
    "worker",
    "error",
)
#: Columns that differ between two runs of the same trial (who ran it, for how long).
RUN_COLUMNS = ("wall_time_s", "cpu_time_s", "worker")
#: The grip force columns (N), copied from the testbed's ``TrialResult.row()``: the sum of the
#: fingers' normal forces on the object (``GRIP_GROUPS``) at the end of closing, support on
#: (``grip_closed_total_N``), and its mean over the hold phase, lifted, support off
#: (``grip_held_total_N``; empty when the object dropped before the hold).
GRIP_COLUMNS = ("grip_closed_total_N", "grip_held_total_N")


@dataclass(frozen=True)
class TrialSpec:
    study: str
    point: int
    object: str
    trial: int
    seed: int
    #: Varied profile key → value (also the row's parameter columns).
    params: Tuple[Tuple[str, Any], ...]
    #: The point's profile (the base text with the varied values set).
    profile_text: str
    profile_name: str
    objects_file: Optional[str]
    #: Bench randomisation: position_noise, size_noise, mass_range, friction_range.
    uncertainty: Tuple[Tuple[str, Any], ...]
    protocol: Tuple[Tuple[str, Any], ...]
    #: ModelOptions fields, passed through (a new testbed option is one more key here).
    testbed: Tuple[Tuple[str, Any], ...] = field(default=())

    @property
    def id(self) -> Tuple[int, str, int]:
        return (self.point, self.object, self.trial)


def trial_seed(study_seed: int, point: int, obj: str, trial: int) -> int:
    """The trial's seed from (study seed, point, object, trial): the same whatever runs it or
    in which order. The object enters by a CRC of its name (not its list index, so adding an
    object to a study keeps the others' draws)."""
    ss = np.random.SeedSequence([study_seed, point, zlib.crc32(obj.encode()), trial])
    return int(ss.generate_state(1, dtype=np.uint32)[0])


def run_trial_spec(spec: TrialSpec) -> Dict[str, Any]:
    """Runs one trial; never raises (the error goes into the row)."""
    wall0, cpu0 = time.perf_counter(), time.process_time()
    row: Dict[str, Any] = {"study": spec.study, "point": spec.point, "object": spec.object, "trial": spec.trial, "seed": spec.seed}
    row.update(dict(spec.params))
    row.update({c: "" for c in RESULT_COLUMNS})
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    try:
        import vmgrasp

        from ..testbed.bench import draw_setup
        from ..testbed.controllers import VmGraspController
        from ..testbed.model import ModelOptions
        from ..testbed.objects import load_objects, objects_by_name
        from ..testbed.protocol import run_trial
        from .spec import protocol_config

        obj = objects_by_name(load_objects(spec.objects_file))[spec.object]
        rng = np.random.default_rng(spec.seed)
        setup = draw_setup(rng, obj, spec.trial, SimpleNamespace(**dict(spec.uncertainty)))
        real = obj.with_physical(size_factor=setup.size_factor, mass=setup.mass, friction=setup.friction)
        cfg = dataclasses.replace(protocol_config(dict(spec.protocol)), position_offset=setup.position_offset)
        profile = vmgrasp.Profile.parse(spec.profile_text, spec.profile_name)
        controller = VmGraspController(profile, obj.object_spec())
        # the testbed takes what the profile commands (its [actuation] mode) unless the study
        # sets testbed.actuation itself (then a disagreement is the trial's error)
        options = ModelOptions(**{"actuation": controller.actuation, **dict(spec.testbed)})
        # the protocol ticks at the profile's [timing] tick_s
        cfg = dataclasses.replace(cfg, tick_s=controller.tick_s)
        r = run_trial(controller, real, cfg, options)
        testbed_row = r.row()
        row.update(
            {
                "score": r.score,
                "dropped_in": r.dropped_in or "",
                "drop_time_s": "" if r.drop_time_s is None else round(r.drop_time_s, 3),
                "max_slip_mm": round(max(r.slip_mm.values(), default=0.0), 3),
                "max_slip_deg": round(max(r.slip_deg.values(), default=0.0), 3),
                **{c: testbed_row[c] for c in GRIP_COLUMNS},
                "max_penetration_mm": round(r.max_penetration_mm, 3),
                "contacts_closed": r.contacts_closed,
                "position_offset_mm": "/".join(f"{1000 * v:.2f}" for v in setup.position_offset),
                "size_factor": round(setup.size_factor, 5),
                "mass_kg": round(setup.mass, 5),
                "friction": round(setup.friction, 4),
                "sim_time_s": round(r.sim_time_s, 3),
            }
        )
    except Exception as e:  # recorded, the study goes on
        tb = traceback.extract_tb(e.__traceback__)
        where = f" at {os.path.basename(tb[-1].filename)}:{tb[-1].lineno}" if tb else ""
        row["score"] = 0
        row["error"] = f"{type(e).__name__}: {e}{where}".replace("\n", " ")
    row["wall_time_s"] = round(time.perf_counter() - wall0, 3)
    # CPU time of this process: wall / CPU > 1 means the trial waited for a core
    row["cpu_time_s"] = round(time.process_time() - cpu0, 3)
    return row
