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

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use vm_grasp::{Profile, N_JOINTS};

use crate::config::DaemonConfig;
use crate::control::{io_loop_tapped, poll_timeout, ControlLoop, Shared};
use crate::io::HandPort;
use crate::recording::{Recorder, RecordingSetup};
use crate::rt::{self, RtStatus};
use crate::runtime::{CommandCounts, CommandHandler, Mailboxes};
use crate::sim_hand::{SimHand, SimPort};
use crate::summary::{summary, HandKind, RunSummary, ShmSummary};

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
