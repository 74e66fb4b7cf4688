#!/usr/bin/env python3
"""Times Pinocchio (PyPI `pin`) on the project's Shadow hand URDF, for comparison with
`cargo bench -p vm-core --bench solver` (see BENCHMARKS.md).

Operations (the 24-DoF hand, one configuration, medians per call in microseconds):
  fk                   forwardKinematics(q) + updateFramePlacements
  fk_qva               forwardKinematics(q, v, a) + updateFramePlacements (velocities and
                       accelerations too, which vm-core's forward kinematics also computes)
  jacobians15          computeJointJacobians(q) + 15 getFrameJacobian (LOCAL_WORLD_ALIGNED)
                       of the 5 tip, 5 distal and 5 middle frames (computeJointJacobians
                       includes the forward kinematics)
  crba                 crba(q) (the upper triangle of the mass matrix)
  crba_cholesky        crba(q) + cholesky::decompose
  crba_cholesky_solve  crba(q) + cholesky::decompose + cholesky::solve (one right-hand side)

Two harnesses:
  * C++ (default when g++ and Eigen headers are present): a small benchmark compiled against the
    wheel's headers and libpinocchio_default / libpinocchio_parsers, so that the numbers carry no
    Python call overhead, like the Rust ones. Needs Debian's libeigen3-dev and
    liburdfdom-headers-dev (`apt-get install libeigen3-dev liburdfdom-headers-dev`).
  * Python: the same calls through the bindings; each call pays ~0.2 us plus ~0.3 us per numpy
    array passed or returned, so these are upper bounds of the C++ cost.

Output lines:
  pinocchio: <name> <median> us        (C++ harness, or Python when C++ is unavailable)
  pinocchio-py: <name> <median> us     (Python harness, always)
  pinocchio-harness: cpp|python        (which one the `pinocchio:` lines come from)
"""

import argparse
import os
import shutil
import site
import statistics
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

HERE = os.path.dirname(os.path.abspath(__file__))
URDF = os.path.join(HERE, "..", "urdf", "shadow_hand_right.urdf")

FRAMES_15 = [
    "rh_fftip", "rh_mftip", "rh_rftip", "rh_lftip", "rh_thtip",
    "rh_ffdistal", "rh_mfdistal", "rh_rfdistal", "rh_lfdistal", "rh_thdistal",
    "rh_ffmiddle", "rh_mfmiddle", "rh_rfmiddle", "rh_lfmiddle", "rh_thmiddle",
]

OPS = ["fk", "fk_qva", "jacobians15", "crba", "crba_cholesky", "crba_cholesky_solve"]


def configuration(model):
    """The configuration of the Rust benchmarks: joint i in URDF order (vm-core's q order) is at
    0.1 + 0.03 (i mod 7) rad. Pinocchio orders the joints differently, so map by name."""
    root = ET.parse(URDF).getroot()
    movable = [j.get("name") for j in root.findall("joint") if j.get("type") != "fixed"]
    q = np.zeros(model.nq)
    for i, name in enumerate(movable):
        jid = model.getJointId(name)
        q[model.joints[jid].idx_q] = 0.1 + 0.03 * (i % 7)
    v = np.array([0.2 - 0.01 * i for i in range(model.nv)])
    return q, v


def median_us(fn, seconds, samples=101):
    """Median per-call time (us) of fn() over `samples` batches sized to fill `seconds`."""
    t0 = time.perf_counter()
    n = 0
    while time.perf_counter() - t0 < min(0.3, seconds / 3):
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


def python_harness(model, seconds):
    data = model.createData()
    q, v = configuration(model)
    a = np.zeros(model.nv)
    rhs = np.ones(model.nv)
    fids = [model.getFrameId(f, pin.FrameType.BODY) for f in FRAMES_15]
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def fk():
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)

    def fk_qva():
        pin.forwardKinematics(model, data, q, v, a)
        pin.updateFramePlacements(model, data)

    def jacobians15():
        pin.computeJointJacobians(model, data, q)
        for f in fids:
            pin.getFrameJacobian(model, data, f, lwa)

    def crba():
        pin.crba(model, data, q)

    def crba_cholesky():
        pin.crba(model, data, q)
        pin.cholesky.decompose(model, data)

    def crba_cholesky_solve():
        pin.crba(model, data, q)
        pin.cholesky.decompose(model, data)
        pin.cholesky.solve(model, data, rhs.copy())

    fns = dict(fk=fk, fk_qva=fk_qva, jacobians15=jacobians15, crba=crba,
               crba_cholesky=crba_cholesky, crba_cholesky_solve=crba_cholesky_solve)
    return {name: median_us(fns[name], seconds) for name in OPS}


CPP = r"""
#include <pinocchio/parsers/urdf.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/cholesky.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

using Clock = std::chrono::steady_clock;

template <class F> double median_us(F &&f, double seconds, int samples = 101) {
  auto t0 = Clock::now();
  long n = 0;
  while (std::chrono::duration<double>(Clock::now() - t0).count() < std::min(0.3, seconds / 3)) { f(); ++n; }
  double per_call = std::chrono::duration<double>(Clock::now() - t0).count() / n;
  long batch = std::max(1L, (long)(seconds / samples / per_call));
  std::vector<double> t(samples);
  for (int s = 0; s < samples; ++s) {
    auto a = Clock::now();
    for (long i = 0; i < batch; ++i) f();
    t[s] = std::chrono::duration<double, std::micro>(Clock::now() - a).count() / batch;
  }
  std::nth_element(t.begin(), t.begin() + samples / 2, t.end());
  return t[samples / 2];
}

int main(int argc, char **argv) {
  // argv: urdf seconds q_1..q_nq v_1..v_nv frame_1..frame_15
  pinocchio::Model model;
  pinocchio::urdf::buildModel(argv[1], model);
  pinocchio::Data data(model);
  double seconds = std::atof(argv[2]);
  Eigen::VectorXd q(model.nq), v(model.nv), a = Eigen::VectorXd::Zero(model.nv), rhs(model.nv);
  int k = 3;
  for (int i = 0; i < model.nq; ++i) q[i] = std::atof(argv[k++]);
  for (int i = 0; i < model.nv; ++i) v[i] = std::atof(argv[k++]);
  std::vector<pinocchio::FrameIndex> fids;
  for (int i = 0; i < 15; ++i) fids.push_back(model.getFrameId(argv[k++], pinocchio::BODY));
  std::vector<pinocchio::Data::Matrix6x> J(15, pinocchio::Data::Matrix6x::Zero(6, model.nv));
  volatile double sink = 0;
  auto fk = [&] { pinocchio::forwardKinematics(model, data, q); pinocchio::updateFramePlacements(model, data); sink = data.oMf[fids[0]].translation()[0]; };
  auto fk_qva = [&] { pinocchio::forwardKinematics(model, data, q, v, a); pinocchio::updateFramePlacements(model, data); sink = data.oMf[fids[0]].translation()[0]; };
  auto jac = [&] {
    pinocchio::computeJointJacobians(model, data, q);
    for (int i = 0; i < 15; ++i) pinocchio::getFrameJacobian(model, data, fids[i], pinocchio::LOCAL_WORLD_ALIGNED, J[i]);
    sink = J[14](0, model.nv - 1);
  };
  auto crba = [&] { pinocchio::crba(model, data, q); sink = data.M(0, 0); };
  auto crba_chol = [&] { pinocchio::crba(model, data, q); pinocchio::cholesky::decompose(model, data); sink = data.D[0]; };
  auto crba_chol_solve = [&] {
    pinocchio::crba(model, data, q); pinocchio::cholesky::decompose(model, data);
    rhs.setOnes(); pinocchio::cholesky::solve(model, data, rhs); sink = rhs[0];
  };
  std::printf("fk %.4f\n", median_us(fk, seconds));
  std::printf("fk_qva %.4f\n", median_us(fk_qva, seconds));
  std::printf("jacobians15 %.4f\n", median_us(jac, seconds));
  std::printf("crba %.4f\n", median_us(crba, seconds));
  std::printf("crba_cholesky %.4f\n", median_us(crba_chol, seconds));
  std::printf("crba_cholesky_solve %.4f\n", median_us(crba_chol_solve, seconds));
  (void)sink;
  return 0;
}
"""


def cpp_prefix():
    for base in site.getsitepackages() + [site.getusersitepackages()]:
        prefix = os.path.join(base, "cmeel.prefix")
        if os.path.isdir(os.path.join(prefix, "include", "pinocchio")):
            return prefix
    return None


def cpp_harness(model, seconds, build_dir):
    """Builds (cached in build_dir) and runs the C++ harness; None when it cannot be built."""
    cxx = shutil.which("g++") or shutil.which("c++")
    prefix = cpp_prefix()
    if cxx is None or prefix is None or not os.path.isdir("/usr/include/eigen3"):
        print("bench_pinocchio: no C++ harness (needs g++, Eigen headers and the wheel's headers)",
              file=sys.stderr)
        return None
    os.makedirs(build_dir, exist_ok=True)
    src = os.path.join(build_dir, "bench_pinocchio.cpp")
    exe = os.path.join(build_dir, "bench_pinocchio")
    if not (os.path.exists(exe) and os.path.exists(src) and open(src).read() == CPP):
        with open(src, "w") as f:
            f.write(CPP)
        lib = os.path.join(prefix, "lib")
        cmd = [cxx, "-O3", "-DNDEBUG", "-std=c++17", src, "-o", exe,
               "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", "-DPINOCCHIO_WITH_URDFDOM",
               "-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
               "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
               "-I" + os.path.join(prefix, "include"), "-I/usr/include/eigen3",
               "-L" + lib, "-Wl,-rpath," + lib,
               "-lpinocchio_parsers", "-lpinocchio_default", "-lurdfdom_model", "-lboost_filesystem",
               "-lboost_serialization"]
        built = subprocess.run(cmd, capture_output=True, text=True)
        if built.returncode != 0:
            print("bench_pinocchio: C++ harness failed to build:\n" + built.stderr[-4000:], file=sys.stderr)
            if os.path.exists(exe):
                os.remove(exe)
            return None
    q, v = configuration(model)
    args = [exe, URDF, str(seconds)] + [repr(x) for x in q] + [repr(x) for x in v] + FRAMES_15
    run = subprocess.run(args, capture_output=True, text=True)
    if run.returncode != 0:
        print("bench_pinocchio: C++ harness failed:\n" + run.stderr[-4000:], file=sys.stderr)
        return None
    out = {}
    for line in run.stdout.splitlines():
        name, value = line.split()
        out[name] = float(value)
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--harness", choices=["auto", "cpp", "python"], default="auto")
    parser.add_argument("--seconds", type=float, default=3.0, help="measurement time per operation")
    parser.add_argument("--build-dir", default=os.path.join(HERE, "..", "target", "bench_pinocchio"))
    args = parser.parse_args()

    model = pin.buildModelFromUrdf(URDF)
    assert model.nq == 24 and model.nv == 24, (model.nq, model.nv)
    for f in FRAMES_15:
        assert model.existFrame(f, pin.FrameType.BODY), f
    print(f"pinocchio-version: {pin.__version__} (nq = {model.nq}, {model.nframes} frames)")

    cpp = None
    if args.harness in ("auto", "cpp"):
        cpp = cpp_harness(model, args.seconds, os.path.abspath(args.build_dir))
        if cpp is None and args.harness == "cpp":
            sys.exit(1)
    py = python_harness(model, args.seconds if cpp is None else min(args.seconds, 1.0))

    main_results = cpp if cpp is not None else py
    print(f"pinocchio-harness: {'cpp' if cpp is not None else 'python'}")
    for name in OPS:
        print(f"pinocchio: {name} {main_results[name]:.3f} us")
    for name in OPS:
        print(f"pinocchio-py: {name} {py[name]:.3f} us")


if __name__ == "__main__":
    main()
