"""MuJoCo model of the right Shadow hand from the project's URDF, a movable base, one object.

Built with MuJoCo's URDF import (``fusestatic="false"`` so that every URDF link keeps its body)
and then edited with ``mujoco.MjSpec`` (facts in ``docs/design/testbed.md``):

* the 24 URDF hinge joints, names and ranges as in the URDF (checked by name), with damping
  0.05 N·m·s/rad (wrist 0.5), armature 2e-4 kg·m² and frictionloss 0.01 N·m;
* 20 actuators in the Shadow driver's order (``ACTUATOR_JOINTS``); FF/MF/RF/LF J0 drive a fixed
  tendon J1 + J2: one torque on both joints, the split is free. Two servo models
  (``ModelOptions.servo``): ``"shadow"`` (default) = the real hand's host-side position PID at
  1 kHz with its deadband and max_force clamp, from Shadow's public driver configuration
  (:mod:`.servo`; physics at 1 ms); ``"legacy"`` = MuJoCo position actuators with testbed.md's
  Menagerie gains (kp fingers 1 N·m/rad, ±1 N·m; physics at 2 ms), the model before issue 13;
* collision geometry: the URDF's primitives (palm and metacarpal boxes, forearm cylinder;
  phalanx cylinders become capsules of the same radius and overall length by default, see
  ``ModelOptions.phalanx_geom``); contacts ``solref 0.005 1``, ``solimp 0.5 0.999 0.0001``
  (testbed.md's dmax 0.99 until issue 13: ``ModelOptions.solimp``), friction 1, elliptic
  cones, impratio 10, timestep 2 ms, ``implicitfast``;
* a movable base: three world-axis slide joints on ``rh_forearm`` with stiff position servos
  (feed-forward of the trajectory's velocity, acceleration and gravity, see
  :meth:`Testbed.set_base_target`), so that the hand can lift and shake;
* one object as a free body (primitives from :mod:`.objects`, the object's mass and friction,
  the hand's contact parameters, contact priority 1) held at its start pose by a **support**:
  a weld equality to a mocap body, switched off by :meth:`Testbed.release_support` (a hand
  holding the object in place while the fingers close, as in the thesis; no geometry that
  the fingers could hit);
* a floor that only objects collide with, for pictures (the score does not use it).
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

try:  # pragma: no cover - exercised by the import itself
    import mujoco
except ImportError as e:  # pragma: no cover
    raise ImportError("vmgrasp.testbed needs MuJoCo: pip install mujoco (see scripts/setup.sh)") from e

from .objects import Part, TestObject
from .servo import ServoGains, ShadowServo, back_emf_actuators, back_emf_damping, effort_limit, si_gains

#: The 24 hand joints in URDF (model q) order (vm-grasp ``hand::JOINT_NAMES``).
JOINT_NAMES: Tuple[str, ...] = (
    "rh_WRJ2", "rh_WRJ1",
    "rh_FFJ4", "rh_FFJ3", "rh_FFJ2", "rh_FFJ1",
    "rh_MFJ4", "rh_MFJ3", "rh_MFJ2", "rh_MFJ1",
    "rh_RFJ4", "rh_RFJ3", "rh_RFJ2", "rh_RFJ1",
    "rh_LFJ5", "rh_LFJ4", "rh_LFJ3", "rh_LFJ2", "rh_LFJ1",
    "rh_THJ5", "rh_THJ4", "rh_THJ3", "rh_THJ2", "rh_THJ1",
)  # fmt: skip

#: The 20 actuators in the Shadow driver's order with the joints each drives
#: (vm-grasp ``hand::ACTUATOR_JOINTS``); J0 = J1 + J2.
ACTUATOR_JOINTS: Tuple[Tuple[str, Tuple[str, ...]], ...] = (
    ("rh_WRJ1", ("rh_WRJ1",)),
    ("rh_WRJ2", ("rh_WRJ2",)),
    ("rh_FFJ0", ("rh_FFJ1", "rh_FFJ2")),
    ("rh_FFJ3", ("rh_FFJ3",)),
    ("rh_FFJ4", ("rh_FFJ4",)),
    ("rh_MFJ0", ("rh_MFJ1", "rh_MFJ2")),
    ("rh_MFJ3", ("rh_MFJ3",)),
    ("rh_MFJ4", ("rh_MFJ4",)),
    ("rh_RFJ0", ("rh_RFJ1", "rh_RFJ2")),
    ("rh_RFJ3", ("rh_RFJ3",)),
    ("rh_RFJ4", ("rh_RFJ4",)),
    ("rh_LFJ0", ("rh_LFJ1", "rh_LFJ2")),
    ("rh_LFJ3", ("rh_LFJ3",)),
    ("rh_LFJ4", ("rh_LFJ4",)),
    ("rh_LFJ5", ("rh_LFJ5",)),
    ("rh_THJ1", ("rh_THJ1",)),
    ("rh_THJ2", ("rh_THJ2",)),
    ("rh_THJ3", ("rh_THJ3",)),
    ("rh_THJ4", ("rh_THJ4",)),
    ("rh_THJ5", ("rh_THJ5",)),
)
ACTUATOR_NAMES: Tuple[str, ...] = tuple(a for a, _ in ACTUATOR_JOINTS)

#: Legacy servo (``ModelOptions.servo = "legacy"``): position-servo gain kp (N·m/rad) and force
#: limit (N·m) per actuator (testbed.md, after the Menagerie Shadow hand E3M5; a simulation
#: convenience 5-10× softer than Shadow's driver).
ACTUATOR_GAINS: Dict[str, Tuple[float, float]] = {
    "rh_WRJ1": (8.0, 5.0),
    "rh_WRJ2": (10.0, 10.0),
    "rh_THJ5": (0.4, 3.0),
    "rh_THJ4": (1.0, 2.0),
    "rh_THJ3": (0.5, 1.0),
    "rh_THJ2": (1.5, 1.0),
    "rh_THJ1": (1.0, 1.0),
    **{f"rh_{f}J0": (0.5, 1.0) for f in ("FF", "MF", "RF", "LF")},
    **{f"rh_{f}J{j}": (1.0, 1.0) for f in ("FF", "MF", "RF", "LF") for j in (3, 4)},
    "rh_LFJ5": (1.0, 1.0),
}

#: Hand-hand body pairs whose collision geometry overlaps in the joints' normal range (the
#: URDF primitives are coarse at the knuckles and the thumb base); MuJoCo already skips
#: parent-child pairs.
HAND_EXCLUDES: Tuple[Tuple[str, str], ...] = (
    ("rh_forearm", "rh_palm"),
    ("rh_palm", "rh_ffproximal"),
    ("rh_palm", "rh_mfproximal"),
    ("rh_palm", "rh_rfproximal"),
    ("rh_palm", "rh_lfproximal"),
    ("rh_palm", "rh_thproximal"),
    ("rh_palm", "rh_thmiddle"),
    ("rh_lfmetacarpal", "rh_lfproximal"),
    ("rh_lfmetacarpal", "rh_rfproximal"),
    ("rh_lfmetacarpal", "rh_thproximal"),
    ("rh_thproximal", "rh_thmiddle"),
)

#: Per-finger groups of the grip report (:meth:`Testbed.finger_normal_forces`).
GRIP_GROUPS = ("ff", "mf", "rf", "lf", "th", "palm")


def grip_group(body: str) -> str:
    """The grip group of a hand body: its finger (``rh_ffdistal`` → ff; ``rh_lfmetacarpal`` →
    lf), else palm."""
    key = body[3:5] if body.startswith("rh_") else ""
    return key if key in GRIP_GROUPS[:5] else "palm"


FINGERTIP_BODIES = ("rh_fftip", "rh_mftip", "rh_rftip", "rh_lftip", "rh_thtip")

#: The bodies whose contacts get soft-pad torsional friction (``ModelOptions.pad_patch_radius``):
#: the distal phalanges, which carry the Shadow hand's soft tactile fingertips.
PAD_BODIES = ("rh_ffdistal", "rh_mfdistal", "rh_rfdistal", "rh_lfdistal", "rh_thdistal")

#: Torsional friction of a circular contact patch of radius a under a Hertzian pressure
#: p(r) = p0·√(1 − r²/a²): the largest friction moment is (3π/16)·μ·a·N, so MuJoCo's torsional
#: coefficient (a length: moment / normal force) is (3π/16)·μ·a.
HERTZ_TORSION_FACTOR = 3.0 * math.pi / 16.0


def pad_torsional_friction(sliding_friction: float, patch_radius: float) -> float:
    """MuJoCo's torsional friction coefficient (m) of a soft pad's Hertzian contact patch of
    radius ``patch_radius`` (m) with sliding friction ``sliding_friction``."""
    return HERTZ_TORSION_FACTOR * sliding_friction * patch_radius


BASE_AXES = ("x", "y", "z")


def project_root() -> Path:
    """The repository root: ``VMGRASP_ROOT``, else the first folder holding
    ``urdf/shadow_hand_right.urdf`` and ``crates/vm-grasp`` above this file (a source checkout) or above the current
    directory (an installed package run from the checkout, as scripts/test.sh does)."""
    env = os.environ.get("VMGRASP_ROOT")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    cwd = Path.cwd().resolve()
    for parent in [*here.parents, cwd, *cwd.parents]:
        if (parent / "urdf" / "shadow_hand_right.urdf").is_file() and (parent / "crates" / "vm-grasp").is_dir():
            return parent
    raise FileNotFoundError(f"cannot find urdf/shadow_hand_right.urdf above {here} or {cwd}; set VMGRASP_ROOT")


def default_urdf() -> Path:
    return project_root() / "urdf" / "shadow_hand_right.urdf"


def _quat_from_matrix(r: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(r, dtype=float).reshape(9))
    return q


def _matrix_from_quat(q: Sequence[float]) -> np.ndarray:
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(q, dtype=float))
    return m.reshape(3, 3)


@dataclass(frozen=True)
class HandPose:
    """Pose of the hand's URDF frame (= ``rh_forearm``) in the world at the start.

    ``rotation`` columns are the world directions of the hand's x (radial, thumb side),
    y (back of the hand; the palm faces −y) and z (along the fingers) axes.
    """

    position: Tuple[float, float, float]
    rotation: Tuple[Tuple[float, float, float], ...]

    #: Presets: the fingers point along world +x in all three.
    PRESETS = {
        # thumb up, palm facing world +y: a cylinder along the hand's x stands upright.
        "thumb-up": ((0.0, 0.0, 1.0), (0.0, -1.0, 0.0), (1.0, 0.0, 0.0)),
        # palm facing down (world −z): the object hangs in the fingers.
        "palm-down": ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
        # palm facing up: the object rests on the palm once released.
        "palm-up": ((0.0, 0.0, 1.0), (-1.0, 0.0, 0.0), (0.0, -1.0, 0.0)),
    }

    @staticmethod
    def preset(name: str, grasp_point_hand: Sequence[float], grasp_point_world: Sequence[float] = (0.0, 0.0, 0.3)) -> "HandPose":
        """The preset orientation ``name``, placed so that ``grasp_point_hand`` (hand frame)
        is at ``grasp_point_world``."""
        try:
            rows = HandPose.PRESETS[name]
        except KeyError:
            raise ValueError(f"unknown hand orientation {name!r}; one of {sorted(HandPose.PRESETS)}") from None
        r = np.array(rows, dtype=float)
        p = np.asarray(grasp_point_world, dtype=float) - r @ np.asarray(grasp_point_hand, dtype=float)
        return HandPose(tuple(p), tuple(tuple(row) for row in r))  # type: ignore[arg-type]

    @property
    def matrix(self) -> np.ndarray:
        return np.array(self.rotation, dtype=float)

    def to_world(self, p_hand: Sequence[float]) -> np.ndarray:
        return np.asarray(self.position) + self.matrix @ np.asarray(p_hand, dtype=float)


#: The grasp's default hand orientation: medium wrap thumb up (upright cylinder, as the thesis
#: observed its objects grasped); power sphere palm down (the ball hangs in the fingers);
#: lateral pinch thumb up, the box lying flat between the thumb above and the index below (the
#: thesis: "the thumb moves into position just above the index finger middle phalanx", §4.2.3;
#: the fingers on "the top and bottom surfaces of a box-like object", §5.2.4). Until issue 13
#: (2026-12-24) the pinch was palm down: the book's weight then shears the pinch and its centre
#: hangs ≈ 10 cm out along the fingers, which MuJoCo's point contacts cannot hold (REPORT.md).
DEFAULT_ORIENTATION = {"medium-wrap": "thumb-up", "power-sphere": "palm-down", "lateral-pinch": "thumb-up"}


SERVOS = ("shadow", "legacy")
#: How the controller drives the hand (``ModelOptions.actuation``): position commands through a
#: servo, or joint torques (issue 16).
ACTUATIONS = ("position", "effort")


@dataclass
class ModelOptions:
    """Physics parameters (defaults: testbed.md; the servo: :mod:`.servo`)."""

    #: Hand servo model: "shadow" (the driver's position PID at 1 kHz, :mod:`.servo`) or
    #: "legacy" (MuJoCo position actuators with testbed.md's gains).
    servo: str = "shadow"
    #: Physics step (s); None: 1 ms with the shadow servo (the driver's 1 kHz loop), 2 ms legacy.
    timestep: Optional[float] = None
    #: "capsule": each phalanx cylinder becomes a capsule of the same radius and overall
    #: length (smooth analytic contacts); "cylinder": the URDF's cylinders as they are.
    phalanx_geom: str = "capsule"
    hand_friction: float = 1.0
    solref: Tuple[float, float] = (0.005, 1.0)
    #: Contact impedance (MuJoCo solimp: d0, dmax, width m). MuJoCo's contacts are soft in
    #: acceleration units: pressed with a force F, a body of mass m sinks ≈ (1 − dmax)·τ²·F/m
    #: (τ = solref's time constant), so a light object sinks into the fingers under a grip: the
    #: 2.7 g ping pong ball under its ≈ 30 N 2.8 mm with testbed.md's dmax 0.99 (14 % of its
    #: radius: squeezed, it creeps out of the hand; REPORT.md, issue 13), 0.3 mm with 0.999.
    #: MuJoCo allows dmax up to 0.9999.
    solimp: Tuple[float, float, float] = (0.5, 0.999, 0.0001)
    impratio: float = 10.0
    cone: str = "elliptic"
    joint_damping: float = 0.05
    wrist_damping: float = 0.5
    armature: float = 2e-4
    frictionloss: float = 0.01
    #: Factor on every hand actuator's position gain kp (the force limits stay): a stiffer or
    #: softer hand servo for sensitivity runs (either servo model).
    actuator_kp_scale: float = 1.0
    gravity: bool = True
    #: Base servo bandwidth (rad/s) and damping ratio.
    base_omega: float = 60.0
    base_zeta: float = 1.0
    #: Weld (support) softness.
    support_solref: Tuple[float, float] = (0.01, 1.0)
    floor: bool = True
    urdf: Optional[str] = None
    #: Soft fingertip pads: radius (m) of the contact patch of a distal phalanx
    #: (:data:`PAD_BODIES`) on the object. > 0: those contacts are condim 4 (MuJoCo's torsional
    #: friction about the contact normal) with the torsional coefficient of a Hertzian patch,
    #: :func:`pad_torsional_friction`; the rigid primitives otherwise give point contacts, about
    #: which a pinched object pivots freely. 0 (default): condim 3 everywhere, the model before
    #: issue 13.
    pad_patch_radius: float = 0.0
    #: The motors' back-EMF (shadow servo only, :mod:`.servo`): a joint damping (J0: tendon
    #: damping) of the full-PWM torque over the description's velocity limit, on the two wrist
    #: actuators ("wrist", default: WRJ1 15, WRJ2 5 N·m·s/rad; it ends the gravity-loaded
    #: wrist's limit cycle at its deadband), on every actuator ("all") or none ("off", the
    #: model before). The legacy servo ignores it (the model before issue 13).
    back_emf: str = "wrist"
    #: "position" (default): the controller's commands are position demands for the servo
    #: (``servo``). "effort" (issue 16): they are joint torques (N·m; J0: the tendon torque on J1
    #: and on J2), applied by motor actuators clamped to Shadow's effort-controller limits
    #: (:func:`.servo.effort_limit`), as the hand's ``SrhEffortJointController`` with the motor
    #: board's tendon-force loop taken as ideal; ``servo`` and ``actuator_kp_scale`` do not apply,
    #: the back-EMF damping does (it is the motor's, whatever drives it).
    actuation: str = "position"


@dataclass
class ObjectPlacement:
    """Object pose in the hand frame at the start (position m, rotation 3×3)."""

    position: Tuple[float, float, float]
    rotation: Tuple[Tuple[float, float, float], ...] = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def _load_hand_spec(urdf: Path) -> "mujoco.MjSpec":
    text = urdf.read_text()
    inject = '<mujoco><compiler fusestatic="false" discardvisual="true" balanceinertia="true"/></mujoco>'
    text, n = re.subn(r"(<robot\b[^>]*>)", r"\1\n" + inject, text, count=1)
    if n != 1:
        raise ValueError(f"{urdf}: no <robot> element")
    return mujoco.MjSpec.from_string(text)


def urdf_joint_table(urdf: Path) -> Dict[str, Tuple[str, float, float]]:
    """name → (type, lower, upper) of every joint with limits in the URDF (plain XML read,
    independent of MuJoCo, to check the model against)."""
    import xml.etree.ElementTree as ET

    out = {}
    for j in ET.parse(urdf).getroot().iter("joint"):
        lim = j.find("limit")
        if lim is not None:
            out[j.get("name")] = (j.get("type"), float(lim.get("lower")), float(lim.get("upper")))
    return out


def urdf_limit_table(urdf: Path, attribute: str) -> Dict[str, float]:
    """name → ``<limit attribute>`` of every joint whose URDF limit has it (``effort`` N·m,
    ``velocity`` rad/s)."""
    import xml.etree.ElementTree as ET

    out = {}
    for j in ET.parse(urdf).getroot().iter("joint"):
        lim = j.find("limit")
        if lim is not None and lim.get(attribute) is not None:
            out[j.get("name")] = float(lim.get(attribute))
    return out


def urdf_effort_table(urdf: Path) -> Dict[str, float]:
    """name → ``<limit effort>`` (N·m) of every joint with limits in the URDF."""
    return urdf_limit_table(urdf, "effort")


def model_timestep(opt: "ModelOptions") -> float:
    """The physics step (s): ``opt.timestep``, else 1 ms (shadow servo) / 2 ms (legacy)."""
    if opt.timestep is not None:
        return float(opt.timestep)
    return 0.001 if opt.servo == "shadow" else 0.002


_GEOM = mujoco.mjtGeom
_SHAPE_TYPES = {
    "cylinder": _GEOM.mjGEOM_CYLINDER,
    "capsule": _GEOM.mjGEOM_CAPSULE,
    "sphere": _GEOM.mjGEOM_SPHERE,
    "box": _GEOM.mjGEOM_BOX,
    "ellipsoid": _GEOM.mjGEOM_ELLIPSOID,
}
# A cylinder/capsule's MuJoCo axis is local z; the objects' is x: rotate +90° about y.
_Z_TO_X = np.array([math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0])


def build_spec(
    obj: Optional[TestObject],
    placement: Optional[ObjectPlacement],
    hand_pose: HandPose,
    options: Optional[ModelOptions] = None,
) -> "mujoco.MjSpec":
    """The model as an ``MjSpec`` (compile it, or use :func:`build_testbed`)."""
    opt = options or ModelOptions()
    urdf = Path(opt.urdf) if opt.urdf else default_urdf()
    spec = _load_hand_spec(urdf)
    spec.modelname = "shadow_testbed"

    # --- options
    if opt.servo not in SERVOS:
        raise ValueError(f"ModelOptions.servo: unknown servo model {opt.servo!r}; one of {SERVOS}")
    if opt.actuation not in ACTUATIONS:
        raise ValueError(f"ModelOptions.actuation: unknown actuation {opt.actuation!r}; one of {ACTUATIONS}")
    # the scope is checked for either servo; the legacy one (the model before) gets no back-EMF
    emf_actuators = back_emf_actuators(opt.back_emf, [n for n, _ in ACTUATOR_JOINTS] if opt.servo == "shadow" else [])
    spec.option.timestep = model_timestep(opt)
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC if opt.cone == "elliptic" else mujoco.mjtCone.mjCONE_PYRAMIDAL
    spec.option.impratio = opt.impratio
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.gravity = [0.0, 0.0, -9.81 if opt.gravity else 0.0]

    # --- joints: dynamics
    urdf_joints = urdf_joint_table(urdf)
    for name in JOINT_NAMES:
        j = spec.joint(name)
        if j is None:
            raise ValueError(f"{urdf}: no joint {name!r}")
        kind, lo, hi = urdf_joints[name]
        if kind != "revolute":
            raise ValueError(f"{urdf}: joint {name!r} is {kind}, not revolute")
        j.damping = [opt.wrist_damping if name.startswith("rh_WR") else opt.joint_damping, 0.0, 0.0]
        j.armature = opt.armature
        j.frictionloss = opt.frictionloss

    # --- collision geometry and contact parameters
    for g in spec.geoms:
        if g.type == _GEOM.mjGEOM_CYLINDER and g.parent.name not in ("rh_forearm",) and opt.phalanx_geom == "capsule":
            r, hl = float(g.size[0]), float(g.size[1])
            g.type = _GEOM.mjGEOM_CAPSULE
            g.size = [r, max(hl - r, 1e-3), 0.0]
        g.friction = [opt.hand_friction, 0.005, 0.0001]
        g.solref = list(opt.solref)
        g.solimp = list(opt.solimp) + [0.5, 2.0]
        g.contype = 1
        g.conaffinity = 1
        g.condim = 3
        g.rgba = [0.55, 0.55, 0.58, 1.0] if "distal" not in g.parent.name else [0.1, 0.1, 0.1, 1.0]
    for a, b in HAND_EXCLUDES:
        e = spec.add_exclude()
        e.bodyname1, e.bodyname2 = a, b

    # --- sites: fingertips and palm
    for tip in FINGERTIP_BODIES:
        spec.body(tip).add_site(name=tip.replace("rh_", "site_"), size=[0.003, 0, 0])
    spec.body("rh_palm").add_site(name="site_palm", pos=[0.011, -0.011, 0.047], size=[0.004, 0, 0])

    # --- movable base: world-axis slides on the forearm
    forearm = spec.body("rh_forearm")
    r = hand_pose.matrix
    forearm.pos = list(hand_pose.position)
    forearm.quat = list(_quat_from_matrix(r))
    for i, axis in enumerate(BASE_AXES):
        e = np.zeros(3)
        e[i] = 1.0
        j = forearm.add_joint(name=f"base_{axis}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(r.T @ e))
        j.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        j.armature = 0.0
        j.damping = [0.0, 0.0, 0.0]

    # --- actuators: hand (driver order), then base
    efforts = urdf_effort_table(urdf)
    velocities = urdf_limit_table(urdf, "velocity")
    for name, joints in ACTUATOR_JOINTS:
        act = spec.add_actuator(name=name)
        emf = back_emf_damping(name, efforts, velocities) if name in emf_actuators else 0.0
        if len(joints) == 2:
            t = spec.add_tendon(name=name + "_tendon")
            for jn in joints:
                t.wrap_joint(jn, 1.0)
            t.damping = [emf, 0.0, 0.0]  # on the actuator coordinate J1 + J2
            act.trntype = mujoco.mjtTrn.mjTRN_TENDON
            act.target = t.name
            act.ctrlrange = [0.0, math.pi]
        else:
            act.trntype = mujoco.mjtTrn.mjTRN_JOINT
            act.target = joints[0]
            spec.joint(joints[0]).damping = [spec.joint(joints[0]).damping[0] + emf, 0.0, 0.0]
            _, lo, hi = urdf_joints[joints[0]]
            act.ctrlrange = [lo, hi]
        if opt.actuation == "effort":
            # ctrl = the commanded torque (N·m), gain 1, no bias, clamped to the effort limit
            force = effort_limit(name, efforts)
            act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            act.gainprm = [1.0] + [0.0] * (len(act.gainprm) - 1)
            act.biastype = mujoco.mjtBias.mjBIAS_NONE
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.ctrlrange = [-force, force]
        elif opt.servo == "legacy":
            kp, force = ACTUATOR_GAINS[name]
            act.set_to_position(kp=kp * opt.actuator_kp_scale)
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        else:
            # ctrl = the servo's P torque (N·m, written every step by ShadowServo), bias = −kd·v
            # (implicit in implicitfast), the sum clamped to the stall torque like max_force.
            g = si_gains(name, efforts, opt.actuator_kp_scale)
            force = g.stall
            act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            act.gainprm = [1.0] + [0.0] * (len(act.gainprm) - 1)
            act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            act.biasprm = [0.0, 0.0, -g.kd] + [0.0] * (len(act.biasprm) - 3)
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-force, force]
    for axis in BASE_AXES:
        act = spec.add_actuator(name=f"base_{axis}")
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.target = f"base_{axis}"
        act.set_to_position(kp=1.0, kv=0.1)  # gains set after compile from the moving mass
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE

    # --- object, support, floor
    world = spec.worldbody
    world.add_light(name="key", pos=[0.3, -0.6, 1.2], dir=[-0.2, 0.5, -1.0], diffuse=[0.8, 0.8, 0.8])
    world.add_light(name="fill", pos=[-0.6, 0.4, 1.0], dir=[0.5, -0.3, -1.0], diffuse=[0.4, 0.4, 0.4])
    if opt.floor:
        world.add_geom(
            name="floor",
            type=_GEOM.mjGEOM_PLANE,
            size=[1.0, 1.0, 0.05],
            rgba=[0.82, 0.82, 0.8, 1.0],
            contype=2,
            conaffinity=2,
        )
    if obj is not None:
        if placement is None:
            raise ValueError("an object needs a placement")
        p_w = hand_pose.to_world(placement.position)
        r_w = r @ np.array(placement.rotation, dtype=float)
        q_w = list(_quat_from_matrix(r_w))
        body = world.add_body(name="object", pos=list(p_w), quat=q_w)
        body.add_freejoint(name="object_free")
        vol = obj.volume()
        for i, part in enumerate(obj.parts):
            _add_part(body, f"object_{i}", part, obj.mass * part.volume() / vol, obj, opt)
        body.add_site(name="site_object", size=[0.003, 0, 0])
        if not opt.pad_patch_radius >= 0.0:  # NaN too
            raise ValueError(f"ModelOptions.pad_patch_radius must be >= 0 m, got {opt.pad_patch_radius}")
        if opt.pad_patch_radius > 0.0:
            _add_pad_pairs(spec, obj, opt)
        support = world.add_body(name="support", pos=list(p_w), quat=q_w, mocap=True)
        support.add_geom(
            name="support_marker", type=_GEOM.mjGEOM_SPHERE, size=[0.004, 0, 0], rgba=[0.2, 0.6, 0.9, 0.5], contype=0, conaffinity=0, group=3
        )
        eq = spec.add_equality(name="support_weld")
        eq.type = mujoco.mjtEq.mjEQ_WELD
        eq.objtype = mujoco.mjtObj.mjOBJ_BODY
        eq.name1 = "support"
        eq.name2 = "object"
        eq.solref = list(opt.support_solref)
        # anchor 0, relpose all zeros (the compiler takes it from the start pose), torquescale 1
        data = np.zeros(len(eq.data))
        data[10] = 1.0
        eq.data = data
    cam_target = hand_pose.to_world(placement.position) if placement is not None else hand_pose.to_world((0.0, -0.05, 0.33))
    # world-fixed cameras: "side" and "front" in world terms; "palm", "fingertips" and
    # "thumb" along the hand's −y, +z and +x axes at the start pose
    cams = {"side": np.array([0.05, -0.55, 0.12]), "front": np.array([0.55, 0.0, 0.12])}
    for name, axis in (("palm", (0.0, -1.0, 0.0)), ("fingertips", (0.0, 0.0, 1.0)), ("thumb", (1.0, 0.0, 0.0))):
        cams[name] = 0.45 * (r @ np.asarray(axis)) + np.array([0.0, 0.0, 0.05])
    for name, off in cams.items():
        zc = off / np.linalg.norm(off)
        up = np.array([0.0, 0.0, 1.0]) if abs(zc[2]) < 0.95 else np.array([1.0, 0.0, 0.0])
        xc = np.cross(up, zc)
        xc /= np.linalg.norm(xc)
        yc = np.cross(zc, xc)
        world.add_camera(name=name, pos=list(cam_target + off), xyaxes=list(xc) + list(yc))
    return spec


def _add_pad_pairs(spec: "mujoco.MjSpec", obj: TestObject, opt: ModelOptions) -> None:
    """Soft pads: each distal phalanx's contacts with the object become explicit condim-4 pairs
    (the object's sliding friction, the pad's torsional friction); the body-pair exclude drops
    the default condim-3 contacts, which explicit pairs are not subject to."""
    torsion = pad_torsional_friction(obj.friction, opt.pad_patch_radius)
    for pad in PAD_BODIES:
        e = spec.add_exclude()
        e.bodyname1, e.bodyname2 = pad, "object"
        for k, g in enumerate(spec.body(pad).geoms):
            if not g.name:
                g.name = f"{pad}_collision_{k}"
            for i in range(len(obj.parts)):
                spec.add_pair(
                    name=f"pad_{pad}_{k}_object_{i}",
                    geomname1=g.name,
                    geomname2=f"object_{i}",
                    condim=4,
                    friction=[obj.friction, obj.friction, torsion, 0.0001, 0.0001],
                    solref=list(opt.solref),
                    solimp=list(opt.solimp) + [0.5, 2.0],
                )


def _add_part(body, name: str, part: Part, mass: float, obj: TestObject, opt: ModelOptions) -> None:
    s = part.size
    kw = dict(
        name=name,
        type=_SHAPE_TYPES[part.shape],
        pos=list(part.pos),
        mass=mass,
        friction=[obj.friction, 0.005, 0.0001],
        solref=list(opt.solref),
        solimp=list(opt.solimp) + [0.5, 2.0],
        condim=obj.condim,
        priority=1,
        contype=1,
        conaffinity=3,
        rgba=[0.85, 0.45, 0.15, 1.0],
    )
    if part.shape in ("cylinder", "capsule"):
        kw["size"] = [s[0], s[1], 0.0]
        kw["quat"] = list(_Z_TO_X)
    elif part.shape == "sphere":
        kw["size"] = [s[0], 0.0, 0.0]
    else:
        kw["size"] = list(s)
    body.add_geom(**kw)


class Testbed:
    """A compiled model and its data, with the hand's joint and actuator index tables."""

    __test__ = False

    def __init__(self, spec: "mujoco.MjSpec", hand_pose: HandPose, options: ModelOptions):
        self.spec = spec
        self.hand_pose = hand_pose
        self.options = options
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES]
        if min(jid) < 0:
            raise ValueError("model lacks a hand joint")
        self.joint_ids = np.array(jid)
        self.hand_qadr = m.jnt_qposadr[self.joint_ids].copy()
        self.hand_dadr = m.jnt_dofadr[self.joint_ids].copy()
        self.actuator_ids = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n) for n in ACTUATOR_NAMES])
        # command ranges: J0 0..π (the tendon), single joints their joint range (the driver's
        # clamp_command; MuJoCo's ctrlrange with the legacy servo)
        jrange = {n: m.jnt_range[j] for n, j in zip(JOINT_NAMES, jid)}
        self.ctrl_lo = np.array([0.0 if len(js) == 2 else jrange[js[0]][0] for _, js in ACTUATOR_JOINTS])
        self.ctrl_hi = np.array([math.pi if len(js) == 2 else jrange[js[0]][1] for _, js in ACTUATOR_JOINTS])
        self.base_joint_ids = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"base_{a}") for a in BASE_AXES])
        self.base_qadr = m.jnt_qposadr[self.base_joint_ids].copy()
        self.base_dadr = m.jnt_dofadr[self.base_joint_ids].copy()
        self.base_act = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"base_{a}") for a in BASE_AXES])
        self.palm_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "rh_palm")
        forearm = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "rh_forearm")
        self.hand_body_ids = np.array([i for i in range(m.nbody) if m.body(i).name.startswith("rh_")])
        self._is_hand_body = np.zeros(m.nbody, dtype=bool)
        self._is_hand_body[self.hand_body_ids] = True
        self._grip_group = {int(b): grip_group(m.body(int(b)).name) for b in self.hand_body_ids}
        #: The mass the base servos move (hand; the object adds little and is ignored).
        self.base_mass = float(m.body_subtreemass[forearm])
        w, z = options.base_omega, options.base_zeta
        self.base_kp = self.base_mass * w * w
        self.base_kv = 2.0 * z * self.base_mass * w
        for a in self.base_act:
            m.actuator_gainprm[a, 0] = self.base_kp
            m.actuator_biasprm[a, 1] = -self.base_kp
            m.actuator_biasprm[a, 2] = -self.base_kv
        self.gravity_z = float(-m.opt.gravity[2])
        self.object_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "object")
        self.has_object = self.object_body >= 0
        if self.has_object:
            self.object_geom_ids = np.array([g for g in range(m.ngeom) if m.geom_bodyid[g] == self.object_body])
            self.support_mocap = int(m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "support")])
            self.support_eq = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, "support_weld")
            jobj = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "object_free")
            self.object_qadr = int(m.jnt_qposadr[jobj])
            self.object_dadr = int(m.jnt_dofadr[jobj])
        # actuator coupling: which joints each actuator drives (indices into JOINT_NAMES)
        idx = {n: i for i, n in enumerate(JOINT_NAMES)}
        self.actuator_joint_idx = [tuple(idx[j] for j in js) for _, js in ACTUATOR_JOINTS]
        #: The latest position command per actuator (rad, ACTUATOR_NAMES order).
        self.command = np.zeros(len(ACTUATOR_NAMES))
        self.servo: Optional[ShadowServo] = None
        #: Effort mode: the torque limit per actuator (N·m) and the latest torque command.
        self.effort_mode = options.actuation == "effort"
        self.effort_limit = np.zeros(len(ACTUATOR_NAMES))
        self.effort = np.zeros(len(ACTUATOR_NAMES))
        if self.effort_mode:
            urdf = Path(options.urdf) if options.urdf else default_urdf()
            efforts = urdf_effort_table(urdf)
            self.effort_limit = np.array([effort_limit(n, efforts) for n in ACTUATOR_NAMES])
        elif options.servo == "shadow":
            coupling = np.zeros((len(ACTUATOR_NAMES), len(JOINT_NAMES)))
            for a, js in enumerate(self.actuator_joint_idx):
                coupling[a, list(js)] = 1.0
            urdf = Path(options.urdf) if options.urdf else default_urdf()
            efforts = urdf_effort_table(urdf)
            self.servo_gains: List[ServoGains] = [si_gains(n, efforts, options.actuator_kp_scale) for n in ACTUATOR_NAMES]
            self.servo = ShadowServo(self.servo_gains, coupling)
            self._kd = np.array([g.kd for g in self.servo_gains])
        mujoco.mj_forward(m, self.data)

    # ---- hand state and commands
    def q_measured(self) -> np.ndarray:
        """The 24 hand joint positions (rad), JOINT_NAMES order."""
        return self.data.qpos[self.hand_qadr].copy()

    def qd_measured(self) -> np.ndarray:
        return self.data.qvel[self.hand_dadr].copy()

    def commands_from_posture(self, q: Sequence[float]) -> np.ndarray:
        """Actuator commands (20) of a 24-joint posture: J0 = J1 + J2."""
        q = np.asarray(q, dtype=float)
        return np.array([sum(q[j] for j in js) for js in self.actuator_joint_idx])

    def set_commands(self, commands: Sequence[float]) -> np.ndarray:
        """The 20 position commands (rad, ACTUATOR_NAMES order), clipped to the command ranges:
        the legacy servo's ctrl; the shadow servo's demand until the next command."""
        c = np.clip(np.asarray(commands, dtype=float), self.ctrl_lo, self.ctrl_hi)
        self.command[:] = c
        if self.effort_mode:
            pass  # kept for the record; the motors take torques (set_efforts)
        elif self.servo is None:
            self.data.ctrl[self.actuator_ids] = c
        else:
            self.servo.set_command(c)
        return c

    def set_efforts(self, efforts: Sequence[float]) -> np.ndarray:
        """Effort mode: the 20 joint torques (N·m, ACTUATOR_NAMES order; J0 the tendon torque),
        clamped to the effort limits, held until the next call. Returns them as applied."""
        if not self.effort_mode:
            raise ValueError("set_efforts needs ModelOptions(actuation='effort'); this testbed takes position commands")
        tau = np.asarray(efforts, dtype=float)
        if tau.shape != (len(ACTUATOR_NAMES),) or not np.all(np.isfinite(tau)):
            raise ValueError(f"efforts must be {len(ACTUATOR_NAMES)} finite torques, not {tau!r}")
        self.effort[:] = np.clip(tau, -self.effort_limit, self.effort_limit)
        self.data.ctrl[self.actuator_ids] = self.effort
        return self.effort.copy()

    def servo_update(self) -> None:
        """The shadow servo's 1 kHz step on the current state (P torque to ctrl, d term on or
        off); nothing with the legacy servo (MuJoCo's position actuators)."""
        if self.servo is None:
            return
        torque, in_db = self.servo.update(self.data.qpos[self.hand_qadr])
        self.data.ctrl[self.actuator_ids] = torque
        self.model.actuator_biasprm[self.actuator_ids, 2] = np.where(in_db, 0.0, -self._kd)

    def physics_step(self) -> None:
        """One physics step with the hand servo: the servo update, then ``mj_step``."""
        self.servo_update()
        mujoco.mj_step(self.model, self.data)

    def set_hand_posture(self, q: Sequence[float]) -> None:
        """Puts the hand at posture ``q`` (24, rad), at rest, with the matching commands."""
        q = np.asarray(q, dtype=float)
        if q.shape != (24,):
            raise ValueError(f"posture must have 24 values, not {q.shape}")
        self.data.qpos[self.hand_qadr] = q
        self.data.qvel[self.hand_dadr] = 0.0
        c = self.set_commands(self.commands_from_posture(q))
        if self.servo is not None:
            self.servo.reset(c)
        mujoco.mj_forward(self.model, self.data)

    # ---- base
    def set_base_target(self, pos: Sequence[float], vel: Sequence[float] = (0, 0, 0), acc: Sequence[float] = (0, 0, 0)) -> None:
        """Base servo targets: displacement (m, world axes) from the start pose, with the
        trajectory's velocity and acceleration and gravity fed forward."""
        p, v, a = (np.asarray(x, dtype=float) for x in (pos, vel, acc))
        ff = self.base_mass * a
        ff[2] += self.base_mass * self.gravity_z
        self.data.ctrl[self.base_act] = p + (self.base_kv * v + ff) / self.base_kp

    def base_position(self) -> np.ndarray:
        return self.data.qpos[self.base_qadr].copy()

    # ---- object
    def release_support(self) -> None:
        """Switches the support off (the weld between the mocap support and the object)."""
        if self.has_object:
            self.data.eq_active[self.support_eq] = 0

    def object_in_palm(self) -> Tuple[np.ndarray, np.ndarray]:
        """Object position (m) and rotation in the palm frame."""
        d = self.data
        rp = d.xmat[self.palm_body].reshape(3, 3)
        pp = d.xpos[self.palm_body]
        ro = d.xmat[self.object_body].reshape(3, 3)
        po = d.xpos[self.object_body]
        return rp.T @ (po - pp), rp.T @ ro

    def move_object(self, p_world: Sequence[float]) -> None:
        """Puts the object (and its support) at ``p_world``, same orientation, at rest."""
        p = np.asarray(p_world, dtype=float)
        self.data.qpos[self.object_qadr : self.object_qadr + 3] = p
        self.data.qvel[self.object_dadr : self.object_dadr + 6] = 0.0
        self.data.mocap_pos[self.support_mocap] = p
        mujoco.mj_forward(self.model, self.data)

    def resolve_start_overlap(self, clearance: float = 0.0005, max_shift: float = 0.02, step: float = 0.0005) -> np.ndarray:
        """If the object overlaps the hand at the start (pitfall 6: it would be ejected), moves
        it by the smallest shift that clears the hand by ``clearance``, trying the hand-frame
        directions −y (off the palm), ±x, ±z and their diagonals with −y. Returns the shift
        (hand frame, m; zeros when there was no overlap or no shift up to ``max_shift``
        clears it)."""
        if not self.has_object or self.contacts()["hand_object"] == 0:
            return np.zeros(3)
        p0 = self.object_position()
        r = self.hand_pose.matrix
        dirs = [(0, -1, 0), (1, 0, 0), (-1, 0, 0), (0, 0, 1), (0, 0, -1), (1, -1, 0), (-1, -1, 0), (0, -1, 1), (0, -1, -1)]
        dirs = [np.asarray(v, dtype=float) / np.linalg.norm(v) for v in dirs]
        n = int(round(max_shift / step))
        for k in range(1, n + 1):
            for u in dirs:
                self.move_object(p0 + r @ (u * (k * step + clearance)))
                if self.contacts()["hand_object"] == 0:
                    return u * (k * step + clearance)
        self.move_object(p0)
        return np.zeros(3)

    def object_position(self) -> np.ndarray:
        return self.data.xpos[self.object_body].copy()

    def contacts(self) -> Dict[str, float]:
        """Contact summary now: hand-object count and deepest penetration (m, ≥ 0), number of
        hand links touching the object, hand-hand count, deepest overall penetration."""
        m, d = self.model, self.data
        n_ho = n_hh = 0
        pen_ho = pen_all = 0.0
        links = set()
        for i in range(d.ncon):
            c = d.contact[i]
            b1, b2 = m.geom_bodyid[c.geom[0]], m.geom_bodyid[c.geom[1]]
            pen = max(0.0, -float(c.dist))
            pen_all = max(pen_all, pen)
            h1, h2 = self._is_hand_body[b1], self._is_hand_body[b2]
            o1, o2 = b1 == self.object_body, b2 == self.object_body
            if (h1 and o2) or (h2 and o1):
                n_ho += 1
                pen_ho = max(pen_ho, pen)
                links.add(int(b1 if h1 else b2))
            elif h1 and h2:
                n_hh += 1
        return {
            "hand_object": n_ho,
            "hand_object_penetration": pen_ho,
            "links_touching": len(links),
            "hand_hand": n_hh,
            "max_penetration": pen_all,
        }

    def finger_normal_forces(self) -> Dict[str, float]:
        """Normal force (N) of the hand on the object now, summed per finger (``GRIP_GROUPS``:
        ff, mf, rf, lf, th, and palm = palm, wrist and forearm), from MuJoCo's contact forces."""
        m, d = self.model, self.data
        out = {g: 0.0 for g in GRIP_GROUPS}
        if not self.has_object:
            return out
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            b1, b2 = m.geom_bodyid[c.geom[0]], m.geom_bodyid[c.geom[1]]
            if b1 == self.object_body and self._is_hand_body[b2]:
                hand = b2
            elif b2 == self.object_body and self._is_hand_body[b1]:
                hand = b1
            else:
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            out[self._grip_group[hand]] += float(f6[0])
        return out

    def hand_hand_pairs(self) -> List[Tuple[str, str, float]]:
        m, d = self.model, self.data
        out = []
        for i in range(d.ncon):
            c = d.contact[i]
            b1, b2 = m.geom_bodyid[c.geom[0]], m.geom_bodyid[c.geom[1]]
            if self._is_hand_body[b1] and self._is_hand_body[b2]:
                out.append((m.body(b1).name, m.body(b2).name, float(c.dist)))
        return out

    def step(self, n: int = 1) -> None:
        """``n`` physics steps, each with the servo update."""
        if self.servo is None:
            mujoco.mj_step(self.model, self.data, nstep=n)
            return
        for _ in range(n):
            self.physics_step()


def build_testbed(
    obj: Optional[TestObject] = None,
    placement: Optional[ObjectPlacement] = None,
    hand_pose: Optional[HandPose] = None,
    options: Optional[ModelOptions] = None,
) -> Testbed:
    """Builds and compiles the model. Without ``hand_pose`` the hand is thumb-up with its
    palm centre near world (0, 0, 0.3)."""
    opt = options or ModelOptions()
    if hand_pose is None:
        grasp_point = placement.position if placement is not None else (0.0, -0.05, 0.33)
        hand_pose = HandPose.preset("thumb-up", grasp_point)
    return Testbed(build_spec(obj, placement, hand_pose, opt), hand_pose, opt)
