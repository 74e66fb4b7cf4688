//! The daemon configuration, `configs/daemon.toml`: `[loop]`, `[safety]`, `[sim]`, `[shm]` and
//! `[ros2]`.
//!
//! Every section and key is optional (the defaults are below); unknown keys are errors that
//! name the key. `[ros2]` is kept as a raw table and decoded by the ROS 2 backend.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use vm_grasp::ShadowHand;

use crate::error::Error;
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SafetyConfig {
    /// Largest command change per actuator (rad/s), position commands.
    pub slew_rad_s: f64,
    /// Largest torque change per actuator (N·m/s), effort commands (an effort profile with an
    /// effort command style). The safe torque a hold sends is not rate-limited: going limp or
    /// damping is never held back.
    pub effort_rate_nm_s: f64,
    /// Effort commands: the largest torque per actuator (N·m) by actuator name (`rh_FFJ3` or
    /// `FFJ3`); an actuator not named keeps Shadow's effort-controller limit
    /// ([`vm_grasp::hand::Actuator::effort_limit`]: 0.49 N·m on THJ1 to 23 N·m on WRJ1).
    pub effort_limit_nm: std::collections::BTreeMap<String, f64>,
    /// A joint state older than this many control periods is stale: hold.
    pub stale_periods: u32,
    /// No new joint state for this many control periods (≥ `stale_periods`) means the link to
    /// the hand is lost: reported as the fault `link-lost` (summary phase, progress line,
    /// fault bits) until a fresh state arrives. The commands are held either way.
    pub link_lost_periods: u32,
    /// Stop the grasp and hold when the controller's total energy exceeds this (J). In effort
    /// mode the mechanism's energy over its `[actuation] mechanism_scale` is bounded (the
    /// virtual mechanism in the thesis' units; the coupling's own energy is then negligible).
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
            effort_rate_nm_s: DEFAULT_EFFORT_RATE_NM_S,
            effort_limit_nm: Default::default(),
            stale_periods: 5,
            link_lost_periods: 125,
            energy_bound_j: 0.1,
            startup_s: 1.0,
        }
    }
}

/// Default `[safety] effort_rate_nm_s` (N·m/s): above the coupling's own torque rates, so that
/// the limit does not shape a normal grasp (stiffness × the speed of the lag: the stiffest
/// coupling shipped, `configs/effort/`'s 20 N·m/rad, × a finger closing at 2.5 rad/s), while a
/// jump to a finger J3's 1.17 N·m limit (a bad state, a switched profile) still takes 23 ms:
/// 3 ticks at 8 ms, 12 at 2 ms. (20 N·m/s, the first value, limited the torques on 2713 of
/// the 3000 ticks of a `configs/effort/` power sphere over DDS against `fake-hand --effort`,
/// on a loaded machine.)
pub const DEFAULT_EFFORT_RATE_NM_S: f64 = 50.0;

impl SafetyConfig {
    /// The effort limit of each actuator (N·m, [`vm_grasp::hand::ACTUATOR_JOINTS`] order):
    /// `effort_limit_nm`'s, else Shadow's. An unknown actuator name, a value that is not finite
    /// and > 0, or an enabled actuator left without a limit (a description with no effort
    /// limit) is an error naming `safety.effort_limit_nm.<name>`.
    pub fn effort_limits(&self, hand: &ShadowHand) -> crate::Result<vm_grasp::Commands> {
        let overrides = self.effort_limit_overrides()?;
        let limits: vm_grasp::Commands = std::array::from_fn(|k| overrides[k].unwrap_or(hand.actuators()[k].effort_limit));
        if let Some(k) = limits.iter().position(|l| l.is_nan() || *l <= 0.0) {
            return Err(Error::config(format!(
                "safety.effort_limit_nm.{}: the hand description gives no effort limit; set one (N·m)",
                hand.actuators()[k].name
            )));
        }
        Ok(limits)
    }

    /// `effort_limit_nm` by actuator index, checked (names, values).
    fn effort_limit_overrides(&self) -> crate::Result<[Option<f64>; vm_grasp::N_ACTUATORS]> {
        use vm_grasp::hand::ACTUATOR_JOINTS;
        let mut out = [None; vm_grasp::N_ACTUATORS];
        for (name, &value) in &self.effort_limit_nm {
            let k = ACTUATOR_JOINTS
                .iter()
                .position(|(n, _)| n == name || n.strip_prefix("rh_") == Some(name.as_str()))
                .ok_or_else(|| {
                    Error::config(format!(
                        "safety.effort_limit_nm.{name}: unknown actuator (expected one of {})",
                        ACTUATOR_JOINTS.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
                    ))
                })?;
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::config(format!(
                    "safety.effort_limit_nm.{name} must be finite and > 0 N·m, got {value}"
                )));
            }
            if out[k].replace(value).is_some() {
                return Err(Error::config(format!(
                    "safety.effort_limit_nm.{name}: given twice (with and without the rh_ prefix)"
                )));
            }
        }
        Ok(out)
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
    /// Torque-driven hand (effort profiles): inertia of each finger and thumb actuator (kg·m²).
    pub effort_inertia_kg_m2: f64,
    /// Torque-driven hand: inertia of each wrist actuator (kg·m²).
    pub wrist_effort_inertia_kg_m2: f64,
    /// Torque-driven hand: viscous damping of each finger and thumb actuator (N·m·s/rad).
    pub effort_damping_nms_rad: f64,
    /// Torque-driven hand: viscous damping of each wrist actuator (N·m·s/rad).
    pub wrist_effort_damping_nms_rad: f64,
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
            effort_inertia_kg_m2: hand.effort_inertia_kg_m2,
            wrist_effort_inertia_kg_m2: hand.wrist_effort_inertia_kg_m2,
            effort_damping_nms_rad: hand.effort_damping_nms_rad,
            wrist_effort_damping_nms_rad: hand.wrist_effort_damping_nms_rad,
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
            effort_inertia_kg_m2: self.effort_inertia_kg_m2,
            wrist_effort_inertia_kg_m2: self.wrist_effort_inertia_kg_m2,
            effort_damping_nms_rad: self.effort_damping_nms_rad,
            wrist_effort_damping_nms_rad: self.wrist_effort_damping_nms_rad,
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
    pub fn validate(&self) -> Result<(), Error> {
        let s = &self.service;
        if s.is_empty() || s.len() > 255 || s.starts_with("iox2://") {
            return Err(Error::config(format!(
                "shm.service must be 1–255 bytes and not start with 'iox2://', got '{s}'"
            )));
        }
        Ok(())
    }
}

/// Sets the profile's tick and sub-steps from `[loop]` (absent keys keep the profile's): what
/// `run`, `replay` and a run-time profile switch each apply to the profile they load.
pub fn apply_timing(profile: &mut vm_grasp::Profile, config: &DaemonConfig) {
    let tick_s = config.control.rate_hz.map_or(profile.tick_s, |r| 1.0 / r);
    let substeps = config.control.substeps.unwrap_or(profile.config.settings.substeps);
    profile.tick_s = tick_s;
    profile.config.settings.substeps = substeps;
    profile.config.settings.dt = tick_s / substeps as f64;
}

impl DaemonConfig {
    /// Reads and validates a configuration file; errors name the file and the key.
    pub fn load(path: &Path) -> crate::Result<Self> {
        let text = vm_core::text_file::read_text(path, vm_core::text_file::MAX_CONFIG_BYTES)
            .map_err(|e| Error::config(e.to_string()).in_config_file(path))?;
        let mut config = Self::parse(&text).map_err(|e| e.in_config_file(path))?;
        config.path = Some(path.to_owned());
        Ok(config)
    }

    /// `configs/daemon.toml` (in the current directory, else in the project) if it exists,
    /// else the defaults.
    pub fn load_default() -> crate::Result<Self> {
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
    pub fn parse(text: &str) -> crate::Result<Self> {
        let config: DaemonConfig = toml::from_str(text).map_err(|e| Error::config(e.message().to_owned() + &span_hint(text, &e)))?;
        config.validate()?;
        Ok(config)
    }

    /// Checks every value against [`RANGES`] (and the service name); the message names the
    /// key and its range.
    pub fn validate(&self) -> crate::Result<()> {
        for r in RANGES {
            if let Some(v) = (r.get)(self) {
                r.check(v)?;
            }
        }
        let s = &self.safety;
        if s.link_lost_periods < s.stale_periods {
            return Err(Error::config(format!(
                "safety.link_lost_periods must be ≥ safety.stale_periods ({}), got {}",
                s.stale_periods, s.link_lost_periods
            )));
        }
        s.effort_limit_overrides()?;
        self.sim.hand().validate().map_err(|e| Error::config(format!("sim.{e}")))?;
        self.shm.validate()?;
        // `[ros2]` is checked whichever hand runs: a file is valid or not, not per run.
        let ros: crate::ros::RosConfig = toml::Value::Table(self.ros2.clone())
            .try_into()
            .map_err(|e: toml::de::Error| Error::config(format!("[ros2]: {}", e.message().trim())))?;
        ros.validate().map_err(|e| Error::config(e.to_string()))?;
        Ok(())
    }
}

/// A numeric key of `daemon.toml` and its documented range (inclusive, in `unit`).
pub struct KeyRange {
    /// The dotted key, e.g. `loop.rate_hz`.
    pub key: &'static str,
    /// Smallest value accepted.
    pub min: f64,
    /// Largest value accepted.
    pub max: f64,
    /// Its unit ("" for counts).
    pub unit: &'static str,
    /// The value in a configuration (`None` = absent, the default applies elsewhere).
    get: fn(&DaemonConfig) -> Option<f64>,
}

/// A value outside its [`KeyRange`]; the message names the key and the range.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("{key} must be in [{min}, {max}]{}{unit}, got {value}", if unit.is_empty() { "" } else { " " })]
pub struct OutOfRange {
    /// The dotted key.
    pub key: &'static str,
    /// Smallest value accepted.
    pub min: f64,
    /// Largest value accepted.
    pub max: f64,
    /// Its unit ("" for counts).
    pub unit: &'static str,
    /// The value given.
    pub value: f64,
}

impl From<OutOfRange> for Error {
    fn from(e: OutOfRange) -> Error {
        Error::config(e.to_string())
    }
}

impl KeyRange {
    /// `Err` naming the key and the range unless `min ≤ v ≤ max` (NaN fails).
    pub fn check(&self, v: f64) -> Result<(), OutOfRange> {
        if v >= self.min && v <= self.max {
            Ok(())
        } else {
            Err(OutOfRange {
                key: self.key,
                min: self.min,
                max: self.max,
                unit: self.unit,
                value: v,
            })
        }
    }
}

const fn range_of(key: &'static str, min: f64, max: f64, unit: &'static str, get: fn(&DaemonConfig) -> Option<f64>) -> KeyRange {
    KeyRange { key, min, max, unit, get }
}

/// The range of `key` in [`RANGES`].
pub fn range(key: &str) -> &'static KeyRange {
    RANGES.iter().find(|r| r.key == key).expect("a key of RANGES")
}

/// Every numeric key of `[loop]`, `[safety]` and `[sim]`, with the range it is checked against
/// when the file is read (`[ros2]`'s are in [`crate::ros::RosConfig::validate`]). The ranges
/// bound what sizes memory and time (the loop rate sizes the queues that hold a second of
/// ticks and bounds how long a stop signal waits for the next tick; sub-steps bound a tick's
/// work), and keep the safety keys meaningful: none can be set so large that its check is
/// switched off (an energy bound of `inf`, a stale limit of 2³² periods, a start-up of 1e300 s).
pub const RANGES: &[KeyRange] = &[
    range_of("loop.rate_hz", 10.0, 20_000.0, "Hz", |c| c.control.rate_hz),
    range_of("loop.substeps", 1.0, 1000.0, "", |c| c.control.substeps.map(|n| n as f64)),
    range_of("loop.command_decimation", 1.0, 100.0, "", |c| {
        Some(c.control.command_decimation.into())
    }),
    range_of("loop.realtime_priority", 0.0, 99.0, "", |c| {
        Some(c.control.realtime_priority.into())
    }),
    range_of("loop.io_realtime_priority", 0.0, 99.0, "", |c| {
        Some(c.control.io_realtime_priority.into())
    }),
    // A CPU that is not there leaves the thread unpinned (with a note); the bound is a sanity one.
    range_of("loop.cpu", 0.0, 65535.0, "", |c| c.control.cpu.map(|n| n as f64)),
    range_of("loop.io_cpu", 0.0, 65535.0, "", |c| c.control.io_cpu.map(|n| n as f64)),
    range_of("loop.spin_us", 0.0, 100_000.0, "µs", |c| Some(c.control.spin_us.into())),
    range_of("safety.slew_rad_s", 0.001, 100.0, "rad/s", |c| Some(c.safety.slew_rad_s)),
    range_of("safety.effort_rate_nm_s", 0.001, 10_000.0, "N·m/s", |c| {
        Some(c.safety.effort_rate_nm_s)
    }),
    range_of("safety.stale_periods", 1.0, 1000.0, "periods", |c| {
        Some(c.safety.stale_periods.into())
    }),
    range_of("safety.link_lost_periods", 1.0, 100_000.0, "periods", |c| {
        Some(c.safety.link_lost_periods.into())
    }),
    range_of("safety.energy_bound_j", 1e-6, 10.0, "J", |c| Some(c.safety.energy_bound_j)),
    range_of("safety.startup_s", 0.0, 60.0, "s", |c| Some(c.safety.startup_s)),
    range_of("sim.rate_hz", 1.0, 20_000.0, "Hz", |c| c.sim.rate_hz),
    range_of("sim.time_constant_s", 0.0, 10.0, "s", |c| Some(c.sim.time_constant_s)),
    range_of("sim.max_speed_rad_s", 0.001, 100.0, "rad/s", |c| Some(c.sim.max_speed_rad_s)),
    range_of("sim.effort_inertia_kg_m2", 1e-7, 10.0, "kg·m²", |c| {
        Some(c.sim.effort_inertia_kg_m2)
    }),
    range_of("sim.wrist_effort_inertia_kg_m2", 1e-7, 10.0, "kg·m²", |c| {
        Some(c.sim.wrist_effort_inertia_kg_m2)
    }),
    range_of("sim.effort_damping_nms_rad", 0.0, 100.0, "N·m·s/rad", |c| {
        Some(c.sim.effort_damping_nms_rad)
    }),
    range_of("sim.wrist_effort_damping_nms_rad", 0.0, 100.0, "N·m·s/rad", |c| {
        Some(c.sim.wrist_effort_damping_nms_rad)
    }),
];

/// " (line N, key table.key)" for a decoding error, so that a type or range error of serde
/// names the key as the checks of [`DaemonConfig::validate`] do.
fn span_hint(text: &str, e: &toml::de::Error) -> String {
    let Some(span) = e.span() else {
        return String::new();
    };
    let start = span.start.min(text.len());
    let line_no = text[..start].matches('\n').count();
    let mut table = "";
    for l in text[..start].lines().rev() {
        let t = l.trim();
        if t.starts_with('[') {
            table = t.trim_matches(|c| c == '[' || c == ']').trim();
            break;
        }
    }
    let line = text.lines().nth(line_no).unwrap_or("").trim();
    match line.split_once('=') {
        Some((k, _)) if !line.starts_with('[') && !k.trim().is_empty() => {
            let k = k.trim().trim_matches('"');
            let key = if table.is_empty() { k.to_string() } else { format!("{table}.{k}") };
            format!(" (line {}, key {key})", line_no + 1)
        }
        _ => format!(" (line {})", line_no + 1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The typed errors keep the words of the strings they replaced.
    #[test]
    fn range_and_shm_messages() {
        let e = range("loop.rate_hz").check(1.0).unwrap_err();
        assert_eq!(e.to_string(), "loop.rate_hz must be in [10, 20000] Hz, got 1");
        let e = range("loop.substeps").check(0.0).unwrap_err();
        assert_eq!(e.to_string(), "loop.substeps must be in [1, 1000], got 0");
        assert_eq!(Error::from(e).to_string(), "loop.substeps must be in [1, 1000], got 0");
        let shm = ShmConfig {
            service: "iox2://x".into(),
            ..ShmConfig::default()
        };
        assert_eq!(
            shm.validate().unwrap_err().to_string(),
            "shm.service must be 1–255 bytes and not start with 'iox2://', got 'iox2://x'"
        );
        let sim = SimHandParams {
            time_constant_s: -1.0,
            ..SimHandParams::default()
        };
        assert_eq!(
            sim.validate().unwrap_err().to_string(),
            "time_constant_s must be finite and ≥ 0 s, got -1"
        );
        let sim = SimHandParams {
            max_speed_rad_s: 0.0,
            ..SimHandParams::default()
        };
        assert_eq!(
            sim.validate().unwrap_err().to_string(),
            "max_speed_rad_s must be finite and > 0 rad/s, got 0"
        );
        let sim = SimHandParams {
            wrist_effort_inertia_kg_m2: 0.0,
            ..SimHandParams::default()
        };
        assert_eq!(
            sim.validate().unwrap_err().to_string(),
            "wrist_effort_inertia_kg_m2 must be finite and > 0 kg·m², got 0"
        );
        let sim = SimHandParams {
            effort_damping_nms_rad: f64::NAN,
            ..SimHandParams::default()
        };
        assert!(sim
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("effort_damping_nms_rad must be finite"));
        // A bad [safety.effort_limit_nm] entry is an error of the file, naming the key.
        let e = DaemonConfig::parse("[safety.effort_limit_nm]\nrh_XXJ9 = 1.0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("safety.effort_limit_nm.rh_XXJ9: unknown actuator"), "{e}");
    }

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
            let e = DaemonConfig::parse(text).unwrap_err().to_string();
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
        // The safety switches.
        for (text, key) in [
            ("[safety]\nenergy_bound_j = inf\n", "safety.energy_bound_j"),
            ("[safety]\nstale_periods = 4294967295\n", "safety.stale_periods"),
            ("[safety]\nstartup_s = 1e300\n", "safety.startup_s"),
            ("[loop]\nrate_hz = 0.001\n", "loop.rate_hz"),
            ("[loop]\nsubsteps = 1000000000\n", "loop.substeps"),
        ] {
            let e = DaemonConfig::parse(text).unwrap_err().to_string();
            assert!(e.contains(key) && e.contains("must be in ["), "{text}: {e}");
        }
        // [ros2] is the ROS 2 backend's: anything goes here.
        let c = DaemonConfig::parse("[ros2]\ndomain_id = 7\n").unwrap();
        assert_eq!(c.ros2["domain_id"].as_integer(), Some(7));
    }

    /// Every numeric key of `[loop]`, `[safety]` and `[sim]` (optional ones included) has a
    /// range in [`RANGES`], and NaN, ±inf, ±1e300 (integers: −1, i64::MAX, a float) are
    /// rejected with an error naming it.
    #[test]
    fn every_numeric_key_has_a_range() {
        let mut full = DaemonConfig::default();
        full.control.rate_hz = Some(125.0);
        full.control.substeps = Some(10);
        full.control.cpu = Some(0);
        full.control.io_cpu = Some(0);
        full.sim.rate_hz = Some(125.0);
        let doc = toml::Table::try_from(&full).unwrap();
        assert_eq!(DaemonConfig::parse(&toml::to_string(&doc).unwrap()).unwrap(), full);
        let mut checked = 0;
        let mut walked: Vec<&str> = Vec::new();
        for (section, table) in &doc {
            let Some(table) = table.as_table() else { continue };
            if section == "ros2" {
                continue;
            }
            for (name, value) in table {
                let key = format!("{section}.{name}");
                let bad: Vec<toml::Value> = match value {
                    toml::Value::Integer(_) => vec![(-1).into(), i64::MAX.into(), 1e300.into()],
                    toml::Value::Float(_) => [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300]
                        .map(toml::Value::from)
                        .to_vec(),
                    _ => continue,
                };
                let r = RANGES
                    .iter()
                    .find(|r| r.key == key)
                    .unwrap_or_else(|| panic!("{key} has no range in RANGES"));
                walked.push(r.key);
                for b in bad {
                    let mut d = doc.clone();
                    d[section].as_table_mut().unwrap().insert(name.clone(), b.clone());
                    let e = DaemonConfig::parse(&toml::to_string(&d).unwrap())
                        .expect_err(&format!("{key} = {b}"))
                        .to_string();
                    assert!(e.contains(&key), "{key} = {b}: {e}");
                    checked += 1;
                }
            }
        }
        let mut ranged: Vec<&str> = RANGES.iter().map(|r| r.key).collect();
        ranged.sort();
        walked.sort();
        assert_eq!(walked, ranged, "every key of RANGES is a key of the file");
        assert!(checked >= 3 * RANGES.len());
    }
}
