#!/usr/bin/env bash
# Solver benchmarks in one command: vm-core (criterion) and Pinocchio on the same Shadow hand URDF,
# then the ratios ours / Pinocchio. See BENCHMARKS.md.
#
#   scripts/bench.sh                 # everything (about 2 minutes, more on a first build)
#   PIN_HARNESS=python scripts/bench.sh   # Pinocchio through its Python bindings only
#
# Needs PyPI `pin` (pip install pin); the C++ Pinocchio harness also needs
# `apt-get install libeigen3-dev liburdfdom-headers-dev` (otherwise the Python harness is used).
set -euo pipefail
cd "$(dirname "$0")/.."

out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

echo "== machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')"
echo "== load average before: $(cut -d' ' -f1-3 /proc/loadavg)"

echo "== cargo bench -p vm-core --bench solver"
cargo bench -p vm-core --bench solver 2>&1 | tee "$out/rust.txt" | grep -E '^(check|figure|detail):|time:|^[a-z_]+ +time:|panicked|error' || true
if ! grep -q '^figure: c ' "$out/rust.txt"; then
    echo "bench.sh: the Rust benchmark did not report all figures" >&2
    tail -40 "$out/rust.txt" >&2
    exit 1
fi

echo "== python3 scripts/bench_pinocchio.py"
if ! python3 -c 'import pinocchio' 2>/dev/null; then
    echo "bench.sh: Pinocchio is not installed (pip install pin); no ratios" >&2
    exit 1
fi
python3 scripts/bench_pinocchio.py --harness "${PIN_HARNESS:-auto}" | tee "$out/pin.txt"
echo "== load average after: $(cut -d' ' -f1-3 /proc/loadavg)"

python3 - "$out/rust.txt" "$out/pin.txt" <<'EOF'
import re, sys

def read(path, pattern):
    values = {}
    for line in open(path):
        m = re.match(pattern, line.strip())
        if m:
            values[m.group(1)] = float(m.group(2))
    return values

ours = read(sys.argv[1], r"^(?:figure|detail): (\S+) ([0-9.eE+-]+) us$")
pin = read(sys.argv[2], r"^pinocchio: (\S+) ([0-9.eE+-]+) us$")
harness = next((l.split()[1] for l in open(sys.argv[2]) if l.startswith("pinocchio-harness:")), "?")
targets = {"a": 2.5, "b": 2.0, "c": 10.0}

print(f"== ratios ours / Pinocchio ({harness} harness), medians measured in this command")
rows = [
    ("a", "jacobians15", "(a) FK + 15 frame Jacobians  vs  computeJointJacobians + 15 getFrameJacobian"),
    ("a_fk_only", "fk", "    FK alone (ours: poses, twists, accelerations)  vs  FK + frame placements"),
    ("a_fk_only", "fk_qva", "    FK alone  vs  FK(q, v, a) + frame placements"),
    ("b", "crba_cholesky", "(b) mass matrix + LDL factor + solve  vs  CRBA + Cholesky"),
    ("b", "crba_cholesky_solve", "    mass matrix + LDL factor + solve  vs  CRBA + Cholesky + solve"),
    ("b_mass_only", "crba", "    mass matrix alone  vs  CRBA"),
    ("b_mass_dense", "crba_cholesky", "    dense-Cholesky variant  vs  CRBA + Cholesky"),
]
for o, p, label in rows:
    if o in ours and p in pin:
        print(f"ratio: {o}/{p} {ours[o] / pin[p]:.2f}   {label}: {ours[o]:.3f} / {pin[p]:.3f} us")
if "b" in ours and "b_mass_dense" in ours:
    print(f"ratio: b_mass_dense/b {ours['b_mass_dense'] / ours['b']:.2f}   dense Cholesky / sparse LDL")
for f, t in targets.items():
    if f in ours:
        verdict = "met" if ours[f] <= t else f"MISSED by {ours[f] / t:.2f}x"
        print(f"target: {f} {ours[f]:.3f} us <= {t} us: {verdict}")
EOF
