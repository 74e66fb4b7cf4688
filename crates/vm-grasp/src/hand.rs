//! The Shadow Dexterous Hand (right): joints, actuators, ROS names, and the J0 coupling.
//!
//! Every mapping is by **name** (spec bug B1: the thesis fed wire-ordered joint states into a
//! URDF-ordered model). The joint table is the URDF's; the 20 actuators follow the Shadow
//! driver: the distal joints J1 and J2 of FF/MF/RF/LF share one motor J0 with J0 = J1 + J2.

use std::path::Path;

use vm_core::{JointLimits, Mechanism, PackageDirs, Pose, Vec3};

use crate::error::{GraspError, Result};

/// The 24 hand joints in URDF (model q) order.
pub const JOINT_NAMES: [&str; 24] = [
    "rh_WRJ2", "rh_WRJ1", "rh_FFJ4", "rh_FFJ3", "rh_FFJ2", "rh_FFJ1", "rh_MFJ4", "rh_MFJ3", "rh_MFJ2", "rh_MFJ1", "rh_RFJ4", "rh_RFJ3",
    "rh_RFJ2", "rh_RFJ1", "rh_LFJ5", "rh_LFJ4", "rh_LFJ3", "rh_LFJ2", "rh_LFJ1", "rh_THJ5", "rh_THJ4", "rh_THJ3", "rh_THJ2", "rh_THJ1",
];

/// Number of hand joints.
pub const N_JOINTS: usize = 24;
/// Number of actuators.
pub const N_ACTUATORS: usize = 20;

/// The 20 actuators in the Shadow driver's controller order, with the joints each drives.
pub const ACTUATOR_JOINTS: [(&str, &[&str]); N_ACTUATORS] = [
    ("rh_WRJ1", &["rh_WRJ1"]),
    ("rh_WRJ2", &["rh_WRJ2"]),
    ("rh_FFJ0", &["rh_FFJ1", "rh_FFJ2"]),
    ("rh_FFJ3", &["rh_FFJ3"]),
    ("rh_FFJ4", &["rh_FFJ4"]),
    ("rh_MFJ0", &["rh_MFJ1", "rh_MFJ2"]),
    ("rh_MFJ3", &["rh_MFJ3"]),
    ("rh_MFJ4", &["rh_MFJ4"]),
    ("rh_RFJ0", &["rh_RFJ1", "rh_RFJ2"]),
    ("rh_RFJ3", &["rh_RFJ3"]),
    ("rh_RFJ4", &["rh_RFJ4"]),
    ("rh_LFJ0", &["rh_LFJ1", "rh_LFJ2"]),
    ("rh_LFJ3", &["rh_LFJ3"]),
    ("rh_LFJ4", &["rh_LFJ4"]),
    ("rh_LFJ5", &["rh_LFJ5"]),
    ("rh_THJ1", &["rh_THJ1"]),
    ("rh_THJ2", &["rh_THJ2"]),
    ("rh_THJ3", &["rh_THJ3"]),
    ("rh_THJ4", &["rh_THJ4"]),
    ("rh_THJ5", &["rh_THJ5"]),
];

/// One hand joint.
#[derive(Clone, Debug, PartialEq)]
pub struct HandJoint {
    /// ROS name, e.g. `rh_FFJ3`.
    pub name: &'static str,
    /// Limits from the URDF (rad).
    pub limits: JointLimits,
}

/// One actuator: a single joint, or the coupled pair (J1, J2) behind a J0 motor.
#[derive(Clone, Debug, PartialEq)]
pub struct Actuator {
    /// ROS name, e.g. `rh_FFJ0`.
    pub name: &'static str,
    /// Indices into [`JOINT_NAMES`] of the joints it drives (1 or 2).
    pub joints: Vec<usize>,
    /// Command range (rad): the joint's limits, or the sum of both for J0.
    pub lower: f64,
    /// Upper end of the command range (rad).
    pub upper: f64,
    /// The Shadow driver's position-controller command topic (`std_msgs/Float64`, rad).
    pub topic: String,
    /// The Shadow driver's effort-controller command topic (`std_msgs/Float64`, driver units:
    /// [`Actuator::driver_units`]).
    pub effort_topic: String,
    /// Joint torque of a full-scale driver demand (N·m, [`DRIVER_FULL_SCALE`] units): the
    /// description's effort limit of its joint (J0: J1's; the URDF gives J1 and J2 the same).
    /// The same driver-units ↔ N·m map as the MuJoCo testbed's (`vmgrasp.testbed.servo`).
    pub full_scale_effort: f64,
    /// The largest effort command (N·m): Shadow's effort controller clamps its demand to
    /// `max_force` ([`SHADOW_EFFORT_MAX_FORCE`]), which is `max_force / 1023 ·
    /// full_scale_effort` at the joint. 0 when the description has no effort limit.
    pub effort_limit: f64,
}

impl Actuator {
    /// The driver's demand (units of ±[`DRIVER_FULL_SCALE`]) for a torque `effort_nm` (N·m);
    /// 0 for an actuator whose description has no effort limit.
    pub fn driver_units(&self, effort_nm: f64) -> f64 {
        if self.full_scale_effort > 0.0 {
            effort_nm * DRIVER_FULL_SCALE / self.full_scale_effort
        } else {
            0.0
        }
    }

    /// The torque (N·m) of a driver demand `units` (the inverse of [`Actuator::driver_units`]).
    pub fn effort_of_driver_units(&self, units: f64) -> f64 {
        units * self.full_scale_effort / DRIVER_FULL_SCALE
    }
}

/// Full scale of the Shadow driver's motor demand (the PWM duty, ±1023 units).
pub const DRIVER_FULL_SCALE: f64 = 1023.0;

/// `max_force` (driver units) of each actuator's effort controller (`SrhEffortJointController`),
/// [`ACTUATOR_JOINTS`] order: `shadow-robot/sr-config`,
/// `sr_ethercat_hand_config/controls/host/rh/sr_edc_effort_controllers_PWM.yaml` at commit
/// 009746168a197c13cb5ab3cf121e7ec70ca53c0c (the MuJoCo testbed's `SHADOW_EFFORT_MAX_FORCE`).
pub const SHADOW_EFFORT_MAX_FORCE: [f64; N_ACTUATORS] = [
    800.0, 800.0, // WRJ1, WRJ2
    600.0, 600.0, 400.0, // FFJ0, FFJ3, FFJ4
    600.0, 600.0, 400.0, // MF
    600.0, 600.0, 400.0, // RF
    600.0, 600.0, 400.0, 500.0, // LFJ0, LFJ3, LFJ4, LFJ5
    500.0, 500.0, 400.0, 600.0, 600.0, // THJ1 … THJ5
];

/// The hand: its kinematic description and its joint and actuator tables.
#[derive(Clone, Debug)]
pub struct ShadowHand {
    mechanism: Mechanism,
    joints: Vec<HandJoint>,
    actuators: Vec<Actuator>,
    /// The description's collision boxes: (link, box centre pose in the link frame, half
    /// extents in m). Empty for a hand built from a bare mechanism.
    collision_boxes: Vec<CollisionBox>,
}

/// One `<collision><box>` of the hand's description.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionBox {
    /// The link (frame) it belongs to.
    pub link: String,
    /// Pose of the box centre in the link frame.
    pub origin: Pose,
    /// Half side lengths (m).
    pub half_extents: Vec3,
}

/// Actuator commands (rad), in [`ACTUATOR_JOINTS`] order.
pub type Commands = [f64; N_ACTUATORS];

impl ShadowHand {
    /// Loads the hand from a URDF; every joint of [`JOINT_NAMES`] must be present (by name) as a
    /// revolute joint with limits.
    pub fn from_urdf(path: &Path) -> Result<Self> {
        let robot = vm_core::read_urdf_file(path, &PackageDirs::default())?;
        let mut hand = Self::from_mechanism(robot.mechanism, &path.display().to_string())?;
        hand.collision_boxes = robot
            .geometry
            .iter()
            .flat_map(|link| {
                link.collisions.iter().filter_map(|c| match c.geometry {
                    vm_core::urdf::Geometry::Box { size } => Some(CollisionBox {
                        link: link.link.clone(),
                        origin: c.origin,
                        half_extents: size / 2.0,
                    }),
                    _ => None,
                })
            })
            .collect();
        Ok(hand)
    }

    /// The project's hand, `urdf/shadow_hand_right.urdf`, found from the crate's location.
    pub fn project_default() -> Result<Self> {
        Self::from_urdf(&crate::project_path(crate::SHADOW_HAND_URDF))
    }

    /// Builds the tables from a mechanism (`source` names it in errors).
    pub fn from_mechanism(mechanism: Mechanism, source: &str) -> Result<Self> {
        let mut joints = Vec::with_capacity(N_JOINTS);
        for name in JOINT_NAMES {
            let joint = mechanism.joint(name).ok_or_else(|| GraspError::Hand {
                message: format!("{source}: no joint '{name}'"),
            })?;
            let limits = joint.limits.ok_or_else(|| GraspError::Hand {
                message: format!("{source}: joint '{name}' has no limits"),
            })?;
            joints.push(HandJoint { name, limits });
        }
        let actuators = ACTUATOR_JOINTS
            .iter()
            .map(|(name, driven)| {
                let indices: Vec<usize> = driven
                    .iter()
                    .map(|j| JOINT_NAMES.iter().position(|n| n == j).expect("table"))
                    .collect();
                let lower = indices.iter().map(|&i| joints[i].limits.lower).sum();
                let upper = indices.iter().map(|&i| joints[i].limits.upper).sum();
                let full_scale_effort = joints[indices[0]].limits.effort.max(0.0);
                let k = ACTUATOR_JOINTS.iter().position(|(n, _)| n == name).expect("table");
                Actuator {
                    name,
                    joints: indices,
                    lower,
                    upper,
                    topic: format!("/sh_{}_position_controller/command", name.to_lowercase()),
                    effort_topic: format!("/sh_{}_effort_controller/command", name.to_lowercase()),
                    full_scale_effort,
                    effort_limit: SHADOW_EFFORT_MAX_FORCE[k] / DRIVER_FULL_SCALE * full_scale_effort,
                }
            })
            .collect();
        Ok(ShadowHand {
            mechanism,
            joints,
            actuators,
            collision_boxes: Vec::new(),
        })
    }

    /// The kinematic description (URDF mechanism).
    pub fn mechanism(&self) -> &Mechanism {
        &self.mechanism
    }

    /// The collision boxes of `link` in the hand's description (none for a hand built from a
    /// bare mechanism).
    pub fn collision_boxes<'a>(&'a self, link: &'a str) -> impl Iterator<Item = &'a CollisionBox> + 'a {
        self.collision_boxes.iter().filter(move |b| b.link == link)
    }

    /// The joint table, in [`JOINT_NAMES`] order.
    pub fn joints(&self) -> &[HandJoint] {
        &self.joints
    }

    /// The actuator table, in [`ACTUATOR_JOINTS`] order.
    pub fn actuators(&self) -> &[Actuator] {
        &self.actuators
    }

    /// Index of a joint by ROS name (`rh_FFJ3`; the `rh_` prefix may be omitted).
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        JOINT_NAMES.iter().position(|n| *n == name || n.strip_prefix("rh_") == Some(name))
    }

    /// Index of an actuator by ROS name (`rh_FFJ0`; the prefix may be omitted).
    pub fn actuator_index(&self, name: &str) -> Option<usize> {
        ACTUATOR_JOINTS
            .iter()
            .position(|(n, _)| *n == name || n.strip_prefix("rh_") == Some(name))
    }

    /// Actuator commands from joint positions: each joint clamped to its limits, J0 = J1 + J2,
    /// disabled actuators held at their value. Allocation-free.
    pub fn commands(&self, joint_positions: &[f64; N_JOINTS], disabled: &DisabledActuators, out: &mut Commands) {
        for (k, actuator) in self.actuators.iter().enumerate() {
            out[k] = match disabled.hold[k] {
                Some(value) => value,
                None => actuator
                    .joints
                    .iter()
                    .map(|&j| joint_positions[j].clamp(self.joints[j].limits.lower, self.joints[j].limits.upper))
                    .sum(),
            };
        }
    }

    /// Splits actuator commands back into joint targets, as a position-controlled hand does in
    /// free motion (thesis §3.1): J2 moves first up to its limit, then J1 takes the rest.
    pub fn joint_targets(&self, commands: &Commands, out: &mut [f64; N_JOINTS]) {
        for (k, actuator) in self.actuators.iter().enumerate() {
            match actuator.joints.as_slice() {
                [j] => out[*j] = commands[k].clamp(self.joints[*j].limits.lower, self.joints[*j].limits.upper),
                [j1, j2] => {
                    let total = commands[k].clamp(actuator.lower, actuator.upper);
                    let l2 = self.joints[*j2].limits;
                    let q2 = total.clamp(l2.lower, l2.upper);
                    out[*j2] = q2;
                    out[*j1] = (total - q2).clamp(self.joints[*j1].limits.lower, self.joints[*j1].limits.upper);
                }
                _ => unreachable!("actuators drive one or two joints"),
            }
        }
    }
}

/// Actuators that are not driven by the controller but held at a fixed command (the thesis'
/// broken RFJ0 was held at 0).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DisabledActuators {
    hold: [Option<f64>; N_ACTUATORS],
}

impl DisabledActuators {
    /// The actuators `disabled` = (actuator name, held command in rad) names; an unknown name
    /// or a value outside the actuator's range is an error naming it.
    pub fn from_list(hand: &ShadowHand, disabled: &[(String, f64)]) -> Result<Self> {
        let mut held = DisabledActuators::default();
        for (name, value) in disabled {
            held.hold(hand, name, *value)?;
        }
        Ok(held)
    }

    /// Holds actuator `name` at `value` (rad); errors on an unknown name.
    pub fn hold(&mut self, hand: &ShadowHand, name: &str, value: f64) -> Result<()> {
        let k = hand.actuator_index(name).ok_or_else(|| GraspError::Hand {
            message: format!("unknown actuator '{name}' (expected one of {:?})", ACTUATOR_JOINTS.map(|a| a.0)),
        })?;
        let a = &hand.actuators()[k];
        if !(a.lower..=a.upper).contains(&value) {
            return Err(GraspError::Hand {
                message: format!(
                    "disabled actuator '{name}': held command {value} rad is outside its range [{}, {}] rad",
                    a.lower, a.upper
                ),
            });
        }
        self.hold[k] = Some(value);
        Ok(())
    }

    /// Whether actuator `k` is held.
    pub fn is_disabled(&self, k: usize) -> bool {
        self.hold[k].is_some()
    }

    /// The held command of actuator `k` (rad); `None` when the controller drives it.
    pub fn held(&self, k: usize) -> Option<f64> {
        self.hold[k]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn effort_limits_are_shadows_max_force_in_newton_metres() {
        let hand = ShadowHand::project_default().unwrap();
        for a in hand.actuators() {
            // A J0 tendon: one full-scale torque for both joints (the URDF gives them the same).
            let efforts: Vec<f64> = a.joints.iter().map(|&j| hand.joints()[j].limits.effort).collect();
            assert!(efforts.iter().all(|e| *e == efforts[0]), "{}: {efforts:?}", a.name);
            assert_eq!(a.full_scale_effort, efforts[0], "{}", a.name);
            assert!(a.effort_limit > 0.0 && a.effort_limit < a.full_scale_effort, "{}", a.name);
            // Driver units and back.
            let u = a.driver_units(a.effort_limit);
            let k = hand.actuator_index(a.name).unwrap();
            assert!((u - SHADOW_EFFORT_MAX_FORCE[k]).abs() < 1e-9, "{}: {u}", a.name);
            assert!((a.effort_of_driver_units(u) - a.effort_limit).abs() < 1e-12);
        }
        // FFJ3: 600 of 1023 units of its 2 N·m.
        let ff3 = &hand.actuators()[hand.actuator_index("FFJ3").unwrap()];
        assert!((ff3.effort_limit - 600.0 / 1023.0 * 2.0).abs() < 1e-12);
    }

    #[test]
    fn tables_match_the_spec() {
        let hand = ShadowHand::project_default().unwrap();
        assert_eq!(hand.joints().len(), 24);
        assert_eq!(hand.actuators().len(), 20);
        let ff0 = &hand.actuators()[hand.actuator_index("rh_FFJ0").unwrap()];
        assert_eq!(ff0.topic, "/sh_rh_ffj0_position_controller/command");
        assert_eq!(ff0.effort_topic, "/sh_rh_ffj0_effort_controller/command");
        assert_eq!(
            ff0.joints,
            vec![hand.joint_index("FFJ1").unwrap(), hand.joint_index("FFJ2").unwrap()]
        );
        assert!((ff0.upper - std::f64::consts::PI).abs() < 1e-12);
        let wr2 = &hand.joints()[0];
        assert_eq!(wr2.name, "rh_WRJ2");
        assert!(
            (wr2.limits.upper - 0.17453292519943295).abs() < 1e-15,
            "URDF limit, not the bridge's 0.71 (B6)"
        );
    }

    #[test]
    fn commands_sum_j0_clamp_and_hold() {
        let hand = ShadowHand::project_default().unwrap();
        let mut q = [0.0; 24];
        q[hand.joint_index("FFJ1").unwrap()] = 0.4;
        q[hand.joint_index("FFJ2").unwrap()] = 2.0; // beyond π/2: clamped
        q[hand.joint_index("THJ5").unwrap()] = 1.575; // the power sphere's overshoot (B3)
        q[hand.joint_index("RFJ1").unwrap()] = 1.0;
        let mut disabled = DisabledActuators::default();
        disabled.hold(&hand, "RFJ0", 0.25).unwrap();
        let mut out = [0.0; 20];
        hand.commands(&q, &disabled, &mut out);
        assert!((out[hand.actuator_index("FFJ0").unwrap()] - (0.4 + std::f64::consts::FRAC_PI_2)).abs() < 1e-12);
        assert!((out[hand.actuator_index("THJ5").unwrap()] - std::f64::consts::FRAC_PI_3).abs() < 1e-12);
        assert_eq!(out[hand.actuator_index("RFJ0").unwrap()], 0.25);
        assert!(disabled.hold(&hand, "RFJ9", 0.0).is_err());
    }

    #[test]
    fn coupled_split_moves_j2_first() {
        let hand = ShadowHand::project_default().unwrap();
        let mut commands = [0.0; 20];
        commands[hand.actuator_index("MFJ0").unwrap()] = 2.0;
        let mut q = [0.0; 24];
        hand.joint_targets(&commands, &mut q);
        assert!((q[hand.joint_index("MFJ2").unwrap()] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((q[hand.joint_index("MFJ1").unwrap()] - (2.0 - std::f64::consts::FRAC_PI_2)).abs() < 1e-12);
    }

    #[test]
    fn missing_joint_is_named() {
        let hand = ShadowHand::project_default().unwrap();
        let mut m = vm_core::Mechanism::new("broken", "world");
        for (name, j) in hand.mechanism().joints() {
            if name != "rh_MFJ3" {
                m.add_joint(name, j.clone());
            }
        }
        let err = ShadowHand::from_mechanism(m, "broken.urdf").unwrap_err().to_string();
        assert!(err.contains("rh_MFJ3") && err.contains("broken.urdf"), "{err}");
    }
}
