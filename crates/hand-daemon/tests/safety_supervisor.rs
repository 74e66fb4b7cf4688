//! The safety supervisor at its boundaries, which the unit tests in `src/safety.rs` leave
//! open (each would let a mutant such as `>` → `>=`, a dropped `|| !stamp.is_finite()` or a
//! dropped `max(startup_s)` survive; `scripts/mutants.sh safety` runs cargo-mutants against
//! these and the unit tests): exactly at the stale age and at the link-lost age, exactly at
//! the energy bound, a non-finite stamp, a stop latched before shutdown, a step exactly at the
//! slew limit, a profile switch's held actuators, the start-up's shortest duration and its
//! zero-length case.

use hand_daemon::config::SafetyConfig;
use hand_daemon::io::{fault, MeasuredState};
use hand_daemon::safety::{StartUp, Supervisor};
use vm_grasp::{DisabledActuators, ShadowHand, N_ACTUATORS, N_JOINTS};

/// Control period (s).
const PERIOD: f64 = 0.008;

fn params() -> SafetyConfig {
    SafetyConfig {
        slew_rad_s: 2.0,
        stale_periods: 5,
        link_lost_periods: 125,
        energy_bound_j: 0.1,
        startup_s: 0.5,
        ..SafetyConfig::default()
    }
}

fn state(stamp_s: f64) -> MeasuredState {
    MeasuredState {
        stamp_s,
        position: [0.0; N_JOINTS],
        velocity: [0.0; N_JOINTS],
    }
}

fn started(hand: &ShadowHand) -> Supervisor {
    let mut s = Supervisor::new(hand, &[], params(), PERIOD).unwrap();
    s.begin([0.0; N_ACTUATORS]);
    s
}

/// Stale means older than `stale_periods` periods: exactly that old (to the clocks' rounding)
/// is fresh, 1 µs more is stale.
#[test]
fn stale_starts_just_past_stale_periods() {
    let hand = ShadowHand::project_default().unwrap();
    let mut s = started(&hand);
    let now = 10.0;
    assert!(s.check_state(now, Some(state(now - 5.0 * PERIOD))).is_ok());
    assert_eq!(s.check_state(now, Some(state(now - 5.0 * PERIOD - 1e-6))).err(), Some(fault::STALE));
    // A state from the future (clock skew between threads) is not stale.
    assert!(s.check_state(now, Some(state(now + 1.0))).is_ok());
    assert_eq!(s.counts().stale_ticks, 1);
}

/// The link is lost past `link_lost_periods` periods: exactly that old (to the clocks'
/// rounding) is only stale, 1 µs more is stale and lost (counted once per loss), and a fresh
/// state restores it.
#[test]
fn the_link_is_lost_just_past_link_lost_periods() {
    let hand = ShadowHand::project_default().unwrap();
    let mut s = started(&hand);
    let now = 10.0;
    assert_eq!(s.check_state(now, Some(state(now - 125.0 * PERIOD))).err(), Some(fault::STALE));
    assert!(!s.link_lost());
    let lost = Some(state(now - 125.0 * PERIOD - 1e-6));
    assert_eq!(s.check_state(now, lost).err(), Some(fault::STALE | fault::LINK_LOST));
    assert_eq!(s.check_state(now, lost).err(), Some(fault::STALE | fault::LINK_LOST));
    assert!(s.link_lost());
    assert_eq!(s.counts().link_losses, 1, "one loss, however many ticks it lasts");
    assert_eq!(s.counts().stale_ticks, 3, "every tick of a lost link is a stale tick too");
    assert!(s.check_state(now, Some(state(now))).is_ok());
    assert!(!s.link_lost());
}

/// A profile switch's held actuators (`set_disabled`) hold from the next filtered command
/// whatever the controller asks, and the old profile's are freed.
#[test]
fn switched_held_actuators_hold_whatever_the_target() {
    let hand = ShadowHand::project_default().unwrap();
    let mut s = Supervisor::new(
        &hand,
        &[("rh_FFJ0".into(), 0.3)],
        SafetyConfig {
            slew_rad_s: 100.0,
            ..params()
        },
        PERIOD,
    )
    .unwrap();
    s.begin([0.0; N_ACTUATORS]);
    let (ff0, rf0) = (hand.actuator_index("FFJ0").unwrap(), hand.actuator_index("RFJ0").unwrap());
    let target = [0.2; N_ACTUATORS];
    assert_eq!(s.filter(&target, 0).unwrap().0[ff0], 0.3);
    s.set_disabled(&DisabledActuators::from_list(&hand, &[("rh_RFJ0".into(), 0.25)]).unwrap());
    let (out, _) = s.filter(&target, 0).unwrap();
    assert_eq!((out[ff0], out[rf0]), (0.2, 0.25));
}

/// A non-finite receive stamp is a bad message, counted as non-finite (never stale or fresh).
#[test]
fn a_non_finite_stamp_is_a_bad_message() {
    let hand = ShadowHand::project_default().unwrap();
    let mut s = started(&hand);
    for stamp in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(s.check_state(1.0, Some(state(stamp))).err(), Some(fault::INPUT), "{stamp}");
    }
    let c = s.counts();
    assert_eq!((c.non_finite, c.stale_ticks), (3, 0));
}

/// The energy bound stops the grasp above it, not at it.
#[test]
fn energy_exactly_at_the_bound_does_not_stop() {
    let hand = ShadowHand::project_default().unwrap();
    let mut s = started(&hand);
    assert_eq!(s.check_energy(0.1), 0);
    assert!(!s.stopped());
    assert_eq!(s.check_energy(0.1 + 1e-12), fault::ENERGY);
    assert!(s.stopped());
    // Latched: a second excess is not a second stop.
    assert_eq!(s.check_energy(1.0), fault::ENERGY);
    assert_eq!(s.counts().energy_stops, 1);
}

/// A controller fault latches once; the shutdown hold carries the latched bits.
#[test]
fn shutdown_after_a_latched_stop_reports_both() {
    let hand = ShadowHand::project_default().unwrap();
    let mut s = started(&hand);
    let (sent, _) = s.filter(&[0.01; N_ACTUATORS], 0).unwrap();
    s.controller_failed();
    s.controller_failed();
    assert_eq!(s.counts().controller_faults, 1);
    assert_eq!(s.latched(), fault::CONTROLLER);
    let (held, bits) = s.filter(&[0.5; N_ACTUATORS], 0).unwrap();
    assert_eq!((held, bits & fault::CONTROLLER), (sent, fault::CONTROLLER));
    assert_eq!(s.counts().hold_ticks, 1);
    assert_eq!(s.hold_for_shutdown(), Some((sent, fault::SHUTDOWN | fault::CONTROLLER)));
}

/// A step of exactly the slew limit passes unflagged; a hair more is limited to it.
#[test]
fn a_step_exactly_at_the_slew_limit_passes() {
    let hand = ShadowHand::project_default().unwrap();
    let mut s = started(&hand);
    let max_step = 2.0 * PERIOD;
    let (out, bits) = s.filter(&[max_step; N_ACTUATORS], 0).unwrap();
    assert_eq!(bits & fault::SLEW, 0);
    assert_eq!(out, [max_step; N_ACTUATORS]);
    let (out, bits) = s.filter(&[max_step + max_step * 1.001; N_ACTUATORS], 0).unwrap();
    assert_ne!(bits & fault::SLEW, 0);
    for v in out {
        assert!((v - 2.0 * max_step).abs() < 1e-15, "{v}");
    }
    assert_eq!(s.counts().slew_limited_ticks, 1);
    // Downwards too.
    let (out, bits) = s.filter(&[-1.0; N_ACTUATORS], 0).unwrap();
    assert_ne!(bits & fault::SLEW, 0);
    for v in out {
        assert!((v - max_step).abs() < 1e-15, "{v}");
    }
}

/// The start-up lasts `startup_s` when the move is short, longer when it is long (peak speed
/// 1.875 × distance / duration ≤ 0.8 × slew limit), follows s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ in
/// between, and a zero-length start-up is at the pre-shape at once.
#[test]
fn start_up_duration_and_path() {
    let hand = ShadowHand::project_default().unwrap();
    let measured = [0.0; N_JOINTS];
    let mut pre = [0.0; N_JOINTS];
    let thj4 = vm_grasp::JOINT_NAMES.iter().position(|n| *n == "rh_THJ4").unwrap();
    pre[thj4] = 0.1; // 0.1 rad: 1.875·0.1/1.6 = 0.117 s < 0.5 s
    let short = StartUp::plan(&hand, &measured, &pre, &params());
    assert_eq!(short.duration_s, 0.5);
    pre[thj4] = 1.2; // 1.875·1.2/1.6 = 1.406 s > 0.5 s
    let long = StartUp::plan(&hand, &measured, &pre, &params());
    assert!((long.duration_s - 1.875 * 1.2 / 1.6).abs() < 1e-12, "{}", long.duration_s);
    for tau in [0.25f64, 0.5, 0.75] {
        let s = 10.0 * tau * tau * tau - 15.0 * tau.powi(4) + 6.0 * tau.powi(5);
        let q = long.posture(tau * long.duration_s);
        assert!((q[thj4] - 1.2 * s).abs() < 1e-12, "τ = {tau}: {} vs {}", q[thj4], 1.2 * s);
    }
    assert_eq!(long.posture(2.0 * long.duration_s), pre, "the pre-shape after the end");
    assert!(!long.done(long.duration_s - 1e-9) && long.done(long.duration_s));
    let none = StartUp::plan(
        &hand,
        &pre,
        &pre,
        &SafetyConfig {
            startup_s: 0.0,
            ..params()
        },
    );
    assert_eq!(none.duration_s, 0.0);
    assert_eq!(none.posture(0.0), pre);
    assert!(none.done(0.0));
}

/// A measured posture outside the joint limits starts from the limit.
#[test]
fn start_up_starts_from_the_clamped_measured_posture() {
    let hand = ShadowHand::project_default().unwrap();
    let mut measured = [0.0; N_JOINTS];
    measured[0] = 10.0;
    let plan = StartUp::plan(&hand, &measured, &[0.0; N_JOINTS], &params());
    let upper = hand.joints()[0].limits.upper;
    assert_eq!(plan.from[0], upper);
    assert_eq!(plan.posture(0.0)[0], upper);
}
