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
    /// it allocate without bound. What the chunk CRCs do not cover is checked too, so that a
    /// changed byte anywhere is found: each chunk's time bounds against its messages, each
    /// message index against the chunk before it (both where they are: a recovering read
    /// keeps what came before), the data section's CRC at its end record and the summary's at
    /// the footer.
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
            let checked = match &record {
                Record::MessageIndex(index) => check_message_index(index, &st.chunk_messages),
                Record::DataEnd(end) => {
                    st.data_end = true;
                    check_data_section(bytes, end.data_section_crc)
                }
                Record::Footer(_) if !st.data_end => Err(Corrupt::NoDataEndBeforeFooter),
                Record::Footer(footer) => check_summary(bytes, footer),
                _ => Ok(()),
            };
            if let Err(why) = checked {
                self.truncated = Some(why.to_string());
                break;
            }
            if let Record::Chunk { header, data } = record {
                let inner = match unchunk(&header, &data).and_then(|inner| {
                    chunk_messages(&header, &inner, &mut st.chunk_messages)?;
                    Ok(inner)
                }) {
                    Ok(inner) => inner,
                    Err(e) => {
                        self.truncated = Some(e.to_string());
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
        if st.footer && self.truncated.is_none() && !bytes.ends_with(mcap::MAGIC) {
            self.truncated = Some("corrupt end: the footer is not followed by the MCAP magic".into());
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
                        let m: JointState = schemas::decode(&data).map_err(|e| self.error(bad(e.to_string())))?;
                        let sample =
                            joint_sample(header.sequence as u64, header.log_time, &m).map_err(|e| self.error(bad(e.to_string())))?;
                        if *kind == Kind::JointStates {
                            self.joint_states.push(sample);
                        } else {
                            self.virtual_joint_states.push(sample);
                        }
                    }
                    Kind::Commands => {
                        let m: Float64MultiArray = schemas::decode(&data).map_err(|e| self.error(bad(e.to_string())))?;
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
                        let r: StateRecord = schemas::decode(&data).map_err(|e| self.error(bad(e.to_string())))?;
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

/// What is corrupt in a recording's framing (the chunk, message index, CRC and footer checks
/// the MCAP library does not make); `Display` is [`Recording::truncated`]'s text.
#[derive(Debug, thiserror::Error)]
enum Corrupt {
    #[error("corrupt chunk: a record runs past its end")]
    RecordPastChunk,
    #[error("corrupt chunk: its time bounds [{start}, {end}] ns are not its messages' [{first}, {last}] ns")]
    ChunkBounds { start: u64, end: u64, first: u64, last: u64 },
    #[error("corrupt message index of channel {0} after a chunk: it does not list that chunk's messages")]
    MessageIndex(u16),
    #[error("no data end record where the records say")]
    NoDataEndRecord,
    #[error("corrupt data end: no data end record before the footer")]
    NoDataEndBeforeFooter,
    #[error(
        "data section CRC mismatch (saved {saved:08x}, computed {computed:08x}): a record outside the chunks (a message index, metadata, a chunk header) is corrupt"
    )]
    DataCrc { saved: u32, computed: u32 },
    #[error("no footer record where the records say")]
    NoFooterRecord,
    #[error("corrupt footer: summary start {0} is past the footer")]
    SummaryStart(u64),
    #[error("summary section CRC mismatch (saved {saved:08x}, computed {computed:08x}): an index or statistics record is corrupt")]
    SummaryCrc { saved: u32, computed: u32 },
    #[error("corrupt chunk: uncompressed size {0} bytes")]
    ChunkSize(u64),
    #[error("corrupt zstd chunk: {0}")]
    Zstd(std::io::Error),
    #[error("chunk compression '{0}' is not supported (hand-daemon writes zstd)")]
    Compression(String),
    #[error("corrupt chunk: {decompressed} bytes decompressed, header says {header}")]
    ChunkLength { decompressed: usize, header: u64 },
    #[error("corrupt chunk: CRC mismatch")]
    ChunkCrc,
}

#[derive(Default)]
struct DecodeState {
    schemas: HashMap<u16, (String, String)>,
    channels: HashMap<u16, (Kind, String)>,
    footer: bool,
    header_seen: bool,
    /// The last chunk's messages: (channel id, log time, offset in its records), file order.
    chunk_messages: Vec<(u16, u64, u64)>,
    data_end: bool,
}

/// Lists a decompressed chunk's messages into `messages` and checks the chunk's time bounds
/// against them (the MCAP specification: the earliest and the latest message log time, zero
/// without messages), which its CRC does not cover.
fn chunk_messages(header: &mcap::records::ChunkHeader, inner: &[u8], messages: &mut Vec<(u16, u64, u64)>) -> Result<(), Corrupt> {
    messages.clear();
    let mut offset = 0usize;
    // opcode (1), record length (8); a message starts with channel id (2), sequence (4),
    // log time (8). Lengths are bounded by the chunk: the CRC-checked records then parse.
    while offset + 9 <= inner.len() {
        let len = u64::from_le_bytes(inner[offset + 1..offset + 9].try_into().expect("8 bytes")) as usize;
        let end = offset
            .checked_add(9 + len)
            .filter(|&e| e <= inner.len())
            .ok_or(Corrupt::RecordPastChunk)?;
        if inner[offset] == mcap::records::op::MESSAGE && len >= 14 {
            let body = &inner[offset + 9..end];
            let channel = u16::from_le_bytes([body[0], body[1]]);
            let log_time = u64::from_le_bytes(body[6..14].try_into().expect("8 bytes"));
            messages.push((channel, log_time, offset as u64));
        }
        offset = end;
    }
    let bounds = messages
        .iter()
        .fold(None, |b: Option<(u64, u64)>, &(_, t, _)| {
            Some(b.map_or((t, t), |(lo, hi)| (lo.min(t), hi.max(t))))
        })
        .unwrap_or((0, 0));
    if bounds != (header.message_start_time, header.message_end_time) {
        return Err(Corrupt::ChunkBounds {
            start: header.message_start_time,
            end: header.message_end_time,
            first: bounds.0,
            last: bounds.1,
        });
    }
    Ok(())
}

/// A message index must list, in order, the (log time, offset) of every message of its
/// channel in the chunk before it.
fn check_message_index(index: &mcap::records::MessageIndex, chunk: &[(u16, u64, u64)]) -> Result<(), Corrupt> {
    let listed = chunk.iter().filter(|&&(c, _, _)| c == index.channel_id).map(|&(_, t, o)| (t, o));
    if !listed.eq(index.records.iter().map(|e| (e.log_time, e.offset))) {
        return Err(Corrupt::MessageIndex(index.channel_id));
    }
    Ok(())
}

/// The data end record's CRC: of every byte before it, from the magic on (zero: not computed).
fn check_data_section(bytes: &[u8], saved: u32) -> Result<(), Corrupt> {
    if saved == 0 {
        return Ok(());
    }
    let at = top_level_offset(bytes, mcap::records::op::DATA_END).ok_or(Corrupt::NoDataEndRecord)?;
    let computed = super::crc32(&bytes[..at]);
    if computed != saved {
        return Err(Corrupt::DataCrc { saved, computed });
    }
    Ok(())
}

/// The footer's CRC: of the summary section and the footer up to the CRC (zero: not computed).
fn check_summary(bytes: &[u8], footer: &mcap::records::Footer) -> Result<(), Corrupt> {
    if footer.summary_crc == 0 {
        return Ok(());
    }
    let at = top_level_offset(bytes, mcap::records::op::FOOTER).ok_or(Corrupt::NoFooterRecord)?;
    // opcode (1), length (8), summary_start (8), summary_offset_start (8)
    let end = at + 25;
    let start = if footer.summary_start == 0 {
        at
    } else {
        footer.summary_start as usize
    };
    if start > at || end > bytes.len() {
        return Err(Corrupt::SummaryStart(footer.summary_start));
    }
    let computed = super::crc32(&bytes[start..end]);
    if computed != footer.summary_crc {
        return Err(Corrupt::SummaryCrc {
            saved: footer.summary_crc,
            computed,
        });
    }
    Ok(())
}

/// Where the first top-level record with `opcode` starts (walking the record lengths from
/// after the magic; bounded by the file).
fn top_level_offset(bytes: &[u8], opcode: u8) -> Option<usize> {
    let mut offset = mcap::MAGIC.len();
    while offset + 9 <= bytes.len() {
        if bytes[offset] == opcode {
            return Some(offset);
        }
        let len = u64::from_le_bytes(bytes[offset + 1..offset + 9].try_into().ok()?) as usize;
        offset = offset.checked_add(9 + len)?;
    }
    None
}

/// Largest chunk this reader decompresses (the recorder writes ≈ 64 KiB chunks).
const MAX_CHUNK: u64 = 256 << 20;

/// A chunk's records, decompressed and CRC-checked.
fn unchunk(header: &mcap::records::ChunkHeader, data: &[u8]) -> Result<Vec<u8>, Corrupt> {
    if header.uncompressed_size > MAX_CHUNK {
        return Err(Corrupt::ChunkSize(header.uncompressed_size));
    }
    let inner = match header.compression.as_str() {
        "" => data.to_vec(),
        "zstd" => zstd::bulk::decompress(data, header.uncompressed_size as usize).map_err(Corrupt::Zstd)?,
        other => return Err(Corrupt::Compression(other.to_owned())),
    };
    if inner.len() as u64 != header.uncompressed_size {
        return Err(Corrupt::ChunkLength {
            decompressed: inner.len(),
            header: header.uncompressed_size,
        });
    }
    if header.uncompressed_crc != 0 && super::crc32(&inner) != header.uncompressed_crc {
        return Err(Corrupt::ChunkCrc);
    }
    Ok(inner)
}

/// A recorded joint state that is not the hand's.
#[derive(Debug, thiserror::Error)]
enum BadJointState {
    #[error("joint names are not the {} hand joints in order", N_JOINTS)]
    Names,
    #[error("{given} positions, expected {}", N_JOINTS)]
    Positions { given: usize },
    #[error("{given} velocities, expected {} or none", N_JOINTS)]
    Velocities { given: usize },
}

fn joint_sample(sequence: u64, log_time_ns: u64, m: &JointState) -> Result<JointStateSample, BadJointState> {
    if m.name.len() != N_JOINTS || m.name.iter().zip(vm_grasp::JOINT_NAMES).any(|(a, b)| a != b) {
        return Err(BadJointState::Names);
    }
    let position: [f64; N_JOINTS] = m
        .position
        .as_slice()
        .try_into()
        .map_err(|_| BadJointState::Positions { given: m.position.len() })?;
    let velocity = match m.velocity.len() {
        0 => [0.0; N_JOINTS],
        N_JOINTS => m.velocity.as_slice().try_into().expect("checked"),
        n => return Err(BadJointState::Velocities { given: n }),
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The typed errors keep the words of the strings they replaced (`truncated`, and the
    /// message of a bad joint state).
    #[test]
    fn messages_keep_their_words() {
        let cases: [(Corrupt, &str); 8] = [
            (Corrupt::RecordPastChunk, "corrupt chunk: a record runs past its end"),
            (
                Corrupt::ChunkBounds {
                    start: 1,
                    end: 2,
                    first: 3,
                    last: 4,
                },
                "corrupt chunk: its time bounds [1, 2] ns are not its messages' [3, 4] ns",
            ),
            (
                Corrupt::MessageIndex(3),
                "corrupt message index of channel 3 after a chunk: it does not list that chunk's messages",
            ),
            (
                Corrupt::DataCrc { saved: 0xab, computed: 0x1234 },
                "data section CRC mismatch (saved 000000ab, computed 00001234): a record outside the chunks (a message index, metadata, a chunk header) is corrupt",
            ),
            (
                Corrupt::SummaryCrc { saved: 1, computed: 2 },
                "summary section CRC mismatch (saved 00000001, computed 00000002): an index or statistics record is corrupt",
            ),
            (Corrupt::SummaryStart(9), "corrupt footer: summary start 9 is past the footer"),
            (
                Corrupt::Compression("lz4".into()),
                "chunk compression 'lz4' is not supported (hand-daemon writes zstd)",
            ),
            (
                Corrupt::ChunkLength {
                    decompressed: 5,
                    header: 6,
                },
                "corrupt chunk: 5 bytes decompressed, header says 6",
            ),
        ];
        for (e, text) in cases {
            assert_eq!(e.to_string(), text);
        }
        assert_eq!(Corrupt::ChunkSize(7).to_string(), "corrupt chunk: uncompressed size 7 bytes");
        assert_eq!(
            BadJointState::Names.to_string(),
            format!("joint names are not the {N_JOINTS} hand joints in order")
        );
        assert_eq!(
            BadJointState::Positions { given: 3 }.to_string(),
            format!("3 positions, expected {N_JOINTS}")
        );
        assert_eq!(
            BadJointState::Velocities { given: 2 }.to_string(),
            format!("2 velocities, expected {N_JOINTS} or none")
        );
    }
}
