"""The Shadow driver's position servo in the testbed (issue 13, vmgrasp.testbed.servo): stall
torque, deadband, a free step, the J0 tendon. Needs only `mujoco`."""

from __future__ import annotations

import numpy as np
import pytest

import mujoco

from vmgrasp.testbed import ACTUATOR_NAMES, JOINT_NAMES, build_testbed
from vmgrasp.testbed.model import DEFAULT_ORIENTATION, HandPose, ModelOptions, default_urdf, urdf_effort_table, urdf_limit_table
from vmgrasp.testbed.servo import PWM_FULL_SCALE, SHADOW_POSITION_PID, back_emf_damping, si_gains

#: A posture inside every joint's range with room for ±0.3 rad on every actuator (J0 = 1.2).
MID = {"rh_WRJ2": -0.1, "rh_WRJ1": -0.1, "rh_THJ5": 0.0, "rh_THJ4": 0.6, "rh_THJ3": 0.0, "rh_THJ2": 0.0, "rh_THJ1": 0.7, "rh_LFJ5": 0.35}


def _mid_posture() -> np.ndarray:
    q = np.zeros(24)
    for i, n in enumerate(JOINT_NAMES):
        if n.endswith(("J1", "J2")) and n[3:5] in ("FF", "MF", "RF", "LF"):
            q[i] = 0.6
        elif n.endswith("J3") and n[3:5] != "TH":
            q[i] = 0.8
        q[i] = MID.get(n, q[i])
    return q


def _testbed(**kw):
    tb = build_testbed(options=ModelOptions(gravity=False, **kw))
    tb.set_hand_posture(_mid_posture())
    tb.set_base_target(np.zeros(3))
    return tb


def _actuator_force(tb) -> np.ndarray:
    """The hand actuators' force after one servo update at the current state (no motion)."""
    tb.servo_update()
    mujoco.mj_forward(tb.model, tb.data)
    return tb.data.actuator_force[tb.actuator_ids].copy()


def test_gains_are_the_driver_values_in_si_units():
    efforts = urdf_effort_table(default_urdf())
    g = si_gains("rh_FFJ3", efforts)
    assert g.kp == pytest.approx(5700.0 / PWM_FULL_SCALE * 2.0)
    assert g.kd == pytest.approx(280.0 / PWM_FULL_SCALE * 2.0)
    assert g.stall == pytest.approx(600.0 / PWM_FULL_SCALE * 2.0)
    assert g.deadband == 0.002
    assert si_gains("rh_THJ5", efforts).stall == pytest.approx(600.0 / PWM_FULL_SCALE * 5.0)
    assert sorted(SHADOW_POSITION_PID) == sorted(ACTUATOR_NAMES)
    tb = build_testbed()
    assert tb.model.opt.timestep == pytest.approx(0.001)  # the driver's 1 kHz loop
    scaled = build_testbed(options=ModelOptions(actuator_kp_scale=2.0))
    assert scaled.servo.kp == pytest.approx(2.0 * tb.servo.kp)
    assert scaled.servo.stall == pytest.approx(tb.servo.stall)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_blocked_joint_pushes_with_the_stall_torque_of_its_actuator(sign):
    tb = _testbed()
    x = tb.commands_from_posture(tb.q_measured())
    tb.set_commands(x + sign * 0.3)  # far outside every deadband and past saturation
    force = _actuator_force(tb)
    stall = np.array([g.stall for g in tb.servo_gains])
    assert np.all(tb.servo.kp * 0.3 > stall)  # so the clamp is what the test sees
    np.testing.assert_allclose(force, sign * stall, rtol=1e-12)
    np.testing.assert_allclose(tb.model.actuator_forcerange[tb.actuator_ids, 1], stall)
    # still blocked after 50 ms (the joints held still, the demand unchanged)
    for _ in range(50):
        force = _actuator_force(tb)
    np.testing.assert_allclose(force, sign * stall, rtol=1e-12)


def test_no_torque_inside_the_deadband_and_its_hysteresis():
    tb = _testbed()
    db = np.array([g.deadband for g in tb.servo_gains])
    kp = tb.servo.kp
    x = tb.commands_from_posture(tb.q_measured())
    tb.set_commands(x + 0.5 * db)
    # a new demand is never in the deadband: the P term acts once
    np.testing.assert_allclose(_actuator_force(tb), kp * 0.5 * db, rtol=1e-9)
    # the same demand, mean error below the deadband: no torque
    for _ in range(3):
        np.testing.assert_array_equal(_actuator_force(tb), np.zeros(20))
    # the error grows to 3× the deadband: still inside the big deadband (5×)
    tb.set_commands(tb.command)  # unchanged demand
    q = tb.q_measured()
    for a, js in enumerate(tb.actuator_joint_idx):
        q[js[0]] -= 2.5 * db[a]
    tb.data.qpos[tb.hand_qadr] = q
    for _ in range(5):
        np.testing.assert_array_equal(_actuator_force(tb), np.zeros(20))
    # ... to 8× for long enough that the mean passes 5×: it pushes again
    for a, js in enumerate(tb.actuator_joint_idx):
        q[js[0]] -= 5.0 * db[a]
    tb.data.qpos[tb.hand_qadr] = q
    forces = [_actuator_force(tb) for _ in range(60)]
    np.testing.assert_allclose(forces[-1], kp * 8.0 * db, rtol=1e-9)
    # an error above the deadband from the start never enters it
    tb2 = _testbed()
    x = tb2.commands_from_posture(tb2.q_measured())
    tb2.set_commands(x + 1.5 * db)
    for _ in range(60):
        f = _actuator_force(tb2)
    np.testing.assert_allclose(f, kp * 1.5 * db, rtol=1e-9)


@pytest.mark.parametrize("actuator", ACTUATOR_NAMES)
def test_a_free_step_settles_within_the_deadband(actuator):
    """A 0.25 rad step (J0: 0.5) of one actuator, the others holding, no gravity, no contact:
    the servo brings it most of the way in 0.3 s and it comes to rest within the hysteresis
    deadband (5 × position_deadband) in 1 s."""
    tb = build_testbed(options=ModelOptions(gravity=False))
    q0 = np.zeros(24)
    q0[JOINT_NAMES.index("rh_THJ4")] = 0.6  # the thumb off the index
    q0[JOINT_NAMES.index("rh_FFJ4")] = q0[JOINT_NAMES.index("rh_LFJ4")] = -0.3  # room for MF and RF
    tb.set_hand_posture(q0)
    tb.set_base_target(np.zeros(3))
    a = ACTUATOR_NAMES.index(actuator)
    x0 = tb.commands_from_posture(tb.q_measured())
    # J0 and J3 flex, J4 spreads (negative), the others toward the middle of their range
    step = 0.5 if actuator.endswith("J0") else (-0.15 if actuator.endswith("J4") and "TH" not in actuator else 0.25)
    if not tb.ctrl_lo[a] <= x0[a] + step <= tb.ctrl_hi[a]:
        step = -step
    cmd = x0.copy()
    cmd[a] += step
    cmd = tb.set_commands(cmd)
    errs = []
    for _ in range(1000):  # 1 s at 1 kHz
        tb.physics_step()
        assert tb.hand_hand_pairs() == []
        errs.append(tb.commands_from_posture(tb.q_measured())[a] - cmd[a])
    errs = np.array(errs)
    db = tb.servo_gains[a].deadband
    assert abs(errs[-1]) <= 5.0 * db, errs[-1]
    assert abs(errs[300]) <= 0.2 * abs(step), errs[300]
    assert abs(tb.qd_measured()).max() < 0.05
    assert np.max(errs / step) < 0.5  # overshoot below half the step


def test_the_j0_torque_acts_on_j1_and_j2():
    tb = _testbed()
    x = tb.commands_from_posture(tb.q_measured())
    cmd = x.copy()
    a = ACTUATOR_NAMES.index("rh_MFJ0")
    cmd[a] += 0.05
    tb.set_commands(cmd)
    force = _actuator_force(tb)
    assert force[a] == pytest.approx(tb.servo.kp[a] * 0.05)
    qfrc = tb.data.qfrc_actuator[tb.hand_dadr]
    for j in ("rh_MFJ1", "rh_MFJ2"):
        assert qfrc[JOINT_NAMES.index(j)] == pytest.approx(force[a], rel=1e-12)
    others = [i for i, n in enumerate(JOINT_NAMES) if n not in ("rh_MFJ1", "rh_MFJ2")]
    np.testing.assert_array_equal(qfrc[others], np.zeros(len(others)))
    # and it moves their sum to the command
    for _ in range(600):
        tb.physics_step()
    q = tb.q_measured()
    total = q[JOINT_NAMES.index("rh_MFJ1")] + q[JOINT_NAMES.index("rh_MFJ2")]
    assert total == pytest.approx(cmd[a], abs=5 * 0.002)


def test_unknown_servo_model_is_refused():
    with pytest.raises(ValueError, match="ModelOptions.servo"):
        build_testbed(options=ModelOptions(servo="pid"))


def test_back_emf_is_the_full_pwm_torque_over_the_velocity_limit():
    """ModelOptions.back_emf: joint damping τ_full/ω_full (the description's effort over its
    velocity limit) on the wrist by default, on every actuator with "all" (J0 on its tendon),
    none with "off"; the legacy servo keeps the model before issue 13."""
    urdf = default_urdf()
    efforts, speeds = urdf_effort_table(urdf), urdf_limit_table(urdf, "velocity")
    assert back_emf_damping("rh_WRJ1", efforts, speeds) == pytest.approx(30.0 / 2.0)
    assert back_emf_damping("rh_THJ5", efforts, speeds) == pytest.approx(5.0 / 4.0)
    assert back_emf_damping("rh_FFJ0", efforts, speeds) == pytest.approx(2.0 / 2.0)

    def damping(**kw):
        tb = build_testbed(options=ModelOptions(**kw))
        return dict(zip(JOINT_NAMES, tb.model.dof_damping[tb.hand_dadr])), tb.model.tendon_damping.ravel()

    off, off_tendons = damping(back_emf="off")
    wrist, wrist_tendons = damping()
    every, every_tendons = damping(back_emf="all")
    legacy, _ = damping(servo="legacy", back_emf="all")
    assert off["rh_WRJ1"] == ModelOptions().wrist_damping and off["rh_FFJ3"] == ModelOptions().joint_damping
    assert wrist["rh_WRJ1"] == pytest.approx(off["rh_WRJ1"] + 15.0)
    assert wrist["rh_WRJ2"] == pytest.approx(off["rh_WRJ2"] + 5.0)
    assert {n: d for n, d in wrist.items() if not n.startswith("rh_WR")} == {n: d for n, d in off.items() if not n.startswith("rh_WR")}
    np.testing.assert_array_equal(wrist_tendons, off_tendons)
    assert every["rh_THJ1"] == pytest.approx(off["rh_THJ1"] + 1.0 / 4.0)
    assert every["rh_FFJ3"] == pytest.approx(off["rh_FFJ3"] + 1.0)
    assert every["rh_FFJ1"] == off["rh_FFJ1"]  # J1 and J2: the J0 motor damps their sum
    np.testing.assert_allclose(every_tendons[every_tendons > 0], np.ones(4))
    assert legacy == off
    with pytest.raises(ValueError, match="ModelOptions.back_emf"):
        build_testbed(options=ModelOptions(back_emf="wrists"))


def test_the_gravity_loaded_wrist_limit_cycles_at_its_deadband_without_back_emf():
    """Palm down (the power sphere's orientation), gravity loads WRJ1 with ≈ 0.44 N·m: its
    static error ≈ 2 mrad sits at its 3 mrad deadband. With a new demand every 8 ms (as every
    controller sends) and a free joint inside the deadband, the wrist falls in and out of it: a
    limit cycle. The motors' back-EMF (the default) ends it."""
    orientation = DEFAULT_ORIENTATION["power-sphere"]

    def wrist_speed_rms(back_emf: str) -> float:
        tb = build_testbed(hand_pose=HandPose.preset(orientation, (0.0, -0.05, 0.33)), options=ModelOptions(back_emf=back_emf))
        tb.set_hand_posture(np.zeros(24))
        tb.set_base_target(np.zeros(3))
        hold = tb.commands_from_posture(tb.q_measured())
        wrj1 = JOINT_NAMES.index("rh_WRJ1")
        speeds = []
        for tick in range(250):  # 2 s of 8 ms ticks; the second second is measured
            tb.set_commands(hold + (1e-6 if tick % 2 else 0.0))
            for _ in range(8):
                tb.physics_step()
                if tick >= 125:
                    speeds.append(tb.qd_measured()[wrj1])
        return float(np.sqrt(np.mean(np.square(speeds))))

    assert orientation == "palm-down"
    assert wrist_speed_rms("off") > 0.05  # rad/s; measured 0.105
    assert wrist_speed_rms("wrist") < 0.03  # measured 0.015
