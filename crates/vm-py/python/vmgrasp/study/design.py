"""The study's points: a full grid, random draws, or Optuna's suggestions (TPE or CMA-ES).

Every design is deterministic in the study seed: the grid by construction, a random point
``i`` from its own seed (study seed, i), Optuna's samplers seeded with the study seed and
told the points' values in point order, batch by batch, whatever order the trials finished
in. So a study gives the same points serially and on Ray, and a rerun asks the same points
again (the finished ones are then read from the results, not run).
"""

from __future__ import annotations

import itertools
import math
from typing import Any, Dict, Iterator, List, Optional, Sequence

import numpy as np

from .spec import Parameter, Study

#: Mixed into the random design's seeds (so that they differ from the trials' seeds).
_RANDOM_STREAM = 0x52414E44
#: Mixed into a warm-started optimiser's seed: the source study has the same seed (its trials
#: must be this study's), and a sampler seeded alike would ask the source's own first points
#: again while it still samples at random (TPE's first 10 trials).
_WARM_START_STREAM = 0x5741524D


def grid_points(params: Sequence[Parameter]) -> List[Dict[str, Any]]:
    """Every combination, the first parameter varying slowest."""
    keys = [p.key for p in params]
    return [dict(zip(keys, combo)) for combo in itertools.product(*(p.grid_values() for p in params))]


def random_point(params: Sequence[Parameter], seed: int, index: int) -> Dict[str, Any]:
    """Point ``index`` of the random design: values lists uniformly, ranges uniform (in log
    if ``log``), integers rounded."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, _RANDOM_STREAM, index]))
    out: Dict[str, Any] = {}
    for p in params:
        if p.values is not None:
            out[p.key] = p.values[int(rng.integers(len(p.values)))]
            continue
        assert p.low is not None and p.high is not None
        if p.log:
            v = math.exp(rng.uniform(math.log(p.low), math.log(p.high)))
        else:
            v = float(rng.uniform(p.low, p.high))
        out[p.key] = int(round(v)) if p.integer else float(f"{v:.12g}")
    return out


class Optimiser:
    """Optuna ask/tell in memory: ``ask()`` the next point, ``tell(point, value)`` (maximised)."""

    def __init__(self, study: Study, warm_points: int = 0):
        """``warm_points``: how many points :meth:`add` will tell before the first ask (they
        change the sampler's seed: :data:`_WARM_START_STREAM`)."""
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        seed = study.seed
        if warm_points:
            seed = int(np.random.SeedSequence([study.seed, _WARM_START_STREAM, warm_points]).generate_state(1)[0])
        if study.sampler == "cmaes":
            sampler = optuna.samplers.CmaEsSampler(seed=seed)
        else:
            sampler = optuna.samplers.TPESampler(seed=seed)
        self._optuna = optuna
        self.study = optuna.create_study(direction="maximize", sampler=sampler)
        self.distributions = {}
        for p in study.parameters:
            if p.values is not None:
                self.distributions[p.key] = optuna.distributions.CategoricalDistribution(list(p.values))
            elif p.integer:
                self.distributions[p.key] = optuna.distributions.IntDistribution(int(math.ceil(p.low)), int(math.floor(p.high)), log=p.log)
            else:
                self.distributions[p.key] = optuna.distributions.FloatDistribution(p.low, p.high, log=p.log)
        self._pending: Dict[int, Any] = {}

    def ask(self) -> Dict[str, Any]:
        t = self.study.ask(self.distributions)
        self._pending[t.number] = t
        return {k: (float(f"{v:.12g}") if isinstance(v, float) else v) for k, v in t.params.items()}

    def add(self, params: Dict[str, Any], value: Optional[float]) -> None:
        """A point evaluated before this optimiser asked any (a warm start, :mod:`.warm_start`):
        told as finished with ``value`` (None or not finite: failed). Add every such point
        before the first :meth:`ask`, so that point i stays Optuna's trial i."""
        assert not self._pending, "add the warm start's points before asking"
        trial = self._optuna.trial
        if value is None or not math.isfinite(value):
            t = trial.create_trial(params=params, distributions=self.distributions, state=trial.TrialState.FAIL)
        else:
            t = trial.create_trial(params=params, distributions=self.distributions, value=value)
        self.study.add_trial(t)

    def tell(self, point: int, value: Optional[float]) -> None:
        """``value`` None: the point failed as a whole (no trial ran)."""
        t = self._pending.pop(point)
        if value is None or not math.isfinite(value):
            self.study.tell(t, state=self._optuna.trial.TrialState.FAIL)
        else:
            self.study.tell(t, value)


def points_of(study: Study) -> Optional[List[Dict[str, Any]]]:
    """All points of a grid or random design (None for optimise: asked as it goes)."""
    if study.design == "grid":
        return grid_points(study.parameters)
    if study.design == "random":
        assert study.budget_points is not None
        return [random_point(study.parameters, study.seed, i) for i in range(study.budget_points)]
    return None


def batches(n_points: int, batch: int) -> Iterator[range]:
    for start in range(0, n_points, batch):
        yield range(start, min(n_points, start + batch))
