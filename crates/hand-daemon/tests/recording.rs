//! `run --record` and `replay`: a sim recording replays bit for bit, decodes with the
//! reference Python readers and with an independent one (rosbags), is on ROS time with zstd
//! chunks of at most 64 KiB that state their content size, survives SIGKILL up to its last
//! chunk, and bad input (truncated, corrupt, missing channels, unexpected schemas, another
//! profile, a tampered attachment) is a clear error with a non-zero exit, never a panic.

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

/// Wall-clock time (ns since 1970).
fn wall_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
}

/// The wall-clock times (ns since 1970) just before and after the run of [`recorded`].
static RECORDED_DURING: OnceLock<(u64, u64)> = OnceLock::new();

/// One sim recording (2.5 s of the object-centric medium wrap) and its run summary, shared.
fn recorded() -> &'static (PathBuf, serde_json::Value) {
    static REC: OnceLock<(PathBuf, serde_json::Value)> = OnceLock::new();
    REC.get_or_init(|| {
        let path = dir().join("sim.mcap");
        let before = wall_ns();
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
        RECORDED_DURING.get_or_init(|| (before, wall_ns()));
        let (out, err) = text(&o);
        assert!(o.status.success(), "{out}\n{err}");
        (path, serde_json::from_str(&out).unwrap())
    })
}

/// Each chunk's header and records, as written.
fn chunks(path: &Path) -> Vec<(mcap::records::ChunkHeader, Vec<u8>)> {
    let bytes = std::fs::read(path).unwrap();
    mcap::read::LinearReader::new(&bytes)
        .unwrap()
        .filter_map(|r| match r.unwrap() {
            mcap::records::Record::Chunk { header, data } => Some((header, data.into_owned())),
            _ => None,
        })
        .collect()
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
                let request = hand_daemon::cmd::replay::ReplayRequest {
                    file: damaged.clone(),
                    profile: None,
                    verify: true,
                };
                if let Err(e) = hand_daemon::cmd::replay::replay_recording(&rec, &request) {
                    assert!(!e.to_string().is_empty(), "damage at {at}");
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

/// The chunks' CRCs cover their records, not their headers (time bounds), the message
/// indexes, the metadata or the summary: the reader checks those too, so one byte changed
/// anywhere makes the strict read fail. One byte in every top-level record kind, each field
/// of a chunk header, and every 997th byte (as `test_a_changed_byte_anywhere_is_found` does
/// for the Python reader).
#[test]
fn a_changed_byte_anywhere_is_found() {
    let (path, _) = recorded();
    let bytes = std::fs::read(path).unwrap();
    // (opcode, start, end) of every top-level record, walking the lengths after the magic
    let mut records = Vec::new();
    let mut pos = 8;
    while pos + 9 <= bytes.len() - 8 {
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        records.push((bytes[pos], pos, pos + 9 + len));
        pos += 9 + len;
    }
    let kinds: std::collections::BTreeSet<u8> = records.iter().map(|r| r.0).collect();
    for op in [0x01, 0x02, 0x03, 0x04, 0x06, 0x07, 0x08, 0x09, 0x0C, 0x0F] {
        assert!(kinds.contains(&op), "no record of opcode {op:#04x}: {kinds:?}");
    }
    let mut offsets: std::collections::BTreeSet<usize> = (0..bytes.len()).step_by(997).collect();
    offsets.insert(bytes.len() - 1);
    for &op in &kinds {
        let &(_, start, end) = records.iter().find(|r| r.0 == op).unwrap();
        offsets.extend([start, start + 1, (start + end) / 2, end - 1]);
    }
    let chunk = records.iter().find(|r| r.0 == 0x06).unwrap().1;
    // message_start_time, message_end_time (low and high bytes), uncompressed_size, its CRC
    offsets.extend([0, 7, 8, 14, 15, 16, 24, 27].map(|i| chunk + 9 + i));
    let flipped = dir().join("flipped.mcap");
    let mut missed = Vec::new();
    for &at in &offsets {
        let mut b = bytes.clone();
        b[at] ^= 0xFF;
        std::fs::write(&flipped, &b).unwrap();
        if Recording::read(&flipped).is_ok() {
            missed.push((at, records.iter().find(|r| r.1 <= at && at < r.2).map(|r| r.0)));
        }
    }
    assert!(
        missed.is_empty(),
        "{} of {} changed bytes read as a good file (offset, opcode): {:?}",
        missed.len(),
        offsets.len(),
        &missed[..missed.len().min(10)]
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

/// What the third-party readers need of every chunk: one zstd frame whose header states its
/// content size (python-zstandard, and readers built on it, fail "could not determine content
/// size in frame header" otherwise), equal to the chunk's uncompressed size.
#[test]
fn zstd_chunks_state_their_content_size() {
    let (path, _) = recorded();
    let chunks = chunks(path);
    assert!(chunks.len() > 3, "{} chunks", chunks.len());
    for (i, (header, data)) in chunks.iter().enumerate() {
        assert_eq!(header.compression, "zstd", "chunk {i}");
        let declared = zstd::zstd_safe::get_frame_content_size(data).unwrap();
        assert_eq!(declared, Some(header.uncompressed_size), "chunk {i}: frame content size");
        let inner = zstd::stream::decode_all(&data[..]).unwrap();
        assert_eq!(inner.len() as u64, header.uncompressed_size, "chunk {i}: one frame");
    }
}

fn setup(path: &Path) -> hand_daemon::recording::RecordingSetup {
    hand_daemon::recording::RecordingSetup {
        actuation: vm_grasp::Actuation::Position,
        path: path.to_owned(),
        profile_path: "configs/object-centric_medium-wrap.toml".into(),
        profile_text: std::fs::read_to_string(root().join("configs/object-centric_medium-wrap.toml")).unwrap(),
        config_path: "defaults".into(),
        config_text: String::new(),
        joint_states_topic: "/joint_states".into(),
        virtual_joint_states_topic: "/hand_daemon/virtual_joint_states".into(),
        controller: "object-centric medium-wrap".into(),
        hand: "sim".into(),
        rate_hz: 125.0,
        substeps: 1,
        command_decimation: 1,
        actuator_names: (0..vm_grasp::N_ACTUATORS).map(|k| format!("a{k}")).collect(),
        publisher_qos: hand_daemon::ros::config::QosConfig::RELIABLE,
    }
}

/// Chunks hold at most 64 KiB of records (README "Recording and replay"), also when records
/// arrive faster than the recorder's periodic flush: 4000 state records queued at once fill
/// chunks by size alone, and none may go over.
#[test]
fn chunks_hold_at_most_64_kib() {
    use hand_daemon::recording::writer::CHUNK_SIZE;
    use hand_daemon::recording::Recorder;
    use hand_daemon::state_record::StateRecord;
    assert_eq!(CHUNK_SIZE, 65536);
    let path = dir().join("full-chunks.mcap");
    let recorder = Recorder::start(setup(&path)).unwrap();
    let tap = recorder.record_tap();
    for seq in 1..=4000 {
        tap.offer(&StateRecord {
            seq,
            tick: seq - 1,
            clock_s: seq as f64 * 0.008,
            ..StateRecord::default()
        });
    }
    let summary = recorder.finish(0);
    assert_eq!((summary.state_records, summary.dropped()), (4000, 0), "{summary:?}");
    let sizes: Vec<u64> = chunks(&path).iter().map(|(h, _)| h.uncompressed_size).collect();
    let largest = *sizes.iter().max().unwrap();
    assert!(largest <= CHUNK_SIZE, "a chunk of {largest} bytes: {sizes:?}");
    // Filled up to the limit (a record is ~0.9 kB), so the bound was what closed them.
    assert!(largest > CHUNK_SIZE - 1024, "{sizes:?}");
    assert_eq!(Recording::read(&path).unwrap().state_records.len(), 4000);
    // The chunks of a real run too.
    let (run, _) = recorded();
    for (h, _) in chunks(run) {
        assert!(
            h.uncompressed_size <= CHUNK_SIZE,
            "{}: a chunk of {} bytes",
            run.display(),
            h.uncompressed_size
        );
    }
}

/// `log_time` and the attachments' times are ROS time (wall clock) of the run, not the
/// daemon's monotonic clock (which ROS 2 tools and Foxglove show as 1970); the state records
/// keep the monotonic clock, and the offset in the metadata maps one to the other exactly.
#[test]
fn log_times_are_ros_time_and_state_records_keep_the_monotonic_clock() {
    let (path, summary) = recorded();
    let &(before, after) = RECORDED_DURING.get().unwrap();
    let rec = Recording::read(path).unwrap();
    assert_eq!(rec.start_key("format_version").unwrap(), "2");
    let offset: u64 = rec.start_key("ros_time_offset_ns").unwrap().parse().unwrap();
    assert_eq!(rec.ros_clock.offset_ns, offset);
    let times = rec
        .joint_states
        .iter()
        .chain(&rec.virtual_joint_states)
        .map(|s| s.log_time_ns)
        .chain(rec.commands.iter().map(|c| c.log_time_ns));
    for t in times {
        assert!(
            before <= t && t <= after,
            "log_time {t} outside the run's wall-clock {before}..{after}"
        );
    }
    let bytes = std::fs::read(path).unwrap();
    for r in mcap::read::ChunkFlattener::new(&bytes).unwrap() {
        if let mcap::records::Record::Attachment { header, .. } = r.unwrap() {
            assert!(before <= header.log_time && header.log_time <= after, "attachment {}", header.name);
        }
    }
    // The monotonic clock: seconds since the daemon started.
    let last = rec.state_records.last().unwrap();
    assert!(
        last.clock_s > 1.0 && last.clock_s < summary["wall_time_s"].as_f64().unwrap() + 30.0,
        "{}",
        last.clock_s
    );
    // A joint state's monotonic reception time, from its ROS-time log time, is the record's
    // copy bit for bit, at or before the clock of the tick that read it.
    let r = rec.state_records.iter().find(|r| r.measured_version > 0).unwrap();
    let j = rec.joint_states.iter().find(|s| s.sequence == r.measured_version).unwrap();
    assert_eq!(j.stamp_s.to_bits(), ((j.log_time_ns - offset) as f64 * 1e-9).to_bits());
    assert_eq!(j.stamp_s.to_bits(), r.measured_stamp_s.to_bits());
    assert!(j.stamp_s <= r.clock_s, "{} {}", j.stamp_s, r.clock_s);
}

/// A third-party reader, PyPI `rosbags` (its own MCAP parser, types from the file's schemas,
/// its own `offered_qos_profiles` parser), reads the recording: the message counts and values
/// are the ones the daemon's run summary reports, the times are ROS time with header stamps
/// equal to the log times, every channel offers the daemon's publisher QoS as rosbag2 writes
/// it, and every chunk (checked with python-zstandard) is one zstd frame stating its content
/// size and at most 64 KiB.
#[test]
fn rosbags_reads_what_the_daemon_reports() {
    let (path, summary) = recorded();
    let &(before, after) = RECORDED_DURING.get().unwrap();
    let o = Command::new("python3")
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/read_recording_rosbags.py"))
        .arg(path)
        .output()
        .expect("python3 (scripts/setup.sh installs rosbags==0.11.9)");
    let (out, err) = text(&o);
    assert!(o.status.success(), "rosbags read failed (run scripts/setup.sh for rosbags):\n{err}");
    let py: serde_json::Value = serde_json::from_str(&out).unwrap();
    let r = &summary["recording"];
    let topic = |t: &str| &py["topics"][t];
    for (t, key) in [
        ("/joint_states", "joint_states"),
        (COMMANDS_TOPIC, "commands"),
        ("/hand_daemon/virtual_joint_states", "virtual_joint_states"),
        (STATE_RECORD_TOPIC, "state_records"),
    ] {
        assert_eq!(topic(t)["count"], r[key], "{t}: rosbags count vs summary recording.{key}");
        assert!(r[key].as_u64().unwrap() > 10, "{r}");
        for end in ["first_log_time", "last_log_time"] {
            let ns = topic(t)[end].as_u64().unwrap();
            assert!(
                before <= ns && ns <= after,
                "{t} {end} {ns}: not ROS time of the run ({before}..{after})"
            );
        }
    }
    assert_eq!(topic(STATE_RECORD_TOPIC)["count"], summary["ticks"]);
    assert_eq!(topic(COMMANDS_TOPIC)["count"], summary["outputs_sent"]);
    assert_eq!(topic("/joint_states")["count"], summary["states_received"]);
    assert!(py["start_time"].as_u64().unwrap() >= before && py["end_time"].as_u64().unwrap() <= after + 1);
    for t in ["/joint_states", "/hand_daemon/virtual_joint_states"] {
        assert_eq!(topic(t)["msgtype"], "sensor_msgs/msg/JointState");
        assert_eq!(topic(t)["header_stamp_equals_log_time"], true, "{t}");
    }
    // Values: the last command is the summary's last command, by actuator name (serde_json's
    // default float parser may be 1 ulp off the printed shortest representation), and the
    // Rust reader's bit for bit.
    let close = |got: f64, want: f64| (got - want).abs() <= 4.0 * f64::EPSILON * want.abs().max(1.0);
    let rec = Recording::read(path).unwrap();
    let names: Vec<&str> = rec.start_key("actuator_names").unwrap().split(',').collect();
    let last = &topic(COMMANDS_TOPIC)["last"];
    assert_eq!(last["label"], "actuators");
    let data: Vec<u64> = last["data"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
    assert_eq!(data.len(), names.len());
    for (name, b) in names.iter().zip(&data) {
        let (got, want) = (f64::from_bits(*b), summary["commanded"][*name].as_f64().unwrap());
        assert!(close(got, want), "{name}: rosbags {got}, summary {want}");
    }
    assert_eq!(data, rec.commands.last().unwrap().commands.map(f64::to_bits));
    // The last state record: the summary's solver time and phase, the Rust reader's values.
    let sr = &topic(STATE_RECORD_TOPIC)["last"];
    let solver_time = f64::from_bits(sr["time_s"].as_u64().unwrap());
    assert!(
        close(solver_time, summary["solver_time_s"].as_f64().unwrap()),
        "{solver_time} {}",
        summary["solver_time_s"]
    );
    assert_eq!(summary["phase"], "running");
    assert_eq!(sr["phase"].as_u64().unwrap(), hand_daemon::state_record::phase::RUNNING as u64);
    let r_last = rec.state_records.last().unwrap();
    assert_eq!(sr["seq"].as_u64().unwrap(), r_last.seq);
    assert_eq!(sr["clock_s"].as_u64().unwrap(), r_last.clock_s.to_bits());
    let j = rec.joint_states.last().unwrap();
    let pos: Vec<u64> = topic("/joint_states")["last"]["position"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(pos, j.position.iter().map(|x| x.to_bits()).collect::<Vec<_>>());
    assert_eq!(topic("/joint_states")["last"]["name"][23], vm_grasp::JOINT_NAMES[23]);
    // QoS as rosbag2 writes it, parsed by rosbags: the daemon's publisher QoS ([ros2]
    // publisher_qos, default reliable keep-last 10), volatile, infinite durations.
    let infinite = serde_json::json!([9_223_372_036u64, 854_775_807u64]);
    for (t, v) in py["topics"].as_object().unwrap() {
        let qos = v["qos"].as_array().unwrap();
        assert_eq!(qos.len(), 1, "{t}: {qos:?}");
        let q = &qos[0];
        assert_eq!(
            (&q["history"], &q["depth"], &q["reliability"], &q["durability"], &q["liveliness"]),
            (
                &"KEEP_LAST".into(),
                &10.into(),
                &"RELIABLE".into(),
                &"VOLATILE".into(),
                &"AUTOMATIC".into()
            ),
            "{t}: {q}"
        );
        for d in ["deadline", "lifespan", "liveliness_lease_duration"] {
            assert_eq!(q[d], infinite, "{t}: {d}");
        }
        assert_eq!(q["avoid_ros_namespace_conventions"], false);
    }
    // Chunks, as python-zstandard sees them.
    let chunks = py["chunks"].as_array().unwrap();
    assert!(chunks.len() > 3);
    for (i, c) in chunks.iter().enumerate() {
        assert!(c["error"].is_null(), "chunk {i}: {}", c["error"]);
        assert_eq!(c["frame_content_size"], c["uncompressed_size"], "chunk {i}");
        assert_eq!(c["decompressed_size"], c["uncompressed_size"], "chunk {i}");
        assert!(c["uncompressed_size"].as_u64().unwrap() <= 65536, "chunk {i}: {c}");
    }
}
