"""scripts/module_graph.py, the layering check of the test command's lint step: it finds a
cycle through `crate::` and `super::` paths, leaves test code out, honours `--allow`, and the
workspace's crates pass it as the lint step runs it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
SCRIPT = ROOT / "scripts" / "module_graph.py"


def _crate(tmp_path: Path, files: dict[str, str]) -> Path:
    src = tmp_path / "mycrate" / "src"
    for name, text in files.items():
        path = src / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return src


def _check(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), "--check", *args], capture_output=True, text=True)


def test_a_crate_path_cycle_fails_the_check(tmp_path):
    src = _crate(tmp_path, {"lib.rs": "mod a; mod b;", "a.rs": "use crate::b::X;", "b.rs": "use crate::{a::Y, c};"})
    result = _check(str(src))
    assert result.returncode == 1
    assert "['a', 'b']" in result.stdout
    assert "mycrate has a module cycle" in result.stderr


def test_super_paths_that_reach_the_root_count(tmp_path):
    # b/inner.rs is module b::inner: `super::super::a` is the top-level a, `super::c` is b::c.
    src = _crate(
        tmp_path,
        {"lib.rs": "", "a.rs": "use crate::b::inner;", "b/mod.rs": "mod inner; mod c;", "b/inner.rs": "use super::super::a::Z;\nuse super::c::W;"},
    )
    assert _check(str(src)).returncode == 1
    src_ok = _crate(tmp_path / "ok", {"lib.rs": "", "a.rs": "use crate::b::inner;", "b/mod.rs": "mod inner; mod c;", "b/inner.rs": "use super::c::W;"})
    assert _check(str(src_ok)).returncode == 0


def test_test_code_and_comments_are_left_out(tmp_path):
    src = _crate(
        tmp_path,
        {
            "lib.rs": "",
            "a.rs": "use crate::b::X;",
            "b/mod.rs": "// see crate::a::Y\npub struct X;\n#[cfg(test)]\nmod tests { use crate::a::Y; }",
            "b/tests.rs": "use crate::a::Y;",
        },
    )
    assert _check(str(src)).returncode == 0


def test_an_allowed_cycle_passes_and_only_that_one(tmp_path):
    src = _crate(tmp_path, {"lib.rs": "", "a.rs": "use crate::b::X;", "b.rs": "use crate::a::Y;"})
    assert _check(str(src), "--allow", "mycrate:b,a").returncode == 0
    assert _check(str(src), "--allow", "mycrate:a,c").returncode == 1
    assert _check(str(src), "--allow", "othercrate:a,b").returncode == 1


def test_the_workspace_passes_as_the_lint_step_runs_it():
    crates = sorted(str(p) for p in (ROOT / "crates").glob("*/src"))
    result = _check(*crates, "--allow", "vm-core:data,kinematics")
    assert result.returncode == 0, result.stdout + result.stderr
