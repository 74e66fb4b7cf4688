//! The object-centric controllers' grip ([`vm_grasp::grip`], `[parameters.grip]`), in free
//! motion: off it changes nothing, before its start it changes nothing, on it closes the virtual
//! hand into the told object by about the squeeze depth and keeps the told object.

mod common;

use common::*;
use vm_grasp::controller::ControllerParams;
use vm_grasp::grip::Grip;
use vm_grasp::vm_core::{Pose, Vec3};
use vm_grasp::{Commands, Controller, ObjectSpec};

const BALL: ObjectSpec = ObjectSpec::Sphere { radius: 0.035 };

fn sphere_params(grip: Grip) -> ControllerParams {
    ControllerParams::OcPowerSphere(vm_grasp::controllers::oc_power_sphere::Params {
        grip,
        ..Default::default()
    })
}

fn commands(c: &Controller) -> Commands {
    let mut out: Commands = [0.0; vm_grasp::N_ACTUATORS];
    c.commands(&mut out);
    out
}

/// Commands of every tick from 0 to `seconds`.
fn run(params: ControllerParams, object: ObjectSpec, seconds: f64) -> (Controller, Vec<Commands>) {
    let mut c = build(&config(params, Some(object), explicit_euler()));
    let mut out = Vec::new();
    run_tracking(&mut c, 0, ticks(seconds), |_, c| out.push(commands(c)));
    (c, out)
}

/// Mean distance of the five distal phalanges' origins to the ball's centre (m).
fn mean_distal_radius(c: &mut Controller) -> f64 {
    let centre = c.object().expect("object").1.translation;
    let names = ["rh_ffdistal", "rh_mfdistal", "rh_rfdistal", "rh_lfdistal", "rh_thdistal"];
    names
        .iter()
        .map(|n| (c.frame_position(n).expect("frame") - centre).norm())
        .sum::<f64>()
        / names.len() as f64
}

#[test]
fn grip_off_is_bit_for_bit_the_thesis_controller() {
    let off = Grip {
        squeeze_depth: 0.0,
        start_s: 0.0,
        ramp_s: 0.0,
    };
    let (_, thesis) = run(
        sphere_params(Grip {
            squeeze_depth: 0.0,
            ..Grip::default()
        }),
        BALL,
        2.0,
    );
    let (c, with_off) = run(sphere_params(off), BALL, 2.0);
    assert_eq!(thesis, with_off);
    assert_eq!(c.squeeze_depth(), 0.0);
}

#[test]
fn grip_changes_nothing_before_it_starts_and_squeezes_after() {
    let grip = Grip {
        squeeze_depth: 0.004,
        start_s: 1.0,
        ramp_s: 0.5,
    };
    let (_, thesis) = run(
        sphere_params(Grip {
            squeeze_depth: 0.0,
            ..grip
        }),
        BALL,
        1.6,
    );
    let (c, squeezed) = run(sphere_params(grip), BALL, 1.6);
    let start = ticks(1.0);
    // tick k ends at (k + 1)·8 ms; the squeeze acts from the first tick starting after 1 s
    assert_eq!(thesis[..=start], squeezed[..=start]);
    assert_ne!(thesis.last(), squeezed.last());
    assert_eq!(c.squeeze_depth(), 0.004);
    assert_eq!(c.object().expect("object").0, BALL, "the told object stays");
}

#[test]
fn grip_closes_the_virtual_hand_into_the_told_object_by_the_squeeze() {
    let depth = 0.004;
    let grip = Grip {
        squeeze_depth: depth,
        start_s: 4.0,
        ramp_s: 1.0,
    };
    let (mut thesis, _) = run(
        sphere_params(Grip {
            squeeze_depth: 0.0,
            ..grip
        }),
        BALL,
        9.0,
    );
    let (mut squeezed, _) = run(sphere_params(grip), BALL, 9.0);
    let (r0, r1) = (mean_distal_radius(&mut thesis), mean_distal_radius(&mut squeezed));
    eprintln!("mean distal radius: thesis {r0:.5} m, squeezed {r1:.5} m");
    assert!(
        r0 - r1 > 0.5 * depth,
        "the squeeze moved the distal phalanges in by {:.5} m only",
        r0 - r1
    );
    assert!(
        r0 - r1 < 2.0 * depth,
        "the squeeze moved the distal phalanges in by {:.5} m",
        r0 - r1
    );
    // the barriers sit on the shrunk ball: nothing goes deeper into it than the thesis' 3 mm
    let deepest = squeezed.min_barrier_distance().expect("object-centric");
    assert!(deepest > -0.003, "a repulsed point is {deepest:.5} m inside the shrunk ball");
}

#[test]
fn the_squeeze_follows_an_object_update_and_keeps_half_a_small_object() {
    let grip = Grip {
        squeeze_depth: 0.004,
        start_s: 0.0,
        ramp_s: 0.0,
    };
    let mut c = build(&config(sphere_params(grip), Some(BALL), explicit_euler()));
    run_tracking(&mut c, 0, 2, |_, _| {});
    assert_eq!(c.squeeze_depth(), 0.004);
    let bigger = ObjectSpec::Sphere { radius: 0.04 };
    let pose = Pose::from_translation(Vec3::new(0.0, -0.06, 0.33));
    c.set_object(bigger, pose).expect("set_object");
    assert_eq!(c.object().expect("object").0, bigger);
    assert_eq!(c.squeeze_depth(), 0.004);
    let small = ObjectSpec::Sphere { radius: 0.006 };
    c.set_object(small, pose).expect("set_object");
    assert_eq!(c.squeeze_depth(), 0.003, "half the radius");
    run_tracking(&mut c, 2, 4, |_, _| {});
    assert_eq!(c.squeeze_depth(), 0.003);
    assert_eq!(c.object().expect("object").0, small, "the told object");
}

#[test]
fn every_object_centric_grasp_has_a_grip() {
    for params in [
        ControllerParams::OcMediumWrap(Default::default()),
        ControllerParams::OcPowerSphere(Default::default()),
        ControllerParams::OcLateralPinch(Default::default()),
    ] {
        assert!(params.grip().is_some(), "{:?}", params.kind());
    }
    assert!(ControllerParams::TpMediumWrap(Default::default()).grip().is_none());
}
