//! Run-time commands between a command thread and the control thread.
//!
//! The ROS 2 port parses and validates the messages ([`crate::ros::commands`]); a command
//! thread ([`CommandHandler`], allocation allowed) prepares each [`RuntimeCommand`] for the
//! control loop and hands it over through a lock-free single-producer/single-consumer
//! [`Ring`]:
//! * `start` / `hold` / `release` go as they are ([`ControlCommand::Grasp`]);
//! * a profile switch: the profile file is read and validated here
//!   ([`crate::ros::commands::load_profile`]: a regular file, at most 1 MiB, within 2 s), then
//!   the new [`Controller`] is built here (`Profile::controller`, with the
//!   daemon's rate and sub-steps) and moved, boxed, to the control thread, which swaps it in
//!   between ticks and gives the old one back through a second ring, to be dropped here;
//! * an object: checked here against a throwaway copy of the running controller (placement
//!   policy when no pose is given, then the very `set_object` checks), so that the control
//!   thread's own allocation-free `set_object` cannot fail in practice.
//!
//! A rejected command is reported with its reason (stderr and the command-result topic) and
//! never reaches the control loop. Nothing on the control thread's side allocates, frees or
//! locks.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

use serde::Serialize;
use vm_grasp::{Controller, ObjectSpec, Profile};

use crate::config::DaemonConfig;
use crate::ring::Ring;
use crate::ros::commands::{GraspCommand, RuntimeCommand};

/// What the control thread receives.
pub enum ControlCommand {
    /// Start, hold or release.
    Grasp(GraspCommand),
    /// Replace the controller's object (already checked against the running controller).
    SetObject(ObjectSpec, vm_core::Pose),
    /// Swap in this controller (built on the command thread) and hold the new profile's
    /// disabled actuators (held value per actuator, `None` = active); the old controller comes
    /// back through [`Mailboxes::retired`].
    Switch(Box<Controller>, [Option<f64>; vm_grasp::N_ACTUATORS]),
}

/// Capacity of [`Mailboxes::commands`].
pub const COMMAND_CAPACITY: usize = 16;
/// Profile switches in flight (sent, old controller not yet back) at most.
pub const MAX_SWITCHES_IN_FLIGHT: usize = 2;

/// The two rings between the command thread and the control thread, plus counters.
pub struct Mailboxes {
    /// Command thread → control thread.
    pub commands: Ring<ControlCommand>,
    /// Control thread → command thread: replaced controllers, to be dropped there.
    pub retired: Ring<Box<Controller>>,
    /// Set by the control thread each tick: the grasp is stopped (latched fault).
    pub stopped: AtomicBool,
    /// `set_object` calls that failed on the control thread (should stay 0: they are checked
    /// first on the command thread).
    pub object_failures: AtomicU64,
    /// Commands applied by the control thread.
    pub applied: AtomicU64,
}

impl Default for Mailboxes {
    fn default() -> Self {
        Mailboxes {
            commands: Ring::new(COMMAND_CAPACITY),
            retired: Ring::new(MAX_SWITCHES_IN_FLIGHT + 2),
            stopped: AtomicBool::new(false),
            object_failures: AtomicU64::new(0),
            applied: AtomicU64::new(0),
        }
    }
}

/// Run-time command totals (summary `runtime_commands`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct CommandCounts {
    /// Commands accepted and handed to the control loop.
    pub accepted: u64,
    /// Commands rejected (by the port's parsing or by the command thread's checks).
    pub rejected: u64,
}

/// The command thread's side: turns [`RuntimeCommand`]s into [`ControlCommand`]s.
pub struct CommandHandler {
    config: DaemonConfig,
    /// The profile of the controller the control loop runs (or will, once the last switch
    /// sent is swapped in), with the daemon's timing applied.
    profile: Profile,
    /// A copy of that controller (for the placement policy and the object checks).
    probe: Controller,
    mail: Arc<Mailboxes>,
    switches_in_flight: usize,
    counts: CommandCounts,
}

impl CommandHandler {
    /// A handler for a loop that runs `profile` (timing applied) under `config`.
    pub fn new(profile: Profile, config: DaemonConfig, mail: Arc<Mailboxes>) -> Result<Self, String> {
        let hand = profile.hand().map_err(|e| e.to_string())?;
        let probe = profile.controller(&hand).map_err(|e| e.to_string())?;
        Ok(CommandHandler {
            config,
            profile,
            probe,
            mail,
            switches_in_flight: 0,
            counts: CommandCounts::default(),
        })
    }

    /// The mailboxes shared with the control loop.
    pub fn mailboxes(&self) -> &Arc<Mailboxes> {
        &self.mail
    }

    /// The profile the loop runs (after the switches sent so far).
    pub fn profile(&self) -> &Profile {
        &self.profile
    }

    /// Totals so far (this handler's decisions only).
    pub fn counts(&self) -> CommandCounts {
        self.counts
    }

    /// Drops the controllers the control thread gave back.
    pub fn collect(&mut self) {
        while let Some(old) = self.mail.retired.pop() {
            drop(old);
            self.switches_in_flight = self.switches_in_flight.saturating_sub(1);
        }
    }

    /// Prepares and sends one command; `Ok(report)` or `Err(reason)` (nothing changed). The
    /// caller logs and publishes the result. Counts either way.
    pub fn handle(&mut self, command: RuntimeCommand) -> Result<String, String> {
        self.collect();
        // A profile named by its path is read here (bounded: regular file, size and time),
        // on the command thread, never on the I/O or control thread.
        let command = match command {
            RuntimeCommand::ProfilePath(path) => match crate::ros::commands::load_profile(&path) {
                Ok(c) => c,
                Err(reason) => {
                    self.counts.rejected += 1;
                    let what = RuntimeCommand::ProfilePath(path).describe();
                    return Err(crate::ros::commands::bounded_report(format!("rejected {what}: {reason}")));
                }
            },
            other => other,
        };
        let what = command.describe();
        let result = self.prepare(command).and_then(|c| {
            self.mail
                .commands
                .push(c)
                .map_err(|_| "the control loop's command queue is full".to_string())
        });
        match result {
            Ok(()) => {
                self.counts.accepted += 1;
                Ok(format!("accepted {what}"))
            }
            Err(reason) => {
                self.counts.rejected += 1;
                Err(crate::ros::commands::bounded_report(format!("rejected {what}: {reason}")))
            }
        }
    }

    fn prepare(&mut self, command: RuntimeCommand) -> Result<ControlCommand, String> {
        if self.mail.stopped.load(Ordering::Relaxed) {
            return Err("the grasp is stopped (energy bound or controller fault): restart the daemon".into());
        }
        if self.mail.commands.len() >= COMMAND_CAPACITY {
            return Err("the control loop's command queue is full".into());
        }
        match command {
            RuntimeCommand::Grasp(g) => Ok(ControlCommand::Grasp(g)),
            RuntimeCommand::ProfilePath(_) => Err("the profile was not loaded".into()),
            RuntimeCommand::SwitchProfile { profile, .. } => {
                if self.switches_in_flight >= MAX_SWITCHES_IN_FLIGHT {
                    return Err("the previous profile switch is still in progress".into());
                }
                let mut profile = *profile;
                crate::config::apply_timing(&mut profile, &self.config);
                if profile.tick_s != self.profile.tick_s {
                    return Err(format!(
                        "its tick {} s differs from the running loop's {} s (set [loop] rate_hz)",
                        profile.tick_s, self.profile.tick_s
                    ));
                }
                let hand = profile.hand().map_err(|e| e.to_string())?;
                if hand
                    .actuators()
                    .iter()
                    .zip(self.probe.hand().actuators())
                    .any(|(a, b)| a.lower != b.lower || a.upper != b.upper)
                {
                    return Err("its hand description differs from the running one".into());
                }
                crate::control::require_position_mode(&profile).map_err(|e| e.to_string())?;
                let held = crate::safety::Supervisor::held_actuators(&hand, &profile.config.disabled).map_err(|e| e.to_string())?;
                let controller = profile.controller(&hand).map_err(|e| e.to_string())?;
                let probe = profile.controller(&hand).map_err(|e| e.to_string())?;
                self.profile = profile;
                self.probe = probe;
                self.switches_in_flight += 1;
                Ok(ControlCommand::Switch(Box::new(controller), held))
            }
            RuntimeCommand::SetObject(placement) => {
                match self.probe.object() {
                    None => return Err(format!("the {} controller has no object model", self.probe.kind())),
                    Some((spec, _)) if spec.kind() != placement.spec.kind() => {
                        return Err(format!(
                            "the {} controller models a {}, not a {}",
                            self.probe.kind(),
                            spec.kind(),
                            placement.spec.kind()
                        ))
                    }
                    Some(_) => {}
                }
                let pose = match placement.pose() {
                    Some(p) => p,
                    None => self.probe.object_placement(&placement.spec).map_err(|e| e.to_string())?,
                };
                // The same checks the control thread's call makes, on the copy.
                self.probe.set_object(placement.spec, pose).map_err(|e| e.to_string())?;
                if let Ok(p) = self.profile.with_object(placement) {
                    self.profile = p;
                }
                Ok(ControlCommand::SetObject(placement.spec, pose))
            }
        }
    }
}
