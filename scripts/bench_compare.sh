#!/usr/bin/env bash
# Before/after of a change on vm-core's solver benchmark, in one command, interleaved: the
# bench binary of REV and of the working tree, each built in its own target folder (one shared
# folder would let cargo reuse one build for both: same package, same artefact name), then
# ROUNDS rounds of REV, HEAD, … and the median of each benchmark's estimate per side.
#
#   scripts/bench_compare.sh REV [ROUNDS]     # e.g. scripts/bench_compare.sh 0472c6e 3
#   BENCH=vm-grasp:controller scripts/bench_compare.sh REV [ROUNDS]
#
# BENCH=PACKAGE:BENCH picks the criterion benchmark (default vm-core:solver; REV must have it).
#
# The machines are shared and drift by 10–20 % between runs minutes apart; interleaving and
# medians keep that out of the ratios (BENCHMARKS.md, "Before and after a refactor").
set -euo pipefail
cd "$(dirname "$0")/.."
rev=${1:?usage: scripts/bench_compare.sh REV [ROUNDS]}
rounds=${2:-3}
bench=${BENCH:-vm-core:solver}
package=${bench%%:*}
name=${bench#*:}
work=$(mktemp -d)
trap 'git worktree remove --force "$work/src" >/dev/null 2>&1 || true; rm -rf "$work"' EXIT
git worktree add --quiet --detach "$work/src" "$rev"
build() { # $1 source dir, $2 target dir, $3 copy to
    (cd "$1" && CARGO_TARGET_DIR="$2" cargo bench -p "$package" --bench "$name" --no-run --locked 2>&1 | tail -1)
    cp "$(ls -t "$2"/release/deps/"$name"-* | grep -v '\.d$' | head -1)" "$3"
}
build "$work/src" "${BENCH_TARGET_BEFORE:-$PWD/target/bench-before}" "$work/before"
build . "${BENCH_TARGET_AFTER:-$PWD/target/bench-after}" "$work/after"
echo "== machine: $(nproc) cores; load $(cut -d' ' -f1-3 /proc/loadavg); $rounds rounds of $package:$name, $rev vs the working tree"
for i in $(seq "$rounds"); do
    for side in before after; do
        (cd "crates/$package" && "$work/$side" --bench --measurement-time 2 --warm-up-time 0.5 --noplot 2>/dev/null) |
            awk -v side="$side" '
                /^[^ ]+ +time:/ { print side, $1, $5, $6; next }
                /^[^ ]+$/ { pending = $1; next }   # a long name: criterion puts its time on the next line
                /^ +time:/ && pending != "" { print side, pending, $4, $5; pending = "" }' >>"$work/runs.txt"
    done
done
python3 - "$work/runs.txt" <<'PY'
import collections, statistics, sys
unit = {"ps": 1e-12, "ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3, "s": 1.0}
runs = collections.defaultdict(lambda: collections.defaultdict(list))
for line in open(sys.argv[1]):
    side, name, value, u = line.split()
    runs[name][side].append(float(value) * unit[u])
print(f"{'benchmark':22s} {'before':>12s} {'after':>12s}  after/before")
for name, sides in runs.items():
    b, a = statistics.median(sides["before"]), statistics.median(sides["after"])
    print(f"{name:22s} {b * 1e9:9.1f} ns {a * 1e9:9.1f} ns  {a / b:.3f}")
PY
