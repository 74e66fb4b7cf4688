//! `hand-daemon run`: the threads, the progress report and the summary ([`crate::summary`]).
//!
//! Threads: **control** ([`ControlLoop::run`], SCHED_FIFO and pinned when permitted), **I/O**
//! ([`crate::control::io_loop()`] over a [`crate::io::HandPort`] from [`ports::open`]: the built-in
//! simulated hand or the ROS 2 port), and the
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
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use vm_grasp::Profile;

use crate::config::DaemonConfig;
use crate::control::{io_loop_tapped, poll_timeout, ControlLoop, Shared};
use crate::error::{Error, Result};
use crate::ports::{self, HandKind, OpenPort};
use crate::recording::{Recorder, RecordingSetup};
use crate::ros::{CommandQueue, ResultSender, StatsHandle};
use crate::rt::{self, RtStatus};
use crate::runtime::{CommandCounts, CommandHandler, Mailboxes};
use crate::summary::{summary, RunSummary, ShmSummary};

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

/// Loads the configuration and the profile and applies the loop's rate and sub-steps to the
/// profile (tick_s = 1 / rate, dt = tick / substeps).
pub fn load(request: &RunRequest) -> Result<(DaemonConfig, Profile)> {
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
        .map_err(|e| Error::config(format!("{e} (from the command line or the configuration)")))?;
    let mut profile = Profile::load(&request.profile)?;
    crate::config::apply_timing(&mut profile, &config);
    Ok((config, profile))
}

/// `hand-daemon run`: [`run`] until the duration or SIGINT/SIGTERM/SIGHUP, then the summary as
/// JSON or a table; a lost link or lost outputs set the exit status
/// ([`crate::summary::EXIT_LINK_LOST`] before [`crate::summary::EXIT_OUTPUT_LOST`]).
pub fn cli(request: &RunRequest, json: bool) -> Result<super::Printed> {
    let summary = run(request, rt::install_stop_signals())?;
    let ending = if summary.link_lost() {
        let why = "the link to the hand was lost: no joint state at the end of the run".to_owned();
        Some((crate::summary::EXIT_LINK_LOST, why))
    } else {
        summary
            .outputs_lost()
            .map(|what| (crate::summary::EXIT_OUTPUT_LOST, format!("outputs lost: {what}")))
    };
    Ok(super::Printed {
        text: super::summary_text(&summary, json),
        ending,
    })
}

/// Runs the daemon until the `--duration` ticks are done or `stop` is set; returns the summary.
/// Build (the loop through [`ControlLoop::from_profile`], the port, the recorder, shared
/// memory, the command thread), start the I/O and control threads, report progress until the
/// control thread ends, then stop the others in order and sum up.
pub fn run(request: &RunRequest, stop: &AtomicBool) -> Result<RunSummary> {
    let (config, profile) = load(request)?;
    if request.hand == HandKind::Ros2 {
        // Position profiles go out in position styles, effort profiles in effort styles.
        let style = ports::ros2_config(&config)?.command_style;
        let why = format!("ros2.command_style = \"{}\"", style.as_str());
        profile.require_actuation(style.actuation(), &why)?;
    }
    let period_s = profile.tick_s;
    let shared = Arc::new(Shared::default());
    let mut control = ControlLoop::from_profile(&profile, &config, shared.clone())?;
    let io_priority = (config.control.io_realtime_priority > 0).then_some(config.control.io_realtime_priority);
    let OpenPort {
        port,
        commands,
        dds_realtime,
    } = ports::open(request.hand, &config, control.controller(), period_s, io_priority)?;
    control.set_output_waker(port.output_waker());
    let recorder = start_recorder(request, &config, &profile, &mut control)?;
    let io_tap = recorder.as_ref().map(|r| r.io_tap());
    let shm = start_shm(&config, &mut control, period_s)?;
    let command_stop = Arc::new(AtomicBool::new(false));
    let command_thread = match commands {
        Some(commands) => Some(CommandThread::for_loop(
            commands,
            &mut control,
            &profile,
            &config,
            command_stop.clone(),
        )?),
        None => None,
    };
    let low_latency = config.control.low_latency.then(rt::LowLatency::request);
    let max_ticks = request.duration_s.map(|d| ((d / period_s).round() as u64).max(1));
    let control_stop = Arc::new(AtomicBool::new(false));
    let started = Instant::now();

    let io = {
        let shared = shared.clone();
        let mut port = port;
        let io_cpu = config.control.io_cpu;
        spawn("hand-io", "I/O", move || {
            let status = rt::make_current_thread_realtime(io_priority, io_cpu);
            io_loop_tapped(port.as_mut(), &shared, poll_timeout(period_s), io_tap.as_deref());
            status
        })?
    };
    let control_thread = spawn_control(control, &config, control_stop.clone(), max_ticks)?;

    let mut stopped_by = watch_progress(request, stop, &control_thread, &control_stop, &shared, started);
    let (control, mut realtime) = control_thread.join().map_err(|_| Error::Panicked("control"))?;
    if let Some(l) = &low_latency {
        realtime.notes.extend(l.notes.iter().cloned());
    }
    drop(low_latency);
    let wall_time_s = started.elapsed().as_secs_f64();
    let shm = shm.map(|s| s.finish());
    command_stop.store(true, Ordering::Relaxed);
    let (runtime_commands, dds_publish_failures, applied) = match command_thread {
        Some(thread) => thread.finish()?,
        None => (CommandCounts::default(), 0, 0),
    };
    shared.io_stop.store(true, Ordering::Release);
    let mut io_realtime = io.join().map_err(|_| Error::Panicked("I/O"))?;
    io_realtime
        .notes
        .extend(dds_realtime.notes.into_iter().map(|n| format!("DDS threads: {n}")));
    if stop.load(Ordering::Relaxed) {
        stopped_by = "signal";
    }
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

/// With `--record`: the recorder, fed by a tap on `control` (and, later, the I/O thread's).
fn start_recorder(request: &RunRequest, config: &DaemonConfig, profile: &Profile, control: &mut ControlLoop) -> Result<Option<Recorder>> {
    let Some(path) = &request.record else { return Ok(None) };
    let recorder = Recorder::start(recording_setup(request, path, config, profile, control.controller().hand())?)?;
    control.add_tap(recorder.record_tap())?;
    Ok(Some(recorder))
}

/// The `hand-control` thread: real-time when permitted (`[loop] realtime_priority`, `cpu`),
/// runs `control` until `stop` or `max_ticks`, gives it back with the scheduling it got.
fn spawn_control(
    mut control: ControlLoop,
    config: &DaemonConfig,
    stop: Arc<AtomicBool>,
    max_ticks: Option<u64>,
) -> Result<JoinHandle<(ControlLoop, RtStatus)>> {
    let priority = (config.control.realtime_priority > 0).then_some(config.control.realtime_priority);
    let cpu = config.control.cpu;
    spawn("hand-control", "control", move || {
        let status = rt::make_current_thread_realtime(priority, cpu);
        control.run(&stop, max_ticks);
        (control, status)
    })
}

/// Starts a named thread; `what` names it in the error.
fn spawn<T: Send + 'static>(name: &str, what: &'static str, f: impl FnOnce() -> T + Send + 'static) -> Result<JoinHandle<T>> {
    std::thread::Builder::new()
        .name(name.into())
        .spawn(f)
        .map_err(|source| Error::Spawn { what, source })
}

/// The calling thread while the control thread runs: turns `stop` into the control thread's
/// stop and prints a progress line once a second (`--quiet` off). Returns what stopped the
/// run so far ("duration" or "signal").
fn watch_progress(
    request: &RunRequest,
    stop: &AtomicBool,
    control_thread: &JoinHandle<(ControlLoop, RtStatus)>,
    control_stop: &AtomicBool,
    shared: &Shared,
    started: Instant,
) -> &'static str {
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
    stopped_by
}

/// The `hand-commands` thread (`--hand ros2`): takes the run-time commands the port parsed,
/// prepares them ([`CommandHandler::handle`]), logs and publishes each verdict.
struct CommandThread {
    thread: JoinHandle<()>,
    counts: Arc<Mutex<CommandCounts>>,
    port_stats: StatsHandle,
    mail: Arc<Mailboxes>,
}

impl CommandThread {
    /// The command thread for the port's run-time `commands`, handing them to `control`
    /// through new mailboxes (a [`CommandHandler`] for `profile` and `config`).
    fn for_loop(
        (queue, results, port_stats): (CommandQueue, ResultSender, StatsHandle),
        control: &mut ControlLoop,
        profile: &Profile,
        config: &DaemonConfig,
        stop: Arc<AtomicBool>,
    ) -> Result<CommandThread> {
        let mail = Arc::new(Mailboxes::default());
        control.set_mailboxes(Some(mail.clone()));
        let handler = CommandHandler::new(profile.clone(), config.clone(), mail.clone())?;
        CommandThread::start(handler, queue, results, port_stats, mail, stop)
    }

    fn start(
        mut handler: CommandHandler,
        queue: CommandQueue,
        results: ResultSender,
        port_stats: StatsHandle,
        mail: Arc<Mailboxes>,
        stop: Arc<AtomicBool>,
    ) -> Result<CommandThread> {
        let counts = Arc::new(Mutex::new(CommandCounts::default()));
        let thread_counts = counts.clone();
        let thread = spawn("hand-commands", "command", move || {
            while !stop.load(Ordering::Relaxed) {
                handler.collect();
                let Some(command) = queue.wait_command(Duration::from_millis(20)) else {
                    continue;
                };
                let line = match handler.handle(command) {
                    Ok(line) => line,
                    Err(rejected) => rejected.to_string(),
                };
                if let Ok(mut c) = thread_counts.lock() {
                    *c = handler.counts();
                }
                crate::console::warn(format_args!("command: {line}"));
                results.send(line);
            }
            handler.collect();
        })?;
        Ok(CommandThread {
            thread,
            counts,
            port_stats,
            mail,
        })
    }

    /// Waits (at most [`COMMAND_THREAD_GRACE`]) for the stopped thread; returns the command
    /// counts (the port's rejections included), the port's failed publishes and the commands
    /// the control loop applied.
    fn finish(self) -> Result<(CommandCounts, u64, u64)> {
        // The command thread reads profile files, bounded in time by
        // `vm_core::text_file::READ_TIME_LIMIT`; a read stuck in the kernel (a hung network
        // file system) must not hold up the end of the run: it is left behind.
        let deadline = Instant::now() + COMMAND_THREAD_GRACE;
        while !self.thread.is_finished() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(5));
        }
        if self.thread.is_finished() {
            self.thread.join().map_err(|_| Error::Panicked("command"))?;
        } else {
            crate::console::warn(format_args!(
                "the command thread did not stop within {} s (a run-time command is still being read); left behind",
                COMMAND_THREAD_GRACE.as_secs_f64()
            ));
        }
        let mut counts = self.counts.lock().map(|c| *c).unwrap_or_default();
        let port = self.port_stats.stats();
        counts.rejected += port.commands_rejected;
        Ok((counts, port.publish_failures, self.mail.applied.load(Ordering::Relaxed)))
    }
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
fn start_shm(config: &DaemonConfig, control: &mut ControlLoop, period_s: f64) -> Result<Option<ShmRun>> {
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
) -> Result<RecordingSetup> {
    let profile_text = Profile::read_text(&request.profile)?;
    let config_text = toml::to_string(config).map_err(|e| Error::config(format!("cannot serialise the daemon configuration: {e}")))?;
    let ros = ports::ros2_config(config).unwrap_or_default();
    Ok(RecordingSetup {
        path: path.to_owned(),
        profile_path: request.profile.display().to_string(),
        profile_text,
        config_path: config.path.as_ref().map_or_else(|| "defaults".into(), |p| p.display().to_string()),
        config_text,
        joint_states_topic: ros.joint_states_topic,
        virtual_joint_states_topic: ros.virtual_joint_states_topic,
        controller: profile.kind.to_string(),
        actuation: profile.actuation(),
        hand: request.hand.as_str().into(),
        rate_hz: 1.0 / profile.tick_s,
        substeps: profile.config.settings.substeps,
        command_decimation: config.control.command_decimation,
        actuator_names: hand.actuators().iter().map(|a| a.name.to_string()).collect(),
        publisher_qos: ros.publisher_qos,
    })
}
