"""Profiles: loading, validation errors (file and key, as the Rust errors), objects."""

import pytest

import vmgrasp
from conftest import CONFIGS, PROFILES


def test_every_project_profile_loads():
    assert len(PROFILES) == 7
    kinds = set()
    for path in PROFILES:
        p = vmgrasp.Profile.load(path)
        assert p.path == str(path)
        assert f"{p.strategy}_{p.grasp}.toml" == path.name
        assert p.tick_s == pytest.approx(0.008)
        assert p.substeps == 10
        assert p.integrator in ("explicit-euler", "semi-implicit-euler", "rk4")
        assert p.natural_duration > 0
        kinds.add(p.controller_kind)
        vmgrasp.Profile.validate(path)
    assert len(kinds) == 7


def test_object_section():
    p = vmgrasp.Profile.load(CONFIGS / "object-centric_medium-wrap.toml")
    o = p.object
    assert o["kind"] == "cylinder" and o["radius"] > 0 and o["half_length"] > 0
    assert o["position"] is None
    q = p.with_object("cylinder:radius=0.035,half_length=0.1,position=0/-0.05/0.33,rpy=0/0/0.1")
    assert q.object["radius"] == 0.035
    assert q.object["position"] == [0.0, -0.05, 0.33]
    assert q.object["rpy"] == [0.0, 0.0, 0.1]
    assert p.object["radius"] != 0.035  # unchanged


def test_negative_value_names_file_and_key(tmp_path):
    text = (CONFIGS / "object-centric_medium-wrap.toml").read_text()
    bad = tmp_path / "negative-stiffness.toml"
    bad.write_text(text.replace("base_stiffness = 0.05", "base_stiffness = -0.05"))
    with pytest.raises(vmgrasp.ProfileError) as e:
        vmgrasp.Profile.load(bad)
    assert "negative-stiffness.toml" in str(e.value)
    assert "parameters.base_stiffness" in str(e.value)
    with pytest.raises(vmgrasp.ProfileError, match="parameters.base_stiffness"):
        vmgrasp.Profile.validate(bad)


def test_unknown_key_names_file_and_key(tmp_path):
    typo = tmp_path / "typo.toml"
    typo.write_text('[controller]\nstrategy = "hand-centric"\ngrasp = "power-sphere"\n[parameters]\nstifness = 0.01\n')
    with pytest.raises(vmgrasp.ProfileError) as e:
        vmgrasp.Profile.load(typo)
    assert "typo.toml" in str(e.value) and "parameters.stifness" in str(e.value)
    # The same check from text, named as asked.
    with pytest.raises(vmgrasp.ProfileError, match=r"^mine\.toml: parameters\.stifness"):
        vmgrasp.Profile.parse(typo.read_text(), "mine.toml")


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(vmgrasp.ProfileError, match="no-such.toml"):
        vmgrasp.Profile.load(CONFIGS / "no-such.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text("[controller\n")
    with pytest.raises(vmgrasp.ProfileError, match="broken.toml"):
        vmgrasp.Profile.load(broken)
    with pytest.raises(vmgrasp.ProfileError, match="controller.grasp"):
        vmgrasp.Profile.parse('[controller]\nstrategy = "hand-centric"\ngrasp = "fist"\n')


def test_errors_are_value_errors():
    assert issubclass(vmgrasp.ProfileError, vmgrasp.VmGraspError)
    assert issubclass(vmgrasp.ObjectError, vmgrasp.VmGraspError)
    assert issubclass(vmgrasp.ModelError, vmgrasp.VmGraspError)
    assert issubclass(vmgrasp.VmGraspError, ValueError)
    with pytest.raises(TypeError):
        vmgrasp.Profile.load(3.5)


@pytest.mark.parametrize(
    "spec, field",
    [
        ("sphere:radius=-0.04", "radius"),
        ("cylinder:radius=0.03", "half_length"),
        ("cylinder:radius=0.03,half_length=0.1,colour=red", "colour"),
        ("box:half_extents=0.01/0.02", "half_extents"),
        ("cone:radius=0.03", "shape"),
        ("sphere:radius=0.04,position=0/0", "position"),
        ("sphere", "expected SHAPE"),
    ],
)
def test_bad_object_specs_name_the_field(spec, field):
    with pytest.raises(vmgrasp.ObjectError, match=field):
        vmgrasp.parse_object(spec)
    p = vmgrasp.Profile.load(CONFIGS / "object-centric_medium-wrap.toml")
    with pytest.raises(vmgrasp.ObjectError, match=field):
        p.with_object(spec)


def test_parse_object():
    o = vmgrasp.parse_object("box:half_extents=0.015/0.065/0.05,position=0.01/-0.06/0.3")
    assert o == {"kind": "box", "half_extents": [0.015, 0.065, 0.05], "position": [0.01, -0.06, 0.3], "rpy": None}


def test_wrong_primitive_and_auto():
    p = vmgrasp.Profile.load(CONFIGS / "object-centric_medium-wrap.toml")
    with pytest.raises(vmgrasp.ObjectError, match="auto=True"):
        p.with_object("sphere:radius=0.04")
    a = p.auto_grasp("sphere:radius=0.04")
    assert a.controller_kind == "object-centric power-sphere"
    with pytest.raises(vmgrasp.ObjectError, match="--object"):
        vmgrasp.Profile.load(CONFIGS / "hand-centric_medium-wrap.toml").auto_grasp()
