#!/usr/bin/env bash
# Installs what building and testing need on a fresh machine of this project's kind
# (Debian, Rust toolchain present, Python >= 3.10 with pip). Idempotent.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v cargo >/dev/null 2>&1; then
    echo "setup: cargo not found; install the Rust toolchain (rustup) first" >&2
    exit 1
fi
# rustfmt and clippy: scripts/test.sh fails on unformatted code and clippy warnings.
if ! cargo fmt --version >/dev/null 2>&1 || ! cargo clippy --version >/dev/null 2>&1; then
    rustup component add rustfmt clippy
fi
# C compiler for crates that build bundled C code.
if ! command -v cc >/dev/null 2>&1; then
    apt-get update && apt-get install -y --no-install-recommends build-essential
fi
# libclang for bindgen: iceoryx2 (hand-daemon's `shm` feature) generates its POSIX bindings at
# build time. The runtime library and clang's headers suffice (libclang-dev is 240 MB more).
if ! ldconfig -p | grep -q 'libclang-[0-9.]*\.so'; then
    apt-get update
    apt-get install -y --no-install-recommends libclang1-14 libclang-common-14-dev \
        || apt-get install -y --no-install-recommends libclang-dev
fi
# Python reader of the shared-memory state (scripts/shm_read.py, tested by
# crates/hand-daemon/tests/shm.rs): PyPI iceoryx2, the same version as the Rust crate.
if command -v python3 >/dev/null 2>&1 \
    && ! python3 -c "import importlib.metadata as m; assert m.version('iceoryx2') == '0.10.0'" 2>/dev/null; then
    python3 -m pip install --quiet --root-user-action=ignore iceoryx2==0.10.0
fi
cargo fetch --locked
# Python readers for the MCAP interop tests (crates/hand-daemon/tests/recording.rs runs
# crates/hand-daemon/tests/decode_recording.py and read_recording_rosbags.py): the reference
# readers, and rosbags as an independent one (zstandard, for its chunk check, comes with mcap).
if command -v python3 >/dev/null 2>&1 \
    && ! python3 -c "import importlib.metadata as m; assert m.version('mcap') == '1.6.0' and m.version('mcap-ros2-support') == '0.6.0' and m.version('rosbags') == '0.11.9'; import zstandard" 2>/dev/null; then
    python3 -m pip install --quiet --root-user-action=ignore mcap==1.6.0 mcap-ros2-support==0.6.0 rosbags==0.11.9 zstandard
fi
# Python side (crates/vm-py): the build backend and what the tests and examples use. pip does
# not contact the index when these are already satisfied. The package itself is built and
# installed by scripts/test.sh (`pip install ./crates/vm-py`), since it changes with the code.
PYTHON=${PYTHON:-python3}
if ! command -v "$PYTHON" >/dev/null 2>&1; then
    echo "setup: $PYTHON not found; install Python >= 3.10 with pip" >&2
    exit 1
fi
"$PYTHON" -m pip install --quiet "maturin>=1.16,<2" "numpy>=1.21" pytest matplotlib
# Eclipse Cyclone DDS (the middleware of rmw_cyclonedds; the wheel bundles the C library) as a
# foreign ROS 2 peer of the daemon: crates/vm-py/tests/test_cyclonedds_interop.py.
"$PYTHON" -m pip install --quiet "cyclonedds==11.0.1"
# Pinocchio (PyPI `pin`, with its cmeel wheels): the independent reference that
# crates/vm-py/tests/test_builder.py compares the hand's kinematics and Jacobians with (a hard
# test), and scripts/bench_pinocchio.py times. Pinned: the comparison is bitwise-tight (1e-12).
"$PYTHON" -m pip install --quiet "pin==4.1.0"
# MuJoCo physics testbed (crates/vm-py/python/vmgrasp/testbed and its tests): the engine,
# pinned; Debian's OSMesa for the benchmark's offscreen snapshots (run with MUJOCO_GL=osmesa).
"$PYTHON" -m pip install --quiet "mujoco==4.0.1"
# Parameter studies (python -m vmgrasp.study, crates/vm-py/tests/test_study.py): Ray runs the
# trials in parallel, Optuna (with cmaes for its CMA-ES sampler) the optimise design; pinned.
"$PYTHON" -m pip install --quiet "ray==2.61.0" "optuna==5.1.0" "cmaes==0.13.1"
if ! ldconfig -p | grep -q 'libOSMesa\.so'; then
    apt-get update && apt-get install -y --no-install-recommends libosmesa6
fi
