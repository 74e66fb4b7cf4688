//! Effort mode (`[actuation] mode = "effort"`, issue 16): the robot–virtual coupling's
//! robot-side forces as actuator torques. Each test would fail without the feature (the
//! efforts would be zeros, or the `[actuation]` keys unknown).

mod common;

use common::{hand, j};
use vm_grasp::actuation::{DEFAULT_COUPLING_DAMPING, DEFAULT_COUPLING_STIFFNESS};
use vm_grasp::hand::ACTUATOR_JOINTS;
use vm_grasp::vm_core::{self, Component, Data, Integrator, System, Vec3};
use vm_grasp::{Actuation, ActuationParams, Controller, Profile, N_ACTUATORS, N_JOINTS};

const TICK: f64 = 0.008;

fn load(name: &str) -> Profile {
    Profile::load(vm_grasp::project_path(&format!("configs/{name}.toml"))).unwrap()
}

/// `name`'s profile in effort mode with `actuation`, with `substeps` sub-steps of 0.8 ms per
/// tick (1: the efforts are evaluated at exactly the state the test sets).
fn effort_profile(name: &str, actuation: ActuationParams, substeps: usize) -> Profile {
    let mut p = load(name);
    p.config.actuation = actuation;
    p.config.settings.substeps = substeps;
    p.config.settings.dt = 0.0008;
    p.tick_s = 0.0008 * substeps as f64;
    p
}

/// A small deterministic generator in [-1, 1].
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// A random posture inside the joint limits (10 % margins).
fn random_posture(rng: &mut Lcg) -> [f64; N_JOINTS] {
    std::array::from_fn(|i| {
        let l = hand().joints()[i].limits;
        let mid = 0.5 * (l.lower + l.upper);
        mid + 0.4 * (l.upper - l.lower) * rng.next()
    })
}

/// Actuator coordinate values (J0 = J1 + J2) of joint values `q`.
fn actuator_values(q: &[f64; N_JOINTS]) -> [f64; N_ACTUATORS] {
    std::array::from_fn(|k| hand().actuators()[k].joints.iter().map(|&i| q[i]).sum())
}

/// Per-actuator overrides that differ from actuator to actuator (J0s included), so that a
/// wrong index or a wrong table shows.
fn varied_actuation() -> ActuationParams {
    let mut a = ActuationParams::effort();
    a.coupling_stiffness = 0.8;
    a.coupling_damping = 0.03;
    // the energy gradient is taken by differences of the controller's total energy, whose
    // scaled mechanism part grows with the scale: at 1e3 its rounding stays below the check's
    // 1e-7 relative tolerance (the property does not depend on the scale)
    a.mechanism_scale = 1000.0;
    a.stiffness.insert("rh_FFJ0".into(), 1.7);
    a.stiffness.insert("THJ5".into(), 2.5);
    a.stiffness.insert("rh_MFJ3".into(), 0.6);
    a.damping.insert("rh_LFJ0".into(), 0.05);
    a.damping.insert("rh_THJ1".into(), 0.01);
    a
}

fn effort_of(c: &Controller) -> [f64; N_ACTUATORS] {
    let mut e = [0.0; N_ACTUATORS];
    c.efforts(&mut e);
    e
}

/// Efforts and the potential energy the controller reports, at robot state (q, q̇) and
/// virtual posture `qv` at rest: one tick of one sub-step evaluates them at exactly that state.
fn evaluate(c: &mut Controller, q: &[f64; N_JOINTS], qd: &[f64; N_JOINTS], qv: &[f64; N_JOINTS]) -> ([f64; N_ACTUATORS], f64) {
    c.reset_to(qv);
    c.step(0.0, q, qd).unwrap();
    (effort_of(c), c.energy().potential)
}

/// Test 1. The efforts are −∂E/∂q of the coupling energy in the actuator coordinates, by
/// central differences of the energy the controller itself reports (the virtual mechanism's
/// own energy does not depend on the robot state and drops out), J0 moved by moving J1 and J2
/// by half each; and they equal −k·(a_robot − a_virtual) with each actuator's own k (the
/// overrides included). The dampers: with the robot moving and the virtual hand at rest the
/// efforts gain −c·ȧ_robot. Would catch a wrong sign, a wrong actuator order or table, a J0
/// taken as the sum (2×) of its joints' forces, or a coupling on the wrong side.
#[test]
fn efforts_are_the_coupling_energy_gradient() {
    let actuation = varied_actuation();
    let gains = actuation.per_actuator();
    let mut c = effort_profile("hand-centric_power-sphere", actuation, 1)
        .controller(hand())
        .unwrap();
    assert_eq!(c.actuation(), Actuation::Effort);
    let mut rng = Lcg(11);
    // The coupling energy is quadratic in the robot state: central differences are exact
    // but for rounding, so a large step keeps the rounding of the (scaled) total energy small.
    let h = 1e-3;
    for _ in 0..4 {
        let q = random_posture(&mut rng);
        let qv: [f64; N_JOINTS] = std::array::from_fn(|i| q[i] + 0.15 * rng.next());
        let zero = [0.0; N_JOINTS];
        let (e, _) = evaluate(&mut c, &q, &zero, &qv);
        let (ar, av) = (actuator_values(&q), actuator_values(&qv));
        for k in 0..N_ACTUATORS {
            let joints = &hand().actuators()[k].joints;
            let shift = |sign: f64| {
                let mut p = q;
                for &i in joints {
                    p[i] += sign * h / joints.len() as f64;
                }
                p
            };
            let (_, e_plus) = evaluate(&mut c, &shift(1.0), &zero, &qv);
            let (_, e_minus) = evaluate(&mut c, &shift(-1.0), &zero, &qv);
            let fd = -(e_plus - e_minus) / (2.0 * h);
            let name = ACTUATOR_JOINTS[k].0;
            assert!(
                (e[k] - fd).abs() < 1e-9 + 1e-7 * e[k].abs(),
                "{name}: effort {} vs −∂E/∂q {fd}",
                e[k]
            );
            let spring = -gains[k].0 * (ar[k] - av[k]);
            assert!((e[k] - spring).abs() < 1e-12, "{name}: {} vs −k·Δ {spring}", e[k]);
        }
        // The dampers: the robot moving, the virtual hand at rest.
        let qd: [f64; N_JOINTS] = std::array::from_fn(|_| 0.5 * rng.next());
        let (e_moving, _) = evaluate(&mut c, &q, &qd, &qv);
        let ad = actuator_values(&qd);
        for k in 0..N_ACTUATORS {
            let expected = -gains[k].0 * (ar[k] - av[k]) - gains[k].1 * ad[k];
            assert!(
                (e_moving[k] - expected).abs() < 1e-12,
                "{}: {} vs {expected}",
                ACTUATOR_JOINTS[k].0,
                e_moving[k]
            );
        }
    }
    // The reaction acts on the virtual hand: pulled toward the robot (two-way coupling).
    let q = [0.0; N_JOINTS];
    let mut qv = q;
    qv[j("FFJ3")] = 0.5;
    c.reset_to(&qv);
    c.step(0.0, &q, &[0.0; N_JOINTS]).unwrap();
    assert!(c.virtual_speeds()[j("FFJ3")] < 0.0, "{}", c.virtual_speeds()[j("FFJ3")]);
}

/// Runs `c` for `seconds` with the measured hand tracking the virtual hand ideally except
/// FFJ3, held at `blocked`; returns the last efforts.
fn run_blocked(c: &mut Controller, seconds: f64, blocked: f64) -> [f64; N_ACTUATORS] {
    let ticks = (seconds / TICK).round() as usize;
    for k in 0..ticks {
        let mut q = c.virtual_posture();
        let mut qd = c.virtual_speeds();
        q[j("FFJ3")] = blocked;
        qd[j("FFJ3")] = 0.0;
        c.step(k as f64 * TICK, &q, &qd).unwrap();
    }
    effort_of(c)
}

/// Test 2. A blocked finger's torque follows the coupling: the object-centric wrap closes the
/// virtual index finger while the real FFJ3 is held at its pre-shape. At the steady state
/// (virtual hand at rest, so no damper force) the FFJ3 torque is k·(q_virtual − q_robot),
/// positive (flexing, toward where the virtual finger goes). The coupling and the scaled
/// virtual mechanism act in series: a stiffer coupling holds the virtual finger closer to the
/// real one and presses harder, but less than in proportion (the virtual mechanism yields
/// too); a larger mechanism_scale presses harder too (the virtual mechanism pulls harder
/// against the same coupling). Would catch a coupling without the reaction on the virtual hand
/// (the virtual finger would run off to its free equilibrium whatever k, and the torque would
/// grow in proportion to k), an unscaled mechanism, or efforts off the coupling's.
#[test]
fn blocked_finger_torque_follows_the_coupling_stiffness() {
    let settle = |k: f64, s: f64| {
        let mut a = ActuationParams::effort();
        a.coupling_stiffness = k;
        a.mechanism_scale = s;
        let p = effort_profile("object-centric_medium-wrap", a, 10);
        let mut c = p.controller(hand()).unwrap();
        let blocked = c.pre_shape()[j("FFJ3")];
        let e = run_blocked(&mut c, 15.0, blocked);
        let qv = c.virtual_posture()[j("FFJ3")];
        let speed = c.virtual_speeds()[j("FFJ3")];
        let tau = e[vm_grasp::ShadowHand::actuator_index(hand(), "FFJ3").unwrap()];
        println!("k {k} s {s}: tau {tau:.5} N·m, q_v − q_r {:.5} rad, q̇_v {speed:.2e}", qv - blocked);
        (tau, qv - blocked, speed)
    };
    let results: Vec<(f64, f64, f64, f64)> = [0.5, 1.0, 2.0]
        .iter()
        .map(|&k| {
            let (tau, stretch, speed) = settle(k, 1000.0);
            (k, tau, stretch, speed)
        })
        .collect();
    for &(k, tau, stretch, speed) in &results {
        // The torque is the coupling's spring and damper, k·Δ + c·q̇_v (the real FFJ3 is at
        // rest), up to the last sub-step's motion (the efforts are evaluated at its start,
        // 0.8 ms before the posture read here) ...
        let damping = ActuationParams::default().coupling_damping;
        assert!((tau - (k * stretch + damping * speed)).abs() < 1e-5, "k {k}: τ {tau} vs k·Δ + c·q̇");
        // ... and at the steady state (the damper's part below half a percent) the spring's.
        assert!(damping * speed.abs() < 5e-3 * tau.abs(), "k {k}: not settled, q̇ {speed}");
        assert!(
            (tau - k * stretch).abs() < 5e-3 * tau.abs(),
            "k {k}: τ {tau} vs k·Δ {}",
            k * stretch
        );
        assert!(tau > 1e-3, "k {k}: the blocked finger presses (flexion): τ {tau}");
    }
    for w in results.windows(2) {
        let ((k1, t1, s1, _), (k2, t2, s2, _)) = (w[0], w[1]);
        assert!(t2 > t1, "stiffer coupling, more torque: {t1} at {k1}, {t2} at {k2}");
        assert!(
            t2 / t1 < k2 / k1,
            "less than in proportion (series with the mechanism): {t1} at {k1}, {t2} at {k2}"
        );
        assert!(s2 < s1, "stiffer coupling, less stretch: {s1} at {k1}, {s2} at {k2}");
    }
    let (tau_scaled, stretch_scaled, _) = settle(1.0, 2000.0);
    let tau_1 = results[1].1;
    assert!(
        tau_scaled > tau_1 && tau_scaled < 2.0 * tau_1,
        "twice the mechanism's impedance presses harder, less than twice: {tau_1} → {tau_scaled}"
    );
    // The scaling law: the virtual side's motion depends on k/s alone (dividing its equation by
    // s), the torque on the robot scales with s. So (k = 1, s = 2000) settles where (k = 0.5,
    // s = 1000) does, with twice the torque — up to the unscaled coupling damping, which acts
    // only while the virtual finger still moves.
    let (_, tau_half, stretch_half, _) = results[0];
    assert!(
        (stretch_scaled - stretch_half).abs() < 2e-3 * stretch_half,
        "{stretch_scaled} vs {stretch_half}"
    );
    assert!(
        (tau_scaled - 2.0 * tau_half).abs() < 2e-3 * tau_scaled,
        "{tau_scaled} vs 2 × {tau_half}"
    );
}

/// Test 3. Position mode is the thesis' controller bit for bit: `[actuation] mode =
/// "position"`, whatever its other keys, gives the same virtual postures as no section, and
/// the efforts are zeros. Would catch anything of the effort mode (the scale, a coupling)
/// leaking into position mode.
#[test]
fn position_mode_is_unchanged() {
    for name in ["object-centric_medium-wrap", "feedback_medium-wrap"] {
        let path = vm_grasp::project_path(&format!("configs/{name}.toml"));
        let text = std::fs::read_to_string(&path).unwrap();
        let with = format!(
            "{text}\n[actuation]\nmode = \"position\"\ncoupling_stiffness = 7.0\nmechanism_scale = 3.0\ngravity_compensation = true\n"
        );
        let plain = Profile::parse(&text, &path).unwrap();
        let explicit = Profile::parse(&with, &path).unwrap();
        assert_eq!(plain.actuation(), Actuation::Position);
        assert_eq!(explicit.actuation(), Actuation::Position);
        let mut a = plain.controller(hand()).unwrap();
        let mut b = explicit.controller(hand()).unwrap();
        assert_eq!(b.actuation(), Actuation::Position);
        assert_eq!(a.model().n_components(), b.model().n_components());
        assert_eq!(a.reads_measured_state(), b.reads_measured_state());
        for k in 0..400 {
            let q = a.virtual_posture();
            let qd = a.virtual_speeds();
            a.step(k as f64 * TICK, &q, &qd).unwrap();
            b.step(k as f64 * TICK, &q, &qd).unwrap();
            assert_eq!(
                a.virtual_posture().map(f64::to_bits),
                b.virtual_posture().map(f64::to_bits),
                "{name}: tick {k}"
            );
            assert_eq!(effort_of(&b), [0.0; N_ACTUATORS], "{name}: position mode's efforts are zeros");
        }
        assert_eq!(a.energy().total().to_bits(), b.energy().total().to_bits());
    }
    // An effort-mode controller reads the measured state even where the position one does not.
    let p = load("hand-centric_power-sphere");
    assert!(!p.controller(hand()).unwrap().reads_measured_state());
    let e = effort_profile("hand-centric_power-sphere", ActuationParams::effort(), 10);
    assert!(e.controller(hand()).unwrap().reads_measured_state());
}

/// The hand's link masses and COM coordinates (`<link>_mass_coord`) from the URDF import.
fn point_masses() -> Vec<(String, f64)> {
    hand()
        .mechanism()
        .components()
        .filter_map(|(_, c)| match c {
            Component::PointMass { coord, mass } => Some((coord.clone(), *mass)),
            _ => None,
        })
        .collect()
}

/// Potential energy of the hand's weight, −Σ m gᵀ p_com, at posture `q`, from the hand's own
/// kinematics (a separate model of the URDF mechanism alone).
fn weight_energy(model: &vm_core::Model, data: &mut Data, masses: &[(String, f64)], q: &[f64; N_JOINTS], g: Vec3) -> f64 {
    for (i, name) in vm_grasp::JOINT_NAMES.iter().enumerate() {
        data.q_mut()[model.dof_id(name).unwrap()] = q[i];
    }
    vm_core::update_all(model, data);
    masses
        .iter()
        .map(|(coord, m)| {
            let z = data.coordinate_value(model, model.coordinate_id(coord).unwrap());
            -m * g.dot(&Vec3::new(z[0], z[1], z[2]))
        })
        .sum()
}

/// Test 4. Gravity compensation: with the virtual hand on the measured one (no coupling
/// stretch) and at rest, the efforts are the torques that hold the real hand's weight,
/// ∂V/∂q of V = −Σ m gᵀ p_com (central differences of the link COM positions in a separate
/// model of the URDF; J0: J1 and J2 by half each), for a tilted gravity. Holding up: the
/// torque is opposite to gravity's generalised force −∂V/∂q. And `set_gravity` changes them
/// (allocation-free, `effort_no_alloc.rs`). Would catch a compensator of the wrong sign, on the
/// virtual hand, missing links or the wrong gravity.
#[test]
fn gravity_compensation_holds_the_hand_weight() {
    let g = Vec3::new(2.0, -3.0, -9.0);
    let mut a = ActuationParams::effort();
    a.gravity_compensation = true;
    a.gravity = [g.x, g.y, g.z];
    let mut c = effort_profile("hand-centric_power-sphere", a, 1).controller(hand()).unwrap();
    let model = System::virtual_only("weight", hand().mechanism().clone()).compile().unwrap();
    let mut data = Data::new(&model);
    let masses = point_masses();
    assert!(masses.len() > 15, "{masses:?}");
    let mut rng = Lcg(5);
    let h = 1e-6;
    for round in 0..3 {
        let q = random_posture(&mut rng);
        let zero = [0.0; N_JOINTS];
        let (e, _) = evaluate(&mut c, &q, &zero, &q);
        let mut largest: f64 = 0.0;
        for k in 0..N_ACTUATORS {
            let joints = &hand().actuators()[k].joints;
            let shift = |sign: f64| {
                let mut p = q;
                for &i in joints {
                    p[i] += sign * h / joints.len() as f64;
                }
                p
            };
            let dv = (weight_energy(&model, &mut data, &masses, &shift(1.0), g)
                - weight_energy(&model, &mut data, &masses, &shift(-1.0), g))
                / (2.0 * h);
            assert!(
                (e[k] - dv).abs() < 1e-6 * dv.abs().max(1e-3),
                "round {round} {}: {} vs ∂V/∂q {dv}",
                ACTUATOR_JOINTS[k].0,
                e[k]
            );
            largest = largest.max(e[k].abs());
        }
        // the wrist holds the whole hand: tenths of a N·m
        assert!(largest > 0.05, "{e:?}");
    }
    // The same hand, gravity turned by set_gravity: the efforts follow.
    let q = random_posture(&mut rng);
    let (before, _) = evaluate(&mut c, &q, &[0.0; N_JOINTS], &q);
    c.set_gravity(-g).unwrap();
    let (after, _) = evaluate(&mut c, &q, &[0.0; N_JOINTS], &q);
    for k in 0..N_ACTUATORS {
        assert!(
            (after[k] + before[k]).abs() < 1e-12,
            "{}: {} vs {}",
            ACTUATOR_JOINTS[k].0,
            after[k],
            before[k]
        );
    }
    assert!(c.set_gravity(Vec3::new(f64::NAN, 0.0, 0.0)).is_err());
    // Without gravity_compensation the same state gives no torque.
    let mut plain = effort_profile("hand-centric_power-sphere", ActuationParams::effort(), 1)
        .controller(hand())
        .unwrap();
    let (none, _) = evaluate(&mut plain, &q, &[0.0; N_JOINTS], &q);
    assert_eq!(none, [0.0; N_ACTUATORS]);
}

/// A disabled actuator gets no coupling and 0 N·m; the others are unaffected.
#[test]
fn disabled_actuators_exert_nothing() {
    let mut p = effort_profile("hand-centric_power-sphere", ActuationParams::effort(), 1);
    p.config.disabled = vec![("rh_RFJ0".into(), 0.0), ("THJ2".into(), 0.0)];
    let mut c = p.controller(hand()).unwrap();
    let q = [0.1; N_JOINTS];
    let qv = [0.3; N_JOINTS];
    let (e, _) = evaluate(&mut c, &q, &[0.0; N_JOINTS], &qv);
    for (k, (name, _)) in ACTUATOR_JOINTS.iter().enumerate() {
        if *name == "rh_RFJ0" || *name == "rh_THJ2" {
            assert_eq!(e[k], 0.0, "{name}");
        } else {
            assert!(e[k] > 0.0, "{name}: {}", e[k]);
        }
    }
}

/// Test 5. Bad `[actuation]` values are refused, naming `actuation.<key>` and the file.
#[test]
fn bad_actuation_values_are_refused_by_key() {
    let head = "[controller]\nstrategy = \"hand-centric\"\ngrasp = \"power-sphere\"\n[actuation]\n";
    for (body, key) in [
        ("mode = \"torque\"\n", "actuation.mode"),
        ("mode = 3\n", "actuation.mode"),
        ("coupling_stiffness = -1.0\n", "actuation.coupling_stiffness"),
        ("coupling_stiffness = nan\n", "actuation.coupling_stiffness"),
        ("coupling_stiffness = 1e9\n", "actuation.coupling_stiffness"),
        ("coupling_damping = -0.1\n", "actuation.coupling_damping"),
        ("coupling_damping = inf\n", "actuation.coupling_damping"),
        ("stiffness = { rh_WRJ1 = -5.0 }\n", "actuation.stiffness.rh_WRJ1"),
        ("stiffness = { rh_FFJ9 = 5.0 }\n", "actuation.stiffness.rh_FFJ9"),
        ("stiffness = { rh_FFJ1 = 5.0 }\n", "actuation.stiffness.rh_FFJ1"),
        ("stiffness = { FFJ3 = 1.0, rh_FFJ3 = 2.0 }\n", "actuation.stiffness"),
        ("damping = { rh_THJ1 = nan }\n", "actuation.damping.rh_THJ1"),
        ("damping = { nope = 1.0 }\n", "actuation.damping.nope"),
        ("mechanism_scale = 0.0\n", "actuation.mechanism_scale"),
        ("mechanism_scale = -2.0\n", "actuation.mechanism_scale"),
        ("mechanism_scale = 1e12\n", "actuation.mechanism_scale"),
        ("gravity = [0.0, 0.0]\n", "actuation.gravity"),
        ("gravity = [0.0, 0.0, nan]\n", "actuation.gravity[2]"),
        ("gravity = [0.0, 0.0, -1e4]\n", "actuation.gravity[2]"),
        ("gravity_compensation = \"yes\"\n", "actuation.gravity_compensation"),
        ("stifness = 1.0\n", "actuation.stifness"),
    ] {
        let e = match Profile::parse(&format!("{head}{body}"), "bad_actuation.toml") {
            Ok(_) => panic!("{body} accepted"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains(key) && e.contains("bad_actuation.toml"), "{body}: {e}");
    }
    // A good section: the overrides merge onto the defaults' wrist entries.
    let p = Profile::parse(
        &format!("{head}mode = \"effort\"\nstiffness = {{ WRJ2 = 5.0, FFJ3 = 3.0 }}\ndamping = {{ rh_FFJ0 = 0.01 }}\n"),
        "good.toml",
    )
    .unwrap();
    assert_eq!(p.actuation(), Actuation::Effort);
    let gains = p.config.actuation.per_actuator();
    let idx = |n: &str| hand().actuator_index(n).unwrap();
    assert_eq!(gains[idx("WRJ1")], (10.0, 0.2), "default wrist override kept");
    assert_eq!(gains[idx("WRJ2")].0, 5.0, "replaced by the profile's (without the prefix)");
    let (k, c) = (DEFAULT_COUPLING_STIFFNESS, DEFAULT_COUPLING_DAMPING);
    assert_eq!(gains[idx("FFJ3")], (3.0, c));
    assert_eq!(gains[idx("FFJ0")], (k, 0.01));
    assert_eq!(gains[idx("THJ4")], (k, c));
}

/// The effective inertia of each actuator coordinate of the virtual hand at posture `q`:
/// 1 / (J M⁻¹ Jᵀ), J the actuator coordinate's row (J0: 1 on J1 and J2), M the hand's mass
/// matrix (kg·m²).
fn actuator_inertias(q: &[f64; N_JOINTS]) -> [f64; N_ACTUATORS] {
    let model = System::virtual_only("inertia", hand().mechanism().clone()).compile().unwrap();
    let mut data = Data::new(&model);
    let dofs: Vec<usize> = vm_grasp::JOINT_NAMES.iter().map(|n| model.dof_id(n).unwrap()).collect();
    for (i, &d) in dofs.iter().enumerate() {
        data.q_mut()[d] = q[i];
    }
    vm_core::forward_dynamics(&model, &mut data).unwrap();
    let n = model.n_virtual_dof();
    let mut m = vec![0.0; n * n];
    vm_core::dense_mass_matrix(&model, &data, &mut m);
    std::array::from_fn(|k| {
        // solve M x = Jᵀ by Gaussian elimination (M is SPD), then J x
        let mut a = m.clone();
        let mut b = vec![0.0; n];
        for &i in &hand().actuators()[k].joints {
            b[dofs[i] - model.n_robot_dof()] = 1.0;
        }
        let rhs = b.clone();
        for col in 0..n {
            for row in col + 1..n {
                let f = a[row * n + col] / a[col * n + col];
                for c in col..n {
                    a[row * n + c] -= f * a[col * n + c];
                }
                b[row] -= f * b[col];
            }
        }
        let mut x = vec![0.0; n];
        for row in (0..n).rev() {
            let s: f64 = (row + 1..n).map(|c| a[row * n + c] * x[c]).sum();
            x[row] = (b[row] - s) / a[row * n + row];
        }
        1.0 / rhs.iter().zip(&x).map(|(r, x)| r * x).sum::<f64>()
    })
}

/// Runs the controller for `seconds` with the measured hand held at `q` (blocked); `None` if
/// the step fails or anything grows past `bound` (virtual speeds in rad/s, efforts in N·m).
fn run_held(c: &mut Controller, q: &[f64; N_JOINTS], seconds: f64, bound: f64) -> Option<f64> {
    let mut largest: f64 = 0.0;
    for k in 0..(seconds / TICK) as usize {
        c.step(k as f64 * TICK, q, &[0.0; N_JOINTS]).ok()?;
        let e = effort_of(c);
        let worst = c.virtual_speeds().iter().chain(&e).fold(0.0f64, |m, v| m.max(v.abs()));
        if !worst.is_finite() || worst > bound {
            return None;
        }
        largest = largest.max(e.iter().fold(0.0f64, |m, v| m.max(v.abs())));
    }
    Some(largest)
}

/// The defaults are inside the explicit-Euler bound of `vm_grasp::actuation` (k·dt < c_tot <
/// 2·s·I/dt + k·dt/2 on the lightest coupled virtual coordinate, I from the hand's mass matrix)
/// and every controller runs stably with them under both Euler schemes with the real hand held
/// away from the virtual one; the thesis' own impedance (s = 1) with the same coupling breaks
/// the bound and diverges. Would catch defaults that destabilise the virtual side, or a scale
/// not applied to the inertances.
#[test]
fn default_coupling_is_stable_and_unscaled_mechanism_is_not() {
    let d = ActuationParams::effort();
    let dt = 0.0008;
    let inertias = actuator_inertias(&[0.0; N_JOINTS]);
    let gains = d.per_actuator();
    let joint_damping = 1e-4; // [hand] joint_damping, on J1 and J2 each for a J0
    for (k, (name, joints)) in ACTUATOR_JOINTS.iter().enumerate() {
        let (stiffness, damping) = gains[k];
        let s = d.mechanism_scale;
        // the joint dampers along the actuator coordinate: a J0 moves J1 and J2 by half each
        let c_tot = damping + s * joint_damping / joints.len() as f64;
        let upper = 2.0 * s * inertias[k] / dt + stiffness * dt / 2.0;
        println!(
            "{name}: I {:.2e} kg·m², k {stiffness}, c {c_tot:.3} in ({:.2e}, {upper:.3e})",
            inertias[k],
            stiffness * dt
        );
        assert!(stiffness * dt < c_tot && c_tot < upper, "{name}");
        // s = 1: the bound is broken for the fingers' distal J0s
        if name.ends_with("J0") {
            assert!(
                damping + joint_damping / 2.0 > 2.0 * inertias[k] / dt + stiffness * dt / 2.0,
                "{name}"
            );
        }
    }
    let names = [
        "hand-centric_medium-wrap",
        "hand-centric_power-sphere",
        "hand-centric_lateral-pinch",
        "object-centric_medium-wrap",
        "object-centric_power-sphere",
        "object-centric_lateral-pinch",
        "feedback_medium-wrap",
    ];
    for name in names {
        for integrator in [Integrator::ExplicitEuler, Integrator::SemiImplicitEuler] {
            let mut p = effort_profile(name, ActuationParams::effort(), 10);
            p.config.settings.integrator = integrator;
            let mut c = p.controller(hand()).unwrap();
            // the real hand stays 0.2 rad off the pre-shape on every joint, within the limits
            let q: [f64; N_JOINTS] = std::array::from_fn(|i| {
                let l = hand().joints()[i].limits;
                let v = c.pre_shape()[i] + 0.2;
                if v > l.upper {
                    c.pre_shape()[i] - 0.2
                } else {
                    v
                }
            });
            let largest = run_held(&mut c, &q, 3.0, 100.0).unwrap_or_else(|| panic!("{name} {integrator:?}: unstable"));
            println!("{name} {integrator:?}: largest effort {largest:.3} N·m");
        }
    }
    let mut unscaled = ActuationParams::effort();
    unscaled.mechanism_scale = 1.0;
    let mut c = effort_profile("hand-centric_power-sphere", unscaled, 10)
        .controller(hand())
        .unwrap();
    let q = std::array::from_fn(|i| c.pre_shape()[i] + 0.05);
    assert!(
        run_held(&mut c, &q, 3.0, 100.0).is_none(),
        "s = 1 with c = 0.02 should diverge under explicit Euler"
    );
}
