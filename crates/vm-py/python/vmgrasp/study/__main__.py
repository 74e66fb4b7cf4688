"""``python -m vmgrasp.study run|validate|report|export``: see :mod:`vmgrasp.study`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Optional, Sequence

from .report import ReportError, export_best, write_report
from .results import ResultsError
from .runner import default_out, run_study
from .spec import StudyError, load_study
from .validate import validate_study


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"need an integer >= 1, not {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"need an integer >= 1, not {v}")
    return v


def parse_args(argv: Optional[Sequence[str]] = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m vmgrasp.study", description="Parameter studies of grasp profiles on the MuJoCo testbed, in parallel on Ray.")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run or resume a study file")
    r.add_argument("study", help="study TOML")
    r.add_argument("--out", default=None, help="results folder (default: <repo>/target/studies/<name>)")
    r.add_argument("--workers", type=_positive_int, default=None, help="trials in parallel (default: this machine's cores; 1: serial, no Ray)")
    r.add_argument("--address", default=None, help="an existing Ray cluster (default: $RAY_ADDRESS, else a local Ray)")
    r.add_argument("--max-trials", type=_positive_int, default=None, help="start at most this many trials, then stop (a rerun goes on)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--report", action="store_true", help="write the report when done")
    va = sub.add_parser("validate", help="re-score a finished study's best points and its base profile on fresh random draws")
    va.add_argument("study", help="study TOML (the one that ran)")
    va.add_argument("--out", default=None, help="its results folder (default: <repo>/target/studies/<name>); validation.csv and validation.md go there")
    va.add_argument("--top", type=_positive_int, default=3, help="how many of the study's best points (default: 3)")
    va.add_argument("--draws", type=_positive_int, default=3, help="fresh draws per object, the same for every point and the base profile (default: 3)")
    va.add_argument("--workers", type=_positive_int, default=None, help="trials in parallel, as for run")
    va.add_argument("--address", default=None, help="an existing Ray cluster, as for run")
    va.add_argument("--quiet", action="store_true", help="no progress bar")
    rep = sub.add_parser("report", help="markdown and PNG plots of a results folder")
    rep.add_argument("results", help="results folder (or its trials.csv)")
    rep.add_argument("--out", default=None, help="folder for report.md and the PNGs (default: the results folder)")
    rep.add_argument("--objective", choices=("mean", "worst"), default=None, help="instead of the study's")
    rep.add_argument("--axes", nargs=2, metavar=("X", "Y"), default=None, help="the heatmap's two varied keys (default: the first two)")
    ex = sub.add_parser("export", help="the best point as a profile TOML")
    ex.add_argument("results", help="results folder (or its trials.csv)")
    ex.add_argument("--out", default=None, help="profile to write (default: <results>/best_profile.toml)")
    ex.add_argument("--objective", choices=("mean", "worst"), default=None, help="instead of the study's")
    ex.add_argument("--point", type=int, default=None, help="this point instead of the best")
    ex.add_argument("--validated", action="store_true", help="the best on the validation draws (run validate first) instead of the best in the study")
    return p.parse_args(argv)


def main(argv: Optional[Sequence[str]] = None) -> int:
    a = parse_args(argv)
    try:
        if a.command == "run":
            study = load_study(a.study)
            out = run_study(study, Path(a.out) if a.out else None, workers=a.workers, address=a.address,
                            progress=not a.quiet, max_trials=a.max_trials)
            print(f"results: {out / 'trials.csv'}")
            if a.report:
                print(f"report: {write_report(out)}")
        elif a.command == "validate":
            study = load_study(a.study)
            md = validate_study(study, Path(a.out) if a.out else default_out(study), top=a.top, draws=a.draws,
                                workers=a.workers, address=a.address, progress=not a.quiet)
            print(f"validation: {md}")
        elif a.command == "report":
            print(f"report: {write_report(a.results, Path(a.out) if a.out else None, a.objective, tuple(a.axes) if a.axes else None)}")
        else:
            print(f"profile: {export_best(a.results, Path(a.out) if a.out else None, a.objective, a.point, validated=a.validated)}")
    except (StudyError, ResultsError, ReportError) as e:
        print(f"study: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
