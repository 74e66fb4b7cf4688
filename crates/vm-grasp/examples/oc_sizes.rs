//! Tuning aid: runs an object-centric profile in free motion (15 s) for several object sizes in
//! parallel and prints, per size, the settle time, the joint that moved last, the deepest
//! penetration and the worst final clearance.
//!
//! `cargo run --release -p vm-grasp --example oc_sizes -- PROFILE SIZE...` with SIZE a radius
//! (cylinder, sphere) or a half thickness (box), in metres.
use vm_grasp::profile::Profile;
use vm_grasp::*;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let profile = Profile::load(&args[0]).expect("profile");
    let sizes: Vec<f64> = args[1..].iter().map(|s| s.parse().expect("size")).collect();
    let verbose = std::env::var("VERBOSE").is_ok();
    let hand = profile.hand().expect("hand");
    std::thread::scope(|s| {
        let handles: Vec<_> = sizes
            .iter()
            .map(|&size| {
                let (profile, hand) = (profile.clone(), hand.clone());
                s.spawn(move || {
                    let spec = match profile.object.expect("object") {
                        ObjectSpec::Cylinder { half_length, .. } => ObjectSpec::Cylinder { radius: size, half_length },
                        ObjectSpec::Sphere { .. } => ObjectSpec::Sphere { radius: size },
                        ObjectSpec::Box { half_extents: [_, w, h] } => ObjectSpec::Box { half_extents: [size, w, h] },
                    };
                    let mut cfg = profile.config.clone();
                    cfg.object = Some(spec);
                    let mut c = Controller::new(&hand, &cfg).expect("controller");
                    let tick = profile.tick_s;
                    let steps = (15.0 / tick).round() as usize;
                    let mut q = *c.pre_shape();
                    let (mut settle, mut last) = (0.0, (String::new(), 0.0));
                    let mut min_barrier = f64::INFINITY;
                    let mut trace = Vec::new();
                    for k in 0..steps {
                        c.step(k as f64 * tick, &q, &[0.0; N_JOINTS]).expect("step");
                        q = c.virtual_posture();
                        let v = c.virtual_speeds();
                        let (i, m) = v.iter().enumerate().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs())).unwrap();
                        let t = (k + 1) as f64 * tick;
                        if m.abs() >= 0.01 {
                            settle = t;
                            last = (JOINT_NAMES[i].to_string(), m.abs());
                        }
                        if verbose && k % 125 == 124 {
                            trace.push(format!("{t:.0}s {} {:.3}", JOINT_NAMES[i], m.abs()));
                        }
                        min_barrier = min_barrier.min(c.min_barrier_distance().unwrap());
                    }
                    let mut diag = String::new();
                    if std::env::var("DIAG").is_ok() {
                        let qd = c.data().qd();
                        let q = c.data().q();
                        let mut v: Vec<(String, f64, f64)> =
                            c.model().dof_names().enumerate().map(|(i, n)| (n.to_string(), qd[i], q[i])).collect();
                        v.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
                        diag = v.iter().take(12).map(|(n, d, q)| format!("{n} v={d:.4} q={q:.3}")).collect::<Vec<_>>().join("\n   ");
                        diag = format!("\n   {diag}");
                    }
                    let cl = c.clearances();
                    let worst = cl.iter().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs())).cloned().unwrap();
                    let far: Vec<String> = cl
                        .iter()
                        .filter(|(_, d)| d.abs() > 0.01)
                        .map(|(n, d)| format!("{n} {:.1}", d * 1e3))
                        .collect();
                    let qf = c.virtual_posture();
                    let flex: f64 = ["FF", "MF", "RF", "LF"]
                        .iter()
                        .flat_map(|f| (1..=3).map(move |n| format!("rh_{f}J{n}")))
                        .map(|n| qf[JOINT_NAMES.iter().position(|x| *x == n).unwrap()])
                        .sum();
                    let th = (c.frame_position("rh_thtip").unwrap() - c.frame_position("rh_ffmiddle").unwrap()).norm();
                    format!(
                        "size {size:.4}: settle {settle:6.3} s (last {} {:.3}) pen {:.2} mm worst {} {:.2} mm flex {flex:.3} thtip-ffm {th:.4} far [{}]{}",
                        last.0,
                        last.1,
                        (-min_barrier).max(0.0) * 1e3,
                        worst.0,
                        worst.1 * 1e3,
                        far.join(", "),
                        if verbose { format!("\n   {}", trace.join(" | ")) } else { String::new() }
                    ) + &diag
                })
            })
            .collect();
        for h in handles {
            println!("{}", h.join().unwrap());
        }
    });
}
