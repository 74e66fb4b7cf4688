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
use vm_grasp::{Controller, ControllerKind, ObjectSpec, Profile};

use crate::config::DaemonConfig;
use crate::ring::Ring;
use crate::ros::commands::{CommandError, GraspCommand, RuntimeCommand};

/// What the control thread receives.
pub enum ControlCommand {
    /// Start, hold or release.
    Grasp(GraspCommand),
    /// Replace the controller's object (already checked against the running controller).
    SetObject(ObjectSpec, vm_core::Pose),
    /// Swap in this controller (built on the command thread; the supervisor then holds its
    /// disabled actuators); the old controller comes back through [`Mailboxes::retired`].
    Switch(Box<Controller>),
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

/// Why the command thread rejected a command. `Display` is the reason published on the
/// command-result topic (after `rejected <command>: `), part of the wire interface.
#[derive(Debug, thiserror::Error)]
pub enum Rejection {
    /// The profile file named by the command ([`crate::ros::commands::load_profile`]).
    #[error(transparent)]
    Command(#[from] CommandError),
    /// The grasp is latched stopped.
    #[error("the grasp is stopped (energy bound or controller fault): restart the daemon")]
    Stopped,
    /// [`Mailboxes::commands`] is full.
    #[error("the control loop's command queue is full")]
    QueueFull,
    /// A [`RuntimeCommand::ProfilePath`] reached `prepare` unread.
    #[error("the profile was not loaded")]
    ProfileNotLoaded,
    /// [`MAX_SWITCHES_IN_FLIGHT`] switches are in flight.
    #[error("the previous profile switch is still in progress")]
    SwitchInProgress,
    /// The new profile's tick differs from the running loop's.
    #[error("its tick {new} s differs from the running loop's {running} s (set [loop] rate_hz)")]
    TickDiffers {
        /// The new profile's tick (s), the daemon's timing applied.
        new: f64,
        /// The running loop's tick (s).
        running: f64,
    },
    /// The new profile's hand has other actuator limits.
    #[error("its hand description differs from the running one")]
    HandDiffers,
    /// The running controller has no object model.
    #[error("the {0} controller has no object model")]
    NoObjectModel(ControllerKind),
    /// The running controller models another primitive.
    #[error("the {controller} controller models a {modelled}, not a {given}")]
    OtherPrimitive {
        /// The running controller.
        controller: ControllerKind,
        /// The primitive it models.
        modelled: &'static str,
        /// The one the command gives.
        given: &'static str,
    },
    /// The profile, its hand or controller, or the object, failed vm-grasp's checks.
    #[error(transparent)]
    Grasp(#[from] vm_grasp::GraspError),
}

/// A rejected command: what it was and why. `Display` is the report line (logged and published
/// on the command-result topic), `rejected <command>: <reason>` cut to
/// [`crate::ros::commands::MAX_REPORT_CHARS`].
#[derive(Debug)]
pub struct Rejected {
    /// The command ([`RuntimeCommand::describe`]).
    pub what: String,
    /// Why.
    pub reason: Rejection,
}

impl std::fmt::Display for Rejected {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let line = crate::ros::commands::bounded_report(format!("rejected {}: {}", self.what, self.reason));
        f.write_str(&line)
    }
}

impl std::error::Error for Rejected {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(&self.reason)
    }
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
    pub fn new(profile: Profile, config: DaemonConfig, mail: Arc<Mailboxes>) -> crate::Result<Self> {
        let hand = profile.hand()?;
        let probe = profile.controller(&hand)?;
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

    /// Prepares and sends one command; `Ok(report)` or `Err(rejected)` (nothing changed; its
    /// `Display` is the report). The caller logs and publishes the report. Counts either way.
    pub fn handle(&mut self, command: RuntimeCommand) -> Result<String, Rejected> {
        self.collect();
        // A profile named by its path is read here (bounded: regular file, size and time),
        // on the command thread, never on the I/O or control thread.
        let command = match command {
            RuntimeCommand::ProfilePath(path) => match crate::ros::commands::load_profile(&path) {
                Ok(c) => c,
                Err(reason) => {
                    self.counts.rejected += 1;
                    let what = RuntimeCommand::ProfilePath(path).describe();
                    return Err(Rejected {
                        what,
                        reason: reason.into(),
                    });
                }
            },
            other => other,
        };
        let what = command.describe();
        let result = self
            .prepare(command)
            .and_then(|c| self.mail.commands.push(c).map_err(|_| Rejection::QueueFull));
        match result {
            Ok(()) => {
                self.counts.accepted += 1;
                Ok(format!("accepted {what}"))
            }
            Err(reason) => {
                self.counts.rejected += 1;
                Err(Rejected { what, reason })
            }
        }
    }

    fn prepare(&mut self, command: RuntimeCommand) -> Result<ControlCommand, Rejection> {
        if self.mail.stopped.load(Ordering::Relaxed) {
            return Err(Rejection::Stopped);
        }
        if self.mail.commands.len() >= COMMAND_CAPACITY {
            return Err(Rejection::QueueFull);
        }
        match command {
            RuntimeCommand::Grasp(g) => Ok(ControlCommand::Grasp(g)),
            RuntimeCommand::ProfilePath(_) => Err(Rejection::ProfileNotLoaded),
            RuntimeCommand::SwitchProfile { profile, .. } => {
                if self.switches_in_flight >= MAX_SWITCHES_IN_FLIGHT {
                    return Err(Rejection::SwitchInProgress);
                }
                let mut profile = *profile;
                crate::config::apply_timing(&mut profile, &self.config);
                if profile.tick_s != self.profile.tick_s {
                    return Err(Rejection::TickDiffers {
                        new: profile.tick_s,
                        running: self.profile.tick_s,
                    });
                }
                let hand = profile.hand()?;
                if hand
                    .actuators()
                    .iter()
                    .zip(self.probe.hand().actuators())
                    .any(|(a, b)| a.lower != b.lower || a.upper != b.upper)
                {
                    return Err(Rejection::HandDiffers);
                }
                profile.require_actuation(self.profile.actuation(), "the running profile")?;
                let controller = profile.controller(&hand)?;
                let probe = profile.controller(&hand)?;
                self.profile = profile;
                self.probe = probe;
                self.switches_in_flight += 1;
                Ok(ControlCommand::Switch(Box::new(controller)))
            }
            RuntimeCommand::SetObject(placement) => {
                match self.probe.object() {
                    None => return Err(Rejection::NoObjectModel(self.probe.kind())),
                    Some((spec, _)) if spec.kind() != placement.spec.kind() => {
                        return Err(Rejection::OtherPrimitive {
                            controller: self.probe.kind(),
                            modelled: spec.kind(),
                            given: placement.spec.kind(),
                        })
                    }
                    Some(_) => {}
                }
                let pose = match placement.pose() {
                    Some(p) => p,
                    None => self.probe.object_placement(&placement.spec)?,
                };
                // The same checks the control thread's call makes, on the copy.
                self.probe.set_object(placement.spec, pose)?;
                if let Ok(p) = self.profile.with_object(placement) {
                    self.profile = p;
                }
                Ok(ControlCommand::SetObject(placement.spec, pose))
            }
        }
    }
}
