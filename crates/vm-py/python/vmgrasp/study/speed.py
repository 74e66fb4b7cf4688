"""``python -m vmgrasp.study.speed``: trials per minute serially and on a local Ray, and Ray's
overhead per task (BENCHMARKS.md, "Parameter studies").

1. The same study (default: ``studies/speed.toml``, object-centric medium wrap, the quick
   protocol) is run with ``--workers 1`` (in this process) and on a local Ray with
   ``--workers N``, each into a fresh folder; trials per minute = trials / wall time of
   ``run_study``, and the speed-up. Ray is started before and shut down after its run (both timed, not in the
   rate: a study pays them once); its workers start inside the run (their imports are in).
   The two runs' results are checked equal (the trial seeds).
2. Ray's per-task overhead: the wall time per task of ``--noop`` tasks that return their
   argument (a ``TrialSpec``-sized payload), submitted ``N`` in flight, on a running local
   Ray of N CPUs (workers warm), minus nothing: everything Ray adds around a trial.

Prints ``speed: <name> <value> <unit>`` lines.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Optional, Sequence

from .results import read_rows
from .trial import RUN_COLUMNS
from .runner import run_study, start_local_ray
from .spec import load_study


def _echo(x):
    return x


def ray_overhead(workers: int, n: int) -> float:
    """Seconds per no-op task, ``workers`` in flight, on a warm local Ray."""
    import ray

    start_local_ray(workers)
    try:
        task = ray.remote(num_cpus=1, max_retries=0)(_echo)
        payload = "x" * 8000  # a trial spec carries its profile text (~6 kB)
        ray.get([task.remote(payload) for _ in range(4 * workers)])  # start the workers
        t0 = time.perf_counter()
        refs = []
        done = 0
        for _ in range(n):
            if len(refs) >= workers:
                ready, refs = ray.wait(refs, num_returns=1)
                ray.get(ready)
                done += 1
            refs.append(task.remote(payload))
        ray.get(refs)
        # n tasks at `workers` in flight: per task of one worker's time
        return (time.perf_counter() - t0) * workers / n
    finally:
        ray.shutdown()


def main(argv: Optional[Sequence[str]] = None) -> int:
    from ..testbed.model import project_root

    p = argparse.ArgumentParser(prog="python -m vmgrasp.study.speed", description=__doc__.split("\n\n")[0])
    p.add_argument("--study", default=str(project_root() / "studies" / "speed.toml"))
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--noop", type=int, default=400, help="no-op tasks for the overhead")
    a = p.parse_args(argv)
    study = load_study(a.study)
    tmp = Path(tempfile.mkdtemp(prefix="study-speed-"))
    try:
        out = {}
        rates = {}
        for label, workers in (("serial", 1), (f"ray{a.workers}", a.workers)):
            if workers > 1:
                import ray

                t0 = time.perf_counter()
                start_local_ray(workers)
                print(f"speed: ray start {time.perf_counter() - t0:.1f} s (ray.init of a local Ray, {workers} CPUs; not in the rates)", flush=True)
            t0 = time.perf_counter()
            try:
                out[label] = run_study(study, tmp / label, workers=workers, progress=False)
                wall = time.perf_counter() - t0
            finally:
                if workers > 1:
                    t1 = time.perf_counter()
                    ray.shutdown()
                    print(f"speed: ray shutdown {time.perf_counter() - t1:.1f} s", flush=True)
            _, rows = read_rows(out[label] / "trials.csv")
            rates[label] = 60.0 * len(rows) / wall
            mean_trial = sum(r["wall_time_s"] for r in rows) / len(rows)
            mean_cpu = sum(r["cpu_time_s"] for r in rows) / len(rows)
            print(f"speed: {label} {rates[label]:.2f} trials/min ({len(rows)} trials in {wall:.1f} s; mean trial {mean_trial:.2f} s wall, {mean_cpu:.2f} s CPU)", flush=True)
        a_rows = sorted((tuple((k, v) for k, v in r.items() if k not in RUN_COLUMNS) for r in read_rows(out["serial"] / "trials.csv")[1]))
        b_rows = sorted((tuple((k, v) for k, v in r.items() if k not in RUN_COLUMNS) for r in read_rows(out[f"ray{a.workers}"] / "trials.csv")[1]))
        print(f"speed: results equal serial vs ray: {a_rows == b_rows}")
        print(f"speed: speed-up ray{a.workers}/serial {rates[f'ray{a.workers}'] / rates['serial']:.2f}x")
        per = ray_overhead(a.workers, a.noop)
        print(f"speed: ray overhead per task {1000 * per:.2f} ms ({a.noop} no-op tasks, {a.workers} in flight, warm workers)")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
