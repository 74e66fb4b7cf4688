"""Shaking-test benchmark: the thesis' objects through the protocol, thesis-style tables.

    python -m vmgrasp.testbed.bench --strategy posture-servo --grasp medium-wrap --trials 3 --randomise

Per trial, with ``--randomise`` (or the individual options), the real object differs from the
told one: position offset uniform in ±``--position-noise`` per axis (hand frame), real size
× U(1 ± ``--size-noise``) (the controller keeps the told size), mass × U(``--mass-range``),
friction × U(``--friction-range``). Prints one row per object (score mean and range, where it
dropped, slip) next to the thesis' real-hand scores for the strategy, and writes
``trials.csv`` and ``summary.md`` to ``--out``.

Strategies: ``posture-servo`` (the stand-in, no bindings needed), ``hand-centric`` and
``object-centric`` (vmgrasp's compiled controllers from ``configs/<strategy>_<grasp>.toml``,
imported only then).

Daemon in the loop: ``--daemon [PATH]`` runs the same profile's controller in the real
``hand-daemon run --hand ros2`` (PATH, default: ``$VMGRASP_HAND_DAEMON``, else the repository's
build), one daemon per trial, over DDS on loopback in ``--domain-id``, lock-step with the
simulation (:mod:`.daemon`).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import sys
import time
import zlib
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from .controllers import PostureServoController, vmgrasp_controller
from .model import ACTUATIONS, GRIP_GROUPS, SERVOS, ModelOptions, project_root
from .servo import BACK_EMF_SCOPES
from .objects import GRASPS, TestObject, load_objects, select
from .protocol import ProtocolConfig, TrialResult, run_trial

STRATEGIES = ("posture-servo", "hand-centric", "object-centric")
RANDOMISE_DEFAULTS = {"position_noise": 0.01, "size_noise": 0.10, "mass_range": (0.8, 1.25), "friction_range": (0.8, 1.2)}


def profile_path(strategy: str, grasp: str, profiles_dir=None) -> Path:
    """The grasp profile ``<profiles_dir>/<strategy>_<grasp>.toml`` (default ``<repo>/configs``,
    e.g. ``configs/tuned`` for the tuned object-centric variants). Raises FileNotFoundError
    naming the file when there is none."""
    d = Path(profiles_dir) if profiles_dir else project_root() / "configs"
    path = d / f"{strategy}_{grasp}.toml"
    if not path.is_file():
        raise FileNotFoundError(f"no {strategy} {grasp} profile: {path} does not exist")
    return path


def profile_for(path: Path, actuation: str = "position"):
    """The profile at ``path`` as a ``vmgrasp.Profile``, driving the hand by ``actuation``: in
    effort mode a profile that says ``[actuation] mode = "position"`` (or nothing: the default)
    gets ``mode = "effort"`` with its other ``[actuation]`` keys as they are (their defaults
    where absent); a position-mode run takes the file as it is."""
    import vmgrasp

    from ..study.profile_edit import has_key, read_value, set_values

    text = Path(path).read_text()
    if actuation == "effort" and not (has_key(text, "actuation.mode") and read_value(text, "actuation.mode") == "effort"):
        text = set_values(text, {"actuation.mode": "effort"})
    return vmgrasp.Profile.parse(text, str(path))


def make_controller(strategy: str, obj: TestObject, profiles_dir=None, actuation: str = "position"):
    if strategy == "posture-servo":
        if actuation != "position":
            raise ValueError("the posture servo commands positions; --actuation effort needs a compiled strategy")
        return PostureServoController.for_grasp(obj.grasp)
    path = profile_path(strategy, obj.grasp, profiles_dir)
    if actuation == "position":
        return vmgrasp_controller(str(path), obj.object_spec())
    return vmgrasp_controller(profile_for(path, actuation), obj.object_spec())


@dataclasses.dataclass
class TrialSetup:
    trial: int
    position_offset: tuple
    size_factor: float
    mass: float
    friction: float


def trial_rng(seed: int, obj: TestObject, trial: int) -> np.random.Generator:
    """The generator of one trial's randomisation: one stream per (seed, object name, trial),
    so a run over a subset of the objects or fewer trials draws the same setups as the full
    run (the study tool seeds its trials the same way, ``study.trial.trial_seed``). Until
    2026-12-24 one generator drew every trial in object order."""
    return np.random.default_rng(np.random.SeedSequence([seed, zlib.crc32(obj.name.encode()), trial]))


def trial_setups(objects: Sequence[TestObject], trials: int, seed: int, args) -> List[Tuple[TestObject, TrialSetup]]:
    """Every (object, setup) of a run, in run order (:func:`trial_rng`, :func:`draw_setup`)."""
    return [(obj, draw_setup(trial_rng(seed, obj, k), obj, k, args)) for obj in objects for k in range(trials)]


def draw_setup(rng: np.random.Generator, obj: TestObject, trial: int, args) -> TrialSetup:
    pn, sn = args.position_noise, args.size_noise
    off = tuple(float(v) for v in rng.uniform(-pn, pn, 3)) if pn > 0 else (0.0, 0.0, 0.0)
    sf = float(rng.uniform(1 - sn, 1 + sn)) if sn > 0 else 1.0
    mf = float(rng.uniform(*args.mass_range)) if args.mass_range != (1.0, 1.0) else 1.0
    ff = float(rng.uniform(*args.friction_range)) if args.friction_range != (1.0, 1.0) else 1.0
    return TrialSetup(trial, off, sf, obj.mass * mf, obj.friction * ff)


def _range(text: str) -> tuple:
    lo, hi = (float(v) for v in text.split(","))
    if not 0 < lo <= hi:
        raise argparse.ArgumentTypeError(f"need 0 < lo <= hi, not {text!r}")
    return (lo, hi)


def _solimp(text: str) -> tuple:
    """MuJoCo solimp ``d0,dmax,width``: 0 < d0, dmax < 1, width > 0 (m)."""
    try:
        d0, dmax, width = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"need three numbers d0,dmax,width, not {text!r}") from None
    if not (0 < d0 < 1 and 0 < dmax < 1 and width > 0):
        raise argparse.ArgumentTypeError(f"need 0 < d0, dmax < 1 and width > 0, not {text!r}")
    return (d0, dmax, width)


def parse_args(argv: Optional[Sequence[str]] = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m vmgrasp.testbed.bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--strategy", choices=STRATEGIES, default="posture-servo")
    p.add_argument("--grasp", choices=GRASPS + ("all",), default="all")
    p.add_argument("--objects", default="", help="comma-separated object names (default: all of the grasp)")
    p.add_argument("--objects-file", default=None, help="objects TOML (default: the packaged objects.toml)")
    p.add_argument("--trials", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--randomise", action="store_true", help="position ±1 cm, size ±10 %%, mass ×0.8–1.25, friction ×0.8–1.2")
    p.add_argument("--position-noise", type=float, default=None, help="m, uniform ± per axis")
    p.add_argument("--size-noise", type=float, default=None, help="relative, real vs told size")
    p.add_argument("--mass-range", type=_range, default=None, help="factor range lo,hi")
    p.add_argument("--friction-range", type=_range, default=None, help="factor range lo,hi")
    p.add_argument("--quick", action="store_true", help="short protocol timings (ProtocolConfig.quick)")
    p.add_argument("--orientation", default=None, help="hand orientation preset (thumb-up, palm-down, palm-up)")
    p.add_argument("--out", default=None, help="output folder (default: <repo>/target/testbed/<strategy>)")
    p.add_argument("--snapshots", action="store_true", help="PNG per phase (needs MUJOCO_GL=osmesa headless)")
    p.add_argument("--profiles", default=None, metavar="DIR", help="folder of the <strategy>_<grasp>.toml profiles (default: <repo>/configs; e.g. configs/tuned)")
    p.add_argument("--servo", choices=SERVOS, default="shadow", help="hand servo model: shadow = the driver's position PID at 1 kHz (default), legacy = testbed.md's MuJoCo position actuators")
    p.add_argument("--kp-scale", type=float, default=1.0, help="factor on the hand actuators' position gains (ModelOptions.actuator_kp_scale)")
    p.add_argument("--solimp", type=_solimp, default=ModelOptions.solimp, metavar="D0,DMAX,WIDTH", help="contact impedance, MuJoCo solimp d0, dmax, width (m) (ModelOptions.solimp; default 0.5,0.999,0.0001; testbed.md's 0.5,0.99,0.0001 before issue 13)")
    p.add_argument("--back-emf", choices=BACK_EMF_SCOPES, default="wrist", help="the motors' back-EMF as joint damping (full-PWM torque / velocity limit) on the wrist actuators (default), on all, or off (ModelOptions.back_emf; shadow servo only)")
    p.add_argument("--pad-patch-radius", type=float, default=0.0, metavar="M", help="soft fingertip pads: contact patch radius (m) of the distal phalanges, torsional friction (3π/16)·μ·a with condim 4 (ModelOptions.pad_patch_radius; default 0 = point contacts)")
    p.add_argument("--actuation", choices=ACTUATIONS, default="position", help="position: the controllers' commands are position demands for the servo (default, the thesis); effort: joint torques from the robot–virtual coupling (profile [actuation], set to mode = effort) on motor actuators with Shadow's effort-controller limits (ModelOptions.actuation; issue 16)")
    p.add_argument("--tell-start-shift", action="store_true", help="tell the controller the start shift that clears the hand (ProtocolConfig.tell_start_shift)")
    p.add_argument("--daemon", nargs="?", const="", default=None, metavar="PATH", help="drive the hand with hand-daemon run --hand ros2 over DDS (PATH: the binary; default: find it)")
    p.add_argument("--domain-id", type=int, default=77, help="DDS domain of --daemon (0..232, default 77)")
    p.add_argument("--command-style", choices=("shadow", "forward", "trajectory", "shadow_effort", "forward_effort"), default=None, help="the daemon's command style with --daemon (default: shadow, or shadow_effort with --actuation effort)")
    p.add_argument("--quiet", action="store_true")
    a = p.parse_args(argv)
    if a.actuation == "effort" and a.strategy == "posture-servo":
        p.error("--actuation effort needs a compiled strategy (hand-centric or object-centric)")
    if a.command_style is not None and a.daemon is not None:
        from .daemon import style_actuation

        if style_actuation(a.command_style) != a.actuation:
            p.error(f"--command-style {a.command_style} sends {style_actuation(a.command_style)} commands, --actuation is {a.actuation}")
    if a.daemon is not None:
        if a.strategy == "posture-servo":
            p.error("--daemon needs a compiled strategy (hand-centric or object-centric)")
        if a.tell_start_shift:
            p.error("--tell-start-shift cannot reach the daemon's controller")
        if a.daemon == "":
            from .placement import find_daemon

            found = find_daemon()
            if found is None:
                p.error("--daemon: no hand-daemon binary found (cargo build -p hand-daemon, or pass its path)")
            a.daemon = str(found)
    for key, dflt in RANDOMISE_DEFAULTS.items():
        if getattr(a, key) is None:
            setattr(a, key, dflt if a.randomise else ((1.0, 1.0) if isinstance(dflt, tuple) else 0.0))
    if a.trials < 1:
        p.error("--trials must be >= 1")
    return a


def summary_rows(strategy: str, objects: List[TestObject], results: Dict[str, List[TrialResult]]) -> List[Dict[str, str]]:
    thesis_key = strategy if strategy in ("hand-centric", "object-centric") else None
    rows = []
    for o in objects:
        rs = results.get(o.name, [])
        if not rs:
            continue
        scores = [r.score for r in rs]
        drops: Dict[str, int] = {}
        for r in rs:
            if r.dropped_in:
                drops[r.dropped_in] = drops.get(r.dropped_in, 0) + 1
        th = o.thesis.get(thesis_key, {}) if thesis_key else {}
        th_hc, th_oc = o.thesis.get("hand-centric", {}), o.thesis.get("object-centric", {})
        rows.append(
            {
                "Object": o.label,
                "Grasp": o.grasp,
                "Sim score": f"{np.mean(scores):.1f}" + (f" ({min(scores)}–{max(scores)})" if len(scores) > 1 else ""),
                "Dropped in": ", ".join(f"{k}×{v}" for k, v in sorted(drops.items())) or "–",
                "Max slip (mm)": f"{max(max(r.slip_mm.values(), default=0.0) for r in rs):.1f}",
                "Max pen. (mm)": f"{max(r.max_penetration_mm for r in rs):.2f}",
                "Grip closed (N)": _grip_text([r.grip_closed_N for r in rs]),
                "Grip held (N)": _grip_text([r.grip_held_N for r in rs]),
                "Thesis shaking": str(th.get("shaking", "–")) if thesis_key else f"HC {th_hc.get('shaking', '–')} / OC {th_oc.get('shaking', '–')}",
                "Thesis manual": str(th.get("manual", "–")) if thesis_key else f"HC {th_hc.get('manual', '–')} / OC {th_oc.get('manual', '–')}",
            }
        )
    return rows


def _grip_text(grips: List[Dict[str, float]]) -> str:
    """Mean total normal force and the per-finger means (ff/mf/rf/lf/th/palm) over the trials
    that have one."""
    grips = [g for g in grips if g]
    if not grips:
        return "–"
    per = [float(np.mean([g[k] for g in grips])) for k in GRIP_GROUPS]
    return f"{sum(per):.1f} (" + "/".join(f"{v:.1f}" for v in per) + ")"


def markdown_table(rows: List[Dict[str, str]]) -> str:
    if not rows:
        return "(no results)\n"
    keys = list(rows[0])
    out = ["| " + " | ".join(keys) + " |", "|" + "|".join("---" for _ in keys) + "|"]
    out += ["| " + " | ".join(r[k] for k in keys) + " |" for r in rows]
    return "\n".join(out) + "\n"


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = parse_args(argv)
    objects = load_objects(args.objects_file)
    names = [n for n in args.objects.split(",") if n]
    objects = select(objects, grasp=None if args.grasp == "all" else args.grasp, names=names or None)
    if args.strategy != "posture-servo":
        # Every profile the run needs exists, before anything runs.
        try:
            for grasp in sorted({o.grasp for o in objects}):
                profile_path(args.strategy, grasp, args.profiles)
        except FileNotFoundError as e:
            print(f"bench: --profiles: {e}", file=sys.stderr)
            return 2
    out = Path(args.out) if args.out else project_root() / "target" / "testbed" / args.strategy
    out.mkdir(parents=True, exist_ok=True)
    cfg = ProtocolConfig.quick() if args.quick else ProtocolConfig()
    if args.orientation:
        cfg.orientation = args.orientation
    cfg.tell_start_shift = args.tell_start_shift
    results: Dict[str, List[TrialResult]] = {}
    csv_rows = []
    t0 = time.perf_counter()
    for obj, setup in trial_setups(objects, args.trials, args.seed, args):
        k = setup.trial
        real = obj.with_physical(size_factor=setup.size_factor, mass=setup.mass, friction=setup.friction)
        trial_cfg = dataclasses.replace(cfg, position_offset=setup.position_offset)
        snaps = None
        if args.snapshots:
            from .snapshot import Snapshots

            snaps = Snapshots(out / "snapshots", f"{obj.name}_t{k}", cameras=("side", "front"))
        options = ModelOptions(servo=args.servo, actuator_kp_scale=args.kp_scale, pad_patch_radius=args.pad_patch_radius, back_emf=args.back_emf, solimp=args.solimp, actuation=args.actuation)
        if args.daemon is not None:
            from .daemon import run_daemon_trial

            profile = profile_path(args.strategy, obj.grasp, args.profiles)
            r, _, summary = run_daemon_trial(
                args.daemon, profile, real, trial_cfg, options, object_spec=obj.object_spec(),
                domain_id=args.domain_id, style=args.command_style, on_phase=snaps,
            )
            if not args.quiet:
                print(f"  daemon: {summary['ticks']} ticks, {summary['states_received']} states, phase {summary['phase']}", flush=True)
        else:
            try:
                controller = make_controller(args.strategy, obj, args.profiles, args.actuation)
            except ImportError as e:
                print(f"bench: strategy {args.strategy} needs the compiled bindings (vmgrasp._core): {e}", file=sys.stderr)
                return 2
            # the protocol ticks at the profile's [timing] tick_s (8 ms but in a faster effort profile)
            trial_cfg = dataclasses.replace(trial_cfg, tick_s=float(getattr(controller, "tick_s", trial_cfg.tick_s)))
            r = run_trial(controller, real, trial_cfg, options, on_phase=snaps)
        if snaps:
            snaps.close()
        results.setdefault(obj.name, []).append(r)
        row = {"strategy": args.strategy, "trial": k, "seed": args.seed}
        row.update(r.row())
        row.update(
            {
                "position_offset_mm": "/".join(f"{1000 * v:.1f}" for v in setup.position_offset),
                "size_factor": round(setup.size_factor, 4),
                "mass_kg": round(setup.mass, 4),
                "friction": round(setup.friction, 3),
            }
        )
        csv_rows.append(row)
        if not args.quiet:
            print(f"  {obj.name:24s} trial {k}: score {r.score} ({r.meaning}), slip {row['max_slip_mm']} mm, {r.wall_time_s:.1f} s", flush=True)
    rows = summary_rows(args.strategy, objects, results)
    table = markdown_table(rows)
    header = (
        f"# Shaking test, strategy {args.strategy}\n\n"
        f"{args.trials} trial(s) per object, seed {args.seed}; position noise ±{1000 * args.position_noise:.0f} mm, "
        f"size noise ±{100 * args.size_noise:.0f} %, mass ×{args.mass_range[0]}–{args.mass_range[1]}, "
        f"friction ×{args.friction_range[0]}–{args.friction_range[1]}; actuation {args.actuation}, hand servo {args.servo if args.actuation == 'position' else 'n/a (effort)'}, kp ×{args.kp_scale:g}, back-EMF {args.back_emf if args.servo == 'shadow' else 'n/a'}, pad patch radius {1000 * args.pad_patch_radius:g} mm, contact solimp {','.join(f'{v:g}' for v in args.solimp)}; {'quick' if args.quick else 'thesis'} timings. "
        f"Score (Table 4.1): 0 grasp failed, 1 fell while lifting, 2/3/4 fell in shaking stage 1/2/3, 5 held.\n\n"
    )
    (out / "summary.md").write_text(header + table)
    with open(out / "trials.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(csv_rows[0]))
        w.writeheader()
        w.writerows(csv_rows)
    print()
    print(table)
    print(f"wrote {out / 'trials.csv'} and {out / 'summary.md'} ({time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
