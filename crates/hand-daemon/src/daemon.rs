//! `hand-daemon run`: the threads, the progress report and the summary.
//!
//! Threads: **control** ([`ControlLoop::run`], SCHED_FIFO and pinned when permitted), **I/O**
//! ([`io_loop`] over a [`HandPort`]: the built-in [`SimPort`] or the ROS 2 port), and the
//! calling thread, which prints progress once a second and waits for the end (the tick count
//! of `--duration`, or `stop` — SIGINT/SIGTERM in the binary). At the end the control thread
//! publishes a final hold, the I/O thread flushes it, and the summary is built.
//!
//! With `--hand ros2` there is a fourth thread, **commands**: it takes the run-time commands
//! the ROS port parsed, prepares them ([`CommandHandler`]: controllers for profile switches
//! are built there, objects checked there) and hands them to the control thread through
//! lock-free rings; each verdict is logged on stderr and published on the command-result
//! topic. The port's waker is the control loop's output waker, so each new output is sent
//! at once.

use std::fmt;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde::Serialize;
use vm_grasp::sim::NamedValues;
use vm_grasp::{Profile, JOINT_NAMES, N_JOINTS};

use crate::config::DaemonConfig;
use crate::control::{io_loop_tapped, poll_timeout, ControlLoop, Phase, Shared};
use crate::io::HandPort;
use crate::recording::{Recorder, RecordingSetup, RecordingSummary};
use crate::rt::{self, RtStatus};
use crate::runtime::{CommandCounts, CommandHandler, Mailboxes};
use crate::safety::FaultCounts;
use crate::sim_hand::{SimHand, SimPort};
use crate::stats::Percentiles;

/// Which hand the daemon drives.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum HandKind {
    /// The built-in simulated hand (in process).
    #[default]
    Sim,
    /// A hand on ROS 2 DDS (the Shadow driver, ros2_control, or `hand-daemon fake-hand`).
    Ros2,
}

impl HandKind {
    /// The CLI spelling.
    pub fn as_str(&self) -> &'static str {
        match self {
            HandKind::Sim => "sim",
            HandKind::Ros2 => "ros2",
        }
    }
}

/// What `hand-daemon run` was asked to do.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunRequest {
    /// The grasp profile.
    pub profile: PathBuf,
    /// The hand backend.
    pub hand: HandKind,
    /// The daemon configuration; `None` = `configs/daemon.toml` (defaults if it is missing).
    pub config: Option<PathBuf>,
    /// Run this long (s of ticks); `None` = until `stop`.
    pub duration_s: Option<f64>,
    /// Overrides `[loop] rate_hz`.
    pub rate_hz: Option<f64>,
    /// Overrides `[loop] substeps`.
    pub substeps: Option<usize>,
    /// Print a progress line on stderr every second.
    pub progress: bool,
    /// Record an MCAP file ([`crate::recording`]).
    pub record: Option<PathBuf>,
    /// Overrides `[shm] service`.
    pub shm_service: Option<String>,
    /// Do not publish in shared memory (overrides `[shm] enabled`).
    pub no_shm: bool,
}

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
    /// The last command sent (rad), by actuator name.
    pub commanded: Option<NamedValues>,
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
    /// full): those commands or diagnostics did not go out. 0 for the simulated hand.
    pub dds_publish_failures: u64,
}

impl RunSummary {
    /// What the run lost of its outputs, if anything: the recording is incomplete (a write
    /// error such as a full disk, or records dropped), stderr lines were not written, or DDS
    /// publish calls failed. `hand-daemon run` then exits with [`EXIT_OUTPUT_LOST`].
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

/// How long the end of a run waits for the command thread (s): longer than a bounded profile
/// read ([`vm_core::text_file::READ_TIME_LIMIT`]) plus building its controller.
pub const COMMAND_THREAD_GRACE: Duration = Duration::from_secs(4);

/// Builds the hand port for `kind`.
pub fn open_port(
    kind: HandKind,
    config: &DaemonConfig,
    hand: &vm_grasp::ShadowHand,
    controller: &vm_grasp::Controller,
    period_s: f64,
) -> Result<Box<dyn HandPort>, String> {
    match kind {
        HandKind::Sim => Ok(Box::new(sim_port(config, hand, controller, period_s)?)),
        HandKind::Ros2 => open_ros2_port(config, hand),
    }
}

/// The ROS 2 DDS port from `[ros2]` ([`crate::ros::open_port`]).
fn open_ros2_port(config: &DaemonConfig, hand: &vm_grasp::ShadowHand) -> Result<Box<dyn HandPort>, String> {
    let ros = ros2_config(config)?;
    crate::ros::open_port(&ros, hand).map_err(|e| format!("--hand ros2: {e}"))
}

fn ros2_config(config: &DaemonConfig) -> Result<crate::ros::RosConfig, String> {
    let ros: crate::ros::RosConfig = toml::Value::Table(config.ros2.clone())
        .try_into()
        .map_err(|e: toml::de::Error| format!("[ros2]: {e}"))?;
    ros.validate().map_err(|e| e.to_string())?;
    Ok(ros)
}

/// The built-in simulated hand for a controller: open (all joints 0, the Shadow hand's rest),
/// publishing at `[sim] rate_hz` (default: the control rate), with the controller's object as
/// an obstacle when `[sim] obstacle` is set and the controller models one; the object is put
/// into the hand at the end of the start-up ([`SimPort::obstacle_after_startup`]).
pub fn sim_port(
    config: &DaemonConfig,
    hand: &vm_grasp::ShadowHand,
    controller: &vm_grasp::Controller,
    period_s: f64,
) -> Result<SimPort, String> {
    let mut sim = SimHand::new(hand, [0.0; N_JOINTS], config.sim.hand());
    if config.sim.obstacle {
        if let Some((spec, pose)) = controller.object() {
            sim = sim.with_obstacle(spec, pose).map_err(|e| e.to_string())?;
        }
    }
    Ok(SimPort::new(sim, config.sim.rate_hz.unwrap_or(1.0 / period_s)).obstacle_after_startup())
}

/// Loads the configuration and the profile and applies the loop's rate and sub-steps to the
/// profile (tick_s = 1 / rate, dt = tick / substeps).
pub fn load(request: &RunRequest) -> Result<(DaemonConfig, Profile), String> {
    let mut config = match &request.config {
        Some(path) => DaemonConfig::load(path)?,
        None => DaemonConfig::load_default()?,
    };
    if request.rate_hz.is_some() {
        config.control.rate_hz = request.rate_hz;
    }
    if request.substeps.is_some() {
        config.control.substeps = request.substeps;
    }
    if let Some(service) = &request.shm_service {
        config.shm.service = service.clone();
    }
    if request.no_shm {
        config.shm.enabled = false;
    }
    config
        .validate()
        .map_err(|e| format!("{e} (from the command line or the configuration)"))?;
    let mut profile = Profile::load(&request.profile).map_err(|e| e.to_string())?;
    crate::config::apply_timing(&mut profile, &config);
    Ok((config, profile))
}

/// Runs the daemon until the `--duration` ticks are done or `stop` is set; returns the summary.
pub fn run(request: &RunRequest, stop: &AtomicBool) -> Result<RunSummary, String> {
    let (config, profile) = load(request)?;
    let hand = profile.hand().map_err(|e| e.to_string())?;
    let controller = profile.controller(&hand).map_err(|e| e.to_string())?;
    let period_s = profile.tick_s;
    let mut commands = None;
    let io_priority = (config.control.io_realtime_priority > 0).then_some(config.control.io_realtime_priority);
    let mut dds_realtime = RtStatus::default();
    let port: Box<dyn HandPort> = match request.hand {
        HandKind::Sim => open_port(request.hand, &config, &hand, &controller, period_s)?,
        HandKind::Ros2 => {
            let ros = ros2_config(&config)?;
            // Opened at the I/O priority and CPU so that RustDDS's threads inherit them.
            let (opened, status) =
                rt::with_inherited_scheduling(io_priority, config.control.io_cpu, || crate::ros::RosPort::open(&ros, &hand));
            dds_realtime = status;
            let mut port = opened.map_err(|e| format!("--hand ros2: {e}"))?;
            let (queue, results) = port.command_queue_with_results().expect("a new port has its queue");
            commands = Some((queue, results, port.stats_handle()));
            Box::new(port)
        }
    };
    let shared = Arc::new(Shared::default());
    let mut control = ControlLoop::new(
        controller,
        &profile.config.disabled,
        config.safety,
        period_s,
        config.control.command_decimation,
        shared.clone(),
    )
    .map_err(|e| e.to_string())?;
    control.set_spin_us(config.control.spin_us);
    control.set_trigger(config.control.trigger);
    control.set_precompute(config.control.precompute);
    control.set_start_on_command(config.control.start_on_command);
    control.set_output_waker(port.output_waker());
    let recorder = match &request.record {
        Some(path) => {
            let recorder = Recorder::start(recording_setup(request, path, &config, &profile, &hand)?)?;
            control.add_tap(recorder.record_tap())?;
            Some(recorder)
        }
        None => None,
    };
    let io_tap = recorder.as_ref().map(|r| r.io_tap());
    let mut mailboxes = None;
    let shm = start_shm(&config, &mut control, period_s)?;
    let command_stop = Arc::new(AtomicBool::new(false));
    let command_thread = match commands {
        Some((queue, results, port_stats)) => {
            let mail = Arc::new(Mailboxes::default());
            mailboxes = Some(mail.clone());
            control.set_mailboxes(Some(mail.clone()));
            let mut handler = CommandHandler::new(profile.clone(), config.clone(), mail)?;
            let command_stop = command_stop.clone();
            let counts = Arc::new(std::sync::Mutex::new(CommandCounts::default()));
            let thread_counts = counts.clone();
            let thread = std::thread::Builder::new()
                .name("hand-commands".into())
                .spawn(move || {
                    while !command_stop.load(Ordering::Relaxed) {
                        handler.collect();
                        let Some(command) = queue.wait_command(Duration::from_millis(20)) else {
                            continue;
                        };
                        let line = match handler.handle(command) {
                            Ok(line) | Err(line) => line,
                        };
                        if let Ok(mut c) = thread_counts.lock() {
                            *c = handler.counts();
                        }
                        crate::console::warn(format_args!("command: {line}"));
                        results.send(line);
                    }
                    handler.collect();
                })
                .map_err(|e| format!("cannot start the command thread: {e}"))?;
            Some((thread, counts, port_stats))
        }
        None => None,
    };
    let low_latency = config.control.low_latency.then(rt::LowLatency::request);
    let max_ticks = request.duration_s.map(|d| ((d / period_s).round() as u64).max(1));
    let control_stop = Arc::new(AtomicBool::new(false));
    let started = Instant::now();

    let io_cpu = config.control.io_cpu;
    let io = {
        let shared = shared.clone();
        let mut port = port;
        std::thread::Builder::new()
            .name("hand-io".into())
            .spawn(move || {
                let status = rt::make_current_thread_realtime(io_priority, io_cpu);
                io_loop_tapped(port.as_mut(), &shared, poll_timeout(period_s), io_tap.as_deref());
                status
            })
            .map_err(|e| format!("cannot start the I/O thread: {e}"))?
    };
    let priority = (config.control.realtime_priority > 0).then_some(config.control.realtime_priority);
    let cpu = config.control.cpu;
    let control_thread = {
        let control_stop = control_stop.clone();
        std::thread::Builder::new()
            .name("hand-control".into())
            .spawn(move || {
                let status = rt::make_current_thread_realtime(priority, cpu);
                control.run(&control_stop, max_ticks);
                (control, status)
            })
            .map_err(|e| format!("cannot start the control thread: {e}"))?
    };

    let mut stopped_by = "duration";
    let mut next_report = 1.0;
    while !control_thread.is_finished() {
        std::thread::sleep(Duration::from_millis(20));
        if stop.load(Ordering::Relaxed) && !control_stop.load(Ordering::Relaxed) {
            stopped_by = "signal";
            control_stop.store(true, Ordering::Relaxed);
        }
        if request.progress && started.elapsed().as_secs_f64() >= next_report {
            next_report += 1.0;
            let s = &shared.stats;
            // Queued, never blocking: a closed or stalled stderr cannot stop this thread.
            crate::console::line(format_args!(
                "t = {:7.2} s  ticks {:>8}  misses {:>5}  p99 exec {:8.1} µs{}",
                s.time_s(),
                s.ticks.load(Ordering::Relaxed),
                s.misses.load(Ordering::Relaxed),
                s.exec.quantile(0.99) as f64 * 1e-3,
                if shared.link_lost.load(Ordering::Relaxed) {
                    "  LINK LOST: no joint state from the hand, holding"
                } else {
                    ""
                }
            ));
        }
    }
    let (control, mut realtime) = control_thread.join().map_err(|_| "the control thread panicked".to_string())?;
    if let Some(l) = &low_latency {
        realtime.notes.extend(l.notes.iter().cloned());
    }
    drop(low_latency);
    let wall_time_s = started.elapsed().as_secs_f64();
    let shm = shm.map(|s| s.finish());
    command_stop.store(true, Ordering::Relaxed);
    let (runtime_commands, dds_publish_failures) = match command_thread {
        Some((thread, counts, port_stats)) => {
            // The command thread reads profile files, bounded in time by
            // `vm_core::text_file::READ_TIME_LIMIT`; a read stuck in the kernel (a hung network
            // file system) must not hold up the end of the run: it is left behind.
            let deadline = Instant::now() + COMMAND_THREAD_GRACE;
            while !thread.is_finished() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(5));
            }
            if thread.is_finished() {
                thread.join().map_err(|_| "the command thread panicked".to_string())?;
            } else {
                crate::console::warn(format_args!(
                    "the command thread did not stop within {} s (a run-time command is still being read); left behind",
                    COMMAND_THREAD_GRACE.as_secs_f64()
                ));
            }
            let mut counts = counts.lock().map(|c| *c).unwrap_or_default();
            let port = port_stats.stats();
            counts.rejected += port.commands_rejected;
            (counts, port.publish_failures)
        }
        None => (CommandCounts::default(), 0),
    };
    shared.io_stop.store(true, Ordering::Release);
    let mut io_realtime = io.join().map_err(|_| "the I/O thread panicked".to_string())?;
    io_realtime
        .notes
        .extend(dds_realtime.notes.into_iter().map(|n| format!("DDS threads: {n}")));
    if stop.load(Ordering::Relaxed) {
        stopped_by = "signal";
    }
    let applied = mailboxes.map_or(0, |m| m.applied.load(Ordering::Relaxed));
    let recording = recorder.map(|r| r.finish(applied));
    let mut summary = summary(
        &control,
        &profile,
        &config,
        request.hand,
        realtime,
        stopped_by,
        wall_time_s,
        runtime_commands,
    );
    summary.recording = recording;
    summary.shm = shm;
    summary.dds_publish_failures = dds_publish_failures;
    summary.io_realtime = io_realtime;
    // What stderr lost, once what is queued is out (bounded: a stalled stderr counts as lost).
    crate::console::flush(Duration::from_secs(1));
    summary.stderr_lines_lost = crate::console::lines_lost();
    Ok(summary)
}

/// The shared-memory publisher of a run and the tap that feeds it (or why it is off).
struct ShmRun {
    service: String,
    #[cfg(feature = "shm")]
    publisher: Option<(crate::shm::ShmPublisher, Arc<crate::state_record::Tap>)>,
    error: Option<String>,
}

impl ShmRun {
    /// Stops the publisher (after the control thread) and counts.
    fn finish(self) -> ShmSummary {
        #[cfg_attr(not(feature = "shm"), allow(unused_mut))]
        let mut summary = ShmSummary {
            service: self.service,
            error: self.error,
            ..ShmSummary::default()
        };
        #[cfg(feature = "shm")]
        if let Some((publisher, tap)) = self.publisher {
            let stats = publisher.stop();
            summary.published = stats.published;
            summary.dropped = tap.dropped();
            summary.send_errors = stats.send_errors;
            summary.dead_nodes_cleaned = stats.dead_nodes_cleaned;
        }
        summary
    }
}

/// Records the tap between the control thread and the shared-memory publisher holds: one
/// second of ticks, at least 1024.
pub fn shm_tap_capacity(period_s: f64) -> usize {
    ((1.0 / period_s).ceil() as usize).max(1024)
}

/// Starts the shared-memory publisher when `[shm] enabled` (and the `shm` feature is built).
/// A service that cannot be opened (e.g. another daemon publishes on that name) does not stop
/// the daemon: it runs without shared memory, says so on stderr and in the summary.
#[cfg_attr(not(feature = "shm"), allow(unused_variables))]
fn start_shm(config: &DaemonConfig, control: &mut ControlLoop, period_s: f64) -> Result<Option<ShmRun>, String> {
    if !config.shm.enabled {
        return Ok(None);
    }
    let service = config.shm.service.clone();
    #[cfg(feature = "shm")]
    {
        let tap = Arc::new(crate::state_record::Tap::new(shm_tap_capacity(period_s)));
        match crate::shm::ShmPublisher::start(&service, tap.clone(), crate::shm::poll_interval(period_s)) {
            Ok(publisher) => {
                control.add_tap(tap.clone())?;
                Ok(Some(ShmRun {
                    service,
                    publisher: Some((publisher, tap)),
                    error: None,
                }))
            }
            Err(e) => {
                crate::console::warn(format_args!(
                    "shared memory off: {e} (choose another name with --shm-service NAME, or --no-shm)"
                ));
                Ok(Some(ShmRun {
                    service,
                    publisher: None,
                    error: Some(e.to_string()),
                }))
            }
        }
    }
    #[cfg(not(feature = "shm"))]
    {
        let error = "built without the shm feature".to_string();
        crate::console::warn(format_args!("shared memory off: {error}"));
        Ok(Some(ShmRun {
            service,
            error: Some(error),
        }))
    }
}

/// What the recorder writes up front: the profile's text, the effective configuration (with
/// the command-line overrides) as TOML, topics and loop settings.
fn recording_setup(
    request: &RunRequest,
    path: &std::path::Path,
    config: &DaemonConfig,
    profile: &Profile,
    hand: &vm_grasp::ShadowHand,
) -> Result<RecordingSetup, String> {
    let profile_text = Profile::read_text(&request.profile).map_err(|e| e.to_string())?;
    let config_text = toml::to_string(config).map_err(|e| format!("cannot serialise the daemon configuration: {e}"))?;
    let ros = ros2_config(config).unwrap_or_default();
    Ok(RecordingSetup {
        path: path.to_owned(),
        profile_path: request.profile.display().to_string(),
        profile_text,
        config_path: config.path.as_ref().map_or_else(|| "defaults".into(), |p| p.display().to_string()),
        config_text,
        joint_states_topic: ros.joint_states_topic,
        virtual_joint_states_topic: ros.virtual_joint_states_topic,
        controller: profile.kind.to_string(),
        hand: request.hand.as_str().into(),
        rate_hz: 1.0 / profile.tick_s,
        substeps: profile.config.settings.substeps,
        command_decimation: config.control.command_decimation,
        actuator_names: hand.actuators().iter().map(|a| a.name.to_string()).collect(),
        publisher_qos: ros.publisher_qos,
    })
}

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
        match control.phase() {
            Phase::Waiting => "waiting",
            Phase::StartUp { .. } => "start-up",
            Phase::Running { .. } => "running",
            Phase::Releasing { .. } => "releasing",
            Phase::Idle => "idle",
        }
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
        virtual_q: named(JOINT_NAMES.iter().copied(), &control.controller().virtual_posture()),
        faults: *control.supervisor().counts(),
        energy_j: control.controller().energy().total(),
        recording: None,
        shm: None,
        stderr_lines_lost: 0,
        dds_publish_failures: 0,
    }
}

impl fmt::Display for RunSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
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
        writeln!(f, "\n{:<10} {:>10}   {:<10} {:>10}", "joint", "measured", "actuator", "commanded")?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_dds_publishes_are_outputs_lost() {
        assert_eq!(outputs_lost(None, 0, 0), None);
        let lost = outputs_lost(None, 2, 3).expect("something was lost");
        assert!(lost.contains("2 stderr lines were not written"), "{lost}");
        assert!(lost.contains("3 DDS publish calls failed"), "{lost}");
    }
}
