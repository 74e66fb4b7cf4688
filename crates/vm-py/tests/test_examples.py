"""The examples: the pendulum plot (PNG) and the pinch rebuilt from vm-core's Rust example."""

import importlib.util
import io
import os
import subprocess
import sys

import pytest

from conftest import REPO, _target_dir

EXAMPLES = REPO / "crates" / "vm-py" / "examples"


def load(name):
    spec = importlib.util.spec_from_file_location(name, EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_pendulum_spring_writes_a_png(tmp_path):
    out = tmp_path / "plot.png"
    env = dict(os.environ, MPLBACKEND="Agg")
    r = subprocess.run([sys.executable, str(EXAMPLES / "pendulum_spring.py"), "--output", str(out), "--duration", "2"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    assert out.is_file() and out.stat().st_size > 1000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "final angle" in r.stdout


def test_pendulum_spring_settles_at_the_spring_equilibrium():
    ex = load("pendulum_spring")
    model = ex.build(damping=0.2)
    t, angle, height, energy, power = ex.simulate(model, duration=10.0)
    assert abs(angle[-1] - angle[-50]) < 1e-4  # settled
    assert energy[-1] < energy[0]
    assert min(power) >= 0.0


def rust_pinch_output():
    binary = _target_dir() / "debug" / "examples" / "pinch"
    if not binary.is_file():
        if os.environ.get("VMGRASP_REQUIRE_DAEMON") == "1":
            pytest.fail(f"{binary} is not built (cargo build --workspace --all-targets)")
        pytest.skip(f"{binary} is not built (cargo build -p vm-core --example pinch)")
    r = subprocess.run([str(binary)], capture_output=True, text=True, cwd=REPO, timeout=600)
    assert r.returncode == 0, r.stderr
    return r.stdout


def test_pinch_rebuilt_in_python_prints_what_the_rust_example_prints():
    ex = load("pinch")
    out = io.StringIO()
    data, final = ex.run(ex.build(), out=out)
    mine = out.getvalue().splitlines()
    # The virtual thumb closes on the index (the distance column falls).
    rows = [l.split() for l in mine[2:] if l.strip()[:1].isdigit() and "ticks" not in l]
    assert float(rows[-1][1]) < float(rows[0][1])
    rust = rust_pinch_output().splitlines()
    # Everything but the timing line is the same text: header, table, final joint angles.
    keep = lambda lines: [l for l in lines if "µs per sub-step" not in l]
    assert keep(mine) == keep(rust)
