//! Reading a recording back: [`Recording::read`] (strict) and [`Recording::read_recovering`]
//! (a file cut off mid-write: everything up to its last complete chunk).
//!
//! This is the public reading API (for replay, tests and the Python bindings): decoded joint
//! states, commands, virtual joint states and [`StateRecord`]s, plus the attachments and
//! metadata. Every error names the file and, where it applies, the channel/topic, schema or key.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use vm_grasp::{N_ACTUATORS, N_JOINTS};

use super::clock::RosClock;
use super::schemas::{self, FLOAT64_MULTI_ARRAY, JOINT_STATE, STATE_RECORD};
use super::{COMMANDS_TOPIC, START_METADATA, STATE_RECORD_TOPIC};
use crate::ros::msg::{Float64MultiArray, JointState};
use crate::state_record::{StateRecord, STATE_RECORD_VERSION};

/// A problem with a recording; the message names the file and what is wrong.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}: {message}", file.display())]
pub struct RecordingError {
    /// The recording.
    pub file: PathBuf,
    /// What is wrong (channel/topic, schema, key, …).
    pub message: String,
}

/// One joint-state message (measured or virtual).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointStateSample {
    /// The MCAP `sequence`: the joint state's version (measured), or the output's `seq`
    /// (virtual).
    pub sequence: u64,
    /// `log_time` (ROS time: ns since 1970, as the header stamp).
    pub log_time_ns: u64,
    /// Reception (measured) or send (virtual) time on the daemon's monotonic clock (s) =
    /// ([`Recording::ros_clock`]`.monotonic_ns(log_time_ns)`) × 10⁻⁹, the value the daemon's
    /// clock gave ([`crate::rt::now_s`] is computed the same way).
    pub stamp_s: f64,
    /// Joint positions (rad), [`vm_grasp::JOINT_NAMES`] order.
    pub position: [f64; N_JOINTS],
    /// Joint velocities (rad/s), [`vm_grasp::JOINT_NAMES`] order (0 when absent).
    pub velocity: [f64; N_JOINTS],
}

/// One published command message.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandSample {
    /// [`crate::io::Output::seq`].
    pub seq: u64,
    /// Send time (ROS time, ns since 1970).
    pub log_time_ns: u64,
    /// Actuator commands (rad), [`vm_grasp::hand::ACTUATOR_JOINTS`] order.
    pub commands: [f64; N_ACTUATORS],
}

/// A decoded recording.
#[derive(Clone, Debug, Default)]
pub struct Recording {
    /// The file.
    pub path: PathBuf,
    /// Attachments by name (`profile.toml`, `daemon.toml`).
    pub attachments: BTreeMap<String, Vec<u8>>,
    /// Metadata records by name (`hand_daemon`, `hand_daemon_end`).
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Measured joint states, in file order.
    pub joint_states: Vec<JointStateSample>,
    /// Published commands, in file order.
    pub commands: Vec<CommandSample>,
    /// Virtual joint states, in file order.
    pub virtual_joint_states: Vec<JointStateSample>,
    /// Per-tick state records, in file order.
    pub state_records: Vec<StateRecord>,
    /// Topics of the channels in the file.
    pub topics: Vec<String>,
    /// ROS time ↔ the daemon's monotonic clock (metadata `ros_time_offset_ns`; zero for a
    /// format-1 file, whose times were the monotonic clock).
    pub ros_clock: RosClock,
    /// Why the file ends early (no footer, a cut-off or corrupt chunk), if it does.
    pub truncated: Option<String>,
}

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    JointStates,
    Commands,
    Virtual,
    Records,
    Other,
}

impl Recording {
    /// Reads a complete recording; a truncated or corrupt file is an error.
    pub fn read(path: impl AsRef<Path>) -> Result<Recording, RecordingError> {
        let r = Self::read_recovering(path)?;
        if let Some(why) = &r.truncated {
            return Err(r.error(format!(
                "truncated or corrupt MCAP: {why} ({} state records readable before it)",
                r.state_records.len()
            )));
        }
        Ok(r)
    }

    /// Reads what can be read: a file cut off mid-write (e.g. by SIGKILL) gives everything
    /// up to its last complete chunk, with [`Recording::truncated`] saying why it ends. Not
    /// an MCAP file, a wrong profile, missing channels or unexpected schemas are errors.
    pub fn read_recovering(path: impl AsRef<Path>) -> Result<Recording, RecordingError> {
        let path = path.as_ref();
        let mut rec = Recording {
            path: path.to_owned(),
            ..Recording::default()
        };
        let bytes = std::fs::read(path).map_err(|e| rec.error(format!("cannot read: {e}")))?;
        if bytes.len() < 8 || &bytes[..8] != mcap::MAGIC {
            return Err(rec.error("not an MCAP file (no MCAP magic at the start)".into()));
        }
        rec.decode(&bytes)?;
        rec.check()?;
        rec.ros_clock = rec.clock()?;
        let clock = rec.ros_clock;
        for s in rec.joint_states.iter_mut().chain(rec.virtual_joint_states.iter_mut()) {
            s.stamp_s = clock.monotonic_ns(s.log_time_ns) as f64 * 1e-9;
        }
        Ok(rec)
    }

    fn error(&self, message: String) -> RecordingError {
        RecordingError {
            file: self.path.clone(),
            message,
        }
    }

    /// Walks the top-level records (lengths bounded by the file size), decompresses each chunk
    /// itself (size bounded, CRC checked) and walks its records: corrupt lengths cannot make
    /// it allocate without bound.
    fn decode(&mut self, bytes: &[u8]) -> Result<(), RecordingError> {
        use mcap::read::{LinearReader, Options};
        use mcap::records::Record;
        let top = LinearReader::new_with_options(bytes, Options::IgnoreEndMagic.into()).map_err(|e| self.error(e.to_string()))?;
        let mut st = DecodeState::default();
        'records: for record in top {
            let record = match record {
                Ok(r) => r,
                Err(e) => {
                    self.truncated = Some(e.to_string());
                    break;
                }
            };
            if let Record::Chunk { header, data } = record {
                let inner = match unchunk(&header, &data) {
                    Ok(inner) => inner,
                    Err(e) => {
                        self.truncated = Some(e);
                        break;
                    }
                };
                for r in LinearReader::sans_magic(&inner) {
                    match r {
                        Ok(r) => self.handle(r, &mut st)?,
                        Err(e) => {
                            self.truncated = Some(format!("inside a chunk: {e}"));
                            break 'records;
                        }
                    }
                }
            } else {
                self.handle(record, &mut st)?;
            }
        }
        if !st.header_seen {
            return Err(self.error("no MCAP header record".into()));
        }
        if !st.footer && self.truncated.is_none() {
            self.truncated = Some("no footer (the file ends before the end of the recording)".into());
        }
        self.topics = st.channels.into_values().map(|(_, t)| t).collect();
        self.topics.sort();
        Ok(())
    }

    fn handle(&mut self, record: mcap::records::Record<'_>, st: &mut DecodeState) -> Result<(), RecordingError> {
        use mcap::records::Record;
        let start = |rec: &Recording, key: &str, default: &str| {
            rec.metadata
                .get(START_METADATA)
                .and_then(|m| m.get(key))
                .cloned()
                .unwrap_or_else(|| default.to_string())
        };
        match record {
            Record::Header(h) => {
                st.header_seen = true;
                if h.profile != "ros2" {
                    return Err(self.error(format!("header profile is '{}', expected 'ros2'", h.profile)));
                }
            }
            Record::Schema { header, .. } => {
                st.schemas.insert(header.id, (header.name, header.encoding));
            }
            Record::Channel(c) => {
                let joint_states = start(self, "joint_states_topic", "/joint_states");
                let virtual_topic = start(self, "virtual_joint_states_topic", "/hand_daemon/virtual_joint_states");
                let (kind, expected) = match c.topic.as_str() {
                    t if t == joint_states => (Kind::JointStates, JOINT_STATE),
                    t if t == virtual_topic => (Kind::Virtual, JOINT_STATE),
                    COMMANDS_TOPIC => (Kind::Commands, FLOAT64_MULTI_ARRAY),
                    STATE_RECORD_TOPIC => (Kind::Records, STATE_RECORD),
                    _ => (Kind::Other, ""),
                };
                if kind != Kind::Other {
                    let (name, encoding) = st.schemas.get(&c.schema_id).cloned().unwrap_or_default();
                    if name != expected {
                        return Err(self.error(format!("channel {}: unexpected schema '{name}' (expected '{expected}')", c.topic)));
                    }
                    if encoding != "ros2msg" || c.message_encoding != "cdr" {
                        return Err(self.error(format!(
                            "channel {}: schema encoding '{encoding}' / message encoding '{}' (expected 'ros2msg' / 'cdr')",
                            c.topic, c.message_encoding
                        )));
                    }
                }
                st.channels.insert(c.id, (kind, c.topic));
            }
            Record::Message { header, data } => {
                let Some((kind, topic)) = st.channels.get(&header.channel_id) else {
                    return Err(self.error(format!("a message on unknown channel id {}", header.channel_id)));
                };
                let bad = |e: String| format!("channel {topic}: message {}: {e}", header.sequence);
                match kind {
                    Kind::JointStates | Kind::Virtual => {
                        let m: JointState = schemas::decode(&data).map_err(|e| self.error(bad(e)))?;
                        let sample = joint_sample(header.sequence as u64, header.log_time, &m).map_err(|e| self.error(bad(e)))?;
                        if *kind == Kind::JointStates {
                            self.joint_states.push(sample);
                        } else {
                            self.virtual_joint_states.push(sample);
                        }
                    }
                    Kind::Commands => {
                        let m: Float64MultiArray = schemas::decode(&data).map_err(|e| self.error(bad(e)))?;
                        let commands: [f64; N_ACTUATORS] = m
                            .data
                            .as_slice()
                            .try_into()
                            .map_err(|_| self.error(bad(format!("{} commands, expected {N_ACTUATORS}", m.data.len()))))?;
                        self.commands.push(CommandSample {
                            seq: header.sequence as u64,
                            log_time_ns: header.log_time,
                            commands,
                        });
                    }
                    Kind::Records => {
                        let r: StateRecord = schemas::decode(&data).map_err(|e| self.error(bad(e)))?;
                        if r.version != STATE_RECORD_VERSION {
                            return Err(self.error(bad(format!(
                                "StateRecord layout version {}, this build reads {STATE_RECORD_VERSION}",
                                r.version
                            ))));
                        }
                        self.state_records.push(r);
                    }
                    Kind::Other => {}
                }
            }
            Record::Attachment { header, data, .. } => {
                self.attachments.insert(header.name, data.into_owned());
            }
            Record::Metadata(m) => {
                self.metadata.insert(m.name, m.metadata);
            }
            Record::Footer(_) => st.footer = true,
            _ => {}
        }
        Ok(())
    }

    fn check(&self) -> Result<(), RecordingError> {
        let m = self.start_metadata()?;
        for topic in [
            self.joint_states_topic(),
            COMMANDS_TOPIC.to_string(),
            self.virtual_joint_states_topic(),
            STATE_RECORD_TOPIC.to_string(),
        ] {
            if !self.topics.contains(&topic) {
                return Err(self.error(format!("missing channel {topic}")));
            }
        }
        match m.get("state_record_version") {
            Some(v) if *v == STATE_RECORD_VERSION.to_string() => Ok(()),
            Some(v) => Err(self.error(format!(
                "metadata {START_METADATA}: state_record_version {v}, this build reads {STATE_RECORD_VERSION}"
            ))),
            None => Err(self.error(format!("metadata {START_METADATA}: no key state_record_version"))),
        }
    }

    /// The clock offset the start metadata gives: format 2 writes `ros_time_offset_ns`,
    /// format 1 recorded the monotonic clock itself.
    fn clock(&self) -> Result<RosClock, RecordingError> {
        match self.start_key("format_version")? {
            "1" => Ok(RosClock::default()),
            "2" => {
                let v = self.start_key("ros_time_offset_ns")?;
                let offset_ns = v.parse().map_err(|_| {
                    self.error(format!(
                        "metadata {START_METADATA}: ros_time_offset_ns '{v}' is not a whole number of nanoseconds"
                    ))
                })?;
                Ok(RosClock { offset_ns })
            }
            v => Err(self.error(format!(
                "metadata {START_METADATA}: format_version {v}, this build reads 1 and {}",
                super::FORMAT_VERSION
            ))),
        }
    }

    /// The start metadata record ([`START_METADATA`]).
    pub fn start_metadata(&self) -> Result<&BTreeMap<String, String>, RecordingError> {
        self.metadata
            .get(START_METADATA)
            .ok_or_else(|| self.error(format!("no metadata record '{START_METADATA}' (not a hand-daemon recording?)")))
    }

    /// A key of the start metadata.
    pub fn start_key(&self, key: &str) -> Result<&str, RecordingError> {
        self.start_metadata()?
            .get(key)
            .map(String::as_str)
            .ok_or_else(|| self.error(format!("metadata {START_METADATA}: no key {key}")))
    }

    /// The topic of the measured joint states.
    pub fn joint_states_topic(&self) -> String {
        self.start_key("joint_states_topic").unwrap_or("/joint_states").to_string()
    }

    /// The topic of the virtual joint states.
    pub fn virtual_joint_states_topic(&self) -> String {
        self.start_key("virtual_joint_states_topic")
            .unwrap_or("/hand_daemon/virtual_joint_states")
            .to_string()
    }

    /// An attachment's text, checked against its CRC-32 in the start metadata (key
    /// `<stem>_crc32`, e.g. `profile_crc32` for `profile.toml`).
    pub fn attachment_text(&self, name: &str) -> Result<&str, RecordingError> {
        let data = self
            .attachments
            .get(name)
            .ok_or_else(|| self.error(format!("no attachment {name}")))?;
        let key = match name {
            super::PROFILE_ATTACHMENT => "profile_crc32".to_string(),
            super::CONFIG_ATTACHMENT => "config_crc32".to_string(),
            other => format!("{other}_crc32"),
        };
        let expected = self.start_key(&key)?;
        let got = format!("{:08x}", super::crc32(data));
        if got != expected {
            return Err(self.error(format!(
                "attachment {name}: CRC-32 {got} does not match {expected} in metadata {START_METADATA}.{key} (altered after recording?)"
            )));
        }
        std::str::from_utf8(data).map_err(|e| self.error(format!("attachment {name}: not UTF-8: {e}")))
    }
}

#[derive(Default)]
struct DecodeState {
    schemas: HashMap<u16, (String, String)>,
    channels: HashMap<u16, (Kind, String)>,
    footer: bool,
    header_seen: bool,
}

/// Largest chunk this reader decompresses (the recorder writes ≈ 64 KiB chunks).
const MAX_CHUNK: u64 = 256 << 20;

/// A chunk's records, decompressed and CRC-checked.
fn unchunk(header: &mcap::records::ChunkHeader, data: &[u8]) -> Result<Vec<u8>, String> {
    if header.uncompressed_size > MAX_CHUNK {
        return Err(format!("corrupt chunk: uncompressed size {} bytes", header.uncompressed_size));
    }
    let inner = match header.compression.as_str() {
        "" => data.to_vec(),
        "zstd" => zstd::bulk::decompress(data, header.uncompressed_size as usize).map_err(|e| format!("corrupt zstd chunk: {e}"))?,
        other => return Err(format!("chunk compression '{other}' is not supported (hand-daemon writes zstd)")),
    };
    if inner.len() as u64 != header.uncompressed_size {
        return Err(format!(
            "corrupt chunk: {} bytes decompressed, header says {}",
            inner.len(),
            header.uncompressed_size
        ));
    }
    if header.uncompressed_crc != 0 && super::crc32(&inner) != header.uncompressed_crc {
        return Err("corrupt chunk: CRC mismatch".into());
    }
    Ok(inner)
}

fn joint_sample(sequence: u64, log_time_ns: u64, m: &JointState) -> Result<JointStateSample, String> {
    if m.name.len() != N_JOINTS || m.name.iter().zip(vm_grasp::JOINT_NAMES).any(|(a, b)| a != b) {
        return Err(format!("joint names are not the {N_JOINTS} hand joints in order"));
    }
    let position: [f64; N_JOINTS] = m
        .position
        .as_slice()
        .try_into()
        .map_err(|_| format!("{} positions, expected {N_JOINTS}", m.position.len()))?;
    let velocity = match m.velocity.len() {
        0 => [0.0; N_JOINTS],
        N_JOINTS => m.velocity.as_slice().try_into().expect("checked"),
        n => return Err(format!("{n} velocities, expected {N_JOINTS} or none")),
    };
    Ok(JointStateSample {
        sequence,
        log_time_ns,
        // Set once the clock offset is known (Recording::read_recovering).
        stamp_s: f64::NAN,
        position,
        velocity,
    })
}
