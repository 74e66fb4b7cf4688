//! The `[ros2]` section of the daemon configuration (`configs/daemon.toml`).

use serde::{Deserialize, Serialize};

use crate::RosError;

/// How commands reach the hand.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandStyle {
    /// The Shadow driver's 20 `/sh_rh_<j>_position_controller/command` topics (`std_msgs/Float64`,
    /// rad), one per actuator ([`vm_grasp::hand::Actuator::topic`]).
    #[default]
    Shadow,
    /// ros2_control's forward command controller: `/<forward_controller>/commands`
    /// (`std_msgs/Float64MultiArray`, the 20 actuators in `ACTUATOR_JOINTS` order).
    Forward,
    /// `trajectory_msgs/JointTrajectory` on `trajectory_topic`: one point, joint names = the 20
    /// actuator names, reached after `trajectory_time_from_start_s`.
    Trajectory,
    /// Effort: the Shadow driver's 20 `/sh_rh_<j>_effort_controller/command` topics
    /// (`std_msgs/Float64`), one per actuator ([`vm_grasp::hand::Actuator::effort_topic`]), in
    /// the driver's units: torque × 1023 / the joint's URDF effort limit
    /// ([`vm_grasp::hand::Actuator::driver_units`]).
    ShadowEffort,
    /// Effort: ros2_control's effort forward command controller (`effort_controllers/
    /// JointGroupEffortController`): `/<forward_effort_controller>/commands`
    /// (`std_msgs/Float64MultiArray`, N·m, the 20 actuators in `ACTUATOR_JOINTS` order).
    ForwardEffort,
}

impl CommandStyle {
    /// Every style, position ones first.
    pub const ALL: [CommandStyle; 5] = [
        CommandStyle::Shadow,
        CommandStyle::Forward,
        CommandStyle::Trajectory,
        CommandStyle::ShadowEffort,
        CommandStyle::ForwardEffort,
    ];

    /// Config spelling.
    pub fn as_str(&self) -> &'static str {
        match self {
            CommandStyle::Shadow => "shadow",
            CommandStyle::Forward => "forward",
            CommandStyle::Trajectory => "trajectory",
            CommandStyle::ShadowEffort => "shadow_effort",
            CommandStyle::ForwardEffort => "forward_effort",
        }
    }

    /// The style of a config spelling.
    pub fn parse(text: &str) -> Option<CommandStyle> {
        Self::ALL.into_iter().find(|s| s.as_str() == text)
    }

    /// What the style's commands are: joint positions (rad) or actuator torques.
    pub fn actuation(&self) -> vm_grasp::Actuation {
        match self {
            CommandStyle::Shadow | CommandStyle::Forward | CommandStyle::Trajectory => vm_grasp::Actuation::Position,
            CommandStyle::ShadowEffort | CommandStyle::ForwardEffort => vm_grasp::Actuation::Effort,
        }
    }
}

/// DDS reliability.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reliability {
    /// Samples may be lost; matches both best-effort and reliable publishers.
    BestEffort,
    /// Lost samples are repaired; a reliable subscriber does not match a best-effort publisher.
    Reliable,
}

/// One QoS profile (volatile durability, keep-last history).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QosConfig {
    /// `"best_effort"` or `"reliable"`.
    pub reliability: Reliability,
    /// Keep-last depth (≥ 1).
    pub depth: usize,
    /// Reliable publishers only: how long `publish` may wait when the send window is full
    /// before the sample is dropped (ms; 0 = fail at once).
    #[serde(default = "default_max_blocking_ms")]
    pub max_blocking_ms: u64,
}

fn default_max_blocking_ms() -> u64 {
    2
}

impl QosConfig {
    /// ROS 2 sensor-data style: best-effort, keep-last 5.
    pub const SENSOR: QosConfig = QosConfig {
        reliability: Reliability::BestEffort,
        depth: 5,
        max_blocking_ms: 2,
    };
    /// rclcpp's default: reliable, keep-last 10.
    pub const RELIABLE: QosConfig = QosConfig {
        reliability: Reliability::Reliable,
        depth: 10,
        max_blocking_ms: 2,
    };

    /// As ros2-client's profile.
    pub fn profile(&self) -> ros2_client::QosProfile {
        use ros2_client::qos::{Durability, History, WhenFull};
        let base = ros2_client::QosProfile::subscription_default()
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: self.depth.max(1) });
        match self.reliability {
            Reliability::BestEffort => base.reliability_best_effort(),
            Reliability::Reliable => base.reliability_reliable(if self.max_blocking_ms == 0 {
                WhenFull::Fail
            } else {
                WhenFull::Wait(std::time::Duration::from_millis(self.max_blocking_ms))
            }),
        }
    }
}

/// The `[ros2]` section. Every key has a default; unknown keys are an error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RosConfig {
    /// DDS domain id (0..=232; UDP ports 7400 + 250 · domain). `ROS_DOMAIN_ID` is not read.
    pub domain_id: u16,
    /// Keep all DDS traffic on 127.0.0.1 (discovery included).
    pub loopback_only: bool,
    /// ROS node name of the daemon.
    pub node_name: String,
    /// Measured joint states (`sensor_msgs/JointState`), subscribed.
    pub joint_states_topic: String,
    /// Skip joint names that are not hand joints (e.g. an arm's on a shared `/joint_states`)
    /// instead of dropping the message as `InputFault::Unknown` (hand-daemon's `io`).
    pub ignore_unknown_joints: bool,
    /// How commands are published.
    pub command_style: CommandStyle,
    /// `forward` style: the controller name; the topic is `/<forward_controller>/commands`.
    pub forward_controller: String,
    /// `forward_effort` style: the controller name; the topic is
    /// `/<forward_effort_controller>/commands`.
    pub forward_effort_controller: String,
    /// `trajectory` style: the `trajectory_msgs/JointTrajectory` topic.
    pub trajectory_topic: String,
    /// `trajectory` style: `time_from_start` of the single point (s).
    pub trajectory_time_from_start_s: f64,
    /// The virtual hand (`sensor_msgs/JointState`, 24 joints), published with every output.
    pub virtual_joint_states_topic: String,
    /// Loop statistics (`std_msgs/Float64MultiArray`, layout `LOOP_STATS_LAYOUT` (hand-daemon's `ros::port`)).
    pub loop_stats_topic: String,
    /// Publish the virtual joint states and loop statistics with every `n`-th output (≥ 1).
    pub state_decimation: u32,
    /// Publish the virtual joint states and loop statistics this long after the commands they
    /// go with (µs), so that their serialization and DDS traffic stay off the state-to-command
    /// path; 0 = right after the commands. An output sent before its predecessor's are due
    /// sends them first (none is lost).
    pub state_delay_us: u32,
    /// Run-time command: `std_msgs/String` `start` | `release` | `hold`.
    pub grasp_topic: String,
    /// Run-time command: `std_msgs/String` = path of a profile (TOML) to switch to.
    pub profile_topic: String,
    /// Run-time command: `std_msgs/Float64MultiArray` = [size…, x, y, z, roll, pitch, yaw].
    pub object_topic: String,
    /// Run-time command: `std_msgs/String` in `--object` syntax, e.g.
    /// `sphere:radius=0.04,position=0.03/-0.01/0.08,rpy=0/0/0`.
    pub object_spec_topic: String,
    /// What happened to each run-time command (`std_msgs/String`: `accepted …` / `rejected …`).
    pub command_result_topic: String,
    /// QoS of the joint-state subscription (default best-effort: matches any publisher).
    pub subscription_qos: QosConfig,
    /// QoS of the command, virtual-state and statistics publishers (default reliable).
    pub publisher_qos: QosConfig,
    /// QoS of the run-time command subscriptions (default reliable, as `ros2 topic pub`).
    pub command_qos: QosConfig,
}

impl Default for RosConfig {
    fn default() -> Self {
        RosConfig {
            domain_id: 0,
            loopback_only: true,
            node_name: "hand_daemon".into(),
            joint_states_topic: "/joint_states".into(),
            ignore_unknown_joints: false,
            command_style: CommandStyle::Shadow,
            forward_controller: "rh_forward_position_controller".into(),
            forward_effort_controller: "rh_forward_effort_controller".into(),
            trajectory_topic: "/rh_trajectory_controller/joint_trajectory".into(),
            trajectory_time_from_start_s: 0.008,
            virtual_joint_states_topic: "/hand_daemon/virtual_joint_states".into(),
            loop_stats_topic: "/hand_daemon/loop_stats".into(),
            state_decimation: 1,
            state_delay_us: 1000,
            grasp_topic: "/hand_daemon/grasp".into(),
            profile_topic: "/hand_daemon/profile".into(),
            object_topic: "/hand_daemon/object".into(),
            object_spec_topic: "/hand_daemon/object_spec".into(),
            command_result_topic: "/hand_daemon/command_result".into(),
            subscription_qos: QosConfig::SENSOR,
            publisher_qos: QosConfig::RELIABLE,
            command_qos: QosConfig::RELIABLE,
        }
    }
}

/// Only the `[ros2]` table of a daemon config; other tables are someone else's.
#[derive(Deserialize)]
struct Outer {
    #[serde(default)]
    ros2: Option<toml::Value>,
}

impl RosConfig {
    /// The `[ros2]` section of a daemon config file's text (defaults if absent). Other sections
    /// are ignored here; unknown keys inside `[ros2]` are an error.
    pub fn from_daemon_toml(text: &str) -> Result<RosConfig, RosError> {
        let outer: Outer = toml::from_str(text).map_err(|e| RosError::Config(format!("[ros2]: {e}")))?;
        let config = match outer.ros2 {
            Some(v) => v
                .try_into()
                .map_err(|e: toml::de::Error| RosError::Config(format!("[ros2]: {e}")))?,
            None => RosConfig::default(),
        };
        config.validate()?;
        Ok(config)
    }

    /// Reads the `[ros2]` section of a daemon config file.
    pub fn load(path: &std::path::Path) -> Result<RosConfig, RosError> {
        let text = vm_core::text_file::read_text(path, vm_core::text_file::MAX_CONFIG_BYTES)
            .map_err(|e| RosError::Config(format!("{}: {e}", path.display())))?;
        Self::from_daemon_toml(&text).map_err(|e| match e {
            RosError::Config(m) => RosError::Config(format!("{}: {m}", path.display())),
            other => other,
        })
    }

    /// The forward-controller command topic.
    pub fn forward_topic(&self) -> String {
        format!("/{}/commands", self.forward_controller.trim_matches('/'))
    }

    /// The effort forward-controller command topic.
    pub fn forward_effort_topic(&self) -> String {
        format!("/{}/commands", self.forward_effort_controller.trim_matches('/'))
    }

    /// Checks every value (names the key).
    pub fn validate(&self) -> Result<(), RosError> {
        let bad = |key: &str, m: String| Err(RosError::Config(format!("ros2.{key}: {m}")));
        if self.domain_id > 232 {
            return bad(
                "domain_id",
                format!("must be 0..=232 (UDP port 7400 + 250·id), got {}", self.domain_id),
            );
        }
        if ros2_client::NodeName::new("/", &self.node_name).is_err() {
            return bad("node_name", format!("'{}' is not a valid ROS node name", self.node_name));
        }
        let forward = self.forward_topic();
        let forward_effort = self.forward_effort_topic();
        for (key, topic) in [
            ("joint_states_topic", &self.joint_states_topic),
            ("forward_controller", &forward),
            ("forward_effort_controller", &forward_effort),
            ("trajectory_topic", &self.trajectory_topic),
            ("virtual_joint_states_topic", &self.virtual_joint_states_topic),
            ("loop_stats_topic", &self.loop_stats_topic),
            ("grasp_topic", &self.grasp_topic),
            ("profile_topic", &self.profile_topic),
            ("object_topic", &self.object_topic),
            ("object_spec_topic", &self.object_spec_topic),
            ("command_result_topic", &self.command_result_topic),
        ] {
            if let Err(e) = crate::topic::topic_name(topic) {
                return bad(key, e.to_string());
            }
        }
        // The numeric keys and their documented ranges (inclusive): the queue depths size
        // memory, the delays and blocking times size how long the I/O thread waits.
        let ranges = [
            ("trajectory_time_from_start_s", self.trajectory_time_from_start_s, 0.0, 10.0, "s"),
            ("state_decimation", self.state_decimation.into(), 1.0, 1000.0, ""),
            ("state_delay_us", self.state_delay_us.into(), 0.0, 100_000.0, "µs"),
            ("subscription_qos.depth", self.subscription_qos.depth as f64, 1.0, 1000.0, ""),
            (
                "subscription_qos.max_blocking_ms",
                self.subscription_qos.max_blocking_ms as f64,
                0.0,
                1000.0,
                "ms",
            ),
            ("publisher_qos.depth", self.publisher_qos.depth as f64, 1.0, 1000.0, ""),
            (
                "publisher_qos.max_blocking_ms",
                self.publisher_qos.max_blocking_ms as f64,
                0.0,
                1000.0,
                "ms",
            ),
            ("command_qos.depth", self.command_qos.depth as f64, 1.0, 1000.0, ""),
            (
                "command_qos.max_blocking_ms",
                self.command_qos.max_blocking_ms as f64,
                0.0,
                1000.0,
                "ms",
            ),
        ];
        for (key, v, min, max, unit) in ranges {
            if !(v >= min && v <= max) {
                return bad(
                    key,
                    format!("must be in [{min}, {max}] {unit}, got {v}").trim_end().replace("  ", " "),
                );
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_without_a_section() {
        let c = RosConfig::from_daemon_toml("[control]\nrate_hz = 125\n").unwrap();
        assert_eq!(c, RosConfig::default());
        assert_eq!(c.subscription_qos.reliability, Reliability::BestEffort);
        assert_eq!(c.publisher_qos.reliability, Reliability::Reliable);
        assert_eq!(c.forward_topic(), "/rh_forward_position_controller/commands");
    }

    #[test]
    fn the_shipped_config_documents_the_defaults() {
        let c = RosConfig::load(&vm_grasp::project_path("configs/daemon.toml")).unwrap();
        assert_eq!(
            c,
            RosConfig::default(),
            "configs/daemon.toml [ros2] and RosConfig::default() disagree"
        );
    }

    #[test]
    fn section_overrides_and_rejects_typos() {
        let c = RosConfig::from_daemon_toml(
            "[ros2]\ndomain_id = 17\ncommand_style = \"forward\"\nforward_controller = \"hand_fwd\"\n\
             [ros2.subscription_qos]\nreliability = \"reliable\"\ndepth = 1\n",
        )
        .unwrap();
        assert_eq!(c.domain_id, 17);
        assert_eq!(c.command_style, CommandStyle::Forward);
        assert_eq!(c.forward_topic(), "/hand_fwd/commands");
        assert_eq!(c.subscription_qos.reliability, Reliability::Reliable);
        let e = RosConfig::from_daemon_toml("[ros2]\ndomian_id = 3\n").unwrap_err().to_string();
        assert!(e.contains("domian_id"), "{e}");
        let e = RosConfig::from_daemon_toml("[ros2]\ncommand_style = \"fast\"\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("fast"), "{e}");
    }

    #[test]
    fn values_are_validated() {
        for (text, key) in [
            ("domain_id = 300", "domain_id"),
            ("joint_states_topic = \"/joint states\"", "joint_states_topic"),
            ("grasp_topic = \"\"", "grasp_topic"),
            ("state_decimation = 0", "state_decimation"),
            ("trajectory_time_from_start_s = -1.0", "trajectory_time_from_start_s"),
            ("node_name = \"a/b\"", "node_name"),
        ] {
            let e = RosConfig::from_daemon_toml(&format!("[ros2]\n{text}\n")).unwrap_err().to_string();
            assert!(e.contains(key), "{text}: {e}");
        }
        let e = RosConfig::from_daemon_toml("[ros2.publisher_qos]\nreliability = \"reliable\"\ndepth = 0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("publisher_qos"), "{e}");
    }

    #[test]
    fn qos_profiles() {
        use ros2_client::qos::Reliability as R;
        assert_eq!(QosConfig::SENSOR.profile().reliability, R::BestEffort);
        assert!(matches!(QosConfig::RELIABLE.profile().reliability, R::Reliable { .. }));
    }

    /// Every numeric key of `[ros2]` (its QoS tables included) is range-checked: NaN, ±inf,
    /// ±1e300 (integers: −1, i64::MAX, a float) are rejected with an error naming it.
    #[test]
    fn every_numeric_key_has_a_range() {
        fn leaves(t: &toml::Table, prefix: &str, out: &mut Vec<(String, bool)>) {
            for (k, v) in t {
                let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                match v {
                    toml::Value::Integer(_) => out.push((key, true)),
                    toml::Value::Float(_) => out.push((key, false)),
                    toml::Value::Table(t) => leaves(t, &key, out),
                    _ => {}
                }
            }
        }
        let doc = toml::Table::try_from(RosConfig::default()).unwrap();
        let mut keys = Vec::new();
        leaves(&doc, "", &mut keys);
        assert!(keys.len() >= 10, "{keys:?}");
        for (key, integer) in keys {
            let bad: Vec<toml::Value> = if integer {
                vec![(-1).into(), i64::MAX.into(), 1e300.into()]
            } else {
                [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300]
                    .map(toml::Value::from)
                    .to_vec()
            };
            for b in bad {
                let mut d = doc.clone();
                let mut t = &mut d;
                let parts: Vec<&str> = key.split('.').collect();
                for p in &parts[..parts.len() - 1] {
                    t = t.get_mut(*p).unwrap().as_table_mut().unwrap();
                }
                t.insert(parts[parts.len() - 1].to_string(), b.clone());
                let text = toml::to_string(&toml::Table::from_iter([("ros2".to_string(), toml::Value::Table(d))])).unwrap();
                let e = RosConfig::from_daemon_toml(&text).expect_err(&format!("{key} = {b}")).to_string();
                assert!(e.contains(&key), "{key} = {b}: {e}");
            }
        }
    }
}
