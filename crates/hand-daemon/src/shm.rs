//! The daemon's state in shared memory: one [`StateRecord`] per control tick on an iceoryx2
//! publish-subscribe service (default [`DEFAULT_SERVICE`], `[shm] service` in
//! `configs/daemon.toml`, `hand-daemon run --shm-service NAME`).
//!
//! * [`ShmPublisher`] — the publisher thread. The control thread only offers each record to a
//!   [`Tap`] (wait-free, allocation-free); this thread pops the tap and publishes, so iceoryx2
//!   (whose loans allocate) never runs on the control thread.
//! * [`StateSubscriber`] — a subscriber for other processes and crates (`hand-daemon watch`,
//!   the Python bindings): [`StateSubscriber::try_recv`], [`StateSubscriber::recv_timeout`].
//!
//! # Quality of service ([`service_builder`], the same for both sides)
//! * **Safe overflow**: a subscriber whose buffer is full loses its *oldest* sample. The
//!   publisher never waits for a subscriber, so an absent, slow (never reading) or crashed
//!   subscriber cannot slow the publisher, let alone the control loop.
//! * History of [`HISTORY_SIZE`] records (a late subscriber can ask for the latest ones), at
//!   most [`MAX_BUFFER_SIZE`] buffered records per subscriber, [`MAX_SUBSCRIBERS`] subscribers,
//!   [`MAX_PUBLISHERS`] publisher (one daemon per service name).
//! * Payload type name [`TYPE_NAME`], size and alignment checked by iceoryx2 when a port opens
//!   the service; readers check [`StateRecord::version`] against
//!   [`crate::state_record::STATE_RECORD_VERSION`].
//!
//! # Stale resources
//! A process killed with SIGKILL leaves its node's files in `/dev/shm` and `/tmp/iceoryx2`.
//! iceoryx2 removes the resources of dead nodes whenever a node is created or dropped; the
//! publisher also calls [`Node::try_cleanup_dead_nodes`] at start and once a second, so a
//! crashed subscriber's connection is released while the daemon runs, and a daemon restarted
//! after a crash opens its service again.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::Builder as PubSubBuilder;
use serde::Serialize;

use crate::state_record::{phase, StateRecord, Tap};

/// The default service name.
pub const DEFAULT_SERVICE: &str = crate::config::DEFAULT_SHM_SERVICE;
/// The payload's type name on the service (`ZeroCopySend::type_name`); Python and other
/// readers declare the same name.
pub const TYPE_NAME: &str = crate::state_record::STATE_RECORD_TYPE_NAME;
/// Records the publisher keeps for late subscribers.
pub const HISTORY_SIZE: usize = 16;
/// The largest subscriber buffer (records).
pub const MAX_BUFFER_SIZE: usize = 256;
/// Subscribers at once.
pub const MAX_SUBSCRIBERS: usize = 8;
/// Publishers at once: one daemon per service name.
pub const MAX_PUBLISHERS: usize = 1;
/// Nodes (processes) that may open the service at once.
pub const MAX_NODES: usize = 16;

/// A shared-memory error (service name, service creation, ports).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ShmError(pub String);

fn err(what: &str, service: &str, e: impl std::fmt::Debug) -> ShmError {
    ShmError(format!("shared memory service '{service}': {what}: {e:?}"))
}

/// Checks a service name (non-empty, at most 255 bytes, not `iox2://…`).
pub fn service_name(name: &str) -> Result<ServiceName, ShmError> {
    ServiceName::new(name).map_err(|e| ShmError(format!("invalid shared memory service name '{name}': {e}")))
}

/// The service with the daemon's quality of service (both sides use it, so either may create
/// the service and the other opens it).
pub fn service_builder<S: iceoryx2::service::Service>(node: &Node<S>, name: &ServiceName) -> PubSubBuilder<StateRecord, (), S> {
    node.service_builder(name)
        .publish_subscribe::<StateRecord>()
        .enable_safe_overflow(true)
        .history_size(HISTORY_SIZE)
        .subscriber_max_buffer_size(MAX_BUFFER_SIZE)
        .subscriber_max_borrowed_samples(2)
        .max_subscribers(MAX_SUBSCRIBERS)
        .max_publishers(MAX_PUBLISHERS)
        .max_nodes(MAX_NODES)
}

fn quiet_logs() {
    // iceoryx2 logs to stderr: errors only unless IOX2_LOG_LEVEL says otherwise (its warning
    // that no config file was found would precede the daemon's own lines).
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| set_log_level_from_env_or(LogLevel::Error));
}

fn node<S: iceoryx2::service::Service>(name: &str, signals: SignalHandlingMode) -> Result<Node<S>, ShmError> {
    quiet_logs();
    let node_name = NodeName::new(name).map_err(|e| ShmError(format!("node name '{name}': {e:?}")))?;
    NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(signals)
        .create::<S>()
        .map_err(|e| ShmError(format!("cannot create an iceoryx2 node (is /dev/shm writable?): {e:?}")))
}

/// What the publisher thread did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct PublisherStats {
    /// Records published.
    pub published: u64,
    /// Records iceoryx2 failed to send (loan or delivery error).
    pub send_errors: u64,
    /// Dead nodes whose stale resources were removed.
    pub dead_nodes_cleaned: u64,
}

/// The publisher thread: pops a [`Tap`] and publishes each record on the service.
///
/// It polls the tap every `poll` (a subscriber sees a record at most about `poll` after its
/// tick) and drains it completely when stopped, so every record the control thread offered
/// before [`ShmPublisher::stop`] is either published or counted as dropped by the tap.
pub struct ShmPublisher {
    service: String,
    stop: Arc<AtomicBool>,
    published: Arc<AtomicU64>,
    thread: Option<JoinHandle<PublisherStats>>,
}

impl ShmPublisher {
    /// Creates the node, the service and the publisher on a new thread `hand-shm` and starts
    /// publishing what `tap` receives. Fails (with the reason) when the service cannot be
    /// opened, e.g. another daemon publishes on it already.
    pub fn start(service: &str, tap: Arc<Tap>, poll: Duration) -> Result<Self, ShmError> {
        let name = service_name(service)?;
        let stop = Arc::new(AtomicBool::new(false));
        let published = Arc::new(AtomicU64::new(0));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let thread = {
            let (stop, published, service) = (stop.clone(), published.clone(), service.to_string());
            std::thread::Builder::new()
                .name("hand-shm".into())
                .spawn(move || {
                    let setup = || -> Result<_, ShmError> {
                        let node = node::<ipc::Service>("hand_daemon", SignalHandlingMode::Disabled)?;
                        let cleaned = node.try_cleanup_dead_nodes().cleanups;
                        let port_factory = service_builder(&node, &name)
                            .open_or_create()
                            .map_err(|e| err("cannot open or create", &service, e))?;
                        let publisher = port_factory
                            .publisher_builder()
                            .backpressure_strategy(BackpressureStrategy::DiscardData)
                            .create()
                            .map_err(|e| err("cannot create the publisher (another daemon on it?)", &service, e))?;
                        Ok((node, port_factory, publisher, cleaned))
                    };
                    match setup() {
                        Ok((node, _port_factory, publisher, cleaned)) => {
                            let _ = ready_tx.send(Ok(()));
                            publish_loop(&node, &publisher, &tap, &stop, &published, poll, cleaned)
                        }
                        Err(e) => {
                            let _ = ready_tx.send(Err(e));
                            PublisherStats::default()
                        }
                    }
                })
                .map_err(|e| ShmError(format!("cannot start the shared memory thread: {e}")))?
        };
        match ready_rx.recv() {
            Ok(Ok(())) => Ok(ShmPublisher {
                service: service.to_string(),
                stop,
                published,
                thread: Some(thread),
            }),
            Ok(Err(e)) => {
                let _ = thread.join();
                Err(e)
            }
            Err(_) => {
                let _ = thread.join();
                Err(ShmError("the shared memory thread panicked while starting".into()))
            }
        }
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }

    /// Records published so far.
    pub fn published(&self) -> u64 {
        self.published.load(Ordering::Relaxed)
    }

    /// Publishes what is left in the tap, closes the service and returns the counts. Call it
    /// after the control thread stopped offering records.
    pub fn stop(mut self) -> PublisherStats {
        self.stop.store(true, Ordering::Release);
        self.thread.take().and_then(|t| t.join().ok()).unwrap_or_default()
    }
}

impl Drop for ShmPublisher {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn publish_loop(
    node: &Node<ipc::Service>,
    publisher: &Publisher<ipc::Service, StateRecord, ()>,
    tap: &Tap,
    stop: &AtomicBool,
    published: &AtomicU64,
    poll: Duration,
    cleaned: u64,
) -> PublisherStats {
    let mut stats = PublisherStats {
        dead_nodes_cleaned: cleaned,
        ..PublisherStats::default()
    };
    let mut last_cleanup = Instant::now();
    loop {
        // Read the flag before draining: everything offered before it was set is drained.
        let stopping = stop.load(Ordering::Acquire);
        while let Some(record) = tap.pop() {
            match publisher.send_copy(record) {
                Ok(_) => {
                    stats.published += 1;
                    published.store(stats.published, Ordering::Relaxed);
                }
                Err(_) => stats.send_errors += 1,
            }
        }
        if stopping {
            return stats;
        }
        if last_cleanup.elapsed() >= Duration::from_secs(1) {
            last_cleanup = Instant::now();
            stats.dead_nodes_cleaned += node.try_cleanup_dead_nodes().cleanups;
        }
        std::thread::sleep(poll);
    }
}

/// How the publisher polls its tap for a control period: a quarter period, within
/// [0.25 ms, 2 ms].
pub fn poll_interval(period_s: f64) -> Duration {
    Duration::from_secs_f64((period_s / 4.0).clamp(0.25e-3, 2e-3))
}

/// A subscriber to the daemon's state records, for other processes (`hand-daemon watch`, the
/// Python bindings). `Send`; it opens the service (or creates it with the daemon's QoS, so
/// it may start before the daemon) and receives what the daemon publishes from then on.
pub struct StateSubscriber {
    service: String,
    node: Node<ipc_threadsafe::Service>,
    _port_factory: iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc_threadsafe::Service, StateRecord, ()>,
    subscriber: Subscriber<ipc_threadsafe::Service, StateRecord, ()>,
}

/// [`StateSubscriber`] options.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SubscriberOptions {
    /// Records buffered between two receives (1..=[`MAX_BUFFER_SIZE`]); when full, the oldest
    /// is lost (`seq` gaps show it).
    pub buffer_size: usize,
    /// Already published records to receive first (0..=[`HISTORY_SIZE`]).
    pub history: usize,
    /// Let iceoryx2 turn SIGINT/SIGTERM into [`StateSubscriber::termination_requested`]
    /// (for a command-line reader); otherwise signals keep their default action.
    pub handle_signals: bool,
}

impl Default for SubscriberOptions {
    fn default() -> Self {
        SubscriberOptions {
            buffer_size: MAX_BUFFER_SIZE,
            history: 1,
            handle_signals: false,
        }
    }
}

impl StateSubscriber {
    /// Opens (or creates) `service` and subscribes.
    pub fn open(service: &str, options: SubscriberOptions) -> Result<Self, ShmError> {
        let name = service_name(service)?;
        let signals = if options.handle_signals {
            SignalHandlingMode::HandleTerminationRequests
        } else {
            SignalHandlingMode::Disabled
        };
        let node = node::<ipc_threadsafe::Service>("hand_daemon_reader", signals)?;
        let port_factory = service_builder(&node, &name)
            .open_or_create()
            .map_err(|e| err("cannot open", service, e))?;
        let subscriber = port_factory
            .subscriber_builder()
            .buffer_size(options.buffer_size.clamp(1, MAX_BUFFER_SIZE))
            .history_request(options.history.min(HISTORY_SIZE))
            .create()
            .map_err(|e| err("cannot create a subscriber (too many subscribers?)", service, e))?;
        Ok(StateSubscriber {
            service: service.to_string(),
            node,
            _port_factory: port_factory,
            subscriber,
        })
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }

    /// The oldest buffered record, if any (non-blocking).
    pub fn try_recv(&self) -> Result<Option<StateRecord>, ShmError> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => Ok(Some(*sample)),
            Ok(None) => Ok(None),
            Err(e) => Err(err("receive failed", &self.service, e)),
        }
    }

    /// The oldest buffered record, waiting up to `timeout` for one (polling every 1 ms).
    pub fn recv_timeout(&self, timeout: Duration) -> Result<Option<StateRecord>, ShmError> {
        let until = Instant::now() + timeout;
        loop {
            if let Some(r) = self.try_recv()? {
                return Ok(Some(r));
            }
            if Instant::now() >= until || self.termination_requested() {
                return Ok(None);
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    /// Whether SIGINT/SIGTERM arrived (with [`SubscriberOptions::handle_signals`]).
    pub fn termination_requested(&self) -> bool {
        self.node.signal_handling_mode() == SignalHandlingMode::HandleTerminationRequests && self.node.wait(Duration::ZERO).is_err()
    }
}

/// The name of a [`StateRecord::phase`] value ("unknown" if out of range).
pub fn phase_name(value: u32) -> &'static str {
    phase::NAMES.get(value as usize).copied().unwrap_or("unknown")
}

/// A record as a JSON object: the fields of [`StateRecord`] by name (arrays in joint and
/// actuator order) plus `phase_name`.
pub fn record_json(r: &StateRecord) -> serde_json::Value {
    serde_json::json!({
        "version": r.version,
        "phase": r.phase,
        "phase_name": phase_name(r.phase),
        "seq": r.seq,
        "tick": r.tick,
        "time_s": r.time_s,
        "clock_s": r.clock_s,
        "measured_version": r.measured_version,
        "measured_stamp_s": r.measured_stamp_s,
        "measured_q": r.measured_q.to_vec(),
        "measured_qd": r.measured_qd.to_vec(),
        "virtual_q": r.virtual_q.to_vec(),
        "commands": r.commands.to_vec(),
        "faults": r.faults,
        "published": r.published,
        "energy_j": r.energy_j,
        "period_s": r.period_s,
        "exec_s": r.exec_s,
        "input_faults": r.input_faults.to_vec(),
    })
}

/// One human-readable line: time, phase, energy, period and execution time, faults and the
/// measured flexion of a few joints.
pub fn record_line(r: &StateRecord) -> String {
    use std::fmt::Write;
    let mut s = format!(
        "t {:9.3} s  seq {:>8}  {:<9}  E {:>10.6} J  period {:>7.3} ms  exec {:>7.3} ms  faults {}",
        r.time_s,
        r.seq,
        phase_name(r.phase),
        r.energy_j,
        r.period_s * 1e3,
        r.exec_s * 1e3,
        fault_names(r.faults),
    );
    for joint in ["rh_FFJ3", "rh_MFJ3", "rh_RFJ3", "rh_LFJ3", "rh_THJ4"] {
        if let Some(i) = vm_grasp::JOINT_NAMES.iter().position(|j| *j == joint) {
            let _ = write!(s, "  {} {:+.3}", &joint[3..], r.measured_q[i]);
        }
    }
    s
}

/// The [`crate::io::fault`] bits by name, `|`-separated ("-" when none).
pub fn fault_names(bits: u32) -> String {
    use crate::io::fault::*;
    let names = [
        (NO_STATE, "no-state"),
        (STALE, "stale"),
        (INPUT, "input"),
        (ENERGY, "energy"),
        (CONTROLLER, "controller"),
        (CLAMPED, "clamped"),
        (SLEW, "slew"),
        (SHUTDOWN, "shutdown"),
        (STARTUP, "startup"),
        (COMMANDED_HOLD, "hold"),
        (RELEASED, "released"),
        (LINK_LOST, "link-lost"),
    ];
    let v: Vec<&str> = names.iter().filter(|(b, _)| bits & b != 0).map(|(_, n)| *n).collect();
    if v.is_empty() {
        "-".into()
    } else {
        v.join("|")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unique(tag: &str) -> String {
        format!("hand_daemon_unit/{}/{tag}", std::process::id())
    }

    fn wait_published(p: &ShmPublisher, n: u64) {
        let until = Instant::now() + Duration::from_secs(10);
        while p.published() < n {
            assert!(Instant::now() < until, "published {} of {n}", p.published());
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    fn offer(tap: &Tap, seqs: std::ops::RangeInclusive<u64>) {
        let mut r = StateRecord::default();
        for seq in seqs {
            r.seq = seq;
            r.tick = seq - 1;
            r.energy_j = seq as f64 * 0.5;
            r.measured_q[3] = seq as f64;
            tap.offer(&r);
        }
    }

    #[test]
    fn records_go_through_in_order_and_intact() {
        let service = unique("roundtrip");
        let sub = StateSubscriber::open(&service, SubscriberOptions::default()).unwrap();
        let tap = Arc::new(Tap::new(1024));
        let publisher = ShmPublisher::start(&service, tap.clone(), Duration::from_micros(500)).unwrap();
        offer(&tap, 1..=200);
        wait_published(&publisher, 200);
        // Read while the publisher lives (a reader maps its memory when it first receives).
        let mut got = Vec::new();
        while let Some(r) = sub.try_recv().unwrap() {
            got.push(r);
        }
        let stats = publisher.stop();
        assert_eq!(stats.published, 200);
        assert_eq!(stats.send_errors, 0);
        assert_eq!(got.len(), 200, "the subscriber buffer holds them all");
        for (i, r) in got.iter().enumerate() {
            let seq = i as u64 + 1;
            assert_eq!(
                (r.seq, r.tick, r.energy_j, r.measured_q[3]),
                (seq, seq - 1, seq as f64 * 0.5, seq as f64)
            );
            assert_eq!(r.version, crate::state_record::STATE_RECORD_VERSION);
        }
    }

    #[test]
    fn a_full_subscriber_loses_its_oldest_and_never_blocks_the_publisher() {
        let service = unique("overflow");
        let stuck = StateSubscriber::open(
            &service,
            SubscriberOptions {
                buffer_size: 4,
                ..SubscriberOptions::default()
            },
        )
        .unwrap();
        let tap = Arc::new(Tap::new(10_000));
        let publisher = ShmPublisher::start(&service, tap.clone(), Duration::from_micros(500)).unwrap();
        offer(&tap, 1..=5000);
        wait_published(&publisher, 5000);
        let seqs: Vec<u64> = std::iter::from_fn(|| stuck.try_recv().unwrap()).map(|r| r.seq).collect();
        let stats = publisher.stop();
        assert_eq!((stats.published, stats.send_errors, tap.dropped()), (5000, 0, 0));
        assert_eq!(seqs, [4997, 4998, 4999, 5000]);
    }

    #[test]
    fn a_second_publisher_on_a_service_is_refused() {
        let service = unique("two");
        let first = ShmPublisher::start(&service, Arc::new(Tap::new(4)), Duration::from_millis(1)).unwrap();
        let e = ShmPublisher::start(&service, Arc::new(Tap::new(4)), Duration::from_millis(1))
            .err()
            .unwrap();
        assert!(e.0.contains(&service), "{e}");
        drop(first);
        assert!(service_name("").is_err() && service_name("iox2://x").is_err());
    }

    /// A subscriber opened on one thread receives on another: it is `Send`, and its receive
    /// path still works after the move.
    #[test]
    fn a_subscriber_can_move_between_threads() {
        let service = unique("moved");
        let sub = StateSubscriber::open(&service, SubscriberOptions::default()).unwrap();
        let tap = Arc::new(Tap::new(64));
        let publisher = ShmPublisher::start(&service, tap.clone(), Duration::from_micros(500)).unwrap();
        offer(&tap, 1..=10);
        wait_published(&publisher, 10);
        let seqs = std::thread::spawn(move || {
            let mut seqs = Vec::new();
            while let Some(r) = sub.try_recv().unwrap() {
                seqs.push(r.seq);
            }
            seqs
        })
        .join()
        .unwrap();
        publisher.stop();
        assert_eq!(seqs, (1..=10).collect::<Vec<u64>>());
    }

    /// The offsets the README documents (readers in other languages declare them).
    #[test]
    fn the_documented_layout() {
        use std::mem::{align_of, offset_of, size_of};
        assert_eq!((size_of::<StateRecord>(), align_of::<StateRecord>()), (856, 8));
        let offsets = [
            (offset_of!(StateRecord, version), 0),
            (offset_of!(StateRecord, phase), 4),
            (offset_of!(StateRecord, seq), 8),
            (offset_of!(StateRecord, tick), 16),
            (offset_of!(StateRecord, time_s), 24),
            (offset_of!(StateRecord, clock_s), 32),
            (offset_of!(StateRecord, measured_version), 40),
            (offset_of!(StateRecord, measured_stamp_s), 48),
            (offset_of!(StateRecord, measured_q), 56),
            (offset_of!(StateRecord, measured_qd), 248),
            (offset_of!(StateRecord, virtual_q), 440),
            (offset_of!(StateRecord, commands), 632),
            (offset_of!(StateRecord, faults), 792),
            (offset_of!(StateRecord, published), 796),
            (offset_of!(StateRecord, energy_j), 800),
            (offset_of!(StateRecord, period_s), 808),
            (offset_of!(StateRecord, exec_s), 816),
            (offset_of!(StateRecord, input_faults), 824),
        ];
        for (i, (got, want)) in offsets.iter().enumerate() {
            assert_eq!(got, want, "field {i}");
        }
        assert_eq!(unsafe { <StateRecord as ZeroCopySend>::type_name() }, TYPE_NAME);
    }

    #[test]
    fn text_and_json_forms() {
        let mut r = StateRecord {
            phase: phase::RUNNING,
            seq: 7,
            faults: crate::io::fault::STALE | crate::io::fault::SLEW,
            ..StateRecord::default()
        };
        r.measured_q[3] = 0.25;
        let line = record_line(&r);
        assert!(
            line.contains("running") && line.contains("stale|slew") && line.contains("FFJ3 +0.250"),
            "{line}"
        );
        let j = record_json(&r);
        assert_eq!(j["phase_name"], "running");
        assert_eq!(j["measured_q"].as_array().unwrap().len(), 24);
        assert_eq!(j["commands"].as_array().unwrap().len(), 20);
        assert_eq!(fault_names(0), "-");
        assert_eq!(phase_name(99), "unknown");
    }
}
