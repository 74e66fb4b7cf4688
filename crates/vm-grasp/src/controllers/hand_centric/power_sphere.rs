//! Hand-centric power sphere: fingers spread, then MCP → PIP → DIP close in sequence
//! (spec §5.2, thesis §4.2.2, Fig. 4.8).

use serde::{Deserialize, Serialize};
use vm_core::{virtual_mechanism as vm, Component, ConstantHandle, Coordinate, Data, Model, Pose};

use crate::controllers::definition::{Definition, SETTLE_AFTER_SCHEDULE_S};
use crate::controllers::{add_finger_spacing, finish, hand_pair, joint_spring, joint_target, Built, HandParams};
use crate::controllers::{ControllerParams, ScheduleSpec};
use crate::decode::decode_section;
use crate::error::Result;
use crate::hand::ShadowHand;
use crate::kind::{ControllerKind, Grasp, Strategy};
use crate::object::ObjectSpec;
use crate::quantity::ANGLE;
use crate::rules::{Bad, Checked, Rules, NMS_RAD, NM_RAD, S};
use crate::schedule::{grasp_coordinate, ramp};

/// How the thumb's J5 ramp is computed (spec B3/D16).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ThumbRamp {
    /// The thesis' timeline (Fig. 4.8): 0 → 1.05 rad over c ∈ [0.6, 0.9].
    Intended,
    /// The thesis code: divides by 0.2 instead of 0.3, reaching 1.575 rad (beyond the joint
    /// limit; the bridge clamps it).
    ThesisCode,
}

/// Parameters; defaults are the thesis code's, with the thumb ramp as the thesis intends.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// K: every joint-target spring (N·m/rad).
    pub stiffness: f64,
    /// D: every joint-target damper (N·m·s/rad).
    pub damping: f64,
    /// LFJ5 spring toward 0 (N·m/rad).
    pub lfj5_stiffness: f64,
    /// WRJ1 spring toward 0 (N·m/rad).
    pub wrist_stiffness: f64,
    /// WRJ1 damper (N·m·s/rad).
    pub wrist_damping: f64,
    /// Start of the window (s after activation).
    pub t_start: f64,
    /// End of the window (s).
    pub t_end: f64,
    /// Relative abduction target between neighbours at the end of spreading (rad).
    pub spacing_angle: f64,
    /// Spreading and thumb opposition end at this c.
    pub spread_end: f64,
    /// THJ4 target at the end of opposition (rad).
    pub thumb_opposition: f64,
    /// MCP (J3) target (rad), over c ∈ [mcp_start, mcp_end].
    pub mcp_angle: f64,
    /// c at which MCP flexion starts.
    pub mcp_start: f64,
    /// c at which it ends.
    pub mcp_end: f64,
    /// PIP (J2) target (rad), over c ∈ [pip_start, pip_end].
    pub pip_angle: f64,
    /// c at which PIP flexion starts.
    pub pip_start: f64,
    /// c at which it ends.
    pub pip_end: f64,
    /// DIP (J1) target (rad), over c ∈ [dip_start, 1].
    pub dip_angle: f64,
    /// c at which DIP flexion starts.
    pub dip_start: f64,
    /// THJ5 target (rad) over c ∈ [0.6, 0.9].
    pub thj5_angle: f64,
    /// THJ2 target (rad) over the PIP window.
    pub thj2_angle: f64,
    /// THJ1 target (rad) over the DIP window.
    pub thj1_angle: f64,
    /// Which THJ5 ramp.
    pub thj5_ramp: ThumbRamp,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            stiffness: 0.01,
            damping: 0.001,
            lfj5_stiffness: 0.001,
            wrist_stiffness: 0.01,
            wrist_damping: 0.01,
            t_start: 20.0,
            t_end: 30.0,
            spacing_angle: 0.5,
            spread_end: 0.3,
            thumb_opposition: 1.22,
            mcp_angle: 1.57,
            mcp_start: 0.3,
            mcp_end: 0.8,
            pip_angle: 1.57,
            pip_start: 0.5,
            pip_end: 0.9,
            dip_angle: 1.57,
            dip_start: 0.7,
            thj5_angle: 1.05,
            thj2_angle: 0.7,
            thj1_angle: 1.57,
            thj5_ramp: ThumbRamp::Intended,
        }
    }
}

impl Definition for Params {
    fn kind(&self) -> ControllerKind {
        ControllerKind {
            strategy: Strategy::HandCentric,
            grasp: Grasp::PowerSphere,
        }
    }

    fn decode(&self, section: &str, user: Option<&toml::Value>) -> std::result::Result<ControllerParams, Bad> {
        decode_section(section, user, self.clone()).map(ControllerParams::TpPowerSphere)
    }

    fn build(&self, hand: &ShadowHand, hand_params: &HandParams, _object: Option<&ObjectSpec>, _pose: Option<Pose>) -> Result<Built> {
        build(hand, hand_params, self)
    }

    fn natural_duration(&self) -> f64 {
        self.t_end + SETTLE_AFTER_SCHEDULE_S
    }

    fn validate(&self, r: &Rules) -> Checked {
        let Params {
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
        } = self;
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
}

pub(crate) fn build(hand: &ShadowHand, hand_params: &HandParams, p: &Params) -> Result<Built> {
    let (robot, virtual_hand) = hand_pair(hand, hand_params, None);
    let mut system = finish("hand-centric power sphere", robot, virtual_hand);
    joint_spring(&mut system, "lf j5 angular spring", "rh_LFJ5", p.lfj5_stiffness);
    joint_spring(&mut system, "wr j1 angular spring", "rh_WRJ1", p.wrist_stiffness);
    system.add_component(
        "wr j1 angular damper",
        Component::linear_damper(vm("rh_WRJ1_coord"), p.wrist_damping),
    );
    add_finger_spacing(&mut system, 0.0, p.stiffness, p.damping);
    system.add_coordinate("th spring length", Coordinate::constant(0.0));
    system.add_coordinate("th j4 error", Coordinate::difference(vm("rh_THJ4_coord"), "th spring length"));
    system.add_component("th j4 angular spring", Component::linear_spring("th j4 error", p.stiffness));
    for target in [
        "J3 target angle",
        "J2 target angle",
        "J1 target angle",
        "th J5 target angle",
        "th J2 target angle",
        "th J1 target angle",
    ] {
        system.add_coordinate(target, Coordinate::constant(0.0));
    }
    for f in ["FF", "MF", "RF", "LF"] {
        for n in [3, 2, 1] {
            joint_target(
                &mut system,
                &format!("{} j{n}", f.to_lowercase()),
                &format!("rh_{f}J{n}"),
                &format!("J{n} target angle"),
                p.stiffness,
                Some(p.damping),
            );
        }
    }
    for n in [5, 2, 1] {
        joint_target(
            &mut system,
            &format!("th j{n}"),
            &format!("rh_THJ{n}"),
            &format!("th J{n} target angle"),
            p.stiffness,
            Some(p.damping),
        );
    }
    Ok(Built {
        contact_start: Vec::new(),
        system,
        pre_shape: [0.0; 24],
        schedule: ScheduleSpec::TpPowerSphere(p.clone()),
        object: None,
    })
}

/// The activation timeline bound to a compiled model.
pub(crate) struct Schedule {
    p: Params,
    spacing: ConstantHandle,
    thumb_opposition: ConstantHandle,
    mcp: ConstantHandle,
    pip: ConstantHandle,
    dip: ConstantHandle,
    thj5: ConstantHandle,
    thj2: ConstantHandle,
    thj1: ConstantHandle,
}

impl Schedule {
    pub fn resolve(model: &Model, p: &Params) -> Result<Self> {
        Ok(Schedule {
            p: p.clone(),
            spacing: model.constant_handle("angular spring length")?,
            thumb_opposition: model.constant_handle("th spring length")?,
            mcp: model.constant_handle("J3 target angle")?,
            pip: model.constant_handle("J2 target angle")?,
            dip: model.constant_handle("J1 target angle")?,
            thj5: model.constant_handle("th J5 target angle")?,
            thj2: model.constant_handle("th J2 target angle")?,
            thj1: model.constant_handle("th J1 target angle")?,
        })
    }

    pub fn apply(&self, data: &mut Data, t: f64) {
        let p = &self.p;
        let c = grasp_coordinate(t, p.t_start, p.t_end);
        let thj5_end = match p.thj5_ramp {
            ThumbRamp::Intended => p.thj5_angle,
            // 1.05·(c − 0.6)/0.2 evaluated at c = 0.9.
            ThumbRamp::ThesisCode => p.thj5_angle * 0.3 / 0.2,
        };
        let values = [
            (self.spacing, ramp(c, 0.0, p.spread_end, 0.0, p.spacing_angle)),
            (self.thumb_opposition, ramp(c, 0.0, p.spread_end, 0.0, p.thumb_opposition)),
            (self.mcp, ramp(c, p.mcp_start, p.mcp_end, 0.0, p.mcp_angle)),
            (self.thj5, ramp(c, 0.6, 0.9, 0.0, thj5_end)),
            (self.pip, ramp(c, p.pip_start, p.pip_end, 0.0, p.pip_angle)),
            (self.thj2, ramp(c, p.pip_start, p.pip_end, 0.0, p.thj2_angle)),
            (self.dip, ramp(c, p.dip_start, 1.0, 0.0, p.dip_angle)),
            (self.thj1, ramp(c, p.dip_start, 1.0, 0.0, p.thj1_angle)),
        ];
        for (handle, value) in values {
            let _ = data.set_constant_scalar(handle, value);
        }
    }
}
