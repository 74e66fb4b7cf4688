"""Effort mode from Python (issue 16): Profile.actuation, Controller.actuation, efforts (N·m),
set_gravity; position mode's efforts are zeros."""

import numpy as np
import pytest

import vmgrasp
from conftest import CONFIGS

EFFORT = '\n[actuation]\nmode = "effort"\ncoupling_stiffness = 0.8\n'


def _profile(name, extra=""):
    path = CONFIGS / f"{name}.toml"
    return vmgrasp.Profile.parse(path.read_text() + extra, str(path))


def test_position_mode_is_the_default_and_has_zero_efforts():
    p = vmgrasp.Profile.load(CONFIGS / "hand-centric_power-sphere.toml")
    assert p.actuation == "position"
    c = p.controller()
    assert c.actuation == "position"
    c.step(0.0, c.pre_shape)
    e = c.efforts()
    assert e.shape == (20,) and e.dtype == np.float64
    assert np.all(e == 0.0)


def test_efforts_are_the_coupling_torques():
    p = _profile("hand-centric_power-sphere", EFFORT)
    assert p.actuation == "effort"
    c = p.controller()
    assert c.actuation == "effort"
    q = np.asarray(c.pre_shape).copy()
    c.reset_to(q)
    names = c.actuator_names
    ffj3 = c.joint_names.index("rh_FFJ3")
    q[ffj3] -= 0.1  # the real FFJ3 lags the virtual one by 0.1 rad
    c.step(0.0, q)
    out = np.full(20, np.nan)
    e = c.efforts(out=out)
    assert e is out
    # the spring pulls the real joint toward the virtual one: k·0.1 N·m at the first sub-step
    # (the 10 sub-steps of the tick move the virtual joint a little)
    assert e[names.index("rh_FFJ3")] == pytest.approx(0.08, rel=0.05)
    with pytest.raises(ValueError):
        c.efforts(out=np.zeros(19))


def test_gravity_compensation_and_set_gravity():
    p = _profile("hand-centric_power-sphere", EFFORT + "gravity_compensation = true\n")
    c = p.controller()
    q = np.asarray(c.pre_shape).copy()
    c.reset_to(q)
    c.step(0.0, q)
    before = c.efforts()
    assert np.abs(before).max() > 0.02  # the wrist holds the upright hand (≈ 0.045 N·m on WRJ2)
    c.set_gravity([0.0, 0.0, 0.0])
    c.reset_to(q)
    c.step(0.0, q)
    assert np.abs(c.efforts()).max() < np.abs(before).max()
    with pytest.raises(ValueError):
        c.set_gravity([0.0, 1.0])


def test_bad_actuation_is_refused_by_key():
    with pytest.raises(vmgrasp.ProfileError, match="actuation.mechanism_scale"):
        _profile("hand-centric_power-sphere", EFFORT + "mechanism_scale = -1.0\n")
