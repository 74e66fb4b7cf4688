//! Free-motion simulation of a controller: the virtual hand only, no physics.
//!
//! The "measured" hand is an ideal position-controlled hand: each tick it is exactly where the
//! previous tick commanded it, i.e. the actuator commands mapped back to joints by
//! [`ShadowHand::joint_targets`] (J0 split J2-first, clamped to the limits, disabled actuators
//! at their held value); its velocity is the finite difference of those positions. It starts
//! at the controller's pre-shape, at rest.

use std::fmt;
use std::time::Instant;

use serde::ser::SerializeMap;
use serde::{Serialize, Serializer};

use crate::controller::{Controller, Strategy};
use crate::error::Result;
use crate::hand::{Commands, ShadowHand, JOINT_NAMES, N_ACTUATORS, N_JOINTS};
use crate::object::ObjectSpec;
use crate::profile::Profile;

/// A joint counts as settled below this speed (rad/s).
pub const SETTLE_SPEED: f64 = 0.01;

/// How long to run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SimOptions {
    /// Simulated time (s); `None` = [`Profile::natural_duration`]. Rounded to whole ticks.
    pub duration_s: Option<f64>,
}

/// Values by name, kept in table order (serialised as a JSON object).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NamedValues(pub Vec<(String, f64)>);

impl NamedValues {
    /// The value of `name`.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.0.iter().find(|(n, _)| n == name).map(|(_, v)| *v)
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl Serialize for NamedValues {
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

/// The object of a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ObjectSummary {
    /// "cylinder", "sphere" or "box".
    pub kind: &'static str,
    /// Radius (m): cylinder, sphere.
    pub radius: Option<f64>,
    /// Half length along the axis (m): cylinder.
    pub half_length: Option<f64>,
    /// Half extents [t, w, h] (m): box.
    pub half_extents: Option<[f64; 3]>,
    /// Centre in the world (m); `None` when the controller does not model the object.
    pub position: Option<[f64; 3]>,
    /// URDF roll-pitch-yaw of the object frame (rad); `None` as `position`.
    pub rpy: Option<[f64; 3]>,
    /// "profile" (position given), "policy" (the thesis' placement), or "not modelled"
    /// (hand-centric and feedback controllers ignore the object).
    pub placement: &'static str,
}

/// What a run did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// E.g. "object-centric medium-wrap".
    pub controller: String,
    /// The profile file.
    pub profile: String,
    /// Simulated time (s) = steps × tick_s.
    pub duration_s: f64,
    /// Control tick (s).
    pub tick_s: f64,
    /// Ticks run.
    pub steps: usize,
    /// Integration sub-steps per tick.
    pub substeps: usize,
    /// "explicit-euler", "semi-implicit-euler" or "rk4".
    pub integrator: &'static str,
    /// Final virtual-hand joint positions (rad), by joint name.
    pub final_q: NamedValues,
    /// Final actuator commands (rad), by actuator name.
    pub commands: NamedValues,
    /// Actuators held at a fixed command (rad).
    pub disabled_actuators: NamedValues,
    /// Deepest any repulsed hand point went inside the object model during the run (m, ≥ 0):
    /// max(0, −min barrier distance) over all ticks. Object-centric only.
    pub max_penetration_m: Option<f64>,
    /// Distance of every attracted hand point to the object surface at the end (m).
    /// Object-centric only.
    pub final_clearance_m: Option<NamedValues>,
    /// Earliest time (s) after which every virtual-hand joint speed stays below 0.01 rad/s to
    /// the end; `None` if the hand still moves at the end.
    pub settle_time_s: Option<f64>,
    /// Largest virtual-hand joint speed at the end (rad/s).
    pub final_max_speed_rad_s: f64,
    /// Final total energy of the virtual mechanism and couplings (J).
    pub energy_j: f64,
    /// Wall time of the simulation loop (s).
    pub wall_time_s: f64,
    /// Wall time of building and compiling the controller (s).
    pub build_time_s: f64,
    /// The object, if any.
    pub object: Option<ObjectSummary>,
}

/// URDF roll-pitch-yaw of a rotation matrix (R = Rz(y)·Ry(p)·Rx(r)).
fn rpy_of(r: &vm_core::Mat3) -> [f64; 3] {
    let pitch = (-r[(2, 0)]).clamp(-1.0, 1.0).asin();
    let (roll, yaw) = if r[(2, 0)].abs() < 1.0 - 1e-12 {
        (r[(2, 1)].atan2(r[(2, 2)]), r[(1, 0)].atan2(r[(0, 0)]))
    } else {
        // Gimbal lock: put everything in yaw.
        (0.0, (-r[(0, 1)]).atan2(r[(1, 1)]))
    };
    // + 0.0 turns −0 into 0.
    [roll + 0.0, pitch + 0.0, yaw + 0.0]
}

fn object_summary(spec: &ObjectSpec, pose: Option<&vm_core::Pose>, placement: &'static str) -> ObjectSummary {
    let (radius, half_length, half_extents) = match *spec {
        ObjectSpec::Cylinder { radius, half_length } => (Some(radius), Some(half_length), None),
        ObjectSpec::Sphere { radius } => (Some(radius), None, None),
        ObjectSpec::Box { half_extents } => (None, None, Some(half_extents)),
    };
    ObjectSummary {
        kind: spec.kind(),
        radius,
        half_length,
        half_extents,
        position: pose.map(|p| [p.translation.x, p.translation.y, p.translation.z]),
        rpy: pose.map(|p| rpy_of(&p.rotation)),
        placement,
    }
}

/// Builds the profile's controller on `hand` and runs it in free motion.
pub fn run(profile: &Profile, hand: &ShadowHand, options: &SimOptions) -> Result<Summary> {
    run_observed(profile, hand, options, |_| {})
}

/// What [`run_observed`] shows its observer after every tick.
pub struct Tick<'a> {
    /// Index of the tick (0 first).
    pub k: usize,
    /// Controller time of the tick (s): the `t` passed to [`Controller::step`], k · tick_s.
    pub t: f64,
    /// The controller, after the tick's step.
    pub controller: &'a Controller,
    /// The actuator commands of the tick (rad, actuator order).
    pub commands: &'a Commands,
}

/// [`run`], calling `observe` after every tick (e.g. to record a time series); the run and its
/// summary are the same as [`run`]'s.
pub fn run_observed(profile: &Profile, hand: &ShadowHand, options: &SimOptions, observe: impl FnMut(&Tick)) -> Result<Summary> {
    let duration = options.duration_s.unwrap_or_else(|| profile.natural_duration());
    if !(duration.is_finite() && duration > 0.0) {
        return Err(vm_core::Error::Invalid {
            item: "duration_s".into(),
            message: format!("must be finite and > 0 s, got {duration}"),
        }
        .into());
    }
    let t0 = Instant::now();
    let mut controller = profile.controller(hand)?;
    let build_time_s = t0.elapsed().as_secs_f64();
    let steps = ((duration / profile.tick_s).round() as usize).max(1);
    let mut summary = run_controller_observed(&mut controller, profile.tick_s, steps, observe)?;
    summary.build_time_s = build_time_s;
    summary.profile = profile.path.display().to_string();
    summary.disabled_actuators = NamedValues(profile.config.disabled.clone());
    if summary.object.is_none() {
        if let Some(spec) = &profile.object {
            summary.object = Some(object_summary(spec, None, "not modelled"));
        }
    } else if let Some(o) = summary.object.as_mut() {
        o.placement = if profile.object_position.is_some() { "profile" } else { "policy" };
    }
    Ok(summary)
}

/// Runs a built controller for `steps` ticks of `tick_s` from its current state (t = 0 at the
/// first tick), against the ideal position-controlled hand.
pub fn run_controller(controller: &mut Controller, tick_s: f64, steps: usize) -> Result<Summary> {
    run_controller_observed(controller, tick_s, steps, |_| {})
}

/// [`run_controller`], calling `observe` after every tick.
pub fn run_controller_observed(controller: &mut Controller, tick_s: f64, steps: usize, mut observe: impl FnMut(&Tick)) -> Result<Summary> {
    let hand = controller.hand().clone();
    let mut q_measured = *controller.pre_shape();
    let mut qd_measured = [0.0; N_JOINTS];
    let mut next = [0.0; N_JOINTS];
    let mut commands: Commands = [0.0; N_ACTUATORS];
    let mut min_barrier = f64::INFINITY;
    // Index of the last state (state j is at time j·tick_s; state 0 is at rest) in which a
    // joint moved at SETTLE_SPEED or more.
    let mut last_moving: Option<usize> = None;
    let is_object_centric = controller.kind().strategy == Strategy::ObjectCentric;
    let start = Instant::now();
    for k in 0..steps {
        controller.step(k as f64 * tick_s, &q_measured, &qd_measured)?;
        if let Some(d) = controller.min_barrier_distance() {
            min_barrier = min_barrier.min(d);
        }
        if controller.virtual_speeds().iter().any(|v| v.abs() >= SETTLE_SPEED || v.is_nan()) {
            last_moving = Some(k + 1);
        }
        controller.commands(&mut commands);
        observe(&Tick {
            k,
            t: k as f64 * tick_s,
            controller,
            commands: &commands,
        });
        hand.joint_targets(&commands, &mut next);
        for i in 0..N_JOINTS {
            qd_measured[i] = (next[i] - q_measured[i]) / tick_s;
        }
        q_measured = next;
    }
    let wall_time_s = start.elapsed().as_secs_f64();
    // The final state (the barrier distances above are from each tick's last sub-step start).
    let clearances = controller.clearances();
    if let Some(d) = controller.min_barrier_distance() {
        min_barrier = min_barrier.min(d);
    }
    let final_q = controller.virtual_posture();
    let speeds = controller.virtual_speeds();
    controller.commands(&mut commands);
    let settle_time_s = match last_moving {
        None => Some(0.0),
        Some(j) if j >= steps => None,
        Some(j) => Some((j + 1) as f64 * tick_s),
    };
    let settings = controller.model().settings();
    let integrator = match settings.integrator {
        vm_core::Integrator::ExplicitEuler => "explicit-euler",
        vm_core::Integrator::SemiImplicitEuler => "semi-implicit-euler",
        vm_core::Integrator::Rk4 => "rk4",
    };
    let object = controller.object().map(|(spec, pose)| object_summary(&spec, Some(&pose), "policy"));
    Ok(Summary {
        controller: controller.kind().to_string(),
        profile: String::new(),
        duration_s: steps as f64 * tick_s,
        tick_s,
        steps,
        substeps: settings.substeps,
        integrator,
        final_q: NamedValues(JOINT_NAMES.iter().zip(final_q).map(|(n, v)| (n.to_string(), v)).collect()),
        commands: NamedValues(
            hand.actuators()
                .iter()
                .zip(commands)
                .map(|(a, v)| (a.name.to_string(), v))
                .collect(),
        ),
        disabled_actuators: NamedValues::default(),
        max_penetration_m: is_object_centric.then(|| (-min_barrier).max(0.0)),
        final_clearance_m: is_object_centric.then_some(NamedValues(clearances)),
        settle_time_s,
        final_max_speed_rad_s: speeds.iter().fold(0.0f64, |a, v| a.max(v.abs())),
        energy_j: controller.energy().total(),
        wall_time_s,
        build_time_s: 0.0,
        object,
    })
}

fn opt(v: Option<f64>, unit: &str, digits: usize) -> String {
    match v {
        Some(v) => format!("{v:.digits$} {unit}"),
        None => "—".into(),
    }
}

impl fmt::Display for Summary {
    /// A readable table.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "controller        {}", self.controller)?;
        writeln!(f, "profile           {}", self.profile)?;
        writeln!(
            f,
            "simulated         {:.3} s = {} ticks × {} s, {} sub-steps ({})",
            self.duration_s, self.steps, self.tick_s, self.substeps, self.integrator
        )?;
        if let Some(o) = &self.object {
            let size = match (o.radius, o.half_length, o.half_extents) {
                (Some(r), Some(l), _) => format!("radius {r} m, half length {l} m"),
                (Some(r), None, _) => format!("radius {r} m"),
                (_, _, Some([t, w, h])) => format!("half extents {t} / {w} / {h} m"),
                _ => String::new(),
            };
            let pose = match (o.position, o.rpy) {
                (Some(p), Some(r)) => format!(
                    " at ({:.4}, {:.4}, {:.4}) m, rpy ({:.3}, {:.3}, {:.3}) rad",
                    p[0], p[1], p[2], r[0], r[1], r[2]
                ),
                _ => String::new(),
            };
            writeln!(f, "object            {} {size}{pose} [{}]", o.kind, o.placement)?;
        }
        writeln!(f, "settle time       {}", opt(self.settle_time_s, "s", 3))?;
        writeln!(f, "final max speed   {:.5} rad/s", self.final_max_speed_rad_s)?;
        writeln!(f, "max penetration   {}", opt(self.max_penetration_m.map(|v| v * 1e3), "mm", 3))?;
        writeln!(f, "energy            {:.6} J", self.energy_j)?;
        writeln!(f, "wall time         {:.3} s (build {:.3} s)", self.wall_time_s, self.build_time_s)?;
        if !self.disabled_actuators.is_empty() {
            let list: Vec<String> = self.disabled_actuators.0.iter().map(|(n, v)| format!("{n} = {v}")).collect();
            writeln!(f, "disabled          {}", list.join(", "))?;
        }
        if let Some(c) = &self.final_clearance_m {
            writeln!(f, "\nfinal clearance (attracted point → object surface)")?;
            for (name, d) in &c.0 {
                writeln!(f, "  {name:<12} {:>8.2} mm", d * 1e3)?;
            }
        }
        writeln!(f, "\n{:<10} {:>9}   {:<10} {:>9}", "joint", "q (rad)", "actuator", "cmd (rad)")?;
        let rows = self.final_q.len().max(self.commands.len());
        for i in 0..rows {
            let left = self
                .final_q
                .0
                .get(i)
                .map(|(n, v)| format!("{n:<10} {v:>9.4}"))
                .unwrap_or_else(|| " ".repeat(20));
            let right = self.commands.0.get(i).map(|(n, v)| format!("{n:<10} {v:>9.4}")).unwrap_or_default();
            writeln!(f, "{left}   {right}")?;
        }
        Ok(())
    }
}
