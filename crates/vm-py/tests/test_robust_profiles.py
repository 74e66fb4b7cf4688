"""configs/robust-worst/ and configs/robust-mean/ (issue 17, deliverable 5): each exported
profile is what `python -m vmgrasp.study export` writes from the committed study results (every
key; the header's date aside; `--validated` where the results hold a validation), and it loads."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

import pytest

import vmgrasp

ROOT = Path(__file__).resolve().parents[3]


# Per objective, the grasps whose robust optimisation has run to its budget (the others' study
# files are in studies/, not yet run: REPORT.md "Parameter studies").
DONE = {
    "worst": ["power-sphere", "medium-wrap", "lateral-pinch"],
    "mean": ["power-sphere", "medium-wrap", "lateral-pinch"],
}
CASES = [(objective, grasp) for objective, grasps in DONE.items() for grasp in grasps]


@pytest.mark.parametrize("objective,grasp", CASES, ids=[f"{o}-{g}" for o, g in CASES])
def test_the_robust_profile_is_the_studys_best_point(tmp_path, objective, grasp):
    committed = ROOT / "configs" / f"robust-{objective}" / f"object-centric_{grasp}.toml"
    results = ROOT / "studies" / "results" / f"robust-{objective}_{grasp}"
    out = tmp_path / "exported.toml"
    # a study validated on fresh draws (`validate`) is exported by those scores
    validated = ["--validated"] if (results / "validation.csv").is_file() else []
    subprocess.run([sys.executable, "-m", "vmgrasp.study", "export", str(results), "--out", str(out), *validated], check=True, capture_output=True)
    assert tomllib.loads(committed.read_text()) == tomllib.loads(out.read_text())
    header = [line for line in committed.read_text().splitlines() if line.startswith("#")][:5]
    assert f"robust-{objective}_{grasp}" in header[0] and f"{objective} score" in header[1]
    profile = vmgrasp.Profile.load(committed)
    assert profile.controller_kind == f"object-centric {grasp}"


@pytest.mark.parametrize("objective", sorted(DONE))
def test_every_committed_robust_profile_is_checked(objective):
    committed = sorted(p.stem for p in (ROOT / "configs" / f"robust-{objective}").glob("*.toml"))
    assert committed == sorted(f"object-centric_{g}" for g in DONE[objective])
