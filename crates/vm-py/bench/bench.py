#!/usr/bin/env python3
"""Benchmarks of the Python bindings (see BENCHMARKS.md, section "Python bindings").

    pip install ./crates/vm-py pin            # release build of the wheel; Pinocchio for (3)
    cargo build --release -p hand-daemon      # the Rust reference of (2)
    python crates/vm-py/bench/bench.py [--seconds S] [--sim-runs N] [--hand-daemon PATH]

All figures are medians measured in this one run:

1. Per-call cost of ``Controller.step`` from Python (object-centric medium wrap, measured state
   held at the pre-shape), against a no-op binding call (``vmgrasp._core.noop()``), the argument
   checks alone (``Controller._step_args_only``) and the Rust tick itself (the simulation loop's
   wall time per tick, which also maps the commands back to joints).
2. Wall time of the 15 s object-centric simulation (``configs/object-centric_medium-wrap.toml``,
   1875 ticks x 10 sub-steps) through ``vmgrasp.simulate`` (which also records every tick into
   numpy arrays) against ``hand-daemon sim --json`` of the same profile (the release binary,
   process start-up included; its own loop time is reported too).
3. Forward kinematics + 15 frame Jacobians (6 x 24, world-aligned) of the Shadow hand, called
   the same way from Python: ours ``data.q = q; forward_kinematics(model, data)`` + 15 x
   ``data.frame_jacobian(f)``, Pinocchio ``computeJointJacobians(model, data, q)`` + 15 x
   ``getFrameJacobian(model, data, f, LOCAL_WORLD_ALIGNED)``; also the batched
   ``data.frame_jacobians(frames)`` and FK alone.

Output: ``bench: <name> <median> <unit>`` lines, then ``ratio:`` lines.
"""

import argparse
import json
import os
import pathlib
import shutil
import statistics
import subprocess
import sys
import time

import numpy as np

import vmgrasp
from vmgrasp import _core

REPO = pathlib.Path(__file__).resolve().parents[3]
PROFILE = REPO / "configs" / "object-centric_medium-wrap.toml"
URDF = REPO / "urdf" / "shadow_hand_right.urdf"
FRAMES_15 = [
    "rh_fftip", "rh_mftip", "rh_rftip", "rh_lftip", "rh_thtip",
    "rh_ffdistal", "rh_mfdistal", "rh_rfdistal", "rh_lfdistal", "rh_thdistal",
    "rh_ffmiddle", "rh_mfmiddle", "rh_rfmiddle", "rh_lfmiddle", "rh_thmiddle",
]


def median_us(fn, seconds, samples=51):
    """Median per-call time (µs) of fn() over `samples` batches filling about `seconds`."""
    t0 = time.perf_counter()
    n = 0
    while time.perf_counter() - t0 < min(0.2, seconds / 3):
        fn()
        n += 1
    per_call = (time.perf_counter() - t0) / n
    batch = max(1, int(seconds / samples / per_call))
    times = []
    for _ in range(samples):
        t = time.perf_counter_ns()
        for _ in range(batch):
            fn()
        times.append((time.perf_counter_ns() - t) / batch / 1000.0)
    return statistics.median(times)


def report(name, value, unit="us"):
    print(f"bench: {name} {value:.4g} {unit}", flush=True)
    return value


def find_hand_daemon(explicit):
    if explicit:
        return pathlib.Path(explicit)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    for profile in ("release", "debug"):
        p = target / profile / "hand-daemon"
        if p.is_file():
            return p
    return None


def bench_step(seconds):
    c = vmgrasp.Controller(PROFILE)
    q = c.pre_shape.copy()
    qd = np.zeros(24)
    out = np.empty(20)
    t = [0.0]

    def step():
        c.step(t[0], q, qd)
        t[0] += 0.008

    def step_out():
        c.step(t[0], q, qd, out=out)
        t[0] += 0.008

    res = {}
    res["noop"] = report("noop_call", median_us(_core.noop, seconds))
    res["args"] = report("step_args_only", median_us(lambda: c._step_args_only(0.0, q, qd), seconds))
    res["step"] = report("step", median_us(step, seconds))
    res["step_out"] = report("step_out", median_us(step_out, seconds))
    # Per call: wall time of the call from Python minus the time spent in Rust's step, both
    # measured on the same call (the median of the differences is robust to the noise of the
    # 110 us solve).
    overheads = []
    for k in range(3000):
        t0 = time.perf_counter_ns()
        _, rust_s = c._step_timed(t[0], q, qd)
        overheads.append((time.perf_counter_ns() - t0) / 1000.0 - 1e6 * rust_s)
        t[0] += 0.008
    res["overhead"] = report("step_overhead_per_call", statistics.median(overheads))
    # The Rust tick in this process: the simulation loop's own wall time per tick.
    ticks = []
    for _ in range(3):
        s = vmgrasp.simulate(PROFILE, duration=3.0).summary
        ticks.append(1e6 * s["wall_time_s"] / s["steps"])
    res["rust_tick"] = report("rust_tick_in_simulate", statistics.median(ticks))
    return res


def bench_simulate(runs, binary):
    res = {}
    walls = []
    for _ in range(runs):
        t0 = time.perf_counter()
        sim = vmgrasp.simulate(PROFILE)
        walls.append(time.perf_counter() - t0)
    assert len(sim.time) == 1875
    res["py"] = report("simulate_15s_python_wall", statistics.median(walls), "s")
    res["py_loop"] = report("simulate_15s_python_loop", sim.summary["wall_time_s"], "s")
    if binary is None:
        print("bench: hand-daemon not found (cargo build --release -p hand-daemon); no Rust reference", flush=True)
        return res
    walls, loops = [], []
    for _ in range(runs):
        t0 = time.perf_counter()
        r = subprocess.run([str(binary), "sim", "--profile", str(PROFILE), "--json"], capture_output=True, text=True, check=True)
        walls.append(time.perf_counter() - t0)
        ref = json.loads(r.stdout)
        loops.append(ref["wall_time_s"])
    same = ref["final_q"] == sim.summary["final_q"] and ref["energy_j"] == sim.summary["energy_j"]
    print(f"bench: hand_daemon_binary {binary} (final values identical to simulate: {same})", flush=True)
    res["rust"] = report("simulate_15s_hand_daemon_wall", statistics.median(walls), "s")
    res["rust_loop"] = report("simulate_15s_hand_daemon_loop", statistics.median(loops), "s")
    return res


def bench_kinematics(seconds):
    model = vmgrasp.System.virtual_only("hand", vmgrasp.read_urdf(URDF)).compile()
    data = vmgrasp.Data(model)
    names = [n.removeprefix(vmgrasp.VIRTUAL_PREFIX) for n in model.dof_names]
    q = np.array([0.1 + 0.03 * (i % 7) for i in range(24)])
    ids = [model.frame_id(f) for f in FRAMES_15]

    def ours():
        data.q = q
        vmgrasp.forward_kinematics(model, data)
        for f in ids:
            data.frame_jacobian(f)

    def ours_batched():
        data.q = q
        vmgrasp.forward_kinematics(model, data)
        data.frame_jacobians(ids)

    def ours_fk():
        data.q = q
        vmgrasp.forward_kinematics(model, data)

    res = {}
    res["ours"] = report("fk_jacobians15_vmgrasp", median_us(ours, seconds))
    res["ours_batched"] = report("fk_jacobians15_vmgrasp_batched", median_us(ours_batched, seconds))
    res["ours_fk"] = report("fk_vmgrasp", median_us(ours_fk, seconds))
    try:
        import pinocchio as pin
    except ImportError:
        print("bench: pinocchio not installed (pip install pin); no ratio", flush=True)
        return res
    pm = pin.buildModelFromUrdf(str(URDF))
    pd = pm.createData()
    qp = np.zeros(pm.nq)
    for i, n in enumerate(names):
        qp[pm.joints[pm.getJointId(n)].idx_q] = q[i]
    fids = [pm.getFrameId(f, pin.FrameType.BODY) for f in FRAMES_15]
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    # Same values (columns mapped by joint name).
    ours()
    col = [pm.joints[pm.getJointId(n)].idx_v for n in names]
    pin.computeJointJacobians(pm, pd, qp)
    err = max(np.abs(data.frame_jacobian(i) - pin.getFrameJacobian(pm, pd, f, lwa)[:, col]).max() for i, f in zip(ids, fids))
    print(f"bench: max |J_vmgrasp - J_pinocchio| = {err:.2e}", flush=True)

    def pinocchio():
        pin.computeJointJacobians(pm, pd, qp)
        for f in fids:
            pin.getFrameJacobian(pm, pd, f, lwa)

    def pinocchio_fk():
        pin.forwardKinematics(pm, pd, qp)
        pin.updateFramePlacements(pm, pd)

    res["pin"] = report("fk_jacobians15_pinocchio", median_us(pinocchio, seconds))
    res["pin_fk"] = report("fk_pinocchio", median_us(pinocchio_fk, seconds))
    return res


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.5, help="measuring time per micro-benchmark (s)")
    parser.add_argument("--sim-runs", type=int, default=5, help="runs of each 15 s simulation")
    parser.add_argument("--hand-daemon", help="hand-daemon binary (default target/release, then target/debug)")
    args = parser.parse_args()
    binary = find_hand_daemon(args.hand_daemon)
    print(f"bench: machine {os.cpu_count()} cores, load average {os.getloadavg()}, python {sys.version.split()[0]}, "
          f"numpy {np.__version__}", flush=True)
    s = bench_step(args.seconds)
    k = bench_kinematics(args.seconds)
    m = bench_simulate(args.sim_runs, binary)
    print(f"bench: load average after {os.getloadavg()}", flush=True)
    print(f"ratio: step per-call overhead (same-call difference) {s['overhead']:.3g} us = "
          f"{100 * s['overhead'] / s['step']:.2g} % of a step; noop call {s['noop']:.3g} us")
    print(f"ratio: step minus the Rust tick {s['step'] - s['rust_tick']:.3g} us "
          f"(step {s['step']:.3g} us, Rust tick {s['rust_tick']:.3g} us, noop call {s['noop']:.3g} us, "
          f"argument checks {s['args']:.3g} us, step with out= {s['step_out']:.3g} us)")
    if "rust" in m:
        print(f"ratio: simulate / hand-daemon sim (wall) {m['py'] / m['rust']:.3f}; loops {m['py_loop'] / m['rust_loop']:.3f}")
    if "pin" in k:
        print(f"ratio: FK + 15 frame Jacobians vmgrasp / Pinocchio {k['ours'] / k['pin']:.3f} "
              f"(batched {k['ours_batched'] / k['pin']:.3f}); FK alone {k['ours_fk'] / k['pin_fk']:.3f}")


if __name__ == "__main__":
    main()
