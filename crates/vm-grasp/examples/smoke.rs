use vm_grasp::controller::{ControllerConfig, ControllerParams};
use vm_grasp::*;
fn main() {
    let hand = ShadowHand::project_default().unwrap();
    let kinds = [
        (Strategy::HandCentric, Grasp::MediumWrap, None, 45.0),
        (Strategy::HandCentric, Grasp::PowerSphere, None, 35.0),
        (Strategy::HandCentric, Grasp::LateralPinch, None, 25.0),
        (
            Strategy::ObjectCentric,
            Grasp::MediumWrap,
            Some(ObjectSpec::Cylinder {
                radius: 0.03,
                half_length: 0.1,
            }),
            15.0,
        ),
        (
            Strategy::ObjectCentric,
            Grasp::PowerSphere,
            Some(ObjectSpec::Sphere { radius: 0.04 }),
            15.0,
        ),
        (
            Strategy::ObjectCentric,
            Grasp::LateralPinch,
            Some(ObjectSpec::Box {
                half_extents: [0.015, 0.065, 0.05],
            }),
            15.0,
        ),
        (Strategy::Feedback, Grasp::MediumWrap, None, 12.0),
    ];
    for (strategy, grasp, object, duration) in kinds {
        let kind = ControllerKind { strategy, grasp };
        let config = ControllerConfig {
            params: ControllerParams::defaults(kind).unwrap(),
            hand: Default::default(),
            object,
            object_pose: None,
            disabled: vec![],
            settings: vm_core::Settings {
                integrator: vm_core::Integrator::ExplicitEuler,
                ..Default::default()
            },
        };
        let t0 = std::time::Instant::now();
        let mut c = Controller::new(&hand, &config).unwrap();
        let build = t0.elapsed().as_secs_f64();
        let tick = 0.008;
        let n = (duration / tick) as usize;
        let t1 = std::time::Instant::now();
        let mut min_d = f64::INFINITY;
        let mut q = *c.pre_shape();
        for k in 0..n {
            if let Err(e) = c.step(k as f64 * tick, &q, &[0.0; 24]) {
                println!("{kind}: error at {}: {e}", k as f64 * tick);
                break;
            }
            q = c.virtual_posture();
            if let Some(d) = c.min_barrier_distance() {
                min_d = min_d.min(d);
            }
        }
        let run = t1.elapsed().as_secs_f64();
        let speeds = c.virtual_speeds().iter().fold(0.0f64, |a, b| a.max(b.abs()));
        println!(
            "{kind}: nv={} build {build:.3}s run {run:.3}s, max speed {speeds:.4}, min barrier {min_d:.4}, E {:.5}",
            c.model().n_virtual_dof(),
            c.energy().total()
        );
        let q = c.virtual_posture();
        println!("   q = {:?}", q.iter().map(|v| (v * 100.0).round() / 100.0).collect::<Vec<_>>());
        let cl = c.clearances();
        if !cl.is_empty() {
            println!(
                "   clearances {:?}",
                cl.iter().map(|(n, d)| format!("{n}:{:.4}", d)).collect::<Vec<_>>()
            );
        }
    }
}
