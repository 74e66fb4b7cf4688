//! ROS topic names.

use ros2_client::Name;

use crate::RosError;

/// A ROS topic name (`/ns/base`), checked.
pub fn topic_name(topic: &str) -> Result<Name, RosError> {
    let t = topic.trim();
    if t.is_empty() {
        return Err(RosError::Config("empty topic name".into()));
    }
    Name::parse(t).map_err(|e| RosError::Config(format!("'{t}' is not a valid ROS topic name: {e}")))
}
