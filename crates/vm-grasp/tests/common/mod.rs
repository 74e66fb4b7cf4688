//! Shared helpers of the free-motion controller tests: building a controller with the thesis'
//! integration settings and driving it tick by tick.
//!
//! Free motion: only the virtual hand exists. Unless a test says otherwise, the "measured" hand
//! each tick is the virtual posture (and speeds) at the start of the tick, i.e. an ideal
//! position-controlled hand that tracks the previous command exactly. The six non-feedback
//! controllers have no robot coupling, so for them the measured hand has no effect at all.

#![allow(dead_code)]

use std::sync::OnceLock;

use vm_grasp::controller::{ControllerConfig, ControllerParams};
use vm_grasp::vm_core::{Integrator, Settings};
use vm_grasp::{Controller, ObjectSpec, ShadowHand, JOINT_NAMES, N_JOINTS};

/// One control tick (s): the thesis' ~125 Hz joint-state rate; 10 sub-steps of 0.8 ms each.
pub const TICK: f64 = 0.008;

/// The project's Shadow hand, loaded once.
pub fn hand() -> &'static ShadowHand {
    static HAND: OnceLock<ShadowHand> = OnceLock::new();
    HAND.get_or_init(|| ShadowHand::project_default().expect("project URDF loads"))
}

/// The thesis' integration: explicit Euler, 10 × 0.8 ms sub-steps per 8 ms tick.
pub fn explicit_euler() -> Settings {
    Settings {
        integrator: Integrator::ExplicitEuler,
        ..Default::default()
    }
}

/// Semi-implicit Euler with the same sub-steps.
pub fn semi_implicit_euler() -> Settings {
    Settings {
        integrator: Integrator::SemiImplicitEuler,
        ..Default::default()
    }
}

/// A configuration with default hand parameters, no pose override and nothing disabled.
pub fn config(params: ControllerParams, object: Option<ObjectSpec>, settings: Settings) -> ControllerConfig {
    ControllerConfig {
        params,
        hand: Default::default(),
        object,
        object_pose: None,
        disabled: vec![],
        settings,
        actuation: Default::default(),
    }
}

/// Builds a controller on the project hand.
pub fn build(config: &ControllerConfig) -> Controller {
    Controller::new(hand(), config).unwrap_or_else(|e| panic!("{:?} builds: {e}", config.params.kind()))
}

/// Index of a joint in [`JOINT_NAMES`] order (`"FFJ3"` or `"rh_FFJ3"`).
pub fn j(name: &str) -> usize {
    hand().joint_index(name).unwrap_or_else(|| panic!("unknown joint {name}"))
}

/// Number of ticks in `seconds`.
pub fn ticks(seconds: f64) -> usize {
    (seconds / TICK).round() as usize
}

/// Time at the start of tick `k`.
pub fn tick_time(k: usize) -> f64 {
    k as f64 * TICK
}

/// One tick with the measured hand = the current virtual posture and speeds.
pub fn step_tracking(c: &mut Controller, k: usize) {
    let q = c.virtual_posture();
    let qd = c.virtual_speeds();
    c.step(tick_time(k), &q, &qd)
        .unwrap_or_else(|e| panic!("{} fails at t = {:.3} s: {e}", c.kind(), tick_time(k)));
}

/// Runs ticks `from..to` with the tracking measured hand; after each tick `observe(t_end, c)`
/// is called with the time at the end of the tick.
pub fn run_tracking(c: &mut Controller, from: usize, to: usize, mut observe: impl FnMut(f64, &mut Controller)) {
    for k in from..to {
        step_tracking(c, k);
        observe(tick_time(k + 1), c);
    }
}

/// Largest absolute virtual-hand joint speed (rad/s).
pub fn max_speed(c: &Controller) -> f64 {
    c.virtual_speeds().iter().fold(0.0f64, |a, v| a.max(v.abs()))
}

/// Euclidean distance.
pub fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

/// A virtual-hand frame's world position as a plain array.
pub fn frame(c: &mut Controller, name: &str) -> [f64; 3] {
    let p = c.frame_position(name).unwrap_or_else(|e| panic!("frame {name}: {e}"));
    [p.x, p.y, p.z]
}

/// A coordinate's value.
pub fn coordinate(c: &mut Controller, name: &str) -> Vec<f64> {
    c.coordinate(name).unwrap_or_else(|e| panic!("coordinate {name}: {e}"))
}

/// Sum of the flexion J1 + J2 + J3 of FF, MF, RF and LF (rad).
pub fn finger_flexion(q: &[f64; N_JOINTS]) -> f64 {
    ["FF", "MF", "RF", "LF"]
        .iter()
        .flat_map(|f| (1..=3).map(move |n| q[j(&format!("{f}J{n}"))]))
        .sum()
}

/// A posture as `name=value` pairs, for failure messages.
pub fn show(q: &[f64; N_JOINTS]) -> String {
    JOINT_NAMES
        .iter()
        .zip(q)
        .map(|(n, v)| format!("{}={v:.3}", n.trim_start_matches("rh_")))
        .collect::<Vec<_>>()
        .join(" ")
}
