"""configs/robust-worst/ (issue 17, deliverable 5): each exported profile is what
`python -m vmgrasp.study export` writes from the committed study results (every key; the header's
date aside), and it loads."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

import vmgrasp

ROOT = Path(__file__).resolve().parents[3]


def test_the_robust_power_sphere_profile_is_the_studys_best_point(tmp_path):
    committed = ROOT / "configs" / "robust-worst" / "object-centric_power-sphere.toml"
    results = ROOT / "studies" / "results" / "robust-worst_power-sphere"
    out = tmp_path / "exported.toml"
    subprocess.run([sys.executable, "-m", "vmgrasp.study", "export", str(results), "--out", str(out)], check=True, capture_output=True)
    assert tomllib.loads(committed.read_text()) == tomllib.loads(out.read_text())
    header = [line for line in committed.read_text().splitlines() if line.startswith("#")][:5]
    assert "robust-worst_power-sphere" in header[0] and "worst score" in header[1]
    profile = vmgrasp.Profile.load(committed)
    assert profile.controller_kind == "object-centric power-sphere"
