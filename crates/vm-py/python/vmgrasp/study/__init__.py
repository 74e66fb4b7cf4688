"""Parameter studies of grasp profiles on the MuJoCo testbed, in parallel on Ray (issue 17).

    python -m vmgrasp.study run studies/f-p_medium-wrap.toml [--workers N] [--address ADDR]
    python -m vmgrasp.study validate studies/f-p_medium-wrap.toml [--top 3] [--draws 3]
    python -m vmgrasp.study report target/studies/f-p_medium-wrap
    python -m vmgrasp.study export target/studies/f-p_medium-wrap --out configs/my.toml

A study file (:mod:`.spec`) names a base profile, the profile keys to vary, a design (grid,
random, Optuna TPE / CMA-ES), objects, the bench's randomisation, trials per point, a seed, an
objective (``mean`` or ``worst`` score, optional slip / grip terms) and a budget. Each trial
(:mod:`.trial`) is the testbed's ``run_trial`` with the point's profile (the base TOML text
with the values set, :mod:`.profile_edit`) on one object drawn from its seed (study seed,
point, object, trial); :mod:`.runner` runs them serially or as Ray tasks and appends each to
``trials.csv`` as it finishes (a rerun skips the finished ones); :mod:`.report` plots them and
exports the best point as a profile; :mod:`.validate` re-scores the best few points and the
base profile on fresh draws common to them (the best of many points on the same draws is
partly their luck), and ``export --validated`` picks by those scores; :mod:`.warm_start`
begins an optimise study with another study's points on the same trials (copied, not rerun).

From Python::

    from vmgrasp.study import load_study, run_study, write_report, export_best
    out = run_study(load_study("studies/f-p_medium-wrap.toml"), workers=2)
    write_report(out); export_best(out)
"""

from .report import ReportError, export_best, load_results, write_report
from .results import ResultsError, point_objective, read_rows
from .runner import run_study
from .spec import Parameter, Study, StudyError, load_study, parse_study
from .trial import TrialSpec, run_trial_spec, trial_seed
from .validate import load_validation, validate_study, validation_seed

__all__ = [
    "Parameter",
    "ReportError",
    "ResultsError",
    "Study",
    "StudyError",
    "TrialSpec",
    "export_best",
    "load_results",
    "load_study",
    "load_validation",
    "parse_study",
    "point_objective",
    "read_rows",
    "run_study",
    "run_trial_spec",
    "trial_seed",
    "validate_study",
    "validation_seed",
    "write_report",
]
