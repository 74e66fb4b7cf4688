//! [`RosPort`]: the DDS hand backend behind [`HandPort`].
//!
//! The port is driven by the daemon's I/O thread, and all DDS work (decode, encode, publish,
//! and their allocations) happens on that thread, inside [`HandPort::poll`] and
//! [`HandPort::send`]; the control thread never touches the port. RustDDS runs its own
//! network threads underneath.
//! * [`HandPort::poll`] waits in a mio poll on the joint-state subscription (edge-triggered:
//!   it drains until `None`), maps each message by name and returns it, or the fault it is.
//! * [`HandPort::send`] publishes the commands in the configured style at once; the virtual
//!   joint states and the loop statistics of every `state_decimation`-th output follow
//!   `state_delay_us` later (from `poll`), off the state-to-command path.
//! * [`PortWaker::wake`] (allocation-free, any thread) makes a blocked `poll` return `None`
//!   at once, e.g. when the control thread has a new output for `send`.
//! * Run-time commands are parsed and validated inside `poll` and queued for
//!   [`RosPort::take_command`] or a [`CommandQueue`] moved to another thread.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::Arc;
use std::time::{Duration, Instant};

use ros2_client::{Publisher, Subscription};
use rustdds::mio1::{Events, Interest, Poll, Token, Waker};
use serde::Serialize;
use vm_grasp::{ShadowHand, JOINT_NAMES, N_JOINTS};

use super::commands::{self, CommandError, RuntimeCommand};
use super::config::{CommandStyle, RosConfig};
use super::msg::{Float64, Float64MultiArray, Header, JointState, JointTrajectory, JointTrajectoryPoint, StringMsg, Time};
use super::node::RosNode;
use super::RosError;
use crate::io::{HandPort, InputFault, MeasuredState, Output};

/// Index layout of the loop-statistics message (`std_msgs/Float64MultiArray`, one dimension
/// labelled [`LOOP_STATS_LABEL`]). Counters are totals since the port opened.
pub const LOOP_STATS_LAYOUT: [&str; 16] = [
    "seq",
    "time_s",
    "period_s",
    "exec_s",
    "energy_j",
    "faults",
    "joint_states_received",
    "dropped_non_finite",
    "dropped_missing_joint",
    "dropped_unknown_joint",
    "dropped_malformed",
    "dropped_overrun",
    "outputs_published",
    "publish_failures",
    "runtime_commands_accepted",
    "runtime_commands_rejected",
];

/// Label of the loop-statistics dimension (names the layout version).
pub const LOOP_STATS_LABEL: &str = "hand_daemon_loop_stats_v1";

const STATE_QUEUE: usize = 256;
const COMMAND_QUEUE: usize = 64;
const TOKEN_JOINT_STATES: Token = Token(0);
const TOKEN_WAKE: Token = Token(1);
const TOKEN_COMMANDS: Token = Token(2);
/// Run-time command topics are drained at least this often, whatever the events said.
const COMMAND_SWEEP: Duration = Duration::from_millis(100);

/// The port's counters (totals since it opened).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct PortStats {
    /// Joint-state messages taken from DDS (good and bad).
    pub joint_states_received: u64,
    /// Good joint states handed to [`HandPort::poll`].
    pub joint_states_accepted: u64,
    /// Dropped messages by [`InputFault::kind_index`]: non-finite, missing, unknown, malformed.
    pub dropped: [u64; 4],
    /// Joint states (or faults) discarded, oldest first, because more than the queue's
    /// capacity (256) arrived between two `poll` calls.
    pub dropped_overrun: u64,
    /// Outputs published (commands, and the virtual hand/statistics as decimated).
    pub outputs_published: u64,
    /// Failed publish calls (e.g. a reliable send window that stayed full), and command-result
    /// lines dropped unpublished because 64 were already waiting ([`ResultSender::send`]).
    pub publish_failures: u64,
    /// Run-time commands accepted and queued.
    pub commands_accepted: u64,
    /// Run-time commands rejected (bad content, or the queue was full).
    pub commands_rejected: u64,
}

#[derive(Default)]
struct Counters {
    received: AtomicU64,
    accepted: AtomicU64,
    dropped: [AtomicU64; 4],
    overrun: AtomicU64,
    published: AtomicU64,
    publish_failures: AtomicU64,
    commands_accepted: AtomicU64,
    commands_rejected: AtomicU64,
}

impl Counters {
    fn snapshot(&self) -> PortStats {
        let l = |a: &AtomicU64| a.load(Ordering::Relaxed);
        PortStats {
            joint_states_received: l(&self.received),
            joint_states_accepted: l(&self.accepted),
            dropped: std::array::from_fn(|i| l(&self.dropped[i])),
            dropped_overrun: l(&self.overrun),
            outputs_published: l(&self.published),
            publish_failures: l(&self.publish_failures),
            commands_accepted: l(&self.commands_accepted),
            commands_rejected: l(&self.commands_rejected),
        }
    }
}

fn inc(a: &AtomicU64) {
    a.fetch_add(1, Ordering::Relaxed);
}

/// The first values of an object array, for a report (never all of a huge one).
fn array_excerpt(data: &[f64]) -> String {
    const SHOWN: usize = 12;
    let mut text = format!("{:?}", &data[..data.len().min(SHOWN)]);
    if data.len() > SHOWN {
        text.truncate(text.len() - 1);
        text.push_str(&format!(", … ({} values)]", data.len()));
    }
    text
}

/// Maps a joint-state message by name to [`JOINT_NAMES`] order. Any order is accepted; every
/// hand joint must appear exactly once with a finite position (and velocity, if velocities are
/// given). `ignore_unknown` skips names that are not hand joints (e.g. an arm's) instead of
/// rejecting the message.
pub fn map_joint_state(m: &JointState, ignore_unknown: bool, stamp_s: f64) -> Result<MeasuredState, InputFault> {
    let n = m.name.len();
    if m.position.len() != n || !(m.velocity.is_empty() || m.velocity.len() == n) {
        return Err(InputFault::Malformed);
    }
    let mut state = MeasuredState {
        stamp_s,
        position: [0.0; N_JOINTS],
        velocity: [0.0; N_JOINTS],
    };
    let mut seen = [false; N_JOINTS];
    for (k, name) in m.name.iter().enumerate() {
        let Some(i) = JOINT_NAMES.iter().position(|j| j == name) else {
            if ignore_unknown {
                continue;
            }
            return Err(InputFault::Unknown);
        };
        if seen[i] {
            return Err(InputFault::Malformed);
        }
        seen[i] = true;
        let q = m.position[k];
        let qd = m.velocity.get(k).copied().unwrap_or(0.0);
        if !(q.is_finite() && qd.is_finite()) {
            return Err(InputFault::NonFinite { joint: JOINT_NAMES[i] });
        }
        state.position[i] = q;
        state.velocity[i] = qd;
    }
    if let Some(i) = seen.iter().position(|s| !s) {
        return Err(InputFault::Missing { joint: JOINT_NAMES[i] });
    }
    Ok(state)
}

/// Run-time commands, consumable from any one thread ([`CommandQueue::take_command`] is
/// non-blocking and allocation-free; dropping a command may free its heap parts).
pub struct CommandQueue {
    rx: Receiver<RuntimeCommand>,
}

impl CommandQueue {
    /// The next validated command, if any. Never blocks.
    pub fn take_command(&self) -> Option<RuntimeCommand> {
        self.rx.try_recv().ok()
    }

    /// Waits up to `timeout` for the next command.
    pub fn wait_command(&self, timeout: Duration) -> Option<RuntimeCommand> {
        self.rx.recv_timeout(timeout).ok()
    }
}

/// Publishes lines on the command-result topic from another thread (the command thread's
/// verdicts); the port's I/O thread publishes them inside [`HandPort::poll`].
#[derive(Clone)]
pub struct ResultSender {
    tx: SyncSender<String>,
    waker: Arc<Waker>,
    counters: Arc<Counters>,
}

impl ResultSender {
    /// Queues `line` for the command-result topic; if 64 are already waiting it is dropped
    /// and counted as a publish failure ([`PortStats::publish_failures`]).
    pub fn send(&self, line: String) {
        if self.tx.try_send(line).is_ok() {
            let _ = self.waker.wake();
        } else {
            inc(&self.counters.publish_failures);
        }
    }
}

/// Wakes a [`RosPort`] blocked in [`HandPort::poll`] (which then returns `None`). Cloneable,
/// usable from any thread, allocation-free (one `write(2)` to an eventfd).
#[derive(Clone)]
pub struct PortWaker(Arc<Waker>);

impl PortWaker {
    /// Makes the current (or next) `poll` return `None` without waiting.
    pub fn wake(&self) {
        let _ = self.0.wake();
    }
}

/// Reads a port's counters from any thread.
#[derive(Clone)]
pub struct StatsHandle(Arc<Counters>);

impl StatsHandle {
    /// The counters so far.
    pub fn stats(&self) -> PortStats {
        self.0.snapshot()
    }
}

/// An output's virtual joint states and loop statistics, published at `due`.
struct DelayedState {
    due: Instant,
    output: Output,
    /// When its commands went out (the virtual joint states' header stamp).
    sent: Time,
    /// Outputs published when its commands went out (this one included).
    outputs_published: u64,
}

enum CommandPublishers {
    /// The 20 per-actuator topics, each value × its factor (1; `shadow_effort`: driver units
    /// per N·m).
    Shadow(Vec<Publisher<Float64>>, vm_grasp::Commands),
    Forward(Publisher<Float64MultiArray>),
    Trajectory(Publisher<JointTrajectory>),
}

/// The DDS hand backend: one ROS 2 node on its own participant.
pub struct RosPort {
    poll: Poll,
    events: Events,
    waker: Arc<Waker>,
    joint_states: Subscription<JointState>,
    grasp: Subscription<StringMsg>,
    profile: Subscription<StringMsg>,
    object: Subscription<Float64MultiArray>,
    object_spec: Subscription<StringMsg>,
    command_pub: CommandPublishers,
    virtual_pub: Publisher<JointState>,
    stats_pub: Publisher<Float64MultiArray>,
    result_pub: Publisher<StringMsg>,
    /// Joint states (and faults) taken from DDS, not yet returned by `poll`.
    pending: VecDeque<Result<MeasuredState, InputFault>>,
    commands_ready: bool,
    last_sweep: Instant,
    actuator_names: Vec<String>,
    joint_names: Vec<String>,
    trajectory_time: super::msg::Duration,
    decimation: u32,
    outputs: u64,
    state_delay: Duration,
    /// The virtual joint states and loop statistics waiting for their time ([`RosConfig::state_delay_us`]).
    delayed_state: Option<DelayedState>,
    ignore_unknown: bool,
    grasp_topic: String,
    profile_topic: String,
    object_topic: String,
    object_spec_topic: String,
    command_tx: SyncSender<RuntimeCommand>,
    commands: Option<CommandQueue>,
    result_tx: SyncSender<String>,
    result_rx: Receiver<String>,
    /// The queue's consumer reports accepted commands itself (only parse rejections here).
    consumer_reports: bool,
    counters: Arc<Counters>,
    // Last: dropped after every entity created on it.
    _node: RosNode,
}

impl RosPort {
    /// Opens the DDS participant (domain, loopback as configured), creates the joint-state
    /// subscription, the command publishers of the configured style, the virtual joint-state,
    /// statistics and command-result publishers and the run-time command subscriptions.
    pub fn open(config: &RosConfig, hand: &ShadowHand) -> Result<RosPort, RosError> {
        config.validate()?;
        let mut node = RosNode::from_config(config, &config.node_name)?;
        let pq = config.publisher_qos;
        let cq = config.command_qos;
        let mut joint_states = node.subscription::<JointState>(&config.joint_states_topic, &config.subscription_qos)?;
        let mut grasp = node.subscription::<StringMsg>(&config.grasp_topic, &cq)?;
        let mut profile = node.subscription::<StringMsg>(&config.profile_topic, &cq)?;
        let mut object = node.subscription::<Float64MultiArray>(&config.object_topic, &cq)?;
        let mut object_spec = node.subscription::<StringMsg>(&config.object_spec_topic, &cq)?;
        let command_pub = match config.command_style {
            CommandStyle::Shadow => CommandPublishers::Shadow(
                hand.actuators()
                    .iter()
                    .map(|a| node.publisher::<Float64>(&a.topic, &pq))
                    .collect::<Result<_, _>>()?,
                [1.0; vm_grasp::N_ACTUATORS],
            ),
            CommandStyle::ShadowEffort => CommandPublishers::Shadow(
                hand.actuators()
                    .iter()
                    .map(|a| node.publisher::<Float64>(&a.effort_topic, &pq))
                    .collect::<Result<_, _>>()?,
                std::array::from_fn(|k| hand.actuators()[k].driver_units(1.0)),
            ),
            CommandStyle::Forward => CommandPublishers::Forward(node.publisher(&config.forward_topic(), &pq)?),
            CommandStyle::ForwardEffort => CommandPublishers::Forward(node.publisher(&config.forward_effort_topic(), &pq)?),
            CommandStyle::Trajectory => CommandPublishers::Trajectory(node.publisher(&config.trajectory_topic, &pq)?),
        };
        let virtual_pub = node.publisher::<JointState>(&config.virtual_joint_states_topic, &pq)?;
        let stats_pub = node.publisher::<Float64MultiArray>(&config.loop_stats_topic, &pq)?;
        let result_pub = node.publisher::<StringMsg>(&config.command_result_topic, &pq)?;
        let poll = Poll::new().map_err(|e| RosError::Dds(format!("mio poll: {e}")))?;
        let registry = poll.registry();
        let reg = |r: std::io::Result<()>| r.map_err(|e| RosError::Dds(format!("mio register: {e}")));
        reg(registry.register(&mut joint_states, TOKEN_JOINT_STATES, Interest::READABLE))?;
        reg(registry.register(&mut grasp, TOKEN_COMMANDS, Interest::READABLE))?;
        reg(registry.register(&mut profile, TOKEN_COMMANDS, Interest::READABLE))?;
        reg(registry.register(&mut object, TOKEN_COMMANDS, Interest::READABLE))?;
        reg(registry.register(&mut object_spec, TOKEN_COMMANDS, Interest::READABLE))?;
        let waker = Arc::new(Waker::new(registry, TOKEN_WAKE).map_err(|e| RosError::Dds(format!("mio waker: {e}")))?);
        let (command_tx, command_rx) = sync_channel(COMMAND_QUEUE);
        let (result_tx, result_rx) = sync_channel(COMMAND_QUEUE);
        Ok(RosPort {
            poll,
            events: Events::with_capacity(16),
            waker,
            joint_states,
            grasp,
            profile,
            object,
            object_spec,
            command_pub,
            virtual_pub,
            stats_pub,
            result_pub,
            pending: VecDeque::with_capacity(STATE_QUEUE),
            commands_ready: true,
            last_sweep: Instant::now(),
            actuator_names: hand.actuators().iter().map(|a| a.name.to_owned()).collect(),
            joint_names: JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
            trajectory_time: super::msg::Duration::from_secs_f64(config.trajectory_time_from_start_s),
            decimation: config.state_decimation,
            outputs: 0,
            state_delay: Duration::from_micros(config.state_delay_us.into()),
            delayed_state: None,
            ignore_unknown: config.ignore_unknown_joints,
            grasp_topic: config.grasp_topic.clone(),
            profile_topic: config.profile_topic.clone(),
            object_topic: config.object_topic.clone(),
            object_spec_topic: config.object_spec_topic.clone(),
            command_tx,
            commands: Some(CommandQueue { rx: command_rx }),
            result_tx,
            result_rx,
            consumer_reports: false,
            counters: Arc::new(Counters::default()),
            _node: node,
        })
    }

    /// The next run-time command, if any (non-blocking; commands are taken from DDS inside
    /// [`HandPort::poll`]). `None` also after [`RosPort::command_queue`] moved the queue.
    pub fn take_command(&mut self) -> Option<RuntimeCommand> {
        self.commands.as_ref().and_then(CommandQueue::take_command)
    }

    /// Moves the run-time command queue out, to consume it on another thread (once).
    pub fn command_queue(&mut self) -> Option<CommandQueue> {
        self.commands.take()
    }

    /// Moves the run-time command queue out (once) with a [`ResultSender`]: the consumer then
    /// reports each command's outcome on the command-result topic itself ("accepted …" /
    /// "rejected …: reason"); the port reports only the commands it could not parse.
    pub fn command_queue_with_results(&mut self) -> Option<(CommandQueue, ResultSender)> {
        let queue = self.commands.take()?;
        self.consumer_reports = true;
        Some((
            queue,
            ResultSender {
                tx: self.result_tx.clone(),
                waker: self.waker.clone(),
                counters: self.counters.clone(),
            },
        ))
    }

    fn publish_results(&mut self) {
        while let Ok(line) = self.result_rx.try_recv() {
            if self.result_pub.publish(StringMsg { data: line }).is_err() {
                inc(&self.counters.publish_failures);
            }
        }
    }

    /// A handle that interrupts a blocked [`HandPort::poll`] from any thread.
    pub fn waker(&self) -> PortWaker {
        PortWaker(self.waker.clone())
    }

    /// The counters so far.
    pub fn stats(&self) -> PortStats {
        self.counters.snapshot()
    }

    /// A cloneable handle reading the counters from any thread.
    pub fn stats_handle(&self) -> StatsHandle {
        StatsHandle(self.counters.clone())
    }

    fn drain_joint_states(&mut self) {
        let mut errors = 0;
        loop {
            let item = match self.joint_states.take() {
                Ok(Some((m, _info))) => {
                    inc(&self.counters.received);
                    map_joint_state(&m, self.ignore_unknown, crate::io::now_s())
                }
                Ok(None) => break,
                Err(_) => {
                    inc(&self.counters.received);
                    errors += 1;
                    Err(InputFault::Malformed)
                }
            };
            match &item {
                Ok(_) => inc(&self.counters.accepted),
                Err(f) => inc(&self.counters.dropped[f.kind_index()]),
            }
            if self.pending.len() == STATE_QUEUE {
                self.pending.pop_front();
                inc(&self.counters.overrun);
            }
            self.pending.push_back(item);
            if errors > 64 {
                break;
            }
        }
    }

    fn publish(&mut self, out: &Output) {
        self.outputs += 1;
        let n = self.outputs;
        let mut ok = true;
        match &self.command_pub {
            CommandPublishers::Shadow(pubs, factor) => {
                for ((p, c), f) in pubs.iter().zip(out.commands).zip(factor) {
                    ok &= p.publish(Float64 { data: c * f }).is_ok();
                }
            }
            CommandPublishers::Forward(p) => {
                ok &= p.publish(Float64MultiArray::vector("actuators", out.commands.to_vec())).is_ok();
            }
            CommandPublishers::Trajectory(p) => {
                let m = JointTrajectory {
                    header: Header::default(),
                    joint_names: self.actuator_names.clone(),
                    points: vec![JointTrajectoryPoint {
                        positions: out.commands.to_vec(),
                        time_from_start: self.trajectory_time,
                        ..Default::default()
                    }],
                };
                ok &= p.publish(m).is_ok();
            }
        }
        inc(&self.counters.published);
        if !ok {
            inc(&self.counters.publish_failures);
        }
        if n.is_multiple_of(self.decimation as u64) || n == 1 {
            // The predecessor's (late only if this thread was held up) go first: none is lost.
            self.publish_delayed_state(None);
            let delayed = DelayedState {
                due: Instant::now() + self.state_delay,
                output: *out,
                sent: Time::now(),
                outputs_published: self.counters.published.load(Ordering::Relaxed),
            };
            if self.state_delay.is_zero() {
                self.publish_state(&delayed);
            } else {
                self.delayed_state = Some(delayed);
            }
        }
    }

    /// Publishes the delayed virtual joint states and loop statistics, if any: when due by
    /// `now`, or at once with `None`.
    fn publish_delayed_state(&mut self, now: Option<Instant>) {
        if self.delayed_state.as_ref().is_some_and(|d| now.is_none_or(|t| d.due <= t)) {
            if let Some(d) = self.delayed_state.take() {
                self.publish_state(&d);
            }
        }
    }

    /// The virtual joint states and loop statistics of one output.
    fn publish_state(&mut self, delayed: &DelayedState) {
        let out = &delayed.output;
        let mut ok = true;
        let m = JointState {
            header: Header {
                stamp: delayed.sent,
                frame_id: String::new(),
            },
            name: self.joint_names.clone(),
            position: out.virtual_q.to_vec(),
            velocity: Vec::new(),
            effort: Vec::new(),
        };
        ok &= self.virtual_pub.publish(m).is_ok();
        let s = self.counters.snapshot();
        let values = [
            out.seq as f64,
            out.time_s,
            out.period_s,
            out.exec_s,
            out.energy_j,
            out.faults as f64,
            s.joint_states_received as f64,
            s.dropped[0] as f64,
            s.dropped[1] as f64,
            s.dropped[2] as f64,
            s.dropped[3] as f64,
            s.dropped_overrun as f64,
            delayed.outputs_published as f64,
            s.publish_failures as f64,
            s.commands_accepted as f64,
            s.commands_rejected as f64,
        ];
        ok &= self
            .stats_pub
            .publish(Float64MultiArray::vector(LOOP_STATS_LABEL, values.to_vec()))
            .is_ok();
        if !ok {
            inc(&self.counters.publish_failures);
        }
    }

    fn drain_commands(&mut self) {
        // (topic, parse result) of everything that arrived.
        let mut arrived: Vec<(String, String, Result<RuntimeCommand, CommandError>)> = Vec::new();
        for _ in 0..64 {
            match self.grasp.take() {
                Ok(Some((m, _))) => arrived.push((self.grasp_topic.clone(), m.data.clone(), commands::parse_grasp(&m.data))),
                Ok(None) => break,
                Err(e) => arrived.push((
                    self.grasp_topic.clone(),
                    String::new(),
                    Err(CommandError::Undecodable(e.to_string())),
                )),
            }
        }
        for _ in 0..64 {
            match self.profile.take() {
                Ok(Some((m, _))) => arrived.push((self.profile_topic.clone(), m.data.clone(), commands::parse_profile(&m.data))),
                Ok(None) => break,
                Err(e) => arrived.push((
                    self.profile_topic.clone(),
                    String::new(),
                    Err(CommandError::Undecodable(e.to_string())),
                )),
            }
        }
        for _ in 0..64 {
            match self.object.take() {
                Ok(Some((m, _))) => arrived.push((self.object_topic.clone(), array_excerpt(&m.data), commands::parse_object_array(&m))),
                Ok(None) => break,
                Err(e) => arrived.push((
                    self.object_topic.clone(),
                    String::new(),
                    Err(CommandError::Undecodable(e.to_string())),
                )),
            }
        }
        for _ in 0..64 {
            match self.object_spec.take() {
                Ok(Some((m, _))) => arrived.push((self.object_spec_topic.clone(), m.data.clone(), commands::parse_object_spec(&m.data))),
                Ok(None) => break,
                Err(e) => arrived.push((
                    self.object_spec_topic.clone(),
                    String::new(),
                    Err(CommandError::Undecodable(e.to_string())),
                )),
            }
        }
        for (topic, text, result) in arrived {
            let report = match result {
                Ok(command) => {
                    let what = command.describe();
                    match self.command_tx.try_send(command) {
                        Ok(()) if self.consumer_reports => {
                            inc(&self.counters.commands_accepted);
                            continue;
                        }
                        Ok(()) => {
                            inc(&self.counters.commands_accepted);
                            format!("accepted {what}")
                        }
                        Err(_) => {
                            inc(&self.counters.commands_rejected);
                            format!(
                                "rejected {topic} '{}': the command queue is full",
                                commands::excerpt(&text, commands::MAX_ECHO_CHARS)
                            )
                        }
                    }
                }
                Err(reason) => {
                    inc(&self.counters.commands_rejected);
                    format!(
                        "rejected {topic} '{}': {reason}",
                        commands::excerpt(&text, commands::MAX_ECHO_CHARS)
                    )
                }
            };
            let report = commands::bounded_report(report);
            crate::console::warn(format_args!("ros: {report}"));
            if self.result_pub.publish(StringMsg { data: report }).is_err() {
                inc(&self.counters.publish_failures);
            }
        }
    }
}

impl HandPort for RosPort {
    fn poll(&mut self, timeout: Duration) -> Option<Result<MeasuredState, InputFault>> {
        let deadline = Instant::now() + timeout;
        loop {
            // Edge-triggered sources: whatever woke us (or not), drain until `None`.
            self.drain_joint_states();
            self.publish_results();
            let now = Instant::now();
            self.publish_delayed_state(Some(now));
            if self.commands_ready || self.last_sweep.elapsed() >= COMMAND_SWEEP {
                self.commands_ready = false;
                self.last_sweep = Instant::now();
                self.drain_commands();
            }
            if let Some(item) = self.pending.pop_front() {
                return Some(item);
            }
            if now >= deadline {
                return None;
            }
            let mut wait = (deadline - now).min(COMMAND_SWEEP);
            if let Some(d) = &self.delayed_state {
                wait = wait.min(d.due.saturating_duration_since(now));
            }
            if let Err(e) = self.poll.poll(&mut self.events, Some(wait)) {
                if e.kind() != std::io::ErrorKind::Interrupted {
                    crate::console::warn(format_args!("ros: poll failed: {e}"));
                    return None;
                }
            }
            let mut woken = false;
            for event in self.events.iter() {
                match event.token() {
                    TOKEN_WAKE => woken = true,
                    TOKEN_COMMANDS => self.commands_ready = true,
                    _ => {}
                }
            }
            if woken {
                self.drain_joint_states();
                return self.pending.pop_front();
            }
        }
    }

    fn send(&mut self, output: &Output) {
        self.publish(output);
    }

    fn flush(&mut self) {
        self.publish_delayed_state(None);
    }

    fn output_waker(&self) -> Option<crate::io::OutputWaker> {
        let waker = self.waker.clone();
        Some(Arc::new(move || {
            let _ = waker.wake();
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn full_state() -> JointState {
        // Reverse of the URDF order: mapping must be by name.
        let names: Vec<String> = JOINT_NAMES.iter().rev().map(|s| s.to_string()).collect();
        JointState {
            header: Header::default(),
            position: (0..N_JOINTS).map(|i| i as f64 * 0.01).collect(),
            velocity: (0..N_JOINTS).map(|i| -(i as f64)).collect(),
            effort: vec![0.0; N_JOINTS],
            name: names,
        }
    }

    #[test]
    fn maps_by_name_in_any_order() {
        let s = map_joint_state(&full_state(), false, 1.5).unwrap();
        assert_eq!(s.stamp_s, 1.5);
        // JOINT_NAMES[0] came last in the message.
        assert!((s.position[0] - 0.23).abs() < 1e-12);
        assert_eq!(s.velocity[0], -23.0);
        assert_eq!(s.position[N_JOINTS - 1], 0.0);
        let mut no_velocity = full_state();
        no_velocity.velocity.clear();
        assert_eq!(map_joint_state(&no_velocity, false, 0.0).unwrap().velocity, [0.0; N_JOINTS]);
    }

    #[test]
    fn bad_messages_are_named() {
        let mut m = full_state();
        m.position[3] = f64::NAN;
        assert_eq!(map_joint_state(&m, false, 0.0), Err(InputFault::NonFinite { joint: "rh_THJ4" }));
        let mut m = full_state();
        m.velocity[0] = f64::INFINITY;
        assert_eq!(map_joint_state(&m, false, 0.0), Err(InputFault::NonFinite { joint: "rh_THJ1" }));
        let mut m = full_state();
        m.name.remove(5);
        m.position.remove(5);
        m.velocity.remove(5);
        assert_eq!(
            map_joint_state(&m, false, 0.0),
            Err(InputFault::Missing {
                joint: JOINT_NAMES[N_JOINTS - 6]
            })
        );
        let mut m = full_state();
        m.name.push("arm_joint_1".into());
        m.position.push(0.0);
        m.velocity.push(0.0);
        assert_eq!(map_joint_state(&m, false, 0.0), Err(InputFault::Unknown));
        assert!(map_joint_state(&m, true, 0.0).is_ok(), "unknown names may be ignored");
        let mut m = full_state();
        m.position.pop();
        assert_eq!(map_joint_state(&m, false, 0.0), Err(InputFault::Malformed));
        let mut m = full_state();
        m.velocity.pop();
        assert_eq!(map_joint_state(&m, false, 0.0), Err(InputFault::Malformed));
        let mut m = full_state();
        m.name[1] = m.name[0].clone();
        assert_eq!(map_joint_state(&m, false, 0.0), Err(InputFault::Malformed));
    }
}
