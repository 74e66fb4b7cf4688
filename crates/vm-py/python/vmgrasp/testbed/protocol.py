"""The thesis' grasp test (§4.3.2, Table 4.1) closing the loop on the MuJoCo hand.

Timeline (phases; durations in :class:`ProtocolConfig`):

1. ``close``: the object is held at the controller's placement by the support (a weld to a
   mocap body); every control tick (8 ms) the measured 24 joint positions go to
   ``controller.step`` and its 20 commands (J0 = J1 + J2) to the position actuators; physics
   runs at 2 ms (4 sub-steps per tick).
2. ``release``: the support is switched off, the hand stays still (a drop here: score 0,
   "grasping failed").
3. ``lift``: the base rises ``lift_height`` along world z (minimum-jerk), then ``hold``s
   (thesis: 5 s). A drop in lift or hold: score 1.
4. ``shake1..3``: per stage and per axis, the base moves to −A (minimum-jerk, ``offset_s``),
   oscillates ``x = −A cos(2π f t)`` for ``cycles`` whole cycles (zero velocity at both ends,
   peak acceleration A(2πf)², A = 9 cm, f = 0.5 / 1 / 2 Hz: 0.9 / 3.6 / 14.2 m/s², the
   translational equivalent of the thesis' UR10 wrist swing in testbed.md), returns to 0, then
   pauses. A drop during stage k (its pause included): score k + 1. No drop: 5.

A drop is: no hand-object contact for ``contact_loss_s``, or the object more than
``drop_distance`` from where it was in the palm frame when the support was released.
Measured along the way: object slip in the palm frame (mm, deg) per phase, deepest
hand-object penetration, contact counts (t = 0 included: interpenetration at the start is
reported, pitfall 6 of testbed.md).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

import mujoco

from .model import ACTUATOR_NAMES, DEFAULT_ORIENTATION, GRIP_GROUPS, JOINT_NAMES, HandPose, ModelOptions, ObjectPlacement, Testbed, build_testbed
from .objects import TestObject
from .placement import policy_position

SCORE_MEANING = {
    0: "grasping failed",
    1: "fell during lifting",
    2: "fell during shaking stage 1",
    3: "fell during shaking stage 2",
    4: "fell during shaking stage 3",
    5: "did not fall",
}
#: Phase → score if the object drops in it.
PHASE_SCORE = {"close": 0, "release": 0, "lift": 1, "hold": 1, "shake1": 2, "shake2": 3, "shake3": 4}


@dataclass
class ProtocolConfig:
    tick_s: float = 0.008
    #: Closing time with the support on; None: the controller's ``natural_duration`` (the
    #: hand-centric schedules close at 30-40 s; object-centric 15 s), else 2.5 s.
    close_s: Optional[float] = None
    release_s: float = 0.5
    lift_height: float = 0.10
    lift_s: float = 1.0
    hold_s: float = 5.0
    shake_amplitude: float = 0.09
    shake_frequencies: Tuple[float, float, float] = (0.5, 1.0, 2.0)
    shake_cycles: int = 3
    #: World axes of the two shaking configurations (thesis Fig. 4.13: two axes).
    shake_axes: Tuple[Tuple[float, float, float], ...] = ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0))
    offset_s: float = 1.0
    pause_s: float = 1.0
    drop_distance: float = 0.05
    contact_loss_s: float = 0.1
    #: Hand orientation preset (None: the grasp's default, model.DEFAULT_ORIENTATION).
    orientation: Optional[str] = None
    #: Added to the object's position (hand frame, m): a placement error.
    position_offset: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: Move the object off the hand if it overlaps it at the start (reported as
    #: ``start_shift_mm``; the overlap before the shift is ``overlap_before_shift_mm``).
    resolve_overlap: bool = True
    #: Tell the controller where the shifted object is (``controller.set_object_position``,
    #: hand frame m) so that told and real start at the same pose; off: the shift is a small
    #: placement error the controller does not know of.
    tell_start_shift: bool = False
    #: Stop as soon as the object dropped (the score is known).
    stop_on_drop: bool = True
    #: Record a per-tick trace (t, phase, base position, object position in the palm frame).
    record: bool = False

    @staticmethod
    def quick() -> "ProtocolConfig":
        """Short timings (tests): 1 s hold, 1 cycle per stage, short pauses."""
        return ProtocolConfig(release_s=0.3, hold_s=0.5, shake_cycles=1, offset_s=0.5, pause_s=0.2)


@dataclass
class TrialResult:
    object: str
    grasp: str
    controller: str
    score: int
    meaning: str
    #: Phase in which the object dropped (None: held to the end).
    dropped_in: Optional[str]
    drop_time_s: Optional[float]
    #: Contacts at t = 0 (hand-object count, deepest penetration m): should be 0 (pitfall 6).
    contacts_at_start: int
    penetration_at_start_mm: float
    #: Placement overlap with the hand before the start shift (mm) and the shift (hand frame, mm).
    overlap_before_shift_mm: float
    start_shift_mm: Tuple[float, float, float]
    #: At the end of closing (support on).
    contacts_closed: int
    links_touching_closed: int
    #: How far the fingers pushed the object against its (soft) support while closing (mm).
    support_displacement_mm: float
    #: Deepest hand-object penetration over the whole run (mm).
    max_penetration_mm: float
    #: Largest object displacement in the palm frame since release, per phase (mm, deg).
    slip_mm: Dict[str, float]
    slip_deg: Dict[str, float]
    #: Mean hand-object contact count per phase.
    mean_contacts: Dict[str, float]
    peak_base_acc: Dict[str, float]
    #: Normal force of each finger on the object (N, ``GRIP_GROUPS``) at the end of closing
    #: (support on) and its mean over the hold phase (empty if the object dropped before).
    grip_closed_N: Dict[str, float]
    grip_held_N: Dict[str, float]
    sim_time_s: float
    wall_time_s: float
    placement: Tuple[float, float, float]
    thesis: Dict[str, Dict[str, int]] = field(default_factory=dict)
    trace: Optional[Dict[str, np.ndarray]] = None

    def row(self) -> Dict[str, Any]:
        """Flat dict for CSV."""
        d = {
            "object": self.object,
            "grasp": self.grasp,
            "controller": self.controller,
            "score": self.score,
            "dropped_in": self.dropped_in or "",
            "drop_time_s": "" if self.drop_time_s is None else round(self.drop_time_s, 3),
            "contacts_at_start": self.contacts_at_start,
            "penetration_at_start_mm": round(self.penetration_at_start_mm, 3),
            "overlap_before_shift_mm": round(self.overlap_before_shift_mm, 3),
            "start_shift_mm": "/".join(f"{v:.1f}" for v in self.start_shift_mm),
            "contacts_closed": self.contacts_closed,
            "links_touching_closed": self.links_touching_closed,
            "support_displacement_mm": round(self.support_displacement_mm, 2),
            "max_penetration_mm": round(self.max_penetration_mm, 3),
            "max_slip_mm": round(max(self.slip_mm.values(), default=0.0), 2),
            "max_slip_deg": round(max(self.slip_deg.values(), default=0.0), 2),
            "sim_time_s": round(self.sim_time_s, 3),
            "wall_time_s": round(self.wall_time_s, 3),
        }
        for name, grip in (("closed", self.grip_closed_N), ("held", self.grip_held_N)):
            for g in GRIP_GROUPS:
                d[f"grip_{name}_{g}_N"] = round(grip[g], 3) if g in grip else ""
            d[f"grip_{name}_total_N"] = round(sum(grip.values()), 3) if grip else ""
        return d


# ---------------------------------------------------------------- base trajectory


def _minjerk(t: float, T: float) -> Tuple[float, float, float]:
    """Minimum-jerk 0 → 1 over T: (s, ds/dt, d²s/dt²)."""
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    if t >= T:
        return 1.0, 0.0, 0.0
    u = t / T
    s = u**3 * (10 - 15 * u + 6 * u * u)
    ds = (30 * u**2 - 60 * u**3 + 30 * u**4) / T
    dds = (60 * u - 180 * u**2 + 120 * u**3) / (T * T)
    return s, ds, dds


@dataclass
class Segment:
    phase: str
    duration: float
    #: t (s from the segment start) → (pos, vel, acc) as 3-vectors, world, from the start pose.
    f: Callable[[float], Tuple[np.ndarray, np.ndarray, np.ndarray]]


def base_schedule(cfg: ProtocolConfig) -> List[Segment]:
    """The base's trajectory, segment by segment."""
    z = np.array([0.0, 0.0, 1.0])
    lift = cfg.lift_height * z
    segs: List[Segment] = []

    def still(p: np.ndarray):
        zero = np.zeros(3)
        return lambda t: (p.copy(), zero, zero)

    def move(p0: np.ndarray, p1: np.ndarray, T: float):
        d = p1 - p0
        return lambda t: (lambda s: (p0 + s[0] * d, s[1] * d, s[2] * d))(_minjerk(t, T))

    def oscillate(c: np.ndarray, axis: np.ndarray, A: float, w: float):
        return lambda t: (c - A * math.cos(w * t) * axis, A * w * math.sin(w * t) * axis, A * w * w * math.cos(w * t) * axis)

    zero = np.zeros(3)
    segs.append(Segment("close", 2.5 if cfg.close_s is None else cfg.close_s, still(zero)))
    segs.append(Segment("release", cfg.release_s, still(zero)))
    segs.append(Segment("lift", cfg.lift_s, move(zero, lift, cfg.lift_s)))
    segs.append(Segment("hold", cfg.hold_s, still(lift)))
    A = cfg.shake_amplitude
    for k, f in enumerate(cfg.shake_frequencies):
        phase = f"shake{k + 1}"
        w = 2 * math.pi * f
        for ax in cfg.shake_axes:
            a = np.asarray(ax, dtype=float)
            a = a / np.linalg.norm(a)
            segs.append(Segment(phase, cfg.offset_s, move(lift, lift - A * a, cfg.offset_s)))
            segs.append(Segment(phase, cfg.shake_cycles / f, oscillate(lift, a, A, w)))
            segs.append(Segment(phase, cfg.offset_s, move(lift - A * a, lift, cfg.offset_s)))
        segs.append(Segment(phase, cfg.pause_s, still(lift)))
    return segs


# ---------------------------------------------------------------- the trial


def _controller_step_fn(controller) -> Callable[[float, np.ndarray, np.ndarray], np.ndarray]:
    """``step(t, q)`` or ``step(t, q, qd)``, whichever the controller takes."""
    step = controller.step
    try:
        params = [p for p in inspect.signature(step).parameters.values() if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
        takes_qd = len(params) >= 3
    except (TypeError, ValueError):  # compiled methods may have no signature
        takes_qd = True
    if takes_qd:
        def call(t, q, qd):
            return step(t, q, qd)
    else:
        def call(t, q, qd):
            return step(t, q)
    return call


def _check_names(controller) -> None:
    jn = list(getattr(controller, "joint_names"))
    an = list(getattr(controller, "actuator_names"))
    if jn != list(JOINT_NAMES):
        raise ValueError(f"controller joint_names differ from the testbed's (by name and order): {jn}")
    if an != list(ACTUATOR_NAMES):
        raise ValueError(f"controller actuator_names differ from the testbed's (by name and order): {an}")


def _controller_rotation(controller) -> Tuple[Tuple[float, float, float], ...]:
    """The object's rotation the controller assumes (``object['rotation']``, 3×3), else identity."""
    o = getattr(controller, "object", None)
    if isinstance(o, dict) and o.get("rotation") is not None:
        r = np.asarray(o["rotation"], dtype=float).reshape(3, 3)
        return tuple(tuple(float(v) for v in row) for row in r)  # type: ignore[return-value]
    return ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def object_placement(controller, obj: TestObject, offset: Sequence[float] = (0, 0, 0)) -> Tuple[float, float, float]:
    """Where the object starts (hand frame): the controller's own object position when it
    reports one (``controller.object['position']``), else the placement policy, plus
    ``offset``."""
    pos = None
    o = getattr(controller, "object", None)
    if isinstance(o, dict) and o.get("position") is not None:
        pos = [float(v) for v in o["position"]]
    if pos is None:
        pos = list(policy_position(obj.model))
    return tuple(float(p + d) for p, d in zip(pos, offset))  # type: ignore[return-value]


def run_trial(
    controller,
    obj: TestObject,
    cfg: Optional[ProtocolConfig] = None,
    options: Optional[ModelOptions] = None,
    *,
    testbed_hook: Optional[Callable[[Testbed], None]] = None,
    on_phase: Optional[Callable[[Testbed, str, float], None]] = None,
) -> TrialResult:
    """Runs the whole protocol once and scores it (Table 4.1).

    ``testbed_hook(tb)`` runs once after the model is built (e.g. to change a parameter);
    ``on_phase(tb, phase, t)`` at the start of each phase and with ``"end"`` at the end
    (e.g. to render snapshots)."""
    cfg = cfg or ProtocolConfig()
    _check_names(controller)
    ctick = getattr(controller, "tick_s", None)
    if ctick is not None and abs(float(ctick) - cfg.tick_s) > 1e-12:
        raise ValueError(f"controller tick {ctick} s differs from the protocol's {cfg.tick_s} s")
    opt = options or ModelOptions()
    actuation = str(getattr(controller, "actuation", "position"))
    if actuation != opt.actuation:
        raise ValueError(
            f"the controller ({getattr(controller, 'kind', type(controller).__name__)}) commands by {actuation}, "
            f"the testbed takes {opt.actuation} (ModelOptions.actuation; profile [actuation] mode)"
        )
    wall0 = time.perf_counter()
    place = object_placement(controller, obj, cfg.position_offset)
    orientation = cfg.orientation or DEFAULT_ORIENTATION[obj.grasp]
    hand_pose = HandPose.preset(orientation, place)
    tb = build_testbed(obj, ObjectPlacement(place, _controller_rotation(controller)), hand_pose, opt)
    if hasattr(controller, "set_gravity"):
        # gravity in the controller's world frame (the hand's root frame), for its gravity
        # compensation; the base only translates, so it holds for the whole trial
        controller.set_gravity(hand_pose.matrix.T @ np.asarray(tb.model.opt.gravity, dtype=float))
    if testbed_hook:
        testbed_hook(tb)
    m, d = tb.model, tb.data
    pre = getattr(controller, "pre_shape", None)
    q0 = np.zeros(24) if pre is None else np.asarray(pre, dtype=float)
    lo, hi = m.jnt_range[tb.joint_ids, 0], m.jnt_range[tb.joint_ids, 1]
    tb.set_hand_posture(np.clip(q0, lo, hi))
    tb.set_base_target(np.zeros(3))
    mujoco.mj_forward(m, d)
    c_overlap = tb.contacts()
    shift = tb.resolve_start_overlap() if cfg.resolve_overlap else np.zeros(3)
    if cfg.tell_start_shift and np.any(shift != 0.0) and hasattr(controller, "set_object_position"):
        controller.set_object_position(np.asarray(place, dtype=float) + shift)
    c0 = tb.contacts()
    p_start = tb.object_position()
    support_disp = 0.0

    step_fn = _controller_step_fn(controller)
    substeps = max(1, int(round(cfg.tick_s / m.opt.timestep)))
    if cfg.close_s is None:
        nd = getattr(controller, "natural_duration", None)
        cfg = dataclasses.replace(cfg, close_s=float(nd) if nd else 2.5)
    segs = base_schedule(cfg)

    slip_mm: Dict[str, float] = {}
    slip_deg: Dict[str, float] = {}
    contact_sum: Dict[str, float] = {}
    contact_n: Dict[str, int] = {}
    peak_acc: Dict[str, float] = {}
    max_pen = c0["hand_object_penetration"]
    ref_pos = ref_rot = None
    last_contact_t = 0.0
    dropped_in: Optional[str] = None
    drop_t: Optional[float] = None
    closed_contacts = closed_links = 0
    grip_closed: Dict[str, float] = {}
    grip_hold_sum = {g: 0.0 for g in GRIP_GROUPS}
    grip_hold_n = 0
    trace: Dict[str, list] = {"t": [], "phase": [], "base": [], "obj_palm": [], "contacts": []}

    t = 0.0
    # The controller's clock is the tick clock, tick · tick_s (as the daemon's n · period), not
    # the physics time summed over sub-steps: the two differ by rounding, and a controller
    # whose step depends on time (schedules, the grip's squeeze) must see the daemon's times.
    tick = 0
    seg_i, seg_t0 = 0, 0.0
    released = False
    last_phase = None
    t_end = sum(s.duration for s in segs)
    while t < t_end - 1e-9:
        # segment bookkeeping
        while seg_i < len(segs) and t >= seg_t0 + segs[seg_i].duration - 1e-9:
            seg_t0 += segs[seg_i].duration
            seg_i += 1
        if seg_i >= len(segs):
            break
        seg = segs[seg_i]
        if on_phase is not None and seg.phase != last_phase:
            on_phase(tb, seg.phase, t)
        last_phase = phase = seg.phase
        if phase != "close" and not released:
            # end of closing: record, then release the support
            cc = tb.contacts()
            closed_contacts, closed_links = int(cc["hand_object"]), int(cc["links_touching"])
            grip_closed = tb.finger_normal_forces()
            support_disp = float(np.linalg.norm(tb.object_position() - p_start))
            tb.release_support()
            released = True
            ref_pos, ref_rot = tb.object_in_palm()
            last_contact_t = t
        # control tick
        cmd = np.asarray(step_fn(tick * cfg.tick_s, tb.q_measured(), tb.qd_measured()), dtype=float)
        tick += 1
        if cmd.shape != (20,) or not np.all(np.isfinite(cmd)):
            raise ValueError(f"controller returned {cmd.shape} commands (need 20 finite values)")
        tb.set_commands(cmd)
        if tb.effort_mode:
            tau = np.asarray(controller.efforts(), dtype=float)
            if tau.shape != (20,) or not np.all(np.isfinite(tau)):
                raise ValueError(f"controller returned {tau.shape} efforts (need 20 finite torques)")
            tb.set_efforts(tau)
        for _ in range(substeps):
            p, v, a = seg.f(min(t - seg_t0, seg.duration))
            tb.set_base_target(p, v, a)
            peak_acc[phase] = max(peak_acc.get(phase, 0.0), float(np.linalg.norm(a)))
            tb.physics_step()
            t += m.opt.timestep
        # measurements
        cc = tb.contacts()
        max_pen = max(max_pen, cc["hand_object_penetration"])
        contact_sum[phase] = contact_sum.get(phase, 0.0) + cc["hand_object"]
        contact_n[phase] = contact_n.get(phase, 0) + 1
        if phase == "hold":
            for g, f in tb.finger_normal_forces().items():
                grip_hold_sum[g] += f
            grip_hold_n += 1
        pos, rot = tb.object_in_palm()
        if released:
            disp = float(np.linalg.norm(pos - ref_pos))
            ang = float(np.degrees(np.arccos(np.clip((np.trace(ref_rot.T @ rot) - 1.0) / 2.0, -1.0, 1.0))))
            slip_mm[phase] = max(slip_mm.get(phase, 0.0), disp * 1000.0)
            slip_deg[phase] = max(slip_deg.get(phase, 0.0), ang)
            if cc["hand_object"] > 0:
                last_contact_t = t
            if dropped_in is None and (disp > cfg.drop_distance or t - last_contact_t >= cfg.contact_loss_s):
                dropped_in, drop_t = phase, t
                if cfg.stop_on_drop:
                    break
        if cfg.record:
            trace["t"].append(t)
            trace["phase"].append(phase)
            trace["base"].append(tb.base_position())
            trace["obj_palm"].append(pos)
            trace["contacts"].append(cc["hand_object"])

    if on_phase is not None:
        on_phase(tb, "end", t)
    score = 5 if dropped_in is None else PHASE_SCORE[dropped_in]
    return TrialResult(
        object=obj.name,
        grasp=obj.grasp,
        controller=str(getattr(controller, "kind", type(controller).__name__)),
        score=score,
        meaning=SCORE_MEANING[score],
        dropped_in=dropped_in,
        drop_time_s=drop_t,
        contacts_at_start=int(c0["hand_object"]),
        penetration_at_start_mm=1000.0 * c0["hand_object_penetration"],
        overlap_before_shift_mm=1000.0 * c_overlap["hand_object_penetration"],
        start_shift_mm=tuple(float(v) * 1000.0 for v in shift),  # type: ignore[arg-type]
        contacts_closed=closed_contacts,
        links_touching_closed=closed_links,
        support_displacement_mm=1000.0 * support_disp,
        max_penetration_mm=1000.0 * max_pen,
        slip_mm=slip_mm,
        slip_deg=slip_deg,
        mean_contacts={k: contact_sum[k] / contact_n[k] for k in contact_sum},
        peak_base_acc=peak_acc,
        grip_closed_N=grip_closed,
        grip_held_N={g: v / grip_hold_n for g, v in grip_hold_sum.items()} if grip_hold_n else {},
        sim_time_s=t,
        wall_time_s=time.perf_counter() - wall0,
        placement=place,
        thesis=obj.thesis,
        trace={k: np.asarray(v) for k, v in trace.items()} if cfg.record else None,
    )
