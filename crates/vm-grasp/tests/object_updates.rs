//! Run-time object updates (the thesis' perspective of a virtual object updated from a camera):
//! a controller built for one object and then told another behaves exactly like one built for
//! the other from the start.

use vm_core::{Integrator, Pose, Settings};
use vm_grasp::controller::{ControllerConfig, ControllerParams};
use vm_grasp::{Controller, ControllerKind, Grasp, ObjectSpec, ShadowHand, Strategy};

fn config(grasp: Grasp, object: ObjectSpec, pose: Option<Pose>) -> ControllerConfig {
    ControllerConfig {
        params: ControllerParams::defaults(ControllerKind {
            strategy: Strategy::ObjectCentric,
            grasp,
        })
        .unwrap(),
        hand: Default::default(),
        object: Some(object),
        object_pose: pose,
        disabled: vec![],
        settings: Settings {
            integrator: Integrator::ExplicitEuler,
            ..Default::default()
        },
        actuation: Default::default(),
    }
}

fn run(c: &mut Controller, ticks: usize) -> Vec<[f64; 24]> {
    (0..ticks)
        .map(|k| {
            let q = c.virtual_posture();
            c.step(k as f64 * 0.008, &q, &[0.0; 24]).unwrap();
            c.virtual_posture()
        })
        .collect()
}

#[test]
fn a_new_object_is_the_same_as_building_for_it() {
    let hand = ShadowHand::project_default().unwrap();
    for (grasp, first, second) in [
        (
            Grasp::MediumWrap,
            ObjectSpec::Cylinder {
                radius: 0.02,
                half_length: 0.1,
            },
            ObjectSpec::Cylinder {
                radius: 0.035,
                half_length: 0.12,
            },
        ),
        (
            Grasp::LateralPinch,
            ObjectSpec::Box {
                half_extents: [0.01, 0.065, 0.05],
            },
            ObjectSpec::Box {
                half_extents: [0.018, 0.05, 0.06],
            },
        ),
    ] {
        let mut direct = Controller::new(&hand, &config(grasp, second, None)).unwrap();
        let pose = direct.object().unwrap().1;
        let mut updated = Controller::new(&hand, &config(grasp, first, None)).unwrap();
        assert_eq!(
            updated.object_placement(&second).unwrap(),
            pose,
            "{grasp:?}: the same placement policy"
        );
        updated.set_object(second, pose).unwrap();
        assert_eq!(updated.object().unwrap(), (second, pose));
        let (a, b) = (run(&mut direct, 250), run(&mut updated, 250));
        assert_eq!(a, b, "{grasp:?}: trajectories differ");
    }
}

#[test]
fn moving_the_object_moves_the_grasp() {
    let hand = ShadowHand::project_default().unwrap();
    // A 3 cm ball: below the profile's thumb_fade_radius, so the thumb closes on it too (on
    // larger balls the thesis' constant thumb damper holds the thumb back for minutes, and the
    // profile places them 2 cm further out, `large_placement_height`: the thumb ends off them
    // in free motion whether the ball moves or not).
    let sphere = ObjectSpec::Sphere { radius: 0.03 };
    let mut c = Controller::new(&hand, &config(Grasp::PowerSphere, sphere, None)).unwrap();
    let mut pose = c.object().unwrap().1;
    run(&mut c, 500);
    let before = c.clearances();
    // Move the sphere 1 cm away from the palm (the default gap is 1 cm: toward it the ball
    // would touch the palm): the contact points follow, the fingers re-close on it.
    pose.translation.y -= 0.01;
    c.set_object(sphere, pose).unwrap();
    run(&mut c, 1000);
    let after = c.clearances();
    let worst = |v: &[(String, f64)]| v.iter().map(|(_, d)| d.abs()).fold(0.0, f64::max);
    assert!(
        worst(&after) < 0.02,
        "points follow the moved sphere: {after:?} (before {before:?})"
    );
    assert!(c.min_barrier_distance().unwrap() > -0.003);
}

#[test]
fn a_wrong_object_changes_nothing() {
    let hand = ShadowHand::project_default().unwrap();
    let cylinder = ObjectSpec::Cylinder {
        radius: 0.03,
        half_length: 0.1,
    };
    let mut c = Controller::new(&hand, &config(Grasp::MediumWrap, cylinder, None)).unwrap();
    let (spec, pose) = c.object().unwrap();
    let err = c.set_object(ObjectSpec::Sphere { radius: 0.03 }, pose).unwrap_err().to_string();
    assert!(err.contains("cylinder") && err.contains("sphere"), "{err}");
    let err = c
        .set_object(
            ObjectSpec::Cylinder {
                radius: -0.01,
                half_length: 0.1,
            },
            pose,
        )
        .unwrap_err()
        .to_string();
    assert!(err.contains("radius"), "{err}");
    assert_eq!(c.object().unwrap(), (spec, pose));
    let mut hand_centric = Controller::new(
        &hand,
        &ControllerConfig {
            params: ControllerParams::defaults(ControllerKind {
                strategy: Strategy::HandCentric,
                grasp: Grasp::MediumWrap,
            })
            .unwrap(),
            object: None,
            ..config(Grasp::MediumWrap, cylinder, None)
        },
    )
    .unwrap();
    assert!(hand_centric.set_object(cylinder, pose).is_err());
}

mod counting {
    use std::alloc::{GlobalAlloc, Layout, System};
    use std::cell::Cell;

    pub struct Counting;
    thread_local! {
        pub static ON: Cell<bool> = const { Cell::new(false) };
        pub static COUNT: Cell<usize> = const { Cell::new(0) };
    }
    unsafe impl GlobalAlloc for Counting {
        unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
            if ON.with(|c| c.get()) {
                COUNT.with(|c| c.set(c.get() + 1));
            }
            unsafe { System.alloc(layout) }
        }
        unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
            unsafe { System.dealloc(ptr, layout) }
        }
    }
}

#[global_allocator]
static ALLOCATOR: counting::Counting = counting::Counting;

#[test]
fn set_object_does_not_allocate() {
    let hand = ShadowHand::project_default().unwrap();
    let box_spec = ObjectSpec::Box {
        half_extents: [0.01, 0.065, 0.05],
    };
    let mut c = Controller::new(&hand, &config(Grasp::LateralPinch, box_spec, None)).unwrap();
    let pose = c.object().unwrap().1;
    counting::COUNT.with(|n| n.set(0));
    counting::ON.with(|on| on.set(true));
    for k in 0..100 {
        let t = 0.01 + 0.0001 * k as f64;
        c.set_object(
            ObjectSpec::Box {
                half_extents: [t, 0.06, 0.05],
            },
            pose,
        )
        .unwrap();
    }
    counting::ON.with(|on| on.set(false));
    assert_eq!(counting::COUNT.with(|n| n.get()), 0);
}
