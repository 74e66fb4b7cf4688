//! Hand-centric medium wrap: fingertips ride a virtual rail, the thumb closes on the index
//! (spec §5.1, thesis §4.2.1). Also the base of the feedback variant (§6.4).

use serde::{Deserialize, Serialize};
use vm_core::{
    virtual_mechanism as vm, Component, ConstantHandle, Coordinate, CubicSpline, Data, GainHandle, Joint, JointKind, Model, Pose, Vec3,
};

use crate::controllers::definition::{Definition, SETTLE_AFTER_SCHEDULE_S};
use crate::controllers::{finish, hand_pair, joint_spring, Built, HandParams, PostureKinematics};
use crate::controllers::{ControllerParams, ScheduleSpec};
use crate::decode::decode_section;
use crate::error::Result;
use crate::hand::ShadowHand;
use crate::kind::{ControllerKind, Grasp, Strategy};
use crate::object::ObjectSpec;
use crate::quantity::{ANGLE, COORDINATE, FORCE, MASS};
use crate::rules::{Bad, Checked, Rules, M, NMS_RAD, NM_RAD, NS_M, N_M, S};
use crate::schedule::{grasp_coordinate, ramp};

/// Parameters; defaults are the thesis code's (`trajectory_planner_medium_wrap.jl`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// The rail's knots in the world frame (m); the first is the MF tip at q = 0.
    pub rail_knots: Vec<[f64; 3]>,
    /// Inertance of the rail cart (kg).
    pub cart_inertance: f64,
    /// Spring pulling the cart to its scheduled target (N/m).
    pub cart_stiffness: f64,
    /// Cart damping (N·s/m).
    pub cart_damping: f64,
    /// Fingertip-to-target spring (N/m, 3×3 isotropic).
    pub fingertip_stiffness: f64,
    /// Fingertip-to-target damping (N·s/m).
    pub fingertip_damping: f64,
    /// Thumb-tip-to-index-middle rest length spring (N/m).
    pub thumb_stiffness: f64,
    /// Its damping (N·s/m).
    pub thumb_damping: f64,
    /// THJ4 spring damping (N·m·s/rad).
    pub thumb_abduction_damping: f64,
    /// Springs holding LFJ5, the four J4 and WRJ1 at 0 (N·m/rad).
    pub joint_stiffness: f64,
    /// The thesis' thumb↔index-distal Gaussian repulsion (absent from the ROS code, present in
    /// the notebook with −10 N, 1 cm; spec D12): peak force (N, negative repels), 0 = off.
    pub thumb_repulsion_force: f64,
    /// Its width σ (m).
    pub thumb_repulsion_width: f64,
    /// The schedule.
    pub schedule: ScheduleParams,
}

/// The closing schedule (thesis Fig. 4.5): c = (t − t_start)/(t_end − t_start).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ScheduleParams {
    /// Start of the closing window (s after activation).
    pub t_start: f64,
    /// End of the closing window (s).
    pub t_end: f64,
    /// Rail target at c = 1 (m of travel).
    pub rail_travel: f64,
    /// Thumb rest length at c = 0 (m); it shrinks to 0 at c = `thumb_rest_end`.
    pub thumb_rest_length: f64,
    /// c at which the thumb rest length reaches 0.
    pub thumb_rest_end: f64,
    /// THJ4 target before closing (rad): extends the thumb.
    pub thj4_open: f64,
    /// THJ4 target at c = `thj4_end` (rad).
    pub thj4_closed: f64,
    /// c at which the THJ4 target reaches `thj4_closed`.
    pub thj4_end: f64,
    /// THJ4 spring stiffness before closing (N·m/rad); ramps to 0 at c = `thj4_release_end`.
    pub thj4_stiffness: f64,
    /// c at which the THJ4 spring is released.
    pub thj4_release_end: f64,
}

impl Default for ScheduleParams {
    fn default() -> Self {
        ScheduleParams {
            t_start: 30.0,
            t_end: 40.0,
            rail_travel: 0.25,
            thumb_rest_length: 0.12,
            thumb_rest_end: 0.6,
            thj4_open: 1.22,
            thj4_closed: 0.80,
            thj4_end: 0.4,
            thj4_stiffness: 0.01,
            thj4_release_end: 0.5,
        }
    }
}

impl Default for Params {
    fn default() -> Self {
        Params {
            rail_knots: vec![
                [0.011, -0.010, 0.442],
                [0.011, -0.075, 0.410],
                [0.011, -0.065, 0.320],
                [0.011, -0.0275, 0.280],
                [0.011, -0.010, 0.340],
            ],
            cart_inertance: 1.0,
            cart_stiffness: 10.0,
            cart_damping: 1.0,
            fingertip_stiffness: 1.0,
            fingertip_damping: 0.1,
            thumb_stiffness: 0.1,
            thumb_damping: 0.1,
            thumb_abduction_damping: 0.001,
            joint_stiffness: 0.01,
            thumb_repulsion_force: 0.0,
            thumb_repulsion_width: 0.01,
            schedule: ScheduleParams::default(),
        }
    }
}

/// Most knots of a rail spline (`rail_knots`): the thesis's rails have 3.
pub const MAX_RAIL_KNOTS: usize = 64;

impl Definition for Params {
    fn kind(&self) -> ControllerKind {
        ControllerKind {
            strategy: Strategy::HandCentric,
            grasp: Grasp::MediumWrap,
        }
    }

    fn decode(&self, section: &str, user: Option<&toml::Value>) -> std::result::Result<ControllerParams, Bad> {
        decode_section(section, user, self.clone()).map(ControllerParams::TpMediumWrap)
    }

    fn build(&self, hand: &ShadowHand, hand_params: &HandParams, _object: Option<&ObjectSpec>, _pose: Option<Pose>) -> Result<Built> {
        build(hand, hand_params, self)
    }

    fn natural_duration(&self) -> f64 {
        self.schedule.t_end + SETTLE_AFTER_SCHEDULE_S
    }

    fn validate(&self, r: &Rules) -> Checked {
        let Params {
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
        } = self;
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
        schedule.validate(&r.sub("schedule"))
    }
}

impl ScheduleParams {
    /// Checks every field against its range; an error names the dotted key under `r`.
    pub(crate) fn validate(&self, r: &Rules) -> Checked {
        let ScheduleParams {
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
        } = self;
        r.signed("thj4_open", *thj4_open, ANGLE)?;
        r.signed("thj4_closed", *thj4_closed, ANGLE)?;
        r.ge0("t_start", *t_start, S)?;
        r.ge0("t_end", *t_end, S)?;
        r.after("t_end", *t_end, "t_start", *t_start, " s")?;
        r.ge0("rail_travel", *rail_travel, M)?;
        r.ge0("thumb_rest_length", *thumb_rest_length, M)?;
        r.ramp_end("thumb_rest_end", *thumb_rest_end)?;
        r.ramp_end("thj4_end", *thj4_end)?;
        r.ge0("thj4_stiffness", *thj4_stiffness, NM_RAD)?;
        r.ramp_end("thj4_release_end", *thj4_release_end)
    }
}

/// The rail, the fingertip targets riding it, and the thumb terms, on a hand pair; shared with
/// the feedback variant.
pub(crate) fn build_system(hand: &ShadowHand, hand_params: &HandParams, params: &Params, name: &str) -> Result<vm_core::System> {
    let (robot, mut virtual_hand) = hand_pair(hand, hand_params, None);
    let knots: Vec<Vec3> = params.rail_knots.iter().map(|k| Vec3::from(*k)).collect();
    let spline = CubicSpline::new(&knots)?;
    virtual_hand.add_frame("cart_frame");
    virtual_hand.add_joint("RailJoint", Joint::new("world", "cart_frame", JointKind::rail(spline)));
    virtual_hand.add_coordinate("cart position", Coordinate::frame_origin("cart_frame"));
    virtual_hand.add_component("CartInertance", Component::linear_inerter("cart position", params.cart_inertance));
    virtual_hand.add_coordinate("CartDistance", Coordinate::joint_subspace("RailJoint"));
    virtual_hand.add_coordinate("Cart target position", Coordinate::constant(0.0));
    virtual_hand.add_coordinate(
        "Cart position error",
        Coordinate::difference("CartDistance", "Cart target position"),
    );
    virtual_hand.add_component(
        "cart positioning spring",
        Component::linear_spring("Cart position error", params.cart_stiffness),
    );
    virtual_hand.add_component("CartDamper", Component::linear_damper("CartDistance", params.cart_damping));
    let mut system = finish(name, robot, virtual_hand);
    for (id, joint) in [
        ("lf j5 angular spring", "rh_LFJ5"),
        ("ff j4 angular spring", "rh_FFJ4"),
        ("mf j4 angular spring", "rh_MFJ4"),
        ("rf j4 angular spring", "rh_RFJ4"),
        ("lf j4 angular spring", "rh_LFJ4"),
        ("wr j1 angular spring", "rh_WRJ1"),
    ] {
        joint_spring(&mut system, id, joint, params.joint_stiffness);
    }
    // Fingertip targets: fixed offsets from the cart, equal to each tip's offset from the first
    // knot at q = 0, so all four targets translate rigidly with the cart.
    let open = PostureKinematics::new(hand, &[0.0; 24])?;
    for f in ["ff", "mf", "rf", "lf"] {
        let offset = open.frame(&format!("rh_{f}tip"))? - knots[0];
        system.add_coordinate(format!("{f} position"), Coordinate::frame_origin(vm(&format!("rh_{f}tip"))));
        system.add_coordinate(format!("{f} Target position"), Coordinate::frame_point(vm("cart_frame"), offset));
        let error = format!("{f} position error");
        system.add_coordinate(
            error.clone(),
            Coordinate::difference(format!("{f} Target position"), format!("{f} position")),
        );
        system.add_component(
            format!("{f} position spring"),
            Component::linear_spring(error.clone(), params.fingertip_stiffness),
        );
        system.add_component(
            format!("{f} position damper"),
            Component::linear_damper(error, params.fingertip_damping),
        );
    }
    system.add_coordinate("th position", Coordinate::frame_origin(vm("rh_thtip")));
    system.add_coordinate("ff middle position", Coordinate::frame_origin(vm("rh_ffmiddle")));
    system.add_coordinate("th ff dist", Coordinate::difference("th position", "ff middle position"));
    system.add_coordinate("th ff norm", Coordinate::norm("th ff dist"));
    system.add_coordinate("th spring length", Coordinate::constant(params.schedule.thumb_rest_length));
    system.add_coordinate("th position error", Coordinate::difference("th ff norm", "th spring length"));
    system.add_component(
        "th position spring",
        Component::linear_spring("th position error", params.thumb_stiffness),
    );
    system.add_component(
        "th position damper",
        Component::linear_damper("th position error", params.thumb_damping),
    );
    system.add_coordinate("th j4 target angle", Coordinate::constant(params.schedule.thj4_open));
    system.add_coordinate("th j4 angle", Coordinate::joint_subspace(vm("rh_THJ4")));
    system.add_coordinate("th j4 angle error", Coordinate::difference("th j4 target angle", "th j4 angle"));
    system.add_component(
        "th j4 angular spring",
        Component::linear_spring("th j4 angle error", params.schedule.thj4_stiffness),
    );
    system.add_component(
        "th j4 angular damper",
        Component::linear_damper("th j4 angle error", params.thumb_abduction_damping),
    );
    if params.thumb_repulsion_force != 0.0 {
        system.add_coordinate(
            "th ff distal dist",
            Coordinate::difference("th position", vm("rh_ffdistal_mass_coord")),
        );
        system.add_component(
            "th ff distal repulsion",
            Component::gaussian_spring("th ff distal dist", params.thumb_repulsion_force, params.thumb_repulsion_width),
        );
    }
    Ok(system)
}

pub(crate) fn build(hand: &ShadowHand, hand_params: &HandParams, params: &Params) -> Result<Built> {
    Ok(Built {
        contact_start: Vec::new(),
        system: build_system(hand, hand_params, params, "hand-centric medium wrap")?,
        // The thesis' virtual hand starts at zero; the THJ4 spring extends the thumb before
        // the closing window (the "pre-shaping").
        pre_shape: [0.0; 24],
        schedule: ScheduleSpec::TpMediumWrap(params.schedule.clone()),
        object: None,
    })
}

/// The schedule bound to a compiled model.
pub(crate) struct Schedule {
    p: ScheduleParams,
    rail_target: ConstantHandle,
    thumb_rest: ConstantHandle,
    thj4_target: ConstantHandle,
    thj4_spring: GainHandle,
}

impl Schedule {
    pub fn resolve(model: &Model, p: &ScheduleParams) -> Result<Self> {
        Ok(Schedule {
            p: p.clone(),
            rail_target: model.constant_handle("Cart target position")?,
            thumb_rest: model.constant_handle("th spring length")?,
            thj4_target: model.constant_handle("th j4 target angle")?,
            thj4_spring: model.gain_handle("th j4 angular spring")?,
        })
    }

    pub fn apply(&self, data: &mut Data, t: f64) {
        let p = &self.p;
        let c = grasp_coordinate(t, p.t_start, p.t_end);
        // Values come from validated parameters: the setters cannot fail.
        let _ = data.set_constant_scalar(self.rail_target, ramp(c, 0.0, 1.0, 0.0, p.rail_travel));
        let _ = data.set_constant_scalar(self.thumb_rest, ramp(c, 0.0, p.thumb_rest_end, p.thumb_rest_length, 0.0));
        let _ = data.set_constant_scalar(self.thj4_target, ramp(c, 0.0, p.thj4_end, p.thj4_open, p.thj4_closed));
        let _ = data.set_gain(self.thj4_spring, ramp(c, 0.0, p.thj4_release_end, p.thj4_stiffness, 0.0));
    }
}
