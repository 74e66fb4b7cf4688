//! Solver benchmarks on the Shadow hand (see BENCHMARKS.md at the repository root).
//!
//! * `figure: a`: forward kinematics + the coordinates and Jacobians of 15 frame origins (the 5
//!   tips, 5 distal and 5 middle frames) of the 24-DoF hand;
//! * `figure: b`: the 24-DoF hand's mass matrix + sparse LDLᵀ factorisation and solve (the dense
//!   Cholesky variant is reported alongside);
//! * `figure: c`: one `vm_core::step` of the 52-DoF object-centric-medium-wrap-like system
//!   (`oc_wrap_like.rs`).
//!
//! Run with `cargo bench -p vm-core --bench solver`; each median is printed as
//! `figure: <a|b|c> <median> us` after criterion's report, read from criterion's
//! `estimates.json`. Warm-up 1 s and measurement 3 s per benchmark (command-line options of
//! criterion override them).

mod oc_wrap_like;

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use criterion::Criterion;
use vm_core::{
    forward_dynamics, forward_kinematics, generalized_forces, mass_matrix, robot, solve_accelerations, step, update_active_coordinates,
    Component, Coordinate, Data, MassSolver, Mechanism, Model, Settings, System,
};

use oc_wrap_like::{build_oc_wrap_like, cylinder_centre, set_preshape, shadow_hand, REPULSED};

/// The 15 frames of figure (a).
const FRAMES_15: [&str; 15] = [
    "rh_fftip",
    "rh_mftip",
    "rh_rftip",
    "rh_lftip",
    "rh_thtip",
    "rh_ffdistal",
    "rh_mfdistal",
    "rh_rfdistal",
    "rh_lfdistal",
    "rh_thdistal",
    "rh_ffmiddle",
    "rh_mfmiddle",
    "rh_rfmiddle",
    "rh_lfmiddle",
    "rh_thmiddle",
];

/// A fixed, non-trivial hand configuration (rad), the same for every benchmark: a mild, uneven
/// flexion of every joint.
fn hand_configuration(n: usize) -> Vec<f64> {
    (0..n).map(|i| 0.1 + 0.03 * (i % 7) as f64).collect()
}

/// (a): the hand as the ROBOT side (whose own point masses and inertias are never evaluated), an
/// empty virtual mechanism, and 15 system-level frame-origin coordinates, each held active by a
/// zero-stiffness spring.
fn fk15_model() -> (Model, Data) {
    let mut system = System::new("fk15", shadow_hand(), Mechanism::new("empty", "world"));
    for frame in FRAMES_15 {
        let coord = format!("{frame} origin");
        system.add_coordinate(coord.clone(), Coordinate::frame_origin(robot(frame)));
        system.add_component(format!("{frame} probe"), Component::linear_spring(coord, 0.0));
    }
    let model = system.compile().expect("fk15 compiles");
    assert_eq!((model.n_robot_dof(), model.n_virtual_dof()), (24, 0));
    let mut data = Data::new(&model);
    let q = hand_configuration(24);
    data.q_mut().copy_from_slice(&q);
    for (i, v) in data.qd_mut().iter_mut().enumerate() {
        *v = 0.2 - 0.01 * i as f64;
    }
    (model, data)
}

/// (b): the hand alone as the virtual mechanism (31 point masses, 26 inertias), coordinates and
/// forces current.
fn hand_model(solver: MassSolver) -> (Model, Data) {
    let model = System::virtual_only("hand", shadow_hand())
        .compile_with(Settings {
            solver,
            ..Default::default()
        })
        .expect("hand compiles");
    assert_eq!(model.n_virtual_dof(), 24);
    let mut data = Data::new(&model);
    let q = hand_configuration(24);
    data.q_mut().copy_from_slice(&q);
    forward_dynamics(&model, &mut data).expect("hand dynamics");
    (model, data)
}

/// (c): the OC-medium-wrap-like system at its pre-shape, after `warm_steps` sub-steps.
fn oc_wrap_model(warm_steps: usize) -> (Model, Data) {
    let model = build_oc_wrap_like(0.03).compile().expect("oc_wrap_like compiles");
    let mut data = Data::new(&model);
    set_preshape(&model, &mut data);
    for _ in 0..warm_steps {
        step(&model, &mut data).expect("oc_wrap_like steps");
    }
    (model, data)
}

/// Checks the (c) system before timing it: 52 virtual DoF, and 5 s of sub-steps with the default
/// settings (the hand closes onto the cylinder within about 4 s) stay finite.
fn check_oc_wrap() {
    let (y, z) = cylinder_centre(0.03);
    assert!((y + 0.05).abs() < 1e-4 && (z - 0.3261).abs() < 1e-4, "cylinder centre ({y}, {z})");
    let model = build_oc_wrap_like(0.03).compile().expect("oc_wrap_like compiles");
    assert_eq!(model.n_virtual_dof(), 52);
    let mut data = Data::new(&model);
    set_preshape(&model, &mut data);
    let steps = (5.0 / model.settings().dt).round() as usize;
    for k in 0..steps {
        step(&model, &mut data).unwrap_or_else(|e| panic!("step {k}: {e}"));
    }
    assert!(data.q().iter().chain(data.qd()).all(|v| v.is_finite()));
    let e = data.energy();
    assert!(e.kinetic.is_finite() && e.potential.is_finite());
    let min_distance = REPULSED
        .iter()
        .map(|(n, _)| {
            let id = model.coordinate_id(&format!("{n} cylinder distance")).expect("distance coordinate");
            data.coordinate_value(&model, id)[0]
        })
        .fold(f64::INFINITY, f64::min);
    assert!(min_distance > -0.005, "a hand point is {min_distance} m inside the cylinder");
    let (nnz, factor_nnz) = model.mass_matrix_nnz();
    println!(
        "check: oc_wrap_like(r = 0.03): n_virtual_dof = {}, {} coordinates, {} components, mass nnz {nnz} \
         (factor {factor_nnz}); {steps} sub-steps ({:.1} s) finite, max |qd| = {:.3}, \
         min hand-cylinder distance {:.2} mm",
        model.n_virtual_dof(),
        model.n_coordinates(),
        model.n_components(),
        data.time(),
        data.qd().iter().fold(0.0f64, |m, v| m.max(v.abs())),
        min_distance * 1e3
    );
}

include!("support/criterion_report.rs");

fn main() {
    check_oc_wrap();
    let dir = criterion_dir();
    let start = SystemTime::now() - Duration::from_secs(1);
    let mut c = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .output_directory(&dir)
        .configure_from_args();

    // (a) Forward kinematics + 15 frame-origin coordinates and Jacobians.
    let (model, mut data) = fk15_model();
    c.bench_function("a_fk_jac15", |b| {
        b.iter(|| {
            forward_kinematics(&model, &mut data);
            update_active_coordinates(&model, &mut data);
            black_box(&data);
        })
    });
    c.bench_function("a_fk_only", |b| {
        b.iter(|| {
            forward_kinematics(&model, &mut data);
            black_box(&data);
        })
    });

    // (b) Mass matrix + factorisation + solve, sparse and dense.
    for (id, solver) in [("b_mass_ldl", MassSolver::Sparse), ("b_mass_dense", MassSolver::Dense)] {
        let (model, mut data) = hand_model(solver);
        c.bench_function(id, |b| {
            b.iter(|| {
                mass_matrix(&model, &mut data);
                solve_accelerations(&model, &mut data).unwrap();
                black_box(&data);
            })
        });
    }
    {
        let (model, mut data) = hand_model(MassSolver::Sparse);
        c.bench_function("b_mass_only", |b| {
            b.iter(|| {
                mass_matrix(&model, &mut data);
                black_box(&data);
            })
        });
        c.bench_function("b_solve_only", |b| {
            b.iter(|| {
                solve_accelerations(&model, &mut data).unwrap();
                black_box(&data);
            })
        });
    }

    // (c) One sub-step of the 52-DoF OC-medium-wrap-like system. The state keeps evolving from
    // the pre-shape (an active grasp), as it does in the controller.
    {
        let (model, mut data) = oc_wrap_model(100);
        let (reset_q, reset_qd) = (data.q().to_vec(), data.qd().to_vec());
        let mut count = 0usize;
        c.bench_function("c_step_oc_wrap", |b| {
            b.iter(|| {
                // Restart every 4 s of simulated time: the closing phase and the first contacts.
                count += 1;
                if count == 5000 {
                    count = 0;
                    data.q_mut().copy_from_slice(&reset_q);
                    data.qd_mut().copy_from_slice(&reset_qd);
                }
                step(&model, &mut data).unwrap();
                black_box(&data);
            })
        });
        // Breakdown of the step at a fixed state (for profiling).
        let (model, mut data) = oc_wrap_model(500);
        forward_dynamics(&model, &mut data).unwrap();
        c.bench_function("c_part_kinematics", |b| {
            b.iter(|| {
                forward_kinematics(&model, &mut data);
                black_box(&data);
            })
        });
        c.bench_function("c_part_coordinates", |b| {
            b.iter(|| {
                update_active_coordinates(&model, &mut data);
                black_box(&data);
            })
        });
        c.bench_function("c_part_forces", |b| {
            b.iter(|| {
                generalized_forces(&model, &mut data);
                black_box(&data);
            })
        });
        c.bench_function("c_part_mass_matrix", |b| {
            b.iter(|| {
                mass_matrix(&model, &mut data);
                black_box(&data);
            })
        });
        c.bench_function("c_part_solve", |b| {
            b.iter(|| {
                solve_accelerations(&model, &mut data).unwrap();
                black_box(&data);
            })
        });
    }

    c.final_summary();

    let us = |id: &str| median_ns(&dir, id, start).map(|ns| ns / 1000.0);
    for (figure, id) in [("a", "a_fk_jac15"), ("b", "b_mass_ldl"), ("c", "c_step_oc_wrap")] {
        if let Some(v) = us(id) {
            println!("figure: {figure} {v:.3} us");
        }
    }
    for id in [
        "a_fk_only",
        "b_mass_dense",
        "b_mass_only",
        "b_solve_only",
        "c_part_kinematics",
        "c_part_coordinates",
        "c_part_forces",
        "c_part_mass_matrix",
        "c_part_solve",
    ] {
        if let Some(v) = us(id) {
            println!("detail: {id} {v:.3} us");
        }
    }
    if let (Some(sparse), Some(dense)) = (us("b_mass_ldl"), us("b_mass_dense")) {
        println!("detail: b dense/sparse {:.2}", dense / sparse);
    }
}
