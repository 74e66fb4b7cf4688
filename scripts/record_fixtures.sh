#!/usr/bin/env bash
# Re-records the replay fixtures in tests/fixtures/: for each of the seven controllers
# (configs/<strategy>_<grasp>.toml), `hand-daemon run --hand ros2 --record` drives
# `hand-daemon fake-hand` over real DDS on loopback (each pair in its own domain id) for a
# few seconds, then `hand-daemon replay --verify` checks the new file.
#
# Run it on purpose only, when a change of the controllers' numerics is intended: the test
# crates/hand-daemon/tests/fixtures_replay.rs replays every fixture and fails on any
# difference bit for bit.
#
#   scripts/record_fixtures.sh [SECONDS]     (default 4.5 s of control ticks per fixture)
set -euo pipefail
cd "$(dirname "$0")/.."
duration="${1:-4.5}"
cargo build -p hand-daemon --locked
bin=target/debug/hand-daemon
out=tests/fixtures
mkdir -p "$out"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
domain=150
for profile in configs/*_*.toml; do
    name=$(basename "$profile" .toml)
    domain=$((domain + 1))
    printf '[ros2]\ndomain_id = %d\n' "$domain" > "$tmp/daemon.toml"
    "$bin" fake-hand --domain-id "$domain" --duration 60 --json > "$tmp/fake-$name.json" &
    fake=$!
    "$bin" run --profile "$profile" --hand ros2 --config "$tmp/daemon.toml" --duration "$duration" \
        --record "$out/$name.mcap" --quiet --no-shm --json > "$tmp/run-$name.json"
    kill -INT "$fake"
    wait "$fake" || true
    phase=$(python3 -c 'import json,sys; s=json.load(open(sys.argv[1])); print(s["phase"], s["recording"]["dropped_state_records"] + s["recording"]["dropped_joint_states"] + s["recording"]["dropped_outputs"])' "$tmp/run-$name.json")
    "$bin" replay "$out/$name.mcap" --verify > /dev/null
    echo "$name: $(stat -c %s "$out/$name.mcap") bytes, phase/dropped: $phase, replay identical"
done
