//! A virtual mechanism on the Shadow hand: the virtual hand starts open, a spring pulls the
//! thumb tip onto a point on the index middle phalanx (the thesis' lateral pinch, reduced to
//! its core), and the hand's joint-limit deadzones keep it in range. Prints the distance and
//! the energy as the virtual hand closes, at the thesis' 125 Hz × 10 sub-steps.
//!
//! Run: `cargo run --release -p vm-core --example pinch`

use std::time::Instant;
use vm_core::*;

fn main() -> Result<()> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../urdf/shadow_hand_right.urdf");
    let hand = read_urdf_file(path, &PackageDirs::default())?.mechanism;
    let mut vm = hand.clone();
    let limits: Vec<(String, JointLimits)> = vm.joint_limits().map(|(n, l)| (n.to_owned(), l)).collect();
    for (joint, l) in &limits {
        let coord = format!("{joint}_coord");
        vm.add_coordinate(coord.clone(), Coordinate::joint_subspace(joint.clone()));
        vm.add_component(format!("{joint}_damper"), Component::linear_damper(coord.clone(), 1e-4));
        vm.add_deadzone_springs(0.01, (l.lower, l.upper), &coord);
    }
    vm.add_gravity_compensation();
    let mut system = System::new("pinch", hand, vm);
    let v = virtual_mechanism;
    system.add_coordinate("th position", Coordinate::frame_origin(v("rh_thtip")));
    system.add_coordinate(
        "th target position",
        Coordinate::frame_point(v("rh_ffmiddle"), Vec3::new(0.012, 0.0, 0.0)),
    );
    system.add_coordinate("th target dist", Coordinate::difference("th position", "th target position"));
    system.add_coordinate("th target norm", Coordinate::norm("th target dist"));
    system.add_component("th position spring", Component::linear_spring("th target norm", 0.5));
    system.add_component("th position damper", Component::linear_damper("th target norm", 0.1));
    system.add_coordinate("ff j2", Coordinate::joint_subspace(v("rh_FFJ2")));
    system.add_coordinate("ff j2 target", Coordinate::constant(1.2));
    system.add_coordinate("ff j2 error", Coordinate::difference("ff j2", "ff j2 target"));
    system.add_component("ff j2 spring", Component::linear_spring("ff j2 error", 0.01));

    let model = system.compile()?;
    let mut data = Data::new(&model);
    let distance = model.coordinate_id("th target norm")?;
    let nr = model.n_robot_dof();
    let (q_robot, qd_robot) = (vec![0.0; nr], vec![0.0; nr]);
    let tick = model.settings().dt * model.settings().substeps as f64;
    println!(
        "{}: {} robot dofs, {} virtual dofs, {} coordinates, {} components",
        model.name(),
        nr,
        model.n_virtual_dof(),
        model.n_coordinates(),
        model.n_components()
    );
    println!(
        "{:>6} {:>14} {:>12} {:>14}",
        "t [s]", "distance [mm]", "energy [mJ]", "dissipation [mW]"
    );
    let started = Instant::now();
    let ticks = (4.0 / tick) as usize;
    for k in 0..=ticks {
        let t = k as f64 * tick;
        control_step(&model, &mut data, t, &q_robot, &qd_robot)?;
        if k % 50 == 0 {
            let e = data.energy();
            println!(
                "{:>6.2} {:>14.2} {:>12.4} {:>14.4}",
                t,
                1e3 * data.coordinate_value(&model, distance)[0],
                1e3 * e.total(),
                1e3 * e.dissipated_power
            );
        }
    }
    let elapsed = started.elapsed().as_secs_f64();
    println!(
        "{} ticks ({} sub-steps) in {:.3} s: {:.2} µs per sub-step",
        ticks + 1,
        (ticks + 1) * model.settings().substeps,
        elapsed,
        1e6 * elapsed / ((ticks + 1) * model.settings().substeps) as f64
    );
    for name in ["rh_THJ5", "rh_THJ4", "rh_THJ1", "rh_FFJ3", "rh_FFJ2"] {
        println!("{name:>8} = {:+.3} rad", data.q()[model.dof_id(&virtual_mechanism(name))?]);
    }
    Ok(())
}
