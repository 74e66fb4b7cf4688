"""Controllers for the testbed: a stand-in posture servo, and the adapter for vmgrasp's.

The testbed drives any object with ``joint_names`` (24), ``actuator_names`` (20) and
``step(t, q_measured) -> commands`` (20, rad; J0 = J1 + J2). Optional: ``pre_shape`` (24,
the posture the hand starts in), ``object`` (a dict with ``position``, the object position the
controller assumes, hand frame), and a third ``qd_measured`` argument of ``step``.
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from .model import ACTUATOR_JOINTS, ACTUATOR_NAMES, JOINT_NAMES

_IDX = {n: i for i, n in enumerate(JOINT_NAMES)}
_ACT_IDX = [tuple(_IDX[j] for j in js) for _, js in ACTUATOR_JOINTS]


def posture(values: dict) -> np.ndarray:
    """A 24-joint posture: zeros except the named joints."""
    q = np.zeros(24)
    for name, v in values.items():
        q[_IDX[name if name.startswith("rh_") else "rh_" + name]] = v
    return q


def commands_from_posture(q: Sequence[float]) -> np.ndarray:
    """The 20 actuator commands of a posture: J0 = J1 + J2, the others copied."""
    q = np.asarray(q, dtype=float)
    return np.array([sum(q[j] for j in js) for js in _ACT_IDX])


#: The object-centric controllers' pre-shapes (vm-grasp oc_*::pre_shape).
PRE_SHAPES = {
    "medium-wrap": posture({"THJ4": 1.2}),
    "power-sphere": posture({"THJ4": 1.2, "FFJ4": -0.35, "MFJ4": -0.12, "RFJ4": -0.12, "LFJ4": -0.35}),
    "lateral-pinch": posture(
        {
            "THJ4": 0.2, "THJ2": -0.7, "THJ1": -0.26,
            "FFJ3": 1.0, "FFJ2": 1.57,
            "MFJ3": 1.4, "MFJ2": 1.57, "MFJ1": 1.57,
            "RFJ3": 1.4, "RFJ2": 1.57, "RFJ1": 1.57,
            "LFJ3": 1.4, "LFJ2": 1.57, "LFJ1": 1.57,
        }
    ),  # fmt: skip
}

#: Closed postures. Wrap and sphere: where the hand-centric controllers end in free motion
#: (hand-daemon sim, final_q, within the joint limits); a blind servo toward them squeezes
#: the object with the actuators' force limits.
CLOSED = {
    "medium-wrap": posture(
        {
            "FFJ3": 1.57, "FFJ2": 1.57, "FFJ1": 0.57, "MFJ3": 1.57, "MFJ2": 1.56, "MFJ1": 0.88,
            "RFJ3": 1.57, "RFJ2": 1.56, "RFJ1": 0.88, "LFJ3": 1.57, "LFJ2": 1.56, "LFJ1": 0.88,
            "THJ5": -0.19, "THJ4": 1.2, "THJ3": -0.15, "THJ2": 0.7, "THJ1": 1.0,
        }
    ),
    "power-sphere": posture(
        {
            "FFJ4": -0.35, "FFJ3": 1.57, "FFJ2": 1.57, "FFJ1": 1.0, "MFJ4": -0.12, "MFJ3": 1.57, "MFJ2": 1.57, "MFJ1": 1.0,
            "RFJ4": -0.12, "RFJ3": 1.57, "RFJ2": 1.57, "RFJ1": 1.0, "LFJ5": 0.3, "LFJ4": -0.35, "LFJ3": 1.57, "LFJ2": 1.57,
            "LFJ1": 1.0, "THJ5": 0.3, "THJ4": 1.22, "THJ3": 0.16, "THJ2": 0.7, "THJ1": 1.0,
        }
    ),
    # the object-centric pinch's end posture for a 5 mm box (hand-daemon sim --object
    # box:half_extents=0.0025/0.05/0.05), thumb rotated on to the index (THJ5 at its limit,
    # THJ2 +0.18)
    "lateral-pinch": posture(
        {
            "WRJ2": 0.06, "WRJ1": -0.171,
            "FFJ4": 0.016, "FFJ3": 1.012, "FFJ2": 1.435, "FFJ1": 0.041,
            "MFJ3": 1.355, "MFJ2": 1.564, "MFJ1": 1.57, "RFJ3": 1.358, "RFJ2": 1.564, "RFJ1": 1.57,
            "LFJ5": 0.103, "LFJ3": 1.379, "LFJ2": 1.557, "LFJ1": 1.57,
            "THJ5": 1.047, "THJ4": 0.686, "THJ3": 0.203, "THJ2": 0.5, "THJ1": -0.024,
        }
    ),
}  # fmt: skip


def _smoothstep(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (s * (6.0 * s - 15.0) + 10.0)


class PostureServoController:
    """Moves from a pre-shape to a closed posture along a minimum-jerk path, blind to the
    object (the position servos' force limits make the grasp). For tests and baselines."""

    joint_names = JOINT_NAMES
    actuator_names = ACTUATOR_NAMES

    def __init__(self, pre_shape: Sequence[float], closed: Sequence[float], *, start_s: float = 0.1, duration_s: float = 1.5):
        self.pre_shape = np.asarray(pre_shape, dtype=float).copy()
        self.closed = np.asarray(closed, dtype=float).copy()
        if self.pre_shape.shape != (24,) or self.closed.shape != (24,):
            raise ValueError("pre_shape and closed must have 24 joint values")
        self.start_s = float(start_s)
        self.duration_s = float(duration_s)
        self.kind = "posture-servo"

    @classmethod
    def for_grasp(cls, grasp: str, **kw) -> "PostureServoController":
        """The grasp's object-centric pre-shape, closing toward the hand-centric end posture."""
        try:
            return cls(PRE_SHAPES[grasp], CLOSED[grasp], **kw)
        except KeyError:
            raise ValueError(f"unknown grasp {grasp!r}; one of {sorted(PRE_SHAPES)}") from None

    @property
    def natural_duration(self) -> float:
        """Closing time the protocol gives it (s): the ramp plus 0.4 s to settle."""
        return self.start_s + self.duration_s + 0.4

    def posture_at(self, t: float) -> np.ndarray:
        s = _smoothstep((t - self.start_s) / self.duration_s)
        return self.pre_shape + s * (self.closed - self.pre_shape)

    def step(self, t: float, q_measured: Sequence[float]) -> np.ndarray:
        q = np.asarray(q_measured, dtype=float)
        if q.shape != (24,):
            raise ValueError(f"q_measured must have 24 values, not {q.shape}")
        return commands_from_posture(self.posture_at(t))


class VmGraspController:
    """A compiled grasp controller (``vmgrasp.Controller``, from a TOML profile) as the
    testbed drives it: ``step(t, q, qd)`` (measured joint positions and velocities, 24, URDF
    order) → 20 commands (J0 = J1 + J2), its ``pre_shape``, ``object`` (the told model: kind,
    sizes, ``position`` m and ``rotation`` 3×3 in the controller's world frame = the hand's
    URDF root frame = the testbed's hand frame; the protocol places the real object there),
    ``tick_s`` and the profile's ``natural_duration`` as the closing time. The bindings are
    imported here, not at module import (the posture servo runs without them).
    ``profile`` is a path or an already loaded ``vmgrasp.Profile`` (a study's edited text,
    ``Profile.parse``)."""

    def __init__(self, profile, object_spec: Optional[str] = None):
        import vmgrasp

        self.profile = profile if isinstance(profile, vmgrasp.Profile) else vmgrasp.Profile.load(profile)
        self.controller = self.profile.controller(object_spec)
        self.object_spec = object_spec
        self.joint_names = tuple(self.controller.joint_names)
        self.actuator_names = tuple(self.controller.actuator_names)
        self.kind = str(self.controller.kind)
        self.strategy = str(getattr(self.profile, "strategy", ""))
        self.natural_duration = float(self.profile.natural_duration)
        self.tick_s = float(self.controller.tick_s)
        #: "position" or "effort" (the profile's ``[actuation] mode``, issue 16).
        self.actuation = str(getattr(self.controller, "actuation", "position"))
        self._out = np.zeros(20)
        self._efforts = np.zeros(20)

    @property
    def pre_shape(self) -> np.ndarray:
        return np.asarray(self.controller.pre_shape, dtype=float)

    @property
    def object(self):
        return self.controller.object

    def set_object_position(self, position) -> None:
        """Tells the controller the object is at ``position`` (hand frame, m), same model and
        rotation (``Controller.set_object`` with ``position=``; the rpy is derived from the
        current rotation)."""
        o = self.controller.object
        if o is None or self.object_spec is None:
            raise ValueError("this controller models no object")
        r = np.asarray(o["rotation"], dtype=float)
        # URDF rpy (R = Rz(y) Ry(p) Rx(r)) of the rotation
        pitch = float(np.arcsin(-np.clip(r[2, 0], -1.0, 1.0)))
        roll, yaw = float(np.arctan2(r[2, 1], r[2, 2])), float(np.arctan2(r[1, 0], r[0, 0]))
        p = "/".join(f"{v:.9g}" for v in position)
        self.controller.set_object(f"{self.object_spec},position={p},rpy={roll:.12g}/{pitch:.12g}/{yaw:.12g}")

    def step(self, t: float, q_measured, qd_measured=None) -> np.ndarray:
        q = np.ascontiguousarray(q_measured, dtype=np.float64)
        qd = None if qd_measured is None else np.ascontiguousarray(qd_measured, dtype=np.float64)
        return np.array(self.controller.step(float(t), q, qd, self._out))

    def efforts(self) -> np.ndarray:
        """Effort mode: the 20 actuator torques (N·m; J0 the tendon torque) of the last
        :meth:`step`."""
        return np.array(self.controller.efforts(self._efforts))

    def set_gravity(self, gravity) -> None:
        """Gravity (m/s², the controller's world frame) for an effort-mode profile's gravity
        compensation; nothing in position mode (its commands do not depend on it)."""
        if self.actuation == "effort" and hasattr(self.controller, "set_gravity"):
            self.controller.set_gravity(np.ascontiguousarray(gravity, dtype=np.float64))


def vmgrasp_controller(profile: str, object_spec: Optional[str] = None) -> VmGraspController:
    """The compiled controller of ``profile`` (``configs/*.toml``) for the testbed;
    ``object_spec`` (``--object`` syntax) replaces the profile's object (the told model)."""
    return VmGraspController(profile, object_spec)


#: Frames compared by :func:`fk_mismatch` (URDF link names = MuJoCo body names).
FK_FRAMES = ("rh_palm", "rh_ffdistal", "rh_fftip", "rh_mftip", "rh_rftip", "rh_lftip", "rh_thmiddle", "rh_thtip", "rh_lfmetacarpal")


def fk_mismatch(controller, tb, q: Sequence[float], frames: Sequence[str] = FK_FRAMES) -> dict:
    """Frame positions of the controller's (virtual) hand at posture ``q`` against the MuJoCo
    hand's bodies at the same posture, both in the hand's URDF root frame (the controllers'
    world frame; in MuJoCo ``rh_forearm``, which moves with the base). Returns
    {frame: distance (m)}. ``controller`` is a ``vmgrasp.Controller`` (``reset_to``,
    ``frame_position``) or a :class:`VmGraspController`; ``tb`` a :class:`~.model.Testbed`
    (its posture is changed)."""
    import mujoco

    c = getattr(controller, "controller", controller)
    q = np.asarray(q, dtype=float)
    c.reset_to(q)
    tb.set_hand_posture(q)
    m, d = tb.model, tb.data
    mujoco.mj_kinematics(m, d)
    root = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "rh_forearm")
    r0, p0 = d.xmat[root].reshape(3, 3), d.xpos[root]
    out = {}
    for f in frames:
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f)
        if b < 0:
            raise ValueError(f"no body {f!r} in the MuJoCo model")
        p_mj = r0.T @ (d.xpos[b] - p0)
        p_vm = np.asarray(c.frame_position(f), dtype=float)
        out[f] = float(np.linalg.norm(p_mj - p_vm))
    return out
