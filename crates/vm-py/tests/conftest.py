"""Shared fixtures of the vmgrasp tests: the repository root, the profiles, the hand-daemon
binary (for comparing `simulate` with `hand-daemon sim --json`)."""

import json
import os
import pathlib
import shutil
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]
CONFIGS = REPO / "configs"
URDF = REPO / "urdf" / "shadow_hand_right.urdf"
PROFILES = sorted(p for p in CONFIGS.glob("*_*.toml"))


def _target_dir() -> pathlib.Path:
    env = os.environ.get("CARGO_TARGET_DIR")
    if env:
        return pathlib.Path(env) if os.path.isabs(env) else REPO / env
    if shutil.which("cargo"):
        try:
            out = subprocess.run(
                ["cargo", "metadata", "--format-version", "1", "--no-deps", "--offline"],
                cwd=REPO, capture_output=True, text=True, timeout=60, check=True,
            )
            return pathlib.Path(json.loads(out.stdout)["target_directory"])
        except (subprocess.SubprocessError, OSError, ValueError, KeyError):
            pass
    return REPO / "target"


def find_hand_daemon():
    """The hand-daemon binary: $VMGRASP_HAND_DAEMON, else the newest of the cargo target
    directory's debug/release builds (scripts/test.sh builds target/debug/hand-daemon)."""
    env = os.environ.get("VMGRASP_HAND_DAEMON")
    if env:
        return pathlib.Path(env)
    target = _target_dir()
    candidates = [target / p / "hand-daemon" for p in ("debug", "release")]
    found = [c for c in candidates if c.is_file() and os.access(c, os.X_OK)]
    return max(found, key=lambda c: c.stat().st_mtime) if found else None


@pytest.fixture(scope="session")
def hand_daemon():
    binary = find_hand_daemon()
    if binary is None:
        message = "hand-daemon is not built (cargo build -p hand-daemon) and VMGRASP_HAND_DAEMON is unset"
        # scripts/test.sh sets VMGRASP_REQUIRE_DAEMON=1: there a missing binary is a failure.
        if os.environ.get("VMGRASP_REQUIRE_DAEMON") == "1":
            pytest.fail(message)
        pytest.skip(message)
    return binary


def run_sim_json(binary, *args):
    out = subprocess.run(
        [str(binary), "sim", *map(str, args), "--json"],
        cwd=REPO, capture_output=True, text=True, timeout=600,
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)
