//! Grasp profiles: one TOML file per controller (`configs/<strategy>_<grasp>.toml`).
//!
//! ```toml
//! [controller]
//! strategy = "object-centric"        # "hand-centric" | "object-centric" | "feedback"
//! grasp = "medium-wrap"              # "medium-wrap" | "power-sphere" | "lateral-pinch"
//!
//! [object]                           # object-centric: required; otherwise optional (--auto)
//! shape = "cylinder"                 # "cylinder" (radius, half_length) | "sphere" (radius)
//! radius = 0.03                      #   | "box" (half_extents = [t, w, h])
//! half_length = 0.1
//! # position = [0.0, -0.05, 0.326]   # m, world; overrides the placement policy
//! # rpy = [0.0, 0.0, 0.0]            # rad, URDF roll-pitch-yaw; needs `position`
//!
//! [hand]
//! joint_damping = 1e-4               # N·m·s/rad
//! # disabled_actuators = { rh_RFJ0 = 0.0 }   # actuator → held command (rad)
//! # urdf = "urdf/shadow_hand_right.urdf"
//!
//! [timing]
//! tick_s = 0.008                     # s per control tick
//! substeps = 10                      # integration sub-steps per tick
//! integrator = "explicit-euler"      # | "semi-implicit-euler" | "rk4"
//!
//! [parameters]                       # the controller's `Params`; omitted keys take defaults
//!
//! [actuation]                        # optional; crate::actuation
//! mode = "position"                  # "position" (default: the thesis) | "effort"
//! coupling_stiffness = 1.0           # N·m/rad, robot–virtual spring per actuator coordinate
//! coupling_damping = 0.02            # N·m·s/rad, robot–virtual damper per actuator coordinate
//! stiffness = { rh_WRJ1 = 10.0, rh_WRJ2 = 10.0 }  # N·m/rad per actuator (these are the defaults;
//! damping = { rh_WRJ1 = 0.2, rh_WRJ2 = 0.3 }      #   N·m·s/rad; entries replace them one by one)
//! mechanism_scale = 1000.0           # × every virtual inertance, stiffness, damping (effort mode)
//! gravity_compensation = false       # add the real fingers' weight (URDF inertials) to the efforts
//! gravity = [0.0, 0.0, -9.81]        # m/s², hand world (URDF root) frame
//! ```
//!
//! `[actuation]` matters only with `mode = "effort"`: the controller then couples the measured
//! hand to the virtual one by a spring–damper per actuator and outputs the coupling's torques
//! ([`Controller::efforts`]; the defaults and why in [`crate::actuation`]). In position mode
//! (the default, with or without the section) the controller is the thesis', bit for bit.
//!
//! Every section is decoded with serde, unknown keys rejected at every level, and every value
//! is validated before anything is built. Every error is a [`GraspError::Profile`] naming the
//! file and the dotted key (`parameters.base_stiffness`, `object.radius`, `controller.grasp`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use vm_core::{Integrator, Pose, Settings, Vec3};

use crate::actuation::{Actuation, ActuationParams};
use crate::controller::{Controller, ControllerConfig, ControllerKind, ControllerParams, Grasp, Strategy};
use crate::controllers::HandParams;
use crate::decode::{check_finite, decode_section, syntax_error};
use crate::error::{GraspError, Result};
use crate::hand::{ShadowHand, ACTUATOR_JOINTS};
use crate::object::ObjectSpec;
use crate::rules::{Bad, Rules};

// The ranges' public home was this module; they stay reachable here.
pub use crate::controllers::hand_centric::medium_wrap::MAX_RAIL_KNOTS;
pub use crate::quantity::{
    Quantity, ANGLE, ANGULAR_DAMPING, ANGULAR_STIFFNESS, COORDINATE, DECAY, FORCE, LENGTH, LINEAR_DAMPING, LINEAR_STIFFNESS, MASS, RATIO,
    SCHEDULE_TIME,
};

/// `[timing] tick_s` range (s): a control loop of 10 Hz to 20 kHz. The upper end bounds how
/// long a stop signal waits for the next tick; the lower end bounds the memory sized by ticks
/// per second (queues hold about a second of ticks).
pub const TICK_S_RANGE: (f64, f64) = (5e-5, 0.1);
/// Most `[timing] substeps` (integration sub-steps per tick): the time a tick takes grows with it.
pub const MAX_SUBSTEPS: usize = 1000;
/// Largest object size (m): a radius, half length or half extent (the hand spans about 0.2 m).
pub const MAX_OBJECT_SIZE_M: f64 = 0.5;

/// Largest profile file accepted (bytes).
pub const MAX_PROFILE_BYTES: u64 = vm_core::text_file::MAX_CONFIG_BYTES;

/// The sections a profile may have.
const SECTIONS: [&str; 6] = ["controller", "object", "hand", "timing", "parameters", "actuation"];

/// A loaded, validated grasp profile.
#[derive(Clone, Debug)]
pub struct Profile {
    /// The file it came from (or the name given to [`Profile::parse`]).
    pub path: PathBuf,
    /// Which of the seven controllers.
    pub kind: ControllerKind,
    /// Everything the controller is built from (`settings.dt = tick_s / substeps`).
    pub config: ControllerConfig,
    /// Control tick (s): one [`Controller::step`] per tick.
    pub tick_s: f64,
    /// The object (`[object]`), if any.
    pub object: Option<ObjectSpec>,
    /// `object.position` (m), if given.
    pub object_position: Option<[f64; 3]>,
    /// `object.rpy` (rad), if given.
    pub object_rpy: Option<[f64; 3]>,
    /// `hand.urdf`, resolved; `None` = the project's hand.
    pub urdf: Option<PathBuf>,
}

/// An object with an optional pose, as `[object]` or `--object` give it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectPlacement {
    /// Primitive and size.
    pub spec: ObjectSpec,
    /// Centre in the world (m); `None` = the controller's placement policy.
    pub position: Option<[f64; 3]>,
    /// URDF roll-pitch-yaw (rad); only with `position`.
    pub rpy: Option<[f64; 3]>,
}

impl ObjectPlacement {
    /// The pose overriding the placement policy, if a position is given.
    pub fn pose(&self) -> Option<Pose> {
        pose_of(self.position, self.rpy)
    }

    /// Parses a command-line object: `cylinder:radius=0.03,half_length=0.1`,
    /// `sphere:radius=0.04`, `box:half_extents=0.015/0.065/0.05`, each optionally followed by
    /// `,position=x/y/z` (m) and `,rpy=r/p/y` (rad). Errors name the offending field.
    pub fn parse(text: &str) -> Result<Self> {
        let bad = |message: String| GraspError::Object { message };
        let (shape, rest) = text.split_once(':').ok_or_else(|| {
            bad(format!(
                "'{text}': expected SHAPE:FIELD=VALUE,..., e.g. cylinder:radius=0.03,half_length=0.1, sphere:radius=0.04 or \
                 box:half_extents=0.015/0.065/0.05"
            ))
        })?;
        let shape = match shape.trim() {
            "cylinder" => ShapeName::Cylinder,
            "sphere" => ShapeName::Sphere,
            "box" => ShapeName::Box,
            other => return Err(bad(format!("shape: unknown shape '{other}' (expected cylinder, sphere or box)"))),
        };
        let mut fields = ObjectSection {
            shape: Some(shape),
            ..Default::default()
        };
        let mut seen: Vec<&str> = Vec::new();
        for item in rest.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (name, value) = item.split_once('=').ok_or_else(|| bad(format!("'{item}': expected FIELD=VALUE")))?;
            let name = name.trim();
            if seen.contains(&name) {
                return Err(bad(format!("{name}: given twice")));
            }
            seen.push(name);
            let numbers = |n: usize| -> Result<Vec<f64>> {
                let parts: Vec<&str> = value.split('/').map(str::trim).collect();
                if parts.len() != n {
                    return Err(bad(format!("{name}: expected {n} number(s) separated by '/', got '{value}'")));
                }
                parts
                    .iter()
                    .map(|p| match p.parse::<f64>() {
                        Ok(v) if v.is_finite() => Ok(v),
                        Ok(v) => Err(bad(format!("{name}: must be finite, got {v}"))),
                        Err(_) => Err(bad(format!("{name}: '{p}' is not a number"))),
                    })
                    .collect()
            };
            let three = |v: Vec<f64>| [v[0], v[1], v[2]];
            match name {
                "radius" => fields.radius = Some(numbers(1)?[0]),
                "half_length" => fields.half_length = Some(numbers(1)?[0]),
                "half_extents" => fields.half_extents = Some(three(numbers(3)?)),
                "position" => fields.position = Some(three(numbers(3)?)),
                "rpy" => fields.rpy = Some(three(numbers(3)?)),
                other => {
                    return Err(bad(format!(
                        "{other}: unknown field (expected radius, half_length, half_extents, position or rpy)"
                    )))
                }
            }
        }
        object_from_section(&fields).map_err(|(field, message)| bad(format!("{field}: {message}")))
    }
}

impl FromStr for ObjectPlacement {
    type Err = GraspError;
    fn from_str(s: &str) -> Result<Self> {
        Self::parse(s)
    }
}

impl Profile {
    /// Reads and validates a profile file.
    pub fn load(path: impl AsRef<Path>) -> Result<Profile> {
        let path = path.as_ref();
        let text = Self::read_text(path)?;
        Self::parse(&text, path)
    }

    /// A profile file's text: a regular file of at most [`MAX_PROFILE_BYTES`], read within
    /// [`vm_core::text_file::READ_TIME_LIMIT`] (a FIFO, device or directory is refused without
    /// blocking).
    pub fn read_text(path: &Path) -> Result<String> {
        vm_core::text_file::read_text(path, MAX_PROFILE_BYTES).map_err(|e| GraspError::Profile {
            file: path.to_owned(),
            key: "(file)".into(),
            message: e.to_string(),
        })
    }

    /// Parses and validates a profile; `path` names it in errors.
    pub fn parse(text: &str, path: impl AsRef<Path>) -> Result<Profile> {
        let path = path.as_ref().to_owned();
        parse_profile(text, &path).map_err(|(key, message)| GraspError::Profile { file: path, key, message })
    }

    /// Integration sub-steps per tick.
    pub fn substeps(&self) -> usize {
        self.config.settings.substeps
    }

    /// The integrator.
    pub fn integrator(&self) -> Integrator {
        self.config.settings.integrator
    }

    /// `[actuation] mode`: position targets (the default) or effort commands.
    pub fn actuation(&self) -> Actuation {
        self.config.actuation.mode
    }

    /// Refuses this profile unless its `[actuation] mode` is `expected`, naming the file and
    /// `actuation.mode`; `why` says what requires the mode (a command style, the running
    /// profile).
    pub fn require_actuation(&self, expected: Actuation, why: &str) -> Result<()> {
        let mode = self.actuation();
        if mode == expected {
            return Ok(());
        }
        Err(GraspError::Profile {
            file: self.path.clone(),
            key: "actuation.mode".into(),
            message: format!("\"{}\": {why} needs \"{}\"", mode.as_str(), expected.as_str()),
        })
    }

    /// The object and its pose override, if the profile has an object.
    pub fn placement(&self) -> Option<ObjectPlacement> {
        self.object.map(|spec| ObjectPlacement {
            spec,
            position: self.object_position,
            rpy: self.object_rpy,
        })
    }

    /// The hand to run on: `hand.urdf`, or the project's.
    pub fn hand(&self) -> Result<ShadowHand> {
        match &self.urdf {
            Some(path) => ShadowHand::from_urdf(path),
            None => ShadowHand::project_default(),
        }
    }

    /// Builds the controller on `hand`.
    pub fn controller(&self, hand: &ShadowHand) -> Result<Controller> {
        self.check_disabled(hand)?;
        Controller::new(hand, &self.config)
    }

    /// Each `[hand] disabled_actuators` value must be within its actuator's range on `hand`:
    /// a held command outside it would drive a "broken" actuator to its end stop.
    pub fn check_disabled(&self, hand: &ShadowHand) -> Result<()> {
        for (name, value) in &self.config.disabled {
            let Some(a) = hand.actuator_index(name).map(|k| &hand.actuators()[k]) else {
                continue; // unknown names: Controller::new's error
            };
            if !(a.lower..=a.upper).contains(value) {
                return Err(GraspError::Profile {
                    file: self.path.clone(),
                    key: format!("hand.disabled_actuators.{name}"),
                    message: format!("must be within the actuator's range [{}, {}] rad, got {value}", a.lower, a.upper),
                });
            }
        }
        Ok(())
    }

    /// The controller's natural run length (s): hand-centric and feedback, the end of the
    /// schedule + 5 s; object-centric, 15 s (the thesis requires convergence within 10 s).
    pub fn natural_duration(&self) -> f64 {
        self.config.params.definition().natural_duration()
    }

    /// The profile with its object replaced (pose included: a placement without a position
    /// uses the placement policy). Checked against the controller as a profile's `[object]` is.
    pub fn with_object(&self, placement: ObjectPlacement) -> Result<Profile> {
        let mut p = self.clone();
        p.set_object(placement);
        p.recheck()?;
        Ok(p)
    }

    /// The profile for another grasp of the same strategy. When the grasp differs, the
    /// controller gets that grasp's **default** parameters (the profile's `[parameters]`
    /// belong to its own controller); object, hand and timing are kept.
    pub fn with_grasp(&self, grasp: Grasp) -> Result<Profile> {
        let mut p = self.clone();
        p.set_grasp(grasp)?;
        p.recheck()?;
        Ok(p)
    }

    /// The profile with the grasp chosen from the object ([`ObjectSpec::natural_grasp`], the
    /// thesis' §4.3.4: cylinder-like → medium wrap, sphere-like → power sphere, flat → lateral
    /// pinch), keeping the strategy; see [`Profile::with_grasp`] for the parameters. `object`,
    /// if given, first replaces the profile's object (as [`Profile::with_object`]).
    ///
    /// An object-centric controller models one primitive per grasp (cylinder, sphere, box), so
    /// an object whose proportions suggest another grasp than its primitive allows (a cube
    /// suggests a power sphere) is an error there; the feedback strategy has only the medium
    /// wrap.
    pub fn auto_grasp(&self, object: Option<ObjectPlacement>) -> Result<Profile> {
        let mut p = self.clone();
        if let Some(o) = object {
            p.set_object(o);
        }
        let spec = p.object.ok_or_else(|| GraspError::Object {
            message: "choosing the grasp from the object needs an object: give --object or an [object] section".into(),
        })?;
        let grasp = spec.natural_grasp();
        let explain = |e: GraspError| GraspError::Object {
            message: format!(
                "the {} ({}) suggests a {} grasp, but {}",
                spec.kind(),
                describe(&spec),
                grasp.as_str(),
                match e {
                    GraspError::Object { message } => message.strip_prefix("shape: ").map(str::to_owned).unwrap_or(message),
                    other => other.to_string(),
                }
            ),
        };
        p.set_grasp(grasp).map_err(explain)?;
        p.recheck().map_err(explain)?;
        Ok(p)
    }

    fn set_object(&mut self, placement: ObjectPlacement) {
        self.object = Some(placement.spec);
        self.object_position = placement.position;
        self.object_rpy = placement.rpy;
        self.config.object = Some(placement.spec);
        self.config.object_pose = placement.pose();
    }

    fn set_grasp(&mut self, grasp: Grasp) -> Result<()> {
        if grasp == self.kind.grasp {
            return Ok(());
        }
        let kind = ControllerKind {
            strategy: self.kind.strategy,
            grasp,
        };
        self.config.params = ControllerParams::defaults(kind).map_err(|_| GraspError::Object {
            message: format!("the {} strategy has only a medium-wrap controller", kind.strategy.as_str()),
        })?;
        self.kind = kind;
        Ok(())
    }

    /// The checks that span sections, for a profile changed after parsing.
    fn recheck(&self) -> Result<()> {
        let placement = self.placement();
        check_object(self.kind, &self.config.params, placement.as_ref()).map_err(|(key, message)| GraspError::Object {
            message: format!("{}: {message}", key.strip_prefix("object.").unwrap_or(&key)),
        })
    }
}

/// A short description of an object's size.
fn describe(o: &ObjectSpec) -> String {
    match *o {
        ObjectSpec::Cylinder { radius, half_length } => format!("radius {radius} m, half length {half_length} m"),
        ObjectSpec::Sphere { radius } => format!("radius {radius} m"),
        ObjectSpec::Box { half_extents: [t, w, h] } => format!("half extents {t}/{w}/{h} m"),
    }
}

fn pose_of(position: Option<[f64; 3]>, rpy: Option<[f64; 3]>) -> Option<Pose> {
    let p = position?;
    let [r, pi, y] = rpy.unwrap_or([0.0; 3]);
    Some(Pose {
        rotation: vm_core::math::rpy(r, pi, y),
        translation: Vec3::from(p),
    })
}

// ---------------------------------------------------------------------------------------------
// Sections.

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum StrategyName {
    HandCentric,
    ObjectCentric,
    Feedback,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum GraspName {
    MediumWrap,
    PowerSphere,
    LateralPinch,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum IntegratorName {
    ExplicitEuler,
    SemiImplicitEuler,
    Rk4,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum ShapeName {
    Cylinder,
    Sphere,
    Box,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct ControllerSection {
    #[serde(skip_serializing_if = "Option::is_none")]
    strategy: Option<StrategyName>,
    #[serde(skip_serializing_if = "Option::is_none")]
    grasp: Option<GraspName>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct ObjectSection {
    #[serde(skip_serializing_if = "Option::is_none")]
    shape: Option<ShapeName>,
    #[serde(skip_serializing_if = "Option::is_none")]
    radius: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    half_length: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    half_extents: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    position: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    rpy: Option<[f64; 3]>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct HandSection {
    joint_damping: f64,
    disabled_actuators: BTreeMap<String, f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    urdf: Option<PathBuf>,
}

impl Default for HandSection {
    fn default() -> Self {
        HandSection {
            joint_damping: HandParams::default().joint_damping,
            disabled_actuators: BTreeMap::new(),
            urdf: None,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct TimingSection {
    tick_s: f64,
    substeps: usize,
    integrator: IntegratorName,
}

impl Default for TimingSection {
    /// The thesis: 8 ms ticks (125 Hz joint states), 10 explicit-Euler sub-steps of 0.8 ms.
    fn default() -> Self {
        TimingSection {
            tick_s: 0.008,
            substeps: 10,
            integrator: IntegratorName::ExplicitEuler,
        }
    }
}

fn parse_profile(text: &str, path: &Path) -> std::result::Result<Profile, Bad> {
    let doc: toml::Table = toml::from_str(text).map_err(|e| syntax_error(text, &e))?;
    for (key, value) in &doc {
        if !SECTIONS.contains(&key.as_str()) {
            return Err((key.clone(), format!("unknown section (expected one of {})", SECTIONS.join(", "))));
        }
        if !value.is_table() {
            return Err((key.clone(), format!("must be a table ([{key}]), got a {}", value.type_str())));
        }
    }
    check_finite(&doc, "")?;

    let kind = controller_kind(&doc)?;
    let placement = object_section(&doc)?;
    let (hand, urdf) = hand_section(&doc)?;
    let (timing, integrator) = timing_section(&doc)?;
    let actuation = actuation_section(&doc)?;

    // [parameters]
    let params = decode_params(kind, doc.get("parameters"))?;
    check_params(&params)?;
    check_object(kind, &params, placement.as_ref())?;

    let object = placement.map(|p| p.spec);
    let config = ControllerConfig {
        params,
        hand: HandParams {
            joint_damping: hand.joint_damping,
        },
        object,
        object_pose: placement.and_then(|p| p.pose()),
        disabled: hand.disabled_actuators.iter().map(|(k, v)| (k.clone(), *v)).collect(),
        settings: Settings {
            integrator,
            dt: timing.tick_s / timing.substeps as f64,
            substeps: timing.substeps,
            ..Settings::default()
        },
        actuation,
    };
    Ok(Profile {
        path: path.to_owned(),
        kind,
        config,
        tick_s: timing.tick_s,
        object,
        object_position: placement.and_then(|p| p.position),
        object_rpy: placement.and_then(|p| p.rpy),
        urdf,
    })
}

/// `[controller]`: which of the seven.
fn controller_kind(doc: &toml::Table) -> std::result::Result<ControllerKind, Bad> {
    let controller: ControllerSection = decode_section("controller", doc.get("controller"), ControllerSection::default())?;
    if doc.get("controller").is_none() {
        return Err(("controller".into(), "missing section [controller] (strategy and grasp)".into()));
    }
    let strategy = match controller.strategy {
        Some(StrategyName::HandCentric) => Strategy::HandCentric,
        Some(StrategyName::ObjectCentric) => Strategy::ObjectCentric,
        Some(StrategyName::Feedback) => Strategy::Feedback,
        None => {
            return Err((
                "controller.strategy".into(),
                "missing (\"hand-centric\", \"object-centric\" or \"feedback\")".into(),
            ))
        }
    };
    let grasp = match controller.grasp {
        Some(GraspName::MediumWrap) => Grasp::MediumWrap,
        Some(GraspName::PowerSphere) => Grasp::PowerSphere,
        Some(GraspName::LateralPinch) => Grasp::LateralPinch,
        None => {
            return Err((
                "controller.grasp".into(),
                "missing (\"medium-wrap\", \"power-sphere\" or \"lateral-pinch\")".into(),
            ))
        }
    };
    if strategy == Strategy::Feedback && grasp != Grasp::MediumWrap {
        return Err((
            "controller.grasp".into(),
            format!("the feedback strategy has only a medium-wrap controller, not {}", grasp.as_str()),
        ));
    }
    Ok(ControllerKind { strategy, grasp })
}

/// `[object]`, if any: the primitive, its size and its pose override.
fn object_section(doc: &toml::Table) -> std::result::Result<Option<ObjectPlacement>, Bad> {
    Ok(match doc.get("object") {
        Some(value) => {
            let section: ObjectSection = decode_section("object", Some(value), ObjectSection::default())?;
            Some(object_from_section(&section).map_err(|(field, m)| (format!("object.{field}"), m))?)
        }
        None => None,
    })
}

/// `[hand]`, checked (the disabled actuators' names, their commands' magnitude), and the URDF
/// it names, resolved.
fn hand_section(doc: &toml::Table) -> std::result::Result<(HandSection, Option<PathBuf>), Bad> {
    let hand: HandSection = decode_section("hand", doc.get("hand"), HandSection::default())?;
    Rules::new("hand").ge0("joint_damping", hand.joint_damping, ANGULAR_DAMPING)?;
    for (name, value) in &hand.disabled_actuators {
        // Within the actuator's range is checked against the hand ([`Profile::controller`]).
        Rules::new("hand.disabled_actuators").signed(name, *value, ANGLE)?;
        if !ACTUATOR_JOINTS
            .iter()
            .any(|(n, _)| n == name || n.strip_prefix("rh_") == Some(name))
        {
            return Err((
                format!("hand.disabled_actuators.{name}"),
                format!("unknown actuator (expected one of {})", actuator_names()),
            ));
        }
    }
    let urdf = match &hand.urdf {
        Some(u) => Some(resolve_urdf(u).ok_or_else(|| ("hand.urdf".to_string(), format!("no such file '{}'", u.display())))?),
        None => None,
    };
    Ok((hand, urdf))
}

/// `[timing]`, checked, and its integrator.
fn timing_section(doc: &toml::Table) -> std::result::Result<(TimingSection, Integrator), Bad> {
    let timing: TimingSection = decode_section("timing", doc.get("timing"), TimingSection::default())?;
    if !(TICK_S_RANGE.0..=TICK_S_RANGE.1).contains(&timing.tick_s) {
        return Err((
            "timing.tick_s".into(),
            format!(
                "must be in [{}, {}] s (a loop of 10 Hz to 20 kHz), got {}",
                TICK_S_RANGE.0, TICK_S_RANGE.1, timing.tick_s
            ),
        ));
    }
    if !(1..=MAX_SUBSTEPS).contains(&timing.substeps) {
        return Err((
            "timing.substeps".into(),
            format!("must be in [1, {MAX_SUBSTEPS}], got {}", timing.substeps),
        ));
    }
    let integrator = match timing.integrator {
        IntegratorName::ExplicitEuler => Integrator::ExplicitEuler,
        IntegratorName::SemiImplicitEuler => Integrator::SemiImplicitEuler,
        IntegratorName::Rk4 => Integrator::Rk4,
    };
    Ok((timing, integrator))
}

/// `[actuation]`, checked; its per-actuator tables merged onto the defaults'.
fn actuation_section(doc: &toml::Table) -> std::result::Result<ActuationParams, Bad> {
    let actuation: ActuationParams = decode_section("actuation", doc.get("actuation"), ActuationParams::default())?;
    let actuation = actuation.merged_onto_defaults();
    actuation.validate(&Rules::new("actuation"))?;
    Ok(actuation)
}

fn actuator_names() -> String {
    ACTUATOR_JOINTS.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
}

/// A relative URDF path is looked up from the current directory, then from the repository root.
fn resolve_urdf(path: &Path) -> Option<PathBuf> {
    if path.exists() {
        return Some(path.to_owned());
    }
    if path.is_relative() {
        let p = crate::project_path(&path.to_string_lossy());
        if p.exists() {
            return Some(p);
        }
    }
    None
}

fn object_from_section(s: &ObjectSection) -> std::result::Result<ObjectPlacement, Bad> {
    let shape = s
        .shape
        .ok_or_else(|| ("shape".to_string(), "missing (\"cylinder\", \"sphere\" or \"box\")".to_string()))?;
    let size = |name: &str, v: f64| -> std::result::Result<f64, Bad> {
        if v.is_finite() && v > 0.0 && v <= MAX_OBJECT_SIZE_M {
            Ok(v)
        } else {
            Err((name.to_string(), format!("must be in (0, {MAX_OBJECT_SIZE_M}] m, got {v}")))
        }
    };
    let need = |name: &str, v: Option<f64>| v.ok_or_else(|| (name.to_string(), format!("missing: a {} needs it (m)", shape_str(shape))));
    let forbid = |name: &str, present: bool| -> std::result::Result<(), Bad> {
        if present {
            Err((
                name.to_string(),
                format!(
                    "not a field of a {} (cylinder: radius, half_length; sphere: radius; box: half_extents)",
                    shape_str(shape)
                ),
            ))
        } else {
            Ok(())
        }
    };
    let spec = match shape {
        ShapeName::Cylinder => {
            forbid("half_extents", s.half_extents.is_some())?;
            ObjectSpec::Cylinder {
                radius: size("radius", need("radius", s.radius)?)?,
                half_length: size("half_length", need("half_length", s.half_length)?)?,
            }
        }
        ShapeName::Sphere => {
            forbid("half_length", s.half_length.is_some())?;
            forbid("half_extents", s.half_extents.is_some())?;
            ObjectSpec::Sphere {
                radius: size("radius", need("radius", s.radius)?)?,
            }
        }
        ShapeName::Box => {
            forbid("radius", s.radius.is_some())?;
            forbid("half_length", s.half_length.is_some())?;
            let e = s.half_extents.ok_or_else(|| {
                (
                    "half_extents".to_string(),
                    "missing: a box needs half_extents = [t, w, h] (m)".to_string(),
                )
            })?;
            for (i, v) in e.iter().enumerate() {
                size(&format!("half_extents[{i}]"), *v)?;
            }
            ObjectSpec::Box { half_extents: e }
        }
    };
    let r = Rules { prefix: String::new() };
    if let Some(p) = &s.position {
        r.point("position", p, COORDINATE)?;
    }
    if let Some(a) = &s.rpy {
        r.point("rpy", a, ANGLE)?;
    }
    if s.rpy.is_some() && s.position.is_none() {
        return Err((
            "rpy".into(),
            "needs position: an orientation overrides the placement policy only together with the position".into(),
        ));
    }
    Ok(ObjectPlacement {
        spec,
        position: s.position,
        rpy: s.rpy,
    })
}

fn shape_str(s: ShapeName) -> &'static str {
    match s {
        ShapeName::Cylinder => "cylinder",
        ShapeName::Sphere => "sphere",
        ShapeName::Box => "box",
    }
}

/// Object against controller: object-centric controllers need their primitive; only they
/// place an object.
fn check_object(kind: ControllerKind, params: &ControllerParams, placement: Option<&ObjectPlacement>) -> std::result::Result<(), Bad> {
    if kind.strategy != Strategy::ObjectCentric {
        if let Some(p) = placement {
            if p.position.is_some() {
                return Err((
                    "object.position".into(),
                    format!("the {kind} controller has no object model to place (position/rpy are for object-centric controllers)"),
                ));
            }
        }
        return Ok(());
    }
    let Some(p) = placement else {
        return Err((
            "object".into(),
            format!("the {kind} controller needs an [object] section (shape and size)"),
        ));
    };
    let wanted = match kind.grasp {
        Grasp::MediumWrap => "cylinder",
        Grasp::PowerSphere => "sphere",
        Grasp::LateralPinch => "box",
    };
    if p.spec.kind() != wanted {
        return Err((
            "object.shape".into(),
            format!("the {kind} controller grasps a {wanted}, not a {}", p.spec.kind()),
        ));
    }
    params.definition().check_object(&p.spec)
}

fn decode_params(kind: ControllerKind, user: Option<&toml::Value>) -> std::result::Result<ControllerParams, Bad> {
    // `parse_profile` has refused the kinds without a controller
    let defaults = ControllerParams::defaults(kind).map_err(|e| ("controller.grasp".to_string(), e.to_string()))?;
    defaults.definition().decode("parameters", user)
}

fn check_params(params: &ControllerParams) -> std::result::Result<(), Bad> {
    params.definition().validate(&Rules::new("parameters"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rules::join_key;

    #[test]
    fn object_specs_parse() {
        let p = ObjectPlacement::parse("cylinder:radius=0.03,half_length=0.1").unwrap();
        assert_eq!(
            p.spec,
            ObjectSpec::Cylinder {
                radius: 0.03,
                half_length: 0.1
            }
        );
        let p = ObjectPlacement::parse("box:half_extents=0.015/0.065/0.05,position=0.05/-0.03/0.37,rpy=0/0/0.1").unwrap();
        assert_eq!(p.position, Some([0.05, -0.03, 0.37]));
        assert!(p.pose().is_some());
        for (bad, field) in [
            ("sphere:radius=-0.04", "radius"),
            ("sphere:radius=abc", "radius"),
            ("sphere:diameter=0.04", "diameter"),
            ("cone:radius=0.04", "shape"),
            ("cylinder:radius=0.03", "half_length"),
            ("box:half_extents=0.01/0.02", "half_extents"),
            ("sphere:radius=0.04,rpy=0/0/1", "rpy"),
            ("sphere:radius=0.04,radius=0.05", "radius"),
        ] {
            let e = ObjectPlacement::parse(bad).unwrap_err().to_string();
            assert!(e.contains(field), "{bad}: {e}");
        }
    }

    #[test]
    fn syntax_errors_name_the_line_key() {
        let e = Profile::parse(
            "[controller]\nstrategy = \"hand-centric\"\ngrasp = \"medium-wrap\"\n[parameters]\ncart_stiffness = 1.0.0\n",
            "x.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("parameters.cart_stiffness"), "{e}");
    }

    /// Every numeric key of every controller's profile, with each section's defaults filled
    /// in: NaN, ±inf and ±1e300 (and, for integers, −1 and i64::MAX) are rejected with an error
    /// naming that key. A key added without a range fails here.
    #[test]
    fn every_numeric_key_has_a_range() {
        fn numeric_leaves(v: &toml::Value, key: String, out: &mut Vec<(String, bool)>) {
            match v {
                toml::Value::Float(_) => out.push((key, false)),
                toml::Value::Integer(_) => out.push((key, true)),
                toml::Value::Array(a) => a
                    .iter()
                    .enumerate()
                    .for_each(|(i, x)| numeric_leaves(x, format!("{key}[{i}]"), out)),
                toml::Value::Table(t) => t.iter().for_each(|(k, x)| numeric_leaves(x, join_key(&key, k), out)),
                _ => {}
            }
        }
        fn set(v: &mut toml::Value, key: &str, new: toml::Value) {
            let (head, rest) = match key.find(['.', '[']) {
                Some(0) => {
                    let close = key.find(']').unwrap();
                    let i: usize = key[1..close].parse().unwrap();
                    let rest = key[close + 1..].trim_start_matches('.');
                    let slot = &mut v.as_array_mut().unwrap()[i];
                    return if rest.is_empty() { *slot = new } else { set(slot, rest, new) };
                }
                Some(n) => (&key[..n], key[n..].trim_start_matches('.')),
                None => (key, ""),
            };
            let slot = v.as_table_mut().unwrap().get_mut(head).unwrap();
            if rest.is_empty() {
                *slot = new;
            } else {
                set(slot, rest, new);
            }
        }
        let kinds = [
            ("hand-centric", "medium-wrap", None),
            ("hand-centric", "power-sphere", None),
            ("hand-centric", "lateral-pinch", None),
            (
                "object-centric",
                "medium-wrap",
                Some("shape = \"cylinder\"\nradius = 0.03\nhalf_length = 0.1"),
            ),
            ("object-centric", "power-sphere", Some("shape = \"sphere\"\nradius = 0.04")),
            (
                "object-centric",
                "lateral-pinch",
                Some("shape = \"box\"\nhalf_extents = [0.015, 0.065, 0.05]"),
            ),
            ("feedback", "medium-wrap", None),
        ];
        let mut checked = 0;
        for (strategy, grasp, object) in kinds {
            let mut text = format!("[controller]\nstrategy = \"{strategy}\"\ngrasp = \"{grasp}\"\n");
            if let Some(o) = object {
                text += &format!("[object]\n{o}\nposition = [0.0, -0.05, 0.33]\nrpy = [0.0, 0.0, 0.1]\n");
            }
            text += "[hand]\njoint_damping = 0.0001\ndisabled_actuators = { rh_RFJ0 = 0.0 }\n";
            let base = Profile::parse(&text, "base.toml").unwrap();
            // The controller's defaults, written out, so that every parameter is in the file.
            let mut doc: toml::Value = toml::from_str(&text).unwrap();
            let params = match &base.config.params {
                ControllerParams::TpMediumWrap(p) => toml::Value::try_from(p),
                ControllerParams::TpPowerSphere(p) => toml::Value::try_from(p),
                ControllerParams::TpLateralPinch(p) => toml::Value::try_from(p),
                ControllerParams::OcMediumWrap(p) => toml::Value::try_from(p),
                ControllerParams::OcPowerSphere(p) => toml::Value::try_from(p),
                ControllerParams::OcLateralPinch(p) => toml::Value::try_from(p),
                ControllerParams::FeedbackMediumWrap(p) => toml::Value::try_from(p),
            }
            .unwrap();
            let t = doc.as_table_mut().unwrap();
            t.insert("parameters".into(), params);
            t.insert("timing".into(), toml::Value::try_from(TimingSection::default()).unwrap());
            t.insert("actuation".into(), toml::Value::try_from(ActuationParams::effort()).unwrap());
            Profile::parse(&toml::to_string(&doc).unwrap(), "full.toml").expect("the defaults are in range");
            let mut keys = Vec::new();
            numeric_leaves(&doc, String::new(), &mut keys);
            assert!(keys.len() > 10, "{keys:?}");
            for (key, integer) in keys {
                let bad: Vec<toml::Value> = if integer {
                    vec![(-1).into(), i64::MAX.into(), 1e300.into()]
                } else {
                    [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300]
                        .map(toml::Value::from)
                        .to_vec()
                };
                for value in bad {
                    let mut d = doc.clone();
                    set(&mut d, &key, value.clone());
                    let e = match Profile::parse(&toml::to_string(&d).unwrap(), "bad.toml") {
                        Ok(_) => panic!("{strategy} {grasp}: {key} = {value} accepted"),
                        Err(e) => e.to_string(),
                    };
                    let named = key.split('[').next().unwrap();
                    assert!(e.contains(named), "{strategy} {grasp}: {key} = {value}: {e}");
                    checked += 1;
                }
            }
        }
        assert!(checked > 500, "{checked}");
    }

    /// The loop's timing and the held commands of disabled actuators are bounded.
    #[test]
    fn timing_and_disabled_actuators_are_bounded() {
        let head = "[controller]\nstrategy = \"hand-centric\"\ngrasp = \"power-sphere\"\n";
        for (extra, key, why) in [
            ("[timing]\ntick_s = 1e-9\n", "timing.tick_s", "[0.00005, 0.1]"),
            ("[timing]\ntick_s = 1e6\n", "timing.tick_s", "[0.00005, 0.1]"),
            ("[timing]\nsubsteps = 1000000000\n", "timing.substeps", "[1, 1000]"),
            ("[timing]\nsubsteps = 0\n", "timing.substeps", "[1, 1000]"),
            (
                "[hand]\ndisabled_actuators = { rh_RFJ0 = 1e300 }\n",
                "hand.disabled_actuators.rh_RFJ0",
                "rad",
            ),
        ] {
            let e = Profile::parse(&format!("{head}{extra}"), "p.toml").unwrap_err().to_string();
            assert!(e.contains(key) && e.contains(why), "{extra}: {e}");
        }
        // In the sign-and-magnitude range but outside RFJ0's [0, π]: refused against the hand.
        let p = Profile::parse(&format!("{head}[hand]\ndisabled_actuators = {{ RFJ0 = 4.0 }}\n"), "p.toml").unwrap();
        let hand = ShadowHand::project_default().unwrap();
        let e = p.controller(&hand).err().expect("refused").to_string();
        assert!(e.contains("hand.disabled_actuators.RFJ0") && e.contains("actuator's range"), "{e}");
        let p = Profile::parse(&format!("{head}[hand]\ndisabled_actuators = {{ RFJ0 = 0.5 }}\n"), "p.toml").unwrap();
        assert!(p.controller(&hand).is_ok());
    }
}
