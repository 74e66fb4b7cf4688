//! Controller-step benchmarks (see BENCHMARKS.md, "Grasp controllers"): one
//! [`Controller::step`] (an 8 ms tick of 10 sub-steps, the thesis' timing) of each object-centric
//! controller and of the feedback controller, in position mode (the thesis) and in effort mode
//! (issue 16: the same mechanism scaled, coupled to the measured hand per actuator, plus
//! [`Controller::efforts`]); and [`Controller::track`] (the effort coupling evaluated without a
//! step: the daemon's start-up, release and hold). Effort/position ratios come from medians of
//! the same run.
//!
//! Run with `cargo bench -p vm-grasp --bench controller`; each median is printed as
//! `grasp-step: <profile> <mode> <median> us`, then `ratio: <profile> effort/position <r>`.
//! Warm-up 1 s and measurement 3 s per benchmark. The measured hand is fixed at the pre-shape
//! (effort mode: the coupling then pulls the hand towards the closing virtual hand); each
//! controller restarts from its pre-shape every 4 s of controller time (outside the timing), so
//! the runs stay in the grasp's closing and squeezing.

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

use criterion::Criterion;
use vm_grasp::{ActuationParams, Commands, Controller, Profile, N_JOINTS};

include!("../../vm-core/benches/support/criterion_report.rs");

/// Ticks before a controller restarts (4 s at 8 ms).
const RESTART_TICKS: u64 = 500;

/// The control tick (s).
const TICK_S: f64 = 0.008;

const PROFILES: [&str; 4] = [
    "object-centric_medium-wrap",
    "object-centric_power-sphere",
    "object-centric_lateral-pinch",
    "feedback_medium-wrap",
];

fn controller(name: &str, effort: bool) -> Controller {
    let mut p = Profile::load(vm_grasp::project_path(&format!("configs/{name}.toml"))).unwrap();
    if effort {
        p.config.actuation = ActuationParams::effort();
    }
    p.controller(&p.hand().unwrap()).unwrap()
}

fn main() {
    let dir = criterion_dir();
    let start = SystemTime::now() - Duration::from_secs(1);
    let mut c = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .output_directory(&dir)
        .configure_from_args();
    let zero = [0.0; N_JOINTS];
    for name in PROFILES {
        for (mode, effort) in [("position", false), ("effort", true)] {
            let q = *controller(name, effort).pre_shape();
            c.bench_function(&format!("grasp_step_{name}_{mode}"), |b| {
                b.iter_custom(|iters| {
                    let mut ctl = controller(name, effort);
                    let mut out: Commands = [0.0; 20];
                    let mut elapsed = Duration::ZERO;
                    let mut n = 0u64;
                    for _ in 0..iters {
                        if n == RESTART_TICKS {
                            ctl = controller(name, effort);
                            n = 0;
                        }
                        let begin = Instant::now();
                        ctl.step(n as f64 * TICK_S, &q, &zero).unwrap();
                        if effort {
                            ctl.efforts(&mut out);
                        } else {
                            ctl.commands(&mut out);
                        }
                        black_box(&out);
                        elapsed += begin.elapsed();
                        n += 1;
                    }
                    elapsed
                })
            });
        }
    }
    // The coupling alone (no step), on the medium wrap after 2 s of closing.
    let mut ctl = controller(PROFILES[0], true);
    let q = *ctl.pre_shape();
    for n in 0..250 {
        ctl.step(n as f64 * TICK_S, &q, &zero).unwrap();
    }
    let mut out: Commands = [0.0; 20];
    c.bench_function("grasp_track_object-centric_medium-wrap_effort", |b| {
        b.iter(|| {
            ctl.track(&q, &zero).unwrap();
            ctl.efforts(&mut out);
            black_box(&out);
        })
    });
    c.final_summary();

    let us = |id: &str| median_ns(&dir, id, start).map(|ns| ns / 1000.0);
    for name in PROFILES {
        let mut medians = [None, None];
        for (k, mode) in ["position", "effort"].iter().enumerate() {
            medians[k] = us(&format!("grasp_step_{name}_{mode}"));
            if let Some(v) = medians[k] {
                println!("grasp-step: {name} {mode} {v:.1} us");
            }
        }
        if let [Some(p), Some(e)] = medians {
            println!("ratio: {name} effort/position {:.2}", e / p);
        }
    }
    if let Some(v) = us("grasp_track_object-centric_medium-wrap_effort") {
        println!("grasp-track: object-centric_medium-wrap effort {v:.1} us");
    }
}
