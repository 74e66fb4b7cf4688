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
//! ```
//!
//! Every section is decoded with serde, unknown keys rejected at every level, and every value
//! is validated before anything is built. Every error is a [`GraspError::Profile`] naming the
//! file and the dotted key (`parameters.base_stiffness`, `object.radius`, `controller.grasp`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use vm_core::{Integrator, Pose, Settings, Vec3};

use crate::controller::{Controller, ControllerConfig, ControllerKind, ControllerParams, Grasp, Strategy};
use crate::controllers::{
    feedback_medium_wrap, oc_lateral_pinch, oc_medium_wrap, oc_power_sphere, tp_lateral_pinch, tp_medium_wrap, tp_power_sphere, HandParams,
};
use crate::error::{GraspError, Result};
use crate::grip::Grip;
use crate::hand::{ShadowHand, ACTUATOR_JOINTS};
use crate::object::ObjectSpec;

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
const SECTIONS: [&str; 5] = ["controller", "object", "hand", "timing", "parameters"];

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
        match &self.config.params {
            ControllerParams::TpMediumWrap(p) => p.schedule.t_end + 5.0,
            ControllerParams::TpPowerSphere(p) => p.t_end + 5.0,
            ControllerParams::TpLateralPinch(p) => p.t_end + 5.0,
            ControllerParams::FeedbackMediumWrap(p) => p.wrap.schedule.t_end + 5.0,
            ControllerParams::OcMediumWrap(_) | ControllerParams::OcPowerSphere(_) | ControllerParams::OcLateralPinch(_) => 15.0,
        }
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

/// (dotted key, message).
type Bad = (String, String);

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

    // [controller]
    let controller: ControllerSection = decode("controller", doc.get("controller"), ControllerSection::default())?;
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
    let kind = ControllerKind { strategy, grasp };

    // [object]
    let placement = match doc.get("object") {
        Some(value) => {
            let section: ObjectSection = decode("object", Some(value), ObjectSection::default())?;
            Some(object_from_section(&section).map_err(|(field, m)| (format!("object.{field}"), m))?)
        }
        None => None,
    };

    // [hand]
    let hand: HandSection = decode("hand", doc.get("hand"), HandSection::default())?;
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

    // [timing]
    let timing: TimingSection = decode("timing", doc.get("timing"), TimingSection::default())?;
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
    if let (ControllerParams::OcLateralPinch(lp), ObjectSpec::Box { half_extents: [_, w, h] }) = (params, p.spec) {
        if w <= lp.slider_margin || h <= lp.slider_margin {
            return Err((
                "object.half_extents".into(),
                format!(
                    "the half width ({w} m) and half height ({h} m) must exceed parameters.slider_margin ({} m)",
                    lp.slider_margin
                ),
            ));
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Generic decoding with the key of any failure.

/// The error of a TOML syntax error, keyed by the line's `table.key` where it can be told.
fn syntax_error(text: &str, e: &toml::de::Error) -> Bad {
    let message = e.message().trim().to_string();
    let Some(span) = e.span() else {
        return ("(toml)".into(), message);
    };
    let line_no = text[..span.start.min(text.len())].matches('\n').count();
    let lines: Vec<&str> = text.lines().collect();
    let mut table = String::new();
    for l in lines.iter().take(line_no + 1).rev() {
        let t = l.trim();
        if t.starts_with('[') {
            table = t.trim_matches(|c| c == '[' || c == ']').trim().to_string();
            break;
        }
    }
    let line = lines.get(line_no).copied().unwrap_or("").trim();
    let key = if line.starts_with('[') {
        line.trim_matches(|c| c == '[' || c == ']').trim().to_string()
    } else {
        match line.split_once('=') {
            Some((k, _)) if !k.trim().is_empty() => {
                let k = k.trim().trim_matches('"');
                if table.is_empty() {
                    k.to_string()
                } else {
                    format!("{table}.{k}")
                }
            }
            _ if !table.is_empty() => table,
            _ => "(toml)".into(),
        }
    };
    (key, format!("{message} (line {})", line_no + 1))
}

fn join_key(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// Every float of the document must be finite (TOML has `inf` and `nan`).
fn check_finite(table: &toml::Table, prefix: &str) -> std::result::Result<(), Bad> {
    fn value(v: &toml::Value, key: &str) -> std::result::Result<(), Bad> {
        match v {
            toml::Value::Float(f) if !f.is_finite() => Err((key.to_string(), format!("must be finite, got {f}"))),
            toml::Value::Array(a) => a.iter().enumerate().try_for_each(|(i, x)| value(x, &format!("{key}[{i}]"))),
            toml::Value::Table(t) => check_finite(t, key),
            _ => Ok(()),
        }
    }
    table.iter().try_for_each(|(k, v)| value(v, &join_key(prefix, k)))
}

/// Paths of the user's leaves: values that are not tables, or tables where the defaults have
/// none (unknown sub-tables, tables in place of scalars).
fn leaves(user: &toml::Table, defaults: Option<&toml::Table>, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    for (k, v) in user {
        path.push(k.clone());
        let default_table = defaults.and_then(|d| d.get(k)).and_then(|d| d.as_table());
        match (v.as_table(), default_table) {
            (Some(t), Some(d)) => leaves(t, Some(d), path, out),
            _ => out.push(path.clone()),
        }
        path.pop();
    }
}

fn set_path(table: &mut toml::Table, path: &[String], value: toml::Value) {
    if path.len() == 1 {
        table.insert(path[0].clone(), value);
        return;
    }
    let entry = table
        .entry(path[0].clone())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    if !entry.is_table() {
        *entry = toml::Value::Table(toml::Table::new());
    }
    set_path(entry.as_table_mut().expect("table"), &path[1..], value);
}

fn get_path<'a>(table: &'a toml::Table, path: &[String]) -> &'a toml::Value {
    let v = &table[&path[0]];
    if path.len() == 1 {
        v
    } else {
        get_path(v.as_table().expect("leaves walk tables"), &path[1..])
    }
}

/// Decodes a section into `T` (deny_unknown_fields, default). Any failure is pinned to the one
/// key that causes it: each of the user's leaves is tried alone on top of the defaults.
fn decode<T: DeserializeOwned + Serialize>(section: &str, user: Option<&toml::Value>, defaults: T) -> std::result::Result<T, Bad> {
    let Some(user) = user else { return Ok(defaults) };
    let Some(user_table) = user.as_table() else {
        return Err((section.to_string(), format!("must be a table, got a {}", user.type_str())));
    };
    let default_table = toml::Table::try_from(&defaults).expect("defaults serialise to TOML");
    let mut paths = Vec::new();
    leaves(user_table, Some(&default_table), &mut Vec::new(), &mut paths);
    for path in &paths {
        let mut candidate = default_table.clone();
        set_path(&mut candidate, path, get_path(user_table, path).clone());
        if let Err(e) = toml::Value::Table(candidate).try_into::<T>() {
            let key = format!("{section}.{}", path.join("."));
            let mut message = e.message().trim().to_string();
            // serde: "unknown field `x`, expected one of `a`, `b`".
            if let Some(rest) = message.strip_prefix("unknown field") {
                let expected = rest.split_once(", ").map(|(_, e)| e).unwrap_or("");
                message = format!("unknown key; {expected}").trim_end_matches("; ").to_string();
            }
            return Err((key, message));
        }
    }
    user.clone()
        .try_into::<T>()
        .map_err(|e| (section.to_string(), e.message().trim().to_string()))
}

fn decode_params(kind: ControllerKind, user: Option<&toml::Value>) -> std::result::Result<ControllerParams, Bad> {
    use Grasp::*;
    use Strategy::*;
    let s = "parameters";
    Ok(match (kind.strategy, kind.grasp) {
        (HandCentric, MediumWrap) => ControllerParams::TpMediumWrap(decode(s, user, Default::default())?),
        (HandCentric, PowerSphere) => ControllerParams::TpPowerSphere(decode(s, user, Default::default())?),
        (HandCentric, LateralPinch) => ControllerParams::TpLateralPinch(decode(s, user, Default::default())?),
        (ObjectCentric, MediumWrap) => ControllerParams::OcMediumWrap(decode(s, user, Default::default())?),
        (ObjectCentric, PowerSphere) => ControllerParams::OcPowerSphere(decode(s, user, Default::default())?),
        (ObjectCentric, LateralPinch) => ControllerParams::OcLateralPinch(decode(s, user, Default::default())?),
        (Feedback, _) => ControllerParams::FeedbackMediumWrap(decode(s, user, Default::default())?),
    })
}

// ---------------------------------------------------------------------------------------------
// Per-field rules. Every parameter is destructured without `..`, so a new field cannot be
// added without a rule (or an explicit "any finite value").

struct Rules {
    prefix: String,
}

impl Rules {
    fn new(prefix: &str) -> Self {
        Rules { prefix: prefix.into() }
    }
    fn sub(&self, name: &str) -> Self {
        Rules::new(&format!("{}.{name}", self.prefix))
    }
    fn key(&self, name: &str) -> String {
        join_key(&self.prefix, name)
    }
    /// Gains, stiffnesses, dampings, rates, lengths: in [0, the quantity's largest].
    fn ge0(&self, name: &str, v: f64, q: Quantity) -> std::result::Result<(), Bad> {
        if (0.0..=q.max).contains(&v) {
            Ok(())
        } else {
            Err((self.key(name), format!("must be in [0, {}] {}, got {v}", q.max, q.unit)))
        }
    }
    /// Masses, widths, ratios: in (0, the quantity's largest].
    fn gt0(&self, name: &str, v: f64, q: Quantity) -> std::result::Result<(), Bad> {
        if v > 0.0 && v <= q.max {
            Ok(())
        } else {
            Err((self.key(name), format!("must be in (0, {}] {}, got {v}", q.max, q.unit)))
        }
    }
    /// Angles, world coordinates, signed forces: in [−largest, largest].
    fn signed(&self, name: &str, v: f64, q: Quantity) -> std::result::Result<(), Bad> {
        if v.abs() <= q.max {
            Ok(())
        } else {
            Err((self.key(name), format!("must be in [-{}, {}] {}, got {v}", q.max, q.max, q.unit)))
        }
    }
    /// A point (m, each coordinate signed).
    fn point(&self, name: &str, v: &[f64; 3], q: Quantity) -> std::result::Result<(), Bad> {
        for (i, x) in v.iter().enumerate() {
            self.signed(&format!("{name}[{i}]"), *x, q)?;
        }
        Ok(())
    }
    /// The end of a ramp of the grasp coordinate that starts at c = 0: 0 < c ≤ 1.
    fn ramp_end(&self, name: &str, v: f64) -> std::result::Result<(), Bad> {
        if v > 0.0 && v <= 1.0 {
            Ok(())
        } else {
            Err((self.key(name), format!("must be in (0, 1] (a grasp-coordinate fraction), got {v}")))
        }
    }
    /// The start of a ramp that ends at c = 1: 0 ≤ c < 1.
    fn ramp_start(&self, name: &str, v: f64) -> std::result::Result<(), Bad> {
        if (0.0..1.0).contains(&v) {
            Ok(())
        } else {
            Err((self.key(name), format!("must be in [0, 1) (a grasp-coordinate fraction), got {v}")))
        }
    }
    /// `name` must come after `earlier`.
    fn after(&self, name: &str, v: f64, earlier: &str, e: f64, unit: &str) -> std::result::Result<(), Bad> {
        if v > e {
            Ok(())
        } else {
            Err((self.key(name), format!("must be greater than {earlier} ({e}{unit}), got {v}{unit}")))
        }
    }
}

fn check_params(params: &ControllerParams) -> std::result::Result<(), Bad> {
    let r = Rules::new("parameters");
    match params {
        ControllerParams::TpMediumWrap(p) => check_tp_medium_wrap(&r, p),
        ControllerParams::TpPowerSphere(p) => check_tp_power_sphere(&r, p),
        ControllerParams::TpLateralPinch(p) => check_tp_lateral_pinch(&r, p),
        ControllerParams::OcMediumWrap(p) => check_oc_medium_wrap(&r, p),
        ControllerParams::OcPowerSphere(p) => check_oc_power_sphere(&r, p),
        ControllerParams::OcLateralPinch(p) => check_oc_lateral_pinch(&r, p),
        ControllerParams::FeedbackMediumWrap(p) => check_feedback(&r, p),
    }
}

/// What a `[parameters]` number measures: its unit and the largest magnitude accepted.
#[derive(Clone, Copy, Debug)]
pub struct Quantity {
    /// SI unit (empty for a ratio).
    pub unit: &'static str,
    /// Largest magnitude accepted: far above any value the thesis's controllers use (their
    /// defaults and the project's profiles are 1–4 orders of magnitude below), low enough that
    /// a typo of a few orders of magnitude, `1e300` or `inf` is an error, not a silently
    /// unstable or inert controller.
    pub max: f64,
}

/// Translational stiffness (N/m).
pub const LINEAR_STIFFNESS: Quantity = Quantity { unit: "N/m", max: 1e5 };
/// Translational damping (N·s/m).
pub const LINEAR_DAMPING: Quantity = Quantity { unit: "N·s/m", max: 1e4 };
/// Rotational stiffness (N·m/rad).
pub const ANGULAR_STIFFNESS: Quantity = Quantity {
    unit: "N·m/rad", max: 1e3
};
/// Rotational damping (N·m·s/rad).
pub const ANGULAR_DAMPING: Quantity = Quantity {
    unit: "N·m·s/rad",
    max: 1e2,
};
/// A time of the grasp schedule (s).
pub const SCHEDULE_TIME: Quantity = Quantity { unit: "s", max: 3600.0 };
/// A length, offset or margin in the hand (m).
pub const LENGTH: Quantity = Quantity { unit: "m", max: 1.0 };
/// A world coordinate of a placement or a point in a finger frame (m, signed).
pub const COORDINATE: Quantity = Quantity { unit: "m", max: 2.0 };
/// A virtual mass or inertance (kg).
pub const MASS: Quantity = Quantity { unit: "kg", max: 100.0 };
/// A dimensionless ratio or factor.
pub const RATIO: Quantity = Quantity { unit: "", max: 100.0 };
/// An exponential decay rate with distance (1/m).
pub const DECAY: Quantity = Quantity { unit: "1/m", max: 1e5 };
/// A joint angle or angular band (rad, signed): two turns.
pub const ANGLE: Quantity = Quantity {
    unit: "rad",
    max: 2.0 * std::f64::consts::TAU,
};
/// A virtual force (N, signed).
pub const FORCE: Quantity = Quantity { unit: "N", max: 1e3 };

/// Most knots of a rail spline (`rail_knots`): the thesis's rails have 3.
pub const MAX_RAIL_KNOTS: usize = 64;

const N_M: Quantity = LINEAR_STIFFNESS;
const NS_M: Quantity = LINEAR_DAMPING;
const NM_RAD: Quantity = ANGULAR_STIFFNESS;
const NMS_RAD: Quantity = ANGULAR_DAMPING;
const S: Quantity = SCHEDULE_TIME;
const M: Quantity = LENGTH;

fn check_tp_medium_wrap(r: &Rules, p: &tp_medium_wrap::Params) -> std::result::Result<(), Bad> {
    let tp_medium_wrap::Params {
        rail_knots,
        cart_inertance,
        cart_stiffness,
        cart_damping,
        fingertip_stiffness,
        fingertip_damping,
        thumb_stiffness,
        thumb_damping,
        thumb_abduction_damping,
        joint_stiffness,
        thumb_repulsion_force, // N, any sign: negative repels, 0 = off
        thumb_repulsion_width,
        schedule,
    } = p;
    r.signed("thumb_repulsion_force", *thumb_repulsion_force, FORCE)?;
    if !(2..=MAX_RAIL_KNOTS).contains(&rail_knots.len()) {
        return Err((
            r.key("rail_knots"),
            format!("needs 2 to {MAX_RAIL_KNOTS} knots, got {}", rail_knots.len()),
        ));
    }
    for (i, k) in rail_knots.iter().enumerate() {
        r.point(&format!("rail_knots[{i}]"), k, COORDINATE)?;
    }
    for i in 1..rail_knots.len() {
        if rail_knots[i] == rail_knots[i - 1] {
            return Err((format!("{}[{i}]", r.key("rail_knots")), "repeats the previous knot".into()));
        }
    }
    r.gt0("cart_inertance", *cart_inertance, MASS)?;
    r.ge0("cart_stiffness", *cart_stiffness, N_M)?;
    r.ge0("cart_damping", *cart_damping, NS_M)?;
    r.ge0("fingertip_stiffness", *fingertip_stiffness, N_M)?;
    r.ge0("fingertip_damping", *fingertip_damping, NS_M)?;
    r.ge0("thumb_stiffness", *thumb_stiffness, N_M)?;
    r.ge0("thumb_damping", *thumb_damping, NS_M)?;
    r.ge0("thumb_abduction_damping", *thumb_abduction_damping, NMS_RAD)?;
    r.ge0("joint_stiffness", *joint_stiffness, NM_RAD)?;
    r.gt0("thumb_repulsion_width", *thumb_repulsion_width, M)?;
    let s = r.sub("schedule");
    let tp_medium_wrap::ScheduleParams {
        t_start,
        t_end,
        rail_travel,
        thumb_rest_length,
        thumb_rest_end,
        thj4_open,   // rad, any angle
        thj4_closed, // rad, any angle
        thj4_end,
        thj4_stiffness,
        thj4_release_end,
    } = schedule;
    s.signed("thj4_open", *thj4_open, ANGLE)?;
    s.signed("thj4_closed", *thj4_closed, ANGLE)?;
    s.ge0("t_start", *t_start, S)?;
    s.ge0("t_end", *t_end, S)?;
    s.after("t_end", *t_end, "t_start", *t_start, " s")?;
    s.ge0("rail_travel", *rail_travel, M)?;
    s.ge0("thumb_rest_length", *thumb_rest_length, M)?;
    s.ramp_end("thumb_rest_end", *thumb_rest_end)?;
    s.ramp_end("thj4_end", *thj4_end)?;
    s.ge0("thj4_stiffness", *thj4_stiffness, NM_RAD)?;
    s.ramp_end("thj4_release_end", *thj4_release_end)
}

fn check_tp_power_sphere(r: &Rules, p: &tp_power_sphere::Params) -> std::result::Result<(), Bad> {
    let tp_power_sphere::Params {
        stiffness,
        damping,
        lfj5_stiffness,
        wrist_stiffness,
        wrist_damping,
        t_start,
        t_end,
        spacing_angle, // rad, any angle
        spread_end,
        thumb_opposition, // rad
        mcp_angle,        // rad
        mcp_start,
        mcp_end,
        pip_angle, // rad
        pip_start,
        pip_end,
        dip_angle, // rad
        dip_start,
        thj5_angle,   // rad
        thj2_angle,   // rad
        thj1_angle,   // rad
        thj5_ramp: _, // enum, checked by serde
    } = p;
    r.signed("spacing_angle", *spacing_angle, ANGLE)?;
    r.signed("thumb_opposition", *thumb_opposition, ANGLE)?;
    r.signed("mcp_angle", *mcp_angle, ANGLE)?;
    r.signed("pip_angle", *pip_angle, ANGLE)?;
    r.signed("dip_angle", *dip_angle, ANGLE)?;
    r.signed("thj5_angle", *thj5_angle, ANGLE)?;
    r.signed("thj2_angle", *thj2_angle, ANGLE)?;
    r.signed("thj1_angle", *thj1_angle, ANGLE)?;
    r.ge0("stiffness", *stiffness, NM_RAD)?;
    r.ge0("damping", *damping, NMS_RAD)?;
    r.ge0("lfj5_stiffness", *lfj5_stiffness, NM_RAD)?;
    r.ge0("wrist_stiffness", *wrist_stiffness, NM_RAD)?;
    r.ge0("wrist_damping", *wrist_damping, NMS_RAD)?;
    r.ge0("t_start", *t_start, S)?;
    r.ge0("t_end", *t_end, S)?;
    r.after("t_end", *t_end, "t_start", *t_start, " s")?;
    r.ramp_end("spread_end", *spread_end)?;
    r.ramp_start("mcp_start", *mcp_start)?;
    r.after("mcp_end", *mcp_end, "mcp_start", *mcp_start, "")?;
    r.ramp_end("mcp_end", *mcp_end)?;
    r.ramp_start("pip_start", *pip_start)?;
    r.after("pip_end", *pip_end, "pip_start", *pip_start, "")?;
    r.ramp_end("pip_end", *pip_end)?;
    r.ramp_start("dip_start", *dip_start)
}

fn check_tp_lateral_pinch(r: &Rules, p: &tp_lateral_pinch::Params) -> std::result::Result<(), Bad> {
    let tp_lateral_pinch::Params {
        t_start,
        t_end,
        thumb_target_offset, // m, any point of the index middle frame
        thumb_stiffness,
        phase1_end,
        thumb_damping,
        inward_start,
        target_motion: _, // enum
        thj1_target,      // rad
        thj1_stiffness,
        ffj2_target, // rad
        ffj2_stiffness,
        ffj2_start,
        lfj5_stiffness,
        ffj4_stiffness,
        j4_stiffness,
        joint_limit_stiffness,
    } = p;
    r.point("thumb_target_offset", thumb_target_offset, COORDINATE)?;
    r.signed("thj1_target", *thj1_target, ANGLE)?;
    r.signed("ffj2_target", *ffj2_target, ANGLE)?;
    r.ge0("t_start", *t_start, S)?;
    r.ge0("t_end", *t_end, S)?;
    r.after("t_end", *t_end, "t_start", *t_start, " s")?;
    r.ge0("thumb_stiffness", *thumb_stiffness, N_M)?;
    r.ramp_end("phase1_end", *phase1_end)?;
    r.ge0("thumb_damping", *thumb_damping, NS_M)?;
    r.ramp_start("inward_start", *inward_start)?;
    r.ge0("thj1_stiffness", *thj1_stiffness, NM_RAD)?;
    r.ge0("ffj2_stiffness", *ffj2_stiffness, NM_RAD)?;
    r.ramp_start("ffj2_start", *ffj2_start)?;
    r.ge0("lfj5_stiffness", *lfj5_stiffness, NM_RAD)?;
    r.ge0("ffj4_stiffness", *ffj4_stiffness, NM_RAD)?;
    r.ge0("j4_stiffness", *j4_stiffness, NM_RAD)?;
    r.ge0("joint_limit_stiffness", *joint_limit_stiffness, NM_RAD)
}

fn check_oc_medium_wrap(r: &Rules, p: &oc_medium_wrap::Params) -> std::result::Result<(), Bad> {
    let oc_medium_wrap::Params {
        object_stiffness,
        object_damping,
        damper_gate_factor,
        contact_mass,
        base_stiffness,
        phalanx_ratio,
        finger_ratio,
        base_damping,
        max_exponential_damping,
        exponential_decay,
        thumb_damping,
        slider_damping,
        comeback_stiffness,
        wrist_stiffness,
        knuckle_stiffness,
        joint_limit_stiffness,
        placement_margin,
        small_radius,
        small_offset,
        small_placement_y, // m, a world y coordinate
        contact_damping,
        wrap_only_thumb: _, // an enum: serde rejects anything but "attracted" | "free"
        contact_start: _,   // an enum: "top" | "nearest"
        thumb_posture_stiffness,
        distal_coupling_stiffness,
        grip,
    } = p;
    r.signed("small_placement_y", *small_placement_y, COORDINATE)?;
    r.ge0("object_stiffness", *object_stiffness, N_M)?;
    r.ge0("object_damping", *object_damping, NS_M)?;
    r.gt0("damper_gate_factor", *damper_gate_factor, RATIO)?;
    r.gt0("contact_mass", *contact_mass, MASS)?;
    r.ge0("base_stiffness", *base_stiffness, N_M)?;
    r.gt0("phalanx_ratio", *phalanx_ratio, RATIO)?;
    r.gt0("finger_ratio", *finger_ratio, RATIO)?;
    r.ge0("base_damping", *base_damping, NS_M)?;
    r.ge0("max_exponential_damping", *max_exponential_damping, NS_M)?;
    r.ge0("exponential_decay", *exponential_decay, DECAY)?;
    r.ge0("thumb_damping", *thumb_damping, NS_M)?;
    r.ge0("slider_damping", *slider_damping, NS_M)?;
    r.ge0("comeback_stiffness", *comeback_stiffness, N_M)?;
    r.ge0("wrist_stiffness", *wrist_stiffness, NM_RAD)?;
    r.ge0("knuckle_stiffness", *knuckle_stiffness, NM_RAD)?;
    r.ge0("joint_limit_stiffness", *joint_limit_stiffness, NM_RAD)?;
    r.ge0("placement_margin", *placement_margin, M)?;
    r.ge0("small_radius", *small_radius, M)?;
    r.ge0("small_offset", *small_offset, M)?;
    r.ge0("contact_damping", *contact_damping, NS_M)?;
    r.ge0("thumb_posture_stiffness", *thumb_posture_stiffness, NM_RAD)?;
    r.ge0("distal_coupling_stiffness", *distal_coupling_stiffness, NM_RAD)?;
    check_grip(&r.sub("grip"), grip)
}

fn check_oc_power_sphere(r: &Rules, p: &oc_power_sphere::Params) -> std::result::Result<(), Bad> {
    let oc_power_sphere::Params {
        object_stiffness,
        object_damping,
        damper_gate_factor,
        contact_mass,
        contact_inertia_factor,
        base_stiffness,
        phalanx_ratio,
        finger_ratio,
        base_damping,
        max_exponential_damping,
        exponential_decay,
        thumb_damping,
        thumb_fade_radius,
        thumb_fade_wrist_stiffness,
        spacing_stiffness,
        spacing_damping,
        spacing_angle,    // rad
        thumb_opposition, // rad
        thumb_opposition_stiffness,
        wrist_stiffness,
        joint_limit_stiffness,
        small_radius,
        placement_height,       // m, a world z coordinate
        large_placement_height, // m, a world z coordinate
        placement_gap,
        small_placement_y, // m, a world y coordinate
        contact_damping,
        contact_start: _, // an enum: "top" | "nearest"
        thumb_posture_stiffness,
        distal_coupling_stiffness,
        grip,
    } = p;
    r.signed("spacing_angle", *spacing_angle, ANGLE)?;
    r.signed("thumb_opposition", *thumb_opposition, ANGLE)?;
    r.signed("placement_height", *placement_height, COORDINATE)?;
    r.signed("large_placement_height", *large_placement_height, COORDINATE)?;
    r.signed("small_placement_y", *small_placement_y, COORDINATE)?;
    r.ge0("object_stiffness", *object_stiffness, N_M)?;
    r.ge0("object_damping", *object_damping, NS_M)?;
    r.gt0("damper_gate_factor", *damper_gate_factor, RATIO)?;
    r.gt0("contact_mass", *contact_mass, MASS)?;
    r.gt0("contact_inertia_factor", *contact_inertia_factor, RATIO)?;
    r.ge0("base_stiffness", *base_stiffness, N_M)?;
    r.gt0("phalanx_ratio", *phalanx_ratio, RATIO)?;
    r.gt0("finger_ratio", *finger_ratio, RATIO)?;
    r.ge0("base_damping", *base_damping, NS_M)?;
    r.ge0("max_exponential_damping", *max_exponential_damping, NS_M)?;
    r.ge0("exponential_decay", *exponential_decay, DECAY)?;
    r.ge0("thumb_damping", *thumb_damping, NS_M)?;
    r.ge0("thumb_fade_radius", *thumb_fade_radius, M)?;
    r.ge0("thumb_fade_wrist_stiffness", *thumb_fade_wrist_stiffness, NM_RAD)?;
    r.ge0("spacing_stiffness", *spacing_stiffness, NM_RAD)?;
    r.ge0("spacing_damping", *spacing_damping, NMS_RAD)?;
    r.ge0("thumb_opposition_stiffness", *thumb_opposition_stiffness, NM_RAD)?;
    r.ge0("wrist_stiffness", *wrist_stiffness, NM_RAD)?;
    r.ge0("joint_limit_stiffness", *joint_limit_stiffness, NM_RAD)?;
    r.ge0("small_radius", *small_radius, M)?;
    r.ge0("placement_gap", *placement_gap, M)?;
    r.ge0("contact_damping", *contact_damping, NS_M)?;
    r.ge0("thumb_posture_stiffness", *thumb_posture_stiffness, NM_RAD)?;
    r.ge0("distal_coupling_stiffness", *distal_coupling_stiffness, NM_RAD)?;
    check_grip(&r.sub("grip"), grip)
}

fn check_oc_lateral_pinch(r: &Rules, p: &oc_lateral_pinch::Params) -> std::result::Result<(), Bad> {
    let oc_lateral_pinch::Params {
        object_stiffness,
        object_damping,
        damper_gate_factor,
        contact_mass,
        index_normal_stiffness,
        thumb_normal_stiffness,
        tangential_stiffness,
        corner_stiffness,
        corner_damping,
        base_damping,
        max_exponential_damping,
        exponential_decay,
        thumb_damping,
        slider_damping,
        slider_limit_stiffness,
        slider_margin,
        thumb_centring_stiffness,
        thumb_centring_damping,
        joint_limit_stiffness,
        index_face_x, // m, a world x coordinate
        placement_y,  // m, a world y coordinate
        bottom_z,     // m, a world z coordinate
        palm_barrier_stiffness,
        palm_clearance,
        grip,
    } = p;
    r.signed("index_face_x", *index_face_x, COORDINATE)?;
    r.signed("placement_y", *placement_y, COORDINATE)?;
    r.signed("bottom_z", *bottom_z, COORDINATE)?;
    r.ge0("object_stiffness", *object_stiffness, N_M)?;
    r.ge0("object_damping", *object_damping, NS_M)?;
    r.gt0("damper_gate_factor", *damper_gate_factor, RATIO)?;
    r.gt0("contact_mass", *contact_mass, MASS)?;
    r.ge0("index_normal_stiffness", *index_normal_stiffness, N_M)?;
    r.ge0("thumb_normal_stiffness", *thumb_normal_stiffness, N_M)?;
    r.ge0("tangential_stiffness", *tangential_stiffness, N_M)?;
    r.ge0("corner_stiffness", *corner_stiffness, N_M)?;
    r.ge0("corner_damping", *corner_damping, NS_M)?;
    r.ge0("base_damping", *base_damping, NS_M)?;
    r.ge0("max_exponential_damping", *max_exponential_damping, NS_M)?;
    r.ge0("exponential_decay", *exponential_decay, DECAY)?;
    r.ge0("thumb_damping", *thumb_damping, NS_M)?;
    r.ge0("slider_damping", *slider_damping, NS_M)?;
    r.ge0("slider_limit_stiffness", *slider_limit_stiffness, N_M)?;
    r.ge0("slider_margin", *slider_margin, M)?;
    r.ge0("thumb_centring_stiffness", *thumb_centring_stiffness, N_M)?;
    r.ge0("thumb_centring_damping", *thumb_centring_damping, NS_M)?;
    r.ge0("joint_limit_stiffness", *joint_limit_stiffness, NM_RAD)?;
    r.ge0("palm_barrier_stiffness", *palm_barrier_stiffness, N_M)?;
    r.ge0("palm_clearance", *palm_clearance, M)?;
    check_grip(&r.sub("grip"), grip)
}

fn check_grip(r: &Rules, g: &Grip) -> std::result::Result<(), Bad> {
    let Grip {
        squeeze_depth,
        start_s,
        ramp_s,
    } = g;
    r.ge0("squeeze_depth", *squeeze_depth, M)?;
    if *squeeze_depth > MAX_SQUEEZE_DEPTH {
        return Err((
            r.key("squeeze_depth"),
            format!("must be ≤ {MAX_SQUEEZE_DEPTH} m (a squeeze, not a different object), got {squeeze_depth}"),
        ));
    }
    r.ge0("start_s", *start_s, S)?;
    r.ge0("ramp_s", *ramp_s, S)
}

/// The deepest squeeze a profile may ask for (m): 2 cm, more than any finger's servo turns into
/// force before its limit (a finger J3 saturates at 0.1 rad, 1 cm at a 10 cm lever).
const MAX_SQUEEZE_DEPTH: f64 = 0.02;

fn check_feedback(r: &Rules, p: &feedback_medium_wrap::Params) -> std::result::Result<(), Bad> {
    let feedback_medium_wrap::Params {
        wrap,
        feedback_stiffness,
        feedback_band,
        feedback_excluded,
    } = p;
    check_tp_medium_wrap(&r.sub("wrap"), wrap)?;
    r.ge0("feedback_stiffness", *feedback_stiffness, NM_RAD)?;
    r.ge0("feedback_band", *feedback_band, ANGLE)?;
    const COUPLED: [&str; 4] = ["rh_FFJ0", "rh_MFJ0", "rh_RFJ0", "rh_LFJ0"];
    for (i, name) in feedback_excluded.iter().enumerate() {
        if !COUPLED.iter().any(|c| c == name || c.strip_prefix("rh_") == Some(name)) {
            return Err((
                format!("{}[{i}]", r.key("feedback_excluded")),
                format!("'{name}' is not a coupled actuator (expected one of {})", COUPLED.join(", ")),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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
