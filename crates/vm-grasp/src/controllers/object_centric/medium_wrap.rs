//! Object-centric medium wrap around a cylinder (spec §6.1, thesis §5.2, Table C.1).

use serde::{Deserialize, Serialize};
use vm_core::{Component, Coordinate, Joint, JointKind, Mechanism, Pose, Vec3};

use crate::controllers::definition::{Definition, OBJECT_CENTRIC_RUN_S, OBJECT_CHECKED};
use crate::controllers::{
    add_contact_springs, add_object_barriers, finish, grid_contacts, hand_pair, joint_spring, posture, wrap_points, Barrier, Built,
    ContactStart, HandParams, PostureKinematics, ATTRACTED_14,
};
use crate::controllers::{ControllerParams, ScheduleSpec};
use crate::decode::decode_section;
use crate::error::{GraspError, Result};
use crate::grip::Grip;
use crate::hand::ShadowHand;
use crate::kind::{ControllerKind, Grasp, Strategy};
use crate::object::{circle_center_tangent_to_lines, ObjectSpec};
use crate::quantity::{COORDINATE, DECAY, MASS, RATIO};
use crate::rules::{Bad, Checked, Rules, M, NM_RAD, NS_M, N_M};

/// Parameters; defaults are the thesis' Appendix C (Table C.1) and, where it is silent, the
/// thesis code (spec D9).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// k_vo: virtual object stiffness (N/m).
    pub object_stiffness: f64,
    /// c_vo: virtual object damping (N·s/m).
    pub object_damping: f64,
    /// The object damper fades out at this multiple of the radius from the axis. Thesis text:
    /// 1.1 ("slightly higher than the spring"); thesis code: 1.05 (spec D5).
    pub damper_gate_factor: f64,
    /// m̄: mass of each sliding contact point (kg).
    pub contact_mass: f64,
    /// k_b: base contact stiffness (N/m).
    pub base_stiffness: f64,
    /// p: phalanx scaling factor (proximal-to-distal ratio).
    pub phalanx_ratio: f64,
    /// f: finger scaling factor (thumb-to-little ratio).
    pub finger_ratio: f64,
    /// c_b: base contact damping (N·s/m).
    pub base_damping: f64,
    /// c_max: maximum exponential damping (N·s/m).
    pub max_exponential_damping: f64,
    /// α: exponential damping decay rate (1/m); 161 gives 20 % at 1 cm.
    pub exponential_decay: f64,
    /// c_th: extra damping on the thumb middle phalanx's contact spring (N·s/m).
    pub thumb_damping: f64,
    /// Damping of each contact point's axial slider (N·s/m). Code value.
    pub slider_damping: f64,
    /// Stiffness pulling each slider back to its finger's plane (N/m). Code value.
    pub comeback_stiffness: f64,
    /// Springs holding WRJ1 and WRJ2 at 0 (N·m/rad). Code value.
    pub wrist_stiffness: f64,
    /// Springs holding the four J4 at 0 (N·m/rad): 0 in the ROS code, 0.01 in the notebook.
    pub knuckle_stiffness: f64,
    /// Deadzone springs at the URDF joint limits (N·m/rad). Code value.
    pub joint_limit_stiffness: f64,
    /// Margin added to the radius in the tangent placement (m). Code value.
    pub placement_margin: f64,
    /// Below this radius the cylinder is placed against the fingers (m): thesis d < 3 cm.
    pub small_radius: f64,
    /// In that case, the cylinder's top sits this far below the index knuckle (m). Code: 7 mm.
    pub small_offset: f64,
    /// In that case, the world y of the cylinder's axis (m). Code value −0.03.
    pub small_placement_y: f64,
    /// Damping of each sliding contact point's own motion over the cylinder, in the world frame
    /// (N·s/m; a linear damper on the contact point's position). Not in the thesis (0 = off):
    /// there the contact points turn freely about the axis, so the hand can roll around the
    /// object along a family of equally good grasps and creeps along it for seconds.
    pub contact_damping: f64,
    /// The thumb in the wrap-only branch (radius < `small_radius`): the thesis (§5.2.2) grasps a
    /// tube thinner than 3 cm with the four fingers alone; its code still attracts the thumb.
    pub wrap_only_thumb: WrapOnlyThumb,
    /// Where each sliding contact point starts: `top` (the thesis code: angle 0, the top of
    /// the cylinder) or `nearest` (about the axis, level with its hand point at the pre-shape).
    pub contact_start: ContactStart,
    /// Springs holding each thumb joint (THJ1–THJ5) toward its pre-shape value (N·m/rad). Not in
    /// the thesis (0 = off): there nothing but the two contact springs acts on the five thumb
    /// joints, so three thumb motions that keep thdistal and thmiddle on the surface cost
    /// nothing and the thumb drifts along them.
    pub thumb_posture_stiffness: f64,
    /// Springs on J1 − J2 of FF/MF/RF/LF (N·m/rad), as the real hand's coupled distal joints
    /// (one J0 actuator for both). Not in the thesis (0 = off): there J1 and J2 are free to
    /// trade against each other while both phalanges stay on the surface.
    pub distal_coupling_stiffness: f64,
    /// Grip force (`[parameters.grip]`, [`crate::grip`]): the object model shrinks by a squeeze
    /// depth once the contacts have settled. Not in the thesis (depth 0 = off, Appendix C); the
    /// default squeezes (issue 13).
    pub grip: Grip,
}

/// Whether the thumb's two contact springs exist in the wrap-only branch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WrapOnlyThumb {
    /// The thesis code: thdistal and thmiddle are attracted at every size.
    Attracted,
    /// The thesis text: below `small_radius` the thumb has no contact springs (and no thumb
    /// damper); it keeps its pre-shape, still repulsed by the object.
    Free,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            object_stiffness: 5.0,
            object_damping: 5.0,
            damper_gate_factor: 1.1,
            contact_mass: 0.01,
            base_stiffness: 0.05,
            phalanx_ratio: 0.5,
            finger_ratio: 1.5,
            base_damping: 0.05,
            max_exponential_damping: 0.1,
            exponential_decay: 161.0,
            thumb_damping: 10.0,
            slider_damping: 0.1,
            comeback_stiffness: 0.1,
            wrist_stiffness: 0.01,
            knuckle_stiffness: 0.0,
            joint_limit_stiffness: 0.01,
            placement_margin: 0.01,
            small_radius: 0.015,
            small_offset: 0.007,
            small_placement_y: -0.03,
            contact_damping: 0.0,
            wrap_only_thumb: WrapOnlyThumb::Attracted,
            contact_start: ContactStart::Top,
            thumb_posture_stiffness: 0.0,
            distal_coupling_stiffness: 0.0,
            grip: Grip::squeezing(0.004),
        }
    }
}

impl Definition for Params {
    fn kind(&self) -> ControllerKind {
        ControllerKind {
            strategy: Strategy::ObjectCentric,
            grasp: Grasp::MediumWrap,
        }
    }

    fn decode(&self, section: &str, user: Option<&toml::Value>) -> std::result::Result<ControllerParams, Bad> {
        decode_section(section, user, self.clone()).map(ControllerParams::OcMediumWrap)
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

    fn placement(&self, hand: &ShadowHand, spec: &ObjectSpec) -> Option<Result<Pose>> {
        match *spec {
            ObjectSpec::Cylinder { radius, .. } => Some(placement(hand, self, radius)),
            _ => None,
        }
    }

    fn validate(&self, r: &Rules) -> Checked {
        let Params {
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
        } = self;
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
        grip.validate(&r.sub("grip"))
    }
}

/// The medium-wrap pre-shape: the thumb extended (THJ4 = 1.2), all else 0.
pub fn pre_shape() -> [f64; 24] {
    posture(&[("rh_THJ4", 1.2)])
}

/// The thesis' cylinder placement (axis along world x), from the pre-shape kinematics:
/// below `small_radius` against the fingers, else tangent to the index and thumb lines.
pub fn placement(hand: &ShadowHand, params: &Params, radius: f64) -> Result<Pose> {
    let k = PostureKinematics::new(hand, &pre_shape())?;
    let centre = if radius < params.small_radius {
        let knuckle = k.frame("rh_ffknuckle")?;
        Vec3::new(0.0, params.small_placement_y, knuckle.z - radius - params.small_offset)
    } else {
        let yz = |v: Vec3| [v.y, v.z];
        let c = circle_center_tangent_to_lines(
            yz(k.frame("rh_fftip")?),
            yz(k.frame("rh_ffmiddle")?),
            yz(k.frame("rh_thtip")?),
            yz(k.frame("rh_thmiddle")?),
            radius + params.placement_margin,
        )?;
        Vec3::new(0.0, c[0], c[1])
    };
    Ok(Pose::from_translation(centre))
}

/// Contact point `name`'s sub-mechanism: from `root` (on the axis, in the object's orientation)
/// a prismatic joint along the axis, a revolute about it and the radius (m) out to the contact
/// point, which carries a small mass, the slider a damper and a spring back to the root.
fn add_sliding_contact(virtual_hand: &mut Mechanism, name: &str, root: Pose, radius: f64, params: &Params) {
    let (center, prism, revo, ee) = (
        format!("center_frame_{name}"),
        format!("prism_frame_{name}"),
        format!("revo_frame_{name}"),
        format!("ee_frame_{name}"),
    );
    for f in [&center, &prism, &revo, &ee] {
        virtual_hand.add_frame(f.clone());
    }
    virtual_hand.add_joint(
        format!("root_joint_{name}"),
        Joint::new("world", center.clone(), JointKind::Rigid).with_origin(root),
    );
    virtual_hand.add_joint(
        format!("prism_joint_{name}"),
        Joint::new(center.clone(), prism.clone(), JointKind::prismatic(Vec3::x())),
    );
    virtual_hand.add_joint(
        format!("revo_joint_{name}"),
        Joint::new(prism.clone(), revo.clone(), JointKind::revolute(Vec3::x())),
    );
    virtual_hand.add_joint(
        format!("fixed_joint_{name}"),
        Joint::new(revo, ee.clone(), JointKind::Rigid).with_translation(Vec3::new(0.0, 0.0, radius)),
    );
    let ee_position = format!("{name} ee position");
    virtual_hand.add_coordinate(ee_position.clone(), Coordinate::frame_origin(ee));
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
    let slider = format!("prism_joint_{name}");
    virtual_hand.add_coordinate(slider.clone(), Coordinate::joint_subspace(slider.clone()));
    virtual_hand.add_component(format!("{slider} damper"), Component::linear_damper(slider, params.slider_damping));
    virtual_hand.add_coordinate(center.clone(), Coordinate::frame_origin(center.clone()));
    virtual_hand.add_coordinate(prism.clone(), Coordinate::frame_origin(prism.clone()));
    let comeback = format!("{name}_prismatic_error");
    virtual_hand.add_coordinate(comeback.clone(), Coordinate::difference(center, prism));
    virtual_hand.add_component(
        format!("{name} comeback spring"),
        Component::linear_spring(comeback, params.comeback_stiffness),
    );
}

pub(crate) fn build(
    hand: &ShadowHand,
    hand_params: &HandParams,
    params: &Params,
    object: &ObjectSpec,
    pose: Option<Pose>,
) -> Result<Built> {
    let ObjectSpec::Cylinder { radius, .. } = *object else {
        return Err(GraspError::Object {
            message: format!("the object-centric medium wrap grasps a cylinder, not a {}", object.kind()),
        });
    };
    let pose = match pose {
        Some(p) => p,
        None => placement(hand, params, radius)?,
    };
    let pre_shape = pre_shape();
    let kinematics = PostureKinematics::new(hand, &pre_shape)?;
    let (robot, mut virtual_hand) = hand_pair(hand, hand_params, Some(params.joint_limit_stiffness));
    for frame in [
        "rh_ffdistal",
        "rh_mfdistal",
        "rh_rfdistal",
        "rh_lfdistal",
        "rh_thdistal",
        "rh_ffproximal",
        "rh_thmiddle",
    ] {
        virtual_hand.add_coordinate(frame, Coordinate::frame_origin(frame));
    }
    // Sliding contact points: centre → prismatic (axial) → revolute (about the axis) → radius.
    let axis = pose.rotation * Vec3::x();
    let thumb_free = radius < params.small_radius && params.wrap_only_thumb == WrapOnlyThumb::Free;
    let is_attracted = |name: &str| !(thumb_free && name.starts_with("th"));
    let mut plan = Vec::new();
    let mut contact_start = Vec::new();
    for (name, hand_coord, _, _) in ATTRACTED_14.into_iter().filter(|(n, _, _, _)| is_attracted(n)) {
        let hand_point = kinematics.point(hand_coord)?;
        plan.push((format!("root_joint_{name}"), format!("fixed_joint_{name}"), hand_point));
        let axial = axis.dot(&(hand_point - pose.translation));
        if params.contact_start == ContactStart::Nearest {
            // The revolute turns (0, 0, r) about x: (0, −r·sin θ, r·cos θ) in the object frame.
            let v = pose.rotation.transpose() * (hand_point - pose.translation);
            contact_start.push((format!("revo_joint_{name}"), (-v.y).atan2(v.z)));
        }
        let root = Pose {
            rotation: pose.rotation,
            translation: pose.translation + axial * axis,
        };
        add_sliding_contact(&mut virtual_hand, name, root, radius, params);
    }
    let mut system = finish("object-centric medium wrap", robot, virtual_hand);
    let mut contacts = grid_contacts(params.base_stiffness, params.phalanx_ratio, params.finger_ratio);
    contacts.retain(|(n, _, _)| is_attracted(n));
    add_contact_springs(
        &mut system,
        &contacts,
        params.base_damping,
        params.max_exponential_damping,
        params.exponential_decay,
    );
    if !thumb_free {
        system.add_component(
            "thmiddle massive damper",
            Component::linear_damper("ee thmiddle diff", params.thumb_damping),
        );
    }
    if !thumb_free {
        crate::controllers::add_thumb_posture(&mut system, &pre_shape, params.thumb_posture_stiffness);
    }
    crate::controllers::add_distal_coupling(&mut system, params.distal_coupling_stiffness);
    joint_spring(&mut system, "wr j1 angular spring", "rh_WRJ1", params.wrist_stiffness);
    joint_spring(&mut system, "wr j2 angular spring", "rh_WRJ2", params.wrist_stiffness);
    if params.knuckle_stiffness > 0.0 {
        for f in ["FF", "MF", "RF", "LF"] {
            joint_spring(
                &mut system,
                &format!("{} j4 angular spring", f.to_lowercase()),
                &format!("rh_{f}J4"),
                params.knuckle_stiffness,
            );
        }
    }
    let (repulsed, mut attracted) = wrap_points(&mut system);
    attracted.retain(|(n, _)| is_attracted(n));
    let barrier = Barrier {
        stiffness: params.object_stiffness,
        damping: params.object_damping,
        gate_factor: params.damper_gate_factor,
        size: radius,
    };
    let mut object = add_object_barriers(&mut system, object, &pose, barrier, &repulsed, &attracted);
    object.contacts = crate::controllers::ContactPlan::Wrap(plan);
    Ok(Built {
        system,
        pre_shape,
        contact_start,
        schedule: ScheduleSpec::None,
        object: Some(object),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placement_matches_spec_table() {
        let hand = ShadowHand::project_default().unwrap();
        let p = Params::default();
        // §6.1: r → centre (y, z).
        for (r, y, z) in [
            (0.015, -0.0350, 0.3065),
            (0.02, -0.0400, 0.3130),
            (0.03, -0.0500, 0.3261),
            (0.04, -0.0600, 0.3393),
            (0.01, -0.03, 0.3250),
            (0.0149, -0.03, 0.3201),
        ] {
            let c = placement(&hand, &p, r).unwrap().translation;
            assert!((c.y - y).abs() < 6e-5 && (c.z - z).abs() < 6e-5 && c.x == 0.0, "r = {r}: {c:?}");
        }
    }
}
