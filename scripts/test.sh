#!/usr/bin/env bash
# The project's test command: everything the README promises, on a fresh machine.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
PYTHON=${PYTHON:-python3}
cargo build --workspace --all-targets --locked
log=$(mktemp)
pylog=$(mktemp)
trap 'rm -f "$log" "$pylog"' EXIT
status=0
# --no-fail-fast: a failing test binary does not hide the ones after it (the counts below are
# then of every test).
cargo test --workspace --locked --no-fail-fast 2>&1 | tee "$log" || status=$?
# The Python package (release build of crates/vm-py, installed into $PYTHON's environment) and
# its tests. They compare with target/debug/hand-daemon and the pinch example built above.
pystatus=0
if "$PYTHON" -m pip install --quiet --no-build-isolation ./crates/vm-py; then
    VMGRASP_REQUIRE_DAEMON=1 VMGRASP_HAND_DAEMON="$(pwd)/target/debug/hand-daemon" MPLBACKEND=Agg \
        "$PYTHON" -m pytest crates/vm-py/tests -p no:cacheprovider 2>&1 | tee "$pylog" || pystatus=$?
else
    pystatus=$?
    echo "test.sh: pip install ./crates/vm-py failed" | tee "$pylog"
    echo "1 failed" >>"$pylog"
fi
[ "$status" -ne 0 ] || status=$pystatus
# Lint: the code style the README's "Style" holds the project to; unformatted code or a clippy
# warning fails the run (after the tests, so their counts are always there).
fmt=ok
cargo fmt --all -- --check || fmt=FAILED
clippy=ok
cargo clippy --workspace --all-targets --locked -- -D warnings || clippy=FAILED
# The API docs: every intra-doc link resolves (rustdoc's warnings are errors).
doc=ok
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --workspace --locked --quiet || doc=FAILED
# The layers: no crate's modules use each other in a circle (scripts/module_graph.py; ARCHITECTURE.md
# "Crates and layers"). The one cycle kept on purpose: vm-core's `Data::new` runs the forward
# kinematics once so that a new workspace is consistent, and the kinematics writes `Data`.
layers=ok
"$PYTHON" scripts/module_graph.py --check crates/*/src --allow vm-core:data,kinematics || layers=FAILED
if [ "$fmt$clippy$doc$layers" != okokokok ] && [ "$status" -eq 0 ]; then status=1; fi
# One closing line for the whole run: cargo prints one `test result:` line per test binary
# (the last often a doc-test binary with nothing in it), pytest one summary line.
awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($(i) ~ /^passed;?$/) p += $(i-1); if ($(i) ~ /^failed;?$/) f += $(i-1) } }
     END { printf "%d %d\n", p, f }' "$log" >"$log.counts"
read -r cp cf <"$log.counts"
rm -f "$log.counts"
pyline=$(grep -E '^(=+ )?.*[0-9]+ (passed|failed|error)' "$pylog" | tail -1 || true)
pp=$(echo "$pyline" | grep -oE '[0-9]+ passed' | grep -oE '[0-9]+' || echo 0)
pf=$(echo "$pyline" | grep -oE '[0-9]+ failed' | grep -oE '[0-9]+' || echo 0)
pe=$(echo "$pyline" | grep -oE '[0-9]+ errors?' | grep -oE '[0-9]+' || echo 0)
# A pytest run that failed without a summary line (it crashed) counts as one failure.
if [ "$pystatus" -ne 0 ] && [ $((pf + pe)) -eq 0 ]; then pe=1; fi
echo "cargo: $cp passed, $cf failed; pytest: $pp passed, $((pf + pe)) failed"
echo "lint: cargo fmt --check $fmt, cargo clippy -D warnings $clippy, cargo doc -D warnings $doc, module layers $layers"
echo "tests: $((cp + pp)) passed, $((cf + pf + pe)) failed"
exit "$status"
