//! Dynamics properties: energy conservation and passivity, the power balance, closed-form
//! oscillators, the sparse factorisation against the dense reference, and the integrators'
//! exact update rules.

use vm_core::*;

fn pendulum(length: f64, mass: f64) -> Mechanism {
    let mut m = Mechanism::new("pendulum", "world");
    m.add_frame("link");
    m.add_joint("hinge", Joint::new("world", "link", JointKind::revolute(Vec3::x())));
    m.add_coordinate("bob", Coordinate::frame_point("link", Vec3::new(0.0, 0.0, -length)));
    m.add_component("bob mass", Component::point_mass("bob", mass));
    m
}

fn settings(integrator: Integrator, dt: f64) -> Settings {
    Settings {
        integrator,
        dt,
        substeps: 1,
        solver: MassSolver::Sparse,
    }
}

/// Energy of the current state (evaluates the dynamics at it).
fn energy(model: &Model, data: &mut Data) -> Energy {
    forward_dynamics(model, data).unwrap();
    data.energy()
}

/// A branched mechanism exercising every joint type, inertance and storage: a double
/// pendulum with inertias, a prismatic slider with a spring, a cart on a rail with an inerter,
/// and a tanh spring, a gaussian spring and a deadzone pair. Gravity is on.
fn conservative_mechanism() -> Mechanism {
    let mut m = Mechanism::new("conservative", "world");
    for f in ["l1", "l2", "slider", "cart"] {
        m.add_frame(f);
    }
    m.add_joint(
        "j1",
        Joint::new("world", "l1", JointKind::revolute(Vec3::new(1.0, 0.2, 0.0)))
            .with_origin(Pose::from_xyz_rpy([0.0, 0.0, 0.1], [0.1, 0.2, 0.3])),
    );
    m.add_joint(
        "j2",
        Joint::new("l1", "l2", JointKind::revolute(Vec3::y())).with_translation(Vec3::new(0.0, 0.1, -0.3)),
    );
    m.add_joint("slide", Joint::new("l2", "slider", JointKind::prismatic(Vec3::new(0.0, 1.0, 1.0))));
    let spline = CubicSpline::new(&[
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::new(0.1, 0.05, 0.0),
        Vec3::new(0.2, 0.0, 0.1),
        Vec3::new(0.3, -0.1, 0.1),
    ])
    .unwrap();
    m.add_joint(
        "rail",
        Joint::new("world", "cart", JointKind::rail(spline)).with_translation(Vec3::new(0.5, 0.0, 0.0)),
    );
    m.add_coordinate("p1", Coordinate::frame_point("l1", Vec3::new(0.0, 0.0, -0.3)));
    m.add_coordinate("p2", Coordinate::frame_point("l2", Vec3::new(0.05, 0.0, -0.2)));
    m.add_coordinate("w1", Coordinate::frame_angular_velocity("l1"));
    m.add_coordinate("w2", Coordinate::frame_angular_velocity("l2"));
    m.add_coordinate("ps", Coordinate::frame_origin("slider"));
    m.add_coordinate("pc", Coordinate::frame_origin("cart"));
    m.add_coordinate("slide q", Coordinate::joint_subspace("slide"));
    m.add_coordinate("anchor", Coordinate::constant_vec3(Vec3::new(0.4, 0.1, 0.05)));
    m.add_coordinate("cart to anchor", Coordinate::difference("pc", "anchor"));
    m.add_coordinate("p2 to cart", Coordinate::difference("p2", "pc"));
    m.add_component("m1", Component::point_mass("p1", 1.0));
    m.add_component("m2", Component::point_mass("p2", 0.5));
    m.add_component(
        "i1",
        Component::inertia("w1", Mat3::new(0.01, 0.001, 0.0, 0.001, 0.02, 0.0, 0.0, 0.0, 0.015)),
    );
    m.add_component("i2", Component::inertia("w2", Mat3::from_diagonal(&Vec3::new(0.004, 0.003, 0.002))));
    m.add_component("ms", Component::point_mass("ps", 0.2));
    m.add_component("cart inerter", Component::linear_inerter("pc", 0.7));
    m.add_component("slide spring", Component::linear_spring("slide q", 30.0));
    m.add_component(
        "cart spring",
        Component::linear_spring("cart to anchor", Gain::Diagonal(Vec3::new(5.0, 8.0, 3.0))),
    );
    m.add_component("tanh", Component::tanh_spring("p2 to cart", 20.0, 0.05));
    m.add_component("gauss", Component::gaussian_spring("p2 to cart", -2.0, 0.1));
    m
}

/// The conservative mechanism with two more coordinates for the per-component law checks (a
/// joint's own and a 2-D slice of a point), compiled with `component` (as `name`) and without
/// it, so that the difference of the two is the component's alone.
fn with_and_without(name: &str, component: Component) -> (Model, Model) {
    let build = |component: Option<Component>| {
        let mut m = conservative_mechanism();
        m.add_coordinate("j2 q", Coordinate::joint_subspace("j2"));
        m.add_coordinate("p2 yz", Coordinate::slice("p2", &[1, 2]));
        if let Some(component) = component {
            m.add_component(name, component);
        }
        System::virtual_only(name, m).compile().unwrap()
    };
    (build(Some(component)), build(None))
}

/// The same with a deadzone pair on the slider: ReLU springs have a kink in their force, which
/// costs RK4 its fourth order at every crossing.
fn conservative_mechanism_with_deadzone() -> Mechanism {
    let mut m = conservative_mechanism();
    m.add_deadzone_springs(40.0, (-0.02, 0.02), "slide q");
    m
}

fn add_dampers(m: &mut Mechanism) {
    m.add_coordinate("j2 q", Coordinate::joint_subspace("j2"));
    m.add_coordinate("p1 norm", Coordinate::norm("p1"));
    m.add_component(
        "d1",
        Component::linear_damper("p2 to cart", Gain::Matrix(Mat3::new(0.3, 0.1, 0.0, 0.1, 0.2, 0.0, 0.0, 0.0, 0.1))),
    );
    m.add_component("d2", Component::tanh_damper("slide q", 0.5, 0.1));
    m.add_component("d3", Component::rectified_damper("j2 q", 0.2, (-0.5, 0.5), true, false));
    m.add_component("d4", Component::exponential_damper("cart to anchor", 0.4, 3.0));
    m.add_component("d5", Component::rectified_damper("p1 norm", 0.3, (0.1, 0.5), false, true));
    // plain scalar dampers on a 1-D and a 3-D coordinate (their own loops in the step)
    m.add_component("d6", Component::linear_damper("j2 q", 0.25));
    m.add_component("d7", Component::linear_damper("p2 to cart", 0.2));
}

fn random_state(model: &Model, data: &mut Data, seed: u64) {
    let mut state = seed;
    let mut next = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    for i in 0..model.n_virtual_dof() {
        data.q_mut()[i] = 0.5 * next();
        data.qd_mut()[i] = 1.5 * next();
    }
}

#[test]
fn energy_is_conserved_without_dissipation() {
    let mut mech = conservative_mechanism();
    // a gravity-compensated (weightless) point mass: its kinetic energy counts too
    mech.add_coordinate("p2 again", Coordinate::frame_point("l2", Vec3::new(-0.03, 0.02, -0.1)));
    mech.add_component("m4", Component::point_mass("p2 again", 0.4));
    mech.add_component("m4 comp", Component::gravity_compensator("p2 again", 0.4));
    let model = System::virtual_only("c", mech)
        .compile_with(settings(Integrator::Rk4, 1e-4))
        .unwrap();
    for seed in 1..4 {
        let mut data = Data::new(&model);
        random_state(&model, &mut data, seed);
        let e0 = energy(&model, &mut data).total();
        assert!(data.energy().dissipated_power == 0.0);
        for _ in 0..5000 {
            step(&model, &mut data).unwrap();
        }
        let e1 = energy(&model, &mut data).total();
        // RK4 at 0.1 ms: the drift is round-off level for this smooth system.
        assert!((e1 - e0).abs() < 1e-7 * (1.0 + e0.abs()), "seed {seed}: E0 {e0}, E1 {e1}");
    }
}

#[test]
fn energy_is_conserved_across_deadzone_kinks() {
    let model = System::virtual_only("c", conservative_mechanism_with_deadzone())
        .compile_with(settings(Integrator::Rk4, 1e-4))
        .unwrap();
    let mut data = Data::new(&model);
    random_state(&model, &mut data, 1);
    let e0 = energy(&model, &mut data).total();
    for _ in 0..5000 {
        step(&model, &mut data).unwrap();
    }
    let e1 = energy(&model, &mut data).total();
    assert!((e1 - e0).abs() < 2e-5 * (1.0 + e0.abs()), "E0 {e0}, E1 {e1}");
}

#[test]
fn energy_never_increases_with_dissipation() {
    let mut mech = conservative_mechanism_with_deadzone();
    add_dampers(&mut mech);
    let model = System::virtual_only("d", mech)
        .compile_with(settings(Integrator::Rk4, 1e-4))
        .unwrap();
    for seed in 1..4 {
        let mut data = Data::new(&model);
        random_state(&model, &mut data, seed);
        let mut previous = energy(&model, &mut data).total();
        let start = previous;
        for _ in 0..3000 {
            step(&model, &mut data).unwrap();
            let e = energy(&model, &mut data);
            assert!(e.dissipated_power >= 0.0);
            assert!(e.total() <= previous + 1e-10, "energy rose from {previous} to {}", e.total());
            previous = e.total();
        }
        assert!(previous < start, "dampers dissipated nothing");
    }
}

#[test]
fn power_balance_holds() {
    // dE/dt = −P_dissipated: over a run, E(0) − E(T) = ∫ P dt (trapezoidal rule).
    let mut mech = conservative_mechanism_with_deadzone();
    add_dampers(&mut mech);
    let dt = 5e-5;
    let model = System::virtual_only("d", mech).compile_with(settings(Integrator::Rk4, dt)).unwrap();
    let mut data = Data::new(&model);
    random_state(&model, &mut data, 9);
    let first = energy(&model, &mut data);
    let (e0, mut p_prev) = (first.total(), first.dissipated_power);
    let mut dissipated = 0.0;
    let mut last = first;
    for _ in 0..4000 {
        step(&model, &mut data).unwrap();
        last = energy(&model, &mut data);
        dissipated += 0.5 * (p_prev + last.dissipated_power) * dt;
        p_prev = last.dissipated_power;
    }
    let lost = e0 - last.total();
    assert!(dissipated > 1e-3, "test needs noticeable dissipation, got {dissipated}");
    assert!((lost - dissipated).abs() < 2e-3 * dissipated, "ΔE {lost} vs ∫P {dissipated}");
    // The instantaneous balance at one state: dE/dt from a tiny RK4 step.
    let before = energy(&model, &mut data);
    let fine = Settings {
        dt: 1e-7,
        ..*model.settings()
    };
    let mut fine_model = model.clone();
    fine_model.set_settings(fine).unwrap();
    step(&fine_model, &mut data).unwrap();
    let after = energy(&fine_model, &mut data);
    let rate = (after.total() - before.total()) / 1e-7;
    assert!(
        (rate + before.dissipated_power).abs() < 1e-4 * (1.0 + before.dissipated_power),
        "dE/dt {rate} vs −P {}",
        -before.dissipated_power
    );
}

fn zero_crossing_period(model: &Model, data: &mut Data, dof: usize, duration: f64) -> f64 {
    let dt = model.settings().dt;
    let mut crossings = Vec::new();
    let mut previous = data.q()[dof];
    let steps = (duration / dt) as usize;
    for k in 0..steps {
        step(model, data).unwrap();
        let q = data.q()[dof];
        if previous < 0.0 && q >= 0.0 {
            // Linear interpolation of the upward crossing time.
            crossings.push((k as f64 + previous / (previous - q)) * dt);
        }
        previous = q;
    }
    assert!(crossings.len() >= 3, "too few oscillations");
    (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64
}

/// Every damper's generalized forces are −Jᵀ·F(z, ż) with F its documented law
/// (`component.rs`) and ż = J·q̇, J from central differences of the coordinate's value: the
/// dampers' part of τ (τ with the damper − τ without it, same state), for each damper kind and
/// gain on 1-D and 3-D coordinates (most have loops of their own in the step; a mutation run
/// found several of those unchecked).
#[test]
fn damper_forces_follow_their_laws() {
    type Law = Box<dyn Fn(&[f64], &[f64]) -> Vec<f64>>;
    let matrix = Mat3::new(0.3, 0.1, 0.0, 0.1, 0.2, 0.05, 0.0, 0.05, 0.1);
    let times = |c: Mat3, v: &[f64]| (c * Vec3::new(v[0], v[1], v[2])).as_slice().to_vec();
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let rectified = |damping: f64, (lower, upper): (f64, f64), flipped: bool, diodic: bool| -> Law {
        Box::new(move |z: &[f64], zd: &[f64]| {
            let s = ((z[0] - lower) / (upper - lower)).clamp(0.0, 1.0);
            let f = damping * if flipped { 1.0 - s } else { s } * zd[0];
            vec![match (diodic, flipped) {
                (false, _) => f,
                (true, false) => f.max(0.0),
                (true, true) => f.min(0.0),
            }]
        })
    };
    let cases: Vec<(&str, Component, Law)> = vec![
        (
            "j2 q",
            Component::linear_damper("j2 q", 0.25),
            Box::new(|_: &[f64], zd: &[f64]| vec![0.25 * zd[0]]),
        ),
        (
            "p2 to cart",
            Component::linear_damper("p2 to cart", 0.2),
            Box::new(|_: &[f64], zd: &[f64]| zd.iter().map(|v| 0.2 * v).collect()),
        ),
        (
            "cart to anchor",
            Component::linear_damper("cart to anchor", Gain::Diagonal(Vec3::new(0.3, 0.1, 0.2))),
            Box::new(move |_: &[f64], zd: &[f64]| times(Mat3::from_diagonal(&Vec3::new(0.3, 0.1, 0.2)), zd)),
        ),
        (
            "p2",
            Component::linear_damper("p2", Gain::Matrix(matrix)),
            Box::new(move |_: &[f64], zd: &[f64]| times(matrix, zd)),
        ),
        // a 2-D coordinate: no loop of its own, the generic evaluation's scalar gain
        (
            "p2 yz",
            Component::linear_damper("p2 yz", 0.3),
            Box::new(|_: &[f64], zd: &[f64]| zd.iter().map(|v| 0.3 * v).collect()),
        ),
        (
            "p2 to cart",
            Component::tanh_damper("p2 to cart", 0.4, 0.3),
            Box::new(move |_: &[f64], zd: &[f64]| {
                let speed = norm(zd);
                zd.iter().map(|v| 0.4 * (speed / 0.3).tanh() * v / speed).collect()
            }),
        ),
        (
            "j2 q",
            Component::rectified_damper("j2 q", 0.3, (-0.2, 0.3), false, false),
            rectified(0.3, (-0.2, 0.3), false, false),
        ),
        (
            "j2 q",
            Component::rectified_damper("j2 q", 0.3, (-0.2, 0.3), true, false),
            rectified(0.3, (-0.2, 0.3), true, false),
        ),
        (
            "j2 q",
            Component::rectified_damper("j2 q", 0.3, (-0.2, 0.3), false, true),
            rectified(0.3, (-0.2, 0.3), false, true),
        ),
        (
            "j2 q",
            Component::rectified_damper("j2 q", 0.3, (-0.2, 0.3), true, true),
            rectified(0.3, (-0.2, 0.3), true, true),
        ),
        (
            "p2 to cart",
            Component::exponential_damper("p2 to cart", 0.4, 3.0),
            Box::new(move |z: &[f64], zd: &[f64]| {
                let fade = (-3.0 * norm(z)).exp();
                zd.iter().map(|v| 0.4 * fade * v).collect()
            }),
        ),
        (
            "p2 to cart",
            Component::exponential_damper("p2 to cart", Gain::Matrix(matrix), 2.0),
            Box::new(move |z: &[f64], zd: &[f64]| times(matrix * (-2.0 * norm(z)).exp(), zd)),
        ),
    ];
    for (case, (coord, damper, law)) in cases.into_iter().enumerate() {
        let (with, without) = with_and_without("damper", damper);
        let id = with.coordinate_id(coord).unwrap();
        let mut gated = [false; 2]; // a rectified damper's ramp: seen inside and outside
        for seed in 1..7 {
            let (mut a, mut b) = (Data::new(&with), Data::new(&without));
            random_state(&with, &mut a, seed);
            random_state(&without, &mut b, seed);
            forward_dynamics(&with, &mut a).unwrap();
            forward_dynamics(&without, &mut b).unwrap();
            let tau: Vec<f64> = a
                .generalized_forces()
                .iter()
                .zip(b.generalized_forces())
                .map(|(x, y)| x - y)
                .collect();
            let z = a.coordinate_value(&with, id).to_vec();
            gated[usize::from((-0.2..0.3).contains(&z[0]))] = true;
            // J by central differences of the coordinate's value
            let (q0, n) = (a.q().to_vec(), a.q().len());
            let h = 1e-6;
            let mut jac = vec![vec![0.0; n]; z.len()];
            for d in 0..n {
                let mut value = |offset: f64| {
                    a.q_mut().copy_from_slice(&q0);
                    a.q_mut()[d] += offset;
                    update_all(&with, &mut a);
                    a.coordinate_value(&with, id).to_vec()
                };
                let (plus, minus) = (value(h), value(-h));
                for (row, (p, m)) in jac.iter_mut().zip(plus.iter().zip(&minus)) {
                    row[d] = (p - m) / (2.0 * h);
                }
            }
            let qd = a.qd().to_vec();
            let zd: Vec<f64> = jac.iter().map(|row| row.iter().zip(&qd).map(|(j, v)| j * v).sum()).collect();
            let f = law(&z, &zd);
            for d in 0..n {
                let expected: f64 = -jac.iter().zip(&f).map(|(row, f)| row[d] * f).sum::<f64>();
                assert!(
                    (tau[d] - expected).abs() < 1e-6 * (1.0 + expected.abs()),
                    "case {case} on {coord}, seed {seed}, dof {d}: τ {} vs −JᵀF {expected}",
                    tau[d]
                );
            }
        }
        assert!(coord != "j2 q" || gated == [true, true], "case {case}: the ramp was not crossed");
    }
}

/// Every spring's stored energy is its documented closed form (`component.rs`) of the
/// coordinate's value: the potential with the spring − without it, same state. The dynamics
/// tests see only energy differences and gradients, not a constant offset, which the daemon's
/// energy bound and the reported energy would carry.
#[test]
fn spring_energies_are_their_closed_forms() {
    type Stored = Box<dyn Fn(&[f64]) -> f64>;
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let cases: Vec<(&str, Component, Stored)> = vec![
        (
            "p2 to cart",
            Component::linear_spring("p2 to cart", 3.0),
            Box::new(|z: &[f64]| 1.5 * z.iter().map(|x| x * x).sum::<f64>()),
        ),
        (
            "p2 yz",
            Component::linear_spring("p2 yz", 2.0),
            Box::new(|z: &[f64]| z.iter().map(|x| x * x).sum::<f64>()),
        ),
        (
            "p2 to cart",
            Component::tanh_spring("p2 to cart", 20.0, 0.05),
            Box::new(move |z: &[f64]| 20.0 * 0.05 * 0.05 * (norm(z) / 0.05).cosh().ln()),
        ),
        (
            "p2 to cart",
            // σ = 0.5 m, as wide as the random states' stretch, so the bump is not ≈ 0 there;
            // the constructor takes the peak force: k = F_max·√e / σ, E = kσ²(1 − g)
            Component::gaussian_spring("p2 to cart", 2.0, 0.5),
            Box::new(move |z: &[f64]| 2.0 * 0.5f64.exp() / 0.5 * 0.25 * (1.0 - (-norm(z).powi(2) / 0.5).exp())),
        ),
        (
            "p2 to cart",
            // repelling (k < 0): E = −kσ² g
            Component::gaussian_spring("p2 to cart", -2.0, 0.5),
            Box::new(move |z: &[f64]| 2.0 * 0.5f64.exp() / 0.5 * 0.25 * (-norm(z).powi(2) / 0.5).exp()),
        ),
        (
            "j2 q",
            Component::relu_spring("j2 q", 5.0, false),
            Box::new(|z: &[f64]| 2.5 * z[0].max(0.0).powi(2)),
        ),
        (
            "j2 q",
            Component::relu_spring("j2 q", 5.0, true),
            Box::new(|z: &[f64]| 2.5 * z[0].min(0.0).powi(2)),
        ),
        // elementwise one-sided on a 3-D coordinate (no loop of its own)
        (
            "p2 to cart",
            Component::relu_spring("p2 to cart", 5.0, false),
            Box::new(|z: &[f64]| 2.5 * z.iter().map(|x| x.max(0.0).powi(2)).sum::<f64>()),
        ),
        // a compensator alone (no point mass of its own to fold into): E = m gᵀz, g = −9.81 ẑ
        (
            "pc",
            Component::gravity_compensator("pc", 0.3),
            Box::new(|z: &[f64]| 0.3 * -9.81 * z[2]),
        ),
    ];
    for (case, (coord, spring, closed_form)) in cases.into_iter().enumerate() {
        let (with, without) = with_and_without("spring", spring);
        let id = with.coordinate_id(coord).unwrap();
        for seed in 1..5 {
            let (mut a, mut b) = (Data::new(&with), Data::new(&without));
            random_state(&with, &mut a, seed);
            random_state(&without, &mut b, seed);
            let stored = energy(&with, &mut a).potential - energy(&without, &mut b).potential;
            let expected = closed_form(a.coordinate_value(&with, id));
            assert!(
                (stored - expected).abs() < 1e-9 * (1.0 + expected.abs()),
                "case {case} on {coord}, seed {seed}: E {stored} vs {expected}"
            );
            // and its force: τ = −∂E/∂q of the closed form (central differences)
            let tau: Vec<f64> = a
                .generalized_forces()
                .iter()
                .zip(b.generalized_forces())
                .map(|(x, y)| x - y)
                .collect();
            let q0 = a.q().to_vec();
            let h = 1e-6;
            for (d, tau_d) in tau.iter().enumerate() {
                let mut at = |offset: f64| {
                    a.q_mut().copy_from_slice(&q0);
                    a.q_mut()[d] += offset;
                    update_all(&with, &mut a);
                    closed_form(a.coordinate_value(&with, id))
                };
                let gradient = (at(h) - at(-h)) / (2.0 * h);
                assert!(
                    (tau_d + gradient).abs() < 1e-5 * (1.0 + gradient.abs()),
                    "case {case} on {coord}, seed {seed}, dof {d}: τ {tau_d} vs −∂E/∂q {}",
                    -gradient
                );
            }
        }
    }
}

/// A free rigid body (three revolute joints meeting at its centre, no gravity torque on an
/// inertia) follows Euler's equations: its world angular momentum I·ω stays constant. The
/// gyroscopic term ω × Iω does no work, so the energy tests cannot see its sign.
#[test]
fn a_free_rigid_body_keeps_its_angular_momentum() {
    let mut m = Mechanism::new("gimbal", "world");
    for f in ["a", "b", "body"] {
        m.add_frame(f);
    }
    m.add_joint("rx", Joint::new("world", "a", JointKind::revolute(Vec3::x())));
    m.add_joint("ry", Joint::new("a", "b", JointKind::revolute(Vec3::y())));
    m.add_joint("rz", Joint::new("b", "body", JointKind::revolute(Vec3::z())));
    m.add_coordinate("w", Coordinate::frame_angular_velocity("body"));
    let body_inertia = Mat3::new(0.01, 0.002, 0.0, 0.002, 0.02, 0.001, 0.0, 0.001, 0.03);
    m.add_component("inertia", Component::inertia("w", body_inertia));
    let model = System::virtual_only("g", m).compile_with(settings(Integrator::Rk4, 1e-4)).unwrap();
    let body = model.frame_id("body").unwrap();
    let mut data = Data::new(&model);
    data.q_mut().copy_from_slice(&[0.2, 0.3, -0.1]);
    data.qd_mut().copy_from_slice(&[1.0, -0.7, 2.5]);
    let momentum = |data: &mut Data| {
        update_all(&model, data);
        let (rotation, _) = data.frame_pose(body);
        let (omega, _) = data.frame_twist(body);
        rotation * body_inertia * rotation.transpose() * omega
    };
    let start = momentum(&mut data);
    let mut turned = 0.0f64;
    for _ in 0..3000 {
        step(&model, &mut data).unwrap();
        turned = turned.max(data.q()[2].abs());
    }
    let end = momentum(&mut data);
    assert!(turned > 0.5, "the body turned only {turned} rad");
    assert!((end - start).norm() < 1e-8 * start.norm(), "L {start:?} → {end:?}");
}

#[test]
fn pendulum_small_oscillation_period() {
    let (length, g) = (0.5, 9.81);
    let model = System::virtual_only("p", pendulum(length, 2.0))
        .compile_with(settings(Integrator::Rk4, 1e-4))
        .unwrap();
    let mut data = Data::new(&model);
    data.q_mut()[0] = 1e-3;
    let period = zero_crossing_period(&model, &mut data, 0, 6.0);
    let expected = 2.0 * std::f64::consts::PI * (length / g).sqrt();
    assert!((period - expected).abs() < 1e-5 * expected, "T = {period}, expected {expected}");
}

#[test]
fn mass_spring_frequency() {
    let (mass, stiffness) = (0.3, 12.0);
    let mut m = Mechanism::new("mass-spring", "world");
    m.add_frame("body");
    m.add_joint("slide", Joint::new("world", "body", JointKind::prismatic(Vec3::new(1.0, 1.0, 0.0))));
    m.add_coordinate("x", Coordinate::frame_origin("body"));
    m.add_coordinate("rest", Coordinate::constant_vec3(Vec3::zeros()));
    m.add_coordinate("stretch", Coordinate::difference("x", "rest"));
    m.add_component("mass", Component::point_mass("x", mass));
    m.add_component("spring", Component::linear_spring("stretch", stiffness));
    m.add_gravity_compensation();
    for integrator in [Integrator::Rk4, Integrator::SemiImplicitEuler] {
        let model = System::virtual_only("ms", m.clone())
            .compile_with(settings(integrator, 2e-5))
            .unwrap();
        let mut data = Data::new(&model);
        data.q_mut()[0] = 0.01;
        let period = zero_crossing_period(&model, &mut data, 0, 4.5);
        let expected = 2.0 * std::f64::consts::PI * (mass / stiffness).sqrt();
        assert!(
            (period - expected).abs() < 1e-5 * expected,
            "{integrator:?}: T = {period}, expected {expected}"
        );
    }
}

#[test]
fn rail_joint_uses_the_thesis_scaling() {
    let spline = CubicSpline::new(&[
        Vec3::new(0.011, -0.010, 0.442),
        Vec3::new(0.011, -0.075, 0.410),
        Vec3::new(0.011, -0.065, 0.320),
        Vec3::new(0.011, -0.0275, 0.280),
        Vec3::new(0.011, -0.010, 0.340),
    ])
    .unwrap();
    let JointKind::Rail { scaling, .. } = JointKind::rail(spline.clone()) else {
        unreachable!()
    };
    assert!((scaling - 0.072683).abs() < 5e-7, "scaling {scaling}");
    let mut m = Mechanism::new("rail", "world");
    m.add_frame("cart");
    m.add_joint("RailJoint", Joint::new("world", "cart", JointKind::rail(spline)));
    m.add_coordinate("cart position", Coordinate::frame_origin("cart"));
    m.add_component("CartInertance", Component::linear_inerter("cart position", 1.0));
    let model = System::virtual_only("r", m).compile().unwrap();
    let mut data = Data::new(&model);
    data.q_mut()[0] = 0.25;
    update_all(&model, &mut data);
    let p = data.frame_pose(model.frame_id("cart").unwrap()).1;
    // grasp-controllers.md §5.1: s = 0.25 → (y, z) = (−0.0175, 0.2978).
    assert!((p.y + 0.0175).abs() < 6e-5 && (p.z - 0.2978).abs() < 6e-5, "{p:?}");
}

/// A tree with several branches of different depths, and an inerter across two branches so
/// that the mass matrix has off-tree fill.
fn branched_tree(cross_branch_inerter: bool) -> Mechanism {
    let mut m = Mechanism::new("tree", "world");
    let axes = [Vec3::x(), Vec3::y(), Vec3::z(), Vec3::new(1.0, 1.0, 0.0), Vec3::new(0.0, 1.0, 1.0)];
    let mut count = 0;
    for branch in 0..4 {
        let mut parent = "world".to_string();
        for depth in 0..(2 + branch) {
            let name = format!("b{branch}_{depth}");
            m.add_frame(name.clone());
            let kind = if (branch + depth) % 4 == 3 {
                JointKind::prismatic(axes[(branch + depth) % 5])
            } else {
                JointKind::revolute(axes[(branch * 2 + depth) % 5])
            };
            m.add_joint(
                format!("j{name}"),
                Joint::new(parent.clone(), name.clone(), kind).with_origin(Pose::from_xyz_rpy(
                    [0.02 * branch as f64, 0.1, 0.05],
                    [0.3, -0.2, 0.1 * depth as f64],
                )),
            );
            m.add_coordinate(
                format!("{name}_com"),
                Coordinate::frame_point(name.clone(), Vec3::new(0.01, 0.02, 0.08)),
            );
            m.add_component(
                format!("{name}_mass"),
                Component::point_mass(format!("{name}_com"), 0.1 + 0.05 * depth as f64),
            );
            m.add_coordinate(format!("{name}_w"), Coordinate::frame_angular_velocity(name.clone()));
            m.add_component(
                format!("{name}_inertia"),
                Component::inertia(format!("{name}_w"), Mat3::from_diagonal(&Vec3::new(1e-3, 2e-3, 1.5e-3))),
            );
            parent = name;
            count += 1;
        }
    }
    assert_eq!(count, 14);
    if cross_branch_inerter {
        m.add_coordinate("across", Coordinate::difference("b1_2_com", "b3_4_com"));
        m.add_component("across inerter", Component::linear_inerter("across", 0.3));
    }
    m
}

#[test]
fn sparse_factorisation_equals_dense() {
    for cross in [false, true] {
        let mech = branched_tree(cross);
        let sparse = System::virtual_only("s", mech.clone()).compile().unwrap();
        let dense = System::virtual_only("d", mech)
            .compile_with(Settings {
                solver: MassSolver::Dense,
                ..Default::default()
            })
            .unwrap();
        let (nnz, factor_nnz) = sparse.mass_matrix_nnz();
        let nv = sparse.n_virtual_dof();
        if !cross {
            // Children eliminated before ancestors: no fill-in.
            assert_eq!(factor_nnz, nnz - nv, "fill-in in a pure tree");
            assert!(nnz < nv * (nv + 1) / 2, "tree pattern should be sparse");
        }
        for seed in 1..6 {
            let mut ds = Data::new(&sparse);
            let mut dd = Data::new(&dense);
            random_state(&sparse, &mut ds, seed);
            random_state(&dense, &mut dd, seed);
            forward_dynamics(&sparse, &mut ds).unwrap();
            forward_dynamics(&dense, &mut dd).unwrap();
            let scale = dd.qdd_virtual().iter().map(|v| v.abs()).fold(1.0, f64::max);
            for (a, b) in ds.qdd_virtual().iter().zip(dd.qdd_virtual()) {
                assert!((a - b).abs() < 1e-10 * scale, "sparse {a} vs dense {b}");
            }
            // M is symmetric positive definite, and M q̈ = τ.
            let mut m = vec![0.0; nv * nv];
            dense_mass_matrix(&sparse, &ds, &mut m);
            for i in 0..nv {
                for j in 0..nv {
                    assert_eq!(m[i * nv + j], m[j * nv + i]);
                }
                let row: f64 = (0..nv).map(|j| m[i * nv + j] * ds.qdd_virtual()[j]).sum();
                assert!((row - ds.generalized_forces()[i]).abs() < 1e-9 * (1.0 + row.abs()));
            }
            let mut l = m.clone();
            assert!(vm_core::sparse::dense_cholesky(&mut l, nv).is_ok(), "M not positive definite");
        }
    }
}

/// The step evaluates only what its components need (the per-kind loops, Jacobians only where
/// an inertance needs them) and must accelerate as the full evaluation does: here also an
/// inerter on a coordinate computed from two others, whose Jacobians the step must compute
/// although no inertance acts on them directly (a mutation run found this unchecked).
#[test]
fn the_step_accelerates_as_the_full_evaluation() {
    let dt = 1e-4;
    let mut tree = branched_tree(false);
    // points no other component uses: only the inerter on their difference needs their Jacobians
    tree.add_coordinate("tip a", Coordinate::frame_point("b1_2", Vec3::new(0.05, 0.0, 0.1)));
    tree.add_coordinate("tip b", Coordinate::frame_point("b3_4", Vec3::new(0.0, -0.04, 0.12)));
    tree.add_coordinate("tips", Coordinate::difference("tip a", "tip b"));
    tree.add_component("tips inerter", Component::linear_inerter("tips", 0.3));
    // and on coordinates computed from one other each: a norm, a slice, a rotation, a distance
    for (k, frame) in ["b0_1", "b2_3", "b1_1", "b3_2"].into_iter().enumerate() {
        tree.add_coordinate(
            format!("spot {k}"),
            Coordinate::frame_point(frame, Vec3::new(0.03, 0.02 * k as f64, 0.1)),
        );
    }
    tree.add_coordinate("spot norm", Coordinate::norm("spot 0"));
    tree.add_coordinate("spot slice", Coordinate::slice("spot 1", &[0, 2]));
    tree.add_coordinate("spot rotated", Coordinate::rotated("spot 2", "b0_0"));
    tree.add_coordinate(
        "spot clearance",
        Coordinate::shape_distance("spot 3", Shape::ball(0.05), Pose::from_xyz_rpy([0.1, 0.3, 0.2], [0.0; 3])),
    );
    for name in ["spot norm", "spot slice", "spot rotated", "spot clearance"] {
        tree.add_component(format!("{name} inerter"), Component::linear_inerter(name, 0.2));
    }
    let model = System::virtual_only("t", tree)
        .compile_with(settings(Integrator::ExplicitEuler, dt))
        .unwrap();
    for seed in 1..4 {
        let mut full = Data::new(&model);
        let mut stepped = Data::new(&model);
        random_state(&model, &mut full, seed);
        random_state(&model, &mut stepped, seed);
        // the full evaluation: every coordinate and Jacobian at this state, then the dynamics
        // (`forward_dynamics` itself evaluates what the step does)
        update_all(&model, &mut full);
        forward_dynamics(&model, &mut full).unwrap();
        let qd_before = stepped.qd().to_vec();
        step(&model, &mut stepped).unwrap();
        let scale = full.qdd_virtual().iter().map(|v| v.abs()).fold(1.0, f64::max);
        for (i, reference) in full.qdd_virtual().iter().enumerate() {
            // explicit Euler: q̇ ← q̇ + dt·q̈(start)
            let from_step = (stepped.qd()[i] - qd_before[i]) / dt;
            assert!(
                (from_step - reference).abs() < 1e-9 * scale,
                "seed {seed}, dof {i}: step {from_step} vs full {reference}"
            );
        }
    }
}

/// `generalized_forces` alone (no solve) writes the forces of every component: −k·q for a
/// spring on a joint and −m·g·(lever) for a mass, as `forward_dynamics` leaves them.
#[test]
fn generalized_forces_alone_are_the_forces_of_forward_dynamics() {
    let mut m = pendulum(0.4, 1.5);
    m.add_coordinate("hinge q", Coordinate::joint_subspace("hinge"));
    m.add_component("spring", Component::linear_spring("hinge q", 2.0));
    let model = System::virtual_only("p", m).compile().unwrap();
    let (mut alone, mut full) = (Data::new(&model), Data::new(&model));
    for data in [&mut alone, &mut full] {
        data.q_mut()[0] = 0.3;
        data.qd_mut()[0] = 0.0;
    }
    // "coordinates must be current": the kinematics and every coordinate, then the forces
    update_all(&model, &mut alone);
    generalized_forces(&model, &mut alone);
    forward_dynamics(&model, &mut full).unwrap();
    assert_eq!(alone.generalized_forces(), full.generalized_forces());
    // the spring and the bob's weight (g = 9.81 m/s² along −z; the bob 0.4 m below the axis)
    let expected = -2.0 * 0.3 - 1.5 * 9.81 * 0.4 * 0.3f64.sin();
    assert!(
        (alone.generalized_forces()[0] - expected).abs() < 1e-9,
        "{} vs {expected}",
        alone.generalized_forces()[0]
    );
}

#[test]
fn explicit_euler_updates_position_with_the_old_velocity() {
    let model = System::virtual_only("p", pendulum(0.4, 1.0))
        .compile_with(settings(Integrator::ExplicitEuler, 0.01))
        .unwrap();
    let mut data = Data::new(&model);
    data.q_mut()[0] = 0.3;
    data.qd_mut()[0] = -0.7;
    forward_dynamics(&model, &mut data).unwrap();
    let qdd = data.qdd_virtual()[0];
    step(&model, &mut data).unwrap();
    assert_eq!(data.q()[0], 0.3 + (-0.7) * 0.01);
    assert_eq!(data.qd()[0], -0.7 + qdd * 0.01);
    assert!((data.time() - 0.01).abs() < 1e-15);

    let model = System::virtual_only("p", pendulum(0.4, 1.0))
        .compile_with(settings(Integrator::SemiImplicitEuler, 0.01))
        .unwrap();
    let mut data = Data::new(&model);
    data.q_mut()[0] = 0.3;
    data.qd_mut()[0] = -0.7;
    step(&model, &mut data).unwrap();
    let qd1 = -0.7 + qdd * 0.01;
    assert_eq!(data.qd()[0], qd1);
    assert_eq!(data.q()[0], 0.3 + qd1 * 0.01);
}

#[test]
fn semi_implicit_euler_keeps_the_energy_of_an_oscillator_bounded_where_explicit_euler_grows() {
    let run = |integrator| {
        let model = System::virtual_only("p", pendulum(0.5, 1.0))
            .compile_with(settings(integrator, 0.005))
            .unwrap();
        let mut data = Data::new(&model);
        data.q_mut()[0] = 0.2;
        let e0 = energy(&model, &mut data).total();
        let mut worst: f64 = 0.0;
        for _ in 0..4000 {
            step(&model, &mut data).unwrap();
            worst = worst.max((energy(&model, &mut data).total() - e0).abs());
        }
        worst / e0.abs()
    };
    let symplectic = run(Integrator::SemiImplicitEuler);
    let explicit = run(Integrator::ExplicitEuler);
    assert!(symplectic < 0.02, "semi-implicit drift {symplectic}");
    assert!(explicit > 10.0 * symplectic, "explicit {explicit} vs semi-implicit {symplectic}");
}

#[test]
fn control_step_runs_fixed_substeps_and_couples_the_robot() {
    // Robot: one revolute joint; virtual: the same joint with a mass; a system-level spring
    // pulls the virtual joint toward the measured one.
    let mut robot_mech = Mechanism::new("robot", "world");
    robot_mech.add_frame("link");
    robot_mech.add_joint("hinge", Joint::new("world", "link", JointKind::revolute(Vec3::x())));
    robot_mech.add_coordinate("q", Coordinate::joint_subspace("hinge"));
    let mut virtual_mech = pendulum(0.3, 0.5);
    virtual_mech.add_coordinate("q", Coordinate::joint_subspace("hinge"));
    virtual_mech.add_gravity_compensation();
    let mut system = System::new("coupled", robot_mech, virtual_mech);
    system.add_coordinate("error", Coordinate::difference(robot("q"), virtual_mechanism("q")));
    system.add_component("coupling", Component::linear_spring("error", 2.0));
    system.add_component("coupling damper", Component::linear_damper("error", 0.3));
    let model = system
        .compile_with(Settings {
            substeps: 7,
            dt: 1e-3,
            ..Default::default()
        })
        .unwrap();
    let mut data = Data::new(&model);
    let mut times = Vec::new();
    let torque = control_step_with(&model, &mut data, 2.0, &[0.4], &[0.0], |_, t| times.push(t))
        .unwrap()
        .to_vec();
    assert_eq!(times.len(), 7);
    for (j, t) in times.iter().enumerate() {
        assert!((t - (2.0 + j as f64 * 1e-3)).abs() < 1e-12);
    }
    assert!((data.time() - 2.007).abs() < 1e-12);
    // The virtual joint moved toward the robot's 0.4 rad, and the robot feels the reaction.
    let qv = data.q()[1];
    assert!(qv > 0.0 && qv < 0.4, "virtual q {qv}");
    assert!(torque[0] < 0.0, "the spring pulls the robot toward the virtual joint: {torque:?}");
    // Converges when held long enough.
    for k in 0..3000 {
        control_step(&model, &mut data, 2.007 + k as f64 * 0.007, &[0.4], &[0.0]).unwrap();
    }
    assert!((data.q()[1] - 0.4).abs() < 1e-3, "virtual q {}", data.q()[1]);
}

#[test]
fn handles_change_constants_gains_and_shapes_in_place() {
    let mut m = pendulum(0.5, 1.0);
    m.add_coordinate("q", Coordinate::joint_subspace("hinge"));
    m.add_coordinate("target", Coordinate::constant(0.0));
    m.add_coordinate("error", Coordinate::difference("q", "target"));
    m.add_component("spring", Component::linear_spring("error", 0.0));
    m.add_coordinate("distance", Coordinate::shape_distance("bob", Shape::ball(0.1), Pose::IDENTITY));
    m.add_component("barrier", Component::relu_spring("distance", 1.0, true));
    m.add_gravity_compensation();
    let model = System::virtual_only("h", m).compile().unwrap();
    let mut data = Data::new(&model);
    let target = model.constant_handle("target").unwrap();
    let gain = model.gain_handle("spring").unwrap();
    let shape = model.shape_handle("distance").unwrap();
    data.set_constant_scalar(target, 0.3).unwrap();
    data.set_gain(gain, 4.0).unwrap();
    forward_dynamics(&model, &mut data).unwrap();
    // τ = −k (q − target) = 1.2 at q = 0, and the ball (r = 0.1 at the origin) is 0.4 m away.
    assert!((data.generalized_forces()[0] - 1.2).abs() < 1e-12);
    let distance = model.coordinate_id("distance").unwrap();
    assert!((data.coordinate_value(&model, distance)[0] - 0.4).abs() < 1e-12);
    data.set_shape_pose(shape, Pose::from_translation(Vec3::new(0.0, 0.0, -0.45)))
        .unwrap();
    data.set_shape_size(shape, ShapeSize::Ball { radius: 0.2 }).unwrap();
    forward_dynamics(&model, &mut data).unwrap();
    assert!((data.coordinate_value(&model, distance)[0] + 0.15).abs() < 1e-12);
    assert!((data.energy().potential - 0.5 * 0.15f64.powi(2) - 0.5 * 4.0 * 0.09).abs() < 1e-12);
}

#[test]
fn joint_origin_and_damper_bound_handles() {
    let mut m = Mechanism::new("slider", "world");
    m.add_frame("base");
    m.add_frame("body");
    m.add_joint(
        "mount",
        Joint::new("world", "base", JointKind::Rigid).with_translation(Vec3::new(0.0, 0.0, 0.1)),
    );
    m.add_joint("slide", Joint::new("base", "body", JointKind::prismatic(Vec3::x())));
    m.add_coordinate("x", Coordinate::frame_origin("body"));
    m.add_coordinate("s", Coordinate::joint_subspace("slide"));
    m.add_component("mass", Component::point_mass("x", 1.0));
    m.add_component("gated", Component::rectified_damper("s", 2.0, (0.0, 1.0), false, false));
    m.add_gravity_compensation();
    let model = System::virtual_only("h", m).compile().unwrap();
    let mut data = Data::new(&model);
    let mount = model.joint_origin_handle("mount").unwrap();
    data.set_joint_origin(mount, Pose::from_translation(Vec3::new(0.2, 0.0, 0.3)))
        .unwrap();
    data.q_mut()[0] = 0.5;
    data.qd_mut()[0] = 1.0;
    forward_dynamics(&model, &mut data).unwrap();
    let x = model.coordinate_id("x").unwrap();
    assert_eq!(data.coordinate_value(&model, x), &[0.7, 0.0, 0.3]);
    // Gate at s = 0.5 over (0, 1): half damping, F = 1.0·1.0, P = 1.0.
    assert!((data.energy().dissipated_power - 1.0).abs() < 1e-12);
    let bounds = model.bounds_handle("gated").unwrap();
    data.set_bounds(bounds, 0.0, 0.25).unwrap();
    forward_dynamics(&model, &mut data).unwrap();
    assert!((data.energy().dissipated_power - 2.0).abs() < 1e-12);
    assert!(data.set_bounds(bounds, 1.0, 0.5).is_err());
    assert!(model.bounds_handle("mass").is_err());
}

/// The reverse force pass equals −∂E/∂q: at q̇ = 0 every force is conservative (springs and
/// weights), so the generalized forces must match central differences of the stored energy.
/// Springs sit on every composite coordinate type, so each step of the pass is exercised.
#[test]
fn generalized_forces_are_the_energy_gradient() {
    let mut m = conservative_mechanism_with_deadzone();
    m.add_coordinate("p1 in l2", Coordinate::rotated("p1", "l2"));
    m.add_coordinate("p1 in l2 yz", Coordinate::slice("p1 in l2", &[1, 2]));
    m.add_coordinate("stacked", Coordinate::stack("p1 in l2 yz", "slide q"));
    m.add_coordinate("summed", Coordinate::sum("p1", "p2"));
    m.add_coordinate("summed norm", Coordinate::norm("summed"));
    m.add_component(
        "rotated spring",
        Component::linear_spring("p1 in l2", Gain::Diagonal(Vec3::new(3.0, 1.0, 2.0))),
    );
    m.add_component("stack spring", Component::linear_spring("stacked", 4.0));
    // a stack whose second part has more than one row (the reverse pass's offsets into it)
    m.add_coordinate("stacked after", Coordinate::stack("slide q", "p1 in l2 yz"));
    m.add_component(
        "stack after spring",
        Component::linear_spring("stacked after", Gain::Diagonal(Vec3::new(1.5, 3.0, 0.5))),
    );
    m.add_component("norm spring", Component::linear_spring("summed norm", 2.5));
    for (i, shape) in [
        Shape::ball(0.3),
        Shape::cylinder(0.2, 0.3),
        Shape::cuboid(Vec3::new(0.2, 0.25, 0.3)),
        Shape::capsule_y(0.15, 0.2),
    ]
    .into_iter()
    .enumerate()
    {
        let d = format!("barrier {i}");
        m.add_coordinate(
            d.clone(),
            Coordinate::shape_distance("p2", shape, Pose::from_xyz_rpy([0.05, 0.1, -0.2], [0.3, 0.1, -0.2])),
        );
        m.add_component(format!("{d} spring"), Component::relu_spring(d.clone(), 50.0, true));
        m.add_component(format!("{d} pull"), Component::tanh_spring(d, 3.0, 0.1));
    }
    let model = System::virtual_only("g", m).compile().unwrap();
    for seed in 1..6 {
        let mut data = Data::new(&model);
        random_state(&model, &mut data, seed);
        data.qd_mut().fill(0.0);
        forward_dynamics(&model, &mut data).unwrap();
        let tau = data.generalized_forces().to_vec();
        let q0 = data.q().to_vec();
        let h = 1e-6;
        for (d, tau_d) in tau.iter().enumerate() {
            let mut e = [0.0; 2];
            for (k, sign) in [1.0, -1.0].into_iter().enumerate() {
                data.q_mut().copy_from_slice(&q0);
                data.q_mut()[d] += sign * h;
                e[k] = energy(&model, &mut data).potential;
            }
            let gradient = (e[0] - e[1]) / (2.0 * h);
            assert!(
                (tau_d + gradient).abs() < 1e-5 * (1.0 + gradient.abs()),
                "seed {seed}, dof {d}: τ {tau_d} vs −∂E/∂q {}",
                -gradient
            );
        }
    }
}

#[test]
fn compensated_point_masses_feel_no_gravity() {
    let mut m = pendulum(0.5, 2.0);
    m.add_gravity_compensation();
    let model = System::virtual_only("weightless", m).compile().unwrap();
    let mut data = Data::new(&model);
    data.q_mut()[0] = 0.7;
    forward_dynamics(&model, &mut data).unwrap();
    assert_eq!(data.generalized_forces()[0], 0.0);
    assert_eq!(data.energy().potential, 0.0);
    for _ in 0..1000 {
        step(&model, &mut data).unwrap();
    }
    assert_eq!(data.q()[0], 0.7, "a compensated pendulum stays where it is");
    // Without compensation it swings.
    let model = System::virtual_only("heavy", pendulum(0.5, 2.0)).compile().unwrap();
    let mut data = Data::new(&model);
    data.q_mut()[0] = 0.7;
    step(&model, &mut data).unwrap();
    assert!(data.qd()[0] < 0.0);
}

#[test]
fn deadzone_bounds_move_with_their_constants() {
    let mut m = pendulum(0.5, 1.0);
    m.add_coordinate("q", Coordinate::joint_subspace("hinge"));
    m.add_deadzone_springs(3.0, (-0.2, 0.4), "q");
    m.add_gravity_compensation();
    let model = System::virtual_only("dz", m).compile().unwrap();
    let mut data = Data::new(&model);
    data.q_mut()[0] = 0.5;
    forward_dynamics(&model, &mut data).unwrap();
    assert!((data.generalized_forces()[0] + 3.0 * 0.1).abs() < 1e-12);
    assert!((data.energy().potential - 0.5 * 3.0 * 0.01).abs() < 1e-12);
    let upper = model.constant_handle("ub_q").unwrap();
    data.set_constant_scalar(upper, 0.45).unwrap();
    forward_dynamics(&model, &mut data).unwrap();
    assert!((data.generalized_forces()[0] + 3.0 * 0.05).abs() < 1e-12);
    data.q_mut()[0] = -0.3;
    forward_dynamics(&model, &mut data).unwrap();
    assert!((data.generalized_forces()[0] - 3.0 * 0.1).abs() < 1e-12);
    data.q_mut()[0] = 0.0;
    forward_dynamics(&model, &mut data).unwrap();
    assert_eq!(data.generalized_forces()[0], 0.0);
}

/// `System::scale_impedance(s)` (every virtual component and every system-level component
/// that does not read the robot, through `Component::scaled`): the virtual mechanism's free
/// motion is the same (every force and every inertance scale together, gravity included), so
/// with its coupling scaled by hand the forces on the robot scale by s; a coupling (a
/// system-level component on a coordinate that reads the robot) keeps its value whether it was
/// added before or after the scaling. Would catch a component kind left unscaled (its force
/// would no longer match the scaled inertances: the motion changes), a width/bound scaled by
/// mistake, a system-level virtual spring left unscaled, or a coupling scaled.
#[test]
fn scaled_impedance_keeps_free_motion_and_scales_forces() {
    let build = |s: Option<f64>, coupling: f64, couple_first: bool| {
        let mut vm = conservative_mechanism_with_deadzone();
        add_dampers(&mut vm);
        vm.add_coordinate("j1 q", Coordinate::joint_subspace("j1"));
        // a compensated mass (folded into a weightless one) next to the uncompensated ones
        vm.add_coordinate("p1 again", Coordinate::frame_point("l1", Vec3::new(0.0, 0.02, -0.1)));
        vm.add_component("m3", Component::point_mass("p1 again", 0.3));
        vm.add_component("m3 comp", Component::gravity_compensator("p1 again", 0.3));
        let mut robot_mech = Mechanism::new("robot", "world");
        robot_mech.add_frame("link");
        robot_mech.add_joint("j1", Joint::new("world", "link", JointKind::revolute(Vec3::x())));
        robot_mech.add_coordinate("q", Coordinate::joint_subspace("j1"));
        let mut system = System::new("scaled", robot_mech, vm);
        // a system-level spring on the virtual mechanism alone: part of the mechanism
        system.add_coordinate("virtual j1", Coordinate::slice(virtual_mechanism("j1 q"), &[0]));
        system.add_component("virtual spring", Component::linear_spring("virtual j1", 0.7));
        let couple = |system: &mut System| {
            system.add_coordinate("error", Coordinate::difference(robot("q"), virtual_mechanism("j1 q")));
            system.add_component("coupling", Component::linear_spring("error", coupling));
            system.add_component("coupling damper", Component::linear_damper("error", 0.15 * coupling));
            // a coupling through a system-level coordinate that reads a robot joint itself
            // (not through another coordinate's name): a coupling too, never scaled
            system.add_coordinate("robot j1", Coordinate::joint_subspace(robot("j1")));
            system.add_coordinate("error via joint", Coordinate::difference("robot j1", virtual_mechanism("j1 q")));
            system.add_component("coupling via joint", Component::linear_spring("error via joint", 0.5 * coupling));
            // and one that reads a robot frame itself
            system.add_coordinate("robot tip", Coordinate::frame_point(robot("link"), Vec3::new(0.0, 0.0, -0.3)));
            system.add_coordinate("error via frame", Coordinate::difference("robot tip", virtual_mechanism("p1")));
            system.add_component("coupling via frame", Component::linear_spring("error via frame", 0.3 * coupling));
        };
        if couple_first {
            couple(&mut system);
        }
        if let Some(s) = s {
            system.scale_impedance(s);
        }
        if !couple_first {
            couple(&mut system);
        }
        system.compile_with(settings(Integrator::Rk4, 1e-4)).unwrap()
    };
    let reference = build(None, 2.0, true);
    for s in [1000.0, 0.37] {
        // the whole system × s: the mechanism by scale_impedance, its coupling by hand
        let scaled = build(Some(s), 2.0 * s, false);
        // a coupling present when scaling keeps its value, as one added afterwards
        let (coupled_first, coupled_after) = (build(Some(s), 2.0, true), build(Some(s), 2.0, false));
        let (mut a, mut b) = (Data::new(&reference), Data::new(&scaled));
        let (mut c1, mut c2) = (Data::new(&coupled_first), Data::new(&coupled_after));
        random_state(&reference, &mut a, 7);
        random_state(&scaled, &mut b, 7);
        random_state(&coupled_first, &mut c1, 7);
        random_state(&coupled_after, &mut c2, 7);
        let mut checked = 0;
        for k in 0..300 {
            let ta = control_step(&reference, &mut a, k as f64 * 1e-4, &[0.3], &[-0.5]).unwrap().to_vec();
            let tb = control_step(&scaled, &mut b, k as f64 * 1e-4, &[0.3], &[-0.5]).unwrap().to_vec();
            let t1 = control_step(&coupled_first, &mut c1, k as f64 * 1e-4, &[0.3], &[-0.5])
                .unwrap()
                .to_vec();
            let t2 = control_step(&coupled_after, &mut c2, k as f64 * 1e-4, &[0.3], &[-0.5])
                .unwrap()
                .to_vec();
            assert_eq!(t1, t2, "step {k}: a coupling declared before the scaling was scaled");
            assert_eq!(c1.q(), c2.q());
            // the robot's torque scales by s
            assert!(
                (tb[0] - s * ta[0]).abs() <= 1e-9 * s * ta[0].abs().max(1.0),
                "step {k}: {} vs {s}·{}",
                tb[0],
                ta[0]
            );
            assert!((b.energy().total() - s * a.energy().total()).abs() <= 1e-9 * s * a.energy().total().abs().max(1.0));
            // the virtual motion is the same
            for (x, y) in a.q().iter().zip(b.q()).chain(a.qd().iter().zip(b.qd())) {
                assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "step {k}: {x} vs {y}");
                checked += 1;
            }
        }
        assert!(checked > 1000);
        // and it moved: the check is not of a mechanism at rest
        assert!((a.q()[1] - Data::new(&reference).q()[1]).abs() > 1e-3 || a.qd().iter().any(|v| v.abs() > 1e-3));
    }
    // Every kind is scaled: each component's parameters are s times the original's.
    let c = Component::rectified_damper("x", 0.2, (-0.5, 0.5), true, false).scaled(3.0);
    assert!(
        matches!(c, Component::RectifiedDamper { damping, lower, upper, .. } if (damping - 0.6).abs() < 1e-15 && lower == -0.5 && upper == 0.5)
    );
    let c = Component::tanh_spring("x", 20.0, 0.05).scaled(3.0);
    assert!(matches!(c, Component::TanhSpring { stiffness, width, .. } if stiffness == 60.0 && width == 0.05));
    let c = Component::exponential_damper("x", 0.4, 3.0).scaled(2.0);
    assert!(matches!(c, Component::ExponentialDamper { damping: Gain::Scalar(d), decay, .. } if d == 0.8 && decay == 3.0));
}
