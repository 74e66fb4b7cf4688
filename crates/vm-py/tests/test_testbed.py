"""Tests of the MuJoCo testbed (vmgrasp.testbed); needs `mujoco` (scripts/setup.sh) and, for the
compiled controllers in the loop (the tests at the end), the installed bindings. Run: PYTHONPATH=crates/vm-py/python python -m pytest crates/vm-py/tests/test_testbed.py
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest

import mujoco

from vmgrasp.testbed import (
    ACTUATOR_NAMES,
    JOINT_NAMES,
    PostureServoController,
    ProtocolConfig,
    build_testbed,
    load_objects,
    run_trial,
)
from vmgrasp.testbed.controllers import PRE_SHAPES, commands_from_posture
from vmgrasp.testbed.model import ModelOptions, ObjectPlacement, default_urdf, urdf_joint_table
from vmgrasp.testbed.objects import ObjectsError, objects_by_name, parse_object
from vmgrasp.testbed.placement import find_daemon, placement_from_daemon, policy_position
from vmgrasp.testbed.protocol import base_schedule

from conftest import CONFIGS


def test_testbed_modules_do_not_import_the_compiled_core_at_import_time():
    """Only function bodies (the vmgrasp adapter) may import vmgrasp / vmgrasp._core."""
    import ast

    import vmgrasp.testbed as tbpkg

    for f in sorted(Path(tbpkg.__file__).parent.glob("*.py")):
        tree = ast.parse(f.read_text())
        for node in tree.body:  # module level only
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [("." * node.level) + (node.module or "")]
            else:
                continue
            for n in names:
                assert not (n.startswith("vmgrasp") or n.startswith("..") or "_core" in n), (f.name, n)


def test_model_has_the_urdf_joints_and_the_driver_actuators():
    tb = build_testbed(options=ModelOptions(servo="legacy"))
    m = tb.model
    urdf = urdf_joint_table(default_urdf())
    hinges = [m.joint(j).name for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    assert sorted(hinges) == sorted(JOINT_NAMES)
    assert len(hinges) == 24
    for i, name in enumerate(JOINT_NAMES):
        j = tb.joint_ids[i]
        _, lo, hi = urdf[name]
        assert m.jnt_range[j] == pytest.approx([lo, hi], abs=1e-9), name
    hand_acts = [m.actuator(a).name for a in range(m.nu) if not m.actuator(a).name.startswith("base_")]
    assert hand_acts == list(ACTUATOR_NAMES)
    assert len(hand_acts) == 20
    assert m.ntendon == 4
    assert m.opt.timestep == pytest.approx(0.002)
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert m.opt.impratio == pytest.approx(10.0)
    # J0 ctrlrange 0..π, single joints their joint range; kp and force limits
    a = tb.actuator_ids[ACTUATOR_NAMES.index("rh_FFJ0")]
    assert m.actuator_ctrlrange[a] == pytest.approx([0.0, math.pi])
    assert m.actuator_gainprm[a, 0] == pytest.approx(0.5)
    assert m.actuator_forcerange[a] == pytest.approx([-1.0, 1.0])
    a = tb.actuator_ids[ACTUATOR_NAMES.index("rh_THJ5")]
    assert m.actuator_forcerange[a] == pytest.approx([-3.0, 3.0])
    dof = tb.hand_dadr
    assert m.dof_armature[dof] == pytest.approx(np.full(24, 2e-4))
    assert m.dof_damping[dof[0]] == pytest.approx(0.5) and m.dof_damping[dof[5]] == pytest.approx(0.05)


@pytest.mark.parametrize("servo", ["shadow", "legacy"])
def test_j0_tendon_reaches_j1_plus_j2(servo):
    tb = build_testbed(options=ModelOptions(gravity=False, servo=servo))
    tb.set_hand_posture(np.zeros(24))
    tb.set_base_target(np.zeros(3))
    cmd = np.zeros(20)
    for f in ("FF", "MF", "RF", "LF"):
        cmd[ACTUATOR_NAMES.index(f"rh_{f}J0")] = 1.2
    tb.set_commands(cmd)
    tb.step(int(round(1.5 / tb.model.opt.timestep)))  # 1.5 s
    q = tb.q_measured()
    for f in ("FF", "MF", "RF", "LF"):
        j1, j2 = q[JOINT_NAMES.index(f"rh_{f}J1")], q[JOINT_NAMES.index(f"rh_{f}J2")]
        assert j1 + j2 == pytest.approx(1.2, abs=0.03), f
        assert j1 == pytest.approx(j2, abs=0.05), f  # free space, no gravity: an even split


def test_pre_shapes_do_not_collide_with_themselves():
    tb = build_testbed()
    for grasp, q in PRE_SHAPES.items():
        tb.set_hand_posture(q)
        assert tb.hand_hand_pairs() == [], grasp


def test_objects_file_loads_and_covers_the_thesis_tables():
    objects = load_objects()
    by = objects_by_name(objects)
    counts = {g: sum(o.grasp == g for o in objects) for g in ("medium-wrap", "power-sphere", "lateral-pinch")}
    assert counts == {"medium-wrap": 9, "power-sphere": 7, "lateral-pinch": 7}
    assert by["medicine_tube"].model == {"kind": "cylinder", "radius": 0.01, "half_length": 0.05}
    assert by["rice_bottle"].model["radius"] == pytest.approx(0.04)
    assert by["speaker"].model["radius"] == pytest.approx(0.055)
    assert by["metal_can"].thesis["hand-centric"] == {"shaking": 0, "manual": 0}
    assert by["speaker"].thesis["object-centric"] == {"shaking": 3, "manual": 2}
    assert by["hunger_games"].model["half_extents"][0] == pytest.approx(0.015)
    for o in objects:
        assert set(o.thesis) == {"hand-centric", "object-centric"}, o.name
        assert o.mass > 0 and o.friction > 0


@pytest.mark.parametrize(
    "patch, message",
    [
        ({"model": {"kind": "cylinder", "radius": -0.01, "half_length": 0.05}}, "positive"),
        ({"model": {"kind": "sphere", "radius": 0.02}}, "modelled as a cylinder"),
        ({"colour": "red"}, "unknown keys"),
        ({"thesis": {"hand-centric": {"shaking": 6, "manual": 1}}}, "0..5"),
        ({"mass": 50.0}, "implausible"),
        ({"parts": [{"shape": "cone", "radius": 0.01}]}, "shape"),
    ],
)
def test_objects_validation_rejects_bad_entries(patch, message):
    raw = {"name": "x", "grasp": "medium-wrap", "model": {"kind": "cylinder", "radius": 0.02, "half_length": 0.05}, "mass": 0.1, "friction": 0.5}
    raw.update(patch)
    with pytest.raises(ObjectsError, match=message):
        parse_object(raw)


@pytest.mark.skipif(
    find_daemon() is None and os.environ.get("VMGRASP_REQUIRE_DAEMON") != "1", reason="no hand-daemon binary (cargo build)"
)
def test_placement_policy_matches_the_daemon():
    by = objects_by_name(load_objects())
    for name in ("medicine_tube", "rice_bottle", "tennis_ball", "hunger_games"):
        o = by[name]
        assert policy_position(o.model) == pytest.approx(placement_from_daemon(o), abs=1e-6), name


def test_base_schedule_reaches_the_thesis_accelerations():
    cfg = ProtocolConfig()
    segs = base_schedule(cfg)
    peaks = {}
    for s in segs:
        for t in np.linspace(0, s.duration, 200):
            peaks[s.phase] = max(peaks.get(s.phase, 0.0), float(np.linalg.norm(s.f(t)[2])))
    assert peaks["shake1"] == pytest.approx(0.09 * (2 * math.pi * 0.5) ** 2, rel=0.01)
    assert peaks["shake2"] == pytest.approx(3.553, rel=0.01)
    assert peaks["shake3"] == pytest.approx(14.21, rel=0.01)
    assert sum(s.duration for s in segs) > 40.0


class _Recorder(PostureServoController):
    """A posture servo whose step also takes qd (the compiled controllers' signature)."""

    def step(self, t, q_measured, qd_measured=None):  # type: ignore[override]
        self.got_qd = qd_measured is not None and np.shape(qd_measured) == (24,)
        self.__dict__.setdefault("times", []).append(t)
        return super().step(t, q_measured)


def test_cylinder_runs_the_whole_protocol():
    o = objects_by_name(load_objects())["printed_cylinder"]
    c = _Recorder(PRE_SHAPES["medium-wrap"], PostureServoController.for_grasp("medium-wrap").closed)
    cfg = ProtocolConfig.quick()
    cfg.record = True
    r = run_trial(c, o, cfg)
    # The whole protocol: the posture servo holds the cylinder through the last shaking stage
    # (thesis Table 4.1: score 5, "did not fall at all").
    assert (r.score, r.dropped_in) == (5, None), (r.score, r.dropped_in, r.drop_time_s)
    assert c.got_qd
    # the controller's clock is the tick clock k · tick_s, bit for bit the daemon's n · period
    # (not the physics time summed over 1 ms sub-steps, which drifts by rounding)
    assert c.times == [k * cfg.tick_s for k in range(len(c.times))] and len(c.times) > 1000
    assert r.contacts_at_start == 0  # pitfall 6: no interpenetration at t = 0
    assert r.contacts_closed > 0 and r.links_touching_closed >= 3
    assert r.max_penetration_mm < 5.0
    assert set(r.slip_mm) >= {"release", "lift"}
    assert r.sim_time_s > 2.0
    row = r.row()
    for key in ("score", "max_slip_mm", "max_penetration_mm", "contacts_at_start", "start_shift_mm"):
        assert key in row
    # every phase, in the protocol's order; the base followed its trajectory: lifted by 10 cm
    # before shaking
    phases = [str(p) for i, p in enumerate(r.trace["phase"]) if i == 0 or p != r.trace["phase"][i - 1]]
    assert phases == ["close", "release", "lift", "hold", "shake1", "shake2", "shake3"], phases
    base = r.trace["base"]
    hold = r.trace["phase"] == "hold"
    assert base[hold][-1][2] == pytest.approx(0.10, abs=0.005)


def test_controller_with_other_joint_names_is_refused():
    o = objects_by_name(load_objects())["printed_cylinder"]
    c = PostureServoController.for_grasp("medium-wrap")
    c.joint_names = tuple(reversed(JOINT_NAMES))
    with pytest.raises(ValueError, match="joint_names"):
        run_trial(c, o, ProtocolConfig.quick())


def test_commands_from_posture_sums_j1_j2():
    q = np.zeros(24)
    q[JOINT_NAMES.index("rh_MFJ1")] = 0.3
    q[JOINT_NAMES.index("rh_MFJ2")] = 0.5
    c = commands_from_posture(q)
    assert c[ACTUATOR_NAMES.index("rh_MFJ0")] == pytest.approx(0.8)


def test_bench_cli_writes_csv_and_markdown(tmp_path):
    from vmgrasp.testbed import bench

    rc = bench.main(["--grasp", "power-sphere", "--objects", "tennis_ball", "--quick", "--randomise", "--seed", "3", "--out", str(tmp_path), "--quiet"])
    assert rc == 0
    csv_text = (tmp_path / "trials.csv").read_text().splitlines()
    assert csv_text[0].startswith("strategy,trial,seed,object") and len(csv_text) == 2
    md = (tmp_path / "summary.md").read_text()
    assert "| Tennis ball | power-sphere |" in md and "HC 5 / OC 5" in md


def test_png_writer(tmp_path):
    from vmgrasp.testbed.snapshot import write_png

    img = np.zeros((4, 5, 3), dtype=np.uint8)
    img[1, 2] = (255, 0, 0)
    write_png(tmp_path / "a.png", img)
    data = (tmp_path / "a.png").read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and b"IHDR" in data and data.endswith(b"IEND\xaeB`\x82")


def test_vmgrasp_controller_adapter_with_a_stand_in_core(monkeypatch):
    """The adapter's calls follow vmgrasp's Profile/Controller API (_core.pyi), checked with a
    stand-in core that records the calls (the compiled controllers in the loop are tested
    below)."""
    import vmgrasp
    from vmgrasp.testbed.controllers import vmgrasp_controller

    servo = PostureServoController.for_grasp("medium-wrap")
    calls = {}

    class FakeController:
        joint_names = list(JOINT_NAMES)
        actuator_names = list(ACTUATOR_NAMES)
        kind = "fake object-centric medium-wrap"
        tick_s = 0.008
        pre_shape = servo.pre_shape
        object = {"kind": "cylinder", "position": [0.0, -0.045, 0.3195715594994752], "rotation": np.eye(3)}

        def step(self, t, q_measured, qd_measured=None, out=None):
            calls["qd"] = qd_measured is not None
            out[:] = servo.step(t, q_measured)
            return out

    class FakeProfile:
        natural_duration = 2.0

        @staticmethod
        def load(path):
            calls["profile"] = path
            return FakeProfile()

        def controller(self, object_spec=None):
            calls["object"] = object_spec
            return FakeController()

    monkeypatch.setitem(vmgrasp.__dict__, "Profile", FakeProfile)
    o = objects_by_name(load_objects())["printed_cylinder"]
    c = vmgrasp_controller("configs/object-centric_medium-wrap.toml", o.object_spec())
    assert calls["object"] == "cylinder:radius=0.025,half_length=0.06"
    r = run_trial(c, o, ProtocolConfig.quick())
    # The stand-in steers as the posture servo, which holds the cylinder (see
    # test_cylinder_runs_the_whole_protocol): the adapter drove it through the whole protocol.
    assert calls["qd"] and (r.score, r.dropped_in) == (5, None), (r.score, r.dropped_in)
    assert r.placement == pytest.approx((0.0, -0.045, 0.3195715594994752))


def test_bench_trials_are_reproducible_from_the_seed(tmp_path):
    import csv

    from vmgrasp.testbed import bench

    def run(out):
        args = ["--grasp", "medium-wrap", "--objects", "printed_cylinder", "--quick", "--randomise", "--seed", "7", "--out", str(out), "--quiet"]
        assert bench.main(args) == 0
        rows = list(csv.DictReader(open(out / "trials.csv")))
        return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]

    a, b = run(tmp_path / "a"), run(tmp_path / "b")
    assert a == b
    assert a[0]["size_factor"] != "1.0"  # randomised


def test_bench_draws_each_trial_from_its_own_stream_so_a_subset_run_repeats_the_full_run():
    import types

    from vmgrasp.testbed import bench

    args = types.SimpleNamespace(**bench.RANDOMISE_DEFAULTS)
    objects = load_objects()
    full = {(o.name, s.trial): s for o, s in bench.trial_setups(objects, 3, 1, args)}
    assert len(full) == 3 * len(objects)
    subset = [o for o in objects if o.name in ("ping_pong_ball", "sapiens")]
    for o, s in bench.trial_setups(subset, 2, 1, args):
        assert s == full[(o.name, s.trial)], o.name
    # a different seed, a different draw
    other = {(o.name, s.trial): s for o, s in bench.trial_setups(subset, 1, 2, args)}
    assert all(other[k] != full[k] for k in other)


# ---------------------------------------------------------------- the compiled controllers

#: One object of the thesis' set per grasp (thesis OC shaking score 5 for all three). The
#: lateral pinch's books (dragon ball, hunger games, sapiens) drop at release in this testbed
#: (the index barely squeezes: see testbed/REPORT.md); the small wooden piece holds.
GRASP_OBJECTS = {"medium-wrap": "printed_cylinder", "power-sphere": "tennis_ball", "lateral-pinch": "small_wood_piece"}


def _oc_controller(grasp: str, obj):
    from vmgrasp.testbed.bench import make_controller

    return make_controller("object-centric", obj)


def test_bench_profiles_folder_picks_the_profiles_and_a_missing_one_is_refused(tmp_path, capsys):
    """`--profiles DIR`: the controllers come from DIR/<strategy>_<grasp>.toml (the tuned
    variants here, whose contact start differs from Appendix C's); a folder without the
    profile is refused before any trial runs, naming the file."""
    from vmgrasp.testbed import bench

    o = objects_by_name(load_objects())["printed_cylinder"]
    tuned = bench.profile_path("object-centric", "medium-wrap", CONFIGS / "tuned")
    assert tuned == CONFIGS / "tuned" / "object-centric_medium-wrap.toml"
    assert "contact_start" in tuned.read_text()
    c_tuned = bench.make_controller("object-centric", o, CONFIGS / "tuned")
    c_default = bench.make_controller("object-centric", o)
    q = np.asarray(c_default.pre_shape)
    steps = lambda c: [np.array(c.step(k * 0.008, q)) for k in range(1, 200)]
    assert not np.array_equal(steps(c_tuned)[-1], steps(c_default)[-1]), "the tuned profile was not used"
    rc = bench.main(["--strategy", "object-centric", "--grasp", "medium-wrap", "--profiles", str(tmp_path), "--out", str(tmp_path / "out"), "--quiet"])
    assert rc == 2
    err = capsys.readouterr().err
    assert str(tmp_path / "object-centric_medium-wrap.toml") in err and "--profiles" in err
    assert not (tmp_path / "out" / "trials.csv").exists()


@pytest.mark.parametrize("grasp", sorted(GRASP_OBJECTS))
def test_compiled_controller_frames_match_the_mujoco_hand(grasp):
    """The controllers' world frame is the hand's URDF root frame (rh_forearm in MuJoCo):
    vm-core's forward kinematics (Controller.reset_to + frame_position) and MuJoCo's agree to
    1e-6 m at the pre-shape and at random postures within the joint limits."""
    from vmgrasp.testbed.controllers import fk_mismatch

    o = objects_by_name(load_objects())[GRASP_OBJECTS[grasp]]
    c = _oc_controller(grasp, o)
    tb = build_testbed()
    m = tb.model
    lo, hi = m.jnt_range[tb.joint_ids, 0], m.jnt_range[tb.joint_ids, 1]
    rng = np.random.default_rng(5)
    for q in [c.pre_shape, *(rng.uniform(lo, hi) for _ in range(3))]:
        err = fk_mismatch(c, tb, q)
        assert max(err.values()) < 1e-6, err


@pytest.mark.parametrize("grasp", sorted(GRASP_OBJECTS))
def test_compiled_controller_object_is_where_mujoco_puts_it(grasp):
    """The told object (the controller's object pose, hand frame) and the MuJoCo object agree:
    position, rotation, and the primitive's axis convention (vm-grasp cylinders run along the
    object's x, so do the testbed's)."""
    from vmgrasp.testbed.model import HandPose, ObjectPlacement
    from vmgrasp.testbed.protocol import _controller_rotation, object_placement

    o = objects_by_name(load_objects())[GRASP_OBJECTS[grasp]]
    c = _oc_controller(grasp, o)
    told = c.object
    assert told["kind"] == o.model["kind"]
    place = object_placement(c, o)
    rot = np.asarray(_controller_rotation(c))
    tb = build_testbed(o, ObjectPlacement(place, tuple(map(tuple, rot))), HandPose.preset("thumb-up", place))
    m, d = tb.model, tb.data
    mujoco.mj_forward(m, d)
    root = m.body("rh_forearm").id
    r0, p0 = d.xmat[root].reshape(3, 3), d.xpos[root]
    ob = m.body("object").id
    assert r0.T @ (d.xpos[ob] - p0) == pytest.approx(np.asarray(told["position"]), abs=1e-9)
    assert r0.T @ d.xmat[ob].reshape(3, 3) == pytest.approx(np.asarray(told["rotation"]), abs=1e-9)
    g = m.geom("object_0").id
    gr = r0.T @ d.geom_xmat[g].reshape(3, 3)
    if told["kind"] == "cylinder":
        # MuJoCo cylinders run along the geom's z; the told one along the object's x
        assert abs(gr[:, 2] @ np.asarray(told["rotation"])[:, 0]) == pytest.approx(1.0, abs=1e-9)
        assert m.geom_size[g][:2] == pytest.approx([told["radius"], told["half_length"]], abs=1e-12)
    elif told["kind"] == "box":
        assert gr == pytest.approx(np.asarray(told["rotation"]), abs=1e-9)
        assert m.geom_size[g] == pytest.approx(told["half_extents"], abs=1e-12)
    else:
        assert m.geom_size[g][0] == pytest.approx(told["radius"], abs=1e-12)


@pytest.mark.parametrize("grasp", sorted(GRASP_OBJECTS))
def test_object_centric_controller_holds_through_the_protocol(grasp):
    """Issue 7: the object-centric controller in the loop (8 ms ticks, measured q and qd,
    2 ms physics) closes on a representative object of the thesis' set in its natural closing
    time and holds it through lift and the three shaking stages (quick timings: one cycle
    per stage, the thesis' accelerations): score >= 4. With the soft servo it was written for
    (issue 7, now `servo="legacy"`): with Shadow's driver servo (the default since issue 13)
    the small wooden piece falls in shaking stage 1 (score 2, REPORT.md), a known regression
    of that object; the default servo's holding tests are the ones below."""
    o = objects_by_name(load_objects())[GRASP_OBJECTS[grasp]]
    c = _oc_controller(grasp, o)
    r = run_trial(c, o, ProtocolConfig.quick(), ModelOptions(servo="legacy"))
    assert r.contacts_at_start == 0
    assert r.contacts_closed > 0
    assert r.score >= 4, (r.score, r.dropped_in, r.slip_mm, r.contacts_closed, r.links_touching_closed)


#: Issue 13: for each grasp an object the object-centric controller dropped at release with the
#: earlier soft servo (REPORT.md, issue 7: metal can 0, petanque ball 0, dragon ball 0) and
#: holds with Shadow's driver servo (the testbed default). The billiard ball, the issue's
#: suggestion for the sphere, needs the thumb fix as well: the test after this one.
HELD_SINCE_ISSUE_13 = {"medium-wrap": "metal_can", "power-sphere": "petanque_ball", "lateral-pinch": "dragon_ball"}


@pytest.mark.parametrize("grasp", sorted(HELD_SINCE_ISSUE_13))
def test_object_centric_controller_holds_what_the_soft_servo_dropped(grasp):
    o = objects_by_name(load_objects())[HELD_SINCE_ISSUE_13[grasp]]
    c = _oc_controller(grasp, o)
    r = run_trial(c, o, ProtocolConfig.quick())
    assert r.contacts_at_start == 0
    assert r.score >= 4, (r.score, r.dropped_in, r.slip_mm, r.grip_closed_N)
    # the grip report: the object is squeezed by more than its weight at the end of closing
    assert sum(r.grip_closed_N.values()) > 9.81 * o.mass, r.grip_closed_N


def test_object_centric_power_sphere_thumb_holds_the_billiard_ball():
    """Issue 13, defect 3a: with Appendix C's constant thumb damper the power sphere's thumb
    never reaches a ball of Ø 6 cm or less and the billiard ball (Ø 5 cm) drops at release
    (score 0, no thumb contact, REPORT.md). The default profile fades the damper on such balls
    (`thumb_fade_radius`) and springs the wrist (`thumb_fade_wrist_stiffness`): with the
    default servo the ball holds (score >= 4) and the thumb presses on it at the end of closing."""
    o = objects_by_name(load_objects())["billiard_ball"]
    c = _oc_controller("power-sphere", o)
    r = run_trial(c, o, ProtocolConfig.quick())
    assert r.contacts_at_start == 0
    assert r.score >= 4, (r.score, r.dropped_in, r.slip_mm, r.grip_closed_N)
    assert r.grip_closed_N["th"] > 9.81 * o.mass, r.grip_closed_N
    assert sum(r.grip_closed_N.values()) > 9.81 * o.mass, r.grip_closed_N


def test_pad_patch_radius_gives_the_distal_contacts_hertzian_torsional_friction():
    """Issue 13, soft fingertip pads (ModelOptions.pad_patch_radius): off by default (no explicit
    pairs, condim 3); with a 5 mm patch every distal phalanx meets the object through a condim-4
    pair whose torsional coefficient is (3π/16)·μ·a, and a resting contact is generated once
    (the body-pair exclude drops the default condim-3 contact)."""
    from vmgrasp.testbed.model import PAD_BODIES, ObjectPlacement, pad_torsional_friction

    o = objects_by_name(load_objects())["hunger_games"]
    placement = ObjectPlacement(position=policy_position(o.model))
    assert build_testbed(o, placement).model.npair == 0
    for bad in (-0.001, float("nan")):  # refused, not silently point contacts
        with pytest.raises(ValueError, match="pad_patch_radius"):
            build_testbed(o, placement, options=ModelOptions(pad_patch_radius=bad))
    tb = build_testbed(o, placement, options=ModelOptions(pad_patch_radius=0.005))
    m = tb.model
    assert m.npair == len(PAD_BODIES) * len(o.parts)
    assert pad_torsional_friction(0.5, 0.005) == pytest.approx(3 * math.pi / 16 * 0.5 * 0.005)
    for i in range(m.npair):
        assert m.pair_dim[i] == 4
        assert m.pair_friction[i][:3] == pytest.approx([o.friction, o.friction, pad_torsional_friction(o.friction, 0.005)])
    # a distal phalanx pressed on the object: its contacts are the pair's (dim 4), none doubled
    d = tb.data
    g = m.pair_geom1[0]
    body = m.geom_bodyid[g]
    obj_geom = m.pair_geom2[0]
    d.qpos[:] = m.qpos0
    mujoco.mj_forward(m, d)
    # move the object onto the distal geom's centre (free joint: the object's first 3 qpos)
    adr = m.jnt_qposadr[m.joint("object_free").id]
    d.qpos[adr : adr + 3] = d.geom_xpos[g]
    mujoco.mj_forward(m, d)
    dims = [d.contact[i].dim for i in range(d.ncon) if {m.geom_bodyid[d.contact[i].geom[0]], m.geom_bodyid[d.contact[i].geom[1]]} == {body, m.geom_bodyid[obj_geom]}]
    assert dims and set(dims) == {4}, dims


def test_actuator_kp_scale_scales_the_hand_servos_only():
    tb = build_testbed(options=ModelOptions(actuator_kp_scale=5.0, servo="legacy"))
    m = tb.model
    a = tb.actuator_ids[ACTUATOR_NAMES.index("rh_FFJ0")]
    assert m.actuator_gainprm[a, 0] == pytest.approx(2.5) and m.actuator_biasprm[a, 1] == pytest.approx(-2.5)
    assert m.actuator_forcerange[a] == pytest.approx([-1.0, 1.0])


def test_object_extent_of_every_shape():
    by = objects_by_name(load_objects())
    assert by["tennis_ball"].extent() == pytest.approx(by["tennis_ball"].model["radius"])
    for o in load_objects():
        assert o.extent() > 0, o.name


def test_tell_start_shift_moves_the_told_object_with_the_real_one():
    o = objects_by_name(load_objects())["dragon_ball"]
    c = _oc_controller("lateral-pinch", o)
    told0 = np.asarray(c.object["position"])
    cfg = ProtocolConfig.quick()
    cfg.tell_start_shift = True
    cfg.close_s = 0.1
    r = run_trial(c, o, cfg)
    assert r.start_shift_mm != (0.0, 0.0, 0.0)
    assert np.asarray(c.object["position"]) == pytest.approx(told0 + np.asarray(r.start_shift_mm) / 1000.0, abs=1e-9)
    assert np.asarray(c.object["rotation"]) == pytest.approx(np.eye(3), abs=1e-12)


def _resting_penetration(name: str, push_n: float, solimp) -> float:
    """How deep (m) the object ``name`` sinks into the floor, pressed down with ``push_n`` (N)
    plus its weight, after 0.3 s at rest, with the contact impedance ``solimp``."""
    o = objects_by_name(load_objects())[name]
    tb = build_testbed(o, ObjectPlacement((0.0, -0.05, 0.33)), options=ModelOptions(solimp=solimp))
    radius = float(o.model["radius"])
    tb.move_object([-0.5, -0.5, radius + 0.001])  # on the floor, far from the hand
    tb.release_support()
    tb.data.xfrc_applied[tb.object_body, 2] = -push_n
    for _ in range(300):
        tb.physics_step()
    m, d = tb.model, tb.data
    floor = m.geom("floor").id
    depths = [-d.contact[i].dist for i in range(d.ncon) if floor in (d.contact[i].geom[0], d.contact[i].geom[1])]
    assert depths, "the object rests on the floor"
    return max(depths)


def test_light_objects_sink_into_contacts_by_force_per_mass_and_the_default_keeps_it_shallow():
    """MuJoCo's soft contacts: a body of mass m pressed with F sinks ≈ (1 − dmax)·τ²·F/m (τ =
    solref's time constant). The 2.7 g ping pong ball under a grip-sized 30 N sinks 2.8 mm with
    testbed.md's dmax 0.99 (the ball then creeps out of a squeezing hand, issue 13) and a tenth
    of that with the default 0.999; a 700 g petanque ball barely sinks with either (less than
    solimp's 0.1 mm width, where the impedance is still below dmax and the formula overstates
    the stiffness)."""
    tau = ModelOptions().solref[0]
    old = (0.5, 0.99, 0.0001)
    assert ModelOptions().solimp == (0.5, 0.999, 0.0001)
    mass = objects_by_name(load_objects())["ping_pong_ball"].mass
    assert mass == 0.0027
    depths = {}
    for solimp in (old, ModelOptions().solimp):
        depths[solimp] = _resting_penetration("ping_pong_ball", 30.0, solimp)
        expected = (1.0 - solimp[1]) * tau**2 * (30.0 + mass * 9.81) / mass
        assert depths[solimp] == pytest.approx(expected, rel=0.2), solimp
        assert _resting_penetration("petanque_ball", 30.0, solimp) < 0.0001, solimp
    assert depths[old] > 0.002  # m; measured 2.8 mm
    assert depths[ModelOptions().solimp] < 0.0005  # measured 0.3 mm


def test_bench_refuses_a_bad_solimp():
    from vmgrasp.testbed.bench import parse_args

    assert parse_args(["--solimp", "0.5,0.99,0.0001"]).solimp == (0.5, 0.99, 0.0001)
    for bad in ("0.5,0.99", "0.5,1.0,0.0001", "0.5,0.99,0", "a,b,c"):
        with pytest.raises(SystemExit):
            parse_args(["--solimp", bad])
