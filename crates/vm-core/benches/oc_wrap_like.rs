//! A 52-DoF system shaped like the object-centric medium wrap (`docs/spec/grasp-controllers.md`
//! §6.1, stiffness grid §7): the virtual Shadow hand (24 DoF) plus 14 two-DoF sliding contact
//! chains around a cylinder along world x, with the contact springs and the cylinder barrier.
//!
//! Shared by the `solver` benchmark and by tests, which include it with
//! `#[path = "../benches/oc_wrap_like.rs"] mod oc_wrap_like;`.
//!
//! Differences from the thesis controller, all of which keep the per-step work the same or larger:
//! * Everything lives in the virtual mechanism of [`System::virtual_only`]: there is no robot side
//!   (the thesis' robot↔virtual link springs have zero gains and act on the measured hand, whose
//!   kinematics a real controller also walks; `figure: a` measures that kind of work).
//! * The cylinder barrier uses one [`Coordinate::shape_distance`] per repulsed point instead of the
//!   thesis' `point − centre → slice (y, z) → norm → − r` chain. The cylinder is long
//!   ([`CYLINDER_HALF_HEIGHT`] = 0.15 m), so every hand point stays in the side region and the
//!   signed distance equals the thesis' ρ − r. The flipped ReLU spring (k = 5) acts on that
//!   distance; the flipped rectified damper (c = 5), which the thesis ramps on ρ over (0, 1.05 r),
//!   ramps on the distance over the shifted bounds (−r, 0.05 r): the same damping law.
//! * The unused constant coordinates `cylinder position` / `cylinder radius` are left out (no
//!   component uses them, so they would not be evaluated anyway).
#![allow(dead_code)]

use vm_core::math::axis_angle;
use vm_core::{
    read_urdf_file, virtual_mechanism, Component, Coordinate, Data, Gain, Joint, JointKind, Mat3, Mechanism, Model, PackageDirs, Pose,
    Shape, System, Vec3,
};

/// The project's Shadow hand URDF.
pub const SHADOW_URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../urdf/shadow_hand_right.urdf");

/// Half height of the barrier cylinder (m): long enough that no hand point reaches a cap.
pub const CYLINDER_HALF_HEIGHT: f64 = 0.15;

/// The Shadow hand as imported (24 DoF, point masses and inertias of the URDF inertials).
pub fn shadow_hand() -> Mechanism {
    read_urdf_file(SHADOW_URDF, &PackageDirs::default())
        .expect("the project's Shadow hand URDF loads")
        .mechanism
}

/// The 14 attracted hand points of §6.1 in order: (contact-point name, hand mass coordinate,
/// world x of that COM at the pre-shape, finger index φ, phalanx index π) for the §7 grid.
pub const ATTRACTED: [(&str, &str, f64, u32, u32); 14] = [
    ("lfdistal", "rh_lfdistal_mass_coord", -0.033, 0, 0),
    ("lfmiddle", "rh_lfmiddle_mass_coord", -0.033, 0, 1),
    ("lfprox", "rh_lfproximal_mass_coord", -0.033, 0, 2),
    ("rfdistal", "rh_rfdistal_mass_coord", -0.011, 1, 0),
    ("rfmiddle", "rh_rfmiddle_mass_coord", -0.011, 1, 1),
    ("rfprox", "rh_rfproximal_mass_coord", -0.011, 1, 2),
    ("mfdistal", "rh_mfdistal_mass_coord", 0.011, 2, 0),
    ("mfmiddle", "rh_mfmiddle_mass_coord", 0.011, 2, 1),
    ("mfprox", "rh_mfproximal_mass_coord", 0.011, 2, 2),
    ("ffdistal", "rh_ffdistal_mass_coord", 0.033, 3, 0),
    ("ffmiddle", "rh_ffmiddle_mass_coord", 0.033, 3, 1),
    ("ffprox", "rh_ffproximal_mass_coord", 0.033, 3, 2),
    ("thdistal", "rh_thdistal_mass_coord", 0.0555, 4, 0),
    ("thmiddle", "rh_thmiddle_mass_coord", 0.0478, 4, 1),
];

/// The 23 repulsed points of §6.1 in order: (name, virtual-mechanism coordinate; `None` for the
/// system-level `second palm point`).
pub const REPULSED: [(&str, Option<&str>); 23] = [
    ("fftip", Some("rh_fftip_mass_coord")),
    ("mftip", Some("rh_mftip_mass_coord")),
    ("rftip", Some("rh_rftip_mass_coord")),
    ("lftip", Some("rh_lftip_mass_coord")),
    ("thtip", Some("rh_thtip_mass_coord")),
    ("ffmiddle", Some("rh_ffmiddle_mass_coord")),
    ("mfmiddle", Some("rh_mfmiddle_mass_coord")),
    ("rfmiddle", Some("rh_rfmiddle_mass_coord")),
    ("lfmiddle", Some("rh_lfmiddle_mass_coord")),
    ("thmiddle", Some("rh_thmiddle_mass_coord")),
    ("ffprox", Some("rh_ffproximal_mass_coord")),
    ("mfprox", Some("rh_mfproximal_mass_coord")),
    ("rfprox", Some("rh_rfproximal_mass_coord")),
    ("lfprox", Some("rh_lfproximal_mass_coord")),
    ("thprox", Some("rh_thproximal_mass_coord")),
    ("palm", Some("rh_palm_mass_coord")),
    ("palm2", None),
    ("ffdistal", Some("rh_ffdistal")),
    ("mfdistal", Some("rh_mfdistal")),
    ("rfdistal", Some("rh_rfdistal")),
    ("lfdistal", Some("rh_lfdistal")),
    ("thdistal", Some("rh_thdistal")),
    ("thmiddle2", Some("rh_thmiddle")),
];

/// Extra FrameOrigin coordinates on the virtual hand, named after their frames (§6.1).
pub const EXTRA_FRAME_ORIGINS: [&str; 7] = [
    "rh_ffdistal",
    "rh_mfdistal",
    "rh_rfdistal",
    "rh_lfdistal",
    "rh_thdistal",
    "rh_ffproximal",
    "rh_thmiddle",
];

/// §7: k(φ, π) = k_b · p^(π/2) · f^(φ/4).
pub fn geometric_stiffness(k_b: f64, p: f64, f: f64, finger: u32, phalanx: u32) -> f64 {
    k_b * p.powf(phalanx as f64 / 2.0) * f.powf(finger as f64 / 4.0)
}

/// §6.1 cylinder placement: the (y, z) of the centre for radius `r` (the axis is world x).
pub fn cylinder_centre(r: f64) -> (f64, f64) {
    if r < 0.015 {
        // Wrap-only branch: 7 mm under the index knuckle.
        return (-0.03, 0.34201 - 0.007 - r);
    }
    // Tangent to the straight index finger and the extended thumb, with a 1 cm margin; (y, z)
    // of fftip, ffmiddle, thtip, thmiddle at the pre-shape.
    let (p11, p12) = ([-0.0100, 0.4380], [-0.0100, 0.3870]);
    let (p21, p22) = ([-0.1095, 0.301], [-0.0540, 0.2857]);
    let d1 = [p12[0] - p11[0], p12[1] - p11[1]];
    let d2 = [p22[0] - p21[0], p22[1] - p21[1]];
    // p11 + s d1 = p21 + t d2.
    let det: f64 = d1[0] * (-d2[1]) - d1[1] * (-d2[0]);
    assert!(det.abs() > 1e-12, "finger and thumb lines are parallel");
    let rhs = [p21[0] - p11[0], p21[1] - p11[1]];
    let s = (rhs[0] * (-d2[1]) - rhs[1] * (-d2[0])) / det;
    let p = [p11[0] + s * d1[0], p11[1] + s * d1[1]];
    let unit = |v: [f64; 2]| {
        let n = (v[0] * v[0] + v[1] * v[1]).sqrt();
        [v[0] / n, v[1] / n]
    };
    let u1 = unit([p12[0] - p[0], p12[1] - p[1]]);
    let u2 = unit([p22[0] - p[0], p22[1] - p[1]]);
    let b = unit([u1[0] + u2[0], u1[1] + u2[1]]);
    let theta = (u1[0] * u2[0] + u1[1] * u2[1]).clamp(-1.0, 1.0).acos();
    let d = (r + 0.01) / (theta / 2.0).sin();
    (p[0] + d * b[0], p[1] + d * b[1])
}

fn mat(k: f64) -> Gain {
    Gain::Matrix(Mat3::identity() * k)
}

/// Builds the 52-DoF system (see the module documentation) for a cylinder of radius `radius` (m).
pub fn build_oc_wrap_like(radius: f64) -> System {
    let r = radius;
    let (c_y, c_z) = cylinder_centre(r);
    let mut hand = shadow_hand();

    for frame in EXTRA_FRAME_ORIGINS {
        hand.add_coordinate(frame, Coordinate::frame_origin(frame));
    }
    // Virtual-hand joint loop (§4.1 step 2): dampers 1e-4, deadzone limit springs k = 0.01.
    let limits: Vec<(String, f64, f64)> = hand.joint_limits().map(|(name, l)| (name.to_owned(), l.lower, l.upper)).collect();
    assert_eq!(limits.len(), 24, "the hand has 24 limited joints");
    for (joint, lower, upper) in &limits {
        let coord = format!("{joint}_coord");
        hand.add_coordinate(coord.clone(), Coordinate::joint_subspace(joint.clone()));
        hand.add_component(format!("{joint}_damper"), Component::linear_damper(coord.clone(), 1e-4));
        hand.add_deadzone_springs(0.01, (*lower, *upper), &coord);
    }

    // Contact-point sub-mechanisms, attached to the world.
    let root = hand.root_frame().to_owned();
    for &(n, _, x_i, _, _) in &ATTRACTED {
        let (center, prism, revo, ee) = (
            format!("center_frame_{n}"),
            format!("prism_frame_{n}"),
            format!("revo_frame_{n}"),
            format!("ee_frame_{n}"),
        );
        for f in [&center, &prism, &revo, &ee] {
            hand.add_frame(f.clone());
        }
        hand.add_joint(
            format!("root_joint_{n}"),
            Joint::new(root.clone(), center.clone(), JointKind::Rigid).with_translation(Vec3::new(x_i, c_y, c_z)),
        );
        hand.add_joint(
            format!("prism_joint_{n}"),
            Joint::new(center.clone(), prism.clone(), JointKind::prismatic(Vec3::x())),
        );
        hand.add_joint(
            format!("revo_joint_{n}"),
            Joint::new(prism.clone(), revo.clone(), JointKind::revolute(Vec3::x())),
        );
        hand.add_joint(
            format!("fixed_joint_{n}"),
            Joint::new(revo.clone(), ee.clone(), JointKind::Rigid).with_translation(Vec3::new(0.0, 0.0, r)),
        );
        let ee_position = format!("{n} ee position");
        hand.add_coordinate(ee_position.clone(), Coordinate::frame_origin(ee.clone()));
        hand.add_component(format!("{n} ee mass"), Component::point_mass(ee_position, 0.01));
        let prism_joint = format!("prism_joint_{n}");
        hand.add_coordinate(prism_joint.clone(), Coordinate::joint_subspace(prism_joint.clone()));
        hand.add_component(format!("{n} prismatic damper"), Component::linear_damper(prism_joint, 0.1));
        let revo_joint = format!("revo_joint_{n}");
        hand.add_coordinate(revo_joint.clone(), Coordinate::joint_subspace(revo_joint.clone()));
        hand.add_coordinate(center.clone(), Coordinate::frame_origin(center.clone()));
        hand.add_coordinate(prism.clone(), Coordinate::frame_origin(prism.clone()));
        let error = format!("{n}_prismatic_error");
        hand.add_coordinate(error.clone(), Coordinate::difference(center, prism));
        hand.add_component(format!("{n} comeback spring"), Component::linear_spring(error, mat(0.1)));
    }
    // After the extras, so the 0.01 kg contact masses are compensated too.
    hand.add_gravity_compensation();

    let mut system = System::virtual_only("oc_wrap_like", hand);
    let vm = |name: &str| virtual_mechanism(name);

    // Contact springs (VMS).
    for &(n, hand_coord, _, finger, phalanx) in &ATTRACTED {
        let diff = format!("ee {n} diff");
        system.add_coordinate(
            diff.clone(),
            Coordinate::difference(vm(&format!("{n} ee position")), vm(hand_coord)),
        );
        let k = geometric_stiffness(0.05, 0.5, 1.5, finger, phalanx);
        system.add_component(format!("{n} spring"), Component::linear_spring(diff.clone(), mat(k)));
        system.add_component(format!("{n} damper"), Component::linear_damper(diff.clone(), mat(0.05)));
        system.add_component(
            format!("{n} exponential damper"),
            Component::exponential_damper(diff, mat(0.1), 161.0),
        );
    }
    system.add_component("thmiddle massive damper", Component::linear_damper("ee thmiddle diff", mat(10.0)));
    system.add_component("wr j1 angular spring", Component::linear_spring(vm("rh_WRJ1_coord"), 0.01));
    system.add_component("wr j2 angular spring", Component::linear_spring(vm("rh_WRJ2_coord"), 0.01));

    // Cylinder collision model (VMS): axis along world x. Parry's cylinder axis is local y, and
    // Rz(90°) takes local y to world −x.
    let pose = Pose {
        rotation: axis_angle(&Vec3::z(), std::f64::consts::FRAC_PI_2),
        translation: Vec3::new(0.0, c_y, c_z),
    };
    system.add_coordinate(
        "second palm point",
        Coordinate::frame_point(vm("rh_palm"), Vec3::new(0.0, 0.0, 0.07)),
    );
    for &(n, point) in &REPULSED {
        let point = point.map(vm).unwrap_or_else(|| "second palm point".to_owned());
        let distance = format!("{n} cylinder distance");
        system.add_coordinate(
            distance.clone(),
            Coordinate::shape_distance(point, Shape::cylinder(r, CYLINDER_HALF_HEIGHT), pose),
        );
        system.add_component(
            format!("{n} cylinder repulsive spring"),
            Component::relu_spring(distance.clone(), 5.0, true),
        );
        // The thesis ramps on ρ over (0, 1.05 r); the distance is ρ − r.
        system.add_component(
            format!("{n} cylinder damper"),
            Component::rectified_damper(distance, 5.0, (-r, 0.05 * r), true, false),
        );
    }
    system
}

/// Sets the §6.1 pre-shape (THJ4 = 1.2 rad, everything else 0, at rest).
pub fn set_preshape(model: &Model, data: &mut Data) {
    data.q_mut().fill(0.0);
    data.qd_mut().fill(0.0);
    let thj4 = model.dof_id(".virtual_mechanism.rh_THJ4").expect("THJ4 exists");
    data.q_mut()[thj4] = 1.2;
}
