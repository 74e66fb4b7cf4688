//! The hand-centric medium wrap with position feedback (spec §6.4, thesis ch. 6): deadzone
//! springs pull the virtual hand toward the measured one when they differ by more than a band.
//! The measured state is mapped by joint name (the thesis fed it in wire order, spec B1).

use serde::{Deserialize, Serialize};
use vm_core::{robot, virtual_mechanism as vm, Coordinate, Pose};

use crate::controllers::definition::{Definition, SETTLE_AFTER_SCHEDULE_S};
use crate::controllers::{hand_centric, Built, HandParams};
use crate::controllers::{ControllerParams, ScheduleSpec};
use crate::decode::decode_section;
use crate::error::Result;
use crate::hand::ShadowHand;
use crate::kind::{ControllerKind, Grasp, Strategy};
use crate::object::ObjectSpec;
use crate::quantity::ANGLE;
use crate::rules::{Bad, Checked, Rules, NM_RAD};

/// Parameters: the hand-centric medium wrap's, with the feedback's own defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// The medium wrap (defaults: cart spring 1.0, window 2–10 s, as the feedback code).
    pub wrap: hand_centric::medium_wrap::Params,
    /// k_f: feedback stiffness outside the band (N·m/rad). Code 0.0005; 0.001 was also tried.
    pub feedback_stiffness: f64,
    /// Half width of the band inside which the measured hand exerts no force (rad).
    pub feedback_band: f64,
    /// Coupled actuators without feedback (the thesis' broken RFJ0).
    pub feedback_excluded: Vec<String>,
}

impl Default for Params {
    fn default() -> Self {
        let mut wrap = hand_centric::medium_wrap::Params {
            cart_stiffness: 1.0,
            ..Default::default()
        };
        wrap.schedule.t_start = 2.0;
        wrap.schedule.t_end = 10.0;
        Params {
            wrap,
            feedback_stiffness: 0.0005,
            feedback_band: 0.05,
            feedback_excluded: vec!["rh_RFJ0".into()],
        }
    }
}

impl Definition for Params {
    fn kind(&self) -> ControllerKind {
        ControllerKind {
            strategy: Strategy::Feedback,
            grasp: Grasp::MediumWrap,
        }
    }

    fn decode(&self, section: &str, user: Option<&toml::Value>) -> std::result::Result<ControllerParams, Bad> {
        decode_section(section, user, self.clone()).map(ControllerParams::FeedbackMediumWrap)
    }

    fn build(&self, hand: &ShadowHand, hand_params: &HandParams, _object: Option<&ObjectSpec>, _pose: Option<Pose>) -> Result<Built> {
        build(hand, hand_params, self)
    }

    fn natural_duration(&self) -> f64 {
        self.wrap.schedule.t_end + SETTLE_AFTER_SCHEDULE_S
    }

    fn validate(&self, r: &Rules) -> Checked {
        let Params {
            wrap,
            feedback_stiffness,
            feedback_band,
            feedback_excluded,
        } = self;
        wrap.validate(&r.sub("wrap"))?;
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
}

/// Joints compared one to one (all but the coupled J1/J2).
const UNCOUPLED: [&str; 16] = [
    "rh_WRJ1", "rh_WRJ2", "rh_FFJ3", "rh_FFJ4", "rh_MFJ3", "rh_MFJ4", "rh_RFJ3", "rh_RFJ4", "rh_LFJ3", "rh_LFJ4", "rh_LFJ5", "rh_THJ1",
    "rh_THJ2", "rh_THJ3", "rh_THJ4", "rh_THJ5",
];

pub(crate) fn build(hand: &ShadowHand, hand_params: &HandParams, p: &Params) -> Result<Built> {
    let mut system = hand_centric::medium_wrap::build_system(hand, hand_params, &p.wrap, "medium wrap with feedback")?;
    // J0 = J1 + J2 on both sides, as the actuators see them.
    for f in ["FF", "MF", "RF", "LF"] {
        let sum = format!("rh_{f}J0_coord");
        let (j1, j2) = (format!("rh_{f}J1_coord"), format!("rh_{f}J2_coord"));
        system
            .robot_mut()
            .add_coordinate(sum.clone(), Coordinate::sum(j1.clone(), j2.clone()));
        system.virtual_mechanism_mut().add_coordinate(sum, Coordinate::sum(j1, j2));
    }
    let mut compared: Vec<String> = UNCOUPLED.iter().map(|s| s.to_string()).collect();
    for f in ["FF", "MF", "RF", "LF"] {
        let actuator = format!("rh_{f}J0");
        let bare = |s: &str| s.strip_prefix("rh_").unwrap_or(s).to_owned();
        if !p.feedback_excluded.iter().any(|e| bare(e) == bare(&actuator)) {
            compared.push(actuator);
        }
    }
    for joint in compared {
        let diff = format!("{joint} coord diff");
        let coord = format!("{joint}_coord");
        system.add_coordinate(diff.clone(), Coordinate::difference(robot(&coord), vm(&coord)));
        system.add_deadzone_springs(p.feedback_stiffness, (-p.feedback_band, p.feedback_band), &diff);
    }
    Ok(Built {
        contact_start: Vec::new(),
        system,
        pre_shape: [0.0; 24],
        schedule: ScheduleSpec::TpMediumWrap(p.wrap.schedule.clone()),
        object: None,
    })
}
