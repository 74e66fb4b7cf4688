//! The recorded fixtures (`tests/fixtures/*.mcap` at the repository root, one per controller,
//! each `hand-daemon run --hand ros2` driving `hand-daemon fake-hand` over real DDS) replay bit
//! for bit: any change of a controller's numerics fails here. Each covers its controller's
//! active phase (closing and, object-centric, contact with the object model) and was made with
//! its `configs/` profile, or (hand-centric, feedback) with a fixture profile that differs from
//! it only in the schedule's window (`tests/fixtures/profiles/`). Re-record on purpose with
//! `scripts/record_fixtures.sh`. `tests/fixtures/format-1/` keeps a recording of the first format.

use std::collections::BTreeMap;
use std::path::PathBuf;

use hand_daemon::cmd::replay::{replay_recording, ReplayRequest};
use hand_daemon::recording::{Recording, PROFILE_ATTACHMENT};
use hand_daemon::state_record::{phase, StateRecord};
use vm_grasp::sim::SimOptions;
use vm_grasp::{Profile, Strategy, JOINT_NAMES};

/// Smallest motion (rad) of a closing finger in the running phase: max over the finger's joints
/// and the running ticks of |q(t) − q(first running tick)|, of the virtual hand and of the hand
/// measured over DDS. The closing fingers of these fixtures move 0.2–2.8 rad; before its window
/// opens a hand-centric power sphere or lateral pinch leaves them within 0.01 rad (the 4.5 s
/// fixtures recorded before this test). The medium wrap's fingertips drift 0.12–0.17 rad as
/// their springs settle before closing: for the scheduled controllers the window check below
/// tells closing from that.
const CLOSING_MOTION_RAD: f64 = 0.1;

/// The fingers the five closing grasps move (joint-name prefixes).
const ALL_FINGERS: &[&str] = &["FF", "MF", "RF", "LF", "TH"];
/// The lateral pinch moves the thumb onto the index; middle, ring and little finger are folded
/// in its pre-shape and stay there (`tp_lateral_pinch::pre_shape`, `oc_lateral_pinch::pre_shape`).
const PINCH_FINGERS: &[&str] = &["FF", "TH"];

fn repo_path(relative: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join(relative)
}

fn fixture(name: &str) -> PathBuf {
    repo_path(&format!("tests/fixtures/{name}.mcap"))
}

fn read_fixture(name: &str) -> Recording {
    let path = fixture(name);
    let size = std::fs::metadata(&path)
        .unwrap_or_else(|e| panic!("{}: {e} (scripts/record_fixtures.sh records it)", path.display()))
        .len();
    assert!(size < 1_000_000, "{}: {size} bytes", path.display());
    Recording::read(&path).unwrap()
}

fn replays_bit_for_bit(name: &str) {
    let rec = read_fixture(name);
    assert_eq!(rec.start_key("hand").unwrap(), "ros2", "recorded against the fake hand over DDS");
    assert!(
        rec.state_records.iter().any(|r| r.phase == phase::RUNNING),
        "{name}: the recording reaches the running phase"
    );
    let request = ReplayRequest {
        file: rec.path.clone(),
        profile: None,
        verify: true,
    };
    let summary = replay_recording(&rec, &request).unwrap_or_else(|e| panic!("{e}"));
    assert!(summary.identical, "{summary}");
    assert_eq!(summary.ticks as usize, rec.state_records.len());
    assert!(summary.command_messages_compared > 100, "{summary}");
}

/// Every leaf of a TOML table by dotted key (`parameters.schedule.t_start`).
fn leaves(prefix: &str, table: &toml::Table, out: &mut BTreeMap<String, toml::Value>) {
    for (key, value) in table {
        let dotted = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{prefix}.{key}")
        };
        match value {
            toml::Value::Table(inner) => leaves(&dotted, inner, out),
            other => {
                out.insert(dotted, other.clone());
            }
        }
    }
}

fn toml_leaves(text: &str, what: &str) -> BTreeMap<String, toml::Value> {
    let table: toml::Table = text.parse().unwrap_or_else(|e| panic!("{what}: {e}"));
    let mut out = BTreeMap::new();
    leaves("", &table, &mut out);
    out
}

/// The recorded profile is `configs/<name>.toml`, key for key, or the fixture profile
/// `tests/fixtures/profiles/<name>.toml` (the recorded text, byte for byte), which may differ
/// from it only in `window`'s two keys (`<window>.t_start`, `<window>.t_end`), each named with
/// its value in the file's header. Returns the recorded text.
fn recorded_profile_is_the_configs_one(name: &str, window: Option<&str>) -> String {
    let rec = read_fixture(name);
    let recorded = String::from_utf8(rec.attachments[PROFILE_ATTACHMENT].clone()).unwrap();
    let configs_path = format!("configs/{name}.toml");
    let configs_text = std::fs::read_to_string(repo_path(&configs_path)).unwrap();
    let recorded_path = rec.start_key("profile_path").unwrap().to_owned();
    let allowed: Vec<String> = match window {
        Some(w) if recorded_path != configs_path => {
            let fixture_path = format!("tests/fixtures/profiles/{name}.toml");
            assert_eq!(
                recorded_path, fixture_path,
                "{name}: recorded with its configs/ or its fixture profile"
            );
            let committed = std::fs::read_to_string(repo_path(&fixture_path)).unwrap();
            assert_eq!(committed, recorded, "{fixture_path} is the profile the fixture was recorded with");
            vec![format!("{w}.t_start"), format!("{w}.t_end")]
        }
        _ => {
            assert_eq!(recorded_path, configs_path, "{name}: recorded with its configs/ profile");
            Vec::new()
        }
    };
    let configs = toml_leaves(&configs_text, &configs_path);
    let fixture = toml_leaves(&recorded, &recorded_path);
    let keys: std::collections::BTreeSet<&String> = configs.keys().chain(fixture.keys()).collect();
    for key in keys {
        let (want, got) = (configs.get(key), fixture.get(key));
        if want == got {
            continue;
        }
        assert!(
            allowed.contains(key),
            "{name}: the recorded profile ({recorded_path}) has {key} = {got:?}, {configs_path} {want:?}; \
             only the schedule window {allowed:?} may differ (scripts/record_fixtures.sh re-records)"
        );
        let value = got.unwrap_or_else(|| panic!("{name}: {key} missing in {recorded_path}"));
        let line = format!("#   {key} = {value}");
        assert!(
            recorded.lines().take_while(|l| l.starts_with('#')).any(|l| l.starts_with(&line)),
            "{name}: the header of {recorded_path} names the change '{line}'"
        );
    }
    recorded
}

/// The running-phase records.
fn running(rec: &Recording) -> Vec<&StateRecord> {
    rec.state_records.iter().filter(|r| r.phase == phase::RUNNING).collect()
}

/// Largest |q(t) − q(first running tick)| (rad) over `finger`'s joints and the running ticks.
fn finger_motion(records: &[&StateRecord], finger: &str, q: fn(&StateRecord) -> &[f64; 24]) -> f64 {
    let joints: Vec<usize> = (0..JOINT_NAMES.len())
        .filter(|&j| JOINT_NAMES[j].strip_prefix("rh_").is_some_and(|n| n.starts_with(finger)))
        .collect();
    assert!(!joints.is_empty(), "{finger}: no joints");
    let q0 = q(records[0]);
    records
        .iter()
        .flat_map(|r| joints.iter().map(|&j| (q(r)[j] - q0[j]).abs()))
        .fold(0.0, f64::max)
}

/// The fixture covers the grasp: every finger in `fingers` moves by [`CLOSING_MOTION_RAD`] in
/// the running phase, virtually and as measured over DDS; a scheduled controller runs past the
/// end of its window (`<window>.t_end`); an object-centric one runs long enough that a hand
/// point reaches its object model (checked by running the recorded profile's controller in free
/// motion for as many steps as the recording ran: an object-centric virtual hand does not read
/// the measured hand, so this integrates the same mechanism from the same pre-shape).
fn covers_the_grasp(name: &str, fingers: &[&str], window: Option<&str>) {
    let recorded = recorded_profile_is_the_configs_one(name, window);
    let rec = read_fixture(name);
    let records = running(&rec);
    assert!(records.len() > 100, "{name}: {} running ticks", records.len());
    let profile = Profile::parse(&recorded, name).unwrap();
    let (first, last) = (records[0], records[records.len() - 1]);
    let controller_time_s = (last.tick - first.tick) as f64 * profile.tick_s;
    for &finger in fingers {
        for (what, q) in [
            ("virtual", (|r: &StateRecord| &r.virtual_q) as fn(&StateRecord) -> &[f64; 24]),
            ("measured", |r: &StateRecord| &r.measured_q),
        ] {
            let motion = finger_motion(&records, finger, q);
            assert!(
                motion >= CLOSING_MOTION_RAD,
                "{name}: the {what} {finger} moves {motion:.4} rad in {:.2} s of running (controller time \
                 {controller_time_s:.2} s); a closing finger moves at least {CLOSING_MOTION_RAD} rad",
                records.len() as f64 * profile.tick_s
            );
        }
    }
    if let Some(w) = window {
        let table = toml_leaves(&recorded, name);
        let t_end = table[&format!("{w}.t_end")].as_float().unwrap();
        assert!(
            controller_time_s >= t_end,
            "{name}: the running phase ends at controller time {controller_time_s:.2} s, before its window ends ({w}.t_end = {t_end} s)"
        );
    }
    if profile.kind.strategy == Strategy::ObjectCentric {
        let hand = profile.hand().unwrap();
        let options = SimOptions {
            duration_s: Some(records.len() as f64 * profile.tick_s),
        };
        let summary = vm_grasp::sim::run(&profile, &hand, &options).unwrap();
        let penetration = summary.max_penetration_m.unwrap();
        assert!(
            penetration > 0.0,
            "{name}: in {} running steps no hand point reaches the object model (closest clearance {:?})",
            records.len(),
            summary.final_clearance_m
        );
    }
}

macro_rules! fixtures {
    ($($test:ident => $name:literal, $fingers:expr, $window:expr;)*) => {
        $(
            mod $test {
                use super::*;

                #[test]
                fn replays_bit_for_bit() {
                    super::replays_bit_for_bit($name);
                }

                #[test]
                fn was_recorded_with_its_configs_profile() {
                    recorded_profile_is_the_configs_one($name, $window);
                }

                #[test]
                fn covers_the_grasp() {
                    super::covers_the_grasp($name, $fingers, $window);
                }
            }
        )*
    };
}

// name, the fingers the grasp closes, the schedule's window (the table holding t_start/t_end).
fixtures! {
    feedback_medium_wrap => "feedback_medium-wrap", ALL_FINGERS, Some("parameters.wrap.schedule");
    hand_centric_lateral_pinch => "hand-centric_lateral-pinch", PINCH_FINGERS, Some("parameters");
    hand_centric_medium_wrap => "hand-centric_medium-wrap", ALL_FINGERS, Some("parameters.schedule");
    hand_centric_power_sphere => "hand-centric_power-sphere", ALL_FINGERS, Some("parameters");
    object_centric_lateral_pinch => "object-centric_lateral-pinch", PINCH_FINGERS, None;
    object_centric_medium_wrap => "object-centric_medium-wrap", ALL_FINGERS, None;
    object_centric_power_sphere => "object-centric_power-sphere", ALL_FINGERS, None;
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
