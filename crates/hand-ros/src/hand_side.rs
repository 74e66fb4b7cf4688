//! [`HandSide`]: the hand's side of the DDS interface, what the Shadow driver is to the daemon.
//!
//! It publishes `/joint_states` (`sensor_msgs/JointState`, the 24 joints in the driver's
//! non-anatomical order [`DRIVER_JOINT_ORDER`]) and takes the daemon's commands in the
//! [`CommandStyle`]s it is opened with, decoded by name into the 20 actuator commands (the
//! order of [`vm_grasp::ShadowHand::actuators`]): targets (rad) in the position styles, torques
//! (N·m; `shadow_effort`'s driver units converted back) in the effort styles. A hand side takes
//! one kind: position styles or effort styles, not both. One type for both hands that speak DDS here:
//! `hand-daemon fake-hand` (the built-in simulated hand, hand-daemon's `cmd::fake_hand`) and the MuJoCo
//! testbed's hand (`vmgrasp.DdsHand` in the Python bindings).
//!
//! A *complete* command is one message in the `forward` or `trajectory` style, or all 20
//! `shadow` topics since the last joint state published (or the last complete command).

use std::time::{Duration, Instant};

use ros2_client::{Publisher, Subscription};
use rustdds::mio1::{Events, Interest, Poll, Token};
use serde::Serialize;
use vm_grasp::{Commands, ShadowHand, JOINT_NAMES, N_ACTUATORS, N_JOINTS};

use crate::msg::{Float64, Float64MultiArray, Header, JointState, JointTrajectory, Time};
use crate::node::RosNode;
use crate::{CommandStyle, QosConfig, RosConfig, RosError};

/// The Shadow driver's joint order on `/joint_states` (not the URDF's: consumers must map by name).
pub const DRIVER_JOINT_ORDER: [&str; N_JOINTS] = [
    "rh_FFJ1", "rh_FFJ2", "rh_FFJ3", "rh_FFJ4", "rh_MFJ1", "rh_MFJ2", "rh_MFJ3", "rh_MFJ4", "rh_RFJ1", "rh_RFJ2", "rh_RFJ3", "rh_RFJ4",
    "rh_LFJ1", "rh_LFJ2", "rh_LFJ3", "rh_LFJ4", "rh_LFJ5", "rh_THJ1", "rh_THJ2", "rh_THJ3", "rh_THJ4", "rh_THJ5", "rh_WRJ1", "rh_WRJ2",
];

/// Messages received per command style.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct StyleCounts {
    /// `std_msgs/Float64` messages on the 20 Shadow controller topics (position or effort).
    pub shadow: u64,
    /// `std_msgs/Float64MultiArray` messages on the forward controller topic (position or
    /// effort).
    pub forward: u64,
    /// `trajectory_msgs/JointTrajectory` messages.
    pub trajectory: u64,
}

/// What one [`HandSide::take`] found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Taken {
    /// A complete command arrived (see the module docs); [`HandSide::commands`] has it.
    pub complete: bool,
    /// Messages taken (good and rejected).
    pub messages: u64,
    /// The DDS source timestamp (ns since the epoch) of the last message taken.
    pub source_ns: Option<i64>,
}

const TOKEN_FORWARD: Token = Token(1000);
const TOKEN_TRAJECTORY: Token = Token(1001);

/// The hand's side of the DDS interface: one ROS 2 node on its own participant.
pub struct HandSide {
    poll: Poll,
    events: Events,
    js_pub: Publisher<JointState>,
    shadow: Vec<Subscription<Float64>>,
    forward: Option<Subscription<Float64MultiArray>>,
    trajectory: Option<Subscription<JointTrajectory>>,
    /// The command topics listened to (shadow ones in actuator order first).
    topics: Vec<String>,
    joint_states_topic: String,
    domain_id: u16,
    names: Vec<String>,
    driver_index: [usize; N_JOINTS],
    actuator_names: Vec<&'static str>,
    actuation: vm_grasp::Actuation,
    /// `shadow_effort`: the torque (N·m) of one driver unit per actuator; else 1.
    shadow_scale: Commands,
    commands: Commands,
    shadow_seen: [bool; N_ACTUATORS],
    counts: StyleCounts,
    rejected: u64,
    published: u64,
    publish_failures: u64,
    // Last: dropped after every entity created on it.
    _node: RosNode,
}

impl HandSide {
    /// Opens the participant (domain, loopback as in `config`), the `/joint_states` publisher
    /// (`config.publisher_qos`) and the command subscriptions of `styles` with `command_qos`
    /// (topics from `config` and the hand's actuators). `initial` is what
    /// [`HandSide::commands`] returns until a command arrives (rad, actuator order).
    pub fn open(
        config: &RosConfig,
        hand: &ShadowHand,
        styles: &[CommandStyle],
        command_qos: &QosConfig,
        node_name: &str,
        initial: Commands,
    ) -> Result<HandSide, RosError> {
        config.validate()?;
        if styles.is_empty() {
            return Err(RosError::Config("listen to at least one command style".into()));
        }
        let actuation = styles[0].actuation();
        if let Some(other) = styles.iter().find(|s| s.actuation() != actuation) {
            return Err(RosError::Config(format!(
                "command styles '{}' ({}) and '{}' ({}) mix positions and efforts: a hand takes one kind",
                styles[0].as_str(),
                actuation.as_str(),
                other.as_str(),
                other.actuation().as_str()
            )));
        }
        let mut node = RosNode::from_config(config, node_name)?;
        let js_pub: Publisher<JointState> = node.publisher(&config.joint_states_topic, &config.publisher_qos)?;
        let poll = Poll::new().map_err(|e| RosError::Dds(format!("mio poll: {e}")))?;
        let reg = |r: std::io::Result<()>| r.map_err(|e| RosError::Dds(format!("mio register: {e}")));
        let mut topics = Vec::new();
        let mut shadow = Vec::new();
        let mut shadow_scale = [1.0; N_ACTUATORS];
        let effort = styles.contains(&CommandStyle::ShadowEffort);
        if effort || styles.contains(&CommandStyle::Shadow) {
            for (k, a) in hand.actuators().iter().enumerate() {
                let topic = if effort { &a.effort_topic } else { &a.topic };
                let mut s = node.subscription::<Float64>(topic, command_qos)?;
                reg(poll.registry().register(&mut s, Token(k), Interest::READABLE))?;
                shadow.push(s);
                topics.push(topic.clone());
                if effort {
                    shadow_scale[k] = a.effort_of_driver_units(1.0);
                }
            }
        }
        let mut forward = None;
        let forward_topic = match (
            styles.contains(&CommandStyle::Forward),
            styles.contains(&CommandStyle::ForwardEffort),
        ) {
            (true, _) => Some(config.forward_topic()),
            (_, true) => Some(config.forward_effort_topic()),
            _ => None,
        };
        if let Some(topic) = forward_topic {
            let mut s = node.subscription::<Float64MultiArray>(&topic, command_qos)?;
            reg(poll.registry().register(&mut s, TOKEN_FORWARD, Interest::READABLE))?;
            forward = Some(s);
            topics.push(topic);
        }
        let mut trajectory = None;
        if styles.contains(&CommandStyle::Trajectory) {
            let mut s = node.subscription::<JointTrajectory>(&config.trajectory_topic, command_qos)?;
            reg(poll.registry().register(&mut s, TOKEN_TRAJECTORY, Interest::READABLE))?;
            trajectory = Some(s);
            topics.push(config.trajectory_topic.clone());
        }
        Ok(HandSide {
            poll,
            events: Events::with_capacity(64),
            js_pub,
            shadow,
            forward,
            trajectory,
            topics,
            joint_states_topic: config.joint_states_topic.clone(),
            domain_id: config.domain_id,
            names: DRIVER_JOINT_ORDER.iter().map(|s| s.to_string()).collect(),
            driver_index: std::array::from_fn(|k| JOINT_NAMES.iter().position(|n| *n == DRIVER_JOINT_ORDER[k]).expect("a hand joint")),
            actuator_names: hand.actuators().iter().map(|a| a.name).collect(),
            actuation,
            shadow_scale,
            commands: initial,
            shadow_seen: [false; N_ACTUATORS],
            counts: StyleCounts::default(),
            rejected: 0,
            published: 0,
            publish_failures: 0,
            _node: node,
        })
    }

    /// Publishes one joint state: positions (rad), velocities (rad/s) and efforts (N·m), all in
    /// [`JOINT_NAMES`] (URDF) order, sent in [`DRIVER_JOINT_ORDER`] with the names and the
    /// wall-clock stamp. On success the `shadow` topics seen so far are forgotten (a complete
    /// command is then one that answers this state). Returns false if DDS refused it.
    pub fn publish_state(&mut self, position: &[f64; N_JOINTS], velocity: &[f64; N_JOINTS], effort: &[f64; N_JOINTS]) -> bool {
        let pick = |v: &[f64; N_JOINTS]| self.driver_index.iter().map(|&i| v[i]).collect();
        let m = JointState {
            header: Header {
                stamp: Time::now(),
                frame_id: String::new(),
            },
            name: self.names.clone(),
            position: pick(position),
            velocity: pick(velocity),
            effort: pick(effort),
        };
        match self.js_pub.publish(m) {
            Ok(()) => {
                self.published += 1;
                self.shadow_seen = [false; N_ACTUATORS];
                true
            }
            Err(_) => {
                self.publish_failures += 1;
                false
            }
        }
    }

    /// Takes every command message that arrived (non-blocking) into [`HandSide::commands`].
    /// A message that does not decode to finite actuator targets (wrong length, unknown
    /// names, non-finite values) changes nothing and is counted in [`HandSide::rejected`].
    pub fn take(&mut self) -> Taken {
        let mut taken = Taken::default();
        for (k, s) in self.shadow.iter().enumerate() {
            while let Ok(Some((m, info))) = s.take() {
                self.counts.shadow += 1;
                taken.messages += 1;
                taken.source_ns = info.source_timestamp().map(|t| t.to_nanos());
                if m.data.is_finite() {
                    self.commands[k] = m.data * self.shadow_scale[k];
                    self.shadow_seen[k] = true;
                } else {
                    self.rejected += 1;
                }
            }
        }
        if !self.shadow.is_empty() && self.shadow_seen.iter().all(|s| *s) {
            taken.complete = true;
            self.shadow_seen = [false; N_ACTUATORS];
        }
        if let Some(s) = &self.forward {
            while let Ok(Some((m, info))) = s.take() {
                self.counts.forward += 1;
                taken.messages += 1;
                taken.source_ns = info.source_timestamp().map(|t| t.to_nanos());
                let data = m.data.get(m.layout.data_offset as usize..).unwrap_or(&[]);
                if data.len() == N_ACTUATORS && data.iter().all(|v| v.is_finite()) {
                    self.commands.copy_from_slice(data);
                    taken.complete = true;
                } else {
                    self.rejected += 1;
                }
            }
        }
        if let Some(s) = &self.trajectory {
            while let Ok(Some((m, info))) = s.take() {
                self.counts.trajectory += 1;
                taken.messages += 1;
                taken.source_ns = info.source_timestamp().map(|t| t.to_nanos());
                if apply_trajectory(&m, &self.actuator_names, &mut self.commands) {
                    taken.complete = true;
                } else {
                    self.rejected += 1;
                }
            }
        }
        taken
    }

    /// Blocks until a command subscription has data or `timeout` passed (then take with
    /// [`HandSide::take`]; the sources are edge-triggered, so always take after a wait).
    pub fn wait(&mut self, timeout: Duration) -> Result<(), RosError> {
        match self.poll.poll(&mut self.events, Some(timeout)) {
            Err(e) if e.kind() != std::io::ErrorKind::Interrupted => Err(RosError::Dds(format!("mio poll: {e}"))),
            _ => Ok(()),
        }
    }

    /// Takes and waits until a complete command arrived (true) or `timeout` passed (false),
    /// waking at least every `slice` (e.g. to let the caller notice a signal in `keep_going`;
    /// it returning false ends the wait early, with false).
    pub fn wait_command(&mut self, timeout: Duration, slice: Duration, mut keep_going: impl FnMut() -> bool) -> Result<bool, RosError> {
        let deadline = Instant::now() + timeout;
        loop {
            if self.take().complete {
                return Ok(true);
            }
            let now = Instant::now();
            if now >= deadline || !keep_going() {
                return Ok(false);
            }
            self.wait((deadline - now).min(slice))?;
        }
    }

    /// Remote endpoints discovered so far: (subscriptions to the joint-state topic,
    /// publishers on the command topics listened to). Discovery (SPDP/SEDP) takes a moment
    /// after [`HandSide::open`]; a joint state published before the daemon's subscription is
    /// matched is lost (volatile durability), so a lock-step peer waits for both first.
    pub fn discovered(&self) -> (usize, usize) {
        let node = &self._node.node;
        let readers = node.subscription_count(&self.joint_states_topic);
        let writers = self.topics.iter().map(|t| node.publisher_count(t)).sum();
        (readers, writers)
    }

    /// The latest actuator commands (actuator order; the initial ones until a command):
    /// targets (rad) or, in the effort styles, torques (N·m).
    pub fn commands(&self) -> &Commands {
        &self.commands
    }

    /// What [`HandSide::commands`] are: positions or efforts (the styles opened).
    pub fn actuation(&self) -> vm_grasp::Actuation {
        self.actuation
    }

    /// The `shadow` topics not heard from since the last joint state (or complete command).
    pub fn missing_shadow_topics(&self) -> Vec<&str> {
        (0..self.shadow.len())
            .filter(|&k| !self.shadow_seen[k])
            .map(|k| self.topics[k].as_str())
            .collect()
    }

    /// The command topics listened to.
    pub fn command_topics(&self) -> &[String] {
        &self.topics
    }

    /// The joint-state topic.
    pub fn joint_states_topic(&self) -> &str {
        &self.joint_states_topic
    }

    /// The DDS domain.
    pub fn domain_id(&self) -> u16 {
        self.domain_id
    }

    /// Command messages received per style.
    pub fn counts(&self) -> StyleCounts {
        self.counts
    }

    /// Command messages rejected (see [`HandSide::take`]).
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// Joint states published.
    pub fn published(&self) -> u64 {
        self.published
    }

    /// Joint-state publications DDS refused.
    pub fn publish_failures(&self) -> u64 {
        self.publish_failures
    }

    /// The actuator names (the order of [`HandSide::commands`]).
    pub fn actuator_names(&self) -> &[&'static str] {
        &self.actuator_names
    }
}

/// Takes the last point of a trajectory whose joint names are actuator names (any order, a
/// subset allowed). Returns false (and changes nothing) if a name is unknown, the point's
/// length does not match or a value is not finite.
pub fn apply_trajectory(m: &JointTrajectory, actuator_names: &[&str], commands: &mut Commands) -> bool {
    let Some(point) = m.points.last() else { return false };
    if point.positions.len() != m.joint_names.len() || point.positions.iter().any(|v| !v.is_finite()) {
        return false;
    }
    let mut next = *commands;
    for (name, v) in m.joint_names.iter().zip(&point.positions) {
        match actuator_names.iter().position(|a| a == name) {
            Some(k) => next[k] = *v,
            None => return false,
        }
    }
    *commands = next;
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn driver_order_is_a_permutation_of_the_hand_joints() {
        let mut a: Vec<&str> = DRIVER_JOINT_ORDER.to_vec();
        let mut b: Vec<&str> = JOINT_NAMES.to_vec();
        assert_ne!(a, b, "not the URDF order");
        a.sort();
        b.sort();
        assert_eq!(a, b);
    }

    #[test]
    fn trajectories_map_by_actuator_name() {
        let hand = ShadowHand::project_default().unwrap();
        let names: Vec<&str> = hand.actuators().iter().map(|a| a.name).collect();
        let mut c = [0.0; N_ACTUATORS];
        let m = JointTrajectory {
            joint_names: vec!["rh_THJ5".into(), "rh_FFJ0".into()],
            points: vec![crate::msg::JointTrajectoryPoint {
                positions: vec![0.5, 1.5],
                ..Default::default()
            }],
            ..Default::default()
        };
        assert!(apply_trajectory(&m, &names, &mut c));
        assert_eq!(c[hand.actuator_index("THJ5").unwrap()], 0.5);
        assert_eq!(c[hand.actuator_index("FFJ0").unwrap()], 1.5);
        let mut bad = m.clone();
        bad.joint_names[0] = "rh_XXJ9".into();
        assert!(!apply_trajectory(&bad, &names, &mut c));
        let mut bad = m;
        bad.points[0].positions[1] = f64::NAN;
        assert!(!apply_trajectory(&bad, &names, &mut c));
    }
}
