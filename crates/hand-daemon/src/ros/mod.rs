//! The ROS 2 (DDS) hand backend: ros2-client 0.12 on RustDDS 0.15, no ROS install needed.
//!
//! * [`port`]: [`RosPort`], a [`crate::io::HandPort`] over DDS, driven by the I/O thread.
//! * [`commands`]: run-time commands ([`RuntimeCommand`]) parsed and validated off the
//!   control thread.
//! * from the `hand-ros` crate (the unit the Python bindings use alone), re-exported here:
//!   [`msg`] (message structs), [`topic`] (topic names), [`config`] (`[ros2]`,
//!   [`RosConfig`]), [`node`] (participant, node, typed topics), [`hand_side`]
//!   ([`hand_side::HandSide`], the hand's end), [`RosError`], [`ROS_DISTRIBUTION`].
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
pub mod port;

pub use hand_ros::{config, hand_side, msg, node, topic, RosError, ROS_DISTRIBUTION};

pub use commands::{CommandError, GraspCommand, RuntimeCommand};
pub use config::{CommandStyle, QosConfig, Reliability, RosConfig};
pub use port::{
    map_joint_state, CommandQueue, PortStats, PortWaker, ResultSender, RosPort, StatsHandle, LOOP_STATS_LABEL, LOOP_STATS_LAYOUT,
};
