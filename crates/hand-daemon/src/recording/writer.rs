//! The recorder thread: taps → MCAP file (layout in [`crate::recording`]).
//!
//! The control thread feeds a [`Tap`] of [`StateRecord`]s, the I/O thread an [`IoTap`] of
//! joint states and sent outputs; both only push into bounded lock-free queues (full → the
//! entry is dropped and counted). The recorder thread drains them, encodes CDR into reused
//! buffers and writes zstd chunks; a slow or full disk only ever slows this thread. A write
//! error stops the writing (the queues are still drained) and is reported in the summary.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde::Serialize;
use vm_grasp::{JOINT_NAMES, N_JOINTS};

use super::clock::RosClock;
use super::schemas::{self, FLOAT64_MULTI_ARRAY, JOINT_STATE, STATE_RECORD};
use super::{
    crc32, IoTap, COMMANDS_LABEL, COMMANDS_TOPIC, CONFIG_ATTACHMENT, END_METADATA, FORMAT_VERSION, IO_TAP_CAPACITY, PROFILE_ATTACHMENT,
    START_METADATA, STATE_RECORD_TOPIC,
};
use crate::error::{Error, Result};
use crate::io::MeasuredState;
use crate::ros::msg::{Float64MultiArray, Header, JointState, Time};
use crate::state_record::{StateRecord, Tap, STATE_RECORD_VERSION};

/// Largest uncompressed chunk (bytes): a chunk is closed before a message that would make it
/// larger (the `mcap` writer's own `chunk_size` closes a chunk only once it is already over).
pub const CHUNK_SIZE: u64 = 64 * 1024;
/// Bytes of an MCAP Message record besides its data: opcode (1), record length (8),
/// channel id (2), sequence (4), log time (8), publish time (8).
const MESSAGE_RECORD_OVERHEAD: u64 = 31;
/// The current chunk is closed and the file flushed at least this often.
pub const FLUSH_INTERVAL: Duration = Duration::from_millis(250);
/// Capacity of the state-record tap (≈ 30 s at 125 Hz).
pub const RECORD_TAP_CAPACITY: usize = 4096;

/// What a recording is made of, known before the loop starts.
#[derive(Clone, Debug)]
pub struct RecordingSetup {
    /// The MCAP file to create (replaced if it exists).
    pub path: PathBuf,
    /// The profile file's path (as given).
    pub profile_path: String,
    /// The profile's TOML text.
    pub profile_text: String,
    /// The daemon configuration file ("defaults" if none).
    pub config_path: String,
    /// The effective daemon configuration (command-line overrides applied), as TOML.
    pub config_text: String,
    /// `[ros2] joint_states_topic`.
    pub joint_states_topic: String,
    /// `[ros2] virtual_joint_states_topic`.
    pub virtual_joint_states_topic: String,
    /// E.g. "object-centric medium-wrap".
    pub controller: String,
    /// "sim" or "ros2".
    pub hand: String,
    /// Control ticks per second.
    pub rate_hz: f64,
    /// Integration sub-steps per tick.
    pub substeps: usize,
    /// Commands are published every N-th tick.
    pub command_decimation: u32,
    /// Actuator names, [`vm_grasp::hand::ACTUATOR_JOINTS`] order.
    pub actuator_names: Vec<String>,
    /// What the commands are: the profile's `[actuation] mode` (position: rad; effort: N·m),
    /// the commands channel's `actuation` metadata.
    pub actuation: vm_grasp::Actuation,
    /// `[ros2] publisher_qos`: the channels' `offered_qos_profiles` ([`super::qos`]).
    pub publisher_qos: crate::ros::config::QosConfig,
}

/// What the recorder wrote (part of the run summary).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RecordingSummary {
    /// The file.
    pub file: String,
    /// Joint-state messages written.
    pub joint_states: u64,
    /// Command messages written.
    pub commands: u64,
    /// Virtual-joint-state messages written.
    pub virtual_joint_states: u64,
    /// State records written.
    pub state_records: u64,
    /// State records dropped because the recorder's queue was full.
    pub dropped_state_records: u64,
    /// Joint states dropped because the recorder's queue was full.
    pub dropped_joint_states: u64,
    /// Outputs dropped because the recorder's queue was full.
    pub dropped_outputs: u64,
    /// File size at the end (bytes).
    pub bytes: u64,
    /// The first write error, if any (nothing more was written after it).
    pub error: Option<String>,
    /// Messages not in the file because of that error: those after it, and those before it
    /// that were not yet flushed to the file (the counts above are of flushed messages only).
    pub lost_records: u64,
}

impl RecordingSummary {
    /// Everything dropped.
    pub fn dropped(&self) -> u64 {
        self.dropped_state_records + self.dropped_joint_states + self.dropped_outputs
    }
}

/// A running recorder thread. Attach [`Recorder::record_tap`] to the control loop and pass
/// [`Recorder::io_tap`] to the I/O loop, then [`Recorder::finish`] after both stopped.
pub struct Recorder {
    records: Arc<Tap>,
    io: Arc<IoTap>,
    stop: Arc<AtomicBool>,
    applied: Arc<std::sync::atomic::AtomicU64>,
    thread: Option<JoinHandle<RecordingSummary>>,
}

struct Channels {
    joint_states: u16,
    commands: u16,
    virtual_joint_states: u16,
    state_record: u16,
}

type McapWriter = mcap::Writer<BufWriter<File>>;

/// `e` and its causes ("… from writing: File too large (os error 27)"): mcap's own message
/// does not say which I/O error it was.
fn with_cause(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text += &format!(": {c}");
        cause = c.source();
    }
    text
}

fn mcap_err(path: &Path, what: &'static str, source: mcap::McapError) -> Error {
    Error::RecordWrite {
        path: path.to_owned(),
        what,
        source,
    }
}

fn open(setup: &RecordingSetup, clock: RosClock) -> Result<(McapWriter, Channels)> {
    let path = &setup.path;
    let file = File::create(path).map_err(|source| Error::RecordCreate {
        path: path.to_owned(),
        source,
    })?;
    let options = mcap::WriteOptions::new()
        .profile("ros2")
        .library(format!("hand-daemon {}", env!("CARGO_PKG_VERSION")))
        .compression(Some(mcap::Compression::Zstd))
        .chunk_size(Some(CHUNK_SIZE));
    let mut w = options.create(BufWriter::new(file)).map_err(|e| mcap_err(path, "the header", e))?;
    let mut schema = |name: &str| {
        let text = schemas::schema_text(name).expect("a known schema");
        w.add_schema(name, "ros2msg", text.as_bytes())
    };
    let (js, fa, sr) = (
        schema(JOINT_STATE).map_err(|e| mcap_err(path, "a schema", e))?,
        schema(FLOAT64_MULTI_ARRAY).map_err(|e| mcap_err(path, "a schema", e))?,
        schema(STATE_RECORD).map_err(|e| mcap_err(path, "a schema", e))?,
    );
    let qos = BTreeMap::from([(
        "offered_qos_profiles".to_string(),
        super::qos::offered_qos_profiles(&setup.publisher_qos),
    )]);
    let mut commands_meta = qos.clone();
    commands_meta.insert("actuator_names".into(), setup.actuator_names.join(","));
    commands_meta.insert("actuation".into(), setup.actuation.as_str().into());
    let ch = |e| mcap_err(path, "a channel", e);
    let channels = Channels {
        joint_states: w.add_channel(js, &setup.joint_states_topic, "cdr", &qos).map_err(ch)?,
        commands: w.add_channel(fa, COMMANDS_TOPIC, "cdr", &commands_meta).map_err(ch)?,
        virtual_joint_states: w.add_channel(js, &setup.virtual_joint_states_topic, "cdr", &qos).map_err(ch)?,
        state_record: w.add_channel(sr, STATE_RECORD_TOPIC, "cdr", &qos).map_err(ch)?,
    };
    let now = clock.ros_ns(crate::rt::now_ns());
    for (name, text) in [(PROFILE_ATTACHMENT, &setup.profile_text), (CONFIG_ATTACHMENT, &setup.config_text)] {
        w.attach(&mcap::Attachment {
            log_time: now,
            create_time: now,
            name: name.into(),
            media_type: "application/toml".into(),
            data: text.as_bytes().into(),
        })
        .map_err(|e| mcap_err(path, name, e))?;
    }
    let metadata = BTreeMap::from([
        ("format_version".to_string(), FORMAT_VERSION.to_string()),
        ("state_record_version".into(), STATE_RECORD_VERSION.to_string()),
        ("daemon_version".into(), env!("CARGO_PKG_VERSION").into()),
        ("controller".into(), setup.controller.clone()),
        ("hand".into(), setup.hand.clone()),
        ("profile_path".into(), setup.profile_path.clone()),
        ("config_path".into(), setup.config_path.clone()),
        ("profile_crc32".into(), format!("{:08x}", crc32(setup.profile_text.as_bytes()))),
        ("config_crc32".into(), format!("{:08x}", crc32(setup.config_text.as_bytes()))),
        ("rate_hz".into(), setup.rate_hz.to_string()),
        ("substeps".into(), setup.substeps.to_string()),
        ("command_decimation".into(), setup.command_decimation.to_string()),
        ("joint_names".into(), JOINT_NAMES.join(",")),
        ("actuator_names".into(), setup.actuator_names.join(",")),
        ("joint_states_topic".into(), setup.joint_states_topic.clone()),
        ("virtual_joint_states_topic".into(), setup.virtual_joint_states_topic.clone()),
        (
            "clock".into(),
            "ROS time: log_time, publish_time and header stamps are CLOCK_REALTIME ns = the daemon's monotonic ns + ros_time_offset_ns; state records keep the monotonic clock".into(),
        ),
        ("ros_time_offset_ns".into(), clock.offset_ns.to_string()),
    ]);
    w.write_metadata(&mcap::records::Metadata {
        name: START_METADATA.into(),
        metadata,
    })
    .map_err(|e| mcap_err(path, "the metadata", e))?;
    w.flush().map_err(|e| mcap_err(path, "the start", e))?;
    Ok((w, channels))
}

fn secs_to_ns(s: f64) -> u64 {
    (s * 1e9).round().max(0.0) as u64
}

struct Sink {
    w: Option<McapWriter>,
    ch: Channels,
    clock: RosClock,
    /// Uncompressed bytes in the open chunk.
    chunk_bytes: u64,
    buf: Vec<u8>,
    joint_state: JointState,
    commands: Float64MultiArray,
    summary: RecordingSummary,
    /// Messages handed to the writer since its last successful flush (joint states, commands,
    /// virtual joint states, state records): counted as written once flushed, as lost if the
    /// file fails first.
    unflushed: [u64; 4],
    path: PathBuf,
}

impl Sink {
    /// Hands the encoded message in `buf` to the writer, logged at `log_time` (ROS time, ns);
    /// `false` (and counted as lost) once the file failed.
    fn write(&mut self, channel: u16, sequence: u64, log_time: u64) -> bool {
        let size = MESSAGE_RECORD_OVERHEAD + self.buf.len() as u64;
        if self.chunk_bytes > 0 && self.chunk_bytes + size > CHUNK_SIZE {
            self.flush();
        }
        let Some(w) = &mut self.w else {
            self.summary.lost_records += 1;
            return false;
        };
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: sequence as u32,
            log_time,
            publish_time: log_time,
        };
        if let Err(e) = w.write_to_known_channel(&header, &self.buf) {
            self.summary.lost_records += 1;
            self.fail(format!("{}: write failed: {}", self.path.display(), with_cause(&e)));
            return false;
        }
        self.chunk_bytes += size;
        true
    }

    fn fail(&mut self, message: String) {
        if self.summary.error.is_none() {
            crate::console::warn(format_args!("recording stopped: {message}"));
            self.summary.error = Some(message);
        }
        // What the writer held but had not flushed did not reach the file.
        self.summary.lost_records += self.unflushed.iter().sum::<u64>();
        self.unflushed = [0; 4];
        self.w = None;
    }

    /// The messages handed to the writer are in the file now.
    fn flushed(&mut self) {
        let [j, c, v, r] = std::mem::take(&mut self.unflushed);
        self.summary.joint_states += j;
        self.summary.commands += c;
        self.summary.virtual_joint_states += v;
        self.summary.state_records += r;
    }

    fn encode<T: Serialize>(&mut self, value: &T) -> bool {
        let mut buf = std::mem::take(&mut self.buf);
        let ok = schemas::encode(value, &mut buf);
        self.buf = buf;
        if let Err(e) = ok {
            self.fail(format!("CDR encoding failed: {e}"));
            return false;
        }
        true
    }

    /// Encodes a joint state stamped `stamp_ns` (ROS time).
    fn joint_state(&mut self, stamp_ns: u64, position: &[f64; N_JOINTS], velocity: Option<&[f64; N_JOINTS]>) -> bool {
        let m = &mut self.joint_state;
        m.header.stamp = Time {
            sec: (stamp_ns / 1_000_000_000).min(i32::MAX as u64) as i32,
            nanosec: (stamp_ns % 1_000_000_000) as u32,
        };
        m.position.clear();
        m.position.extend_from_slice(position);
        m.velocity.clear();
        if let Some(v) = velocity {
            m.velocity.extend_from_slice(v);
        }
        let m = std::mem::take(&mut self.joint_state);
        let ok = self.encode(&m);
        self.joint_state = m;
        ok
    }

    fn state(&mut self, version: u64, s: &MeasuredState) {
        let t = self.clock.ros_ns(secs_to_ns(s.stamp_s));
        if self.joint_state(t, &s.position, Some(&s.velocity)) && self.write(self.ch.joint_states, version, t) {
            self.unflushed[0] += 1;
        }
    }

    fn output(&mut self, sent_ns: u64, o: &crate::io::Output) {
        let sent_ns = self.clock.ros_ns(sent_ns);
        self.commands.data.clear();
        self.commands.data.extend_from_slice(&o.commands);
        let m = std::mem::take(&mut self.commands);
        let ok = self.encode(&m);
        self.commands = m;
        if ok && self.write(self.ch.commands, o.seq, sent_ns) {
            self.unflushed[1] += 1;
        }
        if self.joint_state(sent_ns, &o.virtual_q, None) && self.write(self.ch.virtual_joint_states, o.seq, sent_ns) {
            self.unflushed[2] += 1;
        }
    }

    fn record(&mut self, r: &StateRecord) {
        let t = self.clock.ros_ns(secs_to_ns(r.clock_s));
        if self.encode(r) && self.write(self.ch.state_record, r.seq, t) {
            self.unflushed[3] += 1;
        }
    }

    /// Closes the open chunk and flushes the file.
    fn flush(&mut self) {
        self.chunk_bytes = 0;
        if let Some(w) = &mut self.w {
            match w.flush() {
                Ok(()) => self.flushed(),
                Err(e) => self.fail(format!("{}: flush failed: {}", self.path.display(), with_cause(&e))),
            }
        }
    }
}

impl Recorder {
    /// Creates the file, writes the header, schemas, channels, attachments and the start
    /// metadata (flushed at once), and starts the recorder thread.
    pub fn start(setup: RecordingSetup) -> Result<Recorder> {
        let clock = RosClock::now();
        let (w, ch) = open(&setup, clock)?;
        let records = Arc::new(Tap::new(RECORD_TAP_CAPACITY));
        let io = Arc::new(IoTap::new(IO_TAP_CAPACITY));
        let stop = Arc::new(AtomicBool::new(false));
        let applied = Arc::new(std::sync::atomic::AtomicU64::new(0));
        let mut sink = Sink {
            w: Some(w),
            ch,
            clock,
            chunk_bytes: 0,
            buf: Vec::with_capacity(4096),
            joint_state: JointState {
                header: Header::default(),
                name: JOINT_NAMES.iter().map(|s| s.to_string()).collect(),
                ..JointState::default()
            },
            commands: Float64MultiArray::vector(COMMANDS_LABEL, Vec::new()),
            summary: RecordingSummary {
                file: setup.path.display().to_string(),
                ..RecordingSummary::default()
            },
            unflushed: [0; 4],
            path: setup.path.clone(),
        };
        sink.commands.layout.dim[0].size = setup.actuator_names.len() as u32;
        sink.commands.layout.dim[0].stride = setup.actuator_names.len() as u32;
        let thread = {
            let (records, io, stop, applied) = (records.clone(), io.clone(), stop.clone(), applied.clone());
            std::thread::Builder::new()
                .name("hand-recorder".into())
                .spawn(move || {
                    let mut last_flush = Instant::now();
                    loop {
                        let stopping = stop.load(Ordering::Acquire);
                        let mut n = 0;
                        while let Some((v, s)) = io.pop_state() {
                            sink.state(v, &s);
                            n += 1;
                        }
                        while let Some((t, o)) = io.pop_output() {
                            sink.output(t, &o);
                            n += 1;
                        }
                        while let Some(r) = records.pop() {
                            sink.record(&r);
                            n += 1;
                        }
                        if last_flush.elapsed() >= FLUSH_INTERVAL {
                            sink.flush();
                            last_flush = Instant::now();
                        }
                        if stopping {
                            break;
                        }
                        if n == 0 {
                            std::thread::sleep(Duration::from_millis(5));
                        }
                    }
                    // Everything written is flushed (and counted) before the end metadata names it.
                    sink.flush();
                    let s = &mut sink.summary;
                    s.dropped_state_records = records.dropped();
                    s.dropped_joint_states = io.dropped_states();
                    s.dropped_outputs = io.dropped_outputs();
                    let end = BTreeMap::from([
                        ("dropped_state_records".to_string(), s.dropped_state_records.to_string()),
                        ("dropped_joint_states".into(), s.dropped_joint_states.to_string()),
                        ("dropped_outputs".into(), s.dropped_outputs.to_string()),
                        ("runtime_commands_applied".into(), applied.load(Ordering::Relaxed).to_string()),
                        ("state_records".into(), s.state_records.to_string()),
                    ]);
                    if let Some(mut w) = sink.w.take() {
                        let result = w
                            .write_metadata(&mcap::records::Metadata {
                                name: END_METADATA.into(),
                                metadata: end,
                            })
                            .and_then(|_| w.finish().map(|_| ()));
                        if let Err(e) = result {
                            sink.fail(format!("{}: cannot finish: {}", sink.path.display(), with_cause(&e)));
                        }
                        drop(w);
                    }
                    sink.summary.bytes = std::fs::metadata(&sink.path).map(|m| m.len()).unwrap_or(0);
                    sink.summary
                })
                .map_err(|source| Error::Spawn { what: "recorder", source })?
        };
        Ok(Recorder {
            records,
            io,
            stop,
            applied,
            thread: Some(thread),
        })
    }

    /// The tap to attach to the control loop ([`crate::control::ControlLoop::add_tap`]).
    pub fn record_tap(&self) -> Arc<Tap> {
        self.records.clone()
    }

    /// The tap to give the I/O loop ([`crate::control::io_loop_tapped`]).
    pub fn io_tap(&self) -> Arc<IoTap> {
        self.io.clone()
    }

    /// Drains what is queued, writes the end metadata (`runtime_commands_applied` = run-time
    /// commands the control loop applied), finishes the file and returns what was written.
    /// Call after the control and I/O threads stopped.
    pub fn finish(mut self, runtime_commands_applied: u64) -> RecordingSummary {
        self.applied.store(runtime_commands_applied, Ordering::Relaxed);
        self.stop.store(true, Ordering::Release);
        let thread = self.thread.take().expect("finished once");
        thread.join().unwrap_or_else(|_| RecordingSummary {
            error: Some("the recorder thread panicked".into()),
            ..RecordingSummary::default()
        })
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
