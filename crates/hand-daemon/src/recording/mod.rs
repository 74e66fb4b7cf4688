//! MCAP recordings (ROS 2 profile) of `hand-daemon run --record`, and reading them back.
//!
//! Layout of a recording (header profile `ros2`, library `hand-daemon <version>`, zstd chunks
//! of at most [`writer::CHUNK_SIZE`] bytes uncompressed, each one zstd frame whose header
//! carries its content size, finished at least every [`writer::FLUSH_INTERVAL`] so that a file
//! cut off by SIGKILL is readable up to its last complete chunk):
//!
//! | topic | schema (`ros2msg`) | what | MCAP `sequence` | `log_time` |
//! |---|---|---|---|---|
//! | `[ros2] joint_states_topic` (`/joint_states`) | `sensor_msgs/msg/JointState` | each joint state the I/O thread received, mapped to [`vm_grasp::JOINT_NAMES`] order (also for `--hand sim`) | its version (1, 2, … = [`crate::state_record::StateRecord::measured_version`]) | reception time |
//! | [`COMMANDS_TOPIC`] | `std_msgs/msg/Float64MultiArray` | each output the I/O thread sent to the hand: the 20 actuator commands (rad) in [`vm_grasp::hand::ACTUATOR_JOINTS`] order, whatever the command style | [`crate::io::Output::seq`] | send time |
//! | `[ros2] virtual_joint_states_topic` (`/hand_daemon/virtual_joint_states`) | `sensor_msgs/msg/JointState` | the virtual hand of each sent output | [`crate::io::Output::seq`] | send time |
//! | [`STATE_RECORD_TOPIC`] | `hand_daemon_msgs/msg/StateRecord` | every control tick ([`crate::state_record::StateRecord`]) | its `seq` | the tick's `clock_s` |
//!
//! `log_time`, `publish_time` (= `log_time`), the joint states' header stamps and the
//! attachments' times are ROS time: nanoseconds since 1970 (`CLOCK_REALTIME`), the daemon's
//! monotonic clock ([`crate::rt::now_ns`]) plus one offset taken when the recording starts
//! ([`clock`], metadata `ros_time_offset_ns`). The state records keep the monotonic clock
//! (`clock_s`, `measured_stamp_s`), and `log_time - ros_time_offset_ns` is the monotonic
//! reading exactly, so replay never reads the wall clock. Every channel has message encoding
//! `cdr` and `offered_qos_profiles` metadata as rosbag2 writes it ([`qos`]).
//!
//! Attachments: [`PROFILE_ATTACHMENT`] (the profile's TOML text as loaded) and
//! [`CONFIG_ATTACHMENT`] (the effective daemon configuration — file plus command-line
//! overrides — serialised as TOML). Metadata [`START_METADATA`] (written first: versions,
//! controller, loop settings, CRC-32 of both attachments, joint and actuator names) and
//! [`END_METADATA`] (written at a clean end: dropped records, applied run-time commands).

pub mod clock;
pub mod qos;
pub mod reader;
pub mod schemas;
pub mod writer;

use std::sync::atomic::{AtomicU64, Ordering};

use crate::io::{MeasuredState, Output};
use crate::ring::Ring;

pub use reader::{Recording, RecordingError};
pub use writer::{Recorder, RecordingSetup, RecordingSummary};

/// Topic of the published actuator commands.
pub const COMMANDS_TOPIC: &str = "/hand_daemon/commands";
/// Topic of the per-tick state records.
pub const STATE_RECORD_TOPIC: &str = "/hand_daemon/state_record";
/// Attachment holding the profile's TOML text.
pub const PROFILE_ATTACHMENT: &str = "profile.toml";
/// Attachment holding the effective daemon configuration (TOML).
pub const CONFIG_ATTACHMENT: &str = "daemon.toml";
/// Metadata record written at the start.
pub const START_METADATA: &str = "hand_daemon";
/// Metadata record written at a clean end.
pub const END_METADATA: &str = "hand_daemon_end";
/// Version of this layout (metadata key `format_version`).
/// 2: times are ROS time (wall clock); 1: times were the daemon's monotonic clock (read as
/// such: [`Recording::ros_clock`] is then the zero offset).
pub const FORMAT_VERSION: &str = "2";
/// Label of the commands' one `Float64MultiArray` dimension.
pub const COMMANDS_LABEL: &str = "actuators";

/// Queue capacity of each [`IoTap`] stream (≈ 30 s at 125 Hz).
pub const IO_TAP_CAPACITY: usize = 4096;

/// What the I/O thread hands to the recorder: each received joint state with its version,
/// and each sent output with its send time. Bounded lock-free queues (one producer, the I/O
/// thread; one consumer, the recorder): a full queue drops and counts, nothing blocks, nothing
/// allocates after [`IoTap::new`].
pub struct IoTap {
    states: Ring<(u64, MeasuredState)>,
    outputs: Ring<(u64, Output)>,
    dropped_states: AtomicU64,
    dropped_outputs: AtomicU64,
}

impl IoTap {
    /// Queues of `capacity` entries each.
    pub fn new(capacity: usize) -> Self {
        IoTap {
            states: Ring::new(capacity),
            outputs: Ring::new(capacity),
            dropped_states: AtomicU64::new(0),
            dropped_outputs: AtomicU64::new(0),
        }
    }

    /// A received joint state and its version (I/O thread).
    pub fn offer_state(&self, version: u64, state: &MeasuredState) {
        if self.states.push((version, *state)).is_err() {
            self.dropped_states.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// An output sent at `sent_ns` ([`crate::rt::now_ns`]) (I/O thread).
    pub fn offer_output(&self, sent_ns: u64, output: &Output) {
        if self.outputs.push((sent_ns, *output)).is_err() {
            self.dropped_outputs.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// The oldest queued joint state (recorder thread).
    pub fn pop_state(&self) -> Option<(u64, MeasuredState)> {
        self.states.pop()
    }

    /// The oldest queued output (recorder thread).
    pub fn pop_output(&self) -> Option<(u64, Output)> {
        self.outputs.pop()
    }

    /// Joint states dropped because the queue was full.
    pub fn dropped_states(&self) -> u64 {
        self.dropped_states.load(Ordering::Relaxed)
    }

    /// Outputs dropped because the queue was full.
    pub fn dropped_outputs(&self) -> u64 {
        self.dropped_outputs.load(Ordering::Relaxed)
    }
}

/// CRC-32 (IEEE) of `bytes`, as written in [`START_METADATA`] for each attachment.
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

#[cfg(test)]
mod tests {
    #[test]
    fn crc32_check_value() {
        assert_eq!(super::crc32(b"123456789"), 0xCBF4_3926);
    }
}
