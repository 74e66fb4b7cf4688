//! The built-in simulated Shadow hand: a position-controlled hand without dynamics, or a
//! torque-driven one.
//!
//! **Position-driven** (the default, [`SimHand::step`]): each of the 20 actuators tracks its
//! command with a first-order lag (time constant [`SimHandParams::time_constant_s`]) and a
//! velocity limit ([`SimHandParams::max_speed_rad_s`]).
//!
//! **Torque-driven** ([`SimHand::driven_by`] effort, [`SimHand::step_effort`]): each actuator
//! is a rigid coordinate of inertia I with viscous damping b, I·v̇ = τ − b·v, the torque held
//! over the step (as a hand's effort controller holds each command until the next), integrated
//! in sub-steps of at most 1 ms with the damping implicit (stable for any b); the joint ranges
//! are hard stops. I and b: [`SimHandParams::effort_inertia_kg_m2`] and
//! [`SimHandParams::effort_damping_nms_rad`] (the MuJoCo testbed's armature and joint damping),
//! the wrist's apart (it carries the hand). No gravity, no friction.
//!
//! Either way the actuator values are split into joint positions as the thesis §3.1 describes
//! ([`ShadowHand::joint_targets`]: a coupled J0 moves J2 first up to its limit, then J1), each
//! joint clamped to its URDF limits.
//!
//! Optionally an object is a rigid obstacle ([`SimHand::with_obstacle`]): the signed distances
//! of the hand's points (every finger link's origin and centre of mass, the tips, the palm) to
//! the object's parry shape are evaluated with a vm-core [`vm_core::Coordinate::shape_distance`]
//! model of the hand; an actuator's move that would push a point of its finger (deeper) inside
//! the object is rejected, so the finger stops at the surface (torque-driven: at rest there).
//!
//! [`SimPort`] puts a `SimHand` behind the [`HandPort`] interface: joint states at a fixed rate
//! (125 Hz by default, the Shadow driver's), stepping the hand with the latest commands.

use std::time::Duration;

use serde::{Deserialize, Serialize};
use vm_core::{Coordinate, Data, Model, Pose, System};
use vm_grasp::{Actuation, Commands, ObjectSpec, ShadowHand, JOINT_NAMES, N_ACTUATORS, N_JOINTS};

use crate::io::{HandPort, InputFault, MeasuredState, Output};

/// Parameters of the simulated hand.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimHandParams {
    /// First-order tracking time constant of each actuator (s); 0 = no lag.
    pub time_constant_s: f64,
    /// Velocity limit of each actuator (rad/s).
    pub max_speed_rad_s: f64,
    /// Torque-driven: inertia of each finger and thumb actuator (kg·m²). Default 2e-4, the
    /// MuJoCo testbed's joint armature (its finger links add little: a J0's ≈ 2e-6).
    pub effort_inertia_kg_m2: f64,
    /// Torque-driven: inertia of each wrist actuator (kg·m²). Default 5e-3: the hand about
    /// WRJ2 in the testbed's mass matrix (4.8e-3) with the armature; WRJ1 (1.6e-3) gets it
    /// too, which only slows it.
    pub wrist_effort_inertia_kg_m2: f64,
    /// Torque-driven: viscous damping of each finger and thumb actuator (N·m·s/rad), the
    /// testbed's joint damping.
    pub effort_damping_nms_rad: f64,
    /// Torque-driven: viscous damping of each wrist actuator (N·m·s/rad), the testbed's.
    pub wrist_effort_damping_nms_rad: f64,
}

impl Default for SimHandParams {
    fn default() -> Self {
        SimHandParams {
            time_constant_s: 0.05,
            max_speed_rad_s: 2.0,
            effort_inertia_kg_m2: 2e-4,
            wrist_effort_inertia_kg_m2: 5e-3,
            effort_damping_nms_rad: 0.05,
            wrist_effort_damping_nms_rad: 0.5,
        }
    }
}

/// The longest sub-step of the torque-driven hand (s).
const MAX_EFFORT_SUBSTEP_S: f64 = 1e-3;

/// A [`SimHandParams`] value out of its range; the message names the field.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("{field} must be finite and {rule}, got {value}")]
pub struct InvalidParam {
    /// The field, e.g. `time_constant_s`.
    pub field: &'static str,
    /// What it must be, e.g. `≥ 0 s`.
    pub rule: &'static str,
    /// The value given.
    pub value: f64,
}

impl SimHandParams {
    /// Checks the values (names the field).
    pub fn validate(&self) -> Result<(), InvalidParam> {
        if !(self.time_constant_s.is_finite() && self.time_constant_s >= 0.0) {
            return Err(InvalidParam {
                field: "time_constant_s",
                rule: "≥ 0 s",
                value: self.time_constant_s,
            });
        }
        if !(self.max_speed_rad_s.is_finite() && self.max_speed_rad_s > 0.0) {
            return Err(InvalidParam {
                field: "max_speed_rad_s",
                rule: "> 0 rad/s",
                value: self.max_speed_rad_s,
            });
        }
        for (field, value, rule) in [
            ("effort_inertia_kg_m2", self.effort_inertia_kg_m2, "> 0 kg·m²"),
            ("wrist_effort_inertia_kg_m2", self.wrist_effort_inertia_kg_m2, "> 0 kg·m²"),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(InvalidParam { field, rule, value });
            }
        }
        for (field, value) in [
            ("effort_damping_nms_rad", self.effort_damping_nms_rad),
            ("wrist_effort_damping_nms_rad", self.wrist_effort_damping_nms_rad),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(InvalidParam {
                    field,
                    rule: "≥ 0 N·m·s/rad",
                    value,
                });
            }
        }
        Ok(())
    }
}

/// Finger groups: 0 FF, 1 MF, 2 RF, 3 LF, 4 TH, 5 wrist/palm.
const N_GROUPS: usize = 6;
const WRIST: usize = 5;

fn group_of(name: &str) -> usize {
    let n = name.trim_start_matches("rh_").to_ascii_lowercase();
    ["ff", "mf", "rf", "lf", "th"]
        .iter()
        .position(|p| n.starts_with(p))
        .unwrap_or(WRIST)
}

/// The obstacle model: the bare hand plus one shape-distance coordinate per hand point.
struct Obstacle {
    model: Model,
    data: Data,
    dofs: [usize; N_JOINTS],
    /// (coordinate id, finger group) of every point.
    points: Vec<(usize, usize)>,
    /// Signed distance of every point at the current posture.
    distance: Vec<f64>,
    /// Smallest signed distance seen at any accepted posture (m).
    min_distance: f64,
    /// Whether the obstacle stops the fingers (see [`SimHand::set_obstacle_enabled`]).
    enabled: bool,
}

impl Obstacle {
    fn new(hand: &ShadowHand, object: ObjectSpec, pose: Pose) -> vm_core::Result<Self> {
        let (shape, _) = object.shape();
        let shape_pose = object.shape_pose(&pose);
        let mut mechanism = hand.mechanism().clone();
        let existing: Vec<String> = mechanism.coordinates().map(|(n, _)| n.to_owned()).collect();
        let frames: Vec<String> = mechanism
            .frames()
            .filter(|f| {
                let g = group_of(f);
                g != WRIST || f.ends_with("palm")
            })
            .filter(|f| f.starts_with("rh_") && !f.ends_with("knuckle") && !f.ends_with("thbase") && !f.ends_with("metacarpal"))
            .map(str::to_owned)
            .collect();
        let mut names = Vec::new();
        for frame in &frames {
            let origin = format!("{frame} obstacle origin");
            mechanism.add_coordinate(origin.clone(), Coordinate::frame_origin(frame.clone()));
            names.push((origin, group_of(frame)));
            let mass = format!("{frame}_mass_coord");
            if existing.contains(&mass) {
                names.push((mass, group_of(frame)));
            }
        }
        let mut distances = Vec::new();
        for (point, group) in &names {
            let d = format!("{point} obstacle distance");
            mechanism.add_coordinate(d.clone(), Coordinate::shape_distance(point.clone(), shape.clone(), shape_pose));
            distances.push((d, *group));
        }
        let model = System::virtual_only("sim hand obstacle", mechanism).compile()?;
        let data = Data::new(&model);
        let mut dofs = [0; N_JOINTS];
        for (i, name) in JOINT_NAMES.iter().enumerate() {
            dofs[i] = model.dof_id(name)?;
        }
        let points = distances
            .iter()
            .map(|(d, g)| Ok((model.coordinate_id(d)?, *g)))
            .collect::<vm_core::Result<Vec<_>>>()?;
        let n = points.len();
        Ok(Obstacle {
            model,
            data,
            dofs,
            points,
            distance: vec![0.0; n],
            min_distance: f64::INFINITY,
            enabled: true,
        })
    }

    /// Evaluates every point's distance at `q` into `out`.
    fn evaluate(&mut self, q: &[f64; N_JOINTS], out: &mut [f64]) {
        for (&d, &v) in self.dofs.iter().zip(q) {
            self.data.q_mut()[d] = v;
        }
        vm_core::update_all(&self.model, &mut self.data);
        for (o, (id, _)) in out.iter_mut().zip(&self.points) {
            *o = self.data.coordinate_value(&self.model, *id)[0];
        }
    }

    /// Finger groups in which some point went (deeper) inside, comparing `new` to `self.distance`.
    fn violations(&self, new: &[f64]) -> [bool; N_GROUPS] {
        let mut bad = [false; N_GROUPS];
        for ((d_new, d_old), (_, g)) in new.iter().zip(&self.distance).zip(&self.points) {
            if *d_new < 0.0 && *d_new < *d_old - 1e-12 {
                bad[*g] = true;
            }
        }
        bad
    }
}

/// A simulated Shadow hand, position- or torque-driven.
pub struct SimHand {
    hand: ShadowHand,
    params: SimHandParams,
    /// What its commands are ([`SimHand::drive`]).
    actuation: Actuation,
    /// Actuator values (rad), [`vm_grasp::hand::ACTUATOR_JOINTS`] order.
    actuators: Commands,
    /// Torque-driven: actuator velocities (rad/s).
    actuator_velocity: Commands,
    /// Torque-driven: the torques of the last step (N·m; non-finite ones taken as 0).
    applied: Commands,
    position: [f64; N_JOINTS],
    velocity: [f64; N_JOINTS],
    /// Finger group of each actuator.
    actuator_group: [usize; N_ACTUATORS],
    obstacle: Option<Obstacle>,
    /// Scratch for candidate distances (obstacle only).
    scratch: Vec<f64>,
    rejected: u64,
}

impl SimHand {
    /// A hand at `initial_joints` (rad, [`JOINT_NAMES`] order; clamped to the limits), at rest.
    /// The actuators start at the matching values (J0 = J1 + J2); a coupled pair that is not
    /// split J2-first takes the J2-first split the first time its actuator moves.
    pub fn new(hand: &ShadowHand, initial_joints: [f64; N_JOINTS], params: SimHandParams) -> Self {
        let mut position = initial_joints;
        for (q, joint) in position.iter_mut().zip(hand.joints()) {
            *q = q.clamp(joint.limits.lower, joint.limits.upper);
        }
        let mut actuators = [0.0; N_ACTUATORS];
        hand.commands(&position, &vm_grasp::DisabledActuators::default(), &mut actuators);
        let mut actuator_group = [0; N_ACTUATORS];
        for (g, a) in actuator_group.iter_mut().zip(hand.actuators()) {
            *g = group_of(a.name);
        }
        SimHand {
            hand: hand.clone(),
            params,
            actuation: Actuation::Position,
            actuators,
            actuator_velocity: [0.0; N_ACTUATORS],
            applied: [0.0; N_ACTUATORS],
            position,
            velocity: [0.0; N_JOINTS],
            actuator_group,
            obstacle: None,
            scratch: Vec::new(),
            rejected: 0,
        }
    }

    /// Adds `object` at `pose` (world) as a rigid obstacle that stops the fingers.
    pub fn with_obstacle(mut self, object: ObjectSpec, pose: Pose) -> vm_core::Result<Self> {
        let mut obstacle = Obstacle::new(&self.hand, object, pose)?;
        let mut d = vec![0.0; obstacle.points.len()];
        obstacle.evaluate(&self.position, &mut d);
        obstacle.min_distance = d.iter().copied().fold(f64::INFINITY, f64::min);
        obstacle.distance = d;
        self.scratch = vec![0.0; obstacle.points.len()];
        self.obstacle = Some(obstacle);
        Ok(self)
    }

    /// The hand driven by position targets (the default) or by torques.
    pub fn driven_by(mut self, actuation: Actuation) -> Self {
        self.actuation = actuation;
        self
    }

    /// What the hand's commands are.
    pub fn actuation(&self) -> Actuation {
        self.actuation
    }

    /// Advances `dt` seconds with `commands`: [`SimHand::step`] (rad) or
    /// [`SimHand::step_effort`] (N·m), as [`SimHand::driven_by`] says.
    pub fn drive(&mut self, commands: &Commands, dt: f64) {
        match self.actuation {
            Actuation::Position => self.step(commands, dt),
            Actuation::Effort => self.step_effort(commands, dt),
        }
    }

    /// Advances `dt` seconds tracking `commands` (rad, actuator order; non-finite commands are
    /// ignored: that actuator holds). Allocation-free, with or without an obstacle.
    pub fn step(&mut self, commands: &Commands, dt: f64) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        let alpha = if self.params.time_constant_s > 0.0 {
            1.0 - (-dt / self.params.time_constant_s).exp()
        } else {
            1.0
        };
        let max_step = self.params.max_speed_rad_s * dt;
        let mut candidate = self.actuators;
        for (k, a) in self.hand.actuators().iter().enumerate() {
            let c = commands[k];
            if !c.is_finite() {
                continue;
            }
            let target = c.clamp(a.lower, a.upper);
            candidate[k] += ((target - candidate[k]) * alpha).clamp(-max_step, max_step);
        }
        let old_position = self.position;
        self.move_to(candidate);
        self.set_velocity_since(&old_position, dt);
    }

    /// Joint velocities: the finite difference from `old_position` over `dt`.
    fn set_velocity_since(&mut self, old_position: &[f64; N_JOINTS], dt: f64) {
        for ((v, q), q0) in self.velocity.iter_mut().zip(&self.position).zip(old_position) {
            *v = (q - q0) / dt;
        }
    }

    /// Advances `dt` seconds under the actuator torques `torques` (N·m, actuator order, held
    /// over the step; a non-finite torque counts as 0): I·v̇ = τ − b·v per actuator in
    /// sub-steps of at most 1 ms (damping implicit), the joint ranges and the obstacle stop an
    /// actuator (its velocity then 0). Allocation-free, with or without an obstacle.
    pub fn step_effort(&mut self, torques: &Commands, dt: f64) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        let substeps = (dt / MAX_EFFORT_SUBSTEP_S).ceil().max(1.0);
        let h = dt / substeps;
        let old_position = self.position;
        for (applied, &t) in self.applied.iter_mut().zip(torques) {
            *applied = if t.is_finite() { t } else { 0.0 };
        }
        for _ in 0..substeps as usize {
            let mut candidate = self.actuators;
            for (k, a) in self.hand.actuators().iter().enumerate() {
                let (inertia, damping) = if self.actuator_group[k] == WRIST {
                    (self.params.wrist_effort_inertia_kg_m2, self.params.wrist_effort_damping_nms_rad)
                } else {
                    (self.params.effort_inertia_kg_m2, self.params.effort_damping_nms_rad)
                };
                let v = (self.actuator_velocity[k] + h * self.applied[k] / inertia) / (1.0 + h * damping / inertia);
                let next = candidate[k] + h * v;
                let stopped = next.clamp(a.lower, a.upper);
                self.actuator_velocity[k] = if stopped == next { v } else { 0.0 };
                candidate[k] = stopped;
            }
            self.move_to(candidate);
            for (v, (accepted, wanted)) in self.actuator_velocity.iter_mut().zip(self.actuators.iter().zip(&candidate)) {
                if accepted != wanted {
                    // The obstacle stopped it.
                    *v = 0.0;
                }
            }
        }
        self.set_velocity_since(&old_position, dt);
    }

    /// Moves the actuators to `candidate` as far as the obstacle lets them (a finger that would
    /// push a point inside stays; the wrist first), and the joints with them.
    fn move_to(&mut self, mut candidate: Commands) {
        let old_actuators = self.actuators;
        let mut q = [0.0; N_JOINTS];
        self.hand.joint_targets(&candidate, &mut q);
        if let Some(obstacle) = self.obstacle.as_mut().filter(|o| o.enabled) {
            let scratch = &mut self.scratch;
            obstacle.evaluate(&q, scratch);
            let mut bad = obstacle.violations(scratch);
            if bad.iter().any(|b| *b) {
                // The wrist moves every point: if anything hits, the wrist stays first.
                let wrist_moved = (0..N_ACTUATORS).any(|k| self.actuator_group[k] == WRIST && candidate[k] != old_actuators[k]);
                if wrist_moved {
                    for k in 0..N_ACTUATORS {
                        if self.actuator_group[k] == WRIST && candidate[k] != old_actuators[k] {
                            candidate[k] = old_actuators[k];
                            self.rejected += 1;
                        }
                    }
                    self.hand.joint_targets(&candidate, &mut q);
                    obstacle.evaluate(&q, scratch);
                    bad = obstacle.violations(scratch);
                }
                // Fingers are independent branches: in each finger that hit, retry its
                // actuators one at a time (all fingers in the same pass), keeping a move only
                // when it pushes no point of the finger inside.
                let mut trial = candidate;
                for k in 0..N_ACTUATORS {
                    if bad[self.actuator_group[k]] {
                        trial[k] = old_actuators[k];
                    }
                }
                // At most 5 actuators per finger (the thumb).
                for pass in 0..5 {
                    // The pass-th actuator of each finger that hit, if it moved.
                    let mut which = [usize::MAX; N_GROUPS];
                    let mut seen = [0usize; N_GROUPS];
                    for k in 0..N_ACTUATORS {
                        let g = self.actuator_group[k];
                        if bad[g] {
                            if seen[g] == pass && candidate[k] != old_actuators[k] {
                                which[g] = k;
                            }
                            seen[g] += 1;
                        }
                    }
                    if which.iter().all(|w| *w == usize::MAX) {
                        continue;
                    }
                    for &k in which.iter().filter(|w| **w != usize::MAX) {
                        trial[k] = candidate[k];
                    }
                    self.hand.joint_targets(&trial, &mut q);
                    obstacle.evaluate(&q, scratch);
                    let now_bad = obstacle.violations(scratch);
                    for (g, &k) in which.iter().enumerate() {
                        if k != usize::MAX && now_bad[g] {
                            trial[k] = old_actuators[k];
                            self.rejected += 1;
                        }
                    }
                }
                candidate = trial;
                self.hand.joint_targets(&candidate, &mut q);
                obstacle.evaluate(&q, scratch);
            }
            obstacle.distance.copy_from_slice(scratch);
            obstacle.min_distance = scratch.iter().copied().fold(obstacle.min_distance, f64::min);
        }
        self.actuators = candidate;
        self.position = q;
    }

    /// Joint positions (rad), [`JOINT_NAMES`] order.
    pub fn position(&self) -> &[f64; N_JOINTS] {
        &self.position
    }

    /// Joint velocities (rad/s) over the last step, [`JOINT_NAMES`] order.
    pub fn velocity(&self) -> &[f64; N_JOINTS] {
        &self.velocity
    }

    /// Actuator values (rad), actuator order.
    pub fn actuators(&self) -> &Commands {
        &self.actuators
    }

    /// Torque-driven: the torques of the last step (N·m, actuator order); 0 otherwise.
    pub fn applied_efforts(&self) -> &Commands {
        &self.applied
    }

    /// Joint efforts (N·m, [`JOINT_NAMES`] order) of the last step's torques: each actuator's
    /// torque on each joint it drives (a J0 tendon's on J1 and J2); 0 when position-driven.
    pub fn joint_efforts(&self) -> [f64; N_JOINTS] {
        let mut out = [0.0; N_JOINTS];
        for (a, &t) in self.hand.actuators().iter().zip(&self.applied) {
            for &j in &a.joints {
                out[j] = t;
            }
        }
        out
    }

    /// Smallest signed distance of any hand point to the obstacle over the run (m); `None`
    /// without an obstacle.
    pub fn min_obstacle_distance(&self) -> Option<f64> {
        self.obstacle.as_ref().map(|o| o.min_distance)
    }

    /// Switches the obstacle on or off (a world in which the object is put into the hand
    /// later). Switched on, points already inside may only move out. Allocation-free.
    pub fn set_obstacle_enabled(&mut self, enabled: bool) {
        let position = self.position;
        if let Some(o) = self.obstacle.as_mut() {
            if enabled && !o.enabled {
                let mut d = std::mem::take(&mut o.distance);
                o.evaluate(&position, &mut d);
                o.min_distance = d.iter().copied().fold(o.min_distance, f64::min);
                o.distance = d;
            }
            o.enabled = enabled;
        }
    }

    /// Whether an obstacle is there and enabled.
    pub fn obstacle_enabled(&self) -> bool {
        self.obstacle.as_ref().is_some_and(|o| o.enabled)
    }

    /// Actuator moves rejected by the obstacle so far.
    pub fn rejected_moves(&self) -> u64 {
        self.rejected
    }
}

/// The simulated hand as a [`HandPort`]: joint states every `period` on an absolute schedule;
/// each one steps the hand by `period` with the latest commands received (none yet: it holds).
pub struct SimPort {
    hand: SimHand,
    period_s: f64,
    next_s: Option<f64>,
    commands: Option<Commands>,
    arm_after_startup: bool,
}

impl SimPort {
    /// Publishes at `rate_hz`.
    pub fn new(hand: SimHand, rate_hz: f64) -> Self {
        SimPort {
            hand,
            period_s: 1.0 / rate_hz,
            next_s: None,
            commands: None,
            arm_after_startup: false,
        }
    }

    /// The object is put into the hand once it is pre-shaped: the obstacle is off until the
    /// first output that is not part of the daemon's start-up ([`crate::io::fault::STARTUP`]),
    /// so the move from the open hand to the pre-shape is not blocked by an object placed for
    /// the pre-shape.
    pub fn obstacle_after_startup(mut self) -> Self {
        if self.hand.obstacle.is_some() {
            self.hand.set_obstacle_enabled(false);
            self.arm_after_startup = true;
        }
        self
    }

    /// The simulated hand.
    pub fn hand(&self) -> &SimHand {
        &self.hand
    }

    /// Steps once without waiting and returns the state (for tests and replay).
    pub fn step_now(&mut self) -> MeasuredState {
        if let Some(c) = self.commands {
            self.hand.drive(&c, self.period_s);
        } else {
            self.hand.velocity = [0.0; N_JOINTS];
        }
        MeasuredState {
            stamp_s: crate::io::now_s(),
            position: *self.hand.position(),
            velocity: *self.hand.velocity(),
        }
    }
}

impl HandPort for SimPort {
    fn poll(&mut self, timeout: Duration) -> Option<Result<MeasuredState, InputFault>> {
        let now = crate::io::now_s();
        let next = *self.next_s.get_or_insert(now);
        let wake = next.min(now + timeout.as_secs_f64());
        crate::rt::sleep_until_s(wake);
        if wake < next {
            return None;
        }
        // Absolute schedule; after a long stall, resume from now rather than bursting.
        let mut following = next + self.period_s;
        let now = crate::io::now_s();
        if following < now {
            following = now + self.period_s;
        }
        self.next_s = Some(following);
        Some(Ok(self.step_now()))
    }

    fn send(&mut self, output: &Output) {
        if self.arm_after_startup && output.faults & crate::io::fault::STARTUP == 0 {
            self.hand.set_obstacle_enabled(true);
            self.arm_after_startup = false;
        }
        self.commands = Some(output.commands);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hand() -> ShadowHand {
        ShadowHand::project_default().unwrap()
    }

    fn idx(h: &ShadowHand, name: &str) -> usize {
        h.actuator_index(name).unwrap()
    }

    #[test]
    fn first_order_tracking_with_a_velocity_limit() {
        let h = hand();
        let params = SimHandParams {
            time_constant_s: 0.05,
            max_speed_rad_s: 2.0,
            ..SimHandParams::default()
        };
        let mut sim = SimHand::new(&h, [0.0; 24], params);
        let mut c = [0.0; 20];
        let k = idx(&h, "FFJ3");
        c[k] = 1.0;
        // A 1 rad step: initially the lag asks for (1 − e^{−dt/τ}) per step ≈ 0.148 rad at
        // 8 ms, more than 2 rad/s × 8 ms = 0.016: the velocity limit rules.
        sim.step(&c, 0.008);
        assert!((sim.actuators()[k] - 0.016).abs() < 1e-12);
        let j = h.joint_index("FFJ3").unwrap();
        assert!((sim.velocity()[j] - 2.0).abs() < 1e-9);
        // Small errors: first order (no limit): error decays by e^{−dt/τ} per step.
        let mut sim = SimHand::new(&h, [0.0; 24], params);
        c[k] = 0.01;
        sim.step(&c, 0.008);
        let expected = 0.01 * (1.0 - (-0.008f64 / 0.05).exp());
        assert!((sim.actuators()[k] - expected).abs() < 1e-12);
        for _ in 0..500 {
            sim.step(&c, 0.008);
        }
        assert!((sim.position()[j] - 0.01).abs() < 1e-9);
        assert!(sim.velocity()[j].abs() < 1e-6);
    }

    #[test]
    fn coupled_j0_moves_j2_first_then_j1() {
        let h = hand();
        let mut sim = SimHand::new(
            &h,
            [0.0; 24],
            SimHandParams {
                time_constant_s: 0.0,
                max_speed_rad_s: 1.0,
                ..SimHandParams::default()
            },
        );
        let mut c = [0.0; 20];
        c[idx(&h, "MFJ0")] = 2.5;
        let (j1, j2) = (h.joint_index("MFJ1").unwrap(), h.joint_index("MFJ2").unwrap());
        let mut saw_j1_move_before_j2_full = false;
        for _ in 0..300 {
            sim.step(&c, 0.01);
            let q = sim.position();
            if q[j1] > 0.0 && q[j2] < std::f64::consts::FRAC_PI_2 - 1e-12 {
                saw_j1_move_before_j2_full = true;
            }
        }
        assert!(!saw_j1_move_before_j2_full);
        let q = sim.position();
        assert!((q[j2] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((q[j1] - (2.5 - std::f64::consts::FRAC_PI_2)).abs() < 1e-9);
    }

    #[test]
    fn commands_are_clamped_and_non_finite_ones_ignored() {
        let h = hand();
        let mut sim = SimHand::new(
            &h,
            [0.0; 24],
            SimHandParams {
                time_constant_s: 0.0,
                max_speed_rad_s: 100.0,
                ..SimHandParams::default()
            },
        );
        let mut c = [0.0; 20];
        c[idx(&h, "FFJ3")] = 10.0;
        c[idx(&h, "MFJ3")] = f64::NAN;
        sim.step(&c, 0.1);
        let ff3 = h.joint_index("FFJ3").unwrap();
        assert_eq!(sim.position()[ff3], h.joints()[ff3].limits.upper);
        assert_eq!(sim.position()[h.joint_index("MFJ3").unwrap()], 0.0);
    }

    #[test]
    fn the_obstacle_stops_the_fingers_at_the_surface() {
        let h = hand();
        // The object-centric wrap's cylinder where the controller puts it.
        let profile = vm_grasp::Profile::load(vm_grasp::project_path("configs/object-centric_medium-wrap.toml")).unwrap();
        let controller = profile.controller(&h).unwrap();
        let (spec, pose) = controller.object().unwrap();
        let params = SimHandParams::default();
        let mut free = SimHand::new(&h, *controller.pre_shape(), params);
        let mut blocked = SimHand::new(&h, *controller.pre_shape(), params).with_obstacle(spec, pose).unwrap();
        assert!(
            blocked.min_obstacle_distance().unwrap() > 0.0,
            "the pre-shape is clear of the object"
        );
        // Close every finger fully.
        let mut c = [0.0; 20];
        for (k, a) in h.actuators().iter().enumerate() {
            if a.name.ends_with("J3") || a.name.ends_with("J0") {
                c[k] = a.upper;
            }
        }
        for _ in 0..400 {
            free.step(&c, 0.008);
            blocked.step(&c, 0.008);
        }
        let ff3 = h.joint_index("FFJ3").unwrap();
        assert!(free.position()[ff3] > 1.5, "free: closes fully");
        assert!(blocked.position()[ff3] < free.position()[ff3] - 0.2, "blocked: stops earlier");
        assert!(blocked.rejected_moves() > 0);
        // Stopped at the surface: nothing went more than one step's travel inside.
        let d = blocked.min_obstacle_distance().unwrap();
        assert!(d > -0.005, "{d}");
        // And it is at rest there.
        assert!(blocked.velocity().iter().all(|v| v.abs() < 1e-9), "{:?}", blocked.velocity());
    }

    #[test]
    fn the_obstacle_can_be_put_in_after_the_start_up() {
        let h = hand();
        let profile = vm_grasp::Profile::load(vm_grasp::project_path("configs/object-centric_medium-wrap.toml")).unwrap();
        let controller = profile.controller(&h).unwrap();
        let (spec, pose) = controller.object().unwrap();
        let sim = SimHand::new(&h, [0.0; 24], SimHandParams::default())
            .with_obstacle(spec, pose)
            .unwrap();
        let mut port = SimPort::new(sim, 125.0).obstacle_after_startup();
        assert!(!port.hand().obstacle_enabled());
        let mut output = Output {
            seq: 1,
            time_s: 0.0,
            commands: [0.0; 20],
            virtual_q: [0.0; 24],
            faults: crate::io::fault::STARTUP,
            period_s: 0.0,
            exec_s: 0.0,
            energy_j: 0.0,
        };
        port.send(&output);
        assert!(!port.hand().obstacle_enabled(), "not during the start-up");
        output.faults = 0;
        port.send(&output);
        assert!(port.hand().obstacle_enabled());
    }

    /// Torque-driven: I·v̇ = τ − b·v per actuator. A constant torque on a free finger joint
    /// reaches the speed τ/b with the time constant I/b; the range stops it at rest; a
    /// non-finite torque counts as 0.
    #[test]
    fn a_torque_driven_actuator_follows_its_torque_and_stops_at_its_range() {
        let h = hand();
        let params = SimHandParams::default();
        let mut sim = SimHand::new(&h, [0.0; 24], params).driven_by(Actuation::Effort);
        let k = idx(&h, "FFJ3");
        let j = h.joint_index("FFJ3").unwrap();
        let mut tau = [0.0; 20];
        tau[k] = 0.02;
        tau[idx(&h, "MFJ3")] = f64::NAN;
        let tc = params.effort_inertia_kg_m2 / params.effort_damping_nms_rad;
        let terminal = 0.02 / params.effort_damping_nms_rad;
        let mut t = 0.0;
        for _ in 0..10 {
            sim.drive(&tau, 0.008);
            t += 0.008;
        }
        // q(t) = v∞·(t − τc·(1 − e^{−t/τc})) for the continuous system; 1 ms implicit sub-steps
        // stay within 5 %.
        let expected = terminal * (t - tc * (1.0 - (-t / tc).exp()));
        assert!(
            (sim.position()[j] - expected).abs() < 0.05 * expected,
            "{} vs {expected}",
            sim.position()[j]
        );
        assert!((sim.velocity()[j] - terminal).abs() < 0.02 * terminal, "{}", sim.velocity()[j]);
        assert_eq!(sim.position()[h.joint_index("MFJ3").unwrap()], 0.0, "NaN torque: nothing");
        assert_eq!(sim.applied_efforts()[idx(&h, "MFJ3")], 0.0);
        assert_eq!(sim.joint_efforts()[j], 0.02);
        // A J0 tendon's torque is on both of its joints.
        tau[idx(&h, "FFJ0")] = 0.01;
        sim.drive(&tau, 0.008);
        let e = sim.joint_efforts();
        assert_eq!((e[h.joint_index("FFJ1").unwrap()], e[h.joint_index("FFJ2").unwrap()]), (0.01, 0.01));
        // Pushed on, it ends at its upper limit and at rest.
        tau[k] = 0.5;
        for _ in 0..200 {
            sim.drive(&tau, 0.008);
        }
        assert_eq!(sim.position()[j], h.joints()[j].limits.upper);
        assert_eq!(sim.velocity()[j], 0.0);
    }

    /// Torque-driven fingers pushed into the object stop at its surface and rest there.
    #[test]
    fn torque_driven_fingers_stop_at_the_obstacle() {
        let h = hand();
        let profile = vm_grasp::Profile::load(vm_grasp::project_path("configs/object-centric_medium-wrap.toml")).unwrap();
        let controller = profile.controller(&h).unwrap();
        let (spec, pose) = controller.object().unwrap();
        let mut blocked = SimHand::new(&h, *controller.pre_shape(), SimHandParams::default())
            .driven_by(Actuation::Effort)
            .with_obstacle(spec, pose)
            .unwrap();
        let mut tau = [0.0; 20];
        for (k, a) in h.actuators().iter().enumerate() {
            if a.name.ends_with("J3") || a.name.ends_with("J0") {
                tau[k] = 0.05;
            }
        }
        for _ in 0..400 {
            blocked.drive(&tau, 0.008);
        }
        let ff3 = h.joint_index("FFJ3").unwrap();
        assert!(
            blocked.position()[ff3] < h.joints()[ff3].limits.upper - 0.2,
            "stopped by the object"
        );
        assert!(blocked.rejected_moves() > 0);
        assert!(blocked.min_obstacle_distance().unwrap() > -0.005);
        assert!(blocked.velocity().iter().all(|v| v.abs() < 1e-9), "{:?}", blocked.velocity());
    }
}
