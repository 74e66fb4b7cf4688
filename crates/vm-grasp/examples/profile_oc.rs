//! Runs the object-centric medium wrap for 15 s of controller time (for profiling).
use vm_grasp::controller::{ControllerConfig, ControllerParams};
use vm_grasp::*;
fn main() {
    let hand = ShadowHand::project_default().unwrap();
    let kind = ControllerKind {
        strategy: Strategy::ObjectCentric,
        grasp: Grasp::MediumWrap,
    };
    let config = ControllerConfig {
        params: ControllerParams::defaults(kind).unwrap(),
        hand: Default::default(),
        object: Some(ObjectSpec::Cylinder {
            radius: 0.03,
            half_length: 0.1,
        }),
        object_pose: None,
        disabled: vec![],
        settings: vm_core::Settings {
            integrator: vm_core::Integrator::ExplicitEuler,
            ..Default::default()
        },
        actuation: Default::default(),
    };
    let mut c = Controller::new(&hand, &config).unwrap();
    let seconds: f64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(15.0);
    let t = std::time::Instant::now();
    let q = *c.pre_shape();
    for k in 0..(seconds / 0.008) as usize {
        c.step(k as f64 * 0.008, &q, &[0.0; 24]).unwrap();
    }
    println!("{:.3} s", t.elapsed().as_secs_f64());
}
