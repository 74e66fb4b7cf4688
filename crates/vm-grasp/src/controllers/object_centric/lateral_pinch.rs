//! Object-centric lateral pinch of a box (spec §6.3, thesis §5.4, Table C.3).
//!
//! The thesis switched each box face's springs on and off at every sub-step depending on which
//! face's "shadow" a point was in. Here the box is one continuous shape-distance barrier (a
//! parry cuboid), which pushes a point out through the nearest face with no switching.
//!
//! The thesis repulses finger points only. With this project's URDF the wrist (WRJ1/WRJ2)
//! turns the palm box into the told box, so the book is pressed onto the palm rather than held
//! between thumb and index; `palm_barrier_stiffness` (off in the thesis profile) adds the same
//! barrier for a lattice of points on the palm's collision box.

use serde::{Deserialize, Serialize};
use vm_core::{virtual_mechanism as vm, Component, Coordinate, Gain, Joint, JointKind, Mechanism, Pose, System, Vec3};

use crate::controllers::definition::{Definition, OBJECT_CENTRIC_RUN_S, OBJECT_CHECKED};
use crate::controllers::{
    add_contact_springs, add_object_barriers, finish, hand_pair, posture, Barrier, BarrierNames, BoxContactNames, Built, ContactPlan,
    HandParams,
};
use crate::controllers::{ControllerParams, ScheduleSpec};
use crate::decode::decode_section;
use crate::error::{GraspError, Result};
use crate::grip::Grip;
use crate::hand::ShadowHand;
use crate::kind::{ControllerKind, Grasp, Strategy};
use crate::object::ObjectSpec;
use crate::quantity::{COORDINATE, DECAY, MASS, RATIO};
use crate::rules::{Bad, Checked, Rules, M, NM_RAD, NS_M, N_M};

/// Parameters; defaults are the thesis' Appendix C (Table C.3) and, where it is silent, the
/// code (spec D8).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// k_vo (N/m).
    pub object_stiffness: f64,
    /// c_vo (N·s/m).
    pub object_damping: f64,
    /// The object damper fades out at this multiple of the half thickness (thesis 1.1).
    pub damper_gate_factor: f64,
    /// m (kg).
    pub contact_mass: f64,
    /// k_x: index contact stiffness perpendicular to the face (N/m).
    pub index_normal_stiffness: f64,
    /// Thumb contact stiffness perpendicular to the face (N/m). Code value 0.1.
    pub thumb_normal_stiffness: f64,
    /// k_yz: contact stiffness along the face (N/m).
    pub tangential_stiffness: f64,
    /// k_pull: corner-pulling stiffness (N/m).
    pub corner_stiffness: f64,
    /// Corner-pulling damping (N·s/m). Code value.
    pub corner_damping: f64,
    /// c_b (N·s/m).
    pub base_damping: f64,
    /// c_max (N·s/m).
    pub max_exponential_damping: f64,
    /// α (1/m): Table C.3 gives 460 (10 % at 5 mm; spec D6).
    pub exponential_decay: f64,
    /// Extra damping on the thumb distal contact (N·s/m): none in the thesis ("ineffective"),
    /// 1.0 in the code (spec D7).
    pub thumb_damping: f64,
    /// Damping of the contact sliders (N·s/m). Code value.
    pub slider_damping: f64,
    /// Deadzone stiffness keeping the sliders off the face edges (N/m). Code value.
    pub slider_limit_stiffness: f64,
    /// Distance the sliders keep from the face edges (m). Code value.
    pub slider_margin: f64,
    /// Spring centring the thumb's THJ1 point on the face in y (N/m). Code value.
    pub thumb_centring_stiffness: f64,
    /// Its damping (N·s/m). Code value.
    pub thumb_centring_damping: f64,
    /// Deadzone springs at the URDF joint limits (N·m/rad).
    pub joint_limit_stiffness: f64,
    /// The box's index-side face sits at this world x (m): constant finger–object distance.
    pub index_face_x: f64,
    /// Centre y of the box (m).
    pub placement_y: f64,
    /// Height of the box's bottom face (m, world z).
    pub bottom_z: f64,
    /// Stiffness of the object barrier on the palm (N/m): points on the surface of the palm's
    /// URDF collision box (a lattice, [`PALM_POINT_SPACING`]) are repulsed from the box like
    /// the finger points, with the object damper. 0 = none, the thesis (only finger points are
    /// repulsed); default k_vo (issue 13: without it the wrist turns this URDF's palm into
    /// the book).
    pub palm_barrier_stiffness: f64,
    /// Distance the palm barrier keeps the palm box outside the object model (m): its spring
    /// acts on (distance − clearance), so the palm rests outside the told box even while the
    /// hand pushes it. Inactive while `palm_barrier_stiffness` = 0.
    pub palm_clearance: f64,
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
            index_normal_stiffness: 0.01,
            thumb_normal_stiffness: 0.1,
            tangential_stiffness: 0.1,
            corner_stiffness: 0.1,
            corner_damping: 0.05,
            base_damping: 0.05,
            max_exponential_damping: 0.1,
            exponential_decay: 460.0,
            thumb_damping: 0.0,
            slider_damping: 0.05,
            slider_limit_stiffness: 5.0,
            slider_margin: 0.015,
            thumb_centring_stiffness: 0.1,
            thumb_centring_damping: 0.05,
            joint_limit_stiffness: 0.01,
            index_face_x: 0.042,
            placement_y: -0.03,
            bottom_z: 0.32,
            palm_barrier_stiffness: 5.0,
            palm_clearance: 0.002,
            grip: Grip::squeezing(0.002),
        }
    }
}

impl Definition for Params {
    fn kind(&self) -> ControllerKind {
        ControllerKind {
            strategy: Strategy::ObjectCentric,
            grasp: Grasp::LateralPinch,
        }
    }

    fn decode(&self, section: &str, user: Option<&toml::Value>) -> std::result::Result<ControllerParams, Bad> {
        decode_section(section, user, self.clone()).map(ControllerParams::OcLateralPinch)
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
            ObjectSpec::Box { half_extents } => Some(Ok(placement(self, half_extents))),
            _ => None,
        }
    }

    fn check_object(&self, spec: &ObjectSpec) -> Checked {
        if let ObjectSpec::Box { half_extents: [_, w, h] } = *spec {
            if w <= self.slider_margin || h <= self.slider_margin {
                return Err((
                    "object.half_extents".into(),
                    format!(
                        "the half width ({w} m) and half height ({h} m) must exceed parameters.slider_margin ({} m)",
                        self.slider_margin
                    ),
                ));
            }
        }
        Ok(())
    }

    fn validate(&self, r: &Rules) -> Checked {
        let Params {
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
        } = self;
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
        grip.validate(&r.sub("grip"))
    }
}

/// The lateral-pinch pre-shape of the virtual hand (spec §6.3): MF/RF/LF closed, index half
/// flexed, thumb at maximum extension.
pub fn pre_shape() -> [f64; 24] {
    posture(&[
        ("rh_THJ4", 0.2),
        ("rh_THJ2", -0.7),
        ("rh_THJ1", -0.26),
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
    ])
}

/// The thesis' box placement: index face at a constant distance from the index plane.
pub fn placement(params: &Params, half_extents: [f64; 3]) -> Pose {
    let [t, _, h] = half_extents;
    Pose::from_translation(Vec3::new(params.index_face_x + t, params.placement_y, params.bottom_z + h))
}

/// Largest spacing of the palm barrier's points on the palm box surface (m): a box edge
/// pressing between two points that are both outside stays within a fraction of this. 2 cm:
/// the palm ends as far outside the told books in free motion (`tests/lateral_pinch_palm.rs`,
/// 1.8 mm) as with 1 cm, at a third of the points (each a distance, a spring and a damper).
pub const PALM_POINT_SPACING: f64 = 0.02;

/// The palm link whose collision boxes the palm barrier covers.
const PALM_LINK: &str = "rh_palm";

/// Points on the surface of a box (centre pose `origin`, half extents `half`), in the box's
/// link frame: every point of a lattice with at most `spacing` between neighbours that lies
/// on a face (corners and edges included).
fn box_surface_lattice(origin: &Pose, half: &Vec3, spacing: f64) -> Vec<Vec3> {
    let counts: Vec<usize> = (0..3).map(|k| (2.0 * half[k] / spacing).ceil() as usize + 1).collect();
    let at = |k: usize, i: usize| -half[k] + 2.0 * half[k] * i as f64 / (counts[k] - 1) as f64;
    let mut points = Vec::new();
    for i in 0..counts[0] {
        for j in 0..counts[1] {
            for l in 0..counts[2] {
                let on_face = [(i, 0), (j, 1), (l, 2)].iter().any(|&(n, k)| n == 0 || n == counts[k] - 1);
                if on_face {
                    points.push(origin.transform_point(&Vec3::new(at(0, i), at(1, j), at(2, l))));
                }
            }
        }
    }
    points
}

/// Adds a system-level coordinate for each palm barrier point and returns their names.
fn add_palm_points(system: &mut vm_core::System, hand: &ShadowHand) -> Result<Vec<String>> {
    let boxes: Vec<_> = hand.collision_boxes(PALM_LINK).collect();
    if boxes.is_empty() {
        return Err(GraspError::Hand {
            message: format!("palm_barrier_stiffness > 0 needs a collision box on {PALM_LINK} in the hand's description"),
        });
    }
    let mut points = Vec::new();
    for (b, palm_box) in boxes.iter().enumerate() {
        for (i, p) in box_surface_lattice(&palm_box.origin, &palm_box.half_extents, PALM_POINT_SPACING)
            .into_iter()
            .enumerate()
        {
            let name = format!("palm{b} point {i}");
            system.add_coordinate(name.clone(), Coordinate::frame_point(vm(PALM_LINK), p));
            points.push(name);
        }
    }
    Ok(points)
}

/// The palm barrier: for each palm point, its signed distance `d` to the object model (listed
/// with the object's barriers, so it follows [`crate::Controller::set_object`] and the grip's
/// squeeze, and counts in [`crate::Controller::min_barrier_distance`]), and on the gap
/// `d − clearance` a reverse-ReLU spring and the object's gated damper. The clearance keeps
/// the spring's rest penetration (push / stiffness) outside the told box. Returns
/// their names.
fn add_palm_barrier(
    system: &mut vm_core::System,
    object: &crate::controllers::ObjectModel,
    barrier: Barrier,
    clearance: f64,
    points: &[String],
) -> Vec<BarrierNames> {
    let (shape, _) = object.spec.shape();
    let shape_pose = object.spec.shape_pose(&object.pose);
    let kind = object.spec.kind();
    system.add_coordinate("palm clearance", Coordinate::constant(clearance));
    let mut barriers = Vec::with_capacity(points.len());
    for name in points {
        let distance = format!("{name} {kind} distance");
        let gap = format!("{name} {kind} gap");
        system.add_coordinate(
            distance.clone(),
            Coordinate::shape_distance(name.clone(), shape.clone(), shape_pose),
        );
        system.add_coordinate(gap.clone(), Coordinate::difference(distance.clone(), "palm clearance"));
        system.add_component(
            format!("{name} {kind} repulsive spring"),
            Component::relu_spring(gap.clone(), barrier.stiffness, true),
        );
        let damper = format!("{name} {kind} damper");
        system.add_component(
            damper.clone(),
            Component::rectified_damper(
                gap,
                barrier.damping,
                (-barrier.size, (barrier.gate_factor - 1.0) * barrier.size),
                true,
                false,
            ),
        );
        barriers.push(BarrierNames { distance, damper });
    }
    barriers
}

/// The rigid joint placing contact `name`'s sub-mechanism at the box centre.
fn base_joint(name: &str) -> String {
    format!("base_joint_{name}")
}

/// Contact `name`'s slider `k` (1: along y, 2: along z, in the box frame).
fn slider_joint(k: usize, name: &str) -> String {
    format!("prism_joint_{k}_{name}")
}

/// The rigid joint from contact `name`'s sliders to its face.
fn face_joint(name: &str) -> String {
    format!("rigid_joint_{name}")
}

/// The (lower, upper) bound constants of the deadzone springs on `coord`, as
/// [`vm_core::Mechanism::add_deadzone_springs`] names them.
fn deadzone_bounds(coord: &str) -> (String, String) {
    (format!("lb_{coord}"), format!("ub_{coord}"))
}

/// The corner (a world point) the proximal index contact is pulled to.
const EXT_CORNER: &str = "ext corner";
/// The corner the fingertip index contact is pulled to.
const INT_CORNER: &str = "int corner";
/// The box centre (a world point) the thumb is centred on.
const BOX_POSITION: &str = "box position";

/// Attracted points: (name, hand frame, side of the box: −1 index face, +1 thumb face).
const ATTRACTED: [(&str, &str, f64); 6] = [
    ("fftip", "rh_fftip", -1.0),
    ("ffdistal", "rh_ffdistal", -1.0),
    ("ffmiddle", "rh_ffmiddle", -1.0),
    ("ffprox", "rh_ffproximal", -1.0),
    ("thtip", "rh_thtip", 1.0),
    ("thdistal", "rh_thdistal", 1.0),
];

/// Repulsed points (spec §6.3, including the code's duplicate fftip, B14).
const REPULSED: [(&str, &str); 11] = [
    ("fftip_mass", "rh_fftip_mass_coord"),
    ("ffmiddle_mass", "rh_ffmiddle_mass_coord"),
    ("ffprox_mass", "rh_ffproximal_mass_coord"),
    ("fftip", "rh_fftip"),
    ("ffmiddle", "rh_ffmiddle"),
    ("ffprox", "rh_ffproximal"),
    ("thtip", "rh_thtip"),
    ("thdistal", "rh_thdistal"),
    ("thdistal_mass", "rh_thdistal_mass_coord"),
    ("thproximal_mass", "rh_thproximal_mass_coord"),
    ("thmiddle", "rh_thmiddle"),
];

/// Contact point `name`'s sub-mechanism on the face `side` (−1 index, +1 thumb) of the box
/// at `pose` with half extents `[t, w, h]` (m): a rigid base at the centre, sliders along y and
/// z (each damped, held inside the face by deadzone springs `slider_margin` from its edges),
/// and a rigid joint out to the face, where the contact point carries a small mass.
fn add_face_contact(virtual_hand: &mut Mechanism, name: &str, side: f64, pose: Pose, [t, w, h]: [f64; 3], params: &Params) {
    let (base, p1, p2, ee) = (
        format!("base_frame_{name}"),
        format!("prism_frame_1_{name}"),
        format!("prism_frame_2_{name}"),
        format!("ee_frame_{name}"),
    );
    for f in [&base, &p1, &p2, &ee] {
        virtual_hand.add_frame(f.clone());
    }
    virtual_hand.add_joint(
        base_joint(name),
        Joint::new("world", base.clone(), JointKind::Rigid).with_origin(pose),
    );
    virtual_hand.add_joint(slider_joint(1, name), Joint::new(base, p1.clone(), JointKind::prismatic(Vec3::y())));
    virtual_hand.add_joint(slider_joint(2, name), Joint::new(p1, p2.clone(), JointKind::prismatic(Vec3::z())));
    virtual_hand.add_joint(
        face_joint(name),
        Joint::new(p2, ee.clone(), JointKind::Rigid).with_translation(Vec3::new(side * t, 0.0, 0.0)),
    );
    let ee_position = format!("{name} ee position");
    virtual_hand.add_coordinate(ee_position.clone(), Coordinate::frame_origin(ee));
    virtual_hand.add_component(format!("{name} ee mass"), Component::point_mass(ee_position, params.contact_mass));
    for (k, half) in [(1, w), (2, h)] {
        let slider = slider_joint(k, name);
        virtual_hand.add_coordinate(slider.clone(), Coordinate::joint_subspace(slider.clone()));
        virtual_hand.add_component(
            format!("{slider} damper"),
            Component::linear_damper(slider.clone(), params.slider_damping),
        );
        virtual_hand.add_deadzone_springs(
            params.slider_limit_stiffness,
            (-half + params.slider_margin, half - params.slider_margin),
            &slider,
        );
    }
}

/// Corner pulling: the proximal contact toward the palm-side bottom corner, the tip contact
/// toward the fingertip-side bottom corner, both on the index face.
fn add_corner_pulls(system: &mut System, params: &Params, pose: &Pose, [t, w, h]: [f64; 3]) {
    for (corner, contact, local) in [
        (EXT_CORNER, "ffprox", Vec3::new(-t, w, -h)),
        (INT_CORNER, "fftip", Vec3::new(-t, -w, -h)),
    ] {
        system.add_coordinate(corner, Coordinate::constant_vec3(pose.transform_point(&local)));
        let diff = format!("{corner} diff");
        system.add_coordinate(diff.clone(), Coordinate::difference(vm(&format!("{contact} ee position")), corner));
        system.add_component(
            format!("{corner} spring"),
            Component::linear_spring(diff.clone(), params.corner_stiffness),
        );
        system.add_component(format!("{corner} damper"), Component::linear_damper(diff, params.corner_damping));
    }
}

/// Thumb centring: the THJ1 point pulled to the face centre along y.
fn add_thumb_centring(system: &mut System, params: &Params, pose: &Pose) {
    system.add_coordinate(BOX_POSITION, Coordinate::constant_vec3(pose.translation));
    system.add_coordinate("th distal box diff", Coordinate::difference(BOX_POSITION, vm("rh_thdistal")));
    system.add_coordinate("th distal y diff", Coordinate::slice("th distal box diff", &[1]));
    system.add_component(
        "th distal y spring",
        Component::linear_spring("th distal y diff", params.thumb_centring_stiffness),
    );
    system.add_component(
        "th distal y damper",
        Component::linear_damper("th distal y diff", params.thumb_centring_damping),
    );
}

pub(crate) fn build(
    hand: &ShadowHand,
    hand_params: &HandParams,
    params: &Params,
    object: &ObjectSpec,
    pose: Option<Pose>,
) -> Result<Built> {
    let ObjectSpec::Box { half_extents } = *object else {
        return Err(GraspError::Object {
            message: format!("the object-centric lateral pinch grasps a box, not a {}", object.kind()),
        });
    };
    let [t, w, h] = half_extents;
    if w <= params.slider_margin || h <= params.slider_margin {
        return Err(GraspError::Object {
            message: format!(
                "box half width {w} m and half height {h} m must exceed the slider margin {} m",
                params.slider_margin
            ),
        });
    }
    let pose = pose.unwrap_or_else(|| placement(params, half_extents));
    let (robot, mut virtual_hand) = hand_pair(hand, hand_params, Some(params.joint_limit_stiffness));
    for frame in [
        "rh_fftip",
        "rh_ffdistal",
        "rh_ffmiddle",
        "rh_ffproximal",
        "rh_thtip",
        "rh_thdistal",
        "rh_thmiddle",
    ] {
        virtual_hand.add_coordinate(frame, Coordinate::frame_origin(frame));
    }
    // Contact points sliding on the two large faces: base at the centre → y → z → to the face.
    for (name, _, side) in ATTRACTED {
        add_face_contact(&mut virtual_hand, name, side, pose, half_extents, params);
    }
    let mut system = finish("object-centric lateral pinch", robot, virtual_hand);
    let contacts: Vec<(&str, String, Gain)> = ATTRACTED
        .iter()
        .map(|(name, frame, side)| {
            let normal = if *side > 0.0 {
                params.thumb_normal_stiffness
            } else {
                params.index_normal_stiffness
            };
            (
                *name,
                vm(frame),
                Gain::Diagonal(Vec3::new(normal, params.tangential_stiffness, params.tangential_stiffness)),
            )
        })
        .collect();
    add_contact_springs(
        &mut system,
        &contacts,
        params.base_damping,
        params.max_exponential_damping,
        params.exponential_decay,
    );
    if params.thumb_damping > 0.0 {
        system.add_component(
            "ee thdistal mass damper",
            Component::linear_damper("ee thdistal diff", params.thumb_damping),
        );
    }
    add_corner_pulls(&mut system, params, &pose, half_extents);
    add_thumb_centring(&mut system, params, &pose);
    let repulsed: Vec<(&str, String)> = REPULSED.iter().map(|(n, c)| (*n, vm(c))).collect();
    let attracted: Vec<(&str, String)> = ATTRACTED.iter().map(|(n, f, _)| (*n, vm(f))).collect();
    let barrier = Barrier {
        stiffness: params.object_stiffness,
        damping: params.object_damping,
        gate_factor: params.damper_gate_factor,
        size: t,
    };
    let mut object = add_object_barriers(&mut system, object, &pose, barrier, &repulsed, &attracted);
    if params.palm_barrier_stiffness > 0.0 {
        let palm = Barrier {
            stiffness: params.palm_barrier_stiffness,
            ..barrier
        };
        let points = add_palm_points(&mut system, hand)?;
        object
            .barriers
            .extend(add_palm_barrier(&mut system, &object, palm, params.palm_clearance, &points));
    }
    object.contacts = ContactPlan::Box {
        contacts: ATTRACTED
            .iter()
            .map(|(name, _, side)| BoxContactNames {
                base: base_joint(name),
                face: face_joint(name),
                side: *side,
                sliders: [1, 2].map(|k| deadzone_bounds(&slider_joint(k, name))),
            })
            .collect(),
        margin: params.slider_margin,
        ext_corner: EXT_CORNER.into(),
        int_corner: INT_CORNER.into(),
        box_position: BOX_POSITION.into(),
    };
    Ok(Built {
        system,
        pre_shape: pre_shape(),
        contact_start: Vec::new(),
        schedule: ScheduleSpec::None,
        object: Some(object),
    })
}
