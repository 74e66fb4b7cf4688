//! The control path does not allocate: a counting global allocator watches `step` and
//! `control_step` over ≥ 10 000 steps of a hand-sized system that uses every joint type,
//! coordinate type and component type, with each integrator and both solvers.

use vm_core::*;

include!("support/counting_allocator.rs");

#[test]
fn counting_allocator_sees_allocations() {
    // The instrument itself works: a Vec allocation is counted.
    let n = allocations_in(|| {
        let v: Vec<u64> = Vec::with_capacity(16);
        std::hint::black_box(v);
    });
    assert_eq!(n, 1);
}

fn hand() -> Mechanism {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../urdf/shadow_hand_right.urdf");
    read_urdf_file(path, &PackageDirs::default()).unwrap().mechanism
}

/// Robot: the hand. Virtual: the hand plus a rail cart, a sliding contact chain and the
/// coordinates and components of every kind; system level: joint couplings.
fn full_system() -> System {
    let robot_hand = hand();
    let mut vm = hand();
    let joints: Vec<(String, JointLimits)> = vm.joint_limits().map(|(n, l)| (n.to_owned(), l)).collect();
    for (j, limits) in &joints {
        let coord = format!("{j}_coord");
        vm.add_coordinate(coord.clone(), Coordinate::joint_subspace(j.clone()));
        vm.add_component(format!("{j}_damper"), Component::linear_damper(coord.clone(), 1e-4));
        vm.add_deadzone_springs(0.01, (limits.lower, limits.upper), &coord);
    }
    vm.add_frame("cart_frame");
    let spline = CubicSpline::new(&[
        Vec3::new(0.011, -0.010, 0.442),
        Vec3::new(0.011, -0.075, 0.410),
        Vec3::new(0.011, -0.065, 0.320),
        Vec3::new(0.011, -0.0275, 0.280),
        Vec3::new(0.011, -0.010, 0.340),
    ])
    .unwrap();
    vm.add_joint("RailJoint", Joint::new("world", "cart_frame", JointKind::rail(spline)));
    vm.add_coordinate("cart position", Coordinate::frame_origin("cart_frame"));
    vm.add_component("CartInertance", Component::linear_inerter("cart position", 1.0));
    vm.add_coordinate("CartDistance", Coordinate::joint_subspace("RailJoint"));
    vm.add_coordinate("Cart target position", Coordinate::constant(0.0));
    vm.add_coordinate(
        "Cart position error",
        Coordinate::difference("CartDistance", "Cart target position"),
    );
    vm.add_component("cart positioning spring", Component::linear_spring("Cart position error", 10.0));
    vm.add_component("CartDamper", Component::linear_damper("CartDistance", 1.0));
    // A sliding contact point on a cylinder: prismatic + revolute + offset.
    for f in ["center", "prism", "revo", "ee"] {
        vm.add_frame(f);
    }
    vm.add_joint(
        "root_joint",
        Joint::new("world", "center", JointKind::Rigid).with_translation(Vec3::new(0.011, -0.05, 0.33)),
    );
    vm.add_joint("prism_joint", Joint::new("center", "prism", JointKind::prismatic(Vec3::x())));
    vm.add_joint("revo_joint", Joint::new("prism", "revo", JointKind::revolute(Vec3::x())));
    vm.add_joint(
        "fixed_joint",
        Joint::new("revo", "ee", JointKind::Rigid).with_translation(Vec3::new(0.0, 0.0, 0.03)),
    );
    vm.add_coordinate("ee position", Coordinate::frame_origin("ee"));
    vm.add_component("ee mass", Component::point_mass("ee position", 0.01));
    vm.add_coordinate("ee w", Coordinate::frame_angular_velocity("ee"));
    vm.add_component("ee inertia", Component::inertia("ee w", Mat3::identity() * 1e-6));
    vm.add_gravity_compensation();
    let mut system = System::new("full", robot_hand, vm);
    for (j, _) in &joints {
        system.add_coordinate(
            format!("{j} diff"),
            Coordinate::difference(robot(j), virtual_mechanism(&format!("{j}_coord"))),
        );
    }
    // Robot joint coordinates for the couplings above.
    for (j, _) in &joints {
        system.robot_mut().add_coordinate(j.clone(), Coordinate::joint_subspace(j.clone()));
    }
    for (j, _) in joints.iter().take(8) {
        system.add_component(format!("{j} spring"), Component::linear_spring(format!("{j} diff"), 0.0005));
        system.add_component(format!("{j} damper"), Component::linear_damper(format!("{j} diff"), 1e-4));
    }
    let tip = virtual_mechanism("rh_fftip_mass_coord");
    system.add_coordinate("contact", Coordinate::difference(virtual_mechanism("ee position"), tip.clone()));
    system.add_component(
        "contact spring",
        Component::linear_spring("contact", Gain::Diagonal(Vec3::new(0.05, 0.06, 0.07))),
    );
    system.add_component(
        "contact damper",
        Component::linear_damper("contact", Gain::Matrix(Mat3::identity() * 0.05)),
    );
    system.add_component("contact exp", Component::exponential_damper("contact", 0.1, 161.0));
    system.add_component("contact tanh", Component::tanh_spring("contact", 0.1, 0.01));
    system.add_component("contact tanh damper", Component::tanh_damper("contact", 0.01, 0.1));
    system.add_coordinate(
        "thumb",
        Coordinate::difference(
            virtual_mechanism("rh_thtip_mass_coord"),
            virtual_mechanism("rh_ffdistal_mass_coord"),
        ),
    );
    system.add_component("thumb gauss", Component::gaussian_spring("thumb", -1.0, 0.01));
    system.add_coordinate("thumb norm", Coordinate::norm("thumb"));
    system.add_coordinate("rest", Coordinate::constant(0.02));
    system.add_coordinate("thumb stretch", Coordinate::difference("thumb norm", "rest"));
    system.add_component("thumb spring", Component::linear_spring("thumb stretch", 0.1));
    system.add_coordinate("thumb in palm", Coordinate::rotated("thumb", virtual_mechanism("rh_palm")));
    system.add_coordinate("thumb yz", Coordinate::slice("thumb in palm", &[1, 2]));
    system.add_coordinate("stacked", Coordinate::stack("thumb yz", "thumb norm"));
    system.add_coordinate("summed", Coordinate::sum("thumb", "contact"));
    system.add_component("stack damper", Component::linear_damper("stacked", 0.01));
    system.add_component("sum damper", Component::linear_damper("summed", 0.01));
    let shapes = [
        Shape::cylinder(0.03, 0.1),
        Shape::ball(0.03),
        Shape::cuboid(Vec3::new(0.01, 0.03, 0.05)),
        Shape::capsule_y(0.02, 0.05),
        Shape::convex_hull(&[
            Vec3::new(-0.03, -0.03, -0.03),
            Vec3::new(0.03, -0.03, -0.03),
            Vec3::new(0.0, 0.04, -0.03),
            Vec3::new(0.0, 0.0, 0.05),
            Vec3::new(0.01, 0.01, 0.01),
        ])
        .unwrap(),
    ];
    let points = ["rh_fftip", "rh_mftip", "rh_rftip", "rh_lftip", "rh_thtip"];
    for (i, shape) in shapes.into_iter().enumerate() {
        for p in points {
            let d = format!("{p} shape {i}");
            let pose = Pose::from_xyz_rpy([0.0, -0.05, 0.33], [0.0, 0.0, std::f64::consts::FRAC_PI_2]);
            system.add_coordinate(
                d.clone(),
                Coordinate::shape_distance(virtual_mechanism(&format!("{p}_mass_coord")), shape.clone(), pose),
            );
            system.add_component(format!("{d} barrier"), Component::relu_spring(d.clone(), 5.0, true));
            system.add_component(
                format!("{d} damper"),
                Component::rectified_damper(d.clone(), 5.0, (-0.05, 0.0015), true, false),
            );
        }
    }
    system
}

fn run(settings: Settings, steps: usize) {
    let model = full_system().compile_with(settings).unwrap();
    let mut data = Data::new(&model);
    let nr = model.n_robot_dof();
    let q_robot: Vec<f64> = (0..nr).map(|i| 0.01 * i as f64).collect();
    let qd_robot = vec![0.0; nr];
    let target = model.constant_handle("Cart target position").unwrap();
    let gain = model.gain_handle("contact spring").unwrap();
    let shape = model.shape_handle("rh_fftip shape 1").unwrap();
    // Warm up once (nothing is lazily allocated, but be fair to any first-call effects).
    control_step(&model, &mut data, 0.0, &q_robot, &qd_robot).unwrap();
    let ticks = steps / settings.substeps;
    let mut t = 0.0;
    let n = allocations_in(|| {
        for k in 0..ticks {
            t += settings.dt * settings.substeps as f64;
            let c = (k as f64 / ticks as f64).min(1.0);
            control_step_with(&model, &mut data, t, &q_robot, &qd_robot, |data, _| {
                data.set_constant_scalar(target, 0.25 * c).unwrap();
                data.set_gain(gain, 0.05 + 0.01 * c).unwrap();
                data.set_shape_size(shape, ShapeSize::Ball { radius: 0.03 + 0.001 * c }).unwrap();
                data.set_shape_pose(shape, Pose::from_translation(Vec3::new(0.0, -0.05, 0.33 + 0.001 * c)))
                    .unwrap();
            })
            .unwrap();
            std::hint::black_box(data.energy());
        }
        for _ in 0..settings.substeps {
            step(&model, &mut data).unwrap();
        }
    });
    assert!(data.q().iter().all(|v| v.is_finite()));
    assert_eq!(n, 0, "{settings:?}: {n} allocations in {steps} steps");
}

#[test]
fn control_step_does_not_allocate_semi_implicit_sparse() {
    run(Settings::default(), 10_000);
}

#[test]
fn control_step_does_not_allocate_explicit_euler() {
    run(
        Settings {
            integrator: Integrator::ExplicitEuler,
            ..Default::default()
        },
        10_000,
    );
}

#[test]
fn control_step_does_not_allocate_rk4_dense() {
    run(
        Settings {
            integrator: Integrator::Rk4,
            solver: MassSolver::Dense,
            ..Default::default()
        },
        10_000,
    );
}
