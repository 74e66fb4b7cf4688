"""The low-level builder (mirroring vm-core): build, compile, step, kinematics, Jacobians."""

import numpy as np
import pytest

import vmgrasp
from vmgrasp import Component, Coordinate, Data, Joint, Mechanism, System
from conftest import URDF

TIPS = ["rh_fftip", "rh_mftip", "rh_rftip", "rh_lftip", "rh_thtip"]


def pendulum():
    # vm-core's doc example: a 1 kg point mass 0.5 m below a revolute joint about x.
    vm = Mechanism("pendulum", "world")
    vm.add_frame("link").add_joint("hinge", Joint.revolute("world", "link", (1.0, 0.0, 0.0)))
    vm.add_coordinate("bob", Coordinate.frame_point("link", (0.0, 0.0, -0.5)))
    vm.add_component("bob mass", Component.point_mass("bob", 1.0))
    return System.virtual_only("demo", vm)


def test_pendulum_swings_back():
    model = pendulum().compile()
    assert (model.n_robot_dof, model.n_virtual_dof, model.n_dof) == (0, 1, 1)
    data = Data(model)
    data.q = [0.1]
    for _ in range(100):
        vmgrasp.step(model, data)
    assert data.q[0] < 0.1
    assert data.time == pytest.approx(100 * 0.0008)
    vmgrasp.step(model, data, n=100)
    assert data.time == pytest.approx(200 * 0.0008)


def test_pendulum_period_and_energy():
    model = pendulum().compile(integrator="rk4", dt=1e-3, substeps=1)
    data = Data(model)
    data.q = [0.05]
    vmgrasp.forward_dynamics(model, data)
    e0 = data.energy["total"]
    # Small-angle period 2π√(l/g); a quarter period later the bob passes the bottom.
    quarter = 0.5 * np.pi * np.sqrt(0.5 / 9.81)
    vmgrasp.step(model, data, n=int(round(quarter / 1e-3)))
    assert abs(data.q[0]) < 2e-3
    vmgrasp.forward_dynamics(model, data)
    assert data.energy["total"] == pytest.approx(e0, rel=1e-6, abs=1e-9)
    assert data.qdd_virtual.shape == (1,)


def test_frame_and_coordinate_queries():
    model = pendulum().compile()
    data = Data(model)
    data.q = [np.pi / 2]
    vmgrasp.update_all(model, data)
    R, p = data.frame_pose("link")
    assert R.shape == (3, 3) and p.shape == (3,)
    np.testing.assert_allclose(data.coordinate_value("bob"), [0.0, 0.5, 0.0], atol=1e-12)
    J = data.coordinate_jacobian("bob")
    assert J.shape == (3, 1)
    np.testing.assert_allclose(J[:, 0], [0.0, 0.0, 0.5], atol=1e-12)
    Jf = data.frame_jacobian("link", point=(0.0, 0.0, -0.5))
    np.testing.assert_allclose(Jf[:3], J, atol=1e-15)
    np.testing.assert_allclose(Jf[3:, 0], [1.0, 0.0, 0.0])
    assert model.frame_support("link") == [0]


def test_constants_gains_and_a_target_spring():
    vm = Mechanism("slider")
    vm.add_frame("cart").add_joint("rail", Joint.prismatic("world", "cart", (1, 0, 0), limits=(-1.0, 1.0)))
    vm.add_coordinate("x", Coordinate.joint_subspace("rail"))
    vm.add_coordinate("target", Coordinate.constant(0.2))
    vm.add_coordinate("error", Coordinate.difference("x", "target"))
    vm.add_component("spring", Component.linear_spring("error", 10.0))
    vm.add_component("damper", Component.linear_damper("x", 2.0))
    vm.add_coordinate("cart point", Coordinate.frame_origin("cart"))
    vm.add_component("mass", Component.point_mass("cart point", 1.0))
    vm.add_gravity_compensation()
    assert "mass_gravity_compensation" in vm.components
    model = System.virtual_only("slider", vm).compile(dt=1e-3, substeps=1)
    assert model.joint_limits("rail") == (-1.0, 1.0)
    data = Data(model)
    vmgrasp.step(model, data, n=20000)
    assert data.q[0] == pytest.approx(0.2, abs=1e-6)
    data.set_constant("target", -0.3)
    assert list(data.constant("target")) == [-0.3]
    data.set_gain("spring", 40.0)
    vmgrasp.step(model, data, n=20000)
    assert data.q[0] == pytest.approx(-0.3, abs=1e-6)
    with pytest.raises(vmgrasp.ModelError, match="not a constant"):
        data.set_constant("x", 1.0)
    with pytest.raises(vmgrasp.ModelError, match="gain"):
        data.set_gain("spring", -1.0)


def test_compile_errors_name_the_item():
    vm = Mechanism("bad")
    vm.add_frame("link").add_joint("hinge", Joint.revolute("world", "link", (0, 0, 1)))
    vm.add_coordinate("tip", Coordinate.frame_origin("lnik"))
    with pytest.raises(vmgrasp.ModelError, match="lnik"):
        System.virtual_only("bad", vm).compile()
    vm2 = Mechanism("bad2")
    vm2.add_component("spring", Component.linear_spring("nowhere", 1.0))
    with pytest.raises(vmgrasp.ModelError, match="nowhere"):
        System.virtual_only("bad2", vm2).compile()
    with pytest.raises(ValueError, match="integrator"):
        pendulum().compile(integrator="leapfrog")
    with pytest.raises(vmgrasp.ModelError, match="dt"):
        pendulum().compile(dt=0.0)
    with pytest.raises(ValueError, match="axis: expected 3 values"):
        Joint.revolute("world", "link", (1, 0))
    with pytest.raises(ValueError, match="radius"):
        vmgrasp.Shape.ball(-1.0)
    with pytest.raises(vmgrasp.ModelError, match="URDF"):
        vmgrasp.read_urdf("/no/such.urdf")


def test_data_checks():
    m1, m2 = pendulum().compile(), pendulum().compile()
    d1 = Data(m1)
    with pytest.raises(vmgrasp.ModelError, match="belongs to"):
        vmgrasp.step(m2, d1)
    with pytest.raises(ValueError, match="q: expected 1 values, got 2"):
        d1.q = [0.0, 1.0]
    with pytest.raises(TypeError, match="int64"):
        d1.qd = np.zeros(1, dtype=np.int64)
    with pytest.raises(IndexError):
        d1.frame_position(99)
    with pytest.raises(IndexError):
        d1.frame_position(-1)
    with pytest.raises(TypeError):
        d1.frame_position(1.5)
    with pytest.raises(vmgrasp.ModelError, match="unknown frame"):
        d1.frame_position("nope")
    with pytest.raises(ValueError, match="q_robot"):
        vmgrasp.control_step(m1, d1, 0.0, [1.0], [])


@pytest.fixture(scope="module")
def hand():
    hand = vmgrasp.read_urdf(URDF)
    model = System.virtual_only("hand", hand).compile()
    return hand, model


def test_urdf_hand(hand):
    mech, model = hand
    assert mech.dof == 24 and model.n_virtual_dof == 24
    assert len(mech.frames) == 33
    assert model.dof_names[0] == ".virtual_mechanism.rh_WRJ2"


def test_hand_frame_jacobians_match_twists_and_finite_differences(hand):
    _, model = hand
    data = Data(model)
    rng = np.random.default_rng(3)
    q = rng.uniform(-0.3, 0.6, model.n_dof)
    qd = rng.normal(size=model.n_dof)
    data.q, data.qd = q, qd
    vmgrasp.forward_kinematics(model, data)
    Js = data.frame_jacobians(TIPS)
    assert Js.shape == (5, 6, 24)
    h = 1e-7
    for k, frame in enumerate(TIPS):
        J = data.frame_jacobian(frame)
        np.testing.assert_array_equal(J, Js[k])
        w, v = data.frame_twist(frame)
        np.testing.assert_allclose(J[:3] @ qd, v, atol=1e-12)
        np.testing.assert_allclose(J[3:] @ qd, w, atol=1e-12)
        # Zero outside the frame's support.
        outside = np.setdiff1d(np.arange(24), model.frame_support(frame))
        assert np.all(J[:, outside] == 0.0)
    p0 = np.array([data.frame_position(f) for f in TIPS])
    fd = np.zeros((5, 3, 24))
    probe = Data(model)
    for i in range(24):
        dq = q.copy()
        dq[i] += h
        probe.q = dq
        vmgrasp.forward_kinematics(model, probe)
        fd[:, :, i] = (np.array([probe.frame_position(f) for f in TIPS]) - p0) / h
    np.testing.assert_allclose(Js[:, :3, :], fd, atol=1e-6)


def test_hand_jacobians_match_pinocchio(hand):
    """Pinocchio (PyPI `pin`, installed by scripts/setup.sh) is the independent reference:
    a hard test, failing where it is missing."""
    import pinocchio as pin

    _, model = hand
    pm = pin.buildModelFromUrdf(str(URDF))
    pd = pm.createData()
    rng = np.random.default_rng(5)
    q = rng.uniform(-0.3, 0.6, 24)
    data = Data(model)
    data.q = q
    vmgrasp.forward_kinematics(model, data)
    names = [n.removeprefix(".virtual_mechanism.") for n in model.dof_names]
    qp = np.zeros(pm.nq)
    col = []
    for i, n in enumerate(names):
        j = pm.joints[pm.getJointId(n)]
        qp[j.idx_q] = q[i]
        col.append(j.idx_v)
    pin.computeJointJacobians(pm, pd, qp)
    pin.updateFramePlacements(pm, pd)
    for frame in TIPS:
        fid = pm.getFrameId(frame, pin.FrameType.BODY)
        Jp = pin.getFrameJacobian(pm, pd, fid, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(data.frame_position(frame), pd.oMf[fid].translation, atol=1e-12)
        np.testing.assert_allclose(data.frame_jacobian(frame), Jp[:, col], atol=1e-12)


def test_mass_matrix_is_symmetric_positive(hand):
    _, model = hand
    data = Data(model)
    M = vmgrasp.mass_matrix(model, data)
    assert M.shape == (24, 24)
    np.testing.assert_allclose(M, M.T, atol=0)
    assert np.all(np.linalg.eigvalsh(M) > 0)


def test_system_level_coupling_with_control_step(hand):
    mech, _ = hand
    system = System("couple", mech, mech)
    system.add_coordinate("ff error", Coordinate.difference(vmgrasp.virtual_mechanism("rh_fftip_mass_coord"),
                                                            vmgrasp.robot("rh_fftip_mass_coord")))
    system.add_component("ff spring", Component.linear_spring("ff error", (1.0, 2.0, 3.0)))
    system.add_component("ff damper", Component.linear_damper("ff error", np.eye(3) * 0.1))
    model = system.compile()
    assert model.n_robot_dof == 24 and model.n_virtual_dof == 24
    data = Data(model)
    q_robot = np.full(24, 0.2)
    tau = vmgrasp.control_step(model, data, 0.0, q_robot, np.zeros(24))
    assert tau.shape == (24,) and np.all(np.isfinite(tau))
    assert np.any(tau != 0.0)
