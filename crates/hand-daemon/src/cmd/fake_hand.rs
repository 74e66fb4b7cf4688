//! `hand-daemon fake-hand`: a separate process that is the Shadow hand on DDS.
//!
//! It drives the built-in simulated hand ([`SimHand`]) with whatever commands arrive, in the
//! command styles of [`crate::ros::CommandStyle`] it listens to (by default the three position
//! styles; `--effort`: the two effort styles, and the hand is then torque-driven), and
//! publishes `/joint_states` (`sensor_msgs/JointState`) at 125 Hz on an absolute schedule,
//! with the 24 joints in the Shadow driver's (non-anatomical) order [`DRIVER_JOINT_ORDER`]:
//! position, velocity and effort (position styles: a pseudo effort, [`PSEUDO_EFFORT_GAIN`] ×
//! tracking error; effort styles: the torque applied). Until the first command it holds its
//! initial posture (effort: 0 N·m).
//!
//! Latency: after each joint-state publication, the first complete command that arrives
//! before the next publication (all 20 topics in the `shadow` style; one message otherwise)
//! gives one sample of "joint state published → command received". Against a daemon that
//! answers each joint state at once this is the round trip through DDS and the controller;
//! against a fixed-rate loop it also contains the loop's phase.

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use serde::Serialize;
use vm_grasp::sim::NamedValues;
use vm_grasp::{ShadowHand, JOINT_NAMES, N_JOINTS};

use crate::ros::hand_side::HandSide;
pub use crate::ros::hand_side::{StyleCounts, DRIVER_JOINT_ORDER};
use crate::ros::{CommandStyle, RosConfig, RosError};
use crate::sim_hand::{SimHand, SimHandParams};

/// The published effort is this gain (N·m/rad) times the joint's tracking error (target − q).
pub const PSEUDO_EFFORT_GAIN: f64 = 0.5;

/// What `hand-daemon fake-hand` was asked to do.
#[derive(Clone, Debug)]
pub struct FakeHandOptions {
    /// Domain, topic names and QoS (`[ros2]` of the daemon config).
    pub config: RosConfig,
    /// Stop after this many seconds (`None`: until SIGINT/SIGTERM).
    pub duration_s: Option<f64>,
    /// Joint-state rate (Hz).
    pub rate_hz: f64,
    /// The command styles to listen to.
    pub styles: Vec<CommandStyle>,
    /// The simulated hand.
    pub sim: SimHandParams,
    /// Initial joint positions (rad, [`JOINT_NAMES`] order).
    pub initial: [f64; N_JOINTS],
}

impl Default for FakeHandOptions {
    fn default() -> Self {
        FakeHandOptions {
            config: RosConfig::default(),
            duration_s: None,
            rate_hz: 125.0,
            styles: CommandStyle::ALL
                .into_iter()
                .filter(|s| s.actuation() == vm_grasp::Actuation::Position)
                .collect(),
            sim: SimHandParams::default(),
            initial: [0.0; N_JOINTS],
        }
    }
}

/// Latency percentiles (µs).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct LatencyStats {
    /// Samples.
    pub count: usize,
    /// Median (µs).
    pub p50_us: f64,
    /// 90th percentile (µs).
    pub p90_us: f64,
    /// 99th percentile (µs).
    pub p99_us: f64,
    /// 99.9th percentile (µs).
    pub p999_us: f64,
    /// Largest (µs).
    pub max_us: f64,
}

impl LatencyStats {
    /// From samples in nanoseconds (sorted here).
    pub fn from_ns(samples: &mut [u64]) -> Option<LatencyStats> {
        if samples.is_empty() {
            return None;
        }
        samples.sort_unstable();
        let pick = |p: f64| {
            let i = ((samples.len() as f64 * p).ceil() as usize).clamp(1, samples.len()) - 1;
            samples[i] as f64 * 1e-3
        };
        Some(LatencyStats {
            count: samples.len(),
            p50_us: pick(0.5),
            p90_us: pick(0.9),
            p99_us: pick(0.99),
            p999_us: pick(0.999),
            max_us: *samples.last().expect("non-empty") as f64 * 1e-3,
        })
    }
}

/// What a fake-hand run did.
#[derive(Clone, Debug, Serialize)]
pub struct FakeHandSummary {
    /// DDS domain.
    pub domain_id: u16,
    /// Wall time run (s).
    pub duration_s: f64,
    /// Joint-state rate (Hz).
    pub rate_hz: f64,
    /// Joint states published.
    pub joint_states_published: u64,
    /// Failed joint-state publications.
    pub publish_failures: u64,
    /// Command messages received, by style.
    pub commands_received: StyleCounts,
    /// Command messages ignored (wrong length, unknown names, non-finite values).
    pub commands_rejected: u64,
    /// Time of the first command after start (s).
    pub first_command_s: Option<f64>,
    /// Joint state published → complete command received (one sample per answered state).
    pub latency: Option<LatencyStats>,
    /// The command's own DDS hop: the publisher's source timestamp → taken here (wall clock,
    /// same host), for the message that completed each latency sample.
    pub command_hop_latency: Option<LatencyStats>,
    /// Final joint positions (rad), by name.
    pub final_position: NamedValues,
    /// The last commanded actuator values (rad), by actuator name (initial posture if none).
    pub final_commands: NamedValues,
    /// Largest |command − actuator value| at the end (rad); `None` in the effort styles.
    pub final_tracking_error_rad: Option<f64>,
    /// What the commands were: `"position"` (rad) or `"effort"` (N·m).
    pub actuation: &'static str,
}

/// Runs the fake hand until `stop()` returns true or the duration has passed.
pub fn run(options: &FakeHandOptions, hand: &ShadowHand, stop: impl Fn() -> bool) -> Result<FakeHandSummary, RosError> {
    let config = &options.config;
    if !(options.rate_hz.is_finite() && options.rate_hz > 0.0 && options.rate_hz <= 10_000.0) {
        return Err(RosError::Config(format!("rate must be in (0, 10000] Hz, got {}", options.rate_hz)));
    }
    options.sim.validate().map_err(|e| RosError::Config(e.to_string()))?;
    let actuation = options.styles.first().map_or(vm_grasp::Actuation::Position, |s| s.actuation());
    let mut sim = SimHand::new(hand, options.initial, options.sim).driven_by(actuation);
    let initial = match actuation {
        vm_grasp::Actuation::Position => *sim.actuators(),
        vm_grasp::Actuation::Effort => [0.0; vm_grasp::N_ACTUATORS],
    };
    let mut side = HandSide::open(config, hand, &options.styles, &config.subscription_qos, "fake_shadow_hand", initial)?;
    let actuator_names: Vec<&str> = hand.actuators().iter().map(|a| a.name).collect();
    let period = Duration::from_secs_f64(1.0 / options.rate_hz);
    let start = Instant::now();
    let end = options.duration_s.map(|d| start + Duration::from_secs_f64(d.max(0.0)));
    let mut first_command_s = None;
    let mut latencies: Vec<u64> = Vec::with_capacity(1 << 16);
    let mut hops: Vec<u64> = Vec::with_capacity(1 << 16);
    // Source timestamp (ns since the epoch) of the message that last changed the commands.
    let mut last_source_ns: Option<i64> = None;
    // Latency bookkeeping: the last publication.
    let mut last_publish: Option<Instant> = None;
    let mut next_tick = start;
    let mut targets = [0.0; N_JOINTS];
    let mut effort = [0.0; N_JOINTS];
    loop {
        let now = Instant::now();
        if stop() || end.is_some_and(|e| now >= e) {
            break;
        }
        if now >= next_tick {
            if side.published() > 0 {
                sim.drive(side.commands(), period.as_secs_f64());
            }
            let q = *sim.position();
            match actuation {
                vm_grasp::Actuation::Position => {
                    hand.joint_targets(side.commands(), &mut targets);
                    for (e, (t, q)) in effort.iter_mut().zip(targets.iter().zip(&q)) {
                        *e = PSEUDO_EFFORT_GAIN * (t - q);
                    }
                }
                vm_grasp::Actuation::Effort => effort = sim.joint_efforts(),
            }
            let t = Instant::now();
            if side.publish_state(&q, sim.velocity(), &effort) {
                last_publish = Some(t);
            }
            next_tick += period;
            if next_tick + period < Instant::now() {
                // Fell behind (stalled process): resume from now instead of bursting.
                next_tick = Instant::now() + period;
            }
        }
        let mut timeout = next_tick.saturating_duration_since(Instant::now());
        if let Some(e) = end {
            timeout = timeout.min(e.saturating_duration_since(Instant::now()));
        }
        // Wake at least every 50 ms to notice a signal.
        side.wait(timeout.min(Duration::from_millis(50)))?;
        // Drain every source (edge-triggered).
        let taken = side.take();
        if taken.source_ns.is_some() {
            last_source_ns = taken.source_ns;
        }
        if taken.complete {
            first_command_s.get_or_insert_with(|| start.elapsed().as_secs_f64());
            if let Some(t) = last_publish.take() {
                latencies.push(t.elapsed().as_nanos() as u64);
                if let Some(source) = last_source_ns {
                    let now = std::time::SystemTime::now()
                        .duration_since(std::time::UNIX_EPOCH)
                        .map_or(0, |d| d.as_nanos() as i64);
                    hops.push(now.saturating_sub(source).max(0) as u64);
                }
            }
        }
    }
    let commands = *side.commands();
    let final_position = NamedValues(JOINT_NAMES.iter().zip(sim.position()).map(|(n, v)| (n.to_string(), *v)).collect());
    let final_commands = NamedValues(actuator_names.iter().zip(commands).map(|(n, v)| (n.to_string(), v)).collect());
    let final_tracking_error_rad = (actuation == vm_grasp::Actuation::Position).then(|| {
        hand.actuators()
            .iter()
            .enumerate()
            .map(|(k, a)| (commands[k].clamp(a.lower, a.upper) - sim.actuators()[k]).abs())
            .fold(0.0, f64::max)
    });
    Ok(FakeHandSummary {
        domain_id: config.domain_id,
        duration_s: start.elapsed().as_secs_f64(),
        rate_hz: options.rate_hz,
        joint_states_published: side.published(),
        publish_failures: side.publish_failures(),
        commands_received: side.counts(),
        commands_rejected: side.rejected(),
        first_command_s,
        latency: LatencyStats::from_ns(&mut latencies),
        command_hop_latency: LatencyStats::from_ns(&mut hops),
        final_position,
        final_commands,
        final_tracking_error_rad,
        actuation: actuation.as_str(),
    })
}

impl std::fmt::Display for FakeHandSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "fake hand         domain {}, {:.3} s at {} Hz",
            self.domain_id, self.duration_s, self.rate_hz
        )?;
        writeln!(
            f,
            "joint states      {} published ({} failed)",
            self.joint_states_published, self.publish_failures
        )?;
        let c = &self.commands_received;
        writeln!(
            f,
            "commands          shadow {} / forward {} / trajectory {} messages, {} rejected",
            c.shadow, c.forward, c.trajectory, self.commands_rejected
        )?;
        match &self.latency {
            Some(l) => writeln!(
                f,
                "latency           p50 {:.0} µs, p90 {:.0} µs, p99 {:.0} µs, p99.9 {:.0} µs, max {:.0} µs ({} samples)",
                l.p50_us, l.p90_us, l.p99_us, l.p999_us, l.max_us, l.count
            )?,
            None => writeln!(f, "latency           — (no command answered a joint state)")?,
        }
        let unit = match self.final_tracking_error_rad {
            Some(e) => {
                writeln!(f, "tracking error    {e:.5} rad at the end")?;
                "cmd (rad)"
            }
            None => {
                writeln!(f, "commands          efforts (N·m), torque-driven hand")?;
                "cmd (N·m)"
            }
        };
        writeln!(f, "\n{:<10} {:>9}   {:<10} {:>9}", "joint", "q (rad)", "actuator", unit)?;
        for i in 0..self.final_position.len().max(self.final_commands.len()) {
            let left = self
                .final_position
                .0
                .get(i)
                .map(|(n, v)| format!("{n:<10} {v:>9.4}"))
                .unwrap_or_else(|| " ".repeat(20));
            let right = self
                .final_commands
                .0
                .get(i)
                .map(|(n, v)| format!("{n:<10} {v:>9.4}"))
                .unwrap_or_default();
            writeln!(f, "{left}   {right}")?;
        }
        Ok(())
    }
}

/// What `hand-daemon fake-hand` was asked on the command line.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FakeHandRequest {
    /// Daemon config whose `[ros2]` section is used (`None`: `configs/daemon.toml` if it
    /// exists, else the built-in defaults).
    pub config: Option<std::path::PathBuf>,
    /// Stop after this many seconds.
    pub duration_s: Option<f64>,
    /// Overrides `ros2.domain_id`.
    pub domain_id: Option<u16>,
    /// Listen to this command style only (default: the three position styles, or with
    /// `effort` the two effort styles).
    pub style: Option<CommandStyle>,
    /// Listen to both effort styles and be a torque-driven hand.
    pub effort: bool,
    /// Joint-state rate (Hz; default 125).
    pub rate_hz: Option<f64>,
    /// SCHED_FIFO priority for the fake hand's loop and its DDS threads (`None`: normal).
    pub realtime_priority: Option<u8>,
    /// CPU for the fake hand's loop and its DDS threads (`None`: not pinned).
    pub cpu: Option<usize>,
    /// Print the summary as JSON.
    pub json: bool,
}

/// The default daemon config, relative to the working directory.
pub const DEFAULT_CONFIG: &str = "configs/daemon.toml";

/// Runs `hand-daemon fake-hand` (until SIGINT/SIGTERM or the duration) and returns what to print.
/// A second signal exits at once (status 130).
pub fn cli(request: &FakeHandRequest) -> crate::Result<String> {
    let mut config = match &request.config {
        Some(path) => RosConfig::load(path)?,
        None if std::path::Path::new(DEFAULT_CONFIG).exists() => RosConfig::load(std::path::Path::new(DEFAULT_CONFIG))?,
        None => RosConfig::default(),
    };
    if let Some(d) = request.domain_id {
        config.domain_id = d;
    }
    let mut options = FakeHandOptions {
        config,
        duration_s: request.duration_s,
        ..Default::default()
    };
    if request.effort {
        options.styles = vec![CommandStyle::ShadowEffort, CommandStyle::ForwardEffort];
    }
    if let Some(style) = request.style {
        if request.effort && style.actuation() != vm_grasp::Actuation::Effort {
            return Err(crate::Error::config(format!(
                "fake-hand: --style {} is a position style, --effort listens to the effort styles",
                style.as_str()
            )));
        }
        options.styles = vec![style];
    }
    if let Some(rate) = request.rate_hz {
        options.rate_hz = rate;
    }
    let hand = ShadowHand::project_default()?;
    let stop = crate::rt::install_stop_signals();
    crate::console::line(format_args!(
        "hand-daemon fake-hand: domain {}, {} at {} Hz, listening to {}; Ctrl-C to stop",
        options.config.domain_id,
        options.config.joint_states_topic,
        options.rate_hz,
        options.styles.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
    ));
    // The whole run at the priority and CPU: the loop on this thread, and the DDS threads it
    // starts.
    let (summary, realtime) = crate::rt::with_inherited_scheduling(request.realtime_priority, request.cpu, || {
        run(&options, &hand, || stop.load(Ordering::Relaxed))
    });
    for note in &realtime.notes {
        crate::console::line(format_args!("hand-daemon fake-hand: {note}"));
    }
    let summary = summary?;
    Ok(super::summary_text(&summary, request.json))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles() {
        let mut v: Vec<u64> = (1..=1000).map(|i| i * 1000).collect();
        let s = LatencyStats::from_ns(&mut v).unwrap();
        assert_eq!((s.p50_us, s.p99_us, s.max_us, s.count), (500.0, 990.0, 1000.0, 1000));
        assert!(LatencyStats::from_ns(&mut []).is_none());
    }
}
