//! The end of a run: [`RunSummary`] (printed as a table or JSON by `hand-daemon run`), built
//! from the finished [`ControlLoop`] by [`summary`], and the exit statuses it implies.

use std::fmt;
use std::sync::atomic::Ordering;

use serde::Serialize;
use vm_grasp::sim::NamedValues;
use vm_grasp::{Profile, JOINT_NAMES};

use crate::config::DaemonConfig;
use crate::control::ControlLoop;
use crate::ports::HandKind;
use crate::recording::RecordingSummary;
use crate::rt::RtStatus;
use crate::runtime::CommandCounts;
use crate::safety::FaultCounts;
use crate::stats::Percentiles;

/// What the shared-memory publisher did ([`crate::shm`]).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct ShmSummary {
    /// The iceoryx2 service name.
    pub service: String,
    /// Records published on it.
    pub published: u64,
    /// Records the control thread could not queue for the publisher (its tap was full).
    pub dropped: u64,
    /// Records iceoryx2 failed to send.
    pub send_errors: u64,
    /// Stale resources of dead iceoryx2 nodes (crashed processes) removed.
    pub dead_nodes_cleaned: u64,
    /// Why nothing was published (the service could not be opened), if so.
    pub error: Option<String>,
}

/// The end-of-run summary.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSummary {
    /// E.g. "object-centric medium-wrap".
    pub controller: String,
    /// The profile file.
    pub profile: String,
    /// The daemon configuration file ("defaults" if none).
    pub config: String,
    /// "sim" or "ros2".
    pub hand: &'static str,
    /// Control ticks per second.
    pub rate_hz: f64,
    /// Integration sub-steps per tick.
    pub substeps: usize,
    /// Commands are published every N-th tick.
    pub command_decimation: u32,
    /// "duration" or "signal".
    pub stopped_by: &'static str,
    /// Solver time at the last tick (s) = tick × period.
    pub solver_time_s: f64,
    /// Wall time of the loop (s).
    pub wall_time_s: f64,
    /// Ticks run.
    pub ticks: u64,
    /// Ticks that finished after the next deadline.
    pub deadline_misses: u64,
    /// Deadlines skipped after overruns longer than a period.
    pub skipped_ticks: u64,
    /// Wake-to-wake loop period (µs).
    pub period_us: Percentiles,
    /// |period − nominal| (µs).
    pub period_error_us: Percentiles,
    /// Wake-up time − deadline (µs).
    pub wake_latency_us: Percentiles,
    /// Execution time of a tick (µs).
    pub exec_us: Percentiles,
    /// Time of the controller step prepared after each tick with `[loop] precompute` (µs);
    /// `None` when it is off.
    pub prepare_us: Option<Percentiles>,
    /// Real-time scheduling granted to the control thread.
    pub realtime: RtStatus,
    /// Real-time scheduling granted to the I/O thread (and, with `--hand ros2`, the DDS
    /// threads; `[loop] io_realtime_priority`, `io_cpu`).
    pub io_realtime: RtStatus,
    /// Length of the start-up move (s), once a joint state arrived.
    pub startup_s: Option<f64>,
    /// "waiting", "start-up", "running", "releasing", "idle" (at the pre-shape, waiting for
    /// `start`), "held" (a `hold` command), "stopped" (energy bound or controller fault) or
    /// "link-lost" (no joint state for `[safety] link_lost_periods` at the end: the commands
    /// are held; `faults.link_losses` counts every loss, also those that ended).
    pub phase: &'static str,
    /// Run-time commands (ROS 2): accepted and applied, rejected (with a logged reason).
    pub runtime_commands: CommandCounts,
    /// Joint states received from the hand.
    pub states_received: u64,
    /// Outputs published by the control thread (the last is the shutdown hold).
    pub outputs_published: u64,
    /// Outputs the I/O thread sent to the hand (only the latest is sent when the control
    /// thread publishes faster than the I/O thread polls).
    pub outputs_sent: u64,
    /// Whether the last output (the shutdown hold) reached the hand.
    pub flushed: bool,
    /// The last measured posture (rad), by joint name.
    pub measured: Option<NamedValues>,
    /// The last command sent (rad; N·m in effort mode, see `actuation`), by actuator name.
    pub commanded: Option<NamedValues>,
    /// What the commands were: `"position"` (rad) or `"effort"` (N·m), the profile's
    /// `[actuation] mode`.
    pub actuation: &'static str,
    /// The virtual hand at the end (rad), by joint name.
    pub virtual_q: NamedValues,
    /// Faults seen, counted by kind.
    pub faults: FaultCounts,
    /// The controller's total energy at the end (J).
    pub energy_j: f64,
    /// What `--record` wrote (messages, dropped records, errors).
    pub recording: Option<RecordingSummary>,
    /// The shared-memory state publisher; `None` when off.
    pub shm: Option<ShmSummary>,
    /// Lines for stderr (progress, warnings, command verdicts) that were not written: the
    /// write failed (a closed pipe or terminal) or stderr was too slow and its queue full.
    pub stderr_lines_lost: u64,
    /// DDS publish calls that failed (`--hand ros2`; e.g. a reliable send window that stayed
    /// full) and command-result lines dropped because 64 waited: those commands, diagnostics
    /// or results did not go out. 0 for the simulated hand.
    pub dds_publish_failures: u64,
}

impl RunSummary {
    /// What the run lost of its outputs, if anything: the recording is incomplete (a write
    /// error such as a full disk, or records dropped), stderr lines were not written, or DDS
    /// publish calls failed (command-result lines dropped unpublished included). `hand-daemon run` then exits with [`EXIT_OUTPUT_LOST`].
    pub fn outputs_lost(&self) -> Option<String> {
        outputs_lost(self.recording.as_ref(), self.stderr_lines_lost, self.dds_publish_failures)
    }

    /// The run ended with the link to the hand lost (phase `link-lost`): `hand-daemon run`
    /// then exits with [`EXIT_LINK_LOST`].
    pub fn link_lost(&self) -> bool {
        self.phase == "link-lost"
    }
}

/// What a run lost of its outputs (see [`RunSummary::outputs_lost`]).
fn outputs_lost(recording: Option<&RecordingSummary>, stderr_lines_lost: u64, dds_publish_failures: u64) -> Option<String> {
    let mut lost = Vec::new();
    if let Some(r) = recording {
        if let Some(e) = &r.error {
            lost.push(format!("the recording is incomplete ({e}; {} records lost)", r.lost_records));
        } else if r.dropped() > 0 {
            lost.push(format!("the recording dropped {} records", r.dropped()));
        }
    }
    if stderr_lines_lost > 0 {
        lost.push(format!("{stderr_lines_lost} stderr lines were not written"));
    }
    if dds_publish_failures > 0 {
        lost.push(format!("{dds_publish_failures} DDS publish calls failed"));
    }
    (!lost.is_empty()).then(|| lost.join("; "))
}

/// Exit status of `hand-daemon run` when the run ended normally (final hold flushed, summary
/// built) but an output failed: see [`RunSummary::outputs_lost`], or the summary itself could
/// not be written to stdout.
pub const EXIT_OUTPUT_LOST: u8 = 3;

/// Exit status of `hand-daemon run` when the run ended with the link to the hand lost (no
/// joint state for `[safety] link_lost_periods`): the summary says so, the status too.
pub const EXIT_LINK_LOST: u8 = 4;

fn named(names: impl Iterator<Item = &'static str>, values: &[f64]) -> NamedValues {
    NamedValues(names.zip(values).map(|(n, v)| (n.to_string(), *v)).collect())
}

/// The summary of a finished loop.
#[allow(clippy::too_many_arguments)] // one value per summary section
pub fn summary(
    control: &ControlLoop,
    profile: &Profile,
    config: &DaemonConfig,
    hand: HandKind,
    realtime: RtStatus,
    stopped_by: &'static str,
    wall_time_s: f64,
    runtime_commands: CommandCounts,
) -> RunSummary {
    let shared = control.shared();
    let stats = &shared.stats;
    let actuator_names = || control.controller().hand().actuators().iter().map(|a| a.name);
    let phase = if control.supervisor().stopped() {
        "stopped"
    } else if control.supervisor().link_lost() {
        "link-lost"
    } else if control.held() {
        "held"
    } else {
        control.phase().name()
    };
    RunSummary {
        controller: control.controller().kind().to_string(),
        profile: profile.path.display().to_string(),
        config: config.path.as_ref().map_or_else(|| "defaults".into(), |p| p.display().to_string()),
        hand: hand.as_str(),
        rate_hz: 1.0 / profile.tick_s,
        substeps: profile.config.settings.substeps,
        command_decimation: config.control.command_decimation,
        stopped_by,
        solver_time_s: stats.time_s(),
        wall_time_s,
        ticks: stats.ticks.load(Ordering::Relaxed),
        deadline_misses: stats.misses.load(Ordering::Relaxed),
        skipped_ticks: stats.skipped.load(Ordering::Relaxed),
        period_us: stats.period.percentiles(),
        period_error_us: stats.period_error.percentiles(),
        wake_latency_us: stats.wake_latency.percentiles(),
        exec_us: stats.exec.percentiles(),
        prepare_us: config.control.precompute.then(|| stats.prepare.percentiles()),
        realtime,
        io_realtime: RtStatus::default(),
        startup_s: control.startup_s(),
        phase,
        runtime_commands,
        states_received: shared.states_received.load(Ordering::Relaxed),
        outputs_published: shared.outputs.published(),
        outputs_sent: shared.outputs_sent.load(Ordering::Relaxed),
        flushed: control
            .last_output()
            .is_some_and(|o| shared.last_sent.load(Ordering::Relaxed) == o.seq),
        measured: control.last_measured().map(|m| named(JOINT_NAMES.iter().copied(), &m.position)),
        commanded: control.last_output().map(|o| named(actuator_names(), &o.commands)),
        actuation: control.controller().actuation().as_str(),
        virtual_q: named(JOINT_NAMES.iter().copied(), &control.controller().virtual_posture()),
        faults: *control.supervisor().counts(),
        energy_j: control.controller().energy().total(),
        recording: None,
        shm: None,
        stderr_lines_lost: 0,
        dds_publish_failures: 0,
    }
}

impl RunSummary {
    /// The controller, profile, configuration, loop and real-time settings.
    fn write_setup(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "controller        {}", self.controller)?;
        writeln!(f, "profile           {}", self.profile)?;
        writeln!(f, "config            {}", self.config)?;
        writeln!(
            f,
            "loop              {} Hz × {} sub-steps, commands every {} tick(s), hand {}",
            self.rate_hz, self.substeps, self.command_decimation, self.hand
        )?;
        let describe = |s: &RtStatus| match (s.fifo_priority, s.cpu) {
            (Some(p), Some(c)) => format!("SCHED_FIFO {p}, CPU {c}"),
            (Some(p), None) => format!("SCHED_FIFO {p}, not pinned"),
            (None, Some(c)) => format!("normal priority, CPU {c}"),
            (None, None) => "normal priority, not pinned".into(),
        };
        writeln!(
            f,
            "real time         {}; I/O {}",
            describe(&self.realtime),
            describe(&self.io_realtime)
        )?;
        for note in self.realtime.notes.iter().chain(&self.io_realtime.notes) {
            writeln!(f, "                  {note}")?;
        }
        Ok(())
    }

    /// How the run stopped, its ticks and the timing percentiles.
    fn write_timing(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "stopped by        {} after {:.3} s solver time ({:.3} s wall), phase {}",
            self.stopped_by, self.solver_time_s, self.wall_time_s, self.phase
        )?;
        writeln!(
            f,
            "ticks             {} ({} deadline misses, {} skipped)",
            self.ticks, self.deadline_misses, self.skipped_ticks
        )?;
        writeln!(f, "{:<17} {:>9} {:>9} {:>9} {:>9}", "µs", "p50", "p99", "p99.9", "max")?;
        for (name, p) in [
            ("loop period", &self.period_us),
            ("period error", &self.period_error_us),
            ("wake latency", &self.wake_latency_us),
            ("execution", &self.exec_us),
        ] {
            writeln!(f, "{name:<17} {:>9.1} {:>9.1} {:>9.1} {:>9.1}", p.p50, p.p99, p.p999, p.max)?;
        }
        if let Some(p) = &self.prepare_us {
            writeln!(
                f,
                "{:<17} {:>9.1} {:>9.1} {:>9.1} {:>9.1}",
                "precompute", p.p50, p.p99, p.p999, p.max
            )?;
        }
        if let Some(s) = self.startup_s {
            writeln!(f, "start-up          {s:.3} s from the measured posture to the pre-shape")?;
        }
        Ok(())
    }

    /// Messages, faults, run-time commands, shared memory, energy and what the outputs lost.
    fn write_traffic(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "messages          {} joint states in, {} outputs published, {} sent{}",
            self.states_received,
            self.outputs_published,
            self.outputs_sent,
            if self.flushed { ", the last (shutdown hold) flushed" } else { "" }
        )?;
        let c = &self.faults;
        writeln!(
            f,
            "faults            no state {} ticks, stale {} ticks, link lost {} times, dropped messages {} (non-finite {}, missing joint {}, \
             unknown joint {}, malformed {})",
            c.no_state_ticks,
            c.stale_ticks,
            c.link_losses,
            c.input_faults(),
            c.non_finite,
            c.missing_joint,
            c.unknown_joint,
            c.malformed
        )?;
        writeln!(
            f,
            "                  energy stops {}, controller faults {}, held {} ticks, clamped {} ticks, slew-limited {} ticks",
            c.energy_stops, c.controller_faults, c.hold_ticks, c.clamped_ticks, c.slew_limited_ticks
        )?;
        writeln!(
            f,
            "run-time commands {} accepted, {} rejected",
            self.runtime_commands.accepted, self.runtime_commands.rejected
        )?;
        match &self.shm {
            Some(ShmSummary {
                service, error: Some(e), ..
            }) => writeln!(f, "shared memory     {service}: off ({e})")?,
            Some(s) => writeln!(
                f,
                "shared memory     {}: {} records published, {} dropped by the tap, {} send errors, {} dead nodes cleaned",
                s.service, s.published, s.dropped, s.send_errors, s.dead_nodes_cleaned
            )?,
            None => writeln!(f, "shared memory     off")?,
        }
        writeln!(f, "energy            {:.6} J", self.energy_j)?;
        if let Some(r) = &self.recording {
            writeln!(
                f,
                "recording         {}: {} state records, {} joint states, {} commands, {} bytes; dropped {} records, {} joint states, {} outputs{}",
                r.file,
                r.state_records,
                r.joint_states,
                r.commands,
                r.bytes,
                r.dropped_state_records,
                r.dropped_joint_states,
                r.dropped_outputs,
                r.error
                    .as_ref()
                    .map_or(String::new(), |e| format!("; ERROR {e}: {} records lost", r.lost_records))
            )?;
        }
        if self.stderr_lines_lost > 0 {
            writeln!(f, "stderr            {} lines not written", self.stderr_lines_lost)?;
        }
        if self.dds_publish_failures > 0 {
            writeln!(f, "DDS               {} publish calls failed", self.dds_publish_failures)?;
        }
        Ok(())
    }

    /// The last measured joint positions beside the last commands.
    fn write_joints(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let commanded_header = match self.actuation {
            "effort" => "cmd (N·m)",
            _ => "commanded",
        };
        writeln!(
            f,
            "\n{:<10} {:>10}   {:<10} {:>10}",
            "joint", "measured", "actuator", commanded_header
        )?;
        let empty = NamedValues::default();
        let measured = self.measured.as_ref().unwrap_or(&empty);
        let commanded = self.commanded.as_ref().unwrap_or(&empty);
        for (i, joint) in JOINT_NAMES.iter().enumerate() {
            let left = match measured.0.get(i) {
                Some((n, v)) => format!("{n:<10} {v:>10.4}"),
                None => format!("{joint:<10} {:>10}", "—"),
            };
            let right = commanded.0.get(i).map(|(n, v)| format!("{n:<10} {v:>10.4}")).unwrap_or_default();
            writeln!(f, "{left}   {right}")?;
        }
        Ok(())
    }
}

impl fmt::Display for RunSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.write_setup(f)?;
        self.write_timing(f)?;
        self.write_traffic(f)?;
        self.write_joints(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::control_loop::tests::{profile, Rig};
    use crate::control::Phase;

    #[test]
    fn failed_dds_publishes_are_outputs_lost() {
        assert_eq!(outputs_lost(None, 0, 0), None);
        let lost = outputs_lost(None, 2, 3).expect("something was lost");
        assert!(lost.contains("2 stderr lines were not written"), "{lost}");
        assert!(lost.contains("3 DDS publish calls failed"), "{lost}");
    }

    /// A profile switch swaps the controller without a command jump, runs the start-up to the
    /// new pre-shape and then the new grasp; the old controller goes back to the command thread.
    #[test]
    fn switching_profile_swaps_the_controller_smoothly() {
        let mut rig = Rig::new("object-centric_medium-wrap");
        rig.run(80);
        let path = vm_grasp::project_path("configs/hand-centric_power-sphere.toml");
        let c = crate::ros::commands::parse_profile(path.to_str().unwrap()).unwrap();
        rig.send(c).unwrap();
        rig.run(1);
        assert_eq!(rig.ctl.controller().kind().to_string(), "hand-centric power-sphere");
        assert!(matches!(rig.ctl.phase(), Phase::StartUp { .. }));
        rig.run(200);
        assert!(matches!(rig.ctl.phase(), Phase::Running { .. }));
        assert_eq!(rig.handler.mailboxes().retired.len(), 1, "the old controller is back");
        rig.handler.collect();
        assert!(rig.handler.mailboxes().retired.is_empty());
        let summary = summary(
            &rig.ctl,
            &profile("object-centric_medium-wrap"),
            &DaemonConfig::default(),
            HandKind::Sim,
            Default::default(),
            "duration",
            1.0,
            rig.handler.counts(),
        );
        assert_eq!(summary.controller, "hand-centric power-sphere");
        assert_eq!(summary.runtime_commands.accepted, 1);
    }
}
