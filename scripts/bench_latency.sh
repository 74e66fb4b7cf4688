#!/usr/bin/env bash
# State-to-command latency over real DDS on loopback (issue 4's benchmark): hand-daemon
# fake-hand publishes 125 Hz joint states, `hand-daemon run --hand ros2` answers each with
# commands; the fake hand measures "joint state published → the command computed from it
# received". Three loop variants back to back in one command (compare only within a run):
#   clock                 the default: ticks on the clock, a state waits for the next tick
#   joint-states          a tick starts when a state arrives
#   joint-states+precompute  and the controller's step for it was done before it arrived
#
#   scripts/bench_latency.sh [STYLE] [SECONDS]     STYLE: forward (default) | shadow | trajectory
set -euo pipefail
cd "$(dirname "$0")/.."
style=${1:-forward}
seconds=${2:-20}
cargo build --release -q -p hand-daemon
bin=target/release/hand-daemon
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "== machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); style $style, ${seconds} s each, object-centric medium wrap"
domain=180
for variant in clock joint-states joint-states+precompute; do
    domain=$((domain + 1))
    trigger=${variant%%+*}
    precompute=false
    [[ $variant == *precompute ]] && precompute=true
    sed -e "s/^trigger = \"clock\"/trigger = \"$trigger\"/" \
        -e "s/^precompute = false/precompute = $precompute/" \
        -e "s/^domain_id = 0/domain_id = $domain/" \
        -e "s/^command_style = \"shadow\"/command_style = \"$style\"/" \
        configs/daemon.toml >"$tmp/$variant.toml"
    "$bin" fake-hand --config "$tmp/$variant.toml" --style "$style" --duration $((seconds + 4)) --json >"$tmp/$variant.hand.json" &
    hand=$!
    "$bin" run --profile configs/object-centric_medium-wrap.toml --hand ros2 --config "$tmp/$variant.toml" \
        --duration "$seconds" --json --quiet --no-shm >"$tmp/$variant.run.json"
    wait "$hand"
    python3 - "$variant" "$tmp/$variant.hand.json" "$tmp/$variant.run.json" <<'PY'
import json, sys
variant, hand, run = sys.argv[1], json.load(open(sys.argv[2])), json.load(open(sys.argv[3]))
lat = hand.get("latency") or {}
exec_us = run["exec_us"]
print(f"latency: {variant:<24} p50 {lat.get('p50_us', float('nan')):7.0f} µs  p99 {lat.get('p99_us', float('nan')):7.0f} µs  "
      f"({lat.get('count', 0)} samples)  tick exec p50 {exec_us['p50']:.0f} µs")
PY
done
