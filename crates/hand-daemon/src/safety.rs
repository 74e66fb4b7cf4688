//! The safety supervisor: everything between the controller's output and the hand.
//!
//! Per tick, in this order:
//! 1. **Input checks** ([`Supervisor::check_state`], [`Supervisor::note_input_faults`]): no
//!    joint state yet, a stale one (older than `stale_periods` control periods), a non-finite
//!    one, or a message the port dropped (NaN/inf, missing or unknown joints, malformed) since
//!    the previous tick → counted, and the commands are **held** this tick.
//! 2. **Latched stops**: the controller's total energy above `energy_bound_j`
//!    ([`Supervisor::check_energy`]) or a controller error / non-finite output → the grasp is
//!    stopped and the commands are held until the daemon is restarted.
//! 3. **Filter** ([`Supervisor::filter`]): disabled actuators get their held value; every
//!    command is clamped to its actuator range (J0 = J1 + J2 ranges summed); every command
//!    moves at most `slew_rad_s` × period from the previous one.
//!
//! Holding = sending the last safe command again. Before the first command the reference is
//! the measured posture ([`Supervisor::begin`]), so even the first command obeys the slew
//! limit. The start-up ([`StartUp`]) moves from the measured posture to the pre-shape along a
//! minimum-jerk path no faster than 80 % of the slew limit.
//!
//! **Effort commands** ([`Supervisor::for_effort`]: an effort profile sent in an effort command
//! style) are torques (N·m), and the same pipeline works in torque terms:
//! * holding never re-sends the last torque (a held torque keeps pushing a finger whose state
//!   is unknown): it sends the **safe torque**, damping only, −c·q̇ per actuator with the
//!   coupling's damping c on this tick's measured actuator velocity when the tick's joint state
//!   is fresh and finite (a latched stop, a dropped message, a commanded stop), and zero (the
//!   hand goes limp) when it is not (none yet, stale, non-finite, link lost) and at shutdown;
//! * a commanded `hold` is not a fault: the control loop freezes the virtual mechanism and its
//!   coupling keeps pulling the hand to it ([`vm_grasp::Controller::track`]), filtered as usual;
//! * the filter clamps each torque to ±its limit (`[safety] effort_limit_nm`, default Shadow's
//!   effort-controller `max_force`) and its change to `effort_rate_nm_s` × period; disabled
//!   actuators get 0 N·m. The safe torque is clamped but not rate-limited, and is the reference
//!   the next torques ramp from; before the first command the reference is 0 N·m.

use serde::Serialize;
use vm_grasp::{Actuation, Commands, DisabledActuators, ShadowHand, N_ACTUATORS, N_JOINTS};

use crate::config::SafetyConfig;
use crate::io::{fault, MeasuredState};

/// What the supervisor has counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct FaultCounts {
    /// Ticks before the first joint state.
    pub no_state_ticks: u64,
    /// Ticks with a stale joint state.
    pub stale_ticks: u64,
    /// Times the link to the hand was lost (no new joint state for `link_lost_periods`).
    pub link_losses: u64,
    /// Dropped messages with a NaN/inf value.
    pub non_finite: u64,
    /// Dropped messages missing a hand joint.
    pub missing_joint: u64,
    /// Dropped messages naming an unknown joint.
    pub unknown_joint: u64,
    /// Dropped undecodable messages.
    pub malformed: u64,
    /// Times the energy bound stopped the grasp (0 or 1: it latches).
    pub energy_stops: u64,
    /// Controller errors or non-finite outputs (latches).
    pub controller_faults: u64,
    /// Ticks on which a command was clamped to its range.
    pub clamped_ticks: u64,
    /// Ticks on which a command was slew-rate limited.
    pub slew_limited_ticks: u64,
    /// Ticks on which the commands were held (any reason).
    pub hold_ticks: u64,
}

impl FaultCounts {
    /// Dropped input messages of every kind.
    pub fn input_faults(&self) -> u64 {
        self.non_finite + self.missing_joint + self.unknown_joint + self.malformed
    }
}

/// The supervisor's state.
pub struct Supervisor {
    params: SafetyConfig,
    period_s: f64,
    lower: Commands,
    upper: Commands,
    disabled: DisabledActuators,
    last: Option<Commands>,
    latched: u32,
    input_totals: [u64; 4],
    counts: FaultCounts,
    /// No new joint state for `link_lost_periods` (until the next fresh one).
    link_lost: bool,
    /// Position targets (rad) or torques (N·m) ([`Supervisor::for_effort`]).
    actuation: Actuation,
    /// Effort: the largest torque per actuator (N·m).
    effort_limit: Commands,
    /// Effort: the safe torque's damping per actuator (N·m·s/rad).
    damping: Commands,
    /// The joints each actuator drives (the second `None` but for a J0 tendon).
    actuator_joints: [(usize, Option<usize>); N_ACTUATORS],
    /// The actuator velocities (rad/s) of this tick's joint state, if it was usable.
    fresh_velocity: Option<Commands>,
}

impl Supervisor {
    /// Replaces the disabled actuators (a profile switch: the new controller's). Allocation-free.
    pub fn set_disabled(&mut self, disabled: &DisabledActuators) {
        self.disabled = disabled.clone();
    }

    /// A supervisor for `hand` running at `period_s`; `disabled` = (actuator name, held value).
    pub fn new(hand: &ShadowHand, disabled: &[(String, f64)], params: SafetyConfig, period_s: f64) -> vm_grasp::Result<Self> {
        let mut lower = [0.0; N_ACTUATORS];
        let mut upper = [0.0; N_ACTUATORS];
        for (k, a) in hand.actuators().iter().enumerate() {
            lower[k] = a.lower;
            upper[k] = a.upper;
        }
        let held = DisabledActuators::from_list(hand, disabled)?;
        let actuator_joints = std::array::from_fn(|k| {
            let joints = &hand.actuators()[k].joints;
            (joints[0], joints.get(1).copied())
        });
        Ok(Supervisor {
            params,
            period_s,
            lower,
            upper,
            disabled: held,
            last: None,
            latched: 0,
            input_totals: [0; 4],
            counts: FaultCounts::default(),
            link_lost: false,
            actuation: Actuation::Position,
            effort_limit: [0.0; N_ACTUATORS],
            damping: [0.0; N_ACTUATORS],
            actuator_joints,
            fresh_velocity: None,
        })
    }

    /// The supervisor for effort commands (module docs): torque limits from `[safety]
    /// effort_limit_nm` and the hand's, `damping` (N·m·s/rad per actuator, the coupling's:
    /// [`vm_grasp::Controller::coupling`]) for the safe torque. A bad `effort_limit_nm` is an
    /// error naming it.
    pub fn for_effort(mut self, hand: &ShadowHand, damping: Commands) -> crate::Result<Self> {
        self.effort_limit = self.params.effort_limits(hand)?;
        self.actuation = Actuation::Effort;
        self.set_damping(damping);
        Ok(self)
    }

    /// Replaces the safe torque's damping (a profile switch). Allocation-free.
    pub fn set_damping(&mut self, damping: Commands) {
        self.damping = damping;
    }

    /// Whether the commands are positions (rad) or torques (N·m).
    pub fn actuation(&self) -> Actuation {
        self.actuation
    }

    /// Effort: the largest torque per actuator (N·m); position: all 0.
    pub fn effort_limits(&self) -> &Commands {
        &self.effort_limit
    }

    /// Effort: the torque a hold sends now (N·m): −c·q̇ on the actuator velocities of this
    /// tick's joint state if it was usable, else 0; clamped to the limits, 0 for disabled
    /// actuators.
    pub fn safe_torque(&self) -> Commands {
        let Some(v) = self.fresh_velocity else {
            return [0.0; N_ACTUATORS];
        };
        std::array::from_fn(|k| {
            if self.disabled.is_disabled(k) {
                return 0.0;
            }
            (-self.damping[k] * v[k]).clamp(-self.effort_limit[k], self.effort_limit[k])
        })
    }

    /// The parameters.
    pub fn params(&self) -> &SafetyConfig {
        &self.params
    }

    /// What has been counted.
    pub fn counts(&self) -> &FaultCounts {
        &self.counts
    }

    /// The latched stop bits ([`fault::ENERGY`], [`fault::CONTROLLER`]); 0 while running.
    pub fn latched(&self) -> u32 {
        self.latched
    }

    /// The last safe command (what a hold sends), if any.
    pub fn last_command(&self) -> Option<&Commands> {
        self.last.as_ref()
    }

    /// Sets the slew reference to the measured actuator positions before the first command
    /// (effort: to 0 N·m, whatever is measured).
    pub fn begin(&mut self, measured_actuators: Commands) {
        self.last = Some(match self.actuation {
            Actuation::Position => measured_actuators,
            Actuation::Effort => [0.0; N_ACTUATORS],
        });
    }

    /// The latest joint state, if usable: `Err(bits)` for none yet ([`fault::NO_STATE`]), stale
    /// (older than `stale_periods` × period at `now_s`, [`fault::STALE`], and older than
    /// `link_lost_periods` × period also [`fault::LINK_LOST`], counted once per loss) or
    /// non-finite ([`fault::INPUT`], counted as a dropped message).
    pub fn check_state(&mut self, now_s: f64, latest: Option<MeasuredState>) -> Result<MeasuredState, u32> {
        self.fresh_velocity = None;
        let state = self.usable_state(now_s, latest)?;
        let qd = &state.velocity;
        self.fresh_velocity = Some(std::array::from_fn(|k| match self.actuator_joints[k] {
            (j, None) => qd[j],
            (j1, Some(j2)) => qd[j1] + qd[j2],
        }));
        Ok(state)
    }

    fn usable_state(&mut self, now_s: f64, latest: Option<MeasuredState>) -> Result<MeasuredState, u32> {
        let Some(state) = latest else {
            self.counts.no_state_ticks += 1;
            return Err(fault::NO_STATE);
        };
        if state.position.iter().chain(&state.velocity).any(|v| !v.is_finite()) || !state.stamp_s.is_finite() {
            self.counts.non_finite += 1;
            return Err(fault::INPUT);
        }
        // (1 ns of slack for the rounding of the two clocks' sums.)
        let age_s = now_s - state.stamp_s;
        if age_s > self.params.link_lost_periods as f64 * self.period_s + 1e-9 {
            if !self.link_lost {
                self.link_lost = true;
                self.counts.link_losses += 1;
            }
            self.counts.stale_ticks += 1;
            return Err(fault::STALE | fault::LINK_LOST);
        }
        if age_s > self.params.stale_periods as f64 * self.period_s + 1e-9 {
            self.counts.stale_ticks += 1;
            return Err(fault::STALE);
        }
        self.link_lost = false;
        Ok(state)
    }

    /// Takes the port's running totals of dropped messages by [`crate::io::InputFault::kind_index`];
    /// returns [`fault::INPUT`] if any were dropped since the previous call, else 0.
    pub fn note_input_faults(&mut self, totals: [u64; 4]) -> u32 {
        let mut new = false;
        for (kind, (&total, seen)) in totals.iter().zip(self.input_totals.iter_mut()).enumerate() {
            if total > *seen {
                let n = total - *seen;
                match kind {
                    0 => self.counts.non_finite += n,
                    1 => self.counts.missing_joint += n,
                    2 => self.counts.unknown_joint += n,
                    _ => self.counts.malformed += n,
                }
                *seen = total;
                new = true;
            }
        }
        if new {
            fault::INPUT
        } else {
            0
        }
    }

    /// Latches [`fault::ENERGY`] if `total_j` exceeds the bound (or is not finite); returns the
    /// latched bits.
    pub fn check_energy(&mut self, total_j: f64) -> u32 {
        if self.latched & fault::ENERGY == 0 && (total_j.is_nan() || total_j > self.params.energy_bound_j) {
            self.counts.energy_stops += 1;
            self.latched |= fault::ENERGY;
        }
        self.latched
    }

    /// Latches [`fault::CONTROLLER`] (a controller error).
    pub fn controller_failed(&mut self) {
        if self.latched & fault::CONTROLLER == 0 {
            self.counts.controller_faults += 1;
            self.latched |= fault::CONTROLLER;
        }
    }

    /// Whether the link to the hand is lost now: the latest joint state was older than
    /// `link_lost_periods` at the last check, and none fresh came since.
    pub fn link_lost(&self) -> bool {
        self.link_lost
    }

    /// Whether the grasp is stopped (a latched fault).
    pub fn stopped(&self) -> bool {
        self.latched != 0
    }

    /// The command to send for the controller's `target` given this tick's `hold` bits:
    /// the last safe command when holding (any [`fault::HOLDING`] bit, or a latched stop);
    /// otherwise `target` with disabled actuators held, clamped to the ranges and slew-limited.
    /// Effort commands: [`Supervisor::safe_torque`] when holding (a commanded hold excepted:
    /// module docs), else the torques clamped and rate-limited.
    /// Returns the command and this tick's fault bits; `None` before [`Supervisor::begin`].
    /// Allocation-free.
    pub fn filter(&mut self, target: &Commands, hold: u32) -> Option<(Commands, u32)> {
        let previous = self.last?;
        let mut bits = hold | self.latched;
        let holding = match self.actuation {
            Actuation::Position => fault::HOLDING,
            Actuation::Effort => fault::HOLDING & !fault::COMMANDED_HOLD,
        };
        if bits & holding == 0 && target.iter().any(|c| !c.is_finite()) {
            self.controller_failed();
            bits |= self.latched;
        }
        if bits & holding != 0 {
            self.counts.hold_ticks += 1;
            if self.actuation == Actuation::Effort {
                let safe = self.safe_torque();
                self.last = Some(safe);
                return Some((safe, bits));
            }
            return Some((previous, bits));
        }
        if bits & fault::COMMANDED_HOLD != 0 {
            self.counts.hold_ticks += 1;
        }
        let (max_step, lower, upper) = match self.actuation {
            Actuation::Position => (self.params.slew_rad_s * self.period_s, &self.lower, &self.upper),
            Actuation::Effort => (self.params.effort_rate_nm_s * self.period_s, &self.effort_limit, &self.effort_limit),
        };
        let effort = self.actuation == Actuation::Effort;
        let mut out = *target;
        for k in 0..N_ACTUATORS {
            if let Some(v) = self.disabled.held(k) {
                out[k] = if effort { 0.0 } else { v };
            }
            let (lo, hi) = if effort { (-lower[k], upper[k]) } else { (lower[k], upper[k]) };
            let clamped = out[k].clamp(lo, hi);
            if clamped != out[k] {
                bits |= fault::CLAMPED;
            }
            let step = clamped - previous[k];
            let limited = step.clamp(-max_step, max_step);
            if limited != step {
                bits |= fault::SLEW;
            }
            // Within the limit the command passes exactly: previous + (clamped − previous)
            // may round off by an ulp.
            out[k] = if limited == step { clamped } else { previous[k] + limited };
        }
        if bits & fault::CLAMPED != 0 {
            self.counts.clamped_ticks += 1;
        }
        if bits & fault::SLEW != 0 {
            self.counts.slew_limited_ticks += 1;
        }
        self.last = Some(out);
        Some((out, bits))
    }

    /// Holds from now on (shutdown): the last safe command with [`fault::SHUTDOWN`]
    /// (effort: 0 N·m, the hand limp: nothing damps it once the daemon is gone).
    pub fn hold_for_shutdown(&mut self) -> Option<(Commands, u32)> {
        let last = self.last?;
        let out = match self.actuation {
            Actuation::Position => last,
            Actuation::Effort => [0.0; N_ACTUATORS],
        };
        self.last = Some(out);
        Some((out, fault::SHUTDOWN | self.latched))
    }
}

/// The start-up: from the measured posture to the pre-shape along a minimum-jerk path
/// s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ (zero speed and acceleration at both ends).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartUp {
    /// The measured posture (rad, joint order), clamped to the limits.
    pub from: [f64; N_JOINTS],
    /// The pre-shape.
    pub to: [f64; N_JOINTS],
    /// How long it takes (s).
    pub duration_s: f64,
}

impl StartUp {
    /// Plans the move: at least `params.startup_s`, and long enough that no actuator command
    /// moves faster than 80 % of the slew limit (the path's peak speed is 1.875 × distance /
    /// duration).
    pub fn plan(hand: &ShadowHand, measured: &[f64; N_JOINTS], pre_shape: &[f64; N_JOINTS], params: &SafetyConfig) -> Self {
        let mut from = *measured;
        for (q, j) in from.iter_mut().zip(hand.joints()) {
            *q = q.clamp(j.limits.lower, j.limits.upper);
        }
        let none = DisabledActuators::default();
        let (mut a, mut b) = ([0.0; N_ACTUATORS], [0.0; N_ACTUATORS]);
        hand.commands(&from, &none, &mut a);
        hand.commands(pre_shape, &none, &mut b);
        let distance = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        let duration_s = params.startup_s.max(1.875 * distance / (0.8 * params.slew_rad_s));
        StartUp {
            from,
            to: *pre_shape,
            duration_s,
        }
    }

    /// The posture `t` seconds into the start-up (the pre-shape from `duration_s` on).
    pub fn posture(&self, t: f64) -> [f64; N_JOINTS] {
        let tau = if self.duration_s > 0.0 {
            (t / self.duration_s).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let s = tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau));
        std::array::from_fn(|i| self.from[i] + s * (self.to[i] - self.from[i]))
    }

    /// Whether the start-up is over at `t`.
    pub fn done(&self, t: f64) -> bool {
        t >= self.duration_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD: f64 = 0.008;

    fn hand() -> ShadowHand {
        ShadowHand::project_default().unwrap()
    }

    fn params() -> SafetyConfig {
        SafetyConfig {
            slew_rad_s: 2.0,
            stale_periods: 5,
            link_lost_periods: 20,
            energy_bound_j: 0.1,
            startup_s: 0.5,
            ..SafetyConfig::default()
        }
    }

    fn state(stamp_s: f64) -> MeasuredState {
        MeasuredState {
            stamp_s,
            position: [0.0; 24],
            velocity: [0.0; 24],
        }
    }

    fn started(hand: &ShadowHand) -> Supervisor {
        let mut s = Supervisor::new(hand, &[], params(), PERIOD).unwrap();
        s.begin([0.0; 20]);
        s
    }

    /// A command inside the ranges and the slew limit reaches the hand bit for bit as the
    /// controller computed it (no `previous + (target − previous)` rounding).
    #[test]
    fn a_command_within_the_limits_passes_exactly() {
        let h = hand();
        let mut s = started(&h);
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..200 {
            // Random commands within ±7 mrad of zero (inside the slew limit of 16 mrad per
            // tick from any previous one): near zero, previous + (target − previous) often
            // differs from target in the last bit.
            let target: Commands = std::array::from_fn(|k| {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                let a = &h.actuators()[k];
                (((rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.014).clamp(a.lower, a.upper)
            });
            let (out, bits) = s.filter(&target, 0).unwrap();
            assert_eq!(bits & (fault::SLEW | fault::CLAMPED), 0);
            for k in 0..20 {
                assert_eq!(out[k].to_bits(), target[k].to_bits(), "actuator {k}");
            }
        }
        let c = s.counts();
        assert_eq!((c.clamped_ticks, c.slew_limited_ticks, c.hold_ticks), (0, 0, 0), "nothing to count");
    }

    #[test]
    fn clamps_to_the_joint_limits() {
        let h = hand();
        let mut s = Supervisor::new(
            &h,
            &[],
            SafetyConfig {
                slew_rad_s: 1e6,
                ..params()
            },
            PERIOD,
        )
        .unwrap();
        s.begin([0.0; 20]);
        let ff0 = h.actuator_index("FFJ0").unwrap();
        let th5 = h.actuator_index("THJ5").unwrap();
        let mut target = [0.0; 20];
        target[ff0] = 4.0; // beyond J1 + J2 = π
        target[th5] = -5.0;
        let (out, bits) = s.filter(&target, 0).unwrap();
        assert_eq!(out[ff0], h.actuators()[ff0].upper);
        assert!((out[ff0] - std::f64::consts::PI).abs() < 1e-12);
        assert_eq!(out[th5], h.actuators()[th5].lower);
        assert!(bits & fault::CLAMPED != 0);
        assert_eq!(s.counts().clamped_ticks, 1);
    }

    #[test]
    fn limits_the_slew_rate_per_actuator() {
        let h = hand();
        let mut s = started(&h);
        let k = h.actuator_index("MFJ3").unwrap();
        let mut target = [0.0; 20];
        target[k] = 1.0;
        let mut previous = 0.0;
        for tick in 1..=100 {
            let (out, bits) = s.filter(&target, 0).unwrap();
            assert!(out[k] - previous <= 2.0 * PERIOD + 1e-12);
            previous = out[k];
            if tick < 62 {
                assert!(bits & fault::SLEW != 0, "tick {tick}");
                assert!((out[k] - tick as f64 * 2.0 * PERIOD).abs() < 1e-12);
            }
        }
        assert_eq!(previous, 1.0, "reaches the target");
        assert_eq!(s.counts().slew_limited_ticks, 62);
    }

    #[test]
    fn a_stale_state_holds_the_last_safe_command() {
        let h = hand();
        let mut s = started(&h);
        let k = h.actuator_index("FFJ3").unwrap();
        let mut target = [0.0; 20];
        target[k] = 0.01;
        assert!(s.check_state(1.0, Some(state(1.0 - 5.0 * PERIOD))).is_ok(), "5 periods old: fine");
        let (sent, _) = s.filter(&target, 0).unwrap();
        let stale = s.check_state(1.0, Some(state(1.0 - 5.1 * PERIOD))).unwrap_err();
        assert_eq!(stale, fault::STALE);
        target[k] = 0.5;
        let (held, bits) = s.filter(&target, stale).unwrap();
        assert_eq!(held, sent, "holds");
        assert!(bits & fault::STALE != 0);
        assert_eq!(s.counts().stale_ticks, 1);
        assert_eq!(s.counts().hold_ticks, 1);
        // A fresh state again: moves on (slew-limited) from the held command.
        assert!(s.check_state(2.0, Some(state(2.0))).is_ok());
        let (out, _) = s.filter(&target, 0).unwrap();
        assert!(out[k] > held[k]);
        // Before any state: NO_STATE.
        assert_eq!(s.check_state(0.0, None), Err(fault::NO_STATE));
    }

    /// A joint state older than `link_lost_periods` is a lost link: stale and LINK_LOST, one
    /// loss counted however long it lasts, cleared by the next fresh state; a second silence
    /// is a second loss.
    #[test]
    fn a_silent_hand_is_a_lost_link_until_a_state_arrives() {
        let h = hand();
        let mut s = started(&h);
        let stamp = 1.0;
        assert_eq!(s.check_state(stamp + 19.9 * PERIOD, Some(state(stamp))), Err(fault::STALE));
        assert!(!s.link_lost(), "20 periods not yet reached");
        for i in 0..50 {
            let now = stamp + (20.1 + i as f64) * PERIOD;
            assert_eq!(s.check_state(now, Some(state(stamp))), Err(fault::STALE | fault::LINK_LOST));
        }
        assert!(s.link_lost());
        assert_eq!(s.counts().link_losses, 1, "one loss, however long");
        let (_, bits) = s.filter(&[0.0; 20], fault::STALE | fault::LINK_LOST).unwrap();
        assert!(bits & fault::LINK_LOST != 0, "the commands are held");
        assert!(s.check_state(3.0, Some(state(3.0))).is_ok());
        assert!(!s.link_lost(), "a fresh state restores the link");
        assert_eq!(
            s.check_state(3.0 + 21.0 * PERIOD, Some(state(3.0))),
            Err(fault::STALE | fault::LINK_LOST)
        );
        assert_eq!(s.counts().link_losses, 2);
    }

    #[test]
    fn bad_messages_are_dropped_counted_and_held() {
        let h = hand();
        let mut s = started(&h);
        let (sent, _) = s.filter(&[0.01; 20], 0).unwrap();
        // The port dropped one NaN message and two with a missing joint since the last tick.
        let bits = s.note_input_faults([1, 2, 0, 0]);
        assert_eq!(bits, fault::INPUT);
        let (held, out_bits) = s.filter(&[0.5; 20], bits).unwrap();
        assert_eq!(held, sent);
        assert!(out_bits & fault::INPUT != 0);
        assert_eq!(s.note_input_faults([1, 2, 0, 0]), 0, "nothing new");
        // Running totals: only what is new since the last call is counted.
        assert_eq!(s.note_input_faults([3, 2, 0, 0]), fault::INPUT);
        assert_eq!((s.counts().non_finite, s.counts().missing_joint), (3, 2));
        assert_eq!(s.note_input_faults([3, 2, 1, 0]), fault::INPUT, "an unknown joint");
        assert_eq!(s.note_input_faults([3, 2, 1, 1]), fault::INPUT, "a malformed message");
        assert_eq!((s.counts().unknown_joint, s.counts().malformed), (1, 1));
        // A state with NaN that reached the supervisor anyway is rejected too.
        let mut bad = state(1.0);
        bad.position[3] = f64::NAN;
        assert_eq!(s.check_state(1.0, Some(bad)), Err(fault::INPUT));
        bad.position[3] = 0.0;
        bad.velocity[7] = f64::INFINITY;
        assert_eq!(s.check_state(1.0, Some(bad)), Err(fault::INPUT));
        let c = s.counts();
        assert_eq!((c.non_finite, c.missing_joint, c.unknown_joint, c.malformed), (5, 2, 1, 1));
        assert_eq!(c.input_faults(), 9);
    }

    #[test]
    fn the_energy_bound_stops_the_grasp_and_holds() {
        let h = hand();
        let mut s = started(&h);
        assert_eq!(s.check_energy(0.05), 0);
        let (sent, _) = s.filter(&[0.01; 20], 0).unwrap();
        assert_eq!(s.check_energy(0.2), fault::ENERGY);
        assert!(s.stopped());
        for _ in 0..10 {
            let (out, bits) = s.filter(&[0.5; 20], 0).unwrap();
            assert_eq!(out, sent, "held for good");
            assert!(bits & fault::ENERGY != 0);
        }
        assert_eq!(s.check_energy(0.0), fault::ENERGY, "latched");
        assert_eq!(s.counts().energy_stops, 1);
        // NaN energy also stops.
        let mut s = started(&h);
        assert_eq!(s.check_energy(f64::NAN), fault::ENERGY);
    }

    #[test]
    fn a_non_finite_controller_output_stops_and_holds() {
        let h = hand();
        let mut s = started(&h);
        let (sent, _) = s.filter(&[0.01; 20], 0).unwrap();
        let mut target = [0.02; 20];
        target[4] = f64::NAN;
        let (out, bits) = s.filter(&target, 0).unwrap();
        assert_eq!(out, sent);
        assert!(bits & fault::CONTROLLER != 0);
        assert_eq!(s.counts().controller_faults, 1);
        assert!(s.filter(&[0.02; 20], 0).unwrap().0 == sent, "latched");
    }

    #[test]
    fn disabled_actuators_are_held() {
        let h = hand();
        let mut s = Supervisor::new(
            &h,
            &[("rh_RFJ0".into(), 0.0)],
            SafetyConfig {
                slew_rad_s: 1e6,
                ..params()
            },
            PERIOD,
        )
        .unwrap();
        s.begin([0.0; 20]);
        let rf0 = h.actuator_index("RFJ0").unwrap();
        let (out, _) = s.filter(&[1.0; 20], 0).unwrap();
        assert_eq!(out[rf0], 0.0);
        assert_eq!(out[h.actuator_index("MFJ0").unwrap()], 1.0);
        assert!(Supervisor::new(&h, &[("rh_XXJ0".into(), 0.0)], params(), PERIOD).is_err());
    }

    #[test]
    fn nothing_is_sent_before_begin() {
        let h = hand();
        let mut s = Supervisor::new(&h, &[], params(), PERIOD).unwrap();
        assert!(s.filter(&[0.0; 20], 0).is_none());
        assert!(s.hold_for_shutdown().is_none());
        s.begin([0.1; 20]);
        assert_eq!(s.hold_for_shutdown().unwrap(), ([0.1; 20], fault::SHUTDOWN));
    }

    #[test]
    fn start_up_is_smooth_and_never_faster_than_the_slew_limit() {
        let h = hand();
        let mut measured = [0.0; 24];
        measured[h.joint_index("FFJ3").unwrap()] = 1.2;
        measured[h.joint_index("THJ4").unwrap()] = 0.1;
        let mut pre = [0.0; 24];
        pre[h.joint_index("THJ4").unwrap()] = 1.2;
        let plan = StartUp::plan(&h, &measured, &pre, &params());
        // 1.875 · 1.2 rad / (0.8 · 2 rad/s) = 1.41 s > the 0.5 s minimum.
        assert!((plan.duration_s - 1.875 * 1.2 / 1.6).abs() < 1e-12);
        assert_eq!(plan.posture(0.0), measured);
        assert_eq!(plan.posture(plan.duration_s), pre);
        assert!(plan.done(plan.duration_s) && !plan.done(0.0));
        let mut previous = plan.posture(0.0);
        let mut t = 0.0;
        while t < plan.duration_s + 0.1 {
            t += PERIOD;
            let q = plan.posture(t);
            for i in 0..24 {
                assert!((q[i] - previous[i]).abs() <= 0.8 * 2.0 * PERIOD + 1e-12);
            }
            previous = q;
        }
    }

    /// The effort supervisor with 0.1 N·m·s/rad of damping on every actuator, begun.
    fn effort_started(hand: &ShadowHand, params: SafetyConfig, disabled: &[(String, f64)]) -> Supervisor {
        let mut s = Supervisor::new(hand, disabled, params, PERIOD)
            .unwrap()
            .for_effort(hand, [0.1; N_ACTUATORS])
            .unwrap();
        s.begin([0.3; N_ACTUATORS]);
        s
    }

    fn moving(stamp_s: f64, hand: &ShadowHand) -> MeasuredState {
        let mut m = state(stamp_s);
        m.velocity[hand.joint_index("FFJ3").unwrap()] = 2.0;
        // A J0 tendon's velocity is J1's plus J2's.
        m.velocity[hand.joint_index("MFJ1").unwrap()] = 0.5;
        m.velocity[hand.joint_index("MFJ2").unwrap()] = 1.0;
        m
    }

    /// Torques are clamped to ±Shadow's limit (or the config's), each change to the torque
    /// rate × period; the first ramps from 0 N·m, whatever the measured posture.
    #[test]
    fn effort_commands_are_clamped_to_their_limits_and_rate_limited() {
        let h = hand();
        let ff3 = h.actuator_index("FFJ3").unwrap();
        let th5 = h.actuator_index("THJ5").unwrap();
        let mut limits = std::collections::BTreeMap::new();
        limits.insert("THJ5".to_string(), 0.25);
        let mut s = effort_started(
            &h,
            SafetyConfig {
                effort_rate_nm_s: 10.0,
                effort_limit_nm: limits,
                ..params()
            },
            &[],
        );
        assert_eq!(s.effort_limits()[ff3], h.actuators()[ff3].effort_limit);
        assert_eq!(s.effort_limits()[th5], 0.25);
        let mut target = [0.0; 20];
        target[ff3] = 5.0; // far beyond FFJ3's 1.17 N·m
        target[th5] = -5.0;
        let step = 10.0 * PERIOD;
        let mut previous = [0.0; 20];
        for tick in 1..=40 {
            let (out, bits) = s.filter(&target, 0).unwrap();
            assert!(bits & fault::CLAMPED != 0);
            for k in [ff3, th5] {
                assert!((out[k] - previous[k]).abs() <= step + 1e-12, "tick {tick}: a jump");
            }
            if tick == 1 {
                assert!((out[ff3] - step).abs() < 1e-12, "ramps from 0 N·m: {}", out[ff3]);
                assert!(bits & fault::SLEW != 0);
            }
            previous = out;
        }
        assert_eq!(previous[ff3], h.actuators()[ff3].effort_limit);
        assert_eq!(previous[th5], -0.25);
        // Within the limits and the rate a torque passes bit for bit.
        let mut target = previous;
        target[ff3] -= 0.5 * step;
        let (out, bits) = s.filter(&target, 0).unwrap();
        assert_eq!(out[ff3].to_bits(), target[ff3].to_bits());
        assert_eq!(bits & fault::SLEW, 0);
    }

    /// A stale, missing or non-finite joint state sends 0 N·m, never the last torque; with a
    /// fresh state a latched stop sends damping only (−c·q̇ per actuator, a J0 on J1 + J2);
    /// the shutdown sends 0 N·m. The next torques ramp from the safe one.
    #[test]
    fn effort_holds_send_the_safe_torque_never_the_last_one() {
        let h = hand();
        let ff3 = h.actuator_index("FFJ3").unwrap();
        let mf0 = h.actuator_index("MFJ0").unwrap();
        let mut s = effort_started(
            &h,
            SafetyConfig {
                effort_rate_nm_s: 1e4,
                ..params()
            },
            &[],
        );
        let target = [0.2; 20];
        s.check_state(0.0, Some(moving(0.0, &h))).unwrap();
        let (out, _) = s.filter(&target, 0).unwrap();
        assert_eq!(out, target);
        // Stale: 6 periods old.
        let bits = s.check_state(6.0 * PERIOD, Some(moving(0.0, &h))).unwrap_err();
        let (out, bits) = s.filter(&target, bits).unwrap();
        assert!(bits & fault::STALE != 0);
        assert_eq!(out, [0.0; 20], "stale: limp, not the last torque");
        // None yet, and non-finite, alike.
        let bits = s.check_state(0.0, None).unwrap_err();
        assert_eq!(s.filter(&target, bits).unwrap().0, [0.0; 20]);
        let mut bad = moving(0.0, &h);
        bad.velocity[3] = f64::NAN;
        let bits = s.check_state(0.0, Some(bad)).unwrap_err();
        assert_eq!(s.filter(&target, bits).unwrap().0, [0.0; 20]);
        // Fresh again but the grasp is stopped: damping only.
        s.check_state(0.0, Some(moving(0.0, &h))).unwrap();
        s.check_energy(1.0);
        let (out, bits) = s.filter(&target, 0).unwrap();
        assert!(bits & fault::ENERGY != 0);
        assert!((out[ff3] - -0.1 * 2.0).abs() < 1e-12, "{}", out[ff3]);
        assert!((out[mf0] - -0.1 * 1.5).abs() < 1e-12, "{}", out[mf0]);
        assert!(out.iter().enumerate().all(|(k, v)| k == ff3 || k == mf0 || *v == 0.0));
        assert_eq!(s.last_command(), Some(&out), "the reference the next torques ramp from");
        // Shutdown: limp.
        let (out, bits) = s.hold_for_shutdown().unwrap();
        assert_eq!(out, [0.0; 20]);
        assert!(bits & fault::SHUTDOWN != 0);
        assert_eq!(s.counts().hold_ticks, 4);
    }

    /// A commanded hold in effort mode is not a fault: the loop freezes the virtual hand and
    /// its coupling's torque passes the filter; disabled actuators get 0 N·m.
    #[test]
    fn an_effort_commanded_hold_passes_the_torques_and_disabled_actuators_get_none() {
        let h = hand();
        let rf0 = h.actuator_index("RFJ0").unwrap();
        let mut s = effort_started(
            &h,
            SafetyConfig {
                effort_rate_nm_s: 1e4,
                ..params()
            },
            &[("rh_RFJ0".into(), 0.0)],
        );
        s.check_state(0.0, Some(moving(0.0, &h))).unwrap();
        let target = [0.2; 20];
        let (out, bits) = s.filter(&target, fault::COMMANDED_HOLD).unwrap();
        assert!(bits & fault::COMMANDED_HOLD != 0);
        assert_eq!(out[rf0], 0.0);
        assert!(out.iter().enumerate().all(|(k, v)| k == rf0 || *v == 0.2));
        assert_eq!(s.counts().hold_ticks, 1);
    }

    /// Bad `effort_limit_nm` entries are refused naming the key.
    #[test]
    fn bad_effort_limits_name_the_key() {
        let h = hand();
        for (name, value, expected) in [
            ("XXJ9", 1.0, "safety.effort_limit_nm.XXJ9: unknown actuator"),
            ("FFJ3", 0.0, "safety.effort_limit_nm.FFJ3 must be finite and > 0"),
            ("rh_FFJ3", f64::NAN, "safety.effort_limit_nm.rh_FFJ3 must be finite"),
        ] {
            let mut limits = std::collections::BTreeMap::new();
            limits.insert(name.to_string(), value);
            let p = SafetyConfig {
                effort_limit_nm: limits,
                ..params()
            };
            let e = Supervisor::new(&h, &[], p, PERIOD)
                .unwrap()
                .for_effort(&h, [0.0; 20])
                .err()
                .unwrap();
            assert!(e.to_string().contains(expected), "{e}");
        }
    }
}
