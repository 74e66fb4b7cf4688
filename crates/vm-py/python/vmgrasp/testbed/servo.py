"""The Shadow hand's host-side joint position servo, as Shadow's driver runs it (issue 13).

What the real hand runs in position mode (``sr_mechanism_controllers/SrhJointPositionController``,
``shadow-robot/sr_core``, ``src/srh_joint_position_controller.cpp``, ``update()``), per actuator
at the driver's 1 kHz on the latest position command (the project's controllers send one every
8 ms, 125 Hz):

1. ``command`` = the actuator's demand (J0: the J1 + J2 sum), clamped to the joint range;
   ``error = position − command`` (J0: J1 + J2 − command);
2. a **hysteresis deadband** (``sr_utilities/sr_deadband.hpp``, ``HysteresisDeadband``): the
   mean of the last errors (up to 51: pushed, averaged, then the deque is cut to 50) is
   compared with ``position_deadband``; while the demand is unchanged and that mean is below
   the deadband the controller is "in the deadband" and stays there until the mean exceeds
   5 × the deadband; a new demand leaves it. In the deadband the error is zero, so the motor
   gets no demand;
3. a PID ``p·(−error) + d·(−error_dot)`` (``i = 0`` in every entry), clamped to
   ``±max_force``. The result is a **PWM demand** to the motor board (the "PWM" controllers;
   Shadow's documentation, ``sr_dexterous_hand_documentation``, ``ed_control_description.rst``:
   host-side position loop 1 kHz, output "PWM demand").

The numbers (``SHADOW_POSITION_PID``) are ``shadow-robot/sr-config``,
``sr_ethercat_hand_config/controls/host/rh/sr_edc_joint_position_controllers_PWM.yaml`` at
commit e22f01a3ceeee403cb753871506489006786439f. Their signs encode the motor/tendon
direction of each actuator; the magnitudes are what act on the joint.

**Driver units → N·m.** The PWM demand's full scale is 1023 (the controller's default
``max_force`` when a config gives none, ``read_parameters()``: the whole 10-bit PWM range).
At full PWM a stalled motor pulls its tendon with its "tendon load at full power" (Shadow's
``md_motor_unit.rst``: 110 N for the 16 small motors, 190 N for the 4 large ones). The joint
torque at full PWM is taken as the hand description's joint effort limit (``<limit effort>``
of ``urdf/shadow_hand_right.urdf``, the sr_description values, spec §3: fingers 2 N·m, THJ5 5,
THJ4 3, THJ3 and THJ2 2, THJ1 1, WRJ2 10, WRJ1 30 N·m). So a driver value u is the torque
``u / 1023 · τ_full``: p in N·m/rad = p / 1023 · τ_full, d in N·m·s/rad = d / 1023 · τ_full,
the stall torque max_force / 1023 · τ_full. For a finger J3: kp 11.1 N·m/rad (legacy testbed
1), stall 1.17 N·m (legacy 1). Cross-check: 2 N·m at 110 N is an 18 mm tendon moment arm, and
1.17 N·m at the 96 mm of an extended finger is 12 N at the tip. (The wrist's 30 N·m at 190 N
would be a 16 cm arm: the description's wrist limit is not a motor figure; the wrist does not
touch the objects here.)

**Back-EMF** (``ModelOptions.back_emf``, issue 13): a PWM demand is a voltage, so a motor's
torque falls with its speed, ``τ = τ_full·(u − q̇/ω_full)``, u the PWM fraction. In the
testbed that is a joint damping ``c = τ_full/ω_full`` (:func:`back_emf_damping`; J0: on the
J1 + J2 tendon) with ``τ_full`` as above and ``ω_full`` the description's velocity limit
(``<limit velocity>``: 2 rad/s for the wrist, the fingers, THJ2 and LFJ5, 4 for THJ1, THJ3, THJ4, THJ5),
taken as the joint's no-load speed at full PWM. It acts whether or not the driver is in its
deadband (a zero PWM demand brakes the motor through its H-bridge). Default scope: the two
wrist actuators (WRJ1 15, WRJ2 5 N·m·s/rad). Without it, the gravity-loaded wrist
limit-cycles: its static error (≈ 0.44 N·m / 226 N·m/rad ≈ 2 mrad) sits at its 3 mrad
deadband, the 125 Hz commands take it out of the deadband every 8 ms and the free wrist falls
back in between (REPORT.md, "The wrist's limit cycle").

**What is not modelled**: the PWM → torque map is taken as linear; back-EMF on the fingers
and thumb by default (``back_emf = "all"`` adds it); the motor board's own loops;
tendon elasticity and backlash; the friction compensator (``friction_deadband``; its friction
map is per-hand calibration data, empty by default); the derivative's low-pass filter
(``pos_filter``): the d term acts on the measured velocity (−q̇, equal to −error_dot between
command steps), which MuJoCo integrates implicitly (``implicitfast``; an explicit d·q̇ at 1 ms
would be unstable on the 2e-4 kg·m² joint armature).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Sequence, Tuple

import numpy as np

#: Full-scale PWM demand (driver units): SrhJointPositionController's default max_force.
PWM_FULL_SCALE = 1023.0

#: sr-config's deadband_multiplicator and nb_errors_for_avg of HysteresisDeadband (defaults).
DEADBAND_MULTIPLIER = 5.0
DEADBAND_AVERAGE = 51  # the deque holds 51 errors when the average is taken (pushed, averaged, cut to 50)


@dataclass(frozen=True)
class ShadowPid:
    """One actuator's entry of sr_edc_joint_position_controllers_PWM.yaml (magnitudes)."""

    #: Proportional gain, PWM units per rad.
    p: float
    #: Derivative gain, PWM units per rad/s.
    d: float
    #: Output clamp, PWM units.
    max_force: float
    #: position_deadband (rad).
    position_deadband: float


#: sr-config commit e22f01a3…, ``sh_rh_<joint>_position_controller/pid`` (|p|, |d|, max_force,
#: position_deadband); i and i_clamp are 0 in every entry.
SHADOW_POSITION_PID: Dict[str, ShadowPid] = {
    "rh_FFJ0": ShadowPid(5700.0, 0.0, 600.0, 0.002),
    "rh_FFJ3": ShadowPid(5700.0, 280.0, 600.0, 0.002),
    "rh_FFJ4": ShadowPid(7900.0, 370.0, 400.0, 0.003),
    "rh_MFJ0": ShadowPid(4900.0, 0.0, 600.0, 0.002),
    "rh_MFJ3": ShadowPid(5700.0, 290.0, 600.0, 0.002),
    "rh_MFJ4": ShadowPid(8100.0, 370.0, 400.0, 0.003),
    "rh_RFJ0": ShadowPid(5500.0, 0.0, 600.0, 0.002),
    "rh_RFJ3": ShadowPid(5700.0, 290.0, 600.0, 0.002),
    "rh_RFJ4": ShadowPid(7700.0, 380.0, 400.0, 0.003),
    "rh_LFJ0": ShadowPid(5300.0, 0.0, 600.0, 0.002),
    "rh_LFJ3": ShadowPid(5500.0, 290.0, 600.0, 0.002),
    "rh_LFJ4": ShadowPid(8100.0, 350.0, 400.0, 0.003),
    "rh_LFJ5": ShadowPid(6900.0, 270.0, 500.0, 0.003),
    "rh_THJ1": ShadowPid(5700.0, 270.0, 500.0, 0.002),
    "rh_THJ2": ShadowPid(5900.0, 270.0, 500.0, 0.002),
    "rh_THJ3": ShadowPid(7900.0, 390.0, 400.0, 0.003),
    "rh_THJ4": ShadowPid(5900.0, 320.0, 500.0, 0.003),
    "rh_THJ5": ShadowPid(6100.0, 330.0, 600.0, 0.003),
    "rh_WRJ1": ShadowPid(7700.0, 270.0, 500.0, 0.003),
    "rh_WRJ2": ShadowPid(9400.0, 120.0, 500.0, 0.003),
}


#: Effort mode (issue 16): ``max_force`` of each actuator's ``SrhEffortJointController``
#: (driver units, the PWM demand's clamp), ``shadow-robot/sr-config``,
#: ``sr_ethercat_hand_config/controls/host/rh/sr_edc_effort_controllers_PWM.yaml`` at commit
#: 009746168a197c13cb5ab3cf121e7ec70ca53c0c. The same as the position loop's except THJ4
#: (600 vs 500) and the wrist (800 vs 500). Their ``friction_deadband`` (5 units) feeds the
#: friction compensator, whose map is empty by default (not modelled, as in position mode).
SHADOW_EFFORT_MAX_FORCE: Dict[str, float] = {
    "rh_FFJ0": 600.0, "rh_FFJ3": 600.0, "rh_FFJ4": 400.0,
    "rh_MFJ0": 600.0, "rh_MFJ3": 600.0, "rh_MFJ4": 400.0,
    "rh_RFJ0": 600.0, "rh_RFJ3": 600.0, "rh_RFJ4": 400.0,
    "rh_LFJ0": 600.0, "rh_LFJ3": 600.0, "rh_LFJ4": 400.0, "rh_LFJ5": 500.0,
    "rh_THJ1": 500.0, "rh_THJ2": 500.0, "rh_THJ3": 400.0, "rh_THJ4": 600.0, "rh_THJ5": 600.0,
    "rh_WRJ1": 800.0, "rh_WRJ2": 800.0,
}  # fmt: skip


def _actuator_limit(actuator: str, urdf_limit: Dict[str, float], what: str) -> float:
    """The description's ``<limit {what}>`` of the joint ``actuator`` drives (J0: of J1 and
    J2, which must agree)."""
    base = actuator[:-1]
    if actuator.endswith("J0"):
        v1, v2 = urdf_limit[base + "1"], urdf_limit[base + "2"]
        if v1 != v2:
            raise ValueError(f"{actuator}: J1 and J2 {what} limits differ ({v1} vs {v2})")
        return v1
    return urdf_limit[actuator]


def full_pwm_torque(actuator: str, urdf_effort: Dict[str, float]) -> float:
    """Joint torque (N·m) of a full-scale PWM demand on ``actuator``: the description's effort
    limit of its joint (J0: of J1 and J2, which must agree)."""
    return _actuator_limit(actuator, urdf_effort, "effort")


#: Which actuators get the motors' back-EMF damping (``ModelOptions.back_emf``).
BACK_EMF_SCOPES = ("wrist", "all", "off")


def back_emf_actuators(scope: str, actuators: Sequence[str]) -> Tuple[str, ...]:
    """The actuators of ``actuators`` that the back-EMF scope covers."""
    if scope not in BACK_EMF_SCOPES:
        raise ValueError(f"ModelOptions.back_emf: unknown scope {scope!r}; one of {BACK_EMF_SCOPES}")
    if scope == "off":
        return ()
    return tuple(a for a in actuators if scope == "all" or a.startswith("rh_WR"))


def back_emf_damping(actuator: str, urdf_effort: Dict[str, float], urdf_velocity: Dict[str, float]) -> float:
    """The back-EMF damping (N·m·s/rad) of ``actuator``'s motor at the joint: the full-PWM
    stall torque over the full-PWM no-load speed, taken as the description's effort and
    velocity limits (J0: of J1 and J2)."""
    speed = _actuator_limit(actuator, urdf_velocity, "velocity")
    if not speed > 0.0:
        raise ValueError(f"{actuator}: velocity limit must be > 0 rad/s, got {speed}")
    return full_pwm_torque(actuator, urdf_effort) / speed


def effort_limit(actuator: str, urdf_effort: Dict[str, float]) -> float:
    """The largest torque (N·m) an effort command gets on ``actuator`` (J0: the tendon torque
    on J1 and on J2): Shadow's effort controller clamps its demand to ``max_force``
    (:data:`SHADOW_EFFORT_MAX_FORCE`), a PWM demand, which is ``max_force / 1023 · τ_full`` at
    the joint (the same driver-units → N·m map as the position loop's)."""
    return SHADOW_EFFORT_MAX_FORCE[actuator] / PWM_FULL_SCALE * full_pwm_torque(actuator, urdf_effort)


@dataclass(frozen=True)
class ServoGains:
    """An actuator's servo in SI units."""

    kp: float  # N·m/rad
    kd: float  # N·m·s/rad
    stall: float  # N·m
    deadband: float  # rad


def si_gains(actuator: str, urdf_effort: Dict[str, float], kp_scale: float = 1.0) -> ServoGains:
    pid = SHADOW_POSITION_PID[actuator]
    per_unit = full_pwm_torque(actuator, urdf_effort) / PWM_FULL_SCALE
    return ServoGains(kp=kp_scale * pid.p * per_unit, kd=pid.d * per_unit, stall=pid.max_force * per_unit, deadband=pid.position_deadband)


class ShadowServo:
    """The host-side position loop for the 20 actuators, one :meth:`update` per 1 ms physics
    step. ``coupling`` (20 × 24) maps joint positions to actuator positions (J0 = J1 + J2).

    The P term is written to the actuators' ``ctrl`` (a torque; MuJoCo's actuator has gain 1);
    the d term is the actuator's velocity bias ``−kd·v`` (``biasprm[2]``), switched off in the
    deadband; MuJoCo clamps their sum to ``±stall`` (``forcerange``), as the driver clamps the
    PID output to max_force. Allocation-light: fixed arrays, a ring buffer of errors."""

    def __init__(self, gains: Sequence[ServoGains], coupling: np.ndarray):
        self.kp = np.array([g.kp for g in gains])
        self.kd = np.array([g.kd for g in gains])
        self.stall = np.array([g.stall for g in gains])
        self.deadband = np.array([g.deadband for g in gains])
        self.coupling = np.asarray(coupling, dtype=float)
        n = len(gains)
        self.command = np.zeros(n)
        self._errors = np.zeros((n, DEADBAND_AVERAGE))
        self.reset()

    def reset(self, command: Sequence[float] = None) -> None:
        """Forgets the error history (the driver's ``starting()``); ``command`` is the demand."""
        if command is not None:
            self.command[:] = command
        self._errors[:] = 0.0
        self._count = 0
        self._slot = 0
        self._last_demand = np.full(len(self.kp), np.nan)
        self._entered = np.zeros(len(self.kp), dtype=bool)
        self.in_deadband = np.zeros(len(self.kp), dtype=bool)

    def set_command(self, command: Sequence[float]) -> None:
        """The latest position demand (rad, 20, already clamped to the ranges)."""
        self.command[:] = command

    def update(self, q: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """One 1 kHz step at joint positions ``q`` (24): returns (P torque per actuator,
        whether each is in the deadband)."""
        x = self.coupling @ q
        error = x - self.command
        # HysteresisDeadband.is_in_deadband: push, average, decide, then cut the deque to 50
        self._errors[:, self._slot] = error
        self._slot = (self._slot + 1) % DEADBAND_AVERAGE
        self._count = min(self._count + 1, DEADBAND_AVERAGE)
        avg = np.abs(self._errors.sum(axis=1) / self._count)
        new_demand = self.command != self._last_demand
        entered = ~new_demand & (self._entered | (avg < self.deadband))
        leave = entered & (avg > DEADBAND_MULTIPLIER * self.deadband)
        self.in_deadband = entered & ~leave
        self._entered = self.in_deadband.copy()
        self._last_demand[:] = self.command
        torque = np.where(self.in_deadband, 0.0, -self.kp * error)
        return torque, self.in_deadband
