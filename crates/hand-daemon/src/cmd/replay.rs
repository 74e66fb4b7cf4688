//! `hand-daemon replay`: a recording's joint states, with their recorded times, through the
//! same controller code, tick by tick.
//!
//! The control loop is rebuilt from the recorded profile ([`PROFILE_ATTACHMENT`]) and the
//! effective daemon configuration ([`CONFIG_ATTACHMENT`]), both checked against their CRC-32
//! in the start metadata. Then, for each recorded [`StateRecord`] (in `seq` order, which must
//! have no gaps), [`ControlLoop::tick_with`] runs with the record's tick, `clock_s` and
//! input-fault totals and the joint state whose version (MCAP `sequence` on the joint-states
//! channel) is the record's `measured_version`, rebuilt as a [`MeasuredState`] with
//! `stamp_s` = its receive time on the daemon's monotonic clock ((`log_time` −
//! `ros_time_offset_ns`) × 10⁻⁹, the daemon clock's own formula; no wall clock is read) — `None`
//! for version 0. The joint state must agree bit for bit with the record's own copy
//! (`measured_stamp_s`, `measured_q`, `measured_qd`).
//!
//! Compared per tick, bit for bit (`f64::to_bits`): the commands (the record's `commands` =
//! the last published ones), whether the tick published, the phase, the fault bits, the
//! virtual hand; and each published output against the command message with the same `seq`
//! on [`crate::recording::COMMANDS_TOPIC`], the final shutdown hold included. `--verify` fails on the first
//! difference, naming the tick and the actuator (or field).
//!
//! Limitation: run-time commands (`/hand_daemon/grasp`, profile switches, objects) are not
//! recorded, so a recording in which any were applied (end metadata
//! `runtime_commands_applied` > 0) is refused.

use std::collections::HashMap;
use std::fmt;
use std::path::PathBuf;
use std::sync::Arc;

use serde::Serialize;
use vm_grasp::sim::NamedValues;
use vm_grasp::N_ACTUATORS;

use crate::config::DaemonConfig;
use crate::control::{ControlLoop, Shared};
use crate::error::Error;
use crate::io::MeasuredState;
use crate::recording::reader::{CommandSample, JointStateSample};
use crate::recording::{Recording, CONFIG_ATTACHMENT, END_METADATA, PROFILE_ATTACHMENT, STATE_RECORD_TOPIC};
use crate::state_record::StateRecord;

/// What `hand-daemon replay` was asked to do.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReplayRequest {
    /// The recording.
    pub file: PathBuf,
    /// A profile that must equal the recorded one (checked key by key); `None` = use the
    /// recorded profile.
    pub profile: Option<PathBuf>,
    /// Fail on the first difference from the recording.
    pub verify: bool,
}

/// The first difference between the replay and the recording.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Mismatch {
    /// Tick number.
    pub tick: u64,
    /// State-record `seq` (or the command message's `seq` for `field` = "shutdown hold").
    pub seq: u64,
    /// What differs: "commands", "published", "phase", "faults", "virtual_q", "command
    /// message", "shutdown hold".
    pub field: String,
    /// The actuator or joint, where the field is an array.
    pub name: Option<String>,
    /// Replayed value.
    pub replayed: f64,
    /// Recorded value.
    pub recorded: f64,
}

impl fmt::Display for Mismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "tick {} (seq {}): {}", self.tick, self.seq, self.field)?;
        if let Some(n) = &self.name {
            write!(f, " of {n}")?;
        }
        write!(
            f,
            ": replayed {:e} (bits {:#018x}), recorded {:e} (bits {:#018x})",
            self.replayed,
            self.replayed.to_bits(),
            self.recorded,
            self.recorded.to_bits()
        )
    }
}

/// The result of a replay.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReplaySummary {
    /// The recording.
    pub file: String,
    /// E.g. "object-centric medium-wrap".
    pub controller: String,
    /// The recorded profile's path.
    pub profile: String,
    /// Ticks replayed (= state records).
    pub ticks: u64,
    /// Outputs the replay published (the shutdown hold included when recorded).
    pub outputs: u64,
    /// Joint states in the recording.
    pub joint_states: u64,
    /// Command messages compared with a replayed output.
    pub command_messages_compared: u64,
    /// Ticks (or command messages) that differ in anything compared.
    pub mismatches: u64,
    /// The first difference.
    pub first_mismatch: Option<Mismatch>,
    /// Whether everything compared is equal bit for bit.
    pub identical: bool,
    /// Phase after the last tick.
    pub phase: &'static str,
    /// The last published commands (rad), by actuator.
    pub final_commands: Option<NamedValues>,
}

impl fmt::Display for ReplaySummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "recording         {}", self.file)?;
        writeln!(f, "controller        {} ({})", self.controller, self.profile)?;
        writeln!(
            f,
            "replayed          {} ticks, {} joint states, {} outputs ({} command messages compared), phase {}",
            self.ticks, self.joint_states, self.outputs, self.command_messages_compared, self.phase
        )?;
        match &self.first_mismatch {
            None => writeln!(f, "result            identical bit for bit"),
            Some(m) => writeln!(f, "result            {} mismatching ticks; first: {m}", self.mismatches),
        }
    }
}

/// The first key at which two TOML values differ ("" = the root), if any.
fn toml_diff(a: &toml::Value, b: &toml::Value, at: &str) -> Option<String> {
    match (a, b) {
        (toml::Value::Table(x), toml::Value::Table(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| {
                let path = if at.is_empty() { k.clone() } else { format!("{at}.{k}") };
                match (x.get(k), y.get(k)) {
                    (Some(p), Some(q)) => toml_diff(p, q, &path),
                    _ => Some(path),
                }
            })
        }
        _ if a == b => None,
        _ => Some(if at.is_empty() { "(root)".into() } else { at.into() }),
    }
}

/// Rebuilds the control loop a recording was made with.
pub fn control_loop(rec: &Recording, profile_override: Option<&std::path::Path>) -> Result<(ControlLoop, vm_grasp::Profile), Error> {
    let profile_text = rec
        .attachment_text(PROFILE_ATTACHMENT)
        .map_err(|e| Error::Recording(e.to_string()))?;
    let config_text = rec
        .attachment_text(CONFIG_ATTACHMENT)
        .map_err(|e| Error::Recording(e.to_string()))?;
    let file = rec.path.display();
    if let Some(other) = profile_override {
        let text = vm_grasp::Profile::read_text(other).map_err(|e| Error::Recording(format!("--profile {e}")))?;
        let theirs: toml::Value =
            toml::from_str(&text).map_err(|e| Error::Recording(format!("--profile {}: {}", other.display(), e.message())))?;
        let ours: toml::Value = toml::from_str(profile_text)
            .map_err(|e| Error::Recording(format!("{file}: attachment {PROFILE_ATTACHMENT}: {}", e.message())))?;
        if let Some(key) = toml_diff(&ours, &theirs, "") {
            return Err(Error::Recording(format!(
                "--profile {} differs from the profile recorded in {file} (attachment {PROFILE_ATTACHMENT}, recorded from {}) at key '{key}': \
                 this recording is from another profile",
                other.display(),
                rec.start_key("profile_path").unwrap_or("?")
            )));
        }
    }
    let config = DaemonConfig::parse(config_text).map_err(|e| Error::Recording(format!("{file}: attachment {CONFIG_ATTACHMENT}: {e}")))?;
    let profile_path = rec.start_key("profile_path").map_err(|e| Error::Recording(e.to_string()))?;
    let mut profile = vm_grasp::Profile::parse(profile_text, format!("{file}#{PROFILE_ATTACHMENT} ({profile_path})"))?;
    crate::config::apply_timing(&mut profile, &config);
    let rate = (1.0 / profile.tick_s).to_string();
    let recorded_rate = rec.start_key("rate_hz").map_err(|e| Error::Recording(e.to_string()))?;
    if rate != recorded_rate {
        return Err(Error::Recording(format!(
            "{file}: the recorded profile and configuration give {rate} Hz, metadata rate_hz says {recorded_rate}"
        )));
    }
    let control = ControlLoop::from_profile(&profile, &config, Arc::new(Shared::default()))?;
    Ok((control, profile))
}

/// `hand-daemon replay`: [`replay`], the summary as JSON or text; with `verify`, commands
/// that differ from the recording are an error ([`Error::ReplayDiffers`], with the summary).
pub fn cli(request: &ReplayRequest, json: bool) -> Result<String, Error> {
    let summary = replay(request)?;
    let text = super::summary_text(&summary, json);
    if summary.identical || !request.verify {
        Ok(text)
    } else {
        Err(Error::ReplayDiffers(text))
    }
}

/// Replays a recording (see the module documentation).
pub fn replay(request: &ReplayRequest) -> Result<ReplaySummary, Error> {
    let rec = Recording::read(&request.file).map_err(|e| Error::Recording(e.to_string()))?;
    replay_recording(&rec, request)
}

/// [`replay`] of a recording already read: check it can be replayed, rebuild the loop, run
/// each recorded tick through [`ControlLoop::tick_with`] and compare, then the shutdown hold.
pub fn replay_recording(rec: &Recording, request: &ReplayRequest) -> Result<ReplaySummary, Error> {
    let file = rec.path.display().to_string();
    check_no_runtime_commands(rec, &file)?;
    let (mut ctl, _profile) = control_loop(rec, request.profile.as_deref())?;
    let records = records_in_order(rec, &file)?;
    let states_topic = rec.joint_states_topic();
    let states: HashMap<u64, &JointStateSample> = rec.joint_states.iter().map(|s| (s.sequence, s)).collect();
    let commands: HashMap<u64, &CommandSample> = rec.commands.iter().map(|c| (c.seq, c)).collect();
    let actuators: Vec<&str> = ctl.controller().hand().actuators().iter().map(|a| a.name).collect();
    let mut tally = Tally {
        file: &file,
        verify: request.verify,
        first: None,
        mismatches: 0,
    };
    let mut compared = 0u64;
    let mut outputs = 0u64;
    for (i, r) in records.iter().enumerate() {
        let latest = recorded_state(r, &states, &file, &states_topic)?;
        let out = ctl.tick_with(r.tick, r.clock_s, r.input_faults, latest);
        tally.note(tick_mismatch(&ctl, r, out.is_some(), &actuators))?;
        if let Some(o) = out {
            outputs += 1;
            if let Some(c) = commands.get(&o.seq) {
                compared += 1;
                tally.note(first_difference(
                    r.tick,
                    o.seq,
                    "command message",
                    &actuators,
                    &o.commands,
                    &c.commands,
                ))?;
            }
        }
        // As the loop does between ticks (a no-op unless the recorded `[loop] precompute` is on).
        ctl.prepare(records.get(i + 1).map_or(r.tick + 1, |next| next.tick));
    }
    let last_tick = records.last().map_or(0, |r| r.tick);
    let next_seq = ctl.last_output().map_or(1, |o| o.seq + 1);
    if let Some(c) = commands.get(&next_seq) {
        if let Some(o) = ctl.shutdown(last_tick + 1) {
            outputs += 1;
            compared += 1;
            tally.note(first_difference(
                last_tick + 1,
                o.seq,
                "shutdown hold",
                &actuators,
                &o.commands,
                &c.commands,
            ))?;
        }
    }
    Ok(ReplaySummary {
        file: file.clone(),
        controller: ctl.controller().kind().to_string(),
        profile: rec.start_key("profile_path").unwrap_or("?").to_string(),
        ticks: records.len() as u64,
        outputs,
        joint_states: rec.joint_states.len() as u64,
        command_messages_compared: compared,
        mismatches: tally.mismatches,
        identical: tally.first.is_none(),
        first_mismatch: tally.first,
        phase: ctl.phase().name(),
        final_commands: ctl
            .last_output()
            .map(|o| NamedValues(actuators.iter().zip(&o.commands).map(|(n, v)| (n.to_string(), *v)).collect())),
    })
}

/// Run-time commands are not recorded: a recording in which any were applied is refused.
fn check_no_runtime_commands(rec: &Recording, file: &str) -> Result<(), Error> {
    if let Some(end) = rec.metadata.get(END_METADATA) {
        if let Some(n) = end.get("runtime_commands_applied").and_then(|v| v.parse::<u64>().ok()) {
            if n > 0 {
                return Err(Error::Recording(format!(
                    "{file}: {n} run-time command(s) (grasp/profile/object topics) were applied during the recording; \
                     they are not recorded, so replay cannot reproduce this run"
                )));
            }
        }
    }
    Ok(())
}

/// The state records in `seq` order, which must start at 1 and have no gaps.
fn records_in_order<'a>(rec: &'a Recording, file: &str) -> Result<Vec<&'a StateRecord>, Error> {
    let mut records: Vec<&StateRecord> = rec.state_records.iter().collect();
    records.sort_by_key(|r| r.seq);
    if records.is_empty() {
        return Err(Error::Recording(format!(
            "{file}: channel {STATE_RECORD_TOPIC} has no messages: nothing to replay"
        )));
    }
    for (i, r) in records.iter().enumerate() {
        if r.seq != i as u64 + 1 {
            return Err(Error::Recording(format!(
                "{file}: channel {STATE_RECORD_TOPIC}: state record seq {} missing (dropped while recording): the ticks cannot be replayed",
                i + 1
            )));
        }
    }
    Ok(records)
}

/// The joint state tick `r` read (its `measured_version`; `None` for 0), which must agree bit
/// for bit with the record's own copy.
fn recorded_state(
    r: &StateRecord,
    states: &HashMap<u64, &JointStateSample>,
    file: &str,
    states_topic: &str,
) -> Result<Option<MeasuredState>, Error> {
    let v = match r.measured_version {
        0 => return Ok(None),
        v => v,
    };
    let s = states.get(&v).ok_or_else(|| {
        Error::Recording(format!(
            "{file}: tick {} reads joint state version {v}, which is not on channel {states_topic} (dropped while recording?)",
            r.tick
        ))
    })?;
    let agree = s.stamp_s.to_bits() == r.measured_stamp_s.to_bits()
        && s.position.iter().zip(&r.measured_q).all(|(a, b)| a.to_bits() == b.to_bits())
        && s.velocity.iter().zip(&r.measured_qd).all(|(a, b)| a.to_bits() == b.to_bits());
    if !agree {
        return Err(Error::Recording(format!(
            "{file}: joint state version {v} on channel {states_topic} disagrees with the state record of tick {} \
             (channel {STATE_RECORD_TOPIC}): corrupt recording",
            r.tick
        )));
    }
    Ok(Some(MeasuredState {
        stamp_s: s.stamp_s,
        position: s.position,
        velocity: s.velocity,
    }))
}

/// The first difference of the replayed tick from record `r`, in the order: the commands,
/// whether it published, the phase, the fault bits, the virtual hand.
fn tick_mismatch(ctl: &ControlLoop, r: &StateRecord, published: bool, actuators: &[&str]) -> Option<Mismatch> {
    let replayed = ctl.last_output().map_or([0.0; N_ACTUATORS], |o| o.commands);
    first_difference(r.tick, r.seq, "commands", actuators, &replayed, &r.commands)
        .or_else(|| scalar_difference(r.tick, r.seq, "published", published as u32 as f64, r.published as f64))
        .or_else(|| scalar_difference(r.tick, r.seq, "phase", ctl.phase().code() as f64, r.phase as f64))
        .or_else(|| scalar_difference(r.tick, r.seq, "faults", ctl.record().faults as f64, r.faults as f64))
        .or_else(|| {
            let names = vm_grasp::JOINT_NAMES;
            first_difference(
                r.tick,
                r.seq,
                "virtual_q",
                &names,
                &ctl.controller().virtual_posture(),
                &r.virtual_q,
            )
        })
}

/// The first element where `a` (replayed) and `b` (recorded) differ bit for bit, named.
fn first_difference(tick: u64, seq: u64, field: &str, names: &[&str], a: &[f64], b: &[f64]) -> Option<Mismatch> {
    a.iter()
        .zip(b)
        .enumerate()
        .find(|(_, (x, y))| x.to_bits() != y.to_bits())
        .map(|(k, (x, y))| Mismatch {
            tick,
            seq,
            field: field.into(),
            name: Some(names.get(k).map_or_else(|| k.to_string(), |n| n.to_string())),
            replayed: *x,
            recorded: *y,
        })
}

/// `x` (replayed) against `y` (recorded), bit for bit.
fn scalar_difference(tick: u64, seq: u64, field: &str, x: f64, y: f64) -> Option<Mismatch> {
    (x.to_bits() != y.to_bits()).then(|| Mismatch {
        tick,
        seq,
        field: field.into(),
        name: None,
        replayed: x,
        recorded: y,
    })
}

/// The mismatches so far: counted, the first kept; with `--verify` the first is an error.
struct Tally<'a> {
    file: &'a str,
    verify: bool,
    first: Option<Mismatch>,
    mismatches: u64,
}

impl Tally<'_> {
    fn note(&mut self, m: Option<Mismatch>) -> Result<(), Error> {
        if let Some(m) = m {
            self.mismatches += 1;
            if self.verify {
                return Err(Error::Recording(format!("{}: replay differs from the recording at {m}", self.file)));
            }
            self.first.get_or_insert(m);
        }
        Ok(())
    }
}
