//! Hand-centric lateral pinch: the thumb tip is pulled onto the radial side of the index middle
//! phalanx, then inward (spec §5.3, thesis §4.2.3).

use serde::{Deserialize, Serialize};
use vm_core::{virtual_mechanism as vm, Component, Coordinate, Data, GainHandle, Model, Pose, Vec3};

use crate::controllers::definition::{Definition, SETTLE_AFTER_SCHEDULE_S};
use crate::controllers::{finish, hand_pair, joint_spring, joint_target, posture, Built, HandParams};
use crate::controllers::{ControllerParams, ScheduleSpec};
use crate::decode::decode_section;
use crate::error::Result;
use crate::hand::ShadowHand;
use crate::kind::{ControllerKind, Grasp, Strategy};
use crate::object::ObjectSpec;
use crate::quantity::{ANGLE, COORDINATE};
use crate::rules::{Bad, Checked, Rules, NM_RAD, NS_M, N_M, S};
use crate::schedule::{grasp_coordinate, ramp};

/// How the thumb target moves from the side of the index middle phalanx to its joint axis
/// (spec D14).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TargetMotion {
    /// The thesis text: "gradually moved inward", over c ∈ [inward_start, 1].
    Gradual,
    /// The thesis code: the target jumps at c = inward_start.
    Jump,
}

/// Parameters; defaults are the thesis code's, with the target motion as the thesis describes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Start of the window (s after activation).
    pub t_start: f64,
    /// End of the window (s).
    pub t_end: f64,
    /// First thumb target: this point of the index middle frame (m), 12 mm toward the thumb.
    pub thumb_target_offset: [f64; 3],
    /// Thumb-to-target spring at the end of phase 1 (N/m); it ramps from 0 over c < phase1_end.
    pub thumb_stiffness: f64,
    /// c at which phase 1's ramp ends.
    pub phase1_end: f64,
    /// Thumb-to-target damping (N·s/m).
    pub thumb_damping: f64,
    /// Phase 2 (the target moves inward, THJ1 flexes) starts at this c.
    pub inward_start: f64,
    /// How the target moves inward.
    pub target_motion: TargetMotion,
    /// THJ1 target in phase 2 (rad).
    pub thj1_target: f64,
    /// THJ1 spring at c = 1 (N·m/rad), ramping from 0 over phase 2.
    pub thj1_stiffness: f64,
    /// FFJ2 hold target (rad).
    pub ffj2_target: f64,
    /// FFJ2 spring at c = 1 (N·m/rad), ramping from 0 from c = ffj2_start.
    pub ffj2_stiffness: f64,
    /// c at which the FFJ2 hold starts.
    pub ffj2_start: f64,
    /// LFJ5 spring toward 0 (N·m/rad).
    pub lfj5_stiffness: f64,
    /// FFJ4 spring toward 0 (N·m/rad).
    pub ffj4_stiffness: f64,
    /// MF/RF/LF J4 springs toward 0 (N·m/rad).
    pub j4_stiffness: f64,
    /// Deadzone springs at the URDF joint limits (N·m/rad).
    pub joint_limit_stiffness: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            t_start: 10.0,
            t_end: 20.0,
            thumb_target_offset: [0.012, 0.0, 0.0],
            thumb_stiffness: 0.5,
            phase1_end: 0.6,
            thumb_damping: 0.1,
            inward_start: 0.8,
            target_motion: TargetMotion::Gradual,
            thj1_target: 1.5,
            thj1_stiffness: 0.01,
            ffj2_target: 1.57,
            ffj2_stiffness: 0.01,
            ffj2_start: 0.3,
            lfj5_stiffness: 0.001,
            ffj4_stiffness: 0.01,
            j4_stiffness: 0.001,
            joint_limit_stiffness: 0.01,
        }
    }
}

impl Definition for Params {
    fn kind(&self) -> ControllerKind {
        ControllerKind {
            strategy: Strategy::HandCentric,
            grasp: Grasp::LateralPinch,
        }
    }

    fn decode(&self, section: &str, user: Option<&toml::Value>) -> std::result::Result<ControllerParams, Bad> {
        decode_section(section, user, self.clone()).map(ControllerParams::TpLateralPinch)
    }

    fn build(&self, hand: &ShadowHand, hand_params: &HandParams, _object: Option<&ObjectSpec>, _pose: Option<Pose>) -> Result<Built> {
        build(hand, hand_params, self)
    }

    fn natural_duration(&self) -> f64 {
        self.t_end + SETTLE_AFTER_SCHEDULE_S
    }

    fn validate(&self, r: &Rules) -> Checked {
        let Params {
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
        } = self;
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
}

/// The pre-shape: MF/RF/LF closed, index half flexed, thumb THJ2 −0.7 (spec §5.3).
pub fn pre_shape() -> [f64; 24] {
    posture(&[
        ("rh_FFJ3", 1.0),
        ("rh_FFJ2", 1.57),
        ("rh_MFJ3", 1.4),
        ("rh_MFJ2", 1.57),
        ("rh_MFJ1", 1.57),
        ("rh_RFJ3", 1.4),
        ("rh_RFJ2", 1.57),
        ("rh_RFJ1", 1.57),
        ("rh_LFJ3", 1.4),
        ("rh_LFJ2", 1.57),
        ("rh_LFJ1", 1.57),
        ("rh_THJ2", -0.7),
    ])
}

pub(crate) fn build(hand: &ShadowHand, hand_params: &HandParams, p: &Params) -> Result<Built> {
    let (robot, virtual_hand) = hand_pair(hand, hand_params, Some(p.joint_limit_stiffness));
    let mut system = finish("hand-centric lateral pinch", robot, virtual_hand);
    joint_spring(&mut system, "lf j5 angular spring", "rh_LFJ5", p.lfj5_stiffness);
    joint_spring(&mut system, "ff j4 angular spring", "rh_FFJ4", p.ffj4_stiffness);
    for f in ["MF", "RF", "LF"] {
        joint_spring(
            &mut system,
            &format!("{} j4 angular spring", f.to_lowercase()),
            &format!("rh_{f}J4"),
            p.j4_stiffness,
        );
    }
    // The thumb target moves from A (side of the middle phalanx) to B (its joint axis point).
    // With a zero rest length the norm spring is ½k‖x − target‖²; two such springs of
    // stiffness k(1 − s) and k·s equal one spring toward A + s(B − A), so the blend s moves
    // the target (the code "jumps" s from 0 to 1).
    system.add_coordinate("th position", Coordinate::frame_origin(vm("rh_thtip")));
    system.add_coordinate(
        "th target position",
        Coordinate::frame_point(vm("rh_ffmiddle"), Vec3::from(p.thumb_target_offset)),
    );
    system.add_coordinate("th inner target position", Coordinate::frame_origin(vm("rh_ffmiddle")));
    for (target, suffix) in [("th target position", ""), ("th inner target position", " inner")] {
        let dist = format!("th target dist{suffix}");
        system.add_coordinate(dist.clone(), Coordinate::difference("th position", target));
        let norm = format!("th target norm{suffix}");
        system.add_coordinate(norm.clone(), Coordinate::norm(dist));
        system.add_component(format!("th position spring{suffix}"), Component::linear_spring(norm.clone(), 0.0));
        system.add_component(format!("th position damper{suffix}"), Component::linear_damper(norm, 0.0));
    }
    system.add_coordinate("th j1 target angle", Coordinate::constant(p.thj1_target));
    joint_target(&mut system, "th j1", "rh_THJ1", "th j1 target angle", 0.0, None);
    system.add_coordinate("ff j2 angle target", Coordinate::constant(p.ffj2_target));
    joint_target(&mut system, "ff j2", "rh_FFJ2", "ff j2 angle target", 0.0, None);
    Ok(Built {
        contact_start: Vec::new(),
        system,
        pre_shape: pre_shape(),
        schedule: ScheduleSpec::TpLateralPinch(p.clone()),
        object: None,
    })
}

/// The two-phase schedule bound to a compiled model.
pub(crate) struct Schedule {
    p: Params,
    outer_spring: GainHandle,
    outer_damper: GainHandle,
    inner_spring: GainHandle,
    inner_damper: GainHandle,
    thj1_spring: GainHandle,
    ffj2_spring: GainHandle,
}

impl Schedule {
    pub fn resolve(model: &Model, p: &Params) -> Result<Self> {
        Ok(Schedule {
            p: p.clone(),
            outer_spring: model.gain_handle("th position spring")?,
            outer_damper: model.gain_handle("th position damper")?,
            inner_spring: model.gain_handle("th position spring inner")?,
            inner_damper: model.gain_handle("th position damper inner")?,
            thj1_spring: model.gain_handle("th j1 angular spring")?,
            ffj2_spring: model.gain_handle("ff j2 angular spring")?,
        })
    }

    pub fn apply(&self, data: &mut Data, t: f64) {
        let p = &self.p;
        let c = grasp_coordinate(t, p.t_start, p.t_end);
        let k = ramp(c, 0.0, p.phase1_end, 0.0, p.thumb_stiffness);
        let s = match p.target_motion {
            TargetMotion::Gradual => ramp(c, p.inward_start, 1.0, 0.0, 1.0),
            TargetMotion::Jump => f64::from(u8::from(c > p.inward_start)),
        };
        let values = [
            (self.outer_spring, k * (1.0 - s)),
            (self.inner_spring, k * s),
            (self.outer_damper, p.thumb_damping * (1.0 - s)),
            (self.inner_damper, p.thumb_damping * s),
            (self.thj1_spring, ramp(c, p.inward_start, 1.0, 0.0, p.thj1_stiffness)),
            (self.ffj2_spring, ramp(c, p.ffj2_start, 1.0, 0.0, p.ffj2_stiffness)),
        ];
        for (handle, value) in values {
            let _ = data.set_gain(handle, value);
        }
    }
}
