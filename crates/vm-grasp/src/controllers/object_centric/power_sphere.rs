//! Object-centric power sphere around a ball (spec §6.2, thesis §5.3, Table C.2).

use serde::{Deserialize, Serialize};
use vm_core::{virtual_mechanism as vm, Component, Coordinate, Joint, JointKind, Mat3, Mechanism, Pose, Vec3};

use crate::controllers::definition::{Definition, OBJECT_CENTRIC_RUN_S, OBJECT_CHECKED};
use crate::controllers::{
    add_contact_springs, add_finger_spacing, add_object_barriers, finish, grid_contacts, hand_pair, joint_spring, posture, wrap_points,
    Barrier, Built, ContactStart, HandParams, PostureKinematics, ATTRACTED_14,
};
use crate::controllers::{ControllerParams, ScheduleSpec};
use crate::decode::decode_section;
use crate::error::{GraspError, Result};
use crate::grip::Grip;
use crate::hand::ShadowHand;
use crate::kind::{ControllerKind, Grasp, Strategy};
use crate::object::ObjectSpec;
use crate::quantity::{ANGLE, COORDINATE, DECAY, MASS, RATIO};
use crate::rules::{Bad, Checked, Rules, M, NMS_RAD, NM_RAD, NS_M, N_M};

/// Parameters; defaults are the thesis' Appendix C (Table C.2). The ROS code differs in three
/// (spec D1–D3): `finger_ratio` 1.5, `base_damping` 0.15, `thumb_damping` 5.0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// k_vo (N/m).
    pub object_stiffness: f64,
    /// c_vo (N·s/m).
    pub object_damping: f64,
    /// The object damper fades out at this multiple of the radius from the centre (thesis 1.1).
    pub damper_gate_factor: f64,
    /// m: mass of each contact point (kg).
    pub contact_mass: f64,
    /// Each contact point also gets a rotational inertia I₃·(factor·R²/5) (kg·m²) that keeps
    /// the mass matrix regular at the pole (code value 0.001; not in Appendix C, spec D22).
    pub contact_inertia_factor: f64,
    /// k_b (N/m).
    pub base_stiffness: f64,
    /// p.
    pub phalanx_ratio: f64,
    /// f (thesis 1.0; code 1.5).
    pub finger_ratio: f64,
    /// c_b (N·s/m) (thesis 0.05; code 0.15).
    pub base_damping: f64,
    /// c_max (N·s/m).
    pub max_exponential_damping: f64,
    /// α (1/m).
    pub exponential_decay: f64,
    /// c_th (N·s/m) (thesis 10.0; code 5.0).
    pub thumb_damping: f64,
    /// Below this ball radius (m) the massive thumb damper fades with the distance
    /// d = ‖`ee thmiddle diff`‖ of the thumb middle phalanx from its contact point,
    /// c = c_th·exp(−α·d) with the exponential dampers' α (`exponential_decay`, 20 % left at
    /// 1 cm); at and above it, and always when 0 (the thesis), c_th is constant. Not in the
    /// thesis (issue 13): the damper is there because "the thumb typically starts notably
    /// closer to the object than the other fingers" (§5.2.3), true of large balls; a ball of
    /// Ø 6 cm or less starts 3–5 cm from the thumb, and c_th = 10 N·s/m against the thumb's
    /// contact springs (0.016 and 0.05 N/m) is a time constant of minutes: the thumb middle
    /// phalanx never arrives (THJ5 stays near 0, the distal phalanx flexes THJ1–THJ3 onto their
    /// limits). Faded, the thumb travels freely and meets the ball fully damped.
    pub thumb_fade_radius: f64,
    /// WRJ1 centring spring (N·m/rad) added to `wrist_stiffness` on the balls whose thumb
    /// damper fades (radius below `thumb_fade_radius`). With the thumb free, its pull rolls the
    /// whole hand about the ball on WRJ1, which the thesis' code leaves unsprung (B15); the
    /// notebook's 0.01 holds it. 0 = none.
    pub thumb_fade_wrist_stiffness: f64,
    /// k_sp: finger spacing stiffness (N·m/rad).
    pub spacing_stiffness: f64,
    /// Finger spacing damping (N·m·s/rad). Code value.
    pub spacing_damping: f64,
    /// Rest value of the relative abduction between neighbours (rad). Code value 0.6.
    pub spacing_angle: f64,
    /// THJ4 target (rad): thumb opposition.
    pub thumb_opposition: f64,
    /// THJ4 spring (N·m/rad).
    pub thumb_opposition_stiffness: f64,
    /// WRJ1 centring spring (N·m/rad): none in the ROS code (B15), 0.01 in the notebook.
    pub wrist_stiffness: f64,
    /// Deadzone springs at the URDF joint limits (N·m/rad).
    pub joint_limit_stiffness: f64,
    /// Below this radius the ball is placed for a fingertip pinch (m): thesis d < 4 cm.
    pub small_radius: f64,
    /// Height of the ball centre (m, world z); a ball of radius ≥ `thumb_fade_radius` (and
    /// not small) is placed at `large_placement_height` instead.
    pub placement_height: f64,
    /// Height of the centre of a large ball (m, world z): radius ≥ `thumb_fade_radius`, where
    /// the thesis' constant thumb damper holds the thumb back and the fingers alone close on
    /// the ball. Not in the thesis, which has one height (= `placement_height`, 0.33); 0.35
    /// (issue 13): 2 cm further along the fingers their distal phalanges close under the
    /// hanging ball's equator (a cage) instead of pinching it between the little finger and the
    /// thumb, which the MuJoCo testbed's randomised balls slip out of (REPORT.md). Smaller
    /// balls keep `placement_height`: the fading thumb reaches them from there, not from 0.35.
    pub large_placement_height: f64,
    /// Gap between the palm plane and a large ball (m): centre y = −R − gap. The thesis'
    /// text places the ball "tangent to the palm", its code 0.021, its notebook 0.01 (spec D4);
    /// the default is the notebook's (issue 13: with the code's the randomised testbed balls
    /// are squeezed out of the hand at release).
    pub placement_gap: f64,
    /// Centre y of a small ball (m).
    pub small_placement_y: f64,
    /// Damping of each contact point's own motion over the sphere, in the world frame (N·s/m;
    /// a linear damper on the contact point's position). Not in the thesis (0 = off): there
    /// the contact points slide freely, so the hand can roll over the ball along a family of
    /// equally good grasps.
    pub contact_damping: f64,
    /// Where each contact point starts: `top` (the thesis code: both angles 0, the top of the
    /// ball) or `nearest` (on the ray from the centre to its hand point at the pre-shape).
    pub contact_start: ContactStart,
    /// Springs holding each thumb joint (THJ1–THJ5) toward its pre-shape value (N·m/rad). Not in
    /// the thesis (0 = off): besides the THJ4 opposition spring nothing but the two contact
    /// springs acts on the five thumb joints, so the thumb drifts along the motions that keep
    /// both thumb points on the ball.
    pub thumb_posture_stiffness: f64,
    /// Springs on J1 − J2 of FF/MF/RF/LF (N·m/rad), as the real hand's coupled distal joints.
    /// Not in the thesis (0 = off).
    pub distal_coupling_stiffness: f64,
    /// Grip force (`[parameters.grip]`, [`crate::grip`]): the object model shrinks by a squeeze
    /// depth once the contacts have settled. Not in the thesis (depth 0 = off, Appendix C); the
    /// default squeezes (issue 13).
    pub grip: Grip,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            object_stiffness: 5.0,
            object_damping: 5.0,
            damper_gate_factor: 1.1,
            contact_mass: 0.01,
            contact_inertia_factor: 0.001,
            base_stiffness: 0.05,
            phalanx_ratio: 0.1,
            finger_ratio: 1.0,
            base_damping: 0.05,
            max_exponential_damping: 0.2,
            exponential_decay: 161.0,
            thumb_damping: 10.0,
            thumb_fade_radius: 0.0325,
            thumb_fade_wrist_stiffness: 0.01,
            spacing_stiffness: 0.001,
            spacing_damping: 0.001,
            spacing_angle: 0.6,
            thumb_opposition: 1.22,
            thumb_opposition_stiffness: 0.001,
            wrist_stiffness: 0.0,
            joint_limit_stiffness: 0.01,
            small_radius: 0.02,
            placement_height: 0.33,
            large_placement_height: 0.35,
            placement_gap: 0.01,
            small_placement_y: -0.11,
            contact_damping: 0.0,
            contact_start: ContactStart::Top,
            thumb_posture_stiffness: 0.0,
            distal_coupling_stiffness: 0.0,
            grip: Grip::squeezing(0.002),
        }
    }
}

impl Definition for Params {
    fn kind(&self) -> ControllerKind {
        ControllerKind {
            strategy: Strategy::ObjectCentric,
            grasp: Grasp::PowerSphere,
        }
    }

    fn decode(&self, section: &str, user: Option<&toml::Value>) -> std::result::Result<ControllerParams, Bad> {
        decode_section(section, user, self.clone()).map(ControllerParams::OcPowerSphere)
    }

    fn build(&self, hand: &ShadowHand, hand_params: &HandParams, object: Option<&ObjectSpec>, pose: Option<Pose>) -> Result<Built> {
        build(hand, hand_params, self, object.expect(OBJECT_CHECKED), pose)
    }

    fn natural_duration(&self) -> f64 {
        OBJECT_CENTRIC_RUN_S
    }

    fn grip(&self) -> Option<&Grip> {
        Some(&self.grip)
    }

    fn placement(&self, _hand: &ShadowHand, spec: &ObjectSpec) -> Option<Result<Pose>> {
        match *spec {
            ObjectSpec::Sphere { radius } => Some(Ok(placement(self, radius))),
            _ => None,
        }
    }

    fn validate(&self, r: &Rules) -> Checked {
        let Params {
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
        } = self;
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
        grip.validate(&r.sub("grip"))
    }
}

/// The power-sphere pre-shape: fingers spread, thumb opposed.
pub fn pre_shape() -> [f64; 24] {
    posture(&[
        ("rh_THJ4", 1.2),
        ("rh_FFJ4", -0.35),
        ("rh_MFJ4", -0.12),
        ("rh_RFJ4", -0.12),
        ("rh_LFJ4", -0.35),
    ])
}

/// The thesis' ball placement (code values; the thesis gives no numbers, spec D4), with the
/// large balls' own height (`large_placement_height`; the thesis' when it equals
/// `placement_height`).
pub fn placement(params: &Params, radius: f64) -> Pose {
    let y = if radius < params.small_radius {
        params.small_placement_y
    } else {
        -radius - params.placement_gap
    };
    let z = if radius >= params.small_radius && radius >= params.thumb_fade_radius {
        params.large_placement_height
    } else {
        params.placement_height
    };
    Pose::from_translation(Vec3::new(0.0, y, z))
}

/// The massive thumb damper on `ee thmiddle diff`: the thesis' constant one, or, on a ball
/// smaller than `thumb_fade_radius`, one that fades with the distance.
fn thumb_damper(params: &Params, radius: f64) -> Component {
    if radius < params.thumb_fade_radius {
        Component::exponential_damper("ee thmiddle diff", params.thumb_damping, params.exponential_decay)
    } else {
        Component::linear_damper("ee thmiddle diff", params.thumb_damping)
    }
}

/// The WRJ1 centring spring (N·m/rad): `wrist_stiffness`, plus `thumb_fade_wrist_stiffness`
/// where the thumb damper fades.
fn wrist_stiffness(params: &Params, radius: f64) -> f64 {
    if radius < params.thumb_fade_radius {
        params.wrist_stiffness + params.thumb_fade_wrist_stiffness
    } else {
        params.wrist_stiffness
    }
}

/// Contact point `name`'s sub-mechanism: two revolutes (z, then x) at the centre `pose`, then
/// the radius (m) out to the contact point, which carries a small mass and the rotational
/// inertia that regularises its orientation.
fn add_sphere_contact(virtual_hand: &mut Mechanism, name: &str, pose: Pose, radius: f64, params: &Params) {
    let (r1, r2, ee) = (
        format!("revo_frame_1_{name}"),
        format!("revo_frame_2_{name}"),
        format!("ee_frame_{name}"),
    );
    for f in [&r1, &r2, &ee] {
        virtual_hand.add_frame(f.clone());
    }
    virtual_hand.add_joint(
        format!("revo_joint_1_{name}"),
        Joint::new("world", r1.clone(), JointKind::revolute(Vec3::z())).with_origin(pose),
    );
    virtual_hand.add_joint(
        format!("revo_joint_2_{name}"),
        Joint::new(r1, r2.clone(), JointKind::revolute(Vec3::x())),
    );
    virtual_hand.add_joint(
        format!("fixed_joint_{name}"),
        Joint::new(r2, ee.clone(), JointKind::Rigid).with_translation(Vec3::new(0.0, 0.0, radius)),
    );
    let ee_position = format!("{name} ee position");
    virtual_hand.add_coordinate(ee_position.clone(), Coordinate::frame_origin(ee.clone()));
    virtual_hand.add_component(
        format!("{name} ee mass"),
        Component::point_mass(ee_position.clone(), params.contact_mass),
    );
    if params.contact_damping > 0.0 {
        virtual_hand.add_component(
            format!("{name} ee damper"),
            Component::linear_damper(ee_position, params.contact_damping),
        );
    }
    let w = format!("__FrameAngularVelocity_{ee}");
    virtual_hand.add_coordinate(w.clone(), Coordinate::frame_angular_velocity(ee));
    virtual_hand.add_component(
        format!("{name} ee inertia"),
        Component::inertia(w, Mat3::identity() * (params.contact_inertia_factor * radius * radius / 5.0)),
    );
}

pub(crate) fn build(
    hand: &ShadowHand,
    hand_params: &HandParams,
    params: &Params,
    object: &ObjectSpec,
    pose: Option<Pose>,
) -> Result<Built> {
    let ObjectSpec::Sphere { radius } = *object else {
        return Err(GraspError::Object {
            message: format!("the object-centric power sphere grasps a sphere, not a {}", object.kind()),
        });
    };
    let pose = pose.unwrap_or_else(|| placement(params, radius));
    let (robot, mut virtual_hand) = hand_pair(hand, hand_params, Some(params.joint_limit_stiffness));
    for frame in [
        "rh_ffdistal",
        "rh_mfdistal",
        "rh_rfdistal",
        "rh_lfdistal",
        "rh_thdistal",
        "rh_thmiddle",
    ] {
        virtual_hand.add_coordinate(frame, Coordinate::frame_origin(frame));
    }
    // Contact points on the sphere: two revolutes (z, then x) at the centre, then the radius.
    let kinematics = PostureKinematics::new(hand, &pre_shape())?;
    let mut contact_start = Vec::new();
    for (name, hand_coord, _, _) in ATTRACTED_14 {
        // Rz(a)·Rx(b)·(0, 0, R) = R·(sin b sin a, −sin b cos a, cos b) in the object frame.
        let v = pose.rotation.transpose() * (kinematics.point(hand_coord)? - pose.translation);
        let u = v / v.norm();
        if params.contact_start == ContactStart::Nearest {
            contact_start.push((format!("revo_joint_1_{name}"), u.x.atan2(-u.y)));
            contact_start.push((format!("revo_joint_2_{name}"), u.z.clamp(-1.0, 1.0).acos()));
        }
        add_sphere_contact(&mut virtual_hand, name, pose, radius, params);
    }
    let mut system = finish("object-centric power sphere", robot, virtual_hand);
    let contacts = grid_contacts(params.base_stiffness, params.phalanx_ratio, params.finger_ratio);
    add_contact_springs(
        &mut system,
        &contacts,
        params.base_damping,
        params.max_exponential_damping,
        params.exponential_decay,
    );
    system.add_component("thmiddle massive damper", thumb_damper(params, radius));
    let wrist_stiffness = wrist_stiffness(params, radius);
    if wrist_stiffness > 0.0 {
        joint_spring(&mut system, "wr j1 angular spring", "rh_WRJ1", wrist_stiffness);
    }
    // Finger spacing: relative abduction between neighbours held at L (spec §3.2 signs).
    add_finger_spacing(&mut system, params.spacing_angle, params.spacing_stiffness, params.spacing_damping);
    system.add_coordinate("th spring length", Coordinate::constant(params.thumb_opposition));
    system.add_coordinate("th j4 error", Coordinate::difference(vm("rh_THJ4_coord"), "th spring length"));
    system.add_component(
        "th j4 angular spring",
        Component::linear_spring("th j4 error", params.thumb_opposition_stiffness),
    );
    crate::controllers::add_thumb_posture(&mut system, &pre_shape(), params.thumb_posture_stiffness);
    crate::controllers::add_distal_coupling(&mut system, params.distal_coupling_stiffness);
    let (repulsed, attracted) = wrap_points(&mut system);
    let barrier = Barrier {
        stiffness: params.object_stiffness,
        damping: params.object_damping,
        gate_factor: params.damper_gate_factor,
        size: radius,
    };
    let mut object = add_object_barriers(&mut system, object, &pose, barrier, &repulsed, &attracted);
    object.contacts = crate::controllers::ContactPlan::Sphere(
        ATTRACTED_14
            .iter()
            .map(|(n, _, _, _)| (format!("revo_joint_1_{n}"), format!("fixed_joint_{n}")))
            .collect(),
    );
    Ok(Built {
        system,
        pre_shape: pre_shape(),
        contact_start,
        schedule: ScheduleSpec::None,
        object: Some(object),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The three radius bands of the placement: small balls (fingertip pinch), the balls the
    /// thumb travels to (below `thumb_fade_radius`) and the large ones, each at its height.
    #[test]
    fn placement_puts_each_radius_band_at_its_height() {
        let p = Params::default();
        let centre = |radius: f64| placement(&p, radius).translation;
        let small = centre(0.015);
        assert_eq!((small.y, small.z), (p.small_placement_y, p.placement_height));
        for radius in [p.small_radius, 0.025, p.thumb_fade_radius - 1e-6] {
            let c = centre(radius);
            assert_eq!((c.y, c.z), (-radius - p.placement_gap, p.placement_height), "R {radius}");
        }
        for radius in [p.thumb_fade_radius, 0.04, 0.055] {
            let c = centre(radius);
            assert_eq!((c.y, c.z), (-radius - p.placement_gap, p.large_placement_height), "R {radius}");
        }
        assert!(p.large_placement_height > p.placement_height);
        // One height for every ball when the two are equal (the thesis).
        let thesis = Params {
            large_placement_height: p.placement_height,
            thumb_fade_radius: 0.0,
            ..p.clone()
        };
        for radius in [0.015, 0.025, 0.04] {
            assert_eq!(placement(&thesis, radius).translation.z, 0.33);
        }
    }
}
