"""Controllers: step, accessors, argument checks (length, shape, dtype, finiteness)."""

import numpy as np
import pytest

import vmgrasp
from conftest import CONFIGS, PROFILES


@pytest.fixture(scope="module")
def wrap():
    return vmgrasp.Controller(CONFIGS / "object-centric_medium-wrap.toml")


def test_names_and_shapes(wrap):
    assert wrap.joint_names == vmgrasp.joint_names()
    assert len(wrap.joint_names) == vmgrasp.N_JOINTS == 24
    assert wrap.actuator_names == vmgrasp.actuator_names()
    assert len(wrap.actuator_names) == vmgrasp.N_ACTUATORS == 20
    assert wrap.actuator_names[:3] == ["rh_WRJ1", "rh_WRJ2", "rh_FFJ0"]
    assert len(wrap.actuator_limits) == 20
    assert wrap.kind == "object-centric medium-wrap"
    assert wrap.tick_s == pytest.approx(0.008)
    assert wrap.pre_shape.shape == (24,)
    assert wrap.virtual_q.shape == (24,) and wrap.virtual_qd.shape == (24,)
    assert wrap.virtual_state.size > 24  # the contact points' dofs too
    assert wrap.object["kind"] == "cylinder"
    assert np.asarray(wrap.object["rotation"]).shape == (3, 3)


def test_every_profile_steps():
    for path in PROFILES:
        c = vmgrasp.Profile.load(path).controller()
        q = c.pre_shape
        for k in range(3):
            cmd = c.step(k * c.tick_s, q)
            assert cmd.shape == (20,) and cmd.dtype == np.float64
            assert np.all(np.isfinite(cmd))
        assert np.isfinite(c.energy)
        assert set(c.energy_terms) == {"kinetic", "potential", "total", "dissipated_power"}


def test_first_step_matches_the_simulation():
    """The simulation's first tick is a controller step from the pre-shape at rest."""
    profile = vmgrasp.Profile.load(CONFIGS / "hand-centric_power-sphere.toml")
    c = profile.controller()
    sim = vmgrasp.simulate(profile, duration=0.1)
    cmd = c.step(sim.time[0], c.pre_shape, np.zeros(24))
    np.testing.assert_array_equal(cmd, sim.commands[0])
    np.testing.assert_array_equal(c.virtual_q, sim.q[0])
    assert c.energy == sim.energy[0]


def test_step_accepts_lists_and_out(wrap):
    q = list(wrap.pre_shape)
    out = np.empty(20)
    r = wrap.step(0.0, q, [0.0] * 24, out=out)
    assert r is out
    np.testing.assert_array_equal(out, wrap.commands())


def test_wrong_length_is_a_value_error(wrap):
    with pytest.raises(ValueError, match=r"q_measured: expected 24 values, got 23"):
        wrap.step(0.0, np.zeros(23))
    with pytest.raises(ValueError, match=r"qd_measured: expected 24 values, got 25"):
        wrap.step(0.0, np.zeros(24), np.zeros(25))
    with pytest.raises(ValueError, match=r"out: expected 20"):
        wrap.step(0.0, np.zeros(24), out=np.zeros(19))


def test_wrong_shape_and_dtype(wrap):
    with pytest.raises(ValueError, match=r"1-D array, got shape \[4, 6\]"):
        wrap.step(0.0, np.zeros((4, 6)))
    with pytest.raises(TypeError, match="float64, got int64"):
        wrap.step(0.0, np.zeros(24, dtype=np.int64))
    with pytest.raises(TypeError, match="float64, got float32"):
        wrap.step(0.0, np.zeros(24, dtype=np.float32))
    with pytest.raises(TypeError):
        wrap.step(0.0, "not an array")
    with pytest.raises(TypeError):
        wrap.step(0.0, None)
    with pytest.raises(TypeError):
        wrap.step(0.0, np.zeros(24), out=np.zeros(20, dtype=np.float32))


def test_non_finite_inputs(wrap):
    q = wrap.pre_shape.copy()
    q[5] = np.nan
    with pytest.raises(ValueError, match=r"q_measured\[5\] is not finite"):
        wrap.step(0.0, q)
    with pytest.raises(ValueError, match="t is not finite"):
        wrap.step(float("inf"), wrap.pre_shape)


def test_strided_input_is_read_correctly():
    c1 = vmgrasp.Controller(CONFIGS / "hand-centric_lateral-pinch.toml")
    c2 = vmgrasp.Controller(CONFIGS / "hand-centric_lateral-pinch.toml")
    q = c1.pre_shape
    strided = np.zeros(48)
    strided[::2] = q
    np.testing.assert_array_equal(c1.step(0.0, q), c2.step(0.0, strided[::2]))


def test_object_override_and_set_object():
    p = vmgrasp.Profile.load(CONFIGS / "object-centric_power-sphere.toml")
    c = vmgrasp.Controller(p, object="sphere:radius=0.05")
    assert c.object["radius"] == 0.05
    c2 = p.controller("sphere:radius=0.03,position=0/-0.06/0.33")
    assert c2.object["position"] == pytest.approx([0.0, -0.06, 0.33])
    c.set_object("sphere:radius=0.045")
    assert c.object["radius"] == 0.045
    with pytest.raises(vmgrasp.ObjectError, match="sphere"):
        c.set_object("cylinder:radius=0.03,half_length=0.1")
    with pytest.raises(vmgrasp.ObjectError):
        vmgrasp.Controller(p, object="cylinder:radius=0.03,half_length=0.1")
    assert c.min_barrier_distance is not None
    names = [n for n, _ in c.clearances()]
    assert len(names) > 0


def test_hand_centric_has_no_object():
    c = vmgrasp.Controller(CONFIGS / "hand-centric_medium-wrap.toml")
    assert c.object is None and c.min_barrier_distance is None
    with pytest.raises(vmgrasp.ObjectError, match="no object model"):
        c.set_object("cylinder:radius=0.03,half_length=0.1")


def test_reset_frame_and_coordinate():
    c = vmgrasp.Controller(CONFIGS / "hand-centric_power-sphere.toml")
    posture = np.zeros(24)
    posture[3] = 0.7
    c.reset_to(posture)
    np.testing.assert_array_equal(c.virtual_q, posture)
    np.testing.assert_array_equal(c.virtual_qd, np.zeros(24))
    p = c.frame_position("rh_fftip")
    assert p.shape == (3,) and np.all(np.isfinite(p))
    with pytest.raises(vmgrasp.ModelError, match="unknown frame 'rh_nosuch'"):
        c.frame_position("rh_nosuch")
    with pytest.raises(vmgrasp.ModelError, match="coordinate"):
        c.coordinate("no such coordinate")
    with pytest.raises(ValueError):
        c.reset_to(np.zeros(3))
