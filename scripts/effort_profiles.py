#!/usr/bin/env python3
"""Writes configs/effort/<strategy>_<grasp>.toml: the object-centric profiles of configs/ driving
the hand by effort (issue 16), with only these keys changed (EFFORT_KEYS; the rest is the
configs/ file, comments included). Run after changing a configs/ profile:
    python3 scripts/effort_profiles.py
crates/vm-py/tests/test_effort_profiles.py checks the files are what this writes."""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "crates/vm-py/python"))

from vmgrasp.study.profile_edit import set_values  # noqa: E402

#: Effort mode at a 2 ms tick: at 8 ms the sampled coupling chatters above ≈ 10 N·m/rad
#: (vm-grasp's defaults: 5), at 2 ms 20 N·m/rad (about Shadow's own 1 kHz position loop, 11 on a
#: finger J3, 15 on a J4) holds with margin; 3 sub-steps of 0.67 ms (the thesis: 0.8 ms).
EFFORT_KEYS = {
    "timing.tick_s": 0.002,
    "timing.substeps": 3,
    "actuation.mode": "effort",
    "actuation.coupling_stiffness": 20.0,
    "actuation.coupling_damping": 0.05,
}
GRASPS = ("medium-wrap", "power-sphere", "lateral-pinch")
HEADER = (
    "# Effort mode (issue 16): configs/{name} with [timing] tick_s = 0.002, substeps = 3 and\n"
    "# [actuation] mode = \"effort\", coupling_stiffness = 20, coupling_damping = 0.05; everything\n"
    "# else as there. Written by scripts/effort_profiles.py (do not edit by hand). Run:\n"
    "#   hand-daemon sim --profile configs/effort/{name}\n"
    "#   python -m vmgrasp.testbed.bench --strategy object-centric --actuation effort --profiles configs/effort\n"
)


def effort_profile(name: str) -> str:
    """The text of configs/effort/<name> from configs/<name>."""
    text = set_values((ROOT / "configs" / name).read_text(), EFFORT_KEYS)
    # the timing lines' comments describe the thesis' 8 ms tick: say what these are
    text = re.sub(r"^(tick_s = \S+\s+)#.*$", r"\1# s per control tick (effort mode: 500 Hz)", text, flags=re.M)
    text = re.sub(r"^(substeps = \S+\s+)#.*$", r"\1# integration sub-steps per tick (0.67 ms each)", text, flags=re.M)
    return HEADER.format(name=name) + text


def main() -> int:
    out = ROOT / "configs" / "effort"
    out.mkdir(exist_ok=True)
    for g in GRASPS:
        name = f"object-centric_{g}.toml"
        (out / name).write_text(effort_profile(name))
        print(f"wrote {out / name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
