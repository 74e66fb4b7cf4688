//! The hand ports `hand-daemon run` drives ([`HandKind`]): the built-in simulated hand
//! ([`crate::sim_hand`]) or a hand on ROS 2 DDS ([`crate::ros`]), opened from the daemon
//! configuration.

use vm_grasp::{Controller, ShadowHand, N_JOINTS};

use crate::config::DaemonConfig;
use crate::error::{Error, Result};
use crate::io::HandPort;
use crate::ros::{CommandQueue, ResultSender, RosConfig, RosPort, StatsHandle};
use crate::rt::{self, RtStatus};
use crate::sim_hand::{SimHand, SimPort};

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

/// A hand port opened for a run.
pub struct OpenPort {
    /// The port, for the I/O thread.
    pub port: Box<dyn HandPort>,
    /// With ROS 2: the run-time commands the port parses, where their verdicts go, and the
    /// port's counters.
    pub commands: Option<(CommandQueue, ResultSender, StatsHandle)>,
    /// The scheduling the DDS threads inherited (ROS 2; default otherwise).
    pub dds_realtime: RtStatus,
}

/// Opens the hand port of `kind` for `controller` (period `period_s`). A ROS 2 port is opened
/// at the I/O thread's priority and CPU (`io_priority`, `[loop] io_cpu`) so that RustDDS's
/// threads inherit them.
pub fn open(kind: HandKind, config: &DaemonConfig, controller: &Controller, period_s: f64, io_priority: Option<u8>) -> Result<OpenPort> {
    match kind {
        HandKind::Sim => Ok(OpenPort {
            port: Box::new(sim_port(config, controller.hand(), controller, period_s)?),
            commands: None,
            dds_realtime: RtStatus::default(),
        }),
        HandKind::Ros2 => {
            let ros = ros2_config(config)?;
            let (opened, dds_realtime) =
                rt::with_inherited_scheduling(io_priority, config.control.io_cpu, || RosPort::open(&ros, controller.hand()));
            let mut port = opened.map_err(|source| Error::Port {
                flag: "--hand ros2",
                source,
            })?;
            let (queue, results) = port.command_queue_with_results().expect("a new port has its queue");
            let stats = port.stats_handle();
            Ok(OpenPort {
                port: Box::new(port),
                commands: Some((queue, results, stats)),
                dds_realtime,
            })
        }
    }
}

/// The `[ros2]` section, decoded and checked.
pub fn ros2_config(config: &DaemonConfig) -> Result<RosConfig> {
    let ros: RosConfig = toml::Value::Table(config.ros2.clone())
        .try_into()
        .map_err(|e: toml::de::Error| Error::config(format!("[ros2]: {e}")))?;
    ros.validate()?;
    Ok(ros)
}

/// The built-in simulated hand for a controller: open (all joints 0, the Shadow hand's rest),
/// publishing at `[sim] rate_hz` (default: the control rate), with the controller's object as
/// an obstacle when `[sim] obstacle` is set and the controller models one; the object is put
/// into the hand at the end of the start-up ([`SimPort::obstacle_after_startup`]). Driven by
/// torques when the controller is in effort mode ([`SimHand::step_effort`]).
pub fn sim_port(config: &DaemonConfig, hand: &ShadowHand, controller: &Controller, period_s: f64) -> Result<SimPort> {
    let mut sim = SimHand::new(hand, [0.0; N_JOINTS], config.sim.hand()).driven_by(controller.actuation());
    if config.sim.obstacle {
        if let Some((spec, pose)) = controller.object() {
            sim = sim.with_obstacle(spec, pose)?;
        }
    }
    Ok(SimPort::new(sim, config.sim.rate_hz.unwrap_or(1.0 / period_s)).obstacle_after_startup())
}
