#!/usr/bin/env bash
# State-to-command latency over real DDS on loopback (issue 4's benchmark): hand-daemon
# fake-hand publishes 125 Hz joint states, `hand-daemon run --hand ros2` answers each with
# commands; the fake hand measures "joint state published → the command computed from it
# received". Four loop variants back to back in one command (compare only within a run):
#   clock                 the default: ticks on the clock, a state waits for the next tick
#   joint-states          a tick starts when a state arrives
#   joint-states+precompute  and the controller's step for it was done before it arrived
#   joint-states+precompute+io-normal  the same with the I/O and DDS threads at normal
#                         priority ([loop] io_realtime_priority = 0), as before that key
# Further suffixes, any combination: +io-unpinned (no [loop] io_cpu, and the fake hand not
# pinned either), +state-now ([ros2] state_delay_us = 0: the virtual joint states and loop
# statistics right after the commands).
# The fake hand runs at SCHED_FIFO HAND_PRIORITY (default 60; 0 = normal priority), as a real
# hand driver would (ros2_control's update loop runs at 50), pinned to CPU HAND_CPU (default 0,
# the daemon's [loop] io_cpu: a driver next to the daemon's I/O; "none" = not pinned).
#
#   scripts/bench_latency.sh [STYLE] [SECONDS]     STYLE: forward (default) | shadow | trajectory
#   HAND_PRIORITY=0 scripts/bench_latency.sh       the fake hand at normal priority
#   RUNS=5 scripts/bench_latency.sh forward 20     five rounds (variants interleaved), then the
#                                                  median over the rounds of each variant's p50/p99
#   VARIANTS="joint-states+precompute joint-states+precompute+io-unpinned" scripts/bench_latency.sh
#   OBSERVED=1 scripts/bench_latency.sh            with a reliable reader of the virtual joint
#                                                  states and loop statistics (examples/dds_observer,
#                                                  as `ros2 topic echo` or rviz would be)
set -euo pipefail
cd "$(dirname "$0")/.."
style=${1:-forward}
seconds=${2:-20}
hand_priority=${HAND_PRIORITY:-60}
runs=${RUNS:-1}
variants=${VARIANTS:-clock joint-states joint-states+precompute joint-states+precompute+io-normal}
hand_cpu=${HAND_CPU:-0}
hand_rt=()
[[ $hand_priority != 0 ]] && hand_rt=(--realtime-priority "$hand_priority")
observed=${OBSERVED:-0}
cargo build --release -q -p hand-daemon --bins --examples
bin=target/release/hand-daemon
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "== machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); style $style, ${seconds} s each, object-centric medium wrap, fake hand priority $hand_priority, CPU $hand_cpu, observed $observed, $runs round(s)"
domain=180
for round in $(seq "$runs"); do
for variant in $variants; do
    domain=$((domain % 230 + 1))
    trigger=${variant%%+*}
    precompute=false
    [[ $variant == *precompute* ]] && precompute=true
    io_priority=70
    [[ $variant == *io-normal* ]] && io_priority=0
    io_cpu_line='s/^io_cpu = 0 /io_cpu = 0 /'
    hand_pin=()
    [[ $hand_cpu != none ]] && hand_pin=(--cpu "$hand_cpu")
    if [[ $variant == *io-unpinned* ]]; then
        io_cpu_line='/^io_cpu = /d'
        hand_pin=()
    fi
    state_delay=1000
    [[ $variant == *state-now* ]] && state_delay=0
    sed -e "s/^trigger = \"clock\"/trigger = \"$trigger\"/" \
        -e "$io_cpu_line" \
        -e "s/^state_delay_us = 1000 /state_delay_us = $state_delay /" \
        -e "s/^precompute = false/precompute = $precompute/" \
        -e "s/^io_realtime_priority = 70/io_realtime_priority = $io_priority/" \
        -e "s/^domain_id = 0/domain_id = $domain/" \
        -e "s/^command_style = \"shadow\"/command_style = \"$style\"/" \
        configs/daemon.toml >"$tmp/$variant.toml"
    "$bin" fake-hand --config "$tmp/$variant.toml" --style "$style" --duration $((seconds + 4)) "${hand_rt[@]}" "${hand_pin[@]}" --json >"$tmp/$variant.hand.json" &
    hand=$!
    if [[ $observed != 0 ]]; then
        target/release/examples/dds_observer --config "$tmp/$variant.toml" --duration $((seconds + 2)) >"$tmp/$variant.observer.json" &
        observer=$!
    fi
    "$bin" run --profile configs/object-centric_medium-wrap.toml --hand ros2 --config "$tmp/$variant.toml" \
        --duration "$seconds" --json --quiet --no-shm >"$tmp/$variant.run.json"
    wait "$hand"
    [[ $observed != 0 ]] && wait "$observer" && echo "observer: $(cat "$tmp/$variant.observer.json")"
    python3 - "$variant" "$tmp/$variant.hand.json" "$tmp/$variant.run.json" "$tmp/rounds.jsonl" <<'PY'
import json, sys
variant, hand, run = sys.argv[1], json.load(open(sys.argv[2])), json.load(open(sys.argv[3]))
lat = hand.get("latency") or {}
exec_us = run["exec_us"]
print(f"latency: {variant:<34} p50 {lat.get('p50_us', float('nan')):7.0f} µs  p99 {lat.get('p99_us', float('nan')):7.0f} µs  "
      f"({lat.get('count', 0)} samples)  tick exec p50 {exec_us['p50']:.0f} µs  "
      f"I/O priority {run['io_realtime']['fifo_priority'] or 'normal'}, CPU {run['io_realtime']['cpu']}")
with open(sys.argv[4], "a") as f:
    f.write(json.dumps({"variant": variant, **lat}) + "\n")
PY
done
done
if (( runs > 1 )); then
    python3 - "$tmp/rounds.jsonl" <<'PY'
import json, statistics, sys
rows = [json.loads(line) for line in open(sys.argv[1])]
for variant in dict.fromkeys(r["variant"] for r in rows):
    mine = [r for r in rows if r["variant"] == variant]
    med = lambda k: statistics.median(r[k] for r in mine)
    p99s = " ".join(f"{r['p99_us']:.0f}" for r in mine)
    print(f"median of {len(mine)}: {variant:<34} p50 {med('p50_us'):7.0f} µs  p99 {med('p99_us'):7.0f} µs  (p99 per round: {p99s})")
PY
fi
