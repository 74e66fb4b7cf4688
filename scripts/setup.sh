#!/usr/bin/env bash
# Installs what building and testing need on a fresh machine of this project's kind
# (Debian, Rust toolchain present). Idempotent.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v cargo >/dev/null 2>&1; then
    echo "setup: cargo not found; install the Rust toolchain (rustup) first" >&2
    exit 1
fi
# C compiler for crates that build bundled C code.
if ! command -v cc >/dev/null 2>&1; then
    apt-get update && apt-get install -y --no-install-recommends build-essential
fi
cargo fetch --locked
# MuJoCo physics testbed (crates/vm-py/python/vmgrasp/testbed and its tests): the engine,
# pinned. Offscreen snapshots (optional) also need Debian's libosmesa6 and MUJOCO_GL=osmesa.
"${PYTHON:-python3}" -m pip install --quiet "mujoco==4.0.1"
