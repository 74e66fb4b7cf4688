"""Where the object sits in the hand: the object-centric controllers' placement policy.

A Python mirror of vm-grasp's ``placement`` functions (oc_medium_wrap, oc_power_sphere,
oc_lateral_pinch) at their default parameters, positions in the hand's URDF frame (m). The
cylinder's tangent construction is linear in the radius; its constants were read off
``hand-daemon sim --profile configs/object-centric_medium-wrap.toml --object
cylinder:radius=R,half_length=0.1 --json`` (``object.position``) for R = 1.5 and 4 cm, and
:func:`placement_from_daemon` asks the daemon itself (the tests compare the two when the
binary is there). A compiled ``vmgrasp.Controller`` reports its own ``object.position``;
the protocol prefers that.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path
from typing import Dict, Optional, Tuple

from .objects import TestObject

# oc_medium_wrap defaults
FF_KNUCKLE_Z = 0.34201  # rh_ffknuckle z at the pre-shape (0.21301 + 0.034 + 0.095)
CYL_SMALL_RADIUS = 0.015
CYL_SMALL_OFFSET = 0.007
CYL_SMALL_Y = -0.03
CYL_Z_AT_SMALL = 0.3064514806745878  # tangent construction at r = 0.015
CYL_Z_SLOPE = (0.3392516777368063 - 0.3064514806745878) / 0.025
CYL_Y_OFFSET = -0.02  # y = −(r + 0.02)
# oc_power_sphere defaults
SPH_SMALL_RADIUS = 0.02
SPH_SMALL_Y = -0.11
SPH_GAP = 0.01  # placement_gap: the thesis notebook's (its code: 0.021; issue 13)
SPH_Z = 0.33
SPH_Z_LARGE = 0.35  # large_placement_height: balls of radius ≥ SPH_FADE_RADIUS (issue 13)
SPH_FADE_RADIUS = 0.0325  # thumb_fade_radius
# oc_lateral_pinch defaults
BOX_INDEX_FACE_X = 0.042
BOX_Y = -0.03
BOX_BOTTOM_Z = 0.32


def policy_position(model: Dict[str, object]) -> Tuple[float, float, float]:
    """The placement policy's object position (hand frame, m) for a told model."""
    kind = model["kind"]
    if kind == "cylinder":
        r = float(model["radius"])  # type: ignore[arg-type]
        if r < CYL_SMALL_RADIUS:
            return (0.0, CYL_SMALL_Y, FF_KNUCKLE_Z - r - CYL_SMALL_OFFSET)
        return (0.0, CYL_Y_OFFSET - r, CYL_Z_AT_SMALL + CYL_Z_SLOPE * (r - CYL_SMALL_RADIUS))
    if kind == "sphere":
        r = float(model["radius"])  # type: ignore[arg-type]
        y = SPH_SMALL_Y if r < SPH_SMALL_RADIUS else -r - SPH_GAP
        z = SPH_Z_LARGE if r >= max(SPH_SMALL_RADIUS, SPH_FADE_RADIUS) else SPH_Z
        return (0.0, y, z)
    if kind == "box":
        t, _, h = (float(v) for v in model["half_extents"])  # type: ignore[union-attr]
        return (BOX_INDEX_FACE_X + t, BOX_Y, BOX_BOTTOM_Z + h)
    raise ValueError(f"no placement policy for a {kind}")


GRASP_PROFILE = {
    "medium-wrap": "configs/object-centric_medium-wrap.toml",
    "power-sphere": "configs/object-centric_power-sphere.toml",
    "lateral-pinch": "configs/object-centric_lateral-pinch.toml",
}


def find_daemon() -> Optional[Path]:
    """``VMGRASP_HAND_DAEMON`` (as scripts/test.sh sets it) or ``HAND_DAEMON``, else the
    repository's ``target/release`` or ``target/debug`` build, else ``hand-daemon`` on PATH."""
    for var in ("VMGRASP_HAND_DAEMON", "HAND_DAEMON"):
        env = os.environ.get(var)
        if env:
            return Path(env)
    from .model import project_root

    for build in ("release", "debug"):
        p = project_root() / "target" / build / "hand-daemon"
        if p.is_file():
            return p
    w = shutil.which("hand-daemon")
    return Path(w) if w else None


def placement_from_daemon(obj: TestObject, daemon: Optional[Path] = None) -> Tuple[float, float, float]:
    """Asks ``hand-daemon sim --json`` (0.1 s of free motion) where its policy puts ``obj``."""
    from .model import project_root

    exe = daemon or find_daemon()
    if exe is None:
        raise FileNotFoundError("no hand-daemon binary (set HAND_DAEMON)")
    root = project_root()
    out = subprocess.run(
        [str(exe), "sim", "--profile", str(root / GRASP_PROFILE[obj.grasp]), "--object", obj.object_spec(), "--duration", "0.1", "--json"],
        check=True,
        capture_output=True,
        text=True,
        cwd=root,
        timeout=60,
    )
    pos = json.loads(out.stdout)["object"]["position"]
    return (float(pos[0]), float(pos[1]), float(pos[2]))
