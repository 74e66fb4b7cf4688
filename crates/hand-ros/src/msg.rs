//! Hand-written ROS 2 message structs.
//!
//! CDR is positional: every struct lists its fields in the order of the `.msg` (IDL) definition,
//! with the IDL's integer widths. The DDS type name of each message is its [`RosMessage::TYPE`]
//! (`("sensor_msgs", "JointState")` → `sensor_msgs::msg::dds_::JointState_`).

use serde::{Deserialize, Serialize};

/// A message with its ROS 2 package and type name.
pub trait RosMessage: Serialize + for<'de> Deserialize<'de> + Send + 'static {
    /// (package, type), e.g. `("sensor_msgs", "JointState")`.
    const TYPE: (&'static str, &'static str);
}

macro_rules! ros_message {
    ($t:ty, $pkg:literal, $name:literal) => {
        impl RosMessage for $t {
            const TYPE: (&'static str, &'static str) = ($pkg, $name);
        }
    };
}

/// `builtin_interfaces/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds since the Unix epoch.
    pub sec: i32,
    /// Nanoseconds, 0..10⁹.
    pub nanosec: u32,
}

impl Time {
    /// From seconds (saturating to the `i32` range).
    pub fn from_secs_f64(t: f64) -> Time {
        let t = if t.is_finite() { t } else { 0.0 };
        let sec = t.floor();
        let mut nanosec = ((t - sec) * 1e9).round() as u32;
        let mut sec = sec.clamp(i32::MIN as f64, i32::MAX as f64) as i32;
        if nanosec >= 1_000_000_000 {
            nanosec -= 1_000_000_000;
            sec = sec.saturating_add(1);
        }
        Time { sec, nanosec }
    }

    /// The system clock now (ROS time stamps are wall-clock time).
    pub fn now() -> Time {
        let d = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        Time {
            sec: d.as_secs().min(i32::MAX as u64) as i32,
            nanosec: d.subsec_nanos(),
        }
    }

    /// In seconds.
    pub fn as_secs_f64(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
}
ros_message!(Time, "builtin_interfaces", "Time");

/// `builtin_interfaces/Duration`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Duration {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, 0..10⁹.
    pub nanosec: u32,
}

impl Duration {
    /// From seconds.
    pub fn from_secs_f64(t: f64) -> Duration {
        let Time { sec, nanosec } = Time::from_secs_f64(t);
        Duration { sec, nanosec }
    }

    /// In seconds.
    pub fn as_secs_f64(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
}
ros_message!(Duration, "builtin_interfaces", "Duration");

/// `std_msgs/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// Time stamp.
    pub stamp: Time,
    /// Frame of reference.
    pub frame_id: String,
}
ros_message!(Header, "std_msgs", "Header");

/// `sensor_msgs/JointState`: parallel arrays (`position`, `velocity`, `effort` may be empty).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointState {
    /// Header.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions (rad).
    pub position: Vec<f64>,
    /// Velocities (rad/s).
    pub velocity: Vec<f64>,
    /// Efforts (N·m).
    pub effort: Vec<f64>,
}
ros_message!(JointState, "sensor_msgs", "JointState");

/// `std_msgs/Float64`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64 {
    /// The value.
    pub data: f64,
}
ros_message!(Float64, "std_msgs", "Float64");

/// `std_msgs/String`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct StringMsg {
    /// The text.
    pub data: String,
}
ros_message!(StringMsg, "std_msgs", "String");

/// `std_msgs/Empty`. An empty IDL struct is serialised as one `uint8` (`structure_needs_at_least_one_member`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Empty {
    /// The placeholder byte rosidl generates for an empty struct.
    pub structure_needs_at_least_one_member: u8,
}
ros_message!(Empty, "std_msgs", "Empty");

/// `std_msgs/MultiArrayDimension`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MultiArrayDimension {
    /// Label of the dimension.
    pub label: String,
    /// Its size.
    pub size: u32,
    /// Stride.
    pub stride: u32,
}
ros_message!(MultiArrayDimension, "std_msgs", "MultiArrayDimension");

/// `std_msgs/MultiArrayLayout`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MultiArrayLayout {
    /// Dimensions.
    pub dim: Vec<MultiArrayDimension>,
    /// Padding elements at the front of `data`.
    pub data_offset: u32,
}
ros_message!(MultiArrayLayout, "std_msgs", "MultiArrayLayout");

/// `std_msgs/Float64MultiArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Float64MultiArray {
    /// Layout.
    pub layout: MultiArrayLayout,
    /// Data.
    pub data: Vec<f64>,
}
ros_message!(Float64MultiArray, "std_msgs", "Float64MultiArray");

impl Float64MultiArray {
    /// A one-dimensional array with a labelled dimension.
    pub fn vector(label: &str, data: Vec<f64>) -> Self {
        let n = data.len() as u32;
        Float64MultiArray {
            layout: MultiArrayLayout {
                dim: vec![MultiArrayDimension {
                    label: label.to_owned(),
                    size: n,
                    stride: n,
                }],
                data_offset: 0,
            },
            data,
        }
    }
}

/// `trajectory_msgs/JointTrajectoryPoint`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectoryPoint {
    /// Positions (rad), `joint_names` order.
    pub positions: Vec<f64>,
    /// Velocities (may be empty).
    pub velocities: Vec<f64>,
    /// Accelerations (may be empty).
    pub accelerations: Vec<f64>,
    /// Efforts (may be empty).
    pub effort: Vec<f64>,
    /// When to reach the point, from the trajectory's start.
    pub time_from_start: Duration,
}
ros_message!(JointTrajectoryPoint, "trajectory_msgs", "JointTrajectoryPoint");

/// `trajectory_msgs/JointTrajectory`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectory {
    /// Header (stamp 0 = start now).
    pub header: Header,
    /// Joint names.
    pub joint_names: Vec<String>,
    /// Points.
    pub points: Vec<JointTrajectoryPoint>,
}
ros_message!(JointTrajectory, "trajectory_msgs", "JointTrajectory");

/// `geometry_msgs/Point`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// z (m).
    pub z: f64,
}
ros_message!(Point, "geometry_msgs", "Point");

/// `geometry_msgs/Quaternion`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}
ros_message!(Quaternion, "geometry_msgs", "Quaternion");

impl Default for Quaternion {
    fn default() -> Self {
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

/// `geometry_msgs/Pose`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position (m).
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}
ros_message!(Pose, "geometry_msgs", "Pose");

/// `geometry_msgs/PoseStamped`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Header.
    pub header: Header,
    /// Pose.
    pub pose: Pose,
}
ros_message!(PoseStamped, "geometry_msgs", "PoseStamped");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_round_trips_and_carries() {
        let t = Time::from_secs_f64(12.25);
        assert_eq!(
            t,
            Time {
                sec: 12,
                nanosec: 250_000_000
            }
        );
        assert!((t.as_secs_f64() - 12.25).abs() < 1e-12);
        assert_eq!(Time::from_secs_f64(0.9999999999), Time { sec: 1, nanosec: 0 });
        assert_eq!(Time::from_secs_f64(f64::NAN), Time::default());
        assert_eq!(
            Duration::from_secs_f64(0.008),
            Duration {
                sec: 0,
                nanosec: 8_000_000
            }
        );
    }

    #[test]
    fn vector_layout() {
        let m = Float64MultiArray::vector("actuators", vec![1.0, 2.0]);
        assert_eq!(m.layout.dim[0].size, 2);
        assert_eq!(m.layout.dim[0].label, "actuators");
    }
}
