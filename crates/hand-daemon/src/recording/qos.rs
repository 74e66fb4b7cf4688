//! The `offered_qos_profiles` channel metadata of a recording, as rosbag2 writes it.
//!
//! rosbag2's MCAP storage plugin stores, per channel, the QoS profiles the topic's publishers
//! offered, as the YAML text yaml-cpp dumps for a sequence of maps (`rosbag2_storage`
//! `serialize_rclcpp_qos_vector`). Two encodings exist: Humble (rosbag2 metadata version ≤ 8)
//! writes the policies as the numbers of the `rmw_qos_*_policy_t` enums; Jazzy (version 9)
//! writes their names (`reliable`, …) and marks the file with a `rosbag2` metadata record
//! holding `version: 9`. Readers without that record — Jazzy's and Rolling's own MCAP plugin
//! included — decode the numbers (Jazzy detects them, Rolling assumes version 8), while
//! Humble reads only numbers: so the numeric encoding is the one every distribution reads,
//! and it is what is written here.
//!
//! The profile is the one the daemon offers on its DDS publishers (`[ros2] publisher_qos`):
//! keep-last `depth`, the configured reliability, volatile durability, infinite deadline,
//! lifespan and liveliness lease (ros2-client's defaults, reported by the rmw layers as
//! `RMW_DURATION_INFINITE` = 9223372036 s 854775807 ns), automatic liveliness. The topics the
//! daemon does not publish on DDS itself (the measured joint states, the state records) carry
//! the same profile: it is what `ros2 bag play` should offer when it plays them back (a
//! reliable publisher matches both reliable and best-effort subscribers).

use crate::ros::config::{QosConfig, Reliability};

/// `RMW_QOS_POLICY_HISTORY_KEEP_LAST`.
const HISTORY_KEEP_LAST: u32 = 1;
/// `RMW_QOS_POLICY_RELIABILITY_RELIABLE`.
const RELIABILITY_RELIABLE: u32 = 1;
/// `RMW_QOS_POLICY_RELIABILITY_BEST_EFFORT`.
const RELIABILITY_BEST_EFFORT: u32 = 2;
/// `RMW_QOS_POLICY_DURABILITY_VOLATILE`.
const DURABILITY_VOLATILE: u32 = 2;
/// `RMW_QOS_POLICY_LIVELINESS_AUTOMATIC`.
const LIVELINESS_AUTOMATIC: u32 = 1;
/// `RMW_DURATION_INFINITE` as (s, ns): `INT64_MAX` ns.
const INFINITE: (u64, u64) = (9_223_372_036, 854_775_807);

/// The `offered_qos_profiles` value for channels offered with `qos`: a one-element YAML
/// sequence, laid out as yaml-cpp's `Dump` lays it out (no trailing newline).
pub fn offered_qos_profiles(qos: &QosConfig) -> String {
    let reliability = match qos.reliability {
        Reliability::Reliable => RELIABILITY_RELIABLE,
        Reliability::BestEffort => RELIABILITY_BEST_EFFORT,
    };
    let duration = |name: &str| format!("  {name}:\n    sec: {}\n    nsec: {}\n", INFINITE.0, INFINITE.1);
    format!(
        "- history: {HISTORY_KEEP_LAST}\n  depth: {}\n  reliability: {reliability}\n  durability: {DURABILITY_VOLATILE}\n{}{}  liveliness: {LIVELINESS_AUTOMATIC}\n{}  avoid_ros_namespace_conventions: false",
        qos.depth.max(1),
        duration("deadline"),
        duration("lifespan"),
        duration("liveliness_lease_duration"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The text rosbag2 (Humble) writes for an rclcpp-default publisher, policy for policy.
    #[test]
    fn a_reliable_keep_last_10_profile_reads_as_rosbag2_writes_it() {
        let expected = "- history: 1
  depth: 10
  reliability: 1
  durability: 2
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: 1
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false";
        assert_eq!(offered_qos_profiles(&QosConfig::RELIABLE), expected);
        let sensor = offered_qos_profiles(&QosConfig::SENSOR);
        assert!(sensor.contains("  depth: 5\n  reliability: 2\n"), "{sensor}");
    }
}
