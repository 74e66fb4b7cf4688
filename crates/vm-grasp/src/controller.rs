//! A running grasp controller: compiled virtual-mechanism system + schedule + output mapping.

use vm_core::{
    control_step_with, BoundsHandle, ConstantHandle, Data, Energy, JointOriginHandle, Model, Settings, ShapeHandle, ShapeSize, Vec3,
};

use crate::actuation::{self, Actuation, ActuationParams, EffortSource};
use crate::controllers::{Built, ContactPlan, HandParams, ObjectModel, Schedule};
use crate::error::{GraspError, Result};
use crate::grip::{self, Grip};
use crate::hand::{Commands, DisabledActuators, ShadowHand, JOINT_NAMES, N_JOINTS};
use crate::object::ObjectSpec;

pub use crate::controllers::ControllerParams;
pub use crate::kind::{ControllerKind, Grasp, Strategy};

/// What a controller is built from.
#[derive(Clone, Debug)]
pub struct ControllerConfig {
    /// The controller and its parameters.
    pub params: ControllerParams,
    /// Virtual-hand parameters.
    pub hand: HandParams,
    /// The object (object-centric controllers; required there).
    pub object: Option<ObjectSpec>,
    /// Object pose in the hand's world frame, overriding the placement policy.
    pub object_pose: Option<vm_core::Pose>,
    /// Actuators held at a fixed command.
    pub disabled: Vec<(String, f64)>,
    /// Integration settings (the thesis: explicit Euler, 10 × 0.8 ms per 8 ms tick).
    pub settings: Settings,
    /// Position targets (the default) or effort commands, and the effort mode's coupling
    /// (`[actuation]`, [`crate::actuation`]).
    pub actuation: ActuationParams,
}

struct ObjectRuntime {
    model: ObjectModel,
    barrier_ids: Vec<usize>,
    clearance_ids: Vec<usize>,
    /// Every shape-distance coordinate's shape (barriers, then clearances).
    shapes: Vec<ShapeHandle>,
    /// The barrier dampers' gates.
    dampers: Vec<BoundsHandle>,
    contacts: ContactHandles,
    /// The squeeze depth the geometry has now (m; [`crate::grip`]).
    squeeze: f64,
}

impl ObjectRuntime {
    /// The run-time handles of the object model `m` names, in `model`.
    fn resolve(model: &Model, m: ObjectModel) -> Result<Self> {
        let coordinates =
            |names: &mut dyn Iterator<Item = &String>| -> Result<Vec<usize>> { names.map(|c| Ok(model.coordinate_id(c)?)).collect() };
        let shapes = m
            .barriers
            .iter()
            .map(|b| &b.distance)
            .chain(m.clearances.iter().map(|(_, c)| c))
            .map(|c| Ok(model.shape_handle(c)?))
            .collect::<Result<_>>()?;
        let dampers = m
            .barriers
            .iter()
            .map(|b| Ok(model.bounds_handle(&b.damper)?))
            .collect::<Result<_>>()?;
        Ok(ObjectRuntime {
            barrier_ids: coordinates(&mut m.barriers.iter().map(|b| &b.distance))?,
            clearance_ids: coordinates(&mut m.clearances.iter().map(|(_, c)| c))?,
            shapes,
            dampers,
            contacts: ContactHandles::resolve(model, &m.contacts)?,
            model: m,
            squeeze: 0.0,
        })
    }
}

/// Run-time handles that move the contact sub-mechanisms with the object.
enum ContactHandles {
    /// No contact sub-mechanisms to move.
    None,
    Wrap(Vec<(JointOriginHandle, JointOriginHandle, Vec3)>),
    Sphere(Vec<(JointOriginHandle, JointOriginHandle)>),
    Box {
        contacts: Vec<BoxContact>,
        margin: f64,
        ext_corner: ConstantHandle,
        int_corner: ConstantHandle,
        box_position: ConstantHandle,
    },
}

struct BoxContact {
    base: JointOriginHandle,
    face: JointOriginHandle,
    side: f64,
    /// Deadzone bounds of the two sliders: (lower, upper) constants along y, then z.
    sliders: [(ConstantHandle, ConstantHandle); 2],
}

impl ContactHandles {
    fn resolve(model: &Model, plan: &ContactPlan) -> Result<Self> {
        Ok(match plan {
            ContactPlan::None => ContactHandles::None,
            ContactPlan::Wrap(list) => ContactHandles::Wrap(
                list.iter()
                    .map(|(root, tip, point)| Ok((model.joint_origin_handle(root)?, model.joint_origin_handle(tip)?, *point)))
                    .collect::<Result<_>>()?,
            ),
            ContactPlan::Sphere(list) => ContactHandles::Sphere(
                list.iter()
                    .map(|(root, tip)| Ok((model.joint_origin_handle(root)?, model.joint_origin_handle(tip)?)))
                    .collect::<Result<_>>()?,
            ),
            ContactPlan::Box {
                contacts,
                margin,
                ext_corner,
                int_corner,
                box_position,
            } => {
                let bounds = |(lower, upper): &(String, String)| -> Result<(ConstantHandle, ConstantHandle)> {
                    Ok((model.constant_handle(lower)?, model.constant_handle(upper)?))
                };
                ContactHandles::Box {
                    contacts: contacts
                        .iter()
                        .map(|c| {
                            Ok(BoxContact {
                                base: model.joint_origin_handle(&c.base)?,
                                face: model.joint_origin_handle(&c.face)?,
                                side: c.side,
                                sliders: [bounds(&c.sliders[0])?, bounds(&c.sliders[1])?],
                            })
                        })
                        .collect::<Result<_>>()?,
                    margin: *margin,
                    ext_corner: model.constant_handle(ext_corner)?,
                    int_corner: model.constant_handle(int_corner)?,
                    box_position: model.constant_handle(box_position)?,
                }
            }
        })
    }
}

/// A compiled grasp controller. `step(t, measured)` advances the virtual mechanism by one tick;
/// the virtual hand's joint positions, mapped by name to the 20 actuators, are the commands.
pub struct Controller {
    kind: ControllerKind,
    params: ControllerParams,
    hand: ShadowHand,
    model: Model,
    data: Data,
    virtual_dofs: [usize; N_JOINTS],
    robot_dofs: [usize; N_JOINTS],
    schedule: Schedule,
    pre_shape: [f64; N_JOINTS],
    disabled: DisabledActuators,
    actuation: Actuation,
    /// Effort mode: (stiffness N·m/rad, damping N·m·s/rad) of each actuator's coupling (0 for
    /// a disabled actuator); position mode: all 0.
    coupling: [(f64, f64); crate::hand::N_ACTUATORS],
    /// Effort mode: `mechanism_scale`; position mode: 1.
    mechanism_scale: f64,
    /// Where each actuator's effort comes from ([`Controller::efforts`]).
    effort_sources: [EffortSource; crate::hand::N_ACTUATORS],
    q_robot: Vec<f64>,
    qd_robot: Vec<f64>,
    object: Option<ObjectRuntime>,
    grip: Grip,
}

impl Controller {
    /// Builds and compiles a controller on `hand`. The virtual hand starts at the controller's
    /// pre-shape with zero velocity; the extra virtual joints start at 0.
    ///
    /// In effort mode (`config.actuation.mode`), after the controller's own build and before
    /// compiling: its virtual mechanism scaled by `mechanism_scale`, the robot–virtual coupling
    /// per enabled actuator and, with `gravity_compensation`, the robot's gravity
    /// compensators ([`crate::actuation`]). In position mode nothing is added.
    pub fn new(hand: &ShadowHand, config: &ControllerConfig) -> Result<Self> {
        let kind = config.params.kind();
        let object = match (kind.strategy, config.object) {
            (Strategy::ObjectCentric, None) => {
                return Err(GraspError::Object {
                    message: format!("the {kind} controller needs an object"),
                })
            }
            (_, Some(o)) => {
                o.validate()?;
                Some(o)
            }
            (_, None) => None,
        };
        let mut built: Built = config
            .params
            .definition()
            .build(hand, &config.hand, object.as_ref(), config.object_pose)?;
        let disabled = DisabledActuators::from_list(hand, &config.disabled)?;
        let mode = config.actuation.mode;
        if mode == Actuation::Effort {
            actuation::couple(&mut built.system, hand, &config.actuation, &disabled);
        }
        let model = built.system.compile_with(config.settings)?;
        let mut data = Data::new(&model);
        let mut virtual_dofs = [0; N_JOINTS];
        let mut robot_dofs = [0; N_JOINTS];
        for (i, name) in JOINT_NAMES.iter().enumerate() {
            virtual_dofs[i] = model.dof_id(&vm_core::virtual_mechanism(name))?;
            robot_dofs[i] = model.dof_id(&vm_core::robot(name))?;
            data.q_mut()[virtual_dofs[i]] = built.pre_shape[i];
        }
        for (joint, value) in &built.contact_start {
            data.q_mut()[model.dof_id(&vm_core::virtual_mechanism(joint))?] = *value;
        }
        vm_core::update_all(&model, &mut data);
        let schedule = built.schedule.resolve(&model)?;
        let effort_sources = actuation::sources(mode, hand, &robot_dofs, &disabled);
        let object = built.object.map(|m| ObjectRuntime::resolve(&model, m)).transpose()?;
        let nr = model.n_robot_dof();
        let (coupling, mechanism_scale) = match mode {
            Actuation::Position => ([(0.0, 0.0); crate::hand::N_ACTUATORS], 1.0),
            Actuation::Effort => {
                let mut gains = config.actuation.per_actuator();
                for (k, g) in gains.iter_mut().enumerate() {
                    if disabled.is_disabled(k) {
                        *g = (0.0, 0.0);
                    }
                }
                (gains, config.actuation.mechanism_scale)
            }
        };
        let mut controller = Controller {
            kind,
            params: config.params.clone(),
            hand: hand.clone(),
            model,
            data,
            virtual_dofs,
            robot_dofs,
            schedule,
            pre_shape: built.pre_shape,
            disabled,
            actuation: mode,
            coupling,
            mechanism_scale,
            effort_sources,
            q_robot: vec![0.0; nr],
            qd_robot: vec![0.0; nr],
            object,
            grip: config.params.grip().copied().unwrap_or_default(),
        };
        let pre_shape = controller.pre_shape;
        controller.set_measured(&pre_shape, &[0.0; N_JOINTS]);
        Ok(controller)
    }

    fn set_measured(&mut self, q: &[f64; N_JOINTS], qd: &[f64; N_JOINTS]) {
        for i in 0..N_JOINTS {
            self.q_robot[self.robot_dofs[i]] = q[i];
            self.qd_robot[self.robot_dofs[i]] = qd[i];
        }
    }

    /// One control tick at time `t` (s since the controller started) with the measured joint
    /// positions and velocities, by joint in [`JOINT_NAMES`] order. Allocation-free.
    pub fn step(&mut self, t: f64, q_measured: &[f64; N_JOINTS], qd_measured: &[f64; N_JOINTS]) -> Result<()> {
        if self.grip.is_on() {
            if let Some(o) = &self.object {
                let depth = self.grip.depth_on(&o.model.spec, t);
                self.squeeze_to(depth)?;
            }
        }
        self.set_measured(q_measured, qd_measured);
        let schedule = &self.schedule;
        control_step_with(&self.model, &mut self.data, t, &self.q_robot, &self.qd_robot, |data, t_sub| {
            schedule.apply(data, t_sub)
        })?;
        Ok(())
    }

    /// Whether [`Controller::step`] depends on the measured joint state. Only the controllers
    /// with position feedback read it; the others integrate the same virtual mechanism whatever
    /// the hand measures, so a daemon may compute their next step before the next joint state
    /// arrives.
    ///
    /// Effort mode always reads it: the coupling acts on the measured hand.
    pub fn reads_measured_state(&self) -> bool {
        self.actuation == Actuation::Effort || self.model.reads_robot_state()
    }

    /// Position targets ([`Controller::commands`]) or effort commands ([`Controller::efforts`]).
    pub fn actuation(&self) -> Actuation {
        self.actuation
    }

    /// The actuator torque commands (N·m, [`crate::hand::ACTUATOR_JOINTS`] order, as
    /// [`Controller::commands`]) from the last [`Controller::step`]: the robot-side
    /// generalised forces of everything coupled to the measured hand (the effort coupling, the
    /// gravity compensators, a feedback controller's deadzone springs), evaluated, as
    /// [`Controller::energy`], at the start of the tick's last sub-step (the measured state
    /// and the virtual state then). Allocation-free.
    ///
    /// * an actuator on one joint: that joint's generalised force;
    /// * a J0 tendon (J1 + J2): the mean of J1's and J2's generalised forces, the tendon torque
    ///   that is −∂E/∂q_J0 along an even split (J1 and J2 each moved by half); for what acts on
    ///   the J0 sum (the coupling) J1's and J2's forces are equal and the mean is that common
    ///   torque; where they differ (the gravity on the two phalanges) a tendon with the same
    ///   torque on both joints cannot apply both, and the mean is its least-squares fit;
    /// * a disabled actuator (`[hand] disabled_actuators`): 0 N·m (it has no coupling);
    /// * position mode: 0 N·m for every actuator (nothing is coupled for torques).
    ///
    /// Positive = the joint's positive direction (the URDF axis), the sign of the commands.
    pub fn efforts(&self, out: &mut Commands) {
        let tau = self.data.generalized_forces();
        for (o, source) in out.iter_mut().zip(&self.effort_sources) {
            *o = match *source {
                EffortSource::Off => 0.0,
                EffortSource::Joint(d) => tau[d],
                EffortSource::Tendon(a, b) => 0.5 * (tau[a] + tau[b]),
            };
        }
    }

    /// Effort mode: each actuator's coupling (stiffness N·m/rad, damping N·m·s/rad),
    /// [`crate::hand::ACTUATOR_JOINTS`] order, 0 for a disabled actuator; position mode: all 0.
    pub fn coupling(&self) -> [(f64, f64); crate::hand::N_ACTUATORS] {
        self.coupling
    }

    /// The factor on the virtual mechanism's impedance (`[actuation] mechanism_scale` in effort
    /// mode, 1 in position mode): [`Controller::energy`] is that many times the thesis'
    /// mechanism's.
    pub fn mechanism_scale(&self) -> f64 {
        self.mechanism_scale
    }

    /// Effort mode between the grasp's steps: the measured state goes into the model and the
    /// forces are evaluated with the virtual mechanism where it is, not moved, so that
    /// [`Controller::efforts`] is the coupling's pull of the hand towards the virtual hand now
    /// (a daemon's start-up and release, which put the virtual hand on a path with
    /// [`Controller::reset_to`], and its `hold`, which freezes it). The virtual velocities are
    /// kept (at rest after `reset_to`). Non-finite states are refused. Allocation-free.
    pub fn track(&mut self, q_measured: &[f64; N_JOINTS], qd_measured: &[f64; N_JOINTS]) -> Result<()> {
        self.set_measured(q_measured, qd_measured);
        vm_core::set_robot_state(&self.model, &mut self.data, &self.q_robot, &self.qd_robot)?;
        vm_core::update_all(&self.model, &mut self.data);
        vm_core::generalized_forces(&self.model, &mut self.data);
        Ok(())
    }

    /// Sets the gravity (m/s², hand world frame, finite) the effort mode's gravity
    /// compensation uses from the next [`Controller::step`] on, e.g. when the hand's base
    /// turns. The virtual hand is gravity-compensated in every controller, so nothing else
    /// feels it (a no-op in effect without `gravity_compensation`). Allocation-free.
    pub fn set_gravity(&mut self, gravity: Vec3) -> Result<()> {
        self.model.set_gravity(gravity)?;
        Ok(())
    }

    /// Puts the virtual hand at `posture` (rad, [`JOINT_NAMES`] order), at rest, and re-evaluates
    /// the kinematics; the controller's other virtual joints (rails, contact points) keep their
    /// state. A daemon uses it to start the virtual hand at the measured posture and move it to
    /// the pre-shape before the first [`Controller::step`]. Allocation-free.
    pub fn reset_to(&mut self, posture: &[f64; N_JOINTS]) {
        for (i, &d) in self.virtual_dofs.iter().enumerate() {
            self.data.q_mut()[d] = posture[i];
            self.data.qd_mut()[d] = 0.0;
        }
        vm_core::update_all(&self.model, &mut self.data);
    }

    /// Which controller this is.
    pub fn kind(&self) -> ControllerKind {
        self.kind
    }

    /// The hand it runs on.
    pub fn hand(&self) -> &ShadowHand {
        &self.hand
    }

    /// The compiled system.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The workspace (state of the virtual mechanism).
    pub fn data(&self) -> &Data {
        &self.data
    }

    /// The initial virtual-hand posture (rad, [`JOINT_NAMES`] order).
    pub fn pre_shape(&self) -> &[f64; N_JOINTS] {
        &self.pre_shape
    }

    /// Virtual-hand joint positions (rad, [`JOINT_NAMES`] order).
    pub fn virtual_posture(&self) -> [f64; N_JOINTS] {
        std::array::from_fn(|i| self.data.q()[self.virtual_dofs[i]])
    }

    /// Virtual-hand joint speeds (rad/s, [`JOINT_NAMES`] order).
    pub fn virtual_speeds(&self) -> [f64; N_JOINTS] {
        std::array::from_fn(|i| self.data.qd()[self.virtual_dofs[i]])
    }

    /// The 20 actuator commands from the current virtual posture (clamped, J0 = J1 + J2,
    /// disabled actuators held).
    pub fn commands(&self, out: &mut Commands) {
        self.hand.commands(&self.virtual_posture(), &self.disabled, out);
    }

    /// The actuators held at a fixed command (`[hand] disabled_actuators`).
    pub fn disabled(&self) -> &DisabledActuators {
        &self.disabled
    }

    /// Energy of the virtual mechanism and couplings at the start of the last sub-step.
    pub fn energy(&self) -> Energy {
        self.data.energy()
    }

    /// The object the controller models, with its pose.
    pub fn object(&self) -> Option<(ObjectSpec, vm_core::Pose)> {
        self.object.as_ref().map(|o| (o.model.spec, o.model.pose))
    }

    /// Replaces the object the controller models, while it runs: its size and its pose in the
    /// hand's world frame (e.g. from a camera). The shape must be the primitive this controller
    /// grasps. The barriers, the damper gates and the sliding contact points follow at once;
    /// the contact points keep their joint positions (they slide on from where they are).
    /// Allocation-free. A contact sphere's small regularising inertia keeps its compile-time
    /// value.
    pub fn set_object(&mut self, spec: ObjectSpec, pose: vm_core::Pose) -> Result<()> {
        let Some(o) = self.object.as_mut() else {
            return Err(GraspError::Object {
                message: format!("the {} controller has no object model", self.kind),
            });
        };
        if spec.kind() != o.model.spec.kind() {
            return Err(GraspError::Object {
                message: format!(
                    "the {} controller models a {}, not a {}",
                    self.kind,
                    o.model.spec.kind(),
                    spec.kind()
                ),
            });
        }
        spec.validate()?;
        if let (ContactHandles::Box { margin, .. }, ObjectSpec::Box { half_extents: [_, w, h] }) = (&o.contacts, spec) {
            if w <= *margin || h <= *margin {
                return Err(GraspError::Object {
                    message: format!("box half width {w} m and half height {h} m must exceed the slider margin {margin} m"),
                });
            }
        }
        // the squeeze on the new object: the same depth unless the new object is too small for it
        let squeeze = o.squeeze.min(grip::max_depth(&spec));
        apply_geometry(o, &mut self.data, &grip::shrunk(&spec, squeeze), &pose)?;
        o.squeeze = squeeze;
        o.model.spec = spec;
        o.model.pose = pose;
        Ok(())
    }

    /// Shrinks the modelled object by `depth` (m) across the grasp, keeping the told object
    /// ([`Controller::object`]) and its pose. Allocation-free; nothing when unchanged.
    fn squeeze_to(&mut self, depth: f64) -> Result<()> {
        let Some(o) = self.object.as_mut() else { return Ok(()) };
        if depth == o.squeeze {
            return Ok(());
        }
        let (spec, pose) = (o.model.spec, o.model.pose);
        apply_geometry(o, &mut self.data, &grip::shrunk(&spec, depth), &pose)?;
        o.squeeze = depth;
        Ok(())
    }

    /// The squeeze depth the object model has now (m; 0 with the grip off or before it starts).
    pub fn squeeze_depth(&self) -> f64 {
        self.object.as_ref().map_or(0.0, |o| o.squeeze)
    }

    /// Where this controller's placement policy puts `spec` (allocates: call it off the control
    /// thread, then [`Controller::set_object`]).
    pub fn object_placement(&self, spec: &ObjectSpec) -> Result<vm_core::Pose> {
        self.params.definition().placement(&self.hand, spec).unwrap_or_else(|| {
            Err(GraspError::Object {
                message: format!("the {} controller has no placement for a {}", self.kind, spec.kind()),
            })
        })
    }

    /// The smallest signed distance of any repulsed point to the object (m; negative =
    /// inside), at the start of the last sub-step.
    pub fn min_barrier_distance(&self) -> Option<f64> {
        let o = self.object.as_ref()?;
        Some(
            o.barrier_ids
                .iter()
                .map(|&id| self.data.coordinate_value(&self.model, id)[0])
                .fold(f64::INFINITY, f64::min),
        )
    }

    /// Distance of every attracted hand point to the object surface (m) at the current state.
    pub fn clearances(&mut self) -> Vec<(String, f64)> {
        let Some(o) = self.object.as_ref() else { return Vec::new() };
        vm_core::update_all(&self.model, &mut self.data);
        o.model
            .clearances
            .iter()
            .zip(&o.clearance_ids)
            .map(|((name, _), &id)| (name.clone(), self.data.coordinate_value(&self.model, id)[0]))
            .collect()
    }

    /// World position of a virtual-hand frame (m) at the current state.
    pub fn frame_position(&mut self, frame: &str) -> Result<vm_core::Vec3> {
        vm_core::update_all(&self.model, &mut self.data);
        Ok(self.data.frame_pose(self.model.frame_id(frame)?).1)
    }

    /// Value of any coordinate at the current state (e.g. a target point), by name.
    pub fn coordinate(&mut self, name: &str) -> Result<Vec<f64>> {
        vm_core::update_all(&self.model, &mut self.data);
        let id = self.model.coordinate_id(name)?;
        Ok(self.data.coordinate_value(&self.model, id).to_vec())
    }
}

/// Puts the object model's geometry (barriers' shapes, damper gates, contact sub-mechanisms)
/// at `spec` and `pose`. Allocation-free.
fn apply_geometry(o: &ObjectRuntime, data: &mut Data, spec: &ObjectSpec, pose: &vm_core::Pose) -> Result<()> {
    let pose = *pose;
    let size = spec.across();
    let shape_size = match *spec {
        ObjectSpec::Cylinder { radius, half_length } => ShapeSize::Cylinder {
            radius,
            half_height: half_length,
        },
        ObjectSpec::Sphere { radius } => ShapeSize::Ball { radius },
        ObjectSpec::Box { half_extents } => ShapeSize::Cuboid {
            half_extents: Vec3::from(half_extents),
        },
    };
    let shape_pose = spec.shape_pose(&pose);
    for &h in &o.shapes {
        data.set_shape_size(h, shape_size)?;
        data.set_shape_pose(h, shape_pose)?;
    }
    for &h in &o.dampers {
        data.set_bounds(h, -size, (o.model.gate_factor - 1.0) * size)?;
    }
    match &o.contacts {
        ContactHandles::None => {}
        ContactHandles::Wrap(list) => {
            let axis = pose.rotation * Vec3::x();
            for (root, tip, hand_point) in list {
                let axial = axis.dot(&(hand_point - pose.translation));
                data.set_joint_origin(
                    *root,
                    vm_core::Pose {
                        rotation: pose.rotation,
                        translation: pose.translation + axial * axis,
                    },
                )?;
                data.set_joint_origin(*tip, vm_core::Pose::from_translation(Vec3::new(0.0, 0.0, size)))?;
            }
        }
        ContactHandles::Sphere(list) => {
            for (root, tip) in list {
                data.set_joint_origin(*root, pose)?;
                data.set_joint_origin(*tip, vm_core::Pose::from_translation(Vec3::new(0.0, 0.0, size)))?;
            }
        }
        ContactHandles::Box {
            contacts,
            margin,
            ext_corner,
            int_corner,
            box_position,
        } => {
            let ObjectSpec::Box { half_extents: [t, w, h] } = *spec else {
                unreachable!("a box controller models a box")
            };
            for c in contacts {
                data.set_joint_origin(c.base, pose)?;
                data.set_joint_origin(c.face, vm_core::Pose::from_translation(Vec3::new(c.side * t, 0.0, 0.0)))?;
                for ((lower, upper), half) in c.sliders.iter().zip([w, h]) {
                    data.set_constant_scalar(*lower, -half + margin)?;
                    data.set_constant_scalar(*upper, half - margin)?;
                }
            }
            data.set_constant(*ext_corner, pose.transform_point(&Vec3::new(-t, w, -h)).as_slice())?;
            data.set_constant(*int_corner, pose.transform_point(&Vec3::new(-t, -w, -h)).as_slice())?;
            data.set_constant(*box_position, pose.translation.as_slice())?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each controller module's `kind` is the kind its defaults are made for, and the seven are
    /// distinct.
    #[test]
    fn every_kind_round_trips_through_its_definition() {
        let mut kinds = Vec::new();
        for strategy in [Strategy::HandCentric, Strategy::ObjectCentric, Strategy::Feedback] {
            for grasp in [Grasp::MediumWrap, Grasp::PowerSphere, Grasp::LateralPinch] {
                let kind = ControllerKind { strategy, grasp };
                if let Ok(params) = ControllerParams::defaults(kind) {
                    assert_eq!(params.kind(), kind);
                    kinds.push(kind);
                }
            }
        }
        assert_eq!(kinds.len(), 7, "{kinds:?}");
    }

    #[test]
    fn reset_to_sets_the_virtual_hand_at_rest() {
        let hand = ShadowHand::project_default().unwrap();
        let profile = crate::Profile::load(crate::project_path("configs/hand-centric_power-sphere.toml")).unwrap();
        let mut controller = profile.controller(&hand).unwrap();
        let pre_shape = *controller.pre_shape();
        for k in 0..5 {
            controller.step(k as f64 * 0.008, &pre_shape, &[0.0; N_JOINTS]).unwrap();
        }
        let mut posture = [0.0; N_JOINTS];
        posture[hand.joint_index("FFJ3").unwrap()] = 0.7;
        controller.reset_to(&posture);
        assert_eq!(controller.virtual_posture(), posture);
        assert_eq!(controller.virtual_speeds(), [0.0; N_JOINTS]);
        let mut commands = [0.0; crate::N_ACTUATORS];
        controller.commands(&mut commands);
        assert_eq!(commands[hand.actuator_index("FFJ3").unwrap()], 0.7);
        // Back at the pre-shape, the controller runs on as from new.
        controller.reset_to(&pre_shape);
        controller.step(0.0, &pre_shape, &[0.0; N_JOINTS]).unwrap();
        assert!(controller.virtual_posture().iter().all(|q| q.is_finite()));
    }
}
