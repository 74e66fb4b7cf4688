"""``validate STUDY --out RESULTS``: a finished study's best points re-scored on fresh random
draws, beside the base profile on the same draws, before one is exported.

Why: a study that keeps the best of many points, each scored on the same few draws, picks
partly the draws' luck (the winner's curse; worst-case objectives on few draws suffer most).
The medium wrap's robust optimum held all 18 of its study trials and then dropped 3 of 27
bench draws where the Appendix C defaults dropped 1 (testbed REPORT.md). Scores on draws the
selection never saw estimate each point's worth without that bias.

The validation draws are

* **new**: seeded from their own stream, (study seed, :data:`VALIDATION_STREAM`, object,
  draw), which no study point uses;
* **common**: the same for every candidate and for the base profile (the same object
  offsets, sizes, masses and frictions), so that their differences are the profiles' own.

Rows go to ``validation.csv`` beside the study's ``trials.csv`` (the same columns: ``point`` is
the study's point, :data:`BASE_POINT` the base profile, ``trial`` the validation draw),
appended as they finish and resumed like a study; ``validation.md`` tabulates them and
``export --validated`` exports the candidate that scored best there.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from .profile_edit import has_key, read_value
from .report import PointSummary, ReportError, Results, _fmt, _md_table, _short, load_results, ranked
from .results import VALIDATION_CSV, ResultsWriter, by_point, read_rows
from .runner import Progress, _Run, check_base_profile, make_executor
from .spec import Study
from .trial import trial_seed
from .warm_start import copy_prior_validation

#: The point number of the base profile's rows in ``validation.csv``.
BASE_POINT = -1
#: The seed stream of the validation draws: the second entry of the seed sequence, where a
#: study trial has its point (a study would need 1.4e9 points to reach it). ASCII "VALI".
VALIDATION_STREAM = 0x56414C49
VALIDATION_MD = "validation.md"


def validation_seed(study_seed: int, obj: str, draw: int) -> int:
    """The seed of validation draw ``draw`` of object ``obj``: the same for every point."""
    return trial_seed(study_seed, VALIDATION_STREAM, obj, draw)


def candidates(res: Results, top: int) -> List[PointSummary]:
    """The study's ``top`` best complete points, best first (``report``'s order)."""
    ranking = ranked(res.points())
    if not ranking:
        raise ReportError(f"{res.csv}: no point has all its {res.per_point} trials yet")
    return ranking[:top]


def validate_study(
    study: Study,
    out: Path,
    *,
    top: int = 3,
    draws: int = 3,
    workers: Optional[int] = None,
    address: Optional[str] = None,
    progress: bool = True,
    stream=None,
) -> Path:
    """Re-scores the ``top`` best points of the study whose results are in ``out`` and the
    base profile on ``draws`` fresh draws per object (serially or on Ray as ``run`` does);
    writes ``validation.csv`` and ``validation.md`` there and returns the latter."""
    out = Path(out)
    if not (out / "trials.csv").is_file():
        raise ReportError(f"{out / 'trials.csv'}: no results file (run the study first)")
    check_base_profile(study, out)
    res = load_results(out)
    chosen = candidates(res, top)
    base_text = study.profile.read_text()
    # the base profile's own values (a key it leaves at its default has no column value)
    base_params = {k: read_value(base_text, k) for k in study.keys if has_key(base_text, k)}
    csv = out / VALIDATION_CSV
    _, rows = read_rows(csv)
    done = {(int(r["point"]), str(r["object"]), int(r["trial"])): r for r in rows}
    writer = ResultsWriter(csv, study.keys)

    def seed_of(obj: str, k: int) -> int:
        return validation_seed(study.seed, obj, k)

    # a warm-started study's candidates from its source, validated there on the same draws
    copy_prior_validation(study, out, writer, done, {BASE_POINT} | {p.point for p in chosen}, draws, seed_of)
    executor = make_executor(workers, address)
    n_objects = len(res.objects)
    total = (len(chosen) + 1) * n_objects * draws
    prog = Progress(f"{study.name} (validation)", total, min(len(done), total), stream=stream, enabled=progress)
    run = _Run(study, out, executor, prog, writer, done, None, None)
    run.trials = draws

    specs = run.specs(BASE_POINT, base_params, seed_of)
    for p in chosen:
        specs += run.specs(p.point, p.params, seed_of)
    run.run_to_end(lambda: run.run_specs(specs, run.point_complete))
    if run.stopped:
        print(f"study {study.name}: validation {run.stopped}", file=stream or sys.stderr)
    return write_validation_report(out)


@dataclass
class Validation:
    """A results folder's validation: the study's points and their scores on the draws."""

    study: Results
    draws: Results
    base: Optional[PointSummary]
    points: List[PointSummary]

    def best(self) -> PointSummary:
        ranking = ranked(self.points)
        if not ranking:
            raise ReportError(f"{self.draws.csv}: no validated point has all its {self.draws.per_point} trials yet")
        return ranking[0]


def load_validation(path, aggregate: Optional[str] = None) -> Validation:
    """``validation.csv`` of a results folder, with the study's own results."""
    path = Path(path)
    folder = path.parent if path.suffix == ".csv" else path
    csv = folder / VALIDATION_CSV
    if not csv.is_file():
        raise ReportError(f"{csv}: no validation (run `python -m vmgrasp.study validate` first)")
    study = load_results(folder, aggregate)
    draws = load_results(csv, aggregate)
    n_draws = max(int(r["trial"]) for r in draws.rows) + 1
    draws.per_point = len(draws.objects) * n_draws
    summaries = {p.point: p for p in draws.points()}
    base = summaries.pop(BASE_POINT, None)
    return Validation(study=study, draws=draws, base=base, points=[summaries[p] for p in sorted(summaries)])


def _scores_by_object(rows: Sequence[Dict[str, Any]], objects: Sequence[str]) -> List[str]:
    out = []
    for o in objects:
        sc = [0 if (r.get("error") or r.get("score") is None) else int(r["score"]) for r in rows if r["object"] == o]
        out.append(" ".join(str(s) for s in sc) or "–")
    return out


def write_validation_report(path) -> Path:
    """``validation.md``: each validated point's objective in the study and on the validation
    draws, the base profile's on the same draws, and every draw's score per object."""
    v = load_validation(path)
    study_objective = {p.point: p.objective for p in v.study.points()}
    n_draws = v.draws.per_point // max(1, len(v.draws.objects))
    lines = [
        f"# Validation of study {v.study.name}\n",
        f"The study's best points and the base profile, re-scored on {n_draws} fresh random draw{'s' if n_draws != 1 else ''} per object "
        f"(their own seed stream, the same draws for each), objective: {v.draws.aggregate} score"
        + (f" − {v.draws.slip_weight:g}/mm slip" if v.draws.slip_weight else "")
        + (f" − {v.draws.grip_weight:g}/N held grip" if v.draws.grip_weight else "")
        + f". Results: `{VALIDATION_CSV}`.\n",
    ]
    entries = ([("base profile", v.base, None)] if v.base else []) + [(str(p.point), p, study_objective.get(p.point)) for p in v.points]
    lines.append(_md_table(
        ["point"] + [f"`{_short(k)}`" for k in v.draws.keys] + ["study objective", "validation objective", "mean", "worst", "trials"],
        [[name] + [p.params[k] for k in v.draws.keys] + [so, p.objective, p.mean_score, p.worst_score, f"{p.trials}/{v.draws.per_point}"]
         for name, p, so in entries],
    ))
    if v.points and any(p.complete for p in v.points):
        best = v.best()
        lines.append(f"**Best on the validation draws: point {best.point}** (objective {_fmt(best.objective)}"
                     + (f"; the base profile {_fmt(v.base.objective)}" if v.base else "") + "): "
                     "`python -m vmgrasp.study export RESULTS --validated` exports it.\n")
    lines.append("## Scores per object and draw\n")
    grouped = by_point(v.draws.rows)
    lines.append(_md_table(["object"] + [name for name, _, _ in entries],
                           list(zip(v.draws.objects, *[_scores_by_object(grouped[p.point], v.draws.objects) for _, p, _ in entries]))))
    md = v.draws.folder / VALIDATION_MD
    md.write_text("\n".join(lines) + "\n")
    return md
