"""configs/effort/ (issue 16): each file is its configs/ profile with only the effort keys
changed, loads as an effort-mode profile, and is what scripts/effort_profiles.py writes."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

try:
    import tomllib
except ImportError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

import vmgrasp

ROOT = Path(__file__).resolve().parents[3]


def _script():
    spec = importlib.util.spec_from_file_location("effort_profiles", ROOT / "scripts" / "effort_profiles.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _flat(doc, prefix=""):
    out = {}
    for k, v in doc.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


@pytest.mark.parametrize("grasp", ["medium-wrap", "power-sphere", "lateral-pinch"])
def test_an_effort_profile_is_its_base_with_the_effort_keys(grasp):
    script = _script()
    name = f"object-centric_{grasp}.toml"
    path = ROOT / "configs" / "effort" / name
    text = path.read_text()
    assert text == script.effort_profile(name), "stale: run python3 scripts/effort_profiles.py"
    base = _flat(tomllib.loads((ROOT / "configs" / name).read_text()))
    mine = _flat(tomllib.loads(text))
    changed = {k for k in set(base) | set(mine) if base.get(k) != mine.get(k)}
    assert changed == set(script.EFFORT_KEYS)
    assert all(mine[k] == v for k, v in script.EFFORT_KEYS.items())
    profile = vmgrasp.Profile.load(path)
    assert profile.actuation == "effort"
    assert profile.tick_s == pytest.approx(0.002)
    assert profile.controller(None).actuation == "effort"
