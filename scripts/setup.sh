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
# Python readers for the MCAP interop test (crates/hand-daemon/tests/recording.rs runs
# crates/hand-daemon/tests/decode_recording.py).
python3 -m pip install --quiet mcap==1.6.0 mcap-ros2-support==0.6.0
