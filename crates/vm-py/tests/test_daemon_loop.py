"""Daemon in the loop (issue 7, deliverable 6): the MuJoCo hand speaks the DDS topics through
vmgrasp.DdsHand and the real `hand-daemon run --hand ros2` binary drives it, lock-step, over
real DDS on loopback in its own domain. Needs `mujoco`, the installed bindings and the
hand-daemon binary ($VMGRASP_HAND_DAEMON, else the cargo target directory's build; with
VMGRASP_REQUIRE_DAEMON=1 a missing binary fails)."""

from __future__ import annotations

import time

import numpy as np
import pytest

import vmgrasp
from conftest import CONFIGS
from vmgrasp.testbed import ProtocolConfig, load_objects, run_trial
from vmgrasp.testbed.controllers import commands_from_posture, vmgrasp_controller
from vmgrasp.testbed.daemon import DaemonController, daemon_config_text, profile_with_object, run_daemon_trial
from vmgrasp.testbed.objects import objects_by_name

#: Own DDS domains (UDP ports 7400 + 250 · domain), apart from the Rust tests' (23, 27, 41, ...).
DOMAIN_LOOP = 61
DOMAIN_SILENT = 62
DOMAIN_EFFORT = 63


class _Recording:
    """An in-process controller that keeps every command it returns."""

    def __init__(self, inner):
        self.inner = inner
        self.commands = []

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def step(self, t, q_measured, qd_measured=None):
        c = self.inner.step(t, q_measured, qd_measured)
        self.commands.append(np.array(c))
        return c

    def efforts(self):
        e = self.inner.efforts()
        self.efforts_given.append(np.array(e))
        return e

    @property
    def efforts_given(self):
        return self.__dict__.setdefault("_efforts_given", [])


def _supervisor_filter(commands, limits):
    """hand-daemon's supervisor when the slew limit does not bite (safety.rs
    `Supervisor::filter`): each command clamped to its range, passed on exactly."""
    lo, hi = np.asarray(limits, dtype=float).T
    return np.clip(np.asarray(commands, dtype=float), lo, hi)


def test_the_daemon_drives_the_mujoco_hand_through_the_protocol(hand_daemon):
    """The object-centric power sphere on the tennis ball (test_testbed's score >= 4 case),
    once in process and once computed by `hand-daemon run --hand ros2` from the joint states
    the MuJoCo hand publishes (the 20 shadow Float64 topics back). Short timings (the debug
    daemon's controller takes ~15 ms a tick): 5 s closing (4 s already holds it), quick lift
    and hold, the three shaking stages along one axis.

    Lock-step: the daemon ticked once per state (the start-up tick included) with no fault of
    any kind. Its commands are the in-process controller's passed through the daemon's safety
    supervisor (clamped to the ranges; the slew limit never bites here), bit for bit, over
    the whole run: the same controller code on the same measured states (float64 crosses DDS
    exactly, as CDR) at the same controller times, and the supervisor passes a command within
    its limits on exactly. So the trials agree (score, where it dropped; slip to a
    nanometre)."""
    o = objects_by_name(load_objects())["tennis_ball"]
    profile = CONFIGS / "object-centric_power-sphere.toml"
    cfg = ProtocolConfig.quick()
    cfg.close_s = 5.0
    cfg.shake_axes = ((0.0, 1.0, 0.0),)

    local = _Recording(vmgrasp_controller(str(profile), o.object_spec()))
    t0 = time.perf_counter()
    r_local = run_trial(local, o, cfg)
    wall_local = time.perf_counter() - t0

    t0 = time.perf_counter()
    r, ctl, summary = run_daemon_trial(hand_daemon, profile, o, cfg, object_spec=o.object_spec(), domain_id=DOMAIN_LOOP, record=True)
    wall_daemon = time.perf_counter() - t0
    print(f"in process {wall_local:.1f} s, daemon in the loop {wall_daemon:.1f} s, {ctl.ticks} ticks, daemon tick exec p50 {summary['exec_us']['p50']:.0f} µs")

    # the grasp held
    assert r.contacts_at_start == 0 and r.contacts_closed > 0
    assert r.score >= 4, (r.score, r.dropped_in, r.slip_mm)
    # the daemon ran the grasp and answered every state, lock-step, without a fault
    assert summary["hand"] == "ros2" and summary["phase"] == "running", summary
    assert summary["startup_s"] == 0.0
    assert summary["ticks"] == ctl.ticks + 1, (summary["ticks"], ctl.ticks)  # + the start-up tick
    assert summary["states_received"] == ctl.ticks + 1 == ctl.hand_published
    assert summary["solver_time_s"] == pytest.approx(ctl.ticks * cfg.tick_s, abs=1e-9)
    for kind, n in summary["faults"].items():
        assert n == 0, (kind, summary["faults"], summary["exec_us"], summary["period_us"])
    assert ctl.hand_counts["shadow"] >= 20 * (ctl.ticks + 1), ctl.hand_counts
    # the start-up tick answers with the measured posture (the pre-shape within the joint
    # limits: FFJ4/LFJ4 -0.35 is clipped to -20°)
    np.testing.assert_array_equal(ctl.startup_command, commands_from_posture(ctl.initial_q))
    # the in-process commands through the supervisor are the daemon's, bit for bit
    raw = np.asarray(local.commands)
    assert ctl.commands.shape == raw.shape == (ctl.ticks, 20)
    expected = _supervisor_filter(raw, local.controller.actuator_limits)
    diff = np.abs(ctl.commands - expected).max(axis=1)
    assert diff.max() == 0.0, f"{diff.max()} rad at tick {int(np.argmax(diff))}"
    # and so the trials agree
    assert (r.score, r.dropped_in, r.sim_time_s) == (r_local.score, r_local.dropped_in, r_local.sim_time_s)
    assert r.slip_mm == pytest.approx(r_local.slip_mm, abs=1e-6)  # mm: a nanometre


def test_the_daemon_drives_the_mujoco_hand_by_torque(hand_daemon, tmp_path):
    """Effort mode in the loop (issue 16, deliverable 3): the object-centric power sphere as an
    effort profile (the default coupling, 8 ms), the testbed's motors driven by the torques
    `hand-daemon run --hand ros2` sends in the `forward_effort` style (N·m over DDS), against
    the same profile in process. Every torque is the in-process controller's clamped to
    Shadow's effort limits (the daemon's supervisor; the testbed's daemon config lifts the rate
    limit), bit for bit, and so the trials agree; the daemon ran lock-step without a fault.
    (The `shadow_effort` style's driver units round N·m by an ulp, which the contacts then
    carry on: hand-daemon's dds_end_to_end tests check that style to 1e-12.)"""
    from vmgrasp.testbed.model import ModelOptions

    o = objects_by_name(load_objects())["tennis_ball"]
    position = (CONFIGS / "object-centric_power-sphere.toml").read_text()
    profile = tmp_path / "object-centric_power-sphere_effort.toml"
    profile.write_text(position + '\n[actuation]\nmode = "effort"\n')
    cfg = ProtocolConfig.quick()
    cfg.close_s = 3.0
    cfg.shake_axes = ((0.0, 1.0, 0.0),)
    options = ModelOptions(actuation="effort")

    local = _Recording(vmgrasp_controller(str(profile), o.object_spec()))
    r_local = run_trial(local, o, cfg, options)
    r, ctl, summary = run_daemon_trial(hand_daemon, profile, o, cfg, options, object_spec=o.object_spec(), domain_id=DOMAIN_EFFORT, style="forward_effort", record=True)

    assert ctl.actuation == "effort"
    assert summary["phase"] == "running" and summary["actuation"] == "effort", summary
    assert summary["ticks"] == ctl.ticks + 1 == summary["states_received"]
    for kind, n in summary["faults"].items():
        assert n == 0, (kind, summary["faults"])
    assert ctl.hand_counts["forward"] >= ctl.ticks + 1, ctl.hand_counts
    raw = np.asarray(local.efforts_given)
    assert ctl.commands.shape == raw.shape == (ctl.ticks, 20)
    from vmgrasp.testbed.model import default_urdf, urdf_effort_table
    from vmgrasp.testbed.servo import effort_limit

    efforts = urdf_effort_table(default_urdf())
    limit = np.array([effort_limit(n, efforts) for n in vmgrasp.actuator_names()])
    expected = np.clip(raw, -limit, limit)
    diff = np.abs(ctl.commands - expected).max(axis=1)
    assert diff.max() == 0.0, f"{diff.max()} N·m at tick {int(np.argmax(diff))}"
    assert np.abs(raw).max() > 0.05, "the coupling pushed"
    assert r.contacts_closed > 0
    assert (r.score, r.dropped_in, r.sim_time_s) == (r_local.score, r_local.dropped_in, r_local.sim_time_s)
    assert r.slip_mm == pytest.approx(r_local.slip_mm, abs=1e-6)


def test_a_silent_daemon_is_a_timeout_naming_the_topics():
    with vmgrasp.DdsHand(DOMAIN_SILENT, styles=["shadow"]) as hand:
        with pytest.raises(TimeoutError, match=r"nobody subscribes to /joint_states in DDS domain 62"):
            hand.wait_for_daemon(timeout_s=0.3)
        with pytest.raises(TimeoutError, match=r"no command within 0.2 s after the joint state on /joint_states .*sh_rh_ffj0_position_controller/command"):
            hand.exchange(np.zeros(24), timeout_s=0.2)
        assert hand.published == 1
        with pytest.raises(ValueError, match="q: expected 24 values"):
            hand.publish(np.zeros(23))
    with pytest.raises(ValueError, match="closed"):
        hand.publish(np.zeros(24))
    with pytest.raises(ValueError, match="unknown command style"):
        vmgrasp.DdsHand(DOMAIN_SILENT, styles=["semaphore"])
    with pytest.raises(ValueError, match="mix positions and efforts"):
        vmgrasp.DdsHand(DOMAIN_SILENT, styles=["shadow", "forward_effort"])


def test_daemon_controller_refuses_a_skipped_tick():
    class _NoHand:
        joint_names = vmgrasp.joint_names()
        actuator_names = vmgrasp.actuator_names()

    local = vmgrasp_controller(str(CONFIGS / "object-centric_power-sphere.toml"))
    c = DaemonController(_NoHand(), local)
    with pytest.raises(ValueError, match="lock-step"):
        c.step(0.016, np.zeros(24))


def test_the_daemon_profile_and_config_files():
    text = profile_with_object(CONFIGS / "object-centric_medium-wrap.toml", "cylinder:radius=0.03,half_length=0.07")
    p = vmgrasp.Profile.parse(text)
    assert (p.object["kind"], p.object["radius"], p.object["half_length"]) == ("cylinder", 0.03, 0.07)
    assert p.grasp == "medium-wrap"
    text = profile_with_object(CONFIGS / "object-centric_lateral-pinch.toml", "box:half_extents=0.01/0.05/0.04")
    assert vmgrasp.Profile.parse(text).object["half_extents"] == [0.01, 0.05, 0.04]
    cfg = daemon_config_text(61, "forward")
    assert 'trigger = "lock-step"' in cfg and "domain_id = 61" in cfg and 'command_style = "forward"' in cfg
    with pytest.raises(ValueError):
        daemon_config_text(300)
