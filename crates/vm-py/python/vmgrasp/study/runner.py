"""Running a study: trials serially or as Ray tasks, appended to the results as they finish.

* ``workers == 1`` (and no address): in this process, no Ray.
* otherwise a local Ray (``ray.init(address="local")``, ``workers`` CPUs, a 200 MB object
  store, no dashboard) started and shut down here, or an existing cluster (``address``, or
  ``$RAY_ADDRESS``), which is only disconnected from.

A trial is one Ray task (``num_cpus=1``, no retries: a trial that raised is recorded, a worker
that died is recorded as that trial's error). At most ``workers`` trials are in flight (the
cluster's CPUs with ``address``), so that a budget in seconds stops near its limit.
"""

from __future__ import annotations

import logging
import math
import os
import sys
import time
from collections import deque
from pathlib import Path
from typing import Any, Callable, Deque, Dict, Iterable, List, Optional, Tuple

from .design import Optimiser, batches, points_of
from .profile_edit import set_values
from .results import ResultsError, ResultsWriter, by_point, point_objective, read_rows
from .spec import Study, resolve_objects
from .trial import TrialSpec, run_trial_spec, trial_seed
from .warm_start import copy_prior_points

#: Local Ray's object store (bytes): trials pass a few kB; Ray's default (30 % of RAM) is
#: far more than a shared machine should lock in /dev/shm.
OBJECT_STORE_BYTES = 200 * 1024 * 1024


def default_out(study: Study) -> Path:
    from ..testbed.model import project_root

    return project_root() / "target" / "studies" / study.name


# ---------------------------------------------------------------- executors


def start_local_ray(cpus: int) -> None:
    """A local Ray of ``cpus`` CPUs: 200 MB object store, no dashboard, quiet; its workers
    get ``VMGRASP_ROOT`` so that they find the repository (URDF, configs) as this process
    does, whatever their working directory."""
    import ray

    from ..testbed.model import project_root

    ray.init(
        address="local",
        num_cpus=cpus,
        object_store_memory=OBJECT_STORE_BYTES,
        include_dashboard=False,
        logging_level=logging.WARNING,
        log_to_driver=False,
        runtime_env={"env_vars": {"VMGRASP_ROOT": str(project_root())}},
    )


class SerialExecutor:
    """Runs each trial in this process when its result is asked for."""

    workers = 1

    def __init__(self) -> None:
        self._queue: Deque[TrialSpec] = deque()

    def submit(self, spec: TrialSpec) -> None:
        self._queue.append(spec)

    def in_flight(self) -> int:
        return len(self._queue)

    def next_done(self) -> Dict[str, Any]:
        return run_trial_spec(self._queue.popleft())

    def close(self) -> None:
        self._queue.clear()


class RayExecutor:
    """Trials as Ray tasks; results in completion order."""

    def __init__(self, workers: Optional[int], address: Optional[str]):
        import ray

        self._ray = ray
        self._started = False
        if not ray.is_initialized():
            if address:
                ray.init(address=address, logging_level=logging.WARNING, log_to_driver=False)
            else:
                start_local_ray(workers or os.cpu_count() or 1)
            self._started = True
        self.workers = int(workers or max(1, ray.cluster_resources().get("CPU", 1)))
        self._task = ray.remote(num_cpus=1, max_retries=0)(run_trial_spec)
        self._refs: Dict[Any, TrialSpec] = {}

    def submit(self, spec: TrialSpec) -> None:
        self._refs[self._task.remote(spec)] = spec

    def in_flight(self) -> int:
        return len(self._refs)

    def next_done(self) -> Dict[str, Any]:
        ready, _ = self._ray.wait(list(self._refs), num_returns=1)
        spec = self._refs.pop(ready[0])
        try:
            return self._ray.get(ready[0])
        except Exception as e:  # the worker died (run_trial_spec itself does not raise)
            return _error_row(spec, e)

    def close(self) -> None:
        for ref in list(self._refs):
            self._ray.cancel(ref, force=True)
        self._refs.clear()
        if self._started:
            self._ray.shutdown()


def _error_row(spec: TrialSpec, e: BaseException) -> Dict[str, Any]:
    from .trial import RESULT_COLUMNS

    row: Dict[str, Any] = {"study": spec.study, "point": spec.point, "object": spec.object, "trial": spec.trial, "seed": spec.seed}
    row.update(dict(spec.params))
    row.update({c: "" for c in RESULT_COLUMNS})
    row["score"] = 0
    row["error"] = f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"
    return row


def make_executor(workers: Optional[int], address: Optional[str]):
    address = address or os.environ.get("RAY_ADDRESS") or None
    if workers == 1 and not address:
        return SerialExecutor()
    return RayExecutor(workers, address)


# ---------------------------------------------------------------- progress


def _fmt_s(s: float) -> str:
    s = int(round(s))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else (f"{s // 60}m{s % 60:02d}s" if s >= 60 else f"{s}s")


class Progress:
    """``study NAME [####....] done/total, errors, trials/min, ETA, best so far`` on stderr:
    redrawn in place on a terminal, a line every 10 s (and at the end) otherwise."""

    def __init__(self, name: str, total: int, done: int, stream=None, enabled: bool = True):
        self.name, self.total, self.done = name, total, done
        self.start_done = done
        self.errors = 0
        self.best: Optional[Tuple[float, int]] = None
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self._last = 0.0

    def trial_done(self, row: Dict[str, Any]) -> None:
        """Counts a trial; drawn by the caller (after ``point_done`` when it completed one)."""
        self.done += 1
        if row.get("error"):
            self.errors += 1

    def point_done(self, point: int, value: Optional[float]) -> None:
        if value is not None and (self.best is None or value > self.best[0]):
            self.best = (value, point)
        self.draw()

    def line(self) -> str:
        el = time.perf_counter() - self.t0
        ran = self.done - self.start_done
        rate = ran / el if el > 0 else 0.0
        eta = _fmt_s((self.total - self.done) / rate) if rate > 0 else "?"
        width = 20
        fill = int(width * self.done / self.total) if self.total else width
        best = f"best {self.best[0]:.3g} (point {self.best[1]})" if self.best else "best –"
        err = f", {self.errors} errors" if self.errors else ""
        return f"study {self.name} [{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} trials{err}, {60 * rate:.1f}/min, ETA {eta}, {best}"

    def draw(self, final: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if self.tty:
            self.stream.write("\r" + self.line() + ("\n" if final else ""))
            self.stream.flush()
        elif final or now - self._last >= 10.0:
            self.stream.write(self.line() + "\n")
            self.stream.flush()
            self._last = now


# ---------------------------------------------------------------- the study


class _Run:
    def __init__(self, study: Study, out: Path, executor, progress: Progress, writer: ResultsWriter,
                 done: Dict[Tuple[int, str, int], Dict[str, Any]], deadline: Optional[float], max_trials: Optional[int]):
        self.study, self.out, self.ex, self.progress, self.writer = study, out, executor, progress, writer
        self.done = done
        self.deadline = deadline
        self.max_trials = max_trials
        self.ran = 0
        self.stopped: Optional[str] = None
        self.objects = [o.name for o in resolve_objects(study)]
        #: Draws per point and object (the study's ``trials``; a validation's own count).
        self.trials = study.trials
        self.base_text = study.profile.read_text()
        self.objects_file = str(study.objects_file) if study.objects_file else None

    def specs(self, point: int, params: Dict[str, Any], seed_of: Optional[Callable[[str, int], int]] = None) -> List[TrialSpec]:
        """The point's trials: every object × ``self.trials`` draws, the profile text with
        ``params`` set; draw k of object o seeded ``seed_of(o, k)`` (default: the study's
        stream, :func:`.trial.trial_seed` of (study seed, point, o, k))."""
        text = set_values(self.base_text, params)
        out = []
        for obj in self.objects:
            for k in range(self.trials):
                out.append(TrialSpec(
                    study=self.study.name, point=point, object=obj, trial=k,
                    seed=seed_of(obj, k) if seed_of else trial_seed(self.study.seed, point, obj, k),
                    params=tuple(params.items()), profile_text=text,
                    profile_name=f"{self.study.profile.name} (point {point})",
                    objects_file=self.objects_file,
                    uncertainty=tuple(sorted(self.study.uncertainty.items())),
                    protocol=tuple(sorted(self.study.protocol.items())),
                    testbed=tuple(sorted(self.study.testbed.items())),
                ))
        return out

    def check_params(self, point: int, params: Dict[str, Any]) -> None:
        """A finished trial of ``point`` ran the same values (else the results are another
        study's, or the design changed)."""
        for (p, _, _), row in self.done.items():
            if p != point:
                continue
            for k, v in params.items():
                got = row.get(k)
                same = got == v or (isinstance(v, float) and isinstance(got, (int, float)) and math.isclose(got, v, rel_tol=1e-12, abs_tol=0.0))
                if not same:
                    raise ResultsError(
                        f"{self.writer.path}: point {point} ran {k} = {got!r}, the study now gives {v!r} "
                        "(the study file or the design changed since; use another --out)"
                    )
            return

    def _stop_reason(self) -> Optional[str]:
        if self.max_trials is not None and self.ran >= self.max_trials:
            return f"stopped after {self.ran} trials (max_trials)"
        if self.deadline is not None and time.perf_counter() >= self.deadline:
            return f"budget.seconds ({self.study.budget_seconds:g} s) reached"
        return None

    def run_specs(self, specs: Iterable[TrialSpec], on_point_done: Callable[[int], None]) -> None:
        """Runs the specs not yet done, ``workers`` in flight, recording each as it finishes."""
        todo = deque(s for s in specs if s.id not in self.done)
        remaining: Dict[int, int] = {}
        for s in todo:
            remaining[s.point] = remaining.get(s.point, 0) + 1
        while todo or self.ex.in_flight():
            while todo and self.ex.in_flight() < self.ex.workers and self.stopped is None:
                self.stopped = self._stop_reason()
                if self.stopped is not None:
                    break
                self.ex.submit(todo.popleft())
                self.ran += 1
            if not self.ex.in_flight():
                break
            row = self.ex.next_done()
            self.writer.write(row)
            key = (int(row["point"]), str(row["object"]), int(row["trial"]))
            self.done[key] = _typed(row)
            self.progress.trial_done(row)
            remaining[key[0]] -= 1
            if remaining[key[0]] == 0:
                on_point_done(key[0])
            else:
                self.progress.draw()

    def run_to_end(self, body: Callable[[], None]) -> None:
        """Runs ``body`` (which submits the trials), then closes the executor, the results
        file and the progress line whatever happened; Ctrl-C is saved as ``stopped``."""
        try:
            body()
        except KeyboardInterrupt:
            self.stopped = "interrupted (the finished trials are saved; run again to go on)"
        finally:
            self.ex.close()
            self.writer.close()
            self.progress.draw(final=True)

    def objective(self, point: int) -> Optional[float]:
        rows = [r for (p, _, _), r in self.done.items() if p == point]
        if len(rows) < len(self.objects) * self.trials:
            return None
        s = self.study
        return point_objective(rows, s.aggregate, s.slip_weight, s.grip_weight)

    def point_complete(self, point: int) -> None:
        self.progress.point_done(point, self.objective(point))


def _typed(row: Dict[str, Any]) -> Dict[str, Any]:
    """A fresh row as it reads back from the CSV (empty → None)."""
    out = dict(row)
    for k, v in row.items():
        if v == "":
            out[k] = None
    if out.get("score") is not None:
        out["score"] = float(out["score"])
    return out


def check_base_profile(study: Study, out: Path) -> None:
    """The results in ``out`` ran the study's base profile as it is now (``run`` copies it
    there as ``base_profile.toml``)."""
    base_copy = out / "base_profile.toml"
    if base_copy.is_file() and base_copy.read_text() != study.profile.read_text():
        raise ResultsError(f"{out}: the base profile {study.profile} changed since these results were started (see {base_copy}); use another --out")


def run_study(
    study: Study,
    out: Optional[Path] = None,
    *,
    workers: Optional[int] = None,
    address: Optional[str] = None,
    progress: bool = True,
    max_trials: Optional[int] = None,
    stream=None,
) -> Path:
    """Runs (or resumes) ``study``; returns the results folder (``trials.csv``, the study file
    and the base profile as they ran). ``max_trials``: start at most this many trials now (an
    interruption on purpose; the next run goes on)."""
    out = Path(out) if out else default_out(study)
    out.mkdir(parents=True, exist_ok=True)
    check_base_profile(study, out)
    (out / "base_profile.toml").write_text(study.profile.read_text())
    (out / "study.toml").write_text(study.path.read_text())
    results = out / "trials.csv"
    _, rows = read_rows(results)
    done = {(int(r["point"]), str(r["object"]), int(r["trial"])): r for r in rows}
    writer = ResultsWriter(results, study.keys)
    objects = resolve_objects(study)
    per_point = len(objects) * study.trials
    pts = points_of(study)
    n_points = len(pts) if pts is not None else int(study.budget_points or 0)
    try:
        prior = copy_prior_points(study, writer, done, n_points) if study.warm_start else {}
    except BaseException:
        writer.close()
        raise
    prog = Progress(study.name, n_points * per_point, min(len(done), n_points * per_point), stream=stream, enabled=progress)
    deadline = time.perf_counter() + study.budget_seconds if study.budget_seconds else None
    executor = make_executor(workers, address)
    run = _Run(study, out, executor, prog, writer, done, deadline, max_trials)
    for p, prows in by_point(done.values()).items():
        if len(prows) >= per_point:
            prog.point_done(p, run.objective(p))

    def design() -> None:
        if pts is not None:
            specs: List[TrialSpec] = []
            for i, params in enumerate(pts):
                run.check_params(i, params)
                specs += run.specs(i, params)
            run.run_specs(specs, run.point_complete)
            return
        opt = Optimiser(study, warm_points=len(prior))
        for i, params in prior.items():
            opt.add(params, run.objective(i))
        for batch in batches(n_points, study.batch):
            asked = {i: prior[i] if i in prior else opt.ask() for i in batch}
            specs = []
            for i, params in asked.items():
                run.check_params(i, params)
                specs += run.specs(i, params)
            run.run_specs(specs, run.point_complete)
            values = {i: run.objective(i) for i in batch}
            if any(v is None for v in values.values()):
                return  # stopped (budget, max_trials): the next run replays up to here
            for i in batch:  # in point order: the sampler's history is the same serially and on Ray
                if i not in prior:
                    opt.tell(i, values[i])

    run.run_to_end(design)
    if run.stopped and progress:
        print(f"study {study.name}: {run.stopped}", file=stream or sys.stderr)
    return out
