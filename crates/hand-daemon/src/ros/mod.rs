//! The ROS 2 (DDS) hand backend: ros2-client 0.12 on RustDDS 0.15, no ROS install needed.
//!
//! * [`msg`]: hand-written message structs in IDL field order (CDR is positional).
//! * [`config`]: the `[ros2]` section of `configs/daemon.toml` ([`RosConfig`]).
//! * [`node`]: participant (domain id, loopback-only), node and typed topics.
//! * [`port`]: [`RosPort`], a [`crate::io::HandPort`] over DDS, driven by the I/O thread.
//! * [`hand_side`]: [`hand_side::HandSide`], the other end: the hand on DDS (joint states out,
//!   commands in, any style), used by `hand-daemon fake-hand` and the Python `vmgrasp.DdsHand`.
//! * [`commands`]: run-time commands ([`RuntimeCommand`]) parsed and validated off the
//!   control thread.
//!
//! Topics (defaults; every name is configurable):
//!
//! | topic | type | direction | QoS |
//! |---|---|---|---|
//! | `/joint_states` | `sensor_msgs/JointState` | in | best-effort, keep-last 5 |
//! | `/sh_rh_<j>_position_controller/command` ×20 (style `shadow`) | `std_msgs/Float64` | out | reliable, keep-last 10 |
//! | `/<forward_controller>/commands` (style `forward`) | `std_msgs/Float64MultiArray` | out | reliable |
//! | `trajectory_topic` (style `trajectory`) | `trajectory_msgs/JointTrajectory` | out | reliable |
//! | `/hand_daemon/virtual_joint_states` | `sensor_msgs/JointState` | out | reliable |
//! | `/hand_daemon/loop_stats` | `std_msgs/Float64MultiArray` ([`LOOP_STATS_LAYOUT`]) | out | reliable |
//! | `/hand_daemon/grasp`, `/hand_daemon/profile`, `/hand_daemon/object_spec` | `std_msgs/String` | in | reliable |
//! | `/hand_daemon/object` | `std_msgs/Float64MultiArray` | in | reliable |
//! | `/hand_daemon/command_result` | `std_msgs/String` | out | reliable |

pub mod commands;
pub mod config;
pub mod hand_side;
pub mod msg;
pub mod node;
pub mod port;

pub use commands::{GraspCommand, RuntimeCommand};
pub use config::{CommandStyle, QosConfig, Reliability, RosConfig};
pub use port::{
    map_joint_state, CommandQueue, PortStats, PortWaker, ResultSender, RosPort, StatsHandle, LOOP_STATS_LABEL, LOOP_STATS_LAYOUT,
};

/// The ROS 2 distribution this build speaks to (cargo feature `jazzy`, the default, or
/// `humble`): the layout of the node-graph message `ros_discovery_info` differs (16-byte ids
/// from Iron on, 24-byte ones up to Humble), so `ros2 node list` of the other one misses the
/// node. Topics, types and QoS are the same for both.
#[cfg(feature = "jazzy")]
pub const ROS_DISTRIBUTION: &str = "jazzy";
/// See the `jazzy` build.
#[cfg(all(feature = "humble", not(feature = "jazzy")))]
pub const ROS_DISTRIBUTION: &str = "humble";
#[cfg(not(any(feature = "jazzy", feature = "humble")))]
compile_error!("hand-daemon: enable the cargo feature `jazzy` (default) or `humble`, the ROS 2 distribution to speak to");

#[cfg(test)]
mod distribution_tests {
    /// ros2-client was built for the distribution the feature names (its node ids' length).
    #[test]
    fn the_node_graph_layout_is_the_distributions() {
        let (distro, gid) = (
            ros2_client::distributions::COMPILED_ROS_DISTRO.as_str(),
            ros2_client::gid::GID_LENGTH,
        );
        match super::ROS_DISTRIBUTION {
            "jazzy" => assert_eq!((distro, gid), ("jazzy", 16)),
            "humble" => assert_eq!((distro, gid), ("humble", 24)),
            other => panic!("{other}"),
        }
    }
}

/// What can go wrong setting up ROS 2.
#[derive(Debug, thiserror::Error)]
pub enum RosError {
    /// A bad `[ros2]` value (names the key).
    #[error("ros2 config: {0}")]
    Config(String),
    /// DDS could not be set up.
    #[error("dds: {0}")]
    Dds(String),
}
