//! The Shadow hand's ROS 2 (DDS) interface, both sides: ros2-client 0.12 on RustDDS 0.15, no
//! ROS install needed. The daemon's hand port (`hand-daemon`'s `ros` module: `RosPort`, the
//! run-time commands) is built on it; the Python bindings (`vmgrasp.DdsHand`) use it alone.
//!
//! * [`msg`]: hand-written message structs in IDL field order (CDR is positional).
//! * [`topic`]: topic names, checked.
//! * [`config`]: the `[ros2]` section of `configs/daemon.toml` ([`RosConfig`]).
//! * [`node`]: participant (domain id, loopback-only), node and typed topics.
//! * [`hand_side`]: [`hand_side::HandSide`], the hand on DDS (joint states out, commands in, any
//!   style), used by `hand-daemon fake-hand` and the Python `vmgrasp.DdsHand`.
//!
//! Modules, bottom to top: `msg`, `topic` → `config` → `node` → `hand_side`.

pub mod config;
pub mod hand_side;
pub mod msg;
pub mod node;
pub mod topic;

pub use config::{CommandStyle, QosConfig, Reliability, RosConfig};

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
compile_error!("hand-ros: enable the cargo feature `jazzy` (default) or `humble`, the ROS 2 distribution to speak to");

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
