"""The testbed in effort mode (issue 16, deliverable 3): motor actuators with Shadow's
effort-controller limits, the protocol applying a controller's torques, and the guards
between position and effort. The testbed parts need only `mujoco`; the compiled controllers'
effort mode is tested at the end."""

from __future__ import annotations

import numpy as np
import pytest

import mujoco

from vmgrasp.testbed import ACTUATOR_NAMES, JOINT_NAMES, build_testbed
from vmgrasp.testbed.controllers import PostureServoController
from vmgrasp.testbed.model import ModelOptions, default_urdf, urdf_effort_table
from vmgrasp.testbed.objects import load_objects
from vmgrasp.testbed.protocol import ProtocolConfig, run_trial
from vmgrasp.testbed.servo import PWM_FULL_SCALE, SHADOW_EFFORT_MAX_FORCE, SHADOW_POSITION_PID, effort_limit

_J = {n: i for i, n in enumerate(JOINT_NAMES)}
_A = {n: i for i, n in enumerate(ACTUATOR_NAMES)}


def test_effort_limits_are_shadows_effort_controller_clamps_in_si_units():
    efforts = urdf_effort_table(default_urdf())
    assert sorted(SHADOW_EFFORT_MAX_FORCE) == sorted(ACTUATOR_NAMES)
    assert effort_limit("rh_FFJ3", efforts) == pytest.approx(600.0 / PWM_FULL_SCALE * 2.0)
    assert effort_limit("rh_FFJ0", efforts) == pytest.approx(600.0 / PWM_FULL_SCALE * 2.0)  # J1 and J2: 2 N·m
    assert effort_limit("rh_WRJ1", efforts) == pytest.approx(800.0 / PWM_FULL_SCALE * 30.0)
    # the effort file differs from the position loop's clamp only on THJ4 and the wrist
    differ = sorted(a for a in ACTUATOR_NAMES if SHADOW_EFFORT_MAX_FORCE[a] != SHADOW_POSITION_PID[a].max_force)
    assert differ == ["rh_THJ4", "rh_WRJ1", "rh_WRJ2"]


def _effort_testbed(**kw):
    tb = build_testbed(options=ModelOptions(gravity=False, actuation="effort", **kw))
    q = np.zeros(24)
    q[_J["rh_FFJ3"]] = 0.5
    q[_J["rh_THJ4"]] = 0.6
    tb.set_hand_posture(q)
    tb.set_base_target(np.zeros(3))
    return tb


def test_an_effort_is_the_joint_torque_and_is_clamped_at_the_limit():
    tb = _effort_testbed()
    a = _A["rh_FFJ3"]
    tau = np.zeros(20)
    tau[a] = 0.3
    assert tb.set_efforts(tau)[a] == 0.3
    mujoco.mj_forward(tb.model, tb.data)
    dof = tb.hand_dadr[_J["rh_FFJ3"]]
    assert tb.data.actuator_force[tb.actuator_ids[a]] == pytest.approx(0.3)
    assert tb.data.qfrc_actuator[dof] == pytest.approx(0.3)
    # the J0 motor pulls its tendon: the same torque on J1 and on J2
    j0 = _A["rh_MFJ0"]
    tau[j0] = 0.2
    tb.set_efforts(tau)
    mujoco.mj_forward(tb.model, tb.data)
    assert tb.data.qfrc_actuator[tb.hand_dadr[_J["rh_MFJ1"]]] == pytest.approx(0.2)
    assert tb.data.qfrc_actuator[tb.hand_dadr[_J["rh_MFJ2"]]] == pytest.approx(0.2)
    # far beyond the limit: clamped to Shadow's max_force in N·m, both ways
    limit = effort_limit("rh_FFJ3", urdf_effort_table(default_urdf()))
    for sign in (1.0, -1.0):
        tau[a] = sign * 100.0
        assert tb.set_efforts(tau)[a] == pytest.approx(sign * limit)
        mujoco.mj_forward(tb.model, tb.data)
        assert tb.data.actuator_force[tb.actuator_ids[a]] == pytest.approx(sign * limit)


def test_a_torque_moves_the_finger_and_none_leaves_it():
    tb = _effort_testbed()
    q0 = tb.q_measured()
    tb.set_efforts(np.zeros(20))
    tb.step(200)
    still = tb.q_measured()
    assert np.max(np.abs(still - q0)) < 1e-3  # no gravity, no torque: the hand stays
    tau = np.zeros(20)
    tau[_A["rh_FFJ3"]] = 0.2
    tb.set_efforts(tau)
    tb.step(200)
    assert tb.q_measured()[_J["rh_FFJ3"]] > q0[_J["rh_FFJ3"]] + 0.3  # flexes toward its limit
    other = [i for i in range(24) if JOINT_NAMES[i] not in ("rh_FFJ3", "rh_FFJ2", "rh_FFJ1", "rh_FFJ4")]
    assert np.max(np.abs(tb.q_measured()[other] - q0[other])) < 0.02


def test_position_commands_do_not_reach_the_motors_in_effort_mode():
    tb = _effort_testbed()
    tb.set_efforts(np.zeros(20))
    tb.set_commands(np.full(20, 1.0))  # kept for the record only
    mujoco.mj_forward(tb.model, tb.data)
    assert np.all(tb.data.actuator_force[tb.actuator_ids] == 0.0)


def test_set_efforts_is_refused_in_position_mode_and_bad_torques_everywhere():
    with pytest.raises(ValueError, match="actuation='effort'"):
        build_testbed(options=ModelOptions(gravity=False)).set_efforts(np.zeros(20))
    tb = _effort_testbed()
    with pytest.raises(ValueError, match="20 finite torques"):
        tb.set_efforts(np.zeros(19))
    bad = np.zeros(20)
    bad[3] = np.nan
    with pytest.raises(ValueError, match="20 finite torques"):
        tb.set_efforts(bad)
    with pytest.raises(ValueError, match="ModelOptions.actuation"):
        build_testbed(options=ModelOptions(actuation="torque"))


class _ConstantTorque(PostureServoController):
    """The posture servo's pre-shape with a constant closing torque on every finger J3 (a
    stand-in effort controller for the protocol's plumbing)."""

    actuation = "effort"

    def __init__(self, grasp: str, torque: float):
        base = PostureServoController.for_grasp(grasp)
        super().__init__(base.pre_shape, base.closed)
        self.torque = torque
        self.calls = 0

    def efforts(self) -> np.ndarray:
        self.calls += 1
        tau = np.zeros(20)
        for f in ("FF", "MF", "RF", "LF"):
            tau[_A[f"rh_{f}J3"]] = self.torque
        return tau


def test_the_protocol_applies_an_effort_controllers_torques_each_tick():
    obj = next(o for o in load_objects() if o.grasp == "medium-wrap")
    cfg = ProtocolConfig.quick()
    c = _ConstantTorque("medium-wrap", 0.2)
    r = run_trial(c, obj, cfg, ModelOptions(actuation="effort"), on_phase=None)
    ticks = int(round(r.sim_time_s / cfg.tick_s))
    assert abs(c.calls - ticks) <= 1
    assert r.contacts_closed > 0  # the fingers closed on the object under the torque alone


def test_the_protocol_refuses_a_controller_and_testbed_that_disagree():
    obj = next(o for o in load_objects() if o.grasp == "medium-wrap")
    with pytest.raises(ValueError, match="commands by effort, the testbed takes position"):
        run_trial(_ConstantTorque("medium-wrap", 0.1), obj, ProtocolConfig.quick())
    with pytest.raises(ValueError, match="commands by position, the testbed takes effort"):
        run_trial(PostureServoController.for_grasp("medium-wrap"), obj, ProtocolConfig.quick(), ModelOptions(actuation="effort"))


def test_the_bench_refuses_effort_without_a_compiled_strategy():
    from vmgrasp.testbed.bench import parse_args

    with pytest.raises(SystemExit):
        parse_args(["--strategy", "posture-servo", "--actuation", "effort"])


def test_the_bench_refuses_a_daemon_command_style_of_the_other_kind(capsys):
    """--daemon in effort mode sends torques: a position style with --actuation effort (or an
    effort style without it) is a usage error naming both."""
    from vmgrasp.testbed.bench import parse_args

    for argv in (["--actuation", "effort", "--command-style", "shadow"], ["--command-style", "forward_effort"]):
        with pytest.raises(SystemExit):
            parse_args(["--strategy", "object-centric", "--daemon", "/bin/true", *argv])
        err = capsys.readouterr().err
        assert "--command-style" in err and "--actuation" in err, err
    a = parse_args(["--strategy", "object-centric", "--daemon", "/bin/true", "--actuation", "effort"])
    assert a.command_style is None  # run_daemon_trial then takes shadow_effort


@pytest.mark.parametrize("name", ["metal_can", "tennis_ball", "small_wood_piece"])
def test_one_object_per_grasp_holds_in_effort_mode(name):
    """Issue 16: an object of each grasp type holds (score ≥ 4) with the compiled controller
    driving the motors by effort (configs/effort/, the quick protocol at the profile's 2 ms
    tick), through the bench's own path (profile, testbed options, protocol tick)."""
    from vmgrasp.testbed.bench import main

    import csv as _csv
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as out:
        argv = ["--strategy", "object-centric", "--objects", name, "--quick", "--actuation", "effort", "--profiles", str(Path(__file__).resolve().parents[3] / "configs" / "effort"), "--out", out, "--quiet"]
        assert main(argv) == 0
        rows = list(_csv.DictReader(open(Path(out) / "trials.csv")))
        summary = (Path(out) / "summary.md").read_text()
    assert "actuation effort" in summary
    assert len(rows) == 1 and int(rows[0]["score"]) >= 4, rows
