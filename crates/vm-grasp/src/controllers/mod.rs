//! The seven controllers, each built from vm-core parts exactly as the specification
//! (`docs/spec/grasp-controllers.md` §4–§6) describes, plus the pieces they share.

pub(crate) mod definition;
pub mod feedback;
pub mod hand_centric;
pub mod object_centric;
mod registry;

// The flat paths from before the controllers were grouped by strategy: other crates, the tests
// and the profiles' comments (`vm_grasp::controllers::oc_power_sphere::Params`) name them.
pub use feedback::medium_wrap as feedback_medium_wrap;
pub use hand_centric::{lateral_pinch as tp_lateral_pinch, medium_wrap as tp_medium_wrap, power_sphere as tp_power_sphere};
pub use object_centric::{lateral_pinch as oc_lateral_pinch, medium_wrap as oc_medium_wrap, power_sphere as oc_power_sphere};

use serde::{Deserialize, Serialize};
use vm_core::{virtual_mechanism as vm, Component, Coordinate, Data, Gain, Mechanism, Pose, Shape, System, Vec3};

pub(crate) use definition::Definition;
pub use registry::ControllerParams;
pub(crate) use registry::{Schedule, ScheduleSpec};

use crate::error::Result;
use crate::hand::{ShadowHand, JOINT_NAMES};
use crate::object::ObjectSpec;

/// Everything a controller module hands to [`crate::Controller`].
pub(crate) struct Built {
    pub system: System,
    /// Initial virtual-hand posture, by joint in [`JOINT_NAMES`] order (rad).
    pub pre_shape: [f64; 24],
    /// Initial positions of other virtual-mechanism joints (the contact sub-mechanisms), by
    /// joint name (rad or m); every joint not listed starts at 0.
    pub contact_start: Vec<(String, f64)>,
    pub schedule: ScheduleSpec,
    pub object: Option<ObjectModel>,
}

/// The object model inside a compiled controller: names of the coordinates that measure it.
#[derive(Clone, Debug)]
pub(crate) struct ObjectModel {
    pub spec: ObjectSpec,
    pub pose: Pose,
    /// The barrier of every repulsed hand point.
    pub barriers: Vec<BarrierNames>,
    /// (point name, shape-distance coordinate) of every attracted hand point (not used by any
    /// component: evaluated for reporting only).
    pub clearances: Vec<(String, String)>,
    /// The damper gate factor and the size it is relative to (radius, half thickness).
    pub gate_factor: f64,
    /// How the contact sub-mechanisms follow the object when it changes at run time.
    pub contacts: ContactPlan,
}

/// One repulsed hand point's barrier, by the names its builder gave the parts the running
/// controller moves.
#[derive(Clone, Debug)]
pub(crate) struct BarrierNames {
    /// The shape-distance coordinate (m, signed: negative inside the object).
    pub distance: String,
    /// The position-gated damper, whose gate scales with the object's size.
    pub damper: String,
}

/// The joints that place the sliding contact points on the object (set when the object moves
/// or changes size; see [`crate::Controller::set_object`]).
#[derive(Clone, Debug, Default)]
pub(crate) enum ContactPlan {
    /// No object.
    #[default]
    None,
    /// Cylinder: (root joint, fixed radius joint, the hand point it follows at the pre-shape).
    Wrap(Vec<(String, String, Vec3)>),
    /// Sphere: (first revolute joint at the centre, fixed radius joint).
    Sphere(Vec<(String, String)>),
    /// Box: the contacts on the two large faces, the slider margin (m) and the names of the
    /// constants that follow the box (the corners the index contacts are pulled to, the centre
    /// the thumb is centred on).
    Box {
        contacts: Vec<BoxContactNames>,
        margin: f64,
        ext_corner: String,
        int_corner: String,
        box_position: String,
    },
}

/// One sliding contact on a face of the box, by the names of what moves with the box.
#[derive(Clone, Debug)]
pub(crate) struct BoxContactNames {
    /// The rigid joint at the box centre.
    pub base: String,
    /// The rigid joint from the sliders to the face (x = side · half thickness).
    pub face: String,
    /// Which face: −1 index, +1 thumb.
    pub side: f64,
    /// The (lower, upper) deadzone-bound constants of the two sliders: along y, then z.
    pub sliders: [(String, String); 2],
}

/// Where the sliding contact points of the wrap and the sphere start.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ContactStart {
    /// The thesis code: every contact point starts at its sub-mechanism's zero, the top of the
    /// object (world +z of the object frame), and has to travel over the surface to its hand
    /// point, dragging the hand with it.
    Top,
    /// Each contact point starts at the surface point nearest its hand point at the pre-shape
    /// (the projection onto the cylinder's surface about the axis, onto the sphere from the
    /// centre), so the contact springs pull the hand straight onto the object from the start.
    Nearest,
}

/// Parameters of the virtual hand shared by every controller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HandParams {
    /// Damping of every virtual joint (N·m·s/rad). Thesis: 1e-4.
    pub joint_damping: f64,
}

impl Default for HandParams {
    fn default() -> Self {
        HandParams { joint_damping: 1e-4 }
    }
}

/// The two copies of the hand (spec §4.1): the robot twin, with a `<J>_coord` joint coordinate
/// per joint; and the virtual hand, with `<J>_coord`, a `<J>_damper`, and, when
/// `limit_stiffness` is given, deadzone springs at the exact URDF limits.
pub(crate) fn hand_pair(hand: &ShadowHand, params: &HandParams, limit_stiffness: Option<f64>) -> (Mechanism, Mechanism) {
    let mut robot = hand.mechanism().clone();
    let mut virtual_hand = hand.mechanism().clone();
    for joint in hand.joints() {
        let coord = format!("{}_coord", joint.name);
        robot.add_coordinate(coord.clone(), Coordinate::joint_subspace(joint.name));
        virtual_hand.add_coordinate(coord.clone(), Coordinate::joint_subspace(joint.name));
        virtual_hand.add_component(
            format!("{}_damper", joint.name),
            Component::linear_damper(coord.clone(), params.joint_damping),
        );
        if let Some(k) = limit_stiffness {
            virtual_hand.add_deadzone_springs(k, (joint.limits.lower, joint.limits.upper), &coord);
        }
    }
    (robot, virtual_hand)
}

/// Gravity compensation of every point mass of the virtual mechanism (net effect of the
/// thesis' `add_gravity_compensation!` calls: no gravity acts on the virtual side), then the
/// system. The thesis' zero-stiffness robot↔virtual link springs have no effect and are left out.
pub(crate) fn finish(name: &str, robot: Mechanism, mut virtual_hand: Mechanism) -> System {
    virtual_hand.add_gravity_compensation();
    System::new(name, robot, virtual_hand)
}

/// World positions of hand frames and coordinates at a posture (virtual hand alone).
pub(crate) struct PostureKinematics {
    model: vm_core::Model,
    data: Data,
}

impl PostureKinematics {
    pub fn new(hand: &ShadowHand, posture: &[f64; 24]) -> Result<Self> {
        let model = System::virtual_only("posture", hand.mechanism().clone()).compile()?;
        let mut data = Data::new(&model);
        for (i, name) in JOINT_NAMES.iter().enumerate() {
            let d = model.dof_id(name)?;
            data.q_mut()[d] = posture[i];
        }
        vm_core::update_all(&model, &mut data);
        Ok(PostureKinematics { model, data })
    }

    /// World origin of a frame.
    pub fn frame(&self, name: &str) -> Result<Vec3> {
        Ok(self.data.frame_pose(self.model.frame_id(name)?).1)
    }

    /// Value of a 3-D coordinate of the URDF import (e.g. `rh_ffdistal_mass_coord`).
    pub fn point(&self, coord: &str) -> Result<Vec3> {
        let id = self.model.coordinate_id(coord)?;
        let z = self.data.coordinate_value(&self.model, id);
        Ok(Vec3::new(z[0], z[1], z[2]))
    }
}

/// Sets posture entries by joint name.
pub(crate) fn posture(entries: &[(&str, f64)]) -> [f64; 24] {
    let mut q = [0.0; 24];
    for (name, value) in entries {
        let i = JOINT_NAMES.iter().position(|n| n == name).expect("known joint");
        q[i] = *value;
    }
    q
}

/// `generate_stiffnesses_geometric_scaling(k_b, p, f)` (spec §7): k(φ, π) = k_b·p^(π/2)·f^(φ/4)
/// for finger φ (0 little … 3 index, 4 thumb) and phalanx π (0 distal, 1 middle, 2 proximal).
pub fn geometric_stiffness(base: f64, phalanx_ratio: f64, finger_ratio: f64, finger: usize, phalanx: usize) -> f64 {
    base * phalanx_ratio.powf(phalanx as f64 / 2.0) * finger_ratio.powf(finger as f64 / 4.0)
}

/// The 14 attracted hand points of the object-centric wrap and sphere (spec §6.1), in the
/// thesis' order: (name, hand coordinate, finger φ, phalanx π).
pub(crate) const ATTRACTED_14: [(&str, &str, usize, usize); 14] = [
    ("lfdistal", "rh_lfdistal_mass_coord", 0, 0),
    ("lfmiddle", "rh_lfmiddle_mass_coord", 0, 1),
    ("lfprox", "rh_lfproximal_mass_coord", 0, 2),
    ("rfdistal", "rh_rfdistal_mass_coord", 1, 0),
    ("rfmiddle", "rh_rfmiddle_mass_coord", 1, 1),
    ("rfprox", "rh_rfproximal_mass_coord", 1, 2),
    ("mfdistal", "rh_mfdistal_mass_coord", 2, 0),
    ("mfmiddle", "rh_mfmiddle_mass_coord", 2, 1),
    ("mfprox", "rh_mfproximal_mass_coord", 2, 2),
    ("ffdistal", "rh_ffdistal_mass_coord", 3, 0),
    ("ffmiddle", "rh_ffmiddle_mass_coord", 3, 1),
    ("ffprox", "rh_ffproximal_mass_coord", 3, 2),
    ("thdistal", "rh_thdistal_mass_coord", 4, 0),
    ("thmiddle", "rh_thmiddle_mass_coord", 4, 1),
];

/// The 23 repulsed hand points of the object-centric wrap and sphere (spec §6.1):
/// (name, virtual-mechanism coordinate). `palm2` is a system-level coordinate.
pub(crate) const REPULSED_23: [(&str, &str); 23] = [
    ("fftip", "rh_fftip_mass_coord"),
    ("mftip", "rh_mftip_mass_coord"),
    ("rftip", "rh_rftip_mass_coord"),
    ("lftip", "rh_lftip_mass_coord"),
    ("thtip", "rh_thtip_mass_coord"),
    ("ffmiddle", "rh_ffmiddle_mass_coord"),
    ("mfmiddle", "rh_mfmiddle_mass_coord"),
    ("rfmiddle", "rh_rfmiddle_mass_coord"),
    ("lfmiddle", "rh_lfmiddle_mass_coord"),
    ("thmiddle", "rh_thmiddle_mass_coord"),
    ("ffprox", "rh_ffproximal_mass_coord"),
    ("mfprox", "rh_mfproximal_mass_coord"),
    ("rfprox", "rh_rfproximal_mass_coord"),
    ("lfprox", "rh_lfproximal_mass_coord"),
    ("thprox", "rh_thproximal_mass_coord"),
    ("palm", "rh_palm_mass_coord"),
    ("palm2", "second palm point"),
    ("ffdistal", "rh_ffdistal"),
    ("mfdistal", "rh_mfdistal"),
    ("rfdistal", "rh_rfdistal"),
    ("lfdistal", "rh_lfdistal"),
    ("thdistal", "rh_thdistal"),
    ("thmiddle2", "rh_thmiddle"),
];

/// Parameters of an object's barrier (spec §6: reverse-ReLU spring + position-gated damper).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Barrier {
    pub stiffness: f64,
    pub damping: f64,
    /// The damper acts from the object's centre (full) to `gate_factor`·size (off).
    pub gate_factor: f64,
    /// The size the gate is relative to (radius; the box's half thickness).
    pub size: f64,
}

/// Adds, at system level, a shape-distance barrier for each repulsed point and a passive
/// shape-distance coordinate for each attracted point. A repulsed point is pushed out with
/// F = k·min(d, 0); its damping fades linearly from the centre (d = −size) to
/// d = (gate_factor − 1)·size, exactly the thesis' RectifiedDamper(c, ρ, (0, f·r), flipped) on
/// the distance ρ to the centre or axis, written in the signed distance d = ρ − r.
pub(crate) fn add_object_barriers(
    system: &mut System,
    object: &ObjectSpec,
    pose: &Pose,
    barrier: Barrier,
    repulsed: &[(&str, String)],
    attracted: &[(&str, String)],
) -> ObjectModel {
    let (shape, _): (Shape, _) = object.shape();
    let shape_pose = object.shape_pose(pose);
    let mut barriers = Vec::new();
    for (name, coord) in repulsed {
        let d = format!("{name} {} distance", object.kind());
        system.add_coordinate(d.clone(), Coordinate::shape_distance(coord.clone(), shape.clone(), shape_pose));
        system.add_component(
            format!("{name} {} repulsive spring", object.kind()),
            Component::relu_spring(d.clone(), barrier.stiffness, true),
        );
        let damper = format!("{name} {} damper", object.kind());
        system.add_component(
            damper.clone(),
            Component::rectified_damper(
                d.clone(),
                barrier.damping,
                (-barrier.size, (barrier.gate_factor - 1.0) * barrier.size),
                true,
                false,
            ),
        );
        barriers.push(BarrierNames { distance: d, damper });
    }
    let mut clearances = Vec::new();
    for (name, coord) in attracted {
        let d = format!("{name} {} clearance", object.kind());
        system.add_coordinate(d.clone(), Coordinate::shape_distance(coord.clone(), shape.clone(), shape_pose));
        clearances.push((name.to_string(), d));
    }
    ObjectModel {
        spec: *object,
        pose: *pose,
        barriers,
        clearances,
        gate_factor: barrier.gate_factor,
        contacts: ContactPlan::None,
    }
}

/// The virtual-mechanism coordinate name of a hand point, as seen from system level; the one
/// system-level point (`second palm point`) stays bare.
pub(crate) fn vm_point(coord: &str) -> String {
    if coord == "second palm point" {
        coord.to_owned()
    } else {
        vm(coord)
    }
}

/// The contact springs of the object-centric controllers (spec §6.0 step 5): for each attracted
/// point, `ee <name> diff` = contact point − hand point, with a spring, a linear damper and an
/// exponential damper. `contacts` gives (name, hand coordinate as seen from system level,
/// stiffness).
pub(crate) fn add_contact_springs(
    system: &mut System,
    contacts: &[(&str, String, Gain)],
    damping: f64,
    max_exponential_damping: f64,
    decay: f64,
) {
    for (name, hand_point, stiffness) in contacts {
        let diff = format!("ee {name} diff");
        system.add_coordinate(
            diff.clone(),
            Coordinate::difference(vm(&format!("{name} ee position")), hand_point.clone()),
        );
        system.add_component(format!("{name} spring"), Component::linear_spring(diff.clone(), *stiffness));
        system.add_component(format!("{name} damper"), Component::linear_damper(diff.clone(), damping));
        system.add_component(
            format!("{name} exponential damper"),
            Component::exponential_damper(diff, max_exponential_damping, decay),
        );
    }
}

/// The 14 attracted points of the wrap and the sphere with their grid stiffness (spec §7).
pub(crate) fn grid_contacts(base: f64, phalanx_ratio: f64, finger_ratio: f64) -> Vec<(&'static str, String, Gain)> {
    ATTRACTED_14
        .iter()
        .map(|(name, coord, finger, phalanx)| {
            (
                *name,
                vm(coord),
                Gain::Scalar(geometric_stiffness(base, phalanx_ratio, finger_ratio, *finger, *phalanx)),
            )
        })
        .collect()
}

/// Hand points by name, as (name, coordinate seen from system level).
pub(crate) type NamedPoints = Vec<(&'static str, String)>;

/// The repulsed and attracted points of the wrap and the sphere, as seen from system level
/// (adds the system-level `second palm point`, 7 cm above the palm origin).
pub(crate) fn wrap_points(system: &mut System) -> (NamedPoints, NamedPoints) {
    system.add_coordinate(
        "second palm point",
        Coordinate::frame_point(vm("rh_palm"), Vec3::new(0.0, 0.0, 0.07)),
    );
    let repulsed = REPULSED_23.iter().map(|(n, c)| (*n, vm_point(c))).collect();
    let attracted = ATTRACTED_14.iter().map(|(n, c, _, _)| (*n, vm(c))).collect();
    (repulsed, attracted)
}

/// Finger spacing (spec §5.2): springs and dampers holding the relative abduction between
/// neighbours (MFJ4 − FFJ4, −(MFJ4 + RFJ4), RFJ4 − LFJ4) at the constant
/// `angular spring length`, initially `angle`.
pub(crate) fn add_finger_spacing(system: &mut System, angle: f64, stiffness: f64, damping: f64) {
    let j4 = |f: &str| vm(&format!("rh_{f}J4_coord"));
    system.add_coordinate("angular spring length", Coordinate::constant(angle));
    system.add_coordinate("ff mf j4 diff", Coordinate::difference(j4("MF"), j4("FF")));
    system.add_coordinate(
        "ff mf j4 angular error",
        Coordinate::difference("ff mf j4 diff", "angular spring length"),
    );
    system.add_coordinate("mf rf j4 sum", Coordinate::sum(j4("RF"), j4("MF")));
    system.add_coordinate("mf rf j4 angular error", Coordinate::sum("mf rf j4 sum", "angular spring length"));
    system.add_coordinate("rf lf j4 diff", Coordinate::difference(j4("RF"), j4("LF")));
    system.add_coordinate(
        "rf lf j4 angular error",
        Coordinate::difference("rf lf j4 diff", "angular spring length"),
    );
    for pair in ["ff mf", "mf rf", "rf lf"] {
        let e = format!("{pair} j4 angular error");
        system.add_component(format!("{pair} j4 angular spring"), Component::linear_spring(e.clone(), stiffness));
        system.add_component(format!("{pair} j4 angular damper"), Component::linear_damper(e, damping));
    }
}

/// Springs holding THJ1–THJ5 toward their pre-shape values (`stiffness` N·m/rad; none if 0).
pub(crate) fn add_thumb_posture(system: &mut System, pre_shape: &[f64; 24], stiffness: f64) {
    if stiffness <= 0.0 {
        return;
    }
    for (i, joint) in ["rh_THJ1", "rh_THJ2", "rh_THJ3", "rh_THJ4", "rh_THJ5"].into_iter().enumerate() {
        let target = format!("th j{} posture", i + 1);
        let q0 = pre_shape[JOINT_NAMES.iter().position(|n| *n == joint).expect("thumb joint")];
        system.add_coordinate(target.clone(), Coordinate::constant(q0));
        joint_target(system, &target, joint, &target, stiffness, None);
    }
}

/// Springs on J1 − J2 of FF/MF/RF/LF (`stiffness` N·m/rad; none if 0): the real hand drives
/// both with one J0 actuator.
pub(crate) fn add_distal_coupling(system: &mut System, stiffness: f64) {
    if stiffness <= 0.0 {
        return;
    }
    for f in ["FF", "MF", "RF", "LF"] {
        let diff = format!("{} j1 j2 diff", f.to_lowercase());
        system.add_coordinate(
            diff.clone(),
            Coordinate::difference(vm(&format!("rh_{f}J1_coord")), vm(&format!("rh_{f}J2_coord"))),
        );
        system.add_component(
            format!("{} j1 j2 coupling spring", f.to_lowercase()),
            Component::linear_spring(diff, stiffness),
        );
    }
}

/// Adds a joint-level spring toward 0 (`LinearSpring(k, VM.<J>_coord)`) at system level.
pub(crate) fn joint_spring(system: &mut System, id: &str, joint: &str, stiffness: f64) {
    system.add_component(id, Component::linear_spring(vm(&format!("{joint}_coord")), stiffness));
}

/// Adds `<prefix> target` constant, the error `coord − target`, a spring and optionally a damper.
pub(crate) fn joint_target(system: &mut System, prefix: &str, joint: &str, target_id: &str, stiffness: f64, damping: Option<f64>) {
    let error = format!("{prefix} angle error");
    system.add_coordinate(error.clone(), Coordinate::difference(vm(&format!("{joint}_coord")), target_id));
    system.add_component(
        format!("{prefix} angular spring"),
        Component::linear_spring(error.clone(), stiffness),
    );
    if let Some(c) = damping {
        system.add_component(format!("{prefix} angular damper"), Component::linear_damper(error, c));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stiffness_grid_matches_spec_table() {
        // §7, OC MW (0.05, p = 0.5, f = 1.5): LF d, LF m, LF p, ..., TH d, TH m.
        let expected = [
            0.05, 0.035355, 0.025, 0.055334, 0.039127, 0.027667, 0.061237, 0.043301, 0.030619, 0.06777, 0.047921, 0.033885, 0.075, 0.053033,
        ];
        for (i, (_, _, finger, phalanx)) in ATTRACTED_14.iter().enumerate() {
            let k = geometric_stiffness(0.05, 0.5, 1.5, *finger, *phalanx);
            assert!((k - expected[i]).abs() < 5e-7, "{i}: {k}");
        }
    }
}
