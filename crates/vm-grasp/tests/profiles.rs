//! Grasp profiles: every file in `configs/` loads, lists every parameter at its default and
//! builds its controller; every kind of bad profile is rejected with the file and the key.

use std::path::{Path, PathBuf};

use vm_grasp::controller::ControllerParams;
use vm_grasp::profile::ObjectPlacement;
use vm_grasp::sim::{self, SimOptions};
use vm_grasp::{Grasp, GraspError, ObjectSpec, Profile, ShadowHand, Strategy};

fn configs() -> Vec<PathBuf> {
    let dir = vm_grasp::project_path("configs");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        // configs/ also holds the daemon's configuration, which is not a grasp profile.
        .filter(|p| p.file_name().is_some_and(|n| n != "daemon.toml"))
        .collect();
    files.sort();
    files
}

/// The tuned object-centric profiles (`configs/tuned/`): the same controllers with documented
/// departures from Appendix C.
fn tuned_configs() -> Vec<PathBuf> {
    let dir = vm_grasp::project_path("configs/tuned");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

fn config(name: &str) -> PathBuf {
    vm_grasp::project_path(&format!("configs/{name}"))
}

/// Every dotted leaf key of a TOML table.
fn leaf_keys(table: &toml::Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in table {
        let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            toml::Value::Table(t) => leaf_keys(t, &key, out),
            _ => out.push(key),
        }
    }
}

fn default_params_table(params: &ControllerParams) -> toml::Table {
    match params {
        ControllerParams::TpMediumWrap(p) => toml::Table::try_from(p),
        ControllerParams::TpPowerSphere(p) => toml::Table::try_from(p),
        ControllerParams::TpLateralPinch(p) => toml::Table::try_from(p),
        ControllerParams::OcMediumWrap(p) => toml::Table::try_from(p),
        ControllerParams::OcPowerSphere(p) => toml::Table::try_from(p),
        ControllerParams::OcLateralPinch(p) => toml::Table::try_from(p),
        ControllerParams::FeedbackMediumWrap(p) => toml::Table::try_from(p),
    }
    .unwrap()
}

#[test]
fn there_is_one_profile_per_controller() {
    let names: Vec<String> = configs()
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for expected in [
        "feedback_medium-wrap.toml",
        "hand-centric_lateral-pinch.toml",
        "hand-centric_medium-wrap.toml",
        "hand-centric_power-sphere.toml",
        "object-centric_lateral-pinch.toml",
        "object-centric_medium-wrap.toml",
        "object-centric_power-sphere.toml",
    ] {
        assert!(names.iter().any(|n| n == expected), "missing configs/{expected}: {names:?}");
    }
}

/// `configs/tuned/` holds the three object-centric controllers; each lists every parameter with
/// a comment, keeps the thesis' hand and timing, and its header comment names every parameter
/// whose value differs from the default (Appendix C), of which there is at least one.
#[test]
fn every_tuned_profile_loads_lists_every_parameter_and_names_its_changes() {
    let hand = ShadowHand::project_default().unwrap();
    let names: Vec<String> = tuned_configs()
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "object-centric_lateral-pinch.toml",
            "object-centric_medium-wrap.toml",
            "object-centric_power-sphere.toml"
        ]
    );
    for path in tuned_configs() {
        let profile = Profile::load(&path).unwrap_or_else(|e| panic!("{e}"));
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        assert_eq!(stem, format!("{}_{}", profile.kind.strategy.as_str(), profile.kind.grasp.as_str()));
        assert_eq!(profile.kind.strategy, Strategy::ObjectCentric, "{}", path.display());
        let text = std::fs::read_to_string(&path).unwrap();
        let doc: toml::Table = toml::from_str(&text).unwrap();
        let defaults = ControllerParams::defaults(profile.kind).unwrap();
        let (default_table, tuned_table) = (default_params_table(&defaults), default_params_table(&profile.config.params));
        let (mut want, mut have) = (Vec::new(), Vec::new());
        leaf_keys(&default_table, "", &mut want);
        leaf_keys(doc["parameters"].as_table().expect("[parameters]"), "", &mut have);
        for key in &want {
            assert!(have.contains(key), "{}: parameters.{key} is not listed", path.display());
        }
        let header: String = text
            .lines()
            .take_while(|l| !l.trim_start().starts_with('['))
            .filter(|l| l.trim_start().starts_with('#'))
            .collect::<Vec<_>>()
            .join("\n");
        let changed: Vec<&String> = want.iter().filter(|k| default_table.get(*k) != tuned_table.get(*k)).collect();
        assert!(!changed.is_empty(), "{}: nothing differs from Appendix C", path.display());
        for key in changed {
            assert!(
                header.contains(key.as_str()),
                "{}: parameters.{key} differs from the default but the header comment does not say so",
                path.display()
            );
        }
        for line in text.lines().map(str::trim) {
            if !line.is_empty() && !line.starts_with('#') && !line.starts_with('[') && line.contains('=') {
                assert!(line.contains('#'), "{}: `{line}` has no comment", path.display());
            }
        }
        assert_eq!(
            profile.config.hand,
            vm_grasp::controllers::HandParams::default(),
            "{}",
            path.display()
        );
        assert_eq!(profile.tick_s, 0.008);
        assert_eq!(profile.substeps(), 10);
        assert_eq!(profile.integrator(), vm_core::Integrator::ExplicitEuler);
        assert!(profile.object.is_some(), "{}", path.display());
        let controller = profile.controller(&hand).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(controller.kind(), profile.kind);
    }
}

#[test]
fn every_profile_loads_lists_every_default_and_builds() {
    let hand = ShadowHand::project_default().unwrap();
    for path in configs() {
        let profile = Profile::load(&path).unwrap_or_else(|e| panic!("{e}"));
        // The file name is the controller.
        let stem = path.file_stem().unwrap().to_string_lossy().into_owned();
        assert_eq!(
            stem,
            format!("{}_{}", profile.kind.strategy.as_str(), profile.kind.grasp.as_str()),
            "{}",
            path.display()
        );
        // Every parameter at its default...
        let defaults = ControllerParams::defaults(profile.kind).unwrap();
        assert_eq!(
            profile.config.params,
            defaults,
            "{}: a value differs from the default",
            path.display()
        );
        // ... and written out, none omitted.
        let text = std::fs::read_to_string(&path).unwrap();
        let doc: toml::Table = toml::from_str(&text).unwrap();
        let written = doc["parameters"].as_table().expect("[parameters]");
        let (mut want, mut have) = (Vec::new(), Vec::new());
        leaf_keys(&default_params_table(&defaults), "", &mut want);
        leaf_keys(written, "", &mut have);
        for key in &want {
            assert!(have.contains(key), "{}: parameters.{key} is not listed", path.display());
        }
        // Every parameter line has a comment (units and meaning).
        let mut section = String::new();
        for line in text.lines().map(str::trim) {
            if line.starts_with('[') && line[1..].starts_with(|c: char| c.is_ascii_alphabetic()) {
                section = line.to_string();
            } else if section.starts_with("[parameters") && !line.is_empty() && !line.starts_with('#') && line.contains('=') {
                let key = line.split('=').next().unwrap().trim();
                let multi_line_array = line.ends_with('[');
                assert!(line.contains('#') || multi_line_array, "{}: `{key}` has no comment", path.display());
            }
        }
        // The thesis' timing.
        assert_eq!(profile.tick_s, 0.008);
        assert_eq!(profile.substeps(), 10);
        assert!((profile.config.settings.dt - 0.0008).abs() < 1e-15);
        assert_eq!(profile.integrator(), vm_core::Integrator::ExplicitEuler);
        if profile.kind.strategy == Strategy::ObjectCentric {
            assert!(profile.object.is_some(), "{}", path.display());
        }
        let controller = profile.controller(&hand).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(controller.kind(), profile.kind);
    }
}

fn oc_mw(extra: &str) -> String {
    format!(
        "[controller]\nstrategy = \"object-centric\"\ngrasp = \"medium-wrap\"\n\n[object]\nshape = \"cylinder\"\nradius = 0.03\nhalf_length = 0.1\n\n{extra}\n"
    )
}

fn hc(grasp: &str, extra: &str) -> String {
    format!("[controller]\nstrategy = \"hand-centric\"\ngrasp = \"{grasp}\"\n\n{extra}\n")
}

fn feedback(extra: &str) -> String {
    format!("[controller]\nstrategy = \"feedback\"\ngrasp = \"medium-wrap\"\n\n{extra}\n")
}

fn oc(grasp: &str, object: &str, extra: &str) -> String {
    format!("[controller]\nstrategy = \"object-centric\"\ngrasp = \"{grasp}\"\n\n[object]\n{object}\n\n{extra}\n")
}

#[test]
fn bad_profiles_name_the_file_and_the_key() {
    let cases: Vec<(&str, String, &str)> = vec![
        // Unknown keys, at every level.
        ("unknown section", oc_mw("[paramters]\nbase_stiffness = 0.05"), "paramters"),
        (
            "unknown parameter",
            oc_mw("[parameters]\nbase_stifness = 0.05"),
            "parameters.base_stifness",
        ),
        (
            "unknown nested parameter",
            hc("medium-wrap", "[parameters.schedule]\nt_stat = 1.0"),
            "parameters.schedule.t_stat",
        ),
        (
            "unknown deeply nested",
            feedback("[parameters.wrap.schedule]\nt_edn = 1.0"),
            "parameters.wrap.schedule.t_edn",
        ),
        ("unknown sub-table", oc_mw("[parameters.extra]\nx = 1.0"), "parameters.extra"),
        (
            "unknown controller key",
            oc_mw("").replace("grasp =", "mode = \"x\"\ngrasp ="),
            "controller.mode",
        ),
        (
            "unknown object key",
            oc_mw("").replace("radius = 0.03", "radius = 0.03\ncolour = \"red\""),
            "object.colour",
        ),
        ("unknown hand key", oc_mw("[hand]\njoint_dampng = 1e-4"), "hand.joint_dampng"),
        ("unknown timing key", oc_mw("[timing]\ntick = 0.008"), "timing.tick"),
        // Wrong types.
        (
            "string for a number",
            oc_mw("[parameters]\nbase_stiffness = \"high\""),
            "parameters.base_stiffness",
        ),
        (
            "table for a number",
            oc_mw("[parameters]\nbase_stiffness = { value = 1.0 }"),
            "parameters.base_stiffness",
        ),
        ("float for an integer", oc_mw("[timing]\nsubsteps = 2.5"), "timing.substeps"),
        ("negative integer", oc_mw("[timing]\nsubsteps = -3"), "timing.substeps"),
        (
            "string for a size",
            oc_mw("").replace("radius = 0.03", "radius = \"big\""),
            "object.radius",
        ),
        (
            "short knot",
            hc("medium-wrap", "[parameters]\nrail_knots = [[0.0, 0.0], [0.0, 1.0]]"),
            "parameters.rail_knots",
        ),
        ("number for a table", oc_mw("[parameters]\nschedule = 3"), "parameters.schedule"),
        ("bool for a damping", oc_mw("[hand]\njoint_damping = true"), "hand.joint_damping"),
        (
            "unknown enum value",
            hc("power-sphere", "[parameters]\nthj5_ramp = \"faithful\""),
            "parameters.thj5_ramp",
        ),
        (
            "unknown wrap-only thumb",
            oc_mw("[parameters]\nwrap_only_thumb = \"held\""),
            "parameters.wrap_only_thumb",
        ),
        (
            "unknown contact start",
            oc(
                "power-sphere",
                "shape = \"sphere\"\nradius = 0.04",
                "[parameters]\ncontact_start = \"bottom\"",
            ),
            "parameters.contact_start",
        ),
        (
            "negative contact damping",
            oc_mw("[parameters]\ncontact_damping = -0.1"),
            "parameters.contact_damping",
        ),
        (
            "negative distal coupling",
            oc(
                "power-sphere",
                "shape = \"sphere\"\nradius = 0.04",
                "[parameters]\ndistal_coupling_stiffness = -0.1",
            ),
            "parameters.distal_coupling_stiffness",
        ),
        ("section as a value", format!("{}controller = 3\n", ""), "controller"),
        // Negative or zero gains, masses, times.
        (
            "negative stiffness",
            oc_mw("[parameters]\nbase_stiffness = -0.05"),
            "parameters.base_stiffness",
        ),
        (
            "negative damping",
            oc_mw("[parameters]\nobject_damping = -5.0"),
            "parameters.object_damping",
        ),
        ("zero mass", oc_mw("[parameters]\ncontact_mass = 0.0"), "parameters.contact_mass"),
        (
            "negative decay",
            oc_mw("[parameters]\nexponential_decay = -161.0"),
            "parameters.exponential_decay",
        ),
        (
            "negative joint damping",
            oc_mw("[hand]\njoint_damping = -1e-4"),
            "hand.joint_damping",
        ),
        (
            "zero cart inertance",
            hc("medium-wrap", "[parameters]\ncart_inertance = 0.0"),
            "parameters.cart_inertance",
        ),
        (
            "end before start",
            hc("medium-wrap", "[parameters.schedule]\nt_start = 30.0\nt_end = 20.0"),
            "parameters.schedule.t_end",
        ),
        (
            "end before start, flat",
            hc("power-sphere", "[parameters]\nt_end = 10.0"),
            "parameters.t_end",
        ),
        (
            "end before start, feedback",
            feedback("[parameters.wrap.schedule]\nt_end = 1.0"),
            "parameters.wrap.schedule.t_end",
        ),
        (
            "window order",
            hc("power-sphere", "[parameters]\nmcp_end = 0.2"),
            "parameters.mcp_end",
        ),
        (
            "fraction out of range",
            hc("lateral-pinch", "[parameters]\ninward_start = 1.0"),
            "parameters.inward_start",
        ),
        (
            "negative feedback gain",
            feedback("[parameters]\nfeedback_stiffness = -0.0005"),
            "parameters.feedback_stiffness",
        ),
        (
            "negative pinch gain",
            oc(
                "lateral-pinch",
                "shape = \"box\"\nhalf_extents = [0.015, 0.065, 0.05]",
                "[parameters]\ncorner_stiffness = -0.1",
            ),
            "parameters.corner_stiffness",
        ),
        (
            "negative sphere gain",
            oc(
                "power-sphere",
                "shape = \"sphere\"\nradius = 0.04",
                "[parameters]\nspacing_stiffness = -0.001",
            ),
            "parameters.spacing_stiffness",
        ),
        ("zero tick", oc_mw("[timing]\ntick_s = 0.0"), "timing.tick_s"),
        ("zero substeps", oc_mw("[timing]\nsubsteps = 0"), "timing.substeps"),
        ("unknown integrator", oc_mw("[timing]\nintegrator = \"euler\""), "timing.integrator"),
        // Object sizes.
        ("zero radius", oc_mw("").replace("radius = 0.03", "radius = 0.0"), "object.radius"),
        (
            "negative half length",
            oc_mw("").replace("half_length = 0.1", "half_length = -0.1"),
            "object.half_length",
        ),
        (
            "missing half length",
            oc_mw("").replace("half_length = 0.1", ""),
            "object.half_length",
        ),
        (
            "zero box thickness",
            oc("lateral-pinch", "shape = \"box\"\nhalf_extents = [0.0, 0.065, 0.05]", ""),
            "object.half_extents[0]",
        ),
        (
            "box narrower than the sliders",
            oc("lateral-pinch", "shape = \"box\"\nhalf_extents = [0.015, 0.01, 0.05]", ""),
            "object.half_extents",
        ),
        (
            "field of another shape",
            oc("power-sphere", "shape = \"sphere\"\nradius = 0.04\nhalf_length = 0.1", ""),
            "object.half_length",
        ),
        ("unknown shape", oc_mw("").replace("\"cylinder\"", "\"cone\""), "object.shape"),
        (
            "rpy without position",
            oc_mw("").replace("radius = 0.03", "radius = 0.03\nrpy = [0.0, 0.0, 1.0]"),
            "object.rpy",
        ),
        (
            "position for a hand-centric grasp",
            hc(
                "medium-wrap",
                "[object]\nshape = \"cylinder\"\nradius = 0.03\nhalf_length = 0.1\nposition = [0.0, 0.0, 0.3]",
            ),
            "object.position",
        ),
        // Controller choice.
        (
            "unknown strategy",
            oc_mw("").replace("\"object-centric\"", "\"object-centred\""),
            "controller.strategy",
        ),
        (
            "unknown grasp",
            oc_mw("").replace("\"medium-wrap\"", "\"precision-disc\""),
            "controller.grasp",
        ),
        (
            "missing grasp",
            oc_mw("").replace("grasp = \"medium-wrap\"", ""),
            "controller.grasp",
        ),
        (
            "missing controller",
            "[parameters]\nbase_stiffness = 0.05\n".to_string(),
            "controller",
        ),
        (
            "feedback power sphere",
            "[controller]\nstrategy = \"feedback\"\ngrasp = \"power-sphere\"\n".to_string(),
            "controller.grasp",
        ),
        (
            "object-centric without object",
            "[controller]\nstrategy = \"object-centric\"\ngrasp = \"medium-wrap\"\n".to_string(),
            "object",
        ),
        (
            "wrong primitive",
            oc("medium-wrap", "shape = \"sphere\"\nradius = 0.04", ""),
            "object.shape",
        ),
        (
            "wrong primitive, box",
            oc("power-sphere", "shape = \"box\"\nhalf_extents = [0.015, 0.065, 0.05]", ""),
            "object.shape",
        ),
        // Hand.
        (
            "unknown actuator",
            oc_mw("[hand]\ndisabled_actuators = { rh_RFJ9 = 0.0 }"),
            "hand.disabled_actuators.rh_RFJ9",
        ),
        (
            "joint, not actuator",
            oc_mw("[hand]\ndisabled_actuators = { rh_RFJ1 = 0.0 }"),
            "hand.disabled_actuators.rh_RFJ1",
        ),
        (
            "held value not a number",
            oc_mw("[hand]\ndisabled_actuators = { rh_RFJ0 = \"off\" }"),
            "hand.disabled_actuators.rh_RFJ0",
        ),
        ("missing urdf", oc_mw("[hand]\nurdf = \"no/such/hand.urdf\""), "hand.urdf"),
        (
            "bad feedback exclusion",
            feedback("[parameters]\nfeedback_excluded = [\"rh_FFJ3\"]"),
            "parameters.feedback_excluded[0]",
        ),
        // Non-finite numbers.
        ("nan gain", oc_mw("[parameters]\nbase_stiffness = nan"), "parameters.base_stiffness"),
        ("inf size", oc_mw("").replace("radius = 0.03", "radius = inf"), "object.radius"),
        (
            "inf in a position",
            oc_mw("").replace("radius = 0.03", "radius = 0.03\nposition = [0.0, -inf, 0.3]"),
            "object.position[1]",
        ),
        (
            "nan angle",
            hc("power-sphere", "[parameters]\nmcp_angle = nan"),
            "parameters.mcp_angle",
        ),
        // The grip.
        (
            "negative squeeze",
            oc_mw("[parameters.grip]\nsqueeze_depth = -0.001"),
            "parameters.grip.squeeze_depth",
        ),
        (
            "too deep a squeeze",
            oc_mw("[parameters.grip]\nsqueeze_depth = 0.05"),
            "parameters.grip.squeeze_depth",
        ),
        (
            "unknown grip key",
            oc_mw("[parameters.grip]\ndepth = 0.003"),
            "parameters.grip.depth",
        ),
        (
            "negative grip start",
            oc_mw("[parameters.grip]\nstart_s = -1.0"),
            "parameters.grip.start_s",
        ),
        (
            "negative grip ramp",
            oc_mw("[parameters.grip]\nramp_s = -1.0"),
            "parameters.grip.ramp_s",
        ),
        // Syntax.
        (
            "syntax error",
            oc_mw("[parameters]\nbase_stiffness = 0.05.1"),
            "parameters.base_stiffness",
        ),
        (
            "duplicate key",
            oc_mw("[parameters]\nbase_stiffness = 0.05\nbase_stiffness = 0.06"),
            "parameters.base_stiffness",
        ),
    ];
    for (what, text, key) in cases {
        let file = format!("bad-{}.toml", what.replace([' ', ','], "-"));
        let err = match Profile::parse(&text, &file) {
            Ok(_) => panic!("{what}: accepted:\n{text}"),
            Err(e) => e,
        };
        let message = err.to_string();
        match &err {
            GraspError::Profile { file: f, key: k, .. } => {
                assert_eq!(f, Path::new(&file), "{what}");
                assert_eq!(k, key, "{what}: {message}");
            }
            other => panic!("{what}: not a profile error: {other}"),
        }
        assert!(message.contains(&file) && message.contains(key), "{what}: {message}");
    }
}

#[test]
fn load_names_a_missing_file() {
    let err = Profile::load("configs/no-such-profile.toml").unwrap_err().to_string();
    assert!(err.contains("no-such-profile.toml"), "{err}");
}

#[test]
fn omitted_sections_take_the_defaults() {
    for (strategy, grasp, object) in [
        ("hand-centric", "medium-wrap", ""),
        ("hand-centric", "power-sphere", ""),
        ("hand-centric", "lateral-pinch", ""),
        (
            "object-centric",
            "medium-wrap",
            "[object]\nshape = \"cylinder\"\nradius = 0.02\nhalf_length = 0.1\n",
        ),
        ("object-centric", "power-sphere", "[object]\nshape = \"sphere\"\nradius = 0.03\n"),
        (
            "object-centric",
            "lateral-pinch",
            "[object]\nshape = \"box\"\nhalf_extents = [0.01, 0.06, 0.05]\n",
        ),
        ("feedback", "medium-wrap", ""),
    ] {
        let text = format!("[controller]\nstrategy = \"{strategy}\"\ngrasp = \"{grasp}\"\n{object}");
        let p = Profile::parse(&text, "minimal.toml").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(p.config.params, ControllerParams::defaults(p.kind).unwrap(), "{strategy} {grasp}");
        assert_eq!(p.config.hand.joint_damping, 1e-4);
        assert!(p.config.disabled.is_empty());
        assert_eq!(p.tick_s, 0.008);
        assert_eq!(p.substeps(), 10);
        assert_eq!(p.integrator(), vm_core::Integrator::ExplicitEuler);
        assert!(p.config.object_pose.is_none());
        assert_eq!(p.path, Path::new("minimal.toml"));
    }
    // An empty [parameters] is the same; a partial one changes only what it names.
    let p = Profile::parse(&hc("medium-wrap", "[parameters.schedule]\nt_end = 50"), "x.toml").unwrap();
    let ControllerParams::TpMediumWrap(params) = &p.config.params else {
        panic!()
    };
    assert_eq!(params.schedule.t_end, 50.0, "integers are accepted for reals");
    assert_eq!(params.schedule.t_start, 30.0);
    assert_eq!(params.cart_stiffness, 10.0);
    assert_eq!(p.natural_duration(), 55.0);
}

#[test]
fn sections_set_the_config() {
    let text = oc_mw(
        "[hand]\njoint_damping = 2e-4\ndisabled_actuators = { rh_RFJ0 = 0.0, LFJ0 = 0.5 }\nurdf = \"urdf/shadow_hand_right.urdf\"\n\n\
         [timing]\ntick_s = 0.01\nsubsteps = 4\nintegrator = \"rk4\"\n\n[parameters]\nbase_stiffness = 0.1\n",
    )
    .replace(
        "half_length = 0.1",
        "half_length = 0.1\nposition = [0.0, -0.05, 0.33]\nrpy = [0.0, 0.0, 0.2]",
    );
    let p = Profile::parse(&text, "custom.toml").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(p.config.hand.joint_damping, 2e-4);
    assert_eq!(p.config.disabled.len(), 2);
    assert!((p.config.settings.dt - 0.0025).abs() < 1e-15);
    assert_eq!(p.config.settings.substeps, 4);
    assert_eq!(p.integrator(), vm_core::Integrator::Rk4);
    assert!(p.urdf.as_ref().unwrap().exists());
    let ControllerParams::OcMediumWrap(params) = &p.config.params else {
        panic!()
    };
    assert_eq!(params.base_stiffness, 0.1);
    let pose = p.config.object_pose.unwrap();
    assert!((pose.translation.z - 0.33).abs() < 1e-15);
    assert!((pose.rotation[(1, 0)] - 0.2f64.sin()).abs() < 1e-12, "rpy is applied");
    assert_eq!(
        p.object,
        Some(ObjectSpec::Cylinder {
            radius: 0.03,
            half_length: 0.1
        })
    );
    let hand = p.hand().unwrap();
    let mut c = p.controller(&hand).unwrap();
    let (_, placed) = c.object().unwrap();
    assert!((placed.translation.y + 0.05).abs() < 1e-15);
    let disabled = c.hand().actuator_index("LFJ0").unwrap();
    let mut commands = [0.0; 20];
    c.step(0.0, &[0.0; 24], &[0.0; 24]).unwrap();
    c.commands(&mut commands);
    assert_eq!(commands[disabled], 0.5);
}

/// Every numeric parameter set to −1 is either rejected with exactly its own key, or accepted
/// and the controller still builds: no negative value slips through validation into a failure
/// later.
#[test]
fn every_negative_parameter_is_caught_or_harmless() {
    let hand = ShadowHand::project_default().unwrap();
    for path in configs().into_iter().chain(tuned_configs()) {
        let text = std::fs::read_to_string(&path).unwrap();
        let profile = Profile::load(&path).unwrap();
        let mut keys = Vec::new();
        leaf_keys(&default_params_table(&profile.config.params), "", &mut keys);
        let defaults = default_params_table(&profile.config.params);
        for key in keys {
            let parts: Vec<&str> = key.split('.').collect();
            let mut v = &toml::Value::Table(defaults.clone());
            for p in &parts {
                v = &v.as_table().unwrap()[*p];
            }
            if !v.is_float() {
                continue;
            }
            let mut doc: toml::Table = toml::from_str(&text).unwrap();
            let mut t = doc.get_mut("parameters").unwrap().as_table_mut().unwrap();
            for p in &parts[..parts.len() - 1] {
                t = t.get_mut(*p).unwrap().as_table_mut().unwrap();
            }
            t.insert(parts[parts.len() - 1].to_string(), toml::Value::Float(-1.0));
            let mutated = toml::to_string(&doc).unwrap();
            match Profile::parse(&mutated, &path) {
                Err(GraspError::Profile { key: k, .. }) => {
                    assert_eq!(k, format!("parameters.{key}"), "{}", path.display())
                }
                Err(e) => panic!("{}: parameters.{key} = -1: {e}", path.display()),
                Ok(p) => {
                    if let Err(e) = p.controller(&hand) {
                        panic!("{}: parameters.{key} = -1 passed validation but: {e}", path.display())
                    }
                }
            }
        }
    }
}

#[test]
fn objects_can_be_replaced_and_the_grasp_chosen_from_them() {
    let profile = Profile::load(config("object-centric_medium-wrap.toml")).unwrap();
    // The same primitive keeps the parameters.
    let thin = ObjectPlacement::parse("cylinder:radius=0.015,half_length=0.08").unwrap();
    let p = profile.with_object(thin).unwrap();
    assert_eq!(p.object, Some(thin.spec));
    assert_eq!(p.config.params, profile.config.params);
    // Another primitive is refused, naming the field...
    let ball = ObjectPlacement::parse("sphere:radius=0.04").unwrap();
    let e = profile.with_object(ball).unwrap_err().to_string();
    assert!(e.contains("shape") && e.contains("cylinder") && e.contains("sphere"), "{e}");
    // ... unless the grasp is chosen from it: the power sphere, with its defaults.
    let p = profile.auto_grasp(Some(ball)).unwrap();
    assert_eq!(p.kind.strategy, Strategy::ObjectCentric);
    assert_eq!(p.kind.grasp, Grasp::PowerSphere);
    assert_eq!(p.config.params, ControllerParams::defaults(p.kind).unwrap());
    assert_eq!(p.tick_s, profile.tick_s);
    // A flat box → lateral pinch; a cube suggests a power sphere, which the object-centric
    // strategy models only with a sphere.
    let flat = ObjectPlacement::parse("box:half_extents=0.01/0.06/0.05").unwrap();
    assert_eq!(profile.auto_grasp(Some(flat)).unwrap().kind.grasp, Grasp::LateralPinch);
    let cube = ObjectPlacement::parse("box:half_extents=0.035/0.035/0.035").unwrap();
    let e = profile.auto_grasp(Some(cube)).unwrap_err().to_string();
    assert!(e.contains("power-sphere") && e.contains("sphere"), "{e}");
    // Hand-centric: any grasp; no object → a clear error.
    let hc = Profile::load(config("hand-centric_medium-wrap.toml")).unwrap();
    assert!(hc.auto_grasp(None).unwrap_err().to_string().contains("--object"));
    assert_eq!(hc.auto_grasp(Some(cube)).unwrap().kind.grasp, Grasp::PowerSphere);
    // Feedback has only the medium wrap.
    let fb = Profile::load(config("feedback_medium-wrap.toml")).unwrap();
    assert!(fb.auto_grasp(Some(ball)).is_err());
    let rod = ObjectPlacement::parse("cylinder:radius=0.03,half_length=0.1").unwrap();
    assert_eq!(fb.auto_grasp(Some(rod)).unwrap().kind.grasp, Grasp::MediumWrap);
}

#[test]
fn free_motion_summary_of_a_short_run() {
    let profile = Profile::load(config("object-centric_power-sphere.toml")).unwrap();
    let hand = profile.hand().unwrap();
    let s = sim::run(&profile, &hand, &SimOptions { duration_s: Some(1.0) }).unwrap();
    assert_eq!(s.controller, "object-centric power-sphere");
    assert_eq!(s.steps, 125);
    assert!((s.duration_s - 1.0).abs() < 1e-12);
    assert_eq!(s.substeps, 10);
    assert_eq!(s.integrator, "explicit-euler");
    assert_eq!(s.final_q.len(), 24);
    assert_eq!(s.commands.len(), 20);
    let pen = s.max_penetration_m.unwrap();
    assert!((0.0..0.003).contains(&pen), "{pen}");
    let clearances = s.final_clearance_m.as_ref().unwrap();
    assert_eq!(clearances.len(), 14);
    assert!(clearances.0.iter().all(|(_, d)| d.is_finite()));
    assert!(s.energy_j.is_finite());
    let o = s.object.as_ref().unwrap();
    assert_eq!((o.kind, o.radius, o.placement), ("sphere", Some(0.04), "policy"));
    // The policy places a 4 cm ball at y = −R − placement_gap (the profile's 1 cm).
    let vm_grasp::controller::ControllerParams::OcPowerSphere(params) = &profile.config.params else {
        panic!("a power sphere profile")
    };
    assert_eq!(params.placement_gap, 0.01);
    assert!((o.position.unwrap()[1] + 0.04 + params.placement_gap).abs() < 1e-12);
    // A 4 cm ball is large (R ≥ thumb_fade_radius): at the large balls' height.
    assert!(0.04 >= params.thumb_fade_radius && params.large_placement_height != params.placement_height);
    assert_eq!(o.position.unwrap()[2], params.large_placement_height);
    // Commands are the clamped virtual posture, J0 = J1 + J2.
    let ffj0 = s.commands.get("rh_FFJ0").unwrap();
    let (ff1, ff2) = (s.final_q.get("rh_FFJ1").unwrap(), s.final_q.get("rh_FFJ2").unwrap());
    let half_pi = std::f64::consts::FRAC_PI_2;
    assert!((ffj0 - (ff1.clamp(0.0, half_pi) + ff2.clamp(0.0, half_pi))).abs() < 1e-12);
    // The fingers have closed on the ball from the pre-shape (all three flexion joints at 0):
    // the middle finger's flexion J1 + J2 + J3 after 1 s (0.185 rad on the 4 cm ball, which
    // sits at large_placement_height).
    let mf_flexion: f64 = ["rh_MFJ1", "rh_MFJ2", "rh_MFJ3"].iter().map(|j| s.final_q.get(j).unwrap()).sum();
    assert!(mf_flexion > 0.15, "{:?}", s.final_q);

    // Hand-centric: no object metrics; before the schedule starts only the thumb pre-shaping
    // moves, and it settles.
    let profile = Profile::load(config("hand-centric_lateral-pinch.toml")).unwrap();
    let s = sim::run(&profile, &hand, &SimOptions { duration_s: Some(0.5) }).unwrap();
    assert!(s.max_penetration_m.is_none() && s.final_clearance_m.is_none() && s.object.is_none());
    assert_eq!(s.steps, 63, "0.5 s / 8 ms rounds to 63 ticks");
    assert!(sim::run(&profile, &hand, &SimOptions { duration_s: Some(-1.0) }).is_err());
}

#[test]
fn settle_time_is_when_the_hand_stops_for_good() {
    // The hand-centric lateral pinch is still until its window opens at 10 s (its pre-shape
    // is held by the limit springs), then closes and comes to rest.
    let profile = Profile::load(config("hand-centric_lateral-pinch.toml")).unwrap();
    let hand = profile.hand().unwrap();
    let s = sim::run(&profile, &hand, &SimOptions::default()).unwrap();
    assert_eq!(s.duration_s, 25.0, "natural length: t_end + 5 s");
    let settle = s.settle_time_s.expect("settles");
    assert!(settle > 10.0 && settle < 25.0, "{settle}");
    assert!(s.final_max_speed_rad_s < sim::SETTLE_SPEED);
    // Cut the run while it still moves: no settle time.
    let s = sim::run(&profile, &hand, &SimOptions { duration_s: Some(15.0) }).unwrap();
    assert!(s.settle_time_s.is_none(), "{:?} {}", s.settle_time_s, s.final_max_speed_rad_s);
}
