//! The recorded fixtures (`tests/fixtures/*.mcap` at the repository root, one per controller,
//! each `hand-daemon run --hand ros2` driving `hand-daemon fake-hand` over real DDS) replay bit
//! for bit: any change of a controller's numerics fails here. Re-record on purpose with
//! `scripts/record_fixtures.sh`. `tests/fixtures/format-1/` keeps a recording of the first format.

use std::path::PathBuf;

use hand_daemon::recording::Recording;
use hand_daemon::replay::{replay_recording, ReplayRequest};
use hand_daemon::state_record::phase;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/fixtures")).join(format!("{name}.mcap"))
}

fn replays_bit_for_bit(name: &str) {
    let path = fixture(name);
    let size = std::fs::metadata(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (scripts/record_fixtures.sh records it)", path.display()))
        .len();
    assert!(size < 1_000_000, "{}: {size} bytes", path.display());
    let rec = Recording::read(&path).unwrap();
    assert_eq!(rec.start_key("hand").unwrap(), "ros2", "recorded against the fake hand over DDS");
    assert_eq!(
        rec.start_key("profile_path").unwrap(),
        format!("configs/{name}.toml"),
        "the fixture of this controller"
    );
    assert!(
        rec.state_records.iter().any(|r| r.phase == phase::RUNNING),
        "{name}: the recording reaches the running phase"
    );
    let request = ReplayRequest {
        file: path.clone(),
        profile: None,
        verify: true,
    };
    let summary = replay_recording(&rec, &request).unwrap_or_else(|e| panic!("{e}"));
    assert!(summary.identical, "{summary}");
    assert_eq!(summary.ticks as usize, rec.state_records.len());
    assert!(summary.command_messages_compared > 100, "{summary}");
}

macro_rules! fixtures {
    ($($test:ident => $name:literal),* $(,)?) => {
        $(
            #[test]
            fn $test() {
                replays_bit_for_bit($name);
            }
        )*
    };
}

fixtures! {
    feedback_medium_wrap => "feedback_medium-wrap",
    hand_centric_lateral_pinch => "hand-centric_lateral-pinch",
    hand_centric_medium_wrap => "hand-centric_medium-wrap",
    hand_centric_power_sphere => "hand-centric_power-sphere",
    object_centric_lateral_pinch => "object-centric_lateral-pinch",
    object_centric_medium_wrap => "object-centric_medium-wrap",
    object_centric_power_sphere => "object-centric_power-sphere",
}

/// A recording of the first format (`format_version` 1: times on the daemon's monotonic clock,
/// made before recordings used ROS time) still reads, with a zero clock offset, and replays bit
/// for bit.
#[test]
fn a_format_1_recording_still_replays() {
    let path = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../tests/fixtures/format-1/object-centric_medium-wrap.mcap"
    ));
    let rec = Recording::read(&path).unwrap();
    assert_eq!(rec.start_key("format_version").unwrap(), "1");
    assert_eq!(rec.ros_clock.offset_ns, 0);
    assert!(rec.joint_states[0].log_time_ns < 60_000_000_000, "monotonic times");
    let request = ReplayRequest {
        file: path.clone(),
        profile: None,
        verify: true,
    };
    let summary = replay_recording(&rec, &request).unwrap_or_else(|e| panic!("{e}"));
    assert!(summary.identical && summary.command_messages_compared > 100, "{summary}");
}
