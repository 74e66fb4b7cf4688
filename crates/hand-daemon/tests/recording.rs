//! `run --record` and `replay`: a sim recording replays bit for bit, decodes with the
//! reference Python readers, survives SIGKILL up to its last chunk, and bad input (truncated,
//! corrupt, missing channels, unexpected schemas, another profile, a tampered attachment) is a
//! clear error with a non-zero exit, never a panic.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::Duration;

use hand_daemon::recording::{Recording, COMMANDS_TOPIC, PROFILE_ATTACHMENT, STATE_RECORD_TOPIC};

fn root() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

fn hand_daemon() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hand-daemon"));
    c.current_dir(root());
    c
}

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("hand-daemon-recording-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn text(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into(), String::from_utf8_lossy(&o.stderr).into())
}

/// One sim recording (2.5 s of the object-centric medium wrap) and its run summary, shared.
fn recorded() -> &'static (PathBuf, serde_json::Value) {
    static REC: OnceLock<(PathBuf, serde_json::Value)> = OnceLock::new();
    REC.get_or_init(|| {
        let path = dir().join("sim.mcap");
        let o = hand_daemon()
            .args([
                "run",
                "--profile",
                "configs/object-centric_medium-wrap.toml",
                "--duration",
                "2.5",
                "--quiet",
                "--no-shm",
                "--json",
            ])
            .arg("--record")
            .arg(&path)
            .output()
            .unwrap();
        let (out, err) = text(&o);
        assert!(o.status.success(), "{out}\n{err}");
        (path, serde_json::from_str(&out).unwrap())
    })
}

fn replay(args: &[&str], file: &Path) -> (bool, String, String) {
    let o = hand_daemon().arg("replay").arg(file).args(args).output().unwrap();
    let (out, err) = text(&o);
    assert!(!err.contains("panicked"), "{err}");
    (o.status.success(), out, err)
}

#[test]
fn a_sim_recording_has_every_channel_and_replays_bit_for_bit() {
    let (path, summary) = recorded();
    let r = &summary["recording"];
    assert_eq!(r["dropped_state_records"], 0, "{r}");
    assert_eq!(r["dropped_joint_states"], 0, "{r}");
    assert_eq!(r["dropped_outputs"], 0, "{r}");
    assert!(r["error"].is_null(), "{r}");
    let rec = Recording::read(path).unwrap();
    assert_eq!(rec.state_records.len() as u64, summary["ticks"].as_u64().unwrap());
    assert_eq!(rec.state_records.len() as u64, r["state_records"].as_u64().unwrap());
    assert!(rec.joint_states.len() > 100);
    assert_eq!(rec.commands.len() as u64, summary["outputs_sent"].as_u64().unwrap());
    assert_eq!(rec.virtual_joint_states.len(), rec.commands.len());
    assert!(rec
        .state_records
        .iter()
        .any(|s| s.phase == hand_daemon::state_record::phase::RUNNING));
    assert_eq!(rec.metadata["hand_daemon_end"]["runtime_commands_applied"], "0");
    // The last command message is the summary's last command (the shutdown hold).
    let last = rec.commands.last().unwrap();
    let commanded = summary["commanded"].as_object().unwrap();
    let names: Vec<&str> = rec.start_key("actuator_names").unwrap().split(',').collect();
    assert_eq!(names.len(), vm_grasp::N_ACTUATORS);
    for (k, name) in names.iter().enumerate() {
        let v = commanded.get(*name).unwrap_or_else(|| panic!("{name} in {summary}"));
        // serde_json's default float parser may be 1 ulp off the printed shortest repr.
        let (got, want) = (v.as_f64().unwrap(), last.commands[k]);
        assert!(
            (got - want).abs() <= 4.0 * f64::EPSILON * want.abs().max(1.0),
            "{name}: {got} vs {want}"
        );
    }
    let (ok, out, err) = replay(&["--verify", "--json"], path);
    assert!(ok, "{out}\n{err}");
    let s: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(s["identical"], true, "{s}");
    assert_eq!(s["ticks"].as_u64().unwrap(), rec.state_records.len() as u64);
    assert!(
        s["command_messages_compared"].as_u64().unwrap() as usize >= rec.commands.len() - 1,
        "{s}"
    );
    let (ok, out, _) = replay(&[], path);
    assert!(ok && out.contains("identical bit for bit"), "{out}");
}

#[test]
fn the_python_reference_readers_decode_the_recording() {
    let (path, _) = recorded();
    let o = Command::new("python3")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/decode_recording.py"))
        .arg(path)
        .output()
        .expect("python3 (scripts/setup.sh installs mcap==1.6.0 mcap-ros2-support==0.6.0)");
    let (out, err) = text(&o);
    assert!(
        o.status.success(),
        "python decode failed (run scripts/setup.sh for mcap + mcap-ros2-support):\n{err}"
    );
    let py: serde_json::Value = serde_json::from_str(&out).unwrap();
    let rec = Recording::read(path).unwrap();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
    let as_bits = |v: &serde_json::Value| v.as_array().unwrap().iter().map(|x| x.as_u64().unwrap()).collect::<Vec<u64>>();
    assert_eq!(py["profile"], "ros2");
    assert_eq!(py["counts"][STATE_RECORD_TOPIC].as_u64().unwrap() as usize, rec.state_records.len());
    assert_eq!(py["counts"][COMMANDS_TOPIC].as_u64().unwrap() as usize, rec.commands.len());
    assert_eq!(py["counts"]["/joint_states"].as_u64().unwrap() as usize, rec.joint_states.len());
    assert_eq!(
        py["counts"]["/hand_daemon/virtual_joint_states"].as_u64().unwrap() as usize,
        rec.virtual_joint_states.len()
    );
    let c = rec.commands.last().unwrap();
    assert_eq!(py["last_command"]["seq"].as_u64().unwrap(), c.seq);
    assert_eq!(as_bits(&py["last_command"]["data"]), bits(&c.commands));
    let r = rec.state_records.last().unwrap();
    let pr = &py["last_record"];
    assert_eq!(pr["seq"].as_u64().unwrap(), r.seq);
    assert_eq!(pr["tick"].as_u64().unwrap(), r.tick);
    assert_eq!(pr["phase"].as_u64().unwrap(), r.phase as u64);
    assert_eq!(pr["measured_version"].as_u64().unwrap(), r.measured_version);
    assert_eq!(pr["clock_s"].as_u64().unwrap(), r.clock_s.to_bits());
    assert_eq!(as_bits(&pr["commands"]), bits(&r.commands));
    assert_eq!(as_bits(&pr["measured_q"]), bits(&r.measured_q));
    let j = &rec.joint_states[0];
    assert_eq!(py["first_joint_state"]["seq"].as_u64().unwrap(), j.sequence);
    assert_eq!(py["first_joint_state"]["log_time"].as_u64().unwrap(), j.log_time_ns);
    assert_eq!(as_bits(&py["first_joint_state"]["position"]), bits(&j.position));
    assert_eq!(py["first_joint_state"]["name"][0], vm_grasp::JOINT_NAMES[0]);
    let attachments: Vec<&str> = py["attachments"].as_array().unwrap().iter().map(|a| a.as_str().unwrap()).collect();
    assert_eq!(attachments, ["profile.toml", "daemon.toml"]);
    assert_eq!(py["metadata"]["hand_daemon"]["controller"], "object-centric medium-wrap");
    assert!(py["qos"].as_object().unwrap().values().all(|v| v == true), "{}", py["qos"]);
}

#[test]
fn a_recording_cut_off_by_sigkill_is_readable_up_to_its_last_chunk() {
    let path = dir().join("killed.mcap");
    let mut child = hand_daemon()
        .args(["run", "--profile", "configs/hand-centric_power-sphere.toml", "--quiet", "--no-shm"])
        .arg("--record")
        .arg(&path)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(3000));
    unsafe { libc::kill(child.id() as i32, libc::SIGKILL) };
    let _ = child.wait();
    let rec = Recording::read_recovering(&path).unwrap();
    assert!(rec.truncated.is_some(), "no footer after SIGKILL");
    assert!(rec.state_records.len() > 100, "{} state records", rec.state_records.len());
    assert!(rec.joint_states.len() > 50, "{}", rec.joint_states.len());
    assert!(!rec.commands.is_empty() && !rec.virtual_joint_states.is_empty());
    assert!(rec.attachments.contains_key(PROFILE_ATTACHMENT));
    let seqs: Vec<u64> = rec.state_records.iter().map(|r| r.seq).collect();
    assert_eq!(seqs, (1..=seqs.len() as u64).collect::<Vec<_>>(), "complete chunks, in order");
    let e = Recording::read(&path).unwrap_err().to_string();
    assert!(e.contains("killed.mcap") && e.contains("truncated"), "{e}");
    let (ok, _, err) = replay(&["--verify"], &path);
    assert!(!ok && err.contains("truncated"), "{err}");
}

/// Copies a recording record by record, leaving out `skip_topic`, renaming `rename_schema`
/// (old → new) and replacing the profile attachment's text with `profile_text`.
fn rewrite(src: &Path, dst: &Path, skip_topic: Option<&str>, rename_schema: Option<(&str, &str)>, profile_text: Option<&str>) {
    rewrite_with(src, dst, skip_topic, rename_schema, profile_text, |_| {}, |_, _, _| {})
}

/// [`rewrite`], also passing each metadata record through `edit`.
fn rewrite_with(
    src: &Path,
    dst: &Path,
    skip_topic: Option<&str>,
    rename_schema: Option<(&str, &str)>,
    profile_text: Option<&str>,
    edit: impl Fn(&mut mcap::records::Metadata),
    edit_message: impl Fn(&str, u32, &mut Vec<u8>),
) {
    let mut topics = BTreeMap::new();
    use mcap::records::{MessageHeader, Record};
    let bytes = std::fs::read(src).unwrap();
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .create(BufWriter::new(std::fs::File::create(dst).unwrap()))
        .unwrap();
    let mut schemas = BTreeMap::new();
    let mut channels = BTreeMap::new();
    for record in mcap::read::ChunkFlattener::new(&bytes).unwrap() {
        match record.unwrap() {
            Record::Schema { header, data } => {
                schemas.insert(header.id, (header.name, header.encoding, data.into_owned()));
            }
            Record::Channel(c) => {
                if Some(c.topic.as_str()) == skip_topic {
                    continue;
                }
                let (name, encoding, data) = &schemas[&c.schema_id];
                let name = match rename_schema {
                    Some((old, new)) if old == name => new.to_string(),
                    _ => name.clone(),
                };
                let sid = w.add_schema(&name, encoding, data).unwrap();
                let id = w.add_channel(sid, &c.topic, &c.message_encoding, &c.metadata).unwrap();
                channels.insert(c.id, id);
                topics.insert(id, c.topic.clone());
                topics.insert(id, c.topic.clone());
            }
            Record::Message { header, data } => {
                if let Some(&id) = channels.get(&header.channel_id) {
                    let mut data = data.into_owned();
                    edit_message(&topics[&id], header.sequence, &mut data);
                    w.write_to_known_channel(&MessageHeader { channel_id: id, ..header }, &data)
                        .unwrap();
                }
            }
            Record::Attachment { header, data, .. } => {
                let data = match profile_text {
                    Some(t) if header.name == PROFILE_ATTACHMENT => t.as_bytes().to_vec(),
                    _ => data.into_owned(),
                };
                w.attach(&mcap::Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name,
                    media_type: header.media_type,
                    data: data.into(),
                })
                .unwrap();
            }
            Record::Metadata(mut m) => {
                edit(&mut m);
                w.write_metadata(&m).unwrap()
            }
            _ => {}
        }
    }
    w.finish().unwrap();
}

fn fails(file: &Path, args: &[&str], expected: &[&str]) {
    let (ok, out, err) = replay(args, file);
    assert!(!ok, "replay of {} succeeded: {out}", file.display());
    let name = file.file_name().unwrap().to_str().unwrap();
    assert!(err.contains(name), "the error names the file {name}: {err}");
    for e in expected {
        assert!(err.contains(e), "expected '{e}' in: {err}");
    }
}

#[test]
fn a_faithful_copy_still_replays() {
    let (path, _) = recorded();
    let copy = dir().join("copy.mcap");
    rewrite(path, &copy, None, None, None);
    let (ok, out, err) = replay(&["--verify"], &copy);
    assert!(ok, "{out}\n{err}");
}

#[test]
fn truncated_and_corrupt_files_are_errors() {
    let (path, _) = recorded();
    let bytes = std::fs::read(path).unwrap();
    let cut = dir().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    fails(&cut, &["--verify"], &["truncated or corrupt"]);
    let mut flipped = bytes.clone();
    for b in &mut flipped[bytes.len() / 3..bytes.len() / 3 + 64] {
        *b ^= 0x5a;
    }
    let corrupt = dir().join("corrupt.mcap");
    std::fs::write(&corrupt, &flipped).unwrap();
    fails(&corrupt, &["--verify"], &["corrupt"]);
    let garbage = dir().join("garbage.mcap");
    std::fs::write(&garbage, "this is not an mcap file").unwrap();
    fails(&garbage, &[], &["not an MCAP file"]);
    fails(&dir().join("no-such.mcap"), &[], &["cannot read"]);
}

#[test]
fn missing_channels_and_unexpected_schemas_are_errors() {
    let (path, _) = recorded();
    let no_records = dir().join("no-records.mcap");
    rewrite(path, &no_records, Some(STATE_RECORD_TOPIC), None, None);
    fails(&no_records, &["--verify"], &["missing channel /hand_daemon/state_record"]);
    let no_states = dir().join("no-states.mcap");
    rewrite(path, &no_states, Some("/joint_states"), None, None);
    fails(&no_states, &["--verify"], &["missing channel /joint_states"]);
    let schema = dir().join("schema.mcap");
    rewrite(
        path,
        &schema,
        None,
        Some(("hand_daemon_msgs/msg/StateRecord", "hand_daemon_msgs/msg/OtherRecord")),
        None,
    );
    fails(
        &schema,
        &["--verify"],
        &[
            "channel /hand_daemon/state_record",
            "unexpected schema 'hand_daemon_msgs/msg/OtherRecord'",
        ],
    );
}

#[test]
fn another_profile_or_a_tampered_attachment_is_an_error() {
    let (path, _) = recorded();
    fails(
        path,
        &["--verify", "--profile", "configs/hand-centric_power-sphere.toml"],
        &["hand-centric_power-sphere.toml", "differs from the profile recorded", "key '"],
    );
    // The same profile passes.
    let (ok, out, err) = replay(&["--verify", "--profile", "configs/object-centric_medium-wrap.toml"], path);
    assert!(ok, "{out}\n{err}");
    let other = std::fs::read_to_string(root().join("configs/object-centric_power-sphere.toml")).unwrap();
    let tampered = dir().join("tampered.mcap");
    rewrite(path, &tampered, None, None, Some(&other));
    fails(&tampered, &["--verify"], &["attachment profile.toml", "CRC-32"]);
}

/// Damage anywhere (64 places, 16 bytes each) gives an error naming the file, or what the
/// reader returns is a prefix of the undamaged recording (bit for bit) that says why it ends,
/// or the whole recording where the damage missed the data (summary/index bytes); never a
/// panic or an unbounded allocation.
#[test]
fn damage_anywhere_never_panics() {
    let (path, _) = recorded();
    let bytes = std::fs::read(path).unwrap();
    let original = Recording::read(path).unwrap();
    let damaged = dir().join("damaged.mcap");
    let (mut errors, mut prefixes, mut whole) = (0, 0, 0);
    fn prefix_of<T: PartialEq + std::fmt::Debug>(what: &str, at: usize, got: &[T], all: &[T]) {
        assert!(
            got.len() <= all.len(),
            "damage at {at}: {} {what}, the recording has {}",
            got.len(),
            all.len()
        );
        if let Some(k) = (0..got.len()).find(|&k| got[k] != all[k]) {
            panic!("damage at {at}: {what}[{k}] read as {:?}, recorded {:?}", got[k], all[k]);
        }
    }
    for i in 0..64 {
        let at = 8 + (bytes.len() - 24) * i / 64;
        let mut b = bytes.clone();
        for x in &mut b[at..at + 16] {
            *x = x.wrapping_mul(31).wrapping_add(7);
        }
        std::fs::write(&damaged, &b).unwrap();
        match Recording::read_recovering(&damaged) {
            Err(e) => {
                assert_eq!(e.file, damaged, "damage at {at}: {e}");
                assert!(!e.message.is_empty(), "damage at {at}");
                errors += 1;
            }
            Ok(rec) => {
                prefix_of("joint states", at, &rec.joint_states, &original.joint_states);
                prefix_of("commands", at, &rec.commands, &original.commands);
                prefix_of(
                    "virtual joint states",
                    at,
                    &rec.virtual_joint_states,
                    &original.virtual_joint_states,
                );
                prefix_of("state records", at, &rec.state_records, &original.state_records);
                let complete = rec.joint_states.len() == original.joint_states.len()
                    && rec.commands.len() == original.commands.len()
                    && rec.state_records.len() == original.state_records.len();
                if complete {
                    whole += 1;
                } else {
                    assert!(
                        rec.truncated.is_some(),
                        "damage at {at}: a shorter recording that does not say why it ends"
                    );
                    prefixes += 1;
                }
                let request = hand_daemon::replay::ReplayRequest {
                    file: damaged.clone(),
                    profile: None,
                    verify: true,
                };
                if let Err(e) = hand_daemon::replay::replay_recording(&rec, &request) {
                    assert!(!e.is_empty(), "damage at {at}");
                }
            }
        }
    }
    eprintln!("damage at 64 places: {errors} errors, {prefixes} readable prefixes, {whole} whole recordings");
    assert!(
        errors + prefixes > 32,
        "most damage goes unnoticed: {errors} errors, {prefixes} prefixes, {whole} whole"
    );
}

/// Run-time commands are not recorded: a recording in which some were applied is refused.
#[test]
fn a_recording_with_applied_runtime_commands_is_refused() {
    let (path, _) = recorded();
    let commanded = dir().join("commanded.mcap");
    rewrite_with(
        path,
        &commanded,
        None,
        None,
        None,
        |m| {
            if m.name == "hand_daemon_end" {
                m.metadata.insert("runtime_commands_applied".into(), "2".into());
            }
        },
        |_, _, _| {},
    );
    fails(&commanded, &["--verify"], &["2 run-time command(s)", "cannot reproduce"]);
}

/// A file that cannot be written is a clear error before the loop starts.
#[test]
fn an_unwritable_record_file_is_a_clear_error() {
    for (file, expected) in [("/dev/full", "/dev/full"), ("/no/such/dir/x.mcap", "cannot create")] {
        let o = hand_daemon()
            .args([
                "run",
                "--profile",
                "configs/hand-centric_power-sphere.toml",
                "--duration",
                "0.5",
                "--quiet",
                "--no-shm",
                "--record",
                file,
            ])
            .output()
            .unwrap();
        let (out, err) = text(&o);
        assert!(!o.status.success(), "{out}");
        assert!(err.contains(expected) && !err.contains("panicked"), "{err}");
    }
}

/// `--verify` names the first tick and actuator whose command differs, even by one ulp.
#[test]
fn verify_names_the_first_differing_tick_and_actuator() {
    use hand_daemon::recording::schemas;
    use hand_daemon::state_record::StateRecord;
    let (path, _) = recorded();
    let rec = Recording::read(path).unwrap();
    let target = rec.state_records.iter().find(|r| r.seq >= 200 && r.published == 1).unwrap();
    let (seq, tick) = (target.seq, target.tick);
    let edited = dir().join("one-ulp.mcap");
    rewrite_with(
        path,
        &edited,
        None,
        None,
        None,
        |_| {},
        |topic, sequence, data| {
            if topic == STATE_RECORD_TOPIC && sequence as u64 == seq {
                let mut r: StateRecord = schemas::decode(data).unwrap();
                r.commands[3] = f64::from_bits(r.commands[3].to_bits() + 1);
                schemas::encode(&r, data).unwrap();
            }
        },
    );
    let actuator = rec.start_key("actuator_names").unwrap().split(',').nth(3).unwrap().to_string();
    fails(
        &edited,
        &["--verify"],
        &[&format!("tick {tick} (seq {seq})"), &format!("commands of {actuator}")],
    );
    // Without --verify it reports the difference and exits 0.
    let (ok, out, err) = replay(&["--json"], &edited);
    assert!(ok, "{err}");
    let s: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(s["identical"], false);
    assert_eq!(s["mismatches"], 1, "{s}");
    assert_eq!(s["first_mismatch"]["tick"], tick);
    assert_eq!(s["first_mismatch"]["name"], actuator.as_str());
}

/// `[loop] precompute = true` (with the joint-state trigger): the controller steps between
/// the ticks, the summary times it, and replay, which prepares exactly as the loop did,
/// reproduces every command bit for bit.
#[test]
fn a_precomputing_loop_replays_bit_for_bit() {
    let config = dir().join("precompute.toml");
    let text_in = std::fs::read_to_string(root().join("configs/daemon.toml")).unwrap();
    let edited = text_in
        .replace("precompute = false", "precompute = true")
        .replace("trigger = \"clock\"", "trigger = \"joint-states\"");
    assert_ne!(edited, text_in, "configs/daemon.toml has no precompute/trigger keys to edit");
    std::fs::write(&config, edited).unwrap();
    let path = dir().join("precompute.mcap");
    let o = hand_daemon()
        .args([
            "run",
            "--profile",
            "configs/object-centric_lateral-pinch.toml",
            "--duration",
            "2.5",
            "--quiet",
            "--no-shm",
            "--json",
        ])
        .arg("--config")
        .arg(&config)
        .arg("--record")
        .arg(&path)
        .output()
        .unwrap();
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    let summary: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(summary["prepare_us"]["p50"].as_f64().unwrap() > 0.0, "{}", summary["prepare_us"]);
    assert_eq!(summary["phase"], "running", "{summary}");
    let (ok, out, err) = replay(&["--verify", "--json"], &path);
    assert!(ok, "{out}\n{err}");
}
