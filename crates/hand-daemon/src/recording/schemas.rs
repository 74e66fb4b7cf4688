//! The `ros2msg` schemas of a recording and the CDR codec of its messages.
//!
//! Each schema's text is the top-level `.msg` definition followed, for each dependency, by a
//! line of 80 `=`, a line `MSG: pkg/Name` and that message's definition (the MCAP ROS 2
//! profile, as rosbag2 writes it). Messages are CDR, little-endian, with the 4-byte
//! encapsulation header `00 01 00 00`.

use serde::{de::DeserializeOwned, Serialize};

/// `sensor_msgs/msg/JointState`.
pub const JOINT_STATE: &str = "sensor_msgs/msg/JointState";
/// `std_msgs/msg/Float64MultiArray`.
pub const FLOAT64_MULTI_ARRAY: &str = "std_msgs/msg/Float64MultiArray";
/// `hand_daemon_msgs/msg/StateRecord`: [`crate::state_record::StateRecord`], field for field.
pub const STATE_RECORD: &str = "hand_daemon_msgs/msg/StateRecord";

const SEPARATOR: &str = "================================================================================";

const TIME_MSG: &str = "int32 sec\nuint32 nanosec\n";
const HEADER_MSG: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";

/// The schema text of `name` (one of the constants above), `None` for any other.
pub fn schema_text(name: &str) -> Option<String> {
    let dep = |text: &mut String, name: &str, body: &str| {
        text.push_str(SEPARATOR);
        text.push_str("\nMSG: ");
        text.push_str(name);
        text.push('\n');
        text.push_str(body);
    };
    match name {
        JOINT_STATE => {
            let mut t = String::from("std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n");
            dep(&mut t, "std_msgs/Header", HEADER_MSG);
            dep(&mut t, "builtin_interfaces/Time", TIME_MSG);
            Some(t)
        }
        FLOAT64_MULTI_ARRAY => {
            let mut t = String::from("std_msgs/MultiArrayLayout layout\nfloat64[] data\n");
            dep(
                &mut t,
                "std_msgs/MultiArrayLayout",
                "std_msgs/MultiArrayDimension[] dim\nuint32 data_offset\n",
            );
            dep(&mut t, "std_msgs/MultiArrayDimension", "string label\nuint32 size\nuint32 stride\n");
            Some(t)
        }
        STATE_RECORD => Some(STATE_RECORD_MSG.to_owned()),
        _ => None,
    }
}

/// The `.msg` text of `hand_daemon_msgs/msg/StateRecord` (no dependencies). Field order and
/// widths are those of [`crate::state_record::StateRecord`]; joint arrays are in
/// [`vm_grasp::JOINT_NAMES`] order, actuator arrays in [`vm_grasp::hand::ACTUATOR_JOINTS`] order.
pub const STATE_RECORD_MSG: &str = "\
# One control tick of hand-daemon (layout version 1). Units: s, rad, rad/s, J.
uint32 version
uint32 phase
uint64 seq
uint64 tick
float64 time_s
float64 clock_s
uint64 measured_version
float64 measured_stamp_s
float64[24] measured_q
float64[24] measured_qd
float64[24] virtual_q
float64[20] commands
uint32 faults
uint32 published
float64 energy_j
float64 period_s
float64 exec_s
uint64[4] input_faults
";

/// A message that does not encode or decode as CDR.
#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    /// Fewer bytes than the encapsulation header.
    #[error("{len} bytes: too short for a CDR message")]
    TooShort {
        /// The message's length (bytes).
        len: usize,
    },
    /// An encapsulation header that is neither little- nor big-endian plain CDR.
    #[error("unknown CDR encapsulation kind {0}")]
    Encapsulation(u8),
    /// The payload does not decode as the type.
    #[error("CDR: {0}")]
    Decode(cdr_encoding::Error),
    /// The value does not encode.
    #[error("{0}")]
    Encode(cdr_encoding::Error),
}

/// Encodes `value` as a CDR (little-endian) message with its encapsulation header into `buf`
/// (cleared first; reuse it to avoid allocating).
pub fn encode<T: Serialize>(value: &T, buf: &mut Vec<u8>) -> Result<(), CdrError> {
    buf.clear();
    buf.extend_from_slice(&[0, 1, 0, 0]);
    cdr_encoding::to_writer::<T, byteorder::LittleEndian, _>(&mut *buf, value).map_err(CdrError::Encode)
}

/// Decodes a CDR message (little- or big-endian, by its encapsulation header).
pub fn decode<T: DeserializeOwned>(data: &[u8]) -> Result<T, CdrError> {
    if data.len() < 4 {
        return Err(CdrError::TooShort { len: data.len() });
    }
    let result = match data[1] {
        1 => cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(&data[4..]),
        0 => cdr_encoding::from_bytes::<T, byteorder::BigEndian>(&data[4..]),
        other => return Err(CdrError::Encapsulation(other)),
    };
    result.map(|(v, _)| v).map_err(CdrError::Decode)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::state_record::StateRecord;

    #[test]
    fn a_state_record_round_trips_and_has_the_fixed_size() {
        let mut r = StateRecord {
            seq: 7,
            tick: 6,
            clock_s: 1.25,
            ..StateRecord::default()
        };
        r.commands[3] = -0.5;
        r.input_faults[2] = 9;
        let mut buf = Vec::new();
        encode(&r, &mut buf).unwrap();
        assert_eq!(buf.len(), 4 + std::mem::size_of::<StateRecord>(), "CDR = the #[repr(C)] layout");
        assert_eq!(&buf[4..], unsafe {
            std::slice::from_raw_parts(&r as *const StateRecord as *const u8, std::mem::size_of::<StateRecord>())
        });
        assert_eq!(decode::<StateRecord>(&buf).unwrap(), r);
    }

    #[test]
    fn schemas_separate_dependencies() {
        let t = schema_text(JOINT_STATE).unwrap();
        assert_eq!(t.lines().filter(|l| *l == SEPARATOR).count(), 2);
        assert!(t.contains("\nMSG: std_msgs/Header\n"));
        assert_eq!(SEPARATOR.len(), 80);
        assert!(schema_text("foo/msg/Bar").is_none());
    }
}
