//! Bad input never panics, and every error names the offending item.
//!
//! Each case asserts the error variant and that `err.to_string()` contains the name of the
//! item at fault. Every case runs inside a normal `#[test]`, so a panic fails it.

use std::path::Path;

use vm_core::{
    control_step, forward_dynamics, read_urdf_str, set_robot_state, step, Component, Coordinate, Data, Error, Gain, Integrator, Joint,
    JointKind, JointLimits, MassSolver, Mat3, Mechanism, Model, PackageDirs, Pose, Settings, Shape, ShapeSize, System, Vec3,
};

// ---------------------------------------------------------------------------------------------
// Helpers.
// ---------------------------------------------------------------------------------------------

/// The error of `result`, which must be one.
#[track_caller]
fn error<T: std::fmt::Debug>(result: vm_core::Result<T>) -> Error {
    match result {
        Ok(v) => panic!("expected an error, got Ok({v:?})"),
        Err(e) => e,
    }
}

/// Asserts that the message of `err` contains every one of `names`.
#[track_caller]
fn assert_names(err: &Error, names: &[&str]) {
    let message = err.to_string();
    for name in names {
        assert!(message.contains(name), "error message {message:?} does not name {name:?} ({err:?})");
    }
}

/// A pendulum: world → "link" by revolute "hinge" (x axis), a 1 kg mass 0.5 m below.
fn pendulum() -> Mechanism {
    let mut m = Mechanism::new("pendulum", "world");
    m.add_frame("link");
    m.add_joint("hinge", Joint::new("world", "link", JointKind::revolute(Vec3::x())));
    m.add_coordinate("bob", Coordinate::frame_point("link", Vec3::new(0.0, 0.0, -0.5)));
    m.add_component("bob mass", Component::point_mass("bob", 1.0));
    m
}

fn compile(m: Mechanism) -> vm_core::Result<Model> {
    System::virtual_only("test", m).compile()
}

/// The pendulum plus `f` applied to it, compiled.
fn compile_with(f: impl FnOnce(&mut Mechanism)) -> vm_core::Result<Model> {
    let mut m = pendulum();
    f(&mut m);
    compile(m)
}

fn urdf(text: &str) -> vm_core::Result<vm_core::UrdfRobot> {
    read_urdf_str(text, "<test>", Path::new("."), &PackageDirs::default())
}

/// A URDF document around `body` (links and joints).
fn doc(body: &str) -> String {
    format!("<?xml version=\"1.0\"?>\n<robot name=\"r\">\n{body}\n</robot>\n")
}

const INERTIAL: &str =
    r#"<inertial><origin xyz="0 0 0.1"/><mass value="1"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>"#;

fn link(name: &str) -> String {
    format!(r#"<link name="{name}">{INERTIAL}</link>"#)
}

fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#
    )
}

/// URDF import, then compile: the first error of either.
fn import_and_compile(text: &str) -> vm_core::Result<Model> {
    let robot = urdf(text)?;
    compile(robot.mechanism)
}

// ---------------------------------------------------------------------------------------------
// Malformed URDF.
// ---------------------------------------------------------------------------------------------

#[test]
fn valid_urdf_baseline() {
    let text = doc(&[
        r#"<link name="base"/>"#.to_string(),
        link("arm"),
        joint("j", "revolute", "base", "arm"),
    ]
    .concat());
    let model = import_and_compile(&text).unwrap();
    assert_eq!(model.n_virtual_dof(), 1);
}

#[test]
fn truncated_xml() {
    let text = doc(&[
        r#"<link name="base"/>"#.to_string(),
        link("arm"),
        joint("j", "revolute", "base", "arm"),
    ]
    .concat());
    for cut in [text.len() / 2, text.len() - 12, 30, 5, 0] {
        let err = error(urdf(&text[..cut]));
        assert!(matches!(err, Error::Urdf { .. }), "cut at {cut}: {err:?}");
        assert_names(&err, &["<test>"]);
    }
    // Not XML at all, and XML that is not a robot.
    for text in [
        "this is not xml",
        "<robot name=\"r\">",
        "<robot><link name=\"a\"></robot>",
        "<model/>",
        "\u{0}\u{1}",
    ] {
        let err = error(urdf(text));
        assert!(matches!(err, Error::Urdf { .. }), "{text:?}: {err:?}");
        assert_names(&err, &["<test>"]);
    }
}

#[test]
fn urdf_without_links() {
    let err = error(urdf(&doc("")));
    assert!(matches!(err, Error::Urdf { .. }), "{err:?}");
    assert_names(&err, &["<test>", "link"]);
}

#[test]
fn urdf_joint_with_unknown_parent() {
    let text = doc(&[
        r#"<link name="base"/>"#.to_string(),
        link("arm"),
        joint("elbow", "revolute", "ghost_parent", "arm"),
    ]
    .concat());
    // Import accepts it (the joint still hangs "arm" below something); compile names both.
    let err = error(import_and_compile(&text));
    assert!(matches!(err, Error::Unknown { kind: "frame", .. }), "{err:?}");
    assert_names(&err, &["elbow", "ghost_parent"]);
}

#[test]
fn urdf_joint_with_unknown_child() {
    let text = doc(&[
        r#"<link name="base"/>"#.to_string(),
        link("arm"),
        joint("shoulder", "revolute", "base", "arm"),
        joint("wrist", "revolute", "arm", "ghost_child"),
    ]
    .concat());
    let err = error(import_and_compile(&text));
    assert!(matches!(err, Error::Unknown { kind: "frame", .. }), "{err:?}");
    assert_names(&err, &["wrist", "ghost_child"]);
}

#[test]
fn urdf_two_root_links() {
    let text = doc(&[link("first_root"), link("second_root")].concat());
    let err = error(urdf(&text));
    assert!(matches!(err, Error::Urdf { .. }), "{err:?}");
    assert_names(&err, &["<test>", "first_root", "second_root"]);
    // A joint whose child does not exist leaves its intended child a second root.
    let text = doc(&[
        r#"<link name="base"/>"#.to_string(),
        link("arm"),
        joint("j", "revolute", "base", "missing"),
    ]
    .concat());
    let err = error(urdf(&text));
    assert_names(&err, &["base", "arm"]);
}

#[test]
fn urdf_cycle_below_a_root() {
    // base is the root; a and b form a cycle that does not reach it.
    let text = doc(&[
        r#"<link name="base"/>"#.to_string(),
        link("cyc_a"),
        link("cyc_b"),
        joint("a_to_b", "revolute", "cyc_a", "cyc_b"),
        joint("b_to_a", "revolute", "cyc_b", "cyc_a"),
    ]
    .concat());
    let err = error(import_and_compile(&text));
    assert!(matches!(err, Error::NotATree { .. }), "{err:?}");
    assert!(err.to_string().contains("cyc_a") || err.to_string().contains("cyc_b"), "{err}");
}

#[test]
fn urdf_pure_cycle_is_an_error() {
    // Every link is a child: no root at all.
    let text = doc(&[
        link("cyc_a"),
        link("cyc_b"),
        joint("a_to_b", "fixed", "cyc_a", "cyc_b"),
        joint("b_to_a", "fixed", "cyc_b", "cyc_a"),
    ]
    .concat());
    let err = error(urdf(&text));
    assert!(matches!(err, Error::Urdf { .. }), "{err:?}");
    assert_names(&err, &["<test>", "cycle"]);
}

/// src bug: the "no root link" error of `read_urdf_str` names no link or joint.
#[test]

fn urdf_pure_cycle_names_a_link() {
    let text = doc(&[
        link("cyc_a"),
        link("cyc_b"),
        joint("a_to_b", "fixed", "cyc_a", "cyc_b"),
        joint("b_to_a", "fixed", "cyc_b", "cyc_a"),
    ]
    .concat());
    let err = error(urdf(&text));
    let m = err.to_string();
    assert!(m.contains("cyc_a") || m.contains("cyc_b"), "{m}");
}

#[test]
fn urdf_frame_with_two_parents() {
    let text = doc(&[
        r#"<link name="base"/>"#.to_string(),
        link("left"),
        link("shared"),
        joint("to_left", "revolute", "base", "left"),
        joint("first_parent", "revolute", "base", "shared"),
        joint("second_parent", "revolute", "left", "shared"),
    ]
    .concat());
    let err = error(import_and_compile(&text));
    assert!(matches!(err, Error::NotATree { .. }), "{err:?}");
    assert_names(&err, &["shared", "first_parent", "second_parent"]);
}

#[test]
fn urdf_unsupported_joint_types() {
    for kind in ["floating", "planar", "spherical"] {
        let text = doc(&[
            r#"<link name="base"/>"#.to_string(),
            link("arm"),
            joint("free_joint", kind, "base", "arm"),
        ]
        .concat());
        let err = error(urdf(&text));
        assert!(matches!(err, Error::Urdf { .. }), "{kind}: {err:?}");
        assert_names(&err, &["<test>", "free_joint", "not supported"]);
    }
    // An unknown type string is a parse error, still naming the document.
    let text = doc(&[
        r#"<link name="base"/>"#.to_string(),
        link("arm"),
        joint("j", "telescopic", "base", "arm"),
    ]
    .concat());
    let err = error(urdf(&text));
    assert!(matches!(err, Error::Urdf { .. }), "{err:?}");
    assert_names(&err, &["<test>"]);
}

#[test]
fn urdf_negative_or_non_finite_mass() {
    for value in ["-1", "-0.001", "NaN", "inf"] {
        let heavy = format!(
            r#"<link name="heavy_link"><inertial><mass value="{value}"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>"#
        );
        let text = doc(&[
            r#"<link name="base"/>"#.to_string(),
            heavy,
            joint("j", "revolute", "base", "heavy_link"),
        ]
        .concat());
        let err = error(urdf(&text));
        assert!(matches!(err, Error::Urdf { .. }), "mass {value}: {err:?}");
        assert_names(&err, &["<test>", "heavy_link", "mass"]);
    }
    // A non-finite inertia.
    let bad = r#"<link name="odd_link"><inertial><mass value="1"/><inertia ixx="NaN" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>"#;
    let text = doc(&[r#"<link name="base"/>"#, bad, &joint("j", "revolute", "base", "odd_link")].concat());
    let err = error(urdf(&text));
    assert!(matches!(err, Error::Urdf { .. }), "{err:?}");
    assert_names(&err, &["odd_link", "inertia"]);
}

#[test]
fn urdf_zero_or_non_finite_axis() {
    for (kind, axis) in [
        ("revolute", "0 0 0"),
        ("prismatic", "0 0 0"),
        ("continuous", "0 0 0"),
        ("revolute", "NaN 0 1"),
    ] {
        let j = format!(
            r#"<joint name="bad_axis" type="{kind}"><parent link="base"/><child link="arm"/><axis xyz="{axis}"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#
        );
        let text = doc(&[r#"<link name="base"/>"#.to_string(), link("arm"), j].concat());
        let err = error(urdf(&text));
        assert!(matches!(err, Error::Urdf { .. }), "{kind} {axis}: {err:?}");
        assert_names(&err, &["<test>", "bad_axis", "axis"]);
    }
    // A fixed joint's axis does not matter.
    let j = r#"<joint name="weld" type="fixed"><parent link="base"/><child link="arm"/><axis xyz="0 0 0"/></joint>"#;
    let text = doc(&[r#"<link name="base"/>"#.to_string(), link("arm"), j.to_string()].concat());
    assert!(urdf(&text).is_ok());
}

#[test]
fn urdf_non_finite_origin_and_bad_limits() {
    let j = r#"<joint name="nan_origin" type="revolute"><parent link="base"/><child link="arm"/><origin xyz="NaN 0 0"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#;
    let text = doc(&[r#"<link name="base"/>"#.to_string(), link("arm"), j.to_string()].concat());
    let err = error(urdf(&text));
    assert!(matches!(err, Error::Urdf { .. }), "{err:?}");
    assert_names(&err, &["nan_origin", "origin"]);

    let j = r#"<joint name="inverted" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="1 0 0"/><limit lower="1" upper="-1" effort="1" velocity="1"/></joint>"#;
    let text = doc(&[r#"<link name="base"/>"#.to_string(), link("arm"), j.to_string()].concat());
    let err = error(urdf(&text));
    assert!(matches!(err, Error::Urdf { .. }), "{err:?}");
    assert_names(&err, &["inverted", "limit"]);

    let j = r#"<joint name="bad_number" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="1 zero 0"/></joint>"#;
    let text = doc(&[r#"<link name="base"/>"#.to_string(), link("arm"), j.to_string()].concat());
    let err = error(urdf(&text));
    assert!(matches!(err, Error::Urdf { .. }), "{err:?}");
    assert_names(&err, &["<test>"]);
}

/// src bug: a revolute joint without `<limit>` (required by the URDF spec for revolute and
/// prismatic joints; urdfdom rejects it) silently gets the limits [0, 0] from urdf-rs' default,
/// which a deadzone-spring controller would turn into a joint pinned at 0.
#[test]
fn urdf_revolute_without_limit_element() {
    let j = r#"<joint name="no_limit" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="1 0 0"/></joint>"#;
    let text = doc(&[r#"<link name="base"/>"#.to_string(), link("arm"), j.to_string()].concat());
    match import_and_compile(&text) {
        Ok(model) => assert_eq!(model.joint_limits("no_limit"), None, "invented limits"),
        Err(err) => assert_names(&err, &["no_limit", "limit"]),
    }
}

#[test]
fn urdf_duplicate_links_and_joints() {
    let text = doc(&[
        r#"<link name="base"/>"#.to_string(),
        link("twin"),
        link("twin"),
        joint("j", "revolute", "base", "twin"),
    ]
    .concat());
    let err = error(import_and_compile(&text));
    assert!(matches!(err, Error::Duplicate { kind: "frame", .. }), "{err:?}");
    assert_names(&err, &["twin"]);

    let text = doc(&[
        r#"<link name="base"/>"#.to_string(),
        link("a"),
        link("b"),
        joint("same_joint", "revolute", "base", "a"),
        joint("same_joint", "revolute", "a", "b"),
    ]
    .concat());
    let err = error(import_and_compile(&text));
    assert!(matches!(err, Error::Duplicate { kind: "joint", .. }), "{err:?}");
    assert_names(&err, &["same_joint"]);
}

#[test]
fn urdf_read_file_errors_name_the_file() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/does_not_exist.urdf");
    let err = error(vm_core::read_urdf_file(&path, &PackageDirs::default()));
    assert!(matches!(err, Error::Urdf { .. }), "{err:?}");
    assert_names(&err, &["does_not_exist.urdf"]);
}

// ---------------------------------------------------------------------------------------------
// Unknown references in Mechanism and System.
// ---------------------------------------------------------------------------------------------

#[test]
fn baseline_compiles() {
    let model = compile(pendulum()).unwrap();
    let mut data = Data::new(&model);
    forward_dynamics(&model, &mut data).unwrap();
}

#[test]
fn unknown_frame_of_a_joint() {
    let err = error(compile_with(|m| {
        m.add_frame("second");
        m.add_joint("elbow", Joint::new("nowhere", "second", JointKind::revolute(Vec3::x())));
    }));
    assert!(matches!(err, Error::Unknown { kind: "frame", .. }), "{err:?}");
    assert_names(&err, &["elbow", "nowhere"]);

    let err = error(compile_with(|m| {
        m.add_joint("elbow", Joint::new("link", "not_added", JointKind::revolute(Vec3::x())));
    }));
    assert!(matches!(err, Error::Unknown { kind: "frame", .. }), "{err:?}");
    assert_names(&err, &["elbow", "not_added"]);
}

/// src bug: a joint's misspelled frame gets no "did you mean" hint (the candidates are bare
/// names, the name compared is prefixed).
#[test]

fn misspelled_frame_of_a_joint_gets_a_hint() {
    let err = error(compile_with(|m| {
        m.add_frame("forearm");
        m.add_joint("elbow", Joint::new("lnik", "forearm", JointKind::revolute(Vec3::x())));
    }));
    assert!(matches!(err, Error::Unknown { kind: "frame", .. }), "{err:?}");
    assert_names(&err, &["elbow", "lnik", "did you mean", "link"]);
}

#[test]
fn unknown_frame_of_a_coordinate_with_hint() {
    let err = error(compile_with(|m| {
        m.add_coordinate("tip", Coordinate::frame_origin("lnik"));
    }));
    assert!(matches!(err, Error::Unknown { kind: "frame", .. }), "{err:?}");
    assert_names(&err, &["tip", "lnik", "did you mean", "link"]);

    for c in [
        Coordinate::frame_point("lnk", Vec3::zeros()),
        Coordinate::frame_angular_velocity("lnk"),
        Coordinate::rotated("bob", "lnk"),
    ] {
        let err = error(compile_with(|m| {
            m.add_coordinate("probe", c);
        }));
        assert!(matches!(err, Error::Unknown { kind: "frame", .. }), "{err:?}");
        assert_names(&err, &["probe", "lnk", "did you mean", "link"]);
    }
    // Far from every name: no hint.
    let err = error(compile_with(|m| {
        m.add_coordinate("tip", Coordinate::frame_origin("completely_different_thing"));
    }));
    assert_names(&err, &["tip", "completely_different_thing"]);
    assert!(!err.to_string().contains("did you mean"), "{err}");
}

#[test]
fn unknown_joint_of_a_coordinate_with_hint() {
    let err = error(compile_with(|m| {
        m.add_coordinate("angle", Coordinate::joint_subspace("hinje"));
    }));
    assert!(matches!(err, Error::Unknown { kind: "joint", .. }), "{err:?}");
    assert_names(&err, &["angle", "hinje", "did you mean", "hinge"]);
    // A rigid joint has no degree of freedom.
    let err = error(compile_with(|m| {
        m.add_frame("welded");
        m.add_joint("weld", Joint::new("link", "welded", JointKind::Rigid));
        m.add_coordinate("angle", Coordinate::joint_subspace("weld"));
    }));
    assert!(matches!(err, Error::Invalid { .. }), "{err:?}");
    assert_names(&err, &["angle", "weld", "rigid"]);
}

#[test]
fn unknown_input_coordinate_with_hint() {
    for c in [
        Coordinate::difference("bob", "bobb"),
        Coordinate::sum("bbo", "bob"),
        Coordinate::stack("bob", "bop"),
        Coordinate::slice("bobo", &[0]),
        Coordinate::norm("bob_"),
    ] {
        let err = error(compile_with(|m| {
            m.add_coordinate("derived", c);
        }));
        assert!(matches!(err, Error::Unknown { kind: "coordinate", .. }), "{err:?}");
        assert_names(&err, &["derived", "did you mean", "bob"]);
    }
}

#[test]
fn unknown_coordinate_of_a_component_with_hint() {
    let err = error(compile_with(|m| {
        m.add_component("spring", Component::linear_spring("bbo", 1.0));
    }));
    assert!(matches!(err, Error::Unknown { kind: "coordinate", .. }), "{err:?}");
    assert_names(&err, &["spring", "bbo", "did you mean", "bob"]);
}

#[test]
fn unknown_references_at_system_level() {
    // A system-level coordinate on a misspelled virtual frame.
    let mut system = System::virtual_only("test", pendulum());
    system.add_coordinate("probe", Coordinate::frame_origin(".virtual_mechanism.lnik"));
    let err = error(system.compile());
    assert!(matches!(err, Error::Unknown { kind: "frame", .. }), "{err:?}");
    assert_names(&err, &["probe", "lnik", "did you mean", ".virtual_mechanism.link"]);
    // A bare (system-level) reference that should have been prefixed.
    let mut system = System::virtual_only("test", pendulum());
    system.add_coordinate("err", Coordinate::difference("bob", ".virtual_mechanism.bob"));
    let err = error(system.compile());
    assert!(matches!(err, Error::Unknown { kind: "coordinate", .. }), "{err:?}");
    assert_names(&err, &["err", "'bob'"]);
    // A system component on a misspelled system coordinate.
    let mut system = System::virtual_only("test", pendulum());
    system.add_coordinate(
        "tip_error",
        Coordinate::difference(".virtual_mechanism.bob", ".virtual_mechanism.bob"),
    );
    system.add_component("coupling", Component::linear_spring("tip_eror", 1.0));
    let err = error(system.compile());
    assert!(matches!(err, Error::Unknown { kind: "coordinate", .. }), "{err:?}");
    assert_names(&err, &["coupling", "tip_eror", "did you mean", "tip_error"]);
    // A system coordinate on a robot joint that does not exist.
    let mut system = System::virtual_only("test", pendulum());
    system.add_coordinate("robot_angle", Coordinate::joint_subspace(".robot.shoulder"));
    let err = error(system.compile());
    assert!(matches!(err, Error::Unknown { kind: "joint", .. }), "{err:?}");
    assert_names(&err, &["robot_angle", ".robot.shoulder"]);
}

#[test]
fn unknown_names_in_model_lookups() {
    let model = compile(pendulum()).unwrap();
    let cases: Vec<(Error, &str)> = vec![
        (error(model.frame_id("no_frame")), "no_frame"),
        (error(model.dof_id("no_joint")), "no_joint"),
        (error(model.coordinate_id("no_coordinate")), "no_coordinate"),
        (error(model.component_id("no_component")), "no_component"),
        (error(model.constant_handle("no_constant")), "no_constant"),
        (error(model.gain_handle("no_gain")), "no_gain"),
        (error(model.shape_handle("no_shape")), "no_shape"),
    ];
    for (err, name) in cases {
        assert!(matches!(err, Error::Unknown { .. }), "{name}: {err:?}");
        assert_names(&err, &[name]);
    }
    // Full names get hints.
    let err = error(model.frame_id(".virtual_mechanism.lnik"));
    assert_names(&err, &["lnik", "did you mean", ".virtual_mechanism.link"]);
    let err = error(model.coordinate_id(".virtual_mechanism.bbo"));
    assert_names(&err, &["bbo", "did you mean", ".virtual_mechanism.bob"]);
    // A rigid joint has no dof.
    let model = compile_with(|m| {
        m.add_frame("welded");
        m.add_joint("weld", Joint::new("link", "welded", JointKind::Rigid));
    })
    .unwrap();
    let err = error(model.dof_id("weld"));
    assert!(matches!(err, Error::Invalid { .. }), "{err:?}");
    assert_names(&err, &["weld", "rigid"]);
}

/// src bug: bare names are accepted by the model lookups, but their "did you mean" hint is
/// searched among full names only, so a misspelled bare name never gets one.
#[test]

fn misspelled_bare_names_in_model_lookups_get_hints() {
    let model = compile(pendulum()).unwrap();
    assert_names(&error(model.frame_id("lnik")), &["did you mean"]);
    assert_names(&error(model.dof_id("hinje")), &["did you mean"]);
    assert_names(&error(model.coordinate_id("bbo")), &["did you mean"]);
    assert_names(&error(model.component_id("bob mas")), &["did you mean"]);
}

// ---------------------------------------------------------------------------------------------
// Coordinate cycles, tree errors.
// ---------------------------------------------------------------------------------------------

#[test]
fn coordinate_cycles() {
    let err = error(compile_with(|m| {
        m.add_coordinate("c", Coordinate::constant_vec3(Vec3::zeros()));
        m.add_coordinate("a", Coordinate::difference("b", "c"));
        m.add_coordinate("b", Coordinate::sum("a", "c"));
        m.add_component("spring", Component::linear_spring("a", 1.0));
    }));
    assert!(matches!(err, Error::CoordinateCycle { .. }), "{err:?}");
    let m = err.to_string();
    assert!(m.contains(".virtual_mechanism.a'") || m.contains(".virtual_mechanism.b'"), "{m}");
    // A coordinate that is its own input.
    let err = error(compile_with(|m| {
        m.add_coordinate("selfish", Coordinate::norm("selfish"));
    }));
    assert!(matches!(err, Error::CoordinateCycle { .. }), "{err:?}");
    assert_names(&err, &["selfish"]);
    // A longer cycle through a slice and a stack, not used by any component.
    let err = error(compile_with(|m| {
        m.add_coordinate("p", Coordinate::slice("r", &[0, 1, 2]));
        m.add_coordinate("q", Coordinate::stack("p", "bob"));
        m.add_coordinate("r", Coordinate::slice("q", &[0, 1, 2, 3]));
    }));
    assert!(matches!(err, Error::CoordinateCycle { .. }), "{err:?}");
    let m = err.to_string();
    assert!(["p'", "q'", "r'"].iter().any(|n| m.contains(n)), "{m}");
}

#[test]
fn frame_with_two_parent_joints() {
    let err = error(compile_with(|m| {
        m.add_frame("other");
        m.add_joint("to_other", Joint::new("world", "other", JointKind::revolute(Vec3::y())));
        m.add_joint("second_hinge", Joint::new("other", "link", JointKind::revolute(Vec3::z())));
    }));
    assert!(matches!(err, Error::NotATree { .. }), "{err:?}");
    assert_names(&err, &["pendulum", "'link'", "hinge", "second_hinge"]);
}

#[test]
fn frame_not_connected_to_the_root() {
    let err = error(compile_with(|m| {
        m.add_frame("floating_frame");
    }));
    assert!(matches!(err, Error::NotATree { .. }), "{err:?}");
    assert_names(&err, &["pendulum", "floating_frame", "not connected", "world"]);
    // Two frames joined to each other but not to the root.
    let err = error(compile_with(|m| {
        m.add_frame("island_a");
        m.add_frame("island_b");
        m.add_joint("island_joint", Joint::new("island_a", "island_b", JointKind::revolute(Vec3::x())));
    }));
    assert!(matches!(err, Error::NotATree { .. }), "{err:?}");
    assert_names(&err, &["island_a"]);
    // A cycle off the root.
    let err = error(compile_with(|m| {
        m.add_frame("ring_a");
        m.add_frame("ring_b");
        m.add_joint("ab", Joint::new("ring_a", "ring_b", JointKind::revolute(Vec3::x())));
        m.add_joint("ba", Joint::new("ring_b", "ring_a", JointKind::revolute(Vec3::x())));
    }));
    assert!(matches!(err, Error::NotATree { .. }), "{err:?}");
    assert!(err.to_string().contains("ring_a") || err.to_string().contains("ring_b"), "{err}");
}

#[test]
fn joint_making_the_root_a_child() {
    let err = error(compile_with(|m| {
        m.add_joint("backwards", Joint::new("link", "world", JointKind::revolute(Vec3::x())));
    }));
    assert!(matches!(err, Error::NotATree { .. }), "{err:?}");
    assert_names(&err, &["backwards", "root", "world"]);
    // A joint from a frame to itself.
    let err = error(compile_with(|m| {
        m.add_joint("loop", Joint::new("link", "link", JointKind::revolute(Vec3::x())));
    }));
    assert!(matches!(err, Error::NotATree { .. }), "{err:?}");
    assert_names(&err, &["loop", "link"]);
}

#[test]
fn invalid_joints() {
    for (kind, what) in [
        (JointKind::revolute(Vec3::zeros()), "axis"),
        (JointKind::prismatic(Vec3::new(f64::NAN, 0.0, 1.0)), "axis"),
        (JointKind::revolute(Vec3::new(f64::INFINITY, 0.0, 0.0)), "axis"),
    ] {
        let err = error(compile_with(|m| {
            m.add_frame("second");
            m.add_joint("bad_joint", Joint::new("link", "second", kind));
            m.add_coordinate("second_mass_coord", Coordinate::frame_point("second", Vec3::z()));
            m.add_component("second_mass", Component::point_mass("second_mass_coord", 1.0));
        }));
        assert!(matches!(err, Error::Invalid { .. }), "{err:?}");
        assert_names(&err, &["bad_joint", what]);
    }
    let err = error(compile_with(|m| {
        m.add_frame("second");
        m.add_joint(
            "nan_origin",
            Joint::new("link", "second", JointKind::Rigid).with_translation(Vec3::new(0.0, f64::NAN, 0.0)),
        );
    }));
    assert!(matches!(err, Error::Invalid { .. }), "{err:?}");
    assert_names(&err, &["nan_origin", "origin"]);
    let limits = JointLimits {
        lower: 1.0,
        upper: -1.0,
        effort: 1.0,
        velocity: 1.0,
    };
    let err = error(compile_with(|m| {
        m.add_frame("second");
        m.add_joint("inverted", Joint::new("link", "second", JointKind::Rigid).with_limits(limits));
    }));
    assert!(matches!(err, Error::Invalid { .. }), "{err:?}");
    assert_names(&err, &["inverted", "limit"]);
    let nan_limits = JointLimits { lower: f64::NAN, ..limits };
    let err = error(compile_with(|m| {
        m.add_frame("second");
        m.add_joint("nan_limits", Joint::new("link", "second", JointKind::Rigid).with_limits(nan_limits));
    }));
    assert!(matches!(err, Error::Invalid { .. }), "{err:?}");
    assert_names(&err, &["nan_limits", "limit"]);
}

// ---------------------------------------------------------------------------------------------
// Invalid component parameters.
// ---------------------------------------------------------------------------------------------

/// The pendulum plus a component "bad" on coordinate `coord`; the compile error.
fn component_error(component: Component) -> Error {
    error(compile_with(|m| {
        m.add_coordinate("target", Coordinate::constant_vec3(Vec3::new(0.0, 0.0, -0.5)));
        m.add_coordinate("offset", Coordinate::difference("bob", "target"));
        m.add_coordinate("angle", Coordinate::joint_subspace("hinge"));
        m.add_coordinate("spin", Coordinate::frame_angular_velocity("link"));
        m.add_component("bad", component);
    }))
}

#[track_caller]
fn assert_invalid_component(component: Component, words: &[&str]) {
    let err = component_error(component);
    assert!(matches!(err, Error::Invalid { .. }), "{err:?}");
    assert_names(&err, &["component '.virtual_mechanism.bad'"]);
    assert_names(&err, words);
}

#[test]
fn negative_or_nan_gains() {
    assert_invalid_component(Component::linear_spring("offset", -1.0), &["stiffness"]);
    assert_invalid_component(Component::linear_spring("offset", f64::NAN), &["stiffness"]);
    assert_invalid_component(Component::linear_spring("offset", f64::INFINITY), &["stiffness"]);
    assert_invalid_component(
        Component::linear_spring("offset", Gain::Diagonal(Vec3::new(1.0, -2.0, 1.0))),
        &["stiffness"],
    );
    assert_invalid_component(Component::linear_damper("offset", -0.5), &["damping"]);
    assert_invalid_component(Component::linear_damper("angle", f64::NAN), &["damping"]);
    assert_invalid_component(Component::tanh_spring("offset", -1.0, 0.1), &["stiffness"]);
    assert_invalid_component(Component::tanh_spring("offset", 1.0, 0.0), &["width"]);
    assert_invalid_component(Component::tanh_spring("offset", 1.0, f64::NAN), &["width"]);
    assert_invalid_component(Component::relu_spring("angle", -1.0, false), &["stiffness"]);
    assert_invalid_component(
        Component::GaussianSpring {
            coord: "offset".into(),
            stiffness: 1.0,
            width: 0.0,
        },
        &["width"],
    );
    // Through the thesis-style constructor a zero width makes k = F·√e/σ infinite.
    assert_invalid_component(Component::gaussian_spring("offset", 1.0, 0.0), &["stiffness"]);
    assert_invalid_component(Component::gaussian_spring("offset", f64::NAN, 0.1), &["stiffness"]);
    assert_invalid_component(Component::tanh_damper("offset", -1.0, 0.1), &["max_force"]);
    assert_invalid_component(Component::tanh_damper("offset", 1.0, -0.1), &["width"]);
    assert_invalid_component(Component::exponential_damper("offset", -1.0, 1.0), &["damping"]);
    assert_invalid_component(Component::exponential_damper("offset", 1.0, -1.0), &["decay"]);
    assert_invalid_component(Component::gravity_compensator("bob", -1.0), &["mass"]);
    assert_invalid_component(Component::linear_inerter("offset", 0.0), &["inertance"]);
}

#[test]
fn non_psd_matrix_gains() {
    let indefinite = Mat3::from_diagonal(&Vec3::new(1.0, -1.0, 1.0));
    assert_invalid_component(
        Component::linear_spring("offset", Gain::Matrix(indefinite)),
        &["stiffness", "positive semi-definite"],
    );
    assert_invalid_component(
        Component::linear_damper("offset", Gain::Matrix(indefinite)),
        &["damping", "positive semi-definite"],
    );
    // Symmetric with positive diagonal but indefinite.
    let m = Mat3::new(1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0);
    assert_invalid_component(
        Component::linear_spring("offset", Gain::Matrix(m)),
        &["stiffness", "positive semi-definite"],
    );
    // Not symmetric.
    let m = Mat3::new(1.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
    assert_invalid_component(Component::linear_spring("offset", Gain::Matrix(m)), &["stiffness", "symmetric"]);
    // NaN entry.
    let mut m = Mat3::identity();
    m[(1, 2)] = f64::NAN;
    assert_invalid_component(Component::linear_spring("offset", Gain::Matrix(m)), &["stiffness", "finite"]);
    // A matrix gain on a 1-D coordinate.
    assert_invalid_component(Component::linear_spring("angle", Gain::Matrix(Mat3::identity())), &["3-D", "angle"]);
    // An indefinite rotational inertia.
    assert_invalid_component(Component::inertia("spin", indefinite), &["inertia", "positive semi-definite"]);
}

#[test]
fn rectified_damper_bounds() {
    for bounds in [(1.0, 1.0), (1.0, 0.5), (f64::NAN, 1.0), (0.0, f64::INFINITY)] {
        assert_invalid_component(Component::rectified_damper("angle", 1.0, bounds, false, false), &["upper > lower"]);
    }
    assert_invalid_component(Component::rectified_damper("angle", -1.0, (0.0, 1.0), true, false), &["damping"]);
}

#[test]
fn zero_or_negative_point_mass() {
    for mass in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert_invalid_component(Component::point_mass("bob", mass), &["mass"]);
    }
    // A point mass on a 1-D coordinate, or on an angular velocity.
    assert_invalid_component(Component::point_mass("angle", 1.0), &["3-D", "angle"]);
    assert_invalid_component(Component::point_mass("spin", 1.0), &["spin"]);
}

#[test]
fn components_on_the_wrong_kind_of_coordinate() {
    // A spring needs a configuration; an angular velocity has none.
    assert_invalid_component(Component::linear_spring("spin", 1.0), &["spin", "configuration"]);
    // An inertia needs a frame angular velocity.
    assert_invalid_component(Component::inertia("bob", Mat3::identity()), &["bob", "angular velocity"]);
    // A gravity compensator needs a 3-D coordinate.
    assert_invalid_component(Component::gravity_compensator("angle", 1.0), &["angle"]);
}

#[test]
fn invalid_coordinates() {
    let cases: Vec<(Coordinate, &[&str])> = vec![
        (Coordinate::constant(f64::NAN), &["constant"]),
        (Coordinate::Constant { value: vec![] }, &["constant"]),
        (Coordinate::Constant { value: vec![0.0; 13] }, &["constant"]),
        (Coordinate::frame_point("link", Vec3::new(f64::NAN, 0.0, 0.0)), &["point"]),
        (Coordinate::slice("bob", &[3]), &["slice", "bob"]),
        (Coordinate::slice("bob", &[]), &["slice"]),
        (Coordinate::difference("bob", "angle"), &["bob", "angle", "length"]),
        (Coordinate::norm("spin"), &["spin", "configuration"]),
        (Coordinate::rotated("angle", "link"), &["angle", "length 3"]),
        (
            Coordinate::shape_distance("angle", Shape::ball(0.1), Pose::IDENTITY),
            &["angle", "length 3"],
        ),
        (Coordinate::shape_distance("bob", Shape::ball(-0.1), Pose::IDENTITY), &["probe"]),
    ];
    for (c, words) in cases {
        let err = error(compile_with(|m| {
            m.add_coordinate("angle", Coordinate::joint_subspace("hinge"));
            m.add_coordinate("spin", Coordinate::frame_angular_velocity("link"));
            m.add_coordinate("probe", c.clone());
        }));
        assert!(matches!(err, Error::Invalid { .. }), "{c:?}: {err:?}");
        assert_names(&err, &["coordinate '.virtual_mechanism.probe'"]);
        assert_names(&err, words);
    }
    // Degenerate convex hulls: too few points, collinear points, a NaN point.
    let nan = Vec3::new(f64::NAN, 1.0, 0.0);
    for points in [
        vec![],
        vec![Vec3::zeros()],
        vec![Vec3::zeros(), Vec3::x()],
        vec![Vec3::zeros(), Vec3::x(), Vec3::x() * 2.0, Vec3::x() * 3.0],
        vec![Vec3::zeros(), Vec3::x(), Vec3::y(), nan],
    ] {
        let err = error(Shape::convex_hull(&points));
        assert!(matches!(err, Error::Invalid { .. }), "{points:?}: {err:?}");
        assert_names(&err, &["convex hull", "degenerate"]);
    }
}

/// src bug: `Shape::convex_hull` documents (and its error message says) that coplanar points
/// are rejected, but parry builds a flat two-faced polyhedron from them and it is accepted.
#[test]

fn coplanar_points_make_no_convex_hull() {
    for points in [
        vec![Vec3::zeros(), Vec3::x(), Vec3::y()],
        vec![Vec3::zeros(), Vec3::x(), Vec3::y(), Vec3::new(1.0, 1.0, 0.0)],
    ] {
        let err = error(Shape::convex_hull(&points).map(|_| ()));
        assert!(matches!(err, Error::Invalid { .. }), "{points:?}: {err:?}");
        assert_names(&err, &["convex hull", "coplanar"]);
    }
}

#[test]
fn system_level_inertance_is_rejected() {
    for component in [
        Component::point_mass(".virtual_mechanism.bob", 1.0),
        Component::linear_inerter(".virtual_mechanism.bob", 1.0),
        Component::inertia("spin", Mat3::identity()),
    ] {
        let mut system = System::virtual_only("test", pendulum());
        system.add_coordinate("spin", Coordinate::frame_angular_velocity(".virtual_mechanism.link"));
        system.add_component("system_mass", component);
        let err = error(system.compile());
        assert!(matches!(err, Error::Invalid { .. }), "{err:?}");
        assert_names(&err, &["system_mass", "inertance"]);
    }
}

#[test]
fn invalid_settings() {
    let system = System::virtual_only("test", pendulum());
    for settings in [
        Settings {
            dt: 0.0,
            ..Settings::default()
        },
        Settings {
            dt: -1e-3,
            ..Settings::default()
        },
        Settings {
            dt: f64::NAN,
            ..Settings::default()
        },
    ] {
        let err = error(system.compile_with(settings));
        assert!(matches!(err, Error::Invalid { .. }), "{err:?}");
        assert_names(&err, &["settings.dt"]);
    }
    let err = error(system.compile_with(Settings {
        substeps: 0,
        ..Settings::default()
    }));
    assert_names(&err, &["settings.substeps"]);
    let mut model = system.compile().unwrap();
    let err = error(model.set_settings(Settings {
        dt: f64::INFINITY,
        ..Settings::default()
    }));
    assert_names(&err, &["settings.dt"]);
    assert_eq!(
        model.settings().dt,
        Settings::default().dt,
        "a rejected setting leaves the model unchanged"
    );
}

// ---------------------------------------------------------------------------------------------
// Singular mass matrices.
// ---------------------------------------------------------------------------------------------

#[test]
fn joint_without_inertance_below_it() {
    let err = error(compile_with(|m| {
        m.add_frame("massless");
        m.add_joint("unloaded_joint", Joint::new("link", "massless", JointKind::revolute(Vec3::y())));
    }));
    assert!(matches!(err, Error::SingularMassMatrix { .. }), "{err:?}");
    assert_names(&err, &["unloaded_joint"]);
    // Only the robot's components would move it: still singular (they are not evaluated).
    let mut vm = Mechanism::new("vm", "world");
    vm.add_frame("cart");
    vm.add_joint("rail", Joint::new("world", "cart", JointKind::prismatic(Vec3::x())));
    let err = error(System::virtual_only("test", vm).compile());
    assert!(matches!(err, Error::SingularMassMatrix { .. }), "{err:?}");
    assert_names(&err, &["rail"]);
}

#[test]
fn point_mass_on_the_axis_is_singular_at_run_time() {
    // The pattern covers the hinge, but the mass sits on its axis: M = 0.
    let mut vm = Mechanism::new("axis", "world");
    vm.add_frame("link");
    vm.add_joint("on_axis_hinge", Joint::new("world", "link", JointKind::revolute(Vec3::x())));
    vm.add_coordinate("p", Coordinate::frame_point("link", Vec3::new(0.5, 0.0, 0.0)));
    vm.add_component("m", Component::point_mass("p", 1.0));
    for solver in [MassSolver::Sparse, MassSolver::Dense] {
        for integrator in [Integrator::ExplicitEuler, Integrator::SemiImplicitEuler, Integrator::Rk4] {
            let settings = Settings {
                solver,
                integrator,
                ..Settings::default()
            };
            let model = System::virtual_only("test", vm.clone()).compile_with(settings).unwrap();
            let mut data = Data::new(&model);
            let err = error(forward_dynamics(&model, &mut data));
            assert!(matches!(err, Error::SingularMassMatrix { .. }), "{solver:?}: {err:?}");
            assert_names(&err, &["on_axis_hinge"]);
            let err = error(step(&model, &mut data));
            assert!(
                matches!(err, Error::SingularMassMatrix { .. }),
                "{solver:?} {integrator:?}: {err:?}"
            );
            assert_names(&err, &["on_axis_hinge"]);
        }
    }
}

#[test]
fn configuration_dependent_singularity() {
    // spin (revolute z at the origin) carries slide (prismatic x); the only mass is at the
    // slider's origin. M = diag(m r², m) with r = q_slide: singular exactly at r = 0.
    let mut vm = Mechanism::new("polar", "world");
    vm.add_frame("turntable");
    vm.add_frame("slider");
    vm.add_joint("spin", Joint::new("world", "turntable", JointKind::revolute(Vec3::z())));
    vm.add_joint("slide", Joint::new("turntable", "slider", JointKind::prismatic(Vec3::x())));
    vm.add_coordinate("p", Coordinate::frame_origin("slider"));
    vm.add_component("m", Component::point_mass("p", 1.0));
    vm.add_component("g", Component::gravity_compensator("p", 1.0));
    for solver in [MassSolver::Sparse, MassSolver::Dense] {
        let settings = Settings {
            solver,
            ..Settings::default()
        };
        let model = System::virtual_only("test", vm.clone()).compile_with(settings).unwrap();
        let mut data = Data::new(&model);
        let slide = model.dof_id("slide").unwrap();
        data.q_mut()[slide] = 0.5;
        forward_dynamics(&model, &mut data).unwrap();
        data.q_mut()[slide] = 0.0;
        let err = error(forward_dynamics(&model, &mut data));
        assert!(matches!(err, Error::SingularMassMatrix { .. }), "{solver:?}: {err:?}");
        assert_names(&err, &["spin"]);
        // Recovers once it leaves the singular configuration.
        data.q_mut()[slide] = 0.25;
        forward_dynamics(&model, &mut data).unwrap();
    }
}

#[test]
fn non_finite_virtual_state_is_an_error() {
    let model = compile(pendulum()).unwrap();
    for (q, qd) in [(f64::NAN, 0.0), (0.0, f64::NAN), (f64::INFINITY, 0.0), (0.0, f64::INFINITY)] {
        let mut data = Data::new(&model);
        data.q_mut()[0] = q;
        data.qd_mut()[0] = qd;
        let err = error(step(&model, &mut data));
        assert!(matches!(err, Error::NonFinite { .. } | Error::SingularMassMatrix { .. }), "{err:?}");
        assert_names(&err, &["hinge"]);
    }
}

// ---------------------------------------------------------------------------------------------
// Handles.
// ---------------------------------------------------------------------------------------------

fn handle_model() -> Model {
    compile_with(|m| {
        m.add_coordinate("target", Coordinate::constant_vec3(Vec3::new(0.0, 0.0, -0.5)));
        m.add_coordinate("offset", Coordinate::difference("bob", "target"));
        m.add_component("spring", Component::linear_spring("offset", 10.0));
        m.add_component("matrix damper", Component::linear_damper("offset", Gain::Matrix(Mat3::identity())));
        m.add_component("bump", Component::gaussian_spring("offset", -1.0, 0.1));
        m.add_coordinate("distance", Coordinate::shape_distance("bob", Shape::ball(0.1), Pose::IDENTITY));
        m.add_component("barrier", Component::relu_spring("distance", 1.0, true));
    })
    .unwrap()
}

#[test]
fn handle_from_another_model() {
    let a = handle_model();
    let b = handle_model();
    let mut data_b = Data::new(&b);
    let err = error(data_b.set_constant(a.constant_handle("target").unwrap(), &[0.0, 0.0, 0.0]));
    assert!(matches!(err, Error::Handle { .. }), "{err:?}");
    assert_names(&err, &["another model"]);
    let err = error(data_b.set_gain(a.gain_handle("spring").unwrap(), 1.0));
    assert!(matches!(err, Error::Handle { .. }), "{err:?}");
    let err = error(data_b.set_shape_size(a.shape_handle("distance").unwrap(), ShapeSize::Ball { radius: 0.2 }));
    assert!(matches!(err, Error::Handle { .. }), "{err:?}");
    let err = error(data_b.set_shape_pose(a.shape_handle("distance").unwrap(), Pose::IDENTITY));
    assert!(matches!(err, Error::Handle { .. }), "{err:?}");
    // Even a clone of a model is another model only if compiled separately: a clone shares it.
    let a2 = a.clone();
    let mut data_a2 = Data::new(&a2);
    data_a2
        .set_constant(a.constant_handle("target").unwrap(), &[0.0, 0.0, 0.0])
        .unwrap();
}

#[test]
fn constant_handle_misuse() {
    let model = handle_model();
    let mut data = Data::new(&model);
    let h = model.constant_handle("target").unwrap();
    for value in [
        &[1.0][..],
        &[1.0, 2.0][..],
        &[1.0, 2.0, 3.0, 4.0][..],
        &[][..],
        &[0.0, f64::NAN, 0.0][..],
    ] {
        let err = error(data.set_constant(h, value));
        assert!(matches!(err, Error::Handle { .. }), "{value:?}: {err:?}");
        assert_names(&err, &["3 finite values"]);
    }
    assert_eq!(
        data.constant(h),
        &[0.0, 0.0, -0.5],
        "a rejected value leaves the constant unchanged"
    );
    let err = error(data.set_constant_scalar(h, 1.0));
    assert!(matches!(err, Error::Handle { .. }), "{err:?}");
    // constant_handle on a coordinate that is not a constant.
    let err = error(model.constant_handle("offset"));
    assert!(matches!(err, Error::Handle { .. }), "{err:?}");
    assert_names(&err, &["offset", "not a constant"]);
    let err = error(model.constant_handle(".virtual_mechanism.bob"));
    assert_names(&err, &["bob", "not a constant"]);
}

#[test]
fn gain_handle_misuse() {
    let model = handle_model();
    let mut data = Data::new(&model);
    let spring = model.gain_handle("spring").unwrap();
    for gain in [Gain::Scalar(-1.0), Gain::Scalar(f64::NAN), Gain::Scalar(f64::INFINITY)] {
        let err = error(data.set_gain(spring, gain));
        assert!(matches!(err, Error::Handle { .. }), "{gain:?}: {err:?}");
        assert_names(&err, &["gain"]);
    }
    // A wider gain does not fit a scalar one.
    let err = error(data.set_gain(spring, Gain::Diagonal(Vec3::repeat(1.0))));
    assert!(matches!(err, Error::Handle { .. }), "{err:?}");
    assert_names(&err, &["does not fit"]);
    assert_eq!(data.gain(spring), Gain::Scalar(10.0), "rejected gains leave the value unchanged");
    // Matrix gains must stay symmetric PSD.
    let damper = model.gain_handle("matrix damper").unwrap();
    let err = error(data.set_gain(damper, Gain::Matrix(Mat3::from_diagonal(&Vec3::new(1.0, -1.0, 1.0)))));
    assert!(matches!(err, Error::Handle { .. }), "{err:?}");
    assert_names(&err, &["positive semi-definite"]);
    let err = error(data.set_gain(damper, -2.0));
    assert!(matches!(err, Error::Handle { .. }), "{err:?}");
    data.set_gain(damper, 2.0).unwrap();
    // A Gaussian spring may be negative but must be finite.
    let bump = model.gain_handle("bump").unwrap();
    data.set_gain(bump, -5.0).unwrap();
    let err = error(data.set_gain(bump, f64::NAN));
    assert!(matches!(err, Error::Handle { .. }), "{err:?}");
    // Inertances have no gain.
    let err = error(model.gain_handle("bob mass"));
    assert!(matches!(err, Error::Handle { .. }), "{err:?}");
    assert_names(&err, &["bob mass", "no gain"]);
}

#[test]
fn shape_handle_misuse() {
    let model = handle_model();
    let mut data = Data::new(&model);
    let h = model.shape_handle("distance").unwrap();
    let err = error(data.set_shape_size(
        h,
        ShapeSize::Cuboid {
            half_extents: Vec3::repeat(0.1),
        },
    ));
    assert!(matches!(err, Error::Handle { .. }), "{err:?}");
    assert_names(&err, &["does not fit"]);
    for radius in [-0.1, 0.0, f64::NAN, f64::INFINITY] {
        let err = error(data.set_shape_size(h, ShapeSize::Ball { radius }));
        assert!(matches!(err, Error::Invalid { .. } | Error::Handle { .. }), "{radius}: {err:?}");
        assert_names(&err, &["shape", "positive"]);
    }
    let bad_pose = Pose {
        rotation: Mat3::identity(),
        translation: Vec3::new(f64::NAN, 0.0, 0.0),
    };
    let err = error(data.set_shape_pose(h, bad_pose));
    assert!(matches!(err, Error::Handle { .. }), "{err:?}");
    assert_eq!(
        data.shape(h).1,
        ShapeSize::Ball { radius: 0.1 },
        "rejected sizes leave the shape unchanged"
    );
    let err = error(model.shape_handle("target"));
    assert!(matches!(err, Error::Handle { .. }), "{err:?}");
    assert_names(&err, &["target", "not a shape distance"]);
}

// ---------------------------------------------------------------------------------------------
// control_step with bad measurements.
// ---------------------------------------------------------------------------------------------

/// A 2-dof robot arm coupled by joint springs to a 2-dof virtual copy.
fn coupled_model() -> Model {
    let arm = |name: &str| {
        let mut m = Mechanism::new(name, "base");
        m.add_frame("upper");
        m.add_frame("lower");
        m.add_joint("shoulder", Joint::new("base", "upper", JointKind::revolute(Vec3::x())));
        m.add_joint(
            "elbow",
            Joint::new("upper", "lower", JointKind::revolute(Vec3::x())).with_translation(Vec3::new(0.0, 0.0, 0.3)),
        );
        m.add_coordinate("upper_com", Coordinate::frame_point("upper", Vec3::new(0.0, 0.0, 0.15)));
        m.add_coordinate("lower_com", Coordinate::frame_point("lower", Vec3::new(0.0, 0.0, 0.15)));
        m.add_component("upper_mass", Component::point_mass("upper_com", 1.0));
        m.add_component("lower_mass", Component::point_mass("lower_com", 1.0));
        m.add_coordinate("shoulder_q", Coordinate::joint_subspace("shoulder"));
        m.add_coordinate("elbow_q", Coordinate::joint_subspace("elbow"));
        m
    };
    let mut system = System::new("coupled", arm("robot"), arm("virtual"));
    for j in ["shoulder", "elbow"] {
        let e = format!("{j}_error");
        system.add_coordinate(
            e.clone(),
            Coordinate::difference(format!(".robot.{j}_q"), format!(".virtual_mechanism.{j}_q")),
        );
        system.add_component(format!("{j}_spring"), Component::linear_spring(e.clone(), 1.0));
        system.add_component(format!("{j}_damper"), Component::linear_damper(e, 0.1));
    }
    system.compile().unwrap()
}

#[test]
fn control_step_with_wrong_lengths() {
    let model = coupled_model();
    assert_eq!((model.n_robot_dof(), model.n_virtual_dof()), (2, 2));
    let mut data = Data::new(&model);
    for (q, qd) in [
        (&[0.1][..], &[0.0, 0.0][..]),
        (&[0.1, 0.2][..], &[0.0][..]),
        (&[][..], &[][..]),
        (&[0.0; 3][..], &[0.0; 3][..]),
    ] {
        let err = error(control_step(&model, &mut data, 0.0, q, qd));
        assert!(matches!(err, Error::Invalid { .. }), "{q:?} {qd:?}: {err:?}");
        assert_names(&err, &["robot state", "expected 2"]);
        let err = error(set_robot_state(&model, &mut data, q, qd));
        assert!(matches!(err, Error::Invalid { .. }), "{err:?}");
    }
    assert_eq!(data.q(), &[0.0; 4], "rejected measurements leave the state unchanged");
    // A correct call still works afterwards.
    let tau = control_step(&model, &mut data, 0.0, &[0.1, 0.2], &[0.0, 0.0]).unwrap();
    assert_eq!(tau.len(), 2);
    assert!(tau.iter().all(|t| t.is_finite()));
}

#[test]
fn control_step_with_non_finite_measurements() {
    let model = coupled_model();
    let mut data = Data::new(&model);
    control_step(&model, &mut data, 0.0, &[0.1, 0.2], &[0.0, 0.0]).unwrap();
    let before = data.q().to_vec();
    let cases: [(&[f64], &[f64], &str); 5] = [
        (&[f64::NAN, 0.0], &[0.0, 0.0], "shoulder"),
        (&[0.0, f64::NAN], &[0.0, 0.0], "elbow"),
        (&[0.0, 0.0], &[f64::NAN, 0.0], "shoulder"),
        (&[0.0, 0.0], &[0.0, f64::INFINITY], "elbow"),
        (&[f64::NEG_INFINITY, 0.0], &[0.0, 0.0], "shoulder"),
    ];
    for (q, qd, joint) in cases {
        let err = error(control_step(&model, &mut data, 0.008, q, qd));
        assert!(matches!(err, Error::NonFinite { .. }), "{q:?} {qd:?}: {err:?}");
        assert_names(&err, &[&format!(".robot.{joint}"), "measured"]);
        assert_eq!(data.q(), &before[..], "rejected measurements leave the state unchanged");
    }
    control_step(&model, &mut data, 0.008, &[0.1, 0.2], &[0.0, 0.0]).unwrap();
}

// ---------------------------------------------------------------------------------------------
// Duplicate names.
// ---------------------------------------------------------------------------------------------

#[test]
fn duplicate_names() {
    let err = error(compile_with(|m| {
        m.add_frame("link");
    }));
    assert!(matches!(err, Error::Duplicate { kind: "frame", .. }), "{err:?}");
    assert_names(&err, &["frame", "link"]);
    let err = error(compile_with(|m| {
        m.add_frame("world");
    }));
    assert!(matches!(err, Error::Duplicate { kind: "frame", .. }), "{err:?}");
    assert_names(&err, &["world"]);

    let err = error(compile_with(|m| {
        m.add_frame("second");
        m.add_joint("hinge", Joint::new("link", "second", JointKind::revolute(Vec3::x())));
    }));
    assert!(matches!(err, Error::Duplicate { kind: "joint", .. }), "{err:?}");
    assert_names(&err, &["joint", "hinge"]);

    let err = error(compile_with(|m| {
        m.add_coordinate("bob", Coordinate::frame_origin("link"));
    }));
    assert!(matches!(err, Error::Duplicate { kind: "coordinate", .. }), "{err:?}");
    assert_names(&err, &["coordinate", "bob"]);

    let err = error(compile_with(|m| {
        m.add_component("bob mass", Component::point_mass("bob", 2.0));
    }));
    assert!(matches!(err, Error::Duplicate { kind: "component", .. }), "{err:?}");
    assert_names(&err, &["component", "bob mass"]);

    // At system level, and a system name that spells out a virtual one.
    let mut system = System::virtual_only("test", pendulum());
    system.add_coordinate("e", Coordinate::frame_origin(".virtual_mechanism.link"));
    system.add_coordinate("e", Coordinate::frame_origin(".virtual_mechanism.link"));
    let err = error(system.compile());
    assert!(matches!(err, Error::Duplicate { kind: "coordinate", .. }), "{err:?}");
    assert_names(&err, &["'e'"]);
    let mut system = System::virtual_only("test", pendulum());
    system.add_coordinate(".virtual_mechanism.bob", Coordinate::frame_origin(".virtual_mechanism.link"));
    let err = error(system.compile());
    assert!(matches!(err, Error::Duplicate { kind: "coordinate", .. }), "{err:?}");
    assert_names(&err, &[".virtual_mechanism.bob"]);
    let mut system = System::virtual_only("test", pendulum());
    system.add_coordinate("e", Coordinate::difference(".virtual_mechanism.bob", ".virtual_mechanism.bob"));
    system.add_component("s", Component::linear_spring("e", 1.0));
    system.add_component("s", Component::linear_damper("e", 1.0));
    let err = error(system.compile());
    assert!(matches!(err, Error::Duplicate { kind: "component", .. }), "{err:?}");
    assert_names(&err, &["'s'"]);
    // The same name in robot and virtual mechanism is fine (different prefixes).
    let mut system = System::new("both", pendulum(), pendulum());
    system.add_coordinate("e", Coordinate::difference(".robot.bob", ".virtual_mechanism.bob"));
    system.add_component("s", Component::linear_spring("e", 1.0));
    system.compile().unwrap();
}

// ---------------------------------------------------------------------------------------------
// A workspace of another model.
// ---------------------------------------------------------------------------------------------

/// src bug: the run-time functions do not check that `data` belongs to `model`; with a
/// workspace of a different size they panic (index out of bounds) instead of returning an error.
#[test]

fn data_of_another_model_is_an_error_not_a_panic() {
    let small = compile(pendulum()).unwrap();
    let big = coupled_model();
    let mut data = Data::new(&small);
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        (
            forward_dynamics(&big, &mut data).is_err(),
            step(&big, &mut data).is_err(),
            control_step(&big, &mut data, 0.0, &[0.0, 0.0], &[0.0, 0.0]).is_err(),
        )
    }));
    assert_eq!(result.ok(), Some((true, true, true)), "expected errors, not a panic");
}
