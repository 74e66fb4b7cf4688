//! The daemon configuration, `configs/daemon.toml`: `[loop]`, `[safety]`, `[sim]`, `[shm]` and
//! `[ros2]`.
//!
//! Every section and key is optional (the defaults are below); unknown keys are errors that
//! name the key. `[ros2]` is kept as a raw table and decoded by the ROS 2 backend.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::sim_hand::SimHandParams;

/// The project's daemon configuration, relative to the repository root.
pub const DEFAULT_CONFIG: &str = "configs/daemon.toml";

/// `configs/daemon.toml`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DaemonConfig {
    /// `[loop]`: the control loop.
    #[serde(rename = "loop")]
    pub control: LoopConfig,
    /// `[safety]`: the safety supervisor.
    pub safety: SafetyConfig,
    /// `[sim]`: the built-in simulated hand (`--hand sim`).
    pub sim: SimConfig,
    /// `[shm]`: the state records in shared memory (iceoryx2).
    pub shm: ShmConfig,
    /// `[ros2]`: the ROS 2 backend's settings (decoded by `crate::ros`).
    pub ros2: toml::Table,
    /// The file it came from (not a key).
    #[serde(skip)]
    pub path: Option<PathBuf>,
}

/// `[loop]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoopConfig {
    /// Control ticks per second; absent = 1 / the profile's `[timing] tick_s` (125 Hz).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<f64>,
    /// Integration sub-steps per tick; absent = the profile's `[timing] substeps` (10). The
    /// sub-step is period / substeps.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub substeps: Option<usize>,
    /// Publish the commands every N-th tick (1 = every tick).
    pub command_decimation: u32,
    /// SCHED_FIFO priority of the control thread (1–99); 0 = do not ask. Falls back to the
    /// normal policy when not permitted.
    pub realtime_priority: u8,
    /// SCHED_FIFO priority of the I/O side (1–99); 0 = do not ask. The I/O thread runs at it,
    /// and the DDS participant is created from a thread at it, so RustDDS's own threads
    /// (event loop, discovery) inherit it: a joint state is then not queued behind ordinary
    /// work on its way in, nor the command on its way out. Below `realtime_priority` so the
    /// control thread still preempts. Falls back to the normal policy when not permitted.
    pub io_realtime_priority: u8,
    /// CPU to pin the control thread to; absent = not pinned. Not pinned when not available.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cpu: Option<usize>,
    /// CPU to pin the I/O side to: the I/O thread and (with `--hand ros2`, created from a
    /// thread pinned there) RustDDS's threads; absent = not pinned. A joint state's way in
    /// and its command's way out are one chain of hand-offs (DDS thread → I/O thread →
    /// control thread → I/O thread → DDS thread); on one CPU each is a local wake-up, not a
    /// cross-CPU one, and the control thread's work on its own CPU (`cpu`) stays out of the
    /// way. Not pinned when not available.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub io_cpu: Option<usize>,
    /// Lock all memory (`mlockall`) and hold `/dev/cpu_dma_latency` at 0 while running, when
    /// permitted.
    pub low_latency: bool,
    /// Wake this many µs before each deadline and spin the rest (0 = sleep all the way).
    pub spin_us: u32,
    /// After the start-up, wait at the pre-shape for a run-time `start` command (ROS 2
    /// `/hand_daemon/grasp`) instead of starting the grasp at once (the default).
    pub start_on_command: bool,
    /// What starts a tick: `clock` (every period, on absolute deadlines), `joint-states`
    /// (each new measured state, within half a period after its deadline at the latest, so a
    /// silent hand still ticks and its staleness is noticed) or `lock-step` (each new state and
    /// nothing else, for simulated hands). Solver time is tick × period either way;
    /// `joint-states` removes the wait between a state's arrival and the command computed
    /// from it.
    pub trigger: Trigger,
    /// Step the controller for the next tick right after each tick, so a tick only checks its
    /// joint state, filters and publishes (shortest state-to-command latency, best with
    /// `trigger = "joint-states"`). Bit for bit the same commands; only for controllers that do
    /// not read the measured state (not `feedback`), others step in the tick as usual. A
    /// run-time command arriving between the two takes effect one tick later.
    pub precompute: bool,
}

/// What starts a control tick ([`LoopConfig::trigger`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Trigger {
    /// Absolute deadlines every period.
    #[default]
    Clock,
    /// The arrival of a new joint state (and, at the latest, half a period after each
    /// deadline: the solver time never falls behind the wall clock).
    JointStates,
    /// Each new joint state is one tick, whenever it comes, and there is no tick without one:
    /// the tick count (solver time = ticks × period) is the number of states, independent of
    /// the wall clock. For a simulated hand that waits for the command of each state it
    /// publishes (the MuJoCo testbed's `vmgrasp.DdsHand`), faster or slower than real time.
    /// A state is never stale at its tick (its age is not checked against the wall clock:
    /// the tick is that state's by construction, even when the control thread was
    /// descheduled), so the stale-state hold cannot fire; a silent hand gets no commands.
    /// Not for a real hand: use `joint-states`.
    LockStep,
}

impl Default for LoopConfig {
    fn default() -> Self {
        LoopConfig {
            rate_hz: None,
            substeps: None,
            command_decimation: 1,
            realtime_priority: 80,
            io_realtime_priority: 70,
            cpu: None,
            io_cpu: None,
            low_latency: true,
            spin_us: 0,
            start_on_command: false,
            trigger: Trigger::Clock,
            precompute: false,
        }
    }
}

/// `[safety]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SafetyConfig {
    /// Largest command change per actuator (rad/s).
    pub slew_rad_s: f64,
    /// A joint state older than this many control periods is stale: hold.
    pub stale_periods: u32,
    /// No new joint state for this many control periods (≥ `stale_periods`) means the link to
    /// the hand is lost: reported as the fault `link-lost` (summary phase, progress line,
    /// fault bits) until a fresh state arrives. The commands are held either way.
    pub link_lost_periods: u32,
    /// Stop the grasp and hold when the controller's total energy exceeds this (J).
    pub energy_bound_j: f64,
    /// Shortest start-up (s): the commands move from the measured posture to the pre-shape
    /// along a minimum-jerk path, never faster than 80 % of the slew limit (so it may take
    /// longer).
    pub startup_s: f64,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        SafetyConfig {
            slew_rad_s: 3.0,
            stale_periods: 5,
            link_lost_periods: 125,
            energy_bound_j: 0.1,
            startup_s: 1.0,
        }
    }
}

/// `[sim]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Joint states per second; absent = the control rate (125 Hz by default, the Shadow
    /// driver's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rate_hz: Option<f64>,
    /// First-order tracking time constant of each actuator (s).
    pub time_constant_s: f64,
    /// Velocity limit of each actuator (rad/s).
    pub max_speed_rad_s: f64,
    /// Put the profile's object in the simulated world as a rigid obstacle that stops the fingers.
    pub obstacle: bool,
}

impl Default for SimConfig {
    fn default() -> Self {
        let hand = SimHandParams::default();
        SimConfig {
            rate_hz: None,
            time_constant_s: hand.time_constant_s,
            max_speed_rad_s: hand.max_speed_rad_s,
            obstacle: true,
        }
    }
}

impl SimConfig {
    /// The simulated hand's parameters.
    pub fn hand(&self) -> SimHandParams {
        SimHandParams {
            time_constant_s: self.time_constant_s,
            max_speed_rad_s: self.max_speed_rad_s,
        }
    }
}

/// The default shared-memory service name.
pub const DEFAULT_SHM_SERVICE: &str = "hand_daemon/state";

/// `[shm]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShmConfig {
    /// Publish every tick's state record on the iceoryx2 service (needs the `shm` feature).
    pub enabled: bool,
    /// The iceoryx2 service name (1–255 bytes, not starting with `iox2://`).
    pub service: String,
}

impl Default for ShmConfig {
    fn default() -> Self {
        ShmConfig {
            enabled: true,
            service: DEFAULT_SHM_SERVICE.into(),
        }
    }
}

impl ShmConfig {
    /// Checks the service name; the message names the key.
    pub fn validate(&self) -> Result<(), String> {
        let s = &self.service;
        if s.is_empty() || s.len() > 255 || s.starts_with("iox2://") {
            return Err(format!("shm.service must be 1–255 bytes and not start with 'iox2://', got '{s}'"));
        }
        Ok(())
    }
}

impl DaemonConfig {
    /// Reads and validates a configuration file; errors name the file and the key.
    pub fn load(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        let mut config = Self::parse(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        config.path = Some(path.to_owned());
        Ok(config)
    }

    /// `configs/daemon.toml` (in the current directory, else in the project) if it exists,
    /// else the defaults.
    pub fn load_default() -> Result<Self, String> {
        let here = Path::new(DEFAULT_CONFIG);
        let path = if here.exists() {
            here.to_owned()
        } else {
            vm_grasp::project_path(DEFAULT_CONFIG)
        };
        if path.exists() {
            Self::load(&path)
        } else {
            Ok(Self::default())
        }
    }

    /// Parses and validates.
    pub fn parse(text: &str) -> Result<Self, String> {
        let config: DaemonConfig = toml::from_str(text).map_err(|e| e.message().to_owned() + &span_hint(text, &e))?;
        config.validate()?;
        Ok(config)
    }

    /// Checks every value; the message names the key.
    pub fn validate(&self) -> Result<(), String> {
        let c = &self.control;
        if let Some(r) = c.rate_hz {
            if !(r.is_finite() && r > 0.0 && r <= 20_000.0) {
                return Err(format!("loop.rate_hz must be in (0, 20000] Hz, got {r}"));
            }
        }
        if c.substeps == Some(0) {
            return Err("loop.substeps must be ≥ 1".into());
        }
        if c.command_decimation == 0 {
            return Err("loop.command_decimation must be ≥ 1".into());
        }
        if c.spin_us > 100_000 {
            return Err(format!("loop.spin_us must be ≤ 100000 µs, got {}", c.spin_us));
        }
        for (key, priority) in [
            ("realtime_priority", c.realtime_priority),
            ("io_realtime_priority", c.io_realtime_priority),
        ] {
            if priority > 99 {
                return Err(format!("loop.{key} must be 0 (off) or 1–99, got {priority}"));
            }
        }
        let s = &self.safety;
        if !(s.slew_rad_s.is_finite() && s.slew_rad_s > 0.0) {
            return Err(format!("safety.slew_rad_s must be finite and > 0 rad/s, got {}", s.slew_rad_s));
        }
        if s.stale_periods == 0 {
            return Err("safety.stale_periods must be ≥ 1".into());
        }
        if s.link_lost_periods < s.stale_periods {
            return Err(format!(
                "safety.link_lost_periods must be ≥ safety.stale_periods ({}), got {}",
                s.stale_periods, s.link_lost_periods
            ));
        }
        if s.energy_bound_j.is_nan() || s.energy_bound_j <= 0.0 {
            return Err(format!("safety.energy_bound_j must be > 0 J, got {}", s.energy_bound_j));
        }
        if !(s.startup_s.is_finite() && s.startup_s >= 0.0) {
            return Err(format!("safety.startup_s must be finite and ≥ 0 s, got {}", s.startup_s));
        }
        if let Some(r) = self.sim.rate_hz {
            if !(r.is_finite() && r > 0.0 && r <= 20_000.0) {
                return Err(format!("sim.rate_hz must be in (0, 20000] Hz, got {r}"));
            }
        }
        self.sim.hand().validate().map_err(|e| format!("sim.{e}"))?;
        self.shm.validate()?;
        Ok(())
    }
}

fn span_hint(text: &str, e: &toml::de::Error) -> String {
    match e.span() {
        Some(span) => {
            let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
            format!(" (line {line})")
        }
        None => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_project_config_loads() {
        let c = DaemonConfig::load(&vm_grasp::project_path(DEFAULT_CONFIG)).unwrap();
        assert_eq!(c.control.command_decimation, 1);
        assert_eq!(c.safety, SafetyConfig::default());
    }

    #[test]
    fn defaults_and_errors_name_the_key() {
        assert_eq!(DaemonConfig::parse("").unwrap(), DaemonConfig::default());
        let c = DaemonConfig::parse("[loop]\nrate_hz = 1000.0\ncpu = 1\n[sim]\nmax_speed_rad_s = 4.0\n").unwrap();
        assert_eq!(c.control.rate_hz, Some(1000.0));
        assert_eq!(c.sim.hand().max_speed_rad_s, 4.0);
        for (text, key) in [
            ("[loop]\nrate_hz = -1.0\n", "loop.rate_hz"),
            ("[loop]\nsubsteps = 0\n", "loop.substeps"),
            ("[loop]\nratehz = 1.0\n", "ratehz"),
            ("[safety]\nslew_rad_s = 0.0\n", "safety.slew_rad_s"),
            ("[safety]\nstale_periods = 0\n", "safety.stale_periods"),
            ("[safety]\nlink_lost_periods = 4\n", "safety.link_lost_periods"),
            ("[sim]\ntime_constant_s = -1.0\n", "sim.time_constant_s"),
            ("[bogus]\n", "bogus"),
            ("[shm]\nservice = \"\"\n", "shm.service"),
            ("[shm]\nservice = \"iox2://x\"\n", "shm.service"),
            ("[shm]\nenable = true\n", "enable"),
        ] {
            let e = DaemonConfig::parse(text).unwrap_err();
            assert!(e.contains(key), "{text}: {e}");
        }
        let c = DaemonConfig::parse("[shm]\nenabled = false\nservice = \"x/y\"\n").unwrap();
        assert_eq!(
            c.shm,
            ShmConfig {
                enabled: false,
                service: "x/y".into()
            }
        );
        assert_eq!(DaemonConfig::default().shm.service, "hand_daemon/state");
        // [ros2] is the ROS 2 backend's: anything goes here.
        let c = DaemonConfig::parse("[ros2]\ndomain_id = 7\n").unwrap();
        assert_eq!(c.ros2["domain_id"].as_integer(), Some(7));
    }
}
