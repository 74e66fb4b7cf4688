#!/usr/bin/env bash
# Free-motion grasp benchmark (issue: a 15 s run of each object-centric controller, 8 ms ticks ×
# 10 sub-steps, in release): prints the median wall time of 5 runs of each profile.
#
#   scripts/bench_grasp.sh
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p hand-daemon
echo "== machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'), load $(cut -d' ' -f1-3 /proc/loadavg)"
for profile in configs/object-centric_medium-wrap.toml configs/object-centric_power-sphere.toml configs/object-centric_lateral-pinch.toml; do
    times=()
    for _ in 1 2 3 4 5; do
        times+=("$(target/release/hand-daemon sim --profile "$profile" --duration 15 --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["wall_time_s"])')")
    done
    median=$(printf '%s\n' "${times[@]}" | sort -g | sed -n 3p)
    echo "grasp: $(basename "$profile" .toml) 15 s in ${median} s (runs: ${times[*]})"
done
