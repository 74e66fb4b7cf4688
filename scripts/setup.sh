#!/usr/bin/env bash
# Installs what building and testing need on a fresh machine of this project's kind
# (Debian, Rust toolchain present, Python >= 3.10 with pip). Idempotent.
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
# Python side (crates/vm-py): the build backend and what the tests and examples use. pip does
# not contact the index when these are already satisfied. The package itself is built and
# installed by scripts/test.sh (`pip install ./crates/vm-py`), since it changes with the code.
PYTHON=${PYTHON:-python3}
if ! command -v "$PYTHON" >/dev/null 2>&1; then
    echo "setup: $PYTHON not found; install Python >= 3.10 with pip" >&2
    exit 1
fi
"$PYTHON" -m pip install --quiet "maturin>=1.16,<2" "numpy>=1.21" pytest matplotlib
