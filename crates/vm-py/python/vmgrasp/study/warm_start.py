"""Warm start: another study's evaluated points as an optimise study's first ones.

A study with ``[design] warm_start = "results/X"`` begins with the points of the study whose
results are in that folder: their rows are copied into its own ``trials.csv`` (its name in the
``study`` column), not rerun, and its sampler is told their values under its own objective
before it asks a point. So a ``mean`` study can start from a ``worst`` study's points and spend
its budget on new ones (the ``robust-mean_*`` studies in ``studies/``).

The two studies must run the same trials: the same base profile text, ``[[vary]]`` tables,
``[objects]``, ``[uncertainty]``, ``[protocol]``, ``[testbed]``, ``study.trials`` and
``study.seed``. Then trial (point, object, k) has the same seed in both
(:func:`.trial.trial_seed`), and a copied row is exactly what this study would compute for that
point's values: the warm start saves the runs and changes no number. Every copied row's seed
is checked against this study's.

Only the other study's leading complete points (0 … n−1, every object × trial present) are
taken, so that the point numbers stay contiguous; ``warm_start.toml`` beside ``trials.csv``
records the source and n (the report says so). ``validate`` likewise copies the source's
validation rows (:data:`.results.VALIDATION_CSV`) of the candidates it took from the source and
of the base profile: the validation draws' seeds depend on (seed, object, draw) only.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Callable, Collection, Dict, Iterable, List, MutableMapping, Optional, Tuple

from .results import VALIDATION_CSV, ResultsError, ResultsWriter, by_point, read_rows
from .spec import Study, StudyError, resolve_objects, tomllib
from .trial import trial_seed

#: The record of a warm start, beside ``trials.csv``.
WARM_START_TOML = "warm_start.toml"
#: Study-file tables that must be the same in both studies (decoded TOML, comments aside).
SAME_TABLES = ("vary", "objects", "uncertainty", "protocol", "testbed")
#: ``[study]`` keys that must be the same, with their defaults (:func:`.spec.parse_study`).
SAME_STUDY_KEYS = {"seed": 0, "trials": 1}


def _error(study: Study, msg: str) -> StudyError:
    return StudyError(f"{study.path}: design.warm_start: {msg}")


def check_same_trials(study: Study, source: Path) -> None:
    """Raises :class:`StudyError` naming the first table or key in which the study that ran
    into ``source`` differs from ``study`` (so its trials would not be this study's)."""
    study_toml, base = source / "study.toml", source / "base_profile.toml"
    for f in (study_toml, base):
        if not f.is_file():
            raise _error(study, f"{source} has no {f.name} (a results folder written by `run`)")
    with open(study_toml, "rb") as f:
        theirs = tomllib.load(f)
    with open(study.path, "rb") as f:
        ours = tomllib.load(f)
    for table in SAME_TABLES:
        a, b = theirs.get(table, {}), ours.get(table, {})
        if a != b:
            raise _error(study, f"{source}: its [{table}] is {a!r}, this study's {b!r}: its trials are not this study's")
    for key, default in SAME_STUDY_KEYS.items():
        a, b = theirs.get("study", {}).get(key, default), ours.get("study", {}).get(key, default)
        if a != b:
            raise _error(study, f"{source}: its study.{key} is {a!r}, this study's {b!r}: its trials are not this study's")
    if base.read_text() != study.profile.read_text():
        raise _error(study, f"{source}: its base profile ({base}) is not {study.profile} as it is now")


def leading_complete_points(study: Study, rows: List[Dict[str, Any]]) -> Dict[int, List[Dict[str, Any]]]:
    """Points 0 … n−1 of ``rows`` that have every object × trial of ``study``, up to the first
    that does not."""
    wanted = {(o.name, k) for o in resolve_objects(study) for k in range(study.trials)}
    points = by_point(rows)
    out: Dict[int, List[Dict[str, Any]]] = {}
    p = 0
    while p in points and {(str(r["object"]), int(r["trial"])) for r in points[p]} >= wanted:
        out[p] = [r for r in points[p] if (str(r["object"]), int(r["trial"])) in wanted]
        p += 1
    return out


def _copy_checked(
    study: Study,
    csv: Path,
    rows: Iterable[Dict[str, Any]],
    seed_of: Callable[[int, str, int], int],
    writer: ResultsWriter,
    done: MutableMapping[Tuple[int, str, int], Dict[str, Any]],
) -> int:
    """Appends ``rows`` (of ``csv``) not yet in ``done`` to ``writer`` and ``done`` as this
    study's, once every one's seed is ``seed_of(point, object, trial)``: a refused copy leaves
    the results as they were. Returns how many were copied."""
    new_rows: Dict[Tuple[int, str, int], Dict[str, Any]] = {}
    for r in rows:
        key = (int(r["point"]), str(r["object"]), int(r["trial"]))
        if r["seed"] != seed_of(*key):
            raise ResultsError(f"{csv}: point {key[0]} {key[1]} trial {key[2]} ran seed {r['seed']}, this study's is "
                               f"{seed_of(*key)} (the file does not match its study.toml)")
        if key not in done:
            new_rows[key] = dict(r, study=study.name)
    for key, row in new_rows.items():
        writer.write(row)
        done[key] = row
    return len(new_rows)


def copy_prior_points(
    study: Study, writer: ResultsWriter, done: MutableMapping[Tuple[int, str, int], Dict[str, Any]], n_points: int
) -> Dict[int, Dict[str, Any]]:
    """Copies the warm start's points (at most ``n_points``) into ``writer`` and ``done``
    (those not there yet, as this study's rows) and returns each point's values. The source
    was checked when the study file loaded (:func:`check_same_trials`)."""
    assert study.warm_start is not None
    source = study.warm_start
    csv = source / "trials.csv"
    try:
        _, rows = read_rows(csv)
    except (OSError, ValueError) as e:
        raise _error(study, f"{csv}: {e}") from None
    points = {p: prows for p, prows in leading_complete_points(study, rows).items() if p < n_points}
    _copy_checked(study, csv, (r for prows in points.values() for r in prows),
                  lambda p, obj, k: trial_seed(study.seed, p, obj, k), writer, done)
    writer.path.with_name(WARM_START_TOML).write_text(
        "# Written by `python -m vmgrasp.study run`: points 0 … points−1 are the source's (copied, not rerun).\n"
        f"source = {json.dumps(os.path.relpath(source, study.path.parent))}  # relative to the study file\n"
        f"points = {len(points)}\n"
    )
    return {p: {k: prows[0].get(k) for k in study.keys} for p, prows in points.items()}


def read_warm_start(folder: Path) -> Optional[Tuple[str, int]]:
    """(source relative to the study file, points) of a results folder that was warm-started, else None."""
    f = Path(folder) / WARM_START_TOML
    if not f.is_file():
        return None
    with open(f, "rb") as fh:
        doc = tomllib.load(fh)
    return str(doc["source"]), int(doc["points"])


def copy_prior_validation(
    study: Study,
    out: Path,
    writer: ResultsWriter,
    done: MutableMapping[Tuple[int, str, int], Dict[str, Any]],
    points: Collection[int],
    draws: int,
    seed_of: Callable[[str, int], int],
) -> int:
    """Copies into ``writer`` and ``done`` the rows of the warm start's validation of those
    ``points`` (the base profile's number included) that are the source's own (the base
    profile, points below the warm start's count), of draws below ``draws``, not there yet.
    Returns how many."""
    ws = read_warm_start(out)
    if study.warm_start is None or ws is None:
        return 0
    csv = study.warm_start / VALIDATION_CSV
    if not csv.is_file():
        return 0
    n_prior = ws[1]
    rows = [r for r in read_rows(csv)[1]
            if int(r["point"]) in points and int(r["point"]) < n_prior and int(r["trial"]) < draws]
    return _copy_checked(study, csv, rows, lambda _p, obj, k: seed_of(obj, k), writer, done)
