//! How the controller drives the hand (`[actuation]`): joint position targets (the thesis), or
//! actuator torques from a two-way robot–virtual coupling (issue 16, thesis §7.2).
//!
//! **Position** (default): the virtual hand's posture is the command; nothing couples the
//! virtual mechanism to the measured hand but what the controller itself builds (the feedback
//! controller's deadzone springs). As the thesis says of its position-controlled hand (§7.2),
//! the stiffnesses then "only influence the motion dynamics and have no impact on the forces
//! applied by the hand".
//!
//! **Effort**: the virtual mechanism was designed for a torque-controlled robot (VMRobotControl):
//! a spring–damper per actuator coordinate couples the measured hand to the virtual hand, and
//! acts on **both** (a system-level component: the virtual hand feels the reaction). The
//! coupling's robot-side generalised force is the actuator torque command
//! ([`crate::Controller::efforts`]). Built generically for all seven controllers by
//! [`crate::Controller::new`], after the controller's own build:
//!
//! 1. the controller's virtual mechanism and its system-level components are scaled by
//!    `mechanism_scale` s ([`vm_core::System::scale_impedance`]): every inertance, stiffness and
//!    damping × s, so its free motion is the thesis' while the forces it can exert on the real
//!    hand scale by s;
//! 2. coordinates `<joint>_actuation_coord` (each of the 24 hand joints) on the robot and on the
//!    virtual hand, and for each J0 actuator `rh_<F>J0_actuation_coord` = J1 + J2 (names apart
//!    from the feedback controller's `rh_<F>J0_coord`);
//! 3. for each enabled actuator `<a>`: the system-level coordinate `<a> actuation error` =
//!    robot − virtual actuator coordinate, a `LinearSpring` `<a> actuation spring` (its
//!    stiffness) and a `LinearDamper` `<a> actuation damper` (its damping) on it. A disabled
//!    actuator (`[hand] disabled_actuators`) gets no coupling: it exerts no torque, so the
//!    virtual hand feels no reaction either;
//! 4. with `gravity_compensation`: a `GravityCompensator` `<link> actuation gravity compensation`
//!    on each of the robot's URDF point masses (`.robot.<link>_mass_coord`, the link's centre of
//!    mass), with the system's gravity set to `gravity`. Its generalised force −m Jᵀg holds the
//!    real fingers up against their weight (the virtual hand is gravity-compensated in every
//!    controller already, so `gravity` changes nothing else).
//!
//! Nothing of this is added in position mode: the compiled model is the one without
//! `[actuation]`, bit for bit.
//!
//! **Stability** of the virtual side (explicit Euler, the thesis' integrator, at dt): a coupled
//! virtual coordinate of inertia s·I, with the coupling's k and c (c_tot = c + s·c_vm with the
//! joint's own damper; c_vm/2 on a J0 sum, the two joints' dampers moved half each), is stable
//! iff k·dt < c_tot < 2·s·I/dt + k·dt/2 (Jury's test on the Euler step of
//! s·I q̈ + c q̇ + k q = 0, one coordinate at a time; semi-implicit Euler:
//! 2·c_tot·dt + k·dt² < 4·s·I). The lightest coupled virtual coordinate is a J0 (the J1 + J2
//! sum, I = 1/(J M⁻¹ Jᵀ) ≈ 1.9e-6 kg·m² from the hand's mass matrix with the other joints free):
//! at dt = 0.8 ms and the defaults, k·dt = 4e-3 < c_tot = 0.05 + 50 < 2·s·I/dt ≈ 4.7e3
//! N·m·s/rad. With s = 1 (the thesis' impedance) the same coupling is unstable
//! (c_tot ≈ 0.05 > 2·I/dt ≈ 0.0047): the test
//! `effort::default_coupling_is_stable_and_unscaled_mechanism_is_not` checks the bound for
//! every actuator and runs all seven controllers (both Euler schemes) and the s = 1 case.
//!
//! The real hand's side (the sampled loop: torques held for a tick T = 8 ms on a joint of
//! inertia I) is not simulated here; the defaults' numbers below use the rules of thumb
//! c·T/I < 2 and c > k·T/2 (the explicit-Euler bounds of the sampled spring–damper) with the
//! MuJoCo testbed's 2e-4 kg·m² joint armature; the testbed is where they are to be confirmed.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::hand::ACTUATOR_JOINTS;
use crate::quantity::{ACCELERATION, SCALE};
use crate::rules::{Checked, Rules, NMS_RAD, NM_RAD};

/// How the controller drives the hand.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Actuation {
    /// Joint position targets from the virtual posture ([`crate::Controller::commands`]); the
    /// thesis' mode, the default.
    #[default]
    Position,
    /// Actuator torques from the robot–virtual coupling ([`crate::Controller::efforts`]).
    Effort,
}

impl Actuation {
    /// Profile spelling: `"position"` | `"effort"`.
    pub fn as_str(&self) -> &'static str {
        match self {
            Actuation::Position => "position",
            Actuation::Effort => "effort",
        }
    }
}

/// Default coupling stiffness of every actuator but the wrist (N·m/rad).
///
/// A controller gain, not a fact of the hand. Reference: Shadow's own position loop, in SI
/// (`vmgrasp.testbed.servo`: |p|/1023 × the URDF effort limit) is about 11 N·m/rad on a finger
/// J3 (15 on a J4, 30 on THJ5), at 1 kHz; the effort commands change once per tick (8 ms by
/// default). On the armature alone (2e-4 kg·m²) the sampled rule k·T²/I ≲ 0.5 would allow
/// 1.5 N·m/rad; the finger's links and its joint damping (testbed 0.05 N·m·s/rad) carry more:
/// in the MuJoCo testbed (REPORT.md, "Effort mode") 10 N·m/rad at 8 ms still holds, 5 holds with
/// a factor 2 to spare, and 1 N·m/rad (the first default) grips too softly to hold anything
/// through the shaking test (the metal can: 7 N against 176 N in position mode). At 5 N·m/rad a
/// 0.1 rad lag is 0.5 N·m; the stall torque (1.17 N·m) is reached at 0.23 rad. A faster tick
/// allows more (`configs/effort/`: 2 ms, 20 N·m/rad).
pub const DEFAULT_COUPLING_STIFFNESS: f64 = 5.0;
/// Default coupling damping of every actuator but the wrist (N·m·s/rad): c·T/I = 2 on the
/// 2e-4 kg·m² finger armature at T = 8 ms, 1.3 with the finger's links; c > k·T/2 = 0.02 (the
/// sampled spring's energy gain per tick is damped out). In the testbed 0.1 at 8 ms chatters and
/// drops most objects (c·T/I ≈ 2.7), 0.05 holds.
pub const DEFAULT_COUPLING_DAMPING: f64 = 0.05;
/// Default wrist coupling stiffnesses (N·m/rad): the wrist carries the hand (about 0.44 N·m of
/// weight on WRJ1 in the testbed, `vmgrasp.testbed.servo`), so at the fingers' 1 N·m/rad it
/// would sag by 0.44 rad without gravity compensation; 10 N·m/rad sags 44 mrad (turn
/// `gravity_compensation` on to remove it) and stays sampled-stable: the wrist joints'
/// inertia, the hand's ≈ 1.4e-3 (WRJ1) and 4.8e-3 (WRJ2) kg·m² with the fingers free plus the
/// armature, gives k·T²/I ≈ 0.4 and 0.13. Shadow's own wrist loop is 226 (WRJ1) and 92 (WRJ2)
/// N·m/rad, at 1 kHz.
pub const DEFAULT_WRIST_STIFFNESS: [(&str, f64); 2] = [("rh_WRJ1", 10.0), ("rh_WRJ2", 10.0)];
/// Default wrist coupling dampings (N·m·s/rad): c·T/I ≈ 1.0 (WRJ1) and 0.5 (WRJ2), below 2,
/// and c > k·T/2 = 0.04.
pub const DEFAULT_WRIST_DAMPING: [(&str, f64); 2] = [("rh_WRJ1", 0.2), ("rh_WRJ2", 0.3)];
/// Default `mechanism_scale` (dimensionless). The thesis' virtual mechanism moves with the
/// real finger masses and motion-sized springs (1e-4 N·m·s/rad joint damping, base stiffness
/// 0.05 N/m): coupled two ways it would be dragged along by the real hand and exert ~1e-4 N·m.
/// The scale sets how much of the grip the mechanism's own stiffnesses decide: the coupling's
/// reaction on the virtual hand is k/s in the thesis' units. At s = 1000 (the first default:
/// k/s = 1e-3 N·m/rad, the feedback stiffness the thesis tried in ch. 6) the contact springs
/// and the coupling act in series and the grip is a few newtons (REPORT.md, "Effort mode":
/// grip force against k_b and s); at 1e6 the virtual hand keeps to its own motion (k/s = 5e-6)
/// and the grip is the coupling's stiffness times the squeeze, which holds the testbed's
/// objects (nominal 4.61 at 8 ms). Its lightest coupled coordinate (a J0, s·I ≈ 1.9 kg·m²) is
/// far inside the explicit-Euler bound at 0.8 ms (module doc), where s = 1 is outside it.
pub const DEFAULT_MECHANISM_SCALE: f64 = 1.0e6;

/// `[actuation]`: the mode and, for effort mode, the coupling.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActuationParams {
    /// `"position"` (default, the thesis) | `"effort"`.
    pub mode: Actuation,
    /// Robot–virtual spring per actuator coordinate (N·m/rad), unless overridden.
    pub coupling_stiffness: f64,
    /// Robot–virtual damper per actuator coordinate (N·m·s/rad), unless overridden.
    pub coupling_damping: f64,
    /// Per-actuator stiffness (N·m/rad) by actuator name (`rh_WRJ1` or `WRJ1`). A profile's
    /// entries replace the defaults' ([`DEFAULT_WRIST_STIFFNESS`]) actuator by actuator.
    pub stiffness: BTreeMap<String, f64>,
    /// Per-actuator damping (N·m·s/rad), as `stiffness` ([`DEFAULT_WRIST_DAMPING`]).
    pub damping: BTreeMap<String, f64>,
    /// Multiplies every inertance, stiffness and damping of the virtual mechanism (and the
    /// controller's system-level components) in effort mode (dimensionless, > 0).
    pub mechanism_scale: f64,
    /// Adds the real hand's weight (URDF inertials) to the effort commands.
    pub gravity_compensation: bool,
    /// Gravity in the hand's world (URDF root) frame (m/s²), for `gravity_compensation`.
    pub gravity: [f64; 3],
}

impl Default for ActuationParams {
    fn default() -> Self {
        ActuationParams {
            mode: Actuation::Position,
            coupling_stiffness: DEFAULT_COUPLING_STIFFNESS,
            coupling_damping: DEFAULT_COUPLING_DAMPING,
            stiffness: DEFAULT_WRIST_STIFFNESS.iter().map(|(n, k)| (n.to_string(), *k)).collect(),
            damping: DEFAULT_WRIST_DAMPING.iter().map(|(n, c)| (n.to_string(), *c)).collect(),
            mechanism_scale: DEFAULT_MECHANISM_SCALE,
            gravity_compensation: false,
            gravity: [0.0, 0.0, -9.81],
        }
    }
}

/// Index of actuator `name` (`rh_FFJ0` or `FFJ0`) in [`ACTUATOR_JOINTS`].
pub(crate) fn actuator_index(name: &str) -> Option<usize> {
    ACTUATOR_JOINTS
        .iter()
        .position(|(n, _)| *n == name || n.strip_prefix("rh_") == Some(name))
}

impl ActuationParams {
    /// The effort-mode parameters with the defaults otherwise.
    pub fn effort() -> Self {
        ActuationParams {
            mode: Actuation::Effort,
            ..Default::default()
        }
    }

    /// Coupling (stiffness N·m/rad, damping N·m·s/rad) of each actuator, in
    /// [`ACTUATOR_JOINTS`] order: the overrides, else the common values. Unknown names are
    /// refused when the profile is read.
    pub fn per_actuator(&self) -> [(f64, f64); crate::hand::N_ACTUATORS] {
        let mut out = [(self.coupling_stiffness, self.coupling_damping); crate::hand::N_ACTUATORS];
        for (name, k) in &self.stiffness {
            if let Some(i) = actuator_index(name) {
                out[i].0 = *k;
            }
        }
        for (name, c) in &self.damping {
            if let Some(i) = actuator_index(name) {
                out[i].1 = *c;
            }
        }
        out
    }

    /// The overrides merged onto the defaults', actuator by actuator (a profile's `stiffness`
    /// table replaces the decoded default table as a whole; this puts the defaults' other
    /// entries back). An entry naming an actuator the defaults name too, with or without the
    /// `rh_` prefix, replaces it.
    pub(crate) fn merged_onto_defaults(mut self) -> Self {
        let defaults = ActuationParams::default();
        let merge = |user: BTreeMap<String, f64>, defaults: BTreeMap<String, f64>| {
            let mut out: BTreeMap<String, f64> = defaults
                .into_iter()
                .filter(|(n, _)| {
                    !user
                        .keys()
                        .any(|u| actuator_index(u).is_some() && actuator_index(u) == actuator_index(n))
                })
                .collect();
            out.extend(user);
            out
        };
        self.stiffness = merge(std::mem::take(&mut self.stiffness), defaults.stiffness);
        self.damping = merge(std::mem::take(&mut self.damping), defaults.damping);
        self
    }

    /// Range checks, each error naming `<prefix>.<key>`.
    pub(crate) fn validate(&self, r: &Rules) -> Checked {
        let ActuationParams {
            mode: _,
            coupling_stiffness,
            coupling_damping,
            stiffness,
            damping,
            mechanism_scale,
            gravity_compensation: _,
            gravity,
        } = self;
        r.ge0("coupling_stiffness", *coupling_stiffness, NM_RAD)?;
        r.ge0("coupling_damping", *coupling_damping, NMS_RAD)?;
        for (table, values, q) in [("stiffness", stiffness, NM_RAD), ("damping", damping, NMS_RAD)] {
            let sub = r.sub(table);
            for (name, v) in values {
                if actuator_index(name).is_none() {
                    return Err((
                        sub.key(name),
                        format!(
                            "unknown actuator (expected one of {})",
                            ACTUATOR_JOINTS.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
                        ),
                    ));
                }
                sub.ge0(name, *v, q)?;
            }
            let mut seen = [false; crate::hand::N_ACTUATORS];
            for name in values.keys() {
                let i = actuator_index(name).expect("checked");
                if std::mem::replace(&mut seen[i], true) {
                    return Err((sub.key(name), "given twice (with and without the rh_ prefix)".into()));
                }
            }
        }
        r.gt0("mechanism_scale", *mechanism_scale, SCALE)?;
        r.point("gravity", gravity, ACCELERATION)?;
        Ok(())
    }
}

/// Where an actuator's effort comes from in the robot's generalised forces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum EffortSource {
    /// No torque: position mode, or a disabled actuator.
    Off,
    /// One joint's generalised force (robot dof index).
    Joint(usize),
    /// A J0 tendon on (J1, J2) (robot dof indices): the mean of their generalised forces.
    Tendon(usize, usize),
}

/// Adds the effort-mode parts to a controller's system (module doc, steps 1–4): the impedance
/// scale, the actuator coordinates, the couplings of the enabled actuators and the gravity
/// compensators.
pub(crate) fn couple(system: &mut vm_core::System, hand: &crate::ShadowHand, p: &ActuationParams, disabled: &crate::DisabledActuators) {
    use vm_core::{robot, virtual_mechanism as vm, Component, Coordinate, Vec3};
    system.scale_impedance(p.mechanism_scale);
    let coord = |name: &str| format!("{name}_actuation_coord");
    for joint in hand.joints() {
        system
            .robot_mut()
            .add_coordinate(coord(joint.name), Coordinate::joint_subspace(joint.name));
        system
            .virtual_mechanism_mut()
            .add_coordinate(coord(joint.name), Coordinate::joint_subspace(joint.name));
    }
    let gains = p.per_actuator();
    for (k, actuator) in hand.actuators().iter().enumerate() {
        if let [j1, j2] = actuator.joints.as_slice() {
            let (c1, c2) = (coord(hand.joints()[*j1].name), coord(hand.joints()[*j2].name));
            system
                .robot_mut()
                .add_coordinate(coord(actuator.name), Coordinate::sum(c1.clone(), c2.clone()));
            system
                .virtual_mechanism_mut()
                .add_coordinate(coord(actuator.name), Coordinate::sum(c1, c2));
        }
        if disabled.is_disabled(k) {
            continue;
        }
        let error = format!("{} actuation error", actuator.name);
        system.add_coordinate(
            error.clone(),
            Coordinate::difference(robot(&coord(actuator.name)), vm(&coord(actuator.name))),
        );
        let (stiffness, damping) = gains[k];
        system.add_component(
            format!("{} actuation spring", actuator.name),
            Component::linear_spring(error.clone(), stiffness),
        );
        system.add_component(
            format!("{} actuation damper", actuator.name),
            Component::linear_damper(error, damping),
        );
    }
    if p.gravity_compensation {
        let masses: Vec<(String, String, f64)> = system
            .robot()
            .components()
            .filter_map(|(name, c)| match c {
                Component::PointMass { coord, mass } => Some((name.to_owned(), coord.clone(), *mass)),
                _ => None,
            })
            .collect();
        for (name, coord, mass) in masses {
            let link = name.strip_suffix("_mass").unwrap_or(&name);
            system.add_component(
                format!("{link} actuation gravity compensation"),
                Component::gravity_compensator(robot(&coord), mass),
            );
        }
        system.set_gravity(Vec3::from(p.gravity));
    }
}

/// The efforts' sources, in [`ACTUATOR_JOINTS`] order: robot dof indices of the joints each
/// enabled actuator drives (all [`EffortSource::Off`] in position mode).
pub(crate) fn sources(
    mode: Actuation,
    hand: &crate::ShadowHand,
    robot_dofs: &[usize; crate::N_JOINTS],
    disabled: &crate::DisabledActuators,
) -> [EffortSource; crate::N_ACTUATORS] {
    std::array::from_fn(|k| {
        if mode == Actuation::Position || disabled.is_disabled(k) {
            return EffortSource::Off;
        }
        match hand.actuators()[k].joints.as_slice() {
            [j] => EffortSource::Joint(robot_dofs[*j]),
            [j1, j2] => EffortSource::Tendon(robot_dofs[*j1], robot_dofs[*j2]),
            _ => unreachable!("actuators drive one or two joints"),
        }
    })
}
