//! # hand-daemon library
//!
//! The daemon's logic lives here so the binary stays thin.
//!
//! * [`io`] — what the control thread and the I/O threads exchange (lock-free [`io::Latest`]
//!   slots, [`io::HandPort`]).
//! * [`sim_hand`] — the built-in simulated hand and its port.
//! * [`rt`] — clock, absolute-deadline sleep, SCHED_FIFO / CPU pinning.
//! * [`config`] — the daemon configuration, `configs/daemon.toml`.
//! * [`console`] — stderr and stdout lines that never block or panic the run.
//! * [`safety`] — the safety supervisor and the start-up move.
//! * [`control`] — the control loop (the tick pipeline, the waiting policy) and the I/O loop.
//! * [`stats`] — lock-free timing histograms.
//! * [`state_record`] — the per-tick [`state_record::StateRecord`] and the taps that carry it
//!   to the shared-memory publisher and the recorder.
//! * [`shm`] (feature `shm`, on by default) — the state records on an iceoryx2 service: the
//!   publisher thread and a subscriber for other processes (`hand-daemon watch`).
//! * [`summary`] — the end-of-run summary ([`summary::RunSummary`]) and the exit statuses.
//! * [`daemon`] — `hand-daemon run` (threads, progress).
//! * [`recording`] — `run --record`: the MCAP recorder thread and the recording reader.
//! * [`replay`] — `hand-daemon replay`: a recording through the same controller code.
//! * [`ros`] — the ROS 2 (DDS) hand port: messages, topics, the command styles, the hand side.
//! * [`ring`] — the lock-free single-producer/single-consumer queue the threads hand items over
//!   with.
//! * [`runtime`] — run-time commands (profile, object, stop) from a command thread to the
//!   control thread.
//! * [`fake_hand`] — `hand-daemon fake-hand`: the simulated hand as a separate DDS process.

pub mod config;
pub mod console;
pub mod control;
pub mod daemon;
pub mod fake_hand;
pub mod io;
pub mod recording;
pub mod replay;
pub mod ring;
pub mod ros;
pub mod rt;
pub mod runtime;
pub mod safety;
#[cfg(feature = "shm")]
pub mod shm;
pub mod sim_hand;
pub mod state_record;
pub mod stats;
pub mod summary;

use std::fmt::Write;
use std::path::Path;

use vm_core::{read_urdf_file, Data, PackageDirs, System};

/// A human-readable summary of a hand description: degrees of freedom with limits, frames,
/// and the total mass.
pub fn info(urdf: &Path) -> vm_core::Result<String> {
    let robot = read_urdf_file(urdf, &PackageDirs::default())?;
    let model = System::virtual_only("info", robot.mechanism).compile()?;
    let mut data = Data::new(&model);
    vm_core::forward_dynamics(&model, &mut data)?;
    let mut out = String::new();
    let frames = model.frame_names().filter(|f| f.starts_with(vm_core::VIRTUAL_PREFIX)).count();
    let _ = writeln!(
        out,
        "{}: {frames} frames, {} degrees of freedom",
        urdf.display(),
        model.n_virtual_dof()
    );
    let _ = writeln!(out, "{:<4} {:<12} {:>10} {:>10}", "q", "joint", "lower", "upper");
    for (i, name) in model.dof_names().enumerate() {
        let short = name.trim_start_matches(vm_core::VIRTUAL_PREFIX);
        let (lower, upper) = model
            .joint_limits(name)
            .map(|l| (l.lower, l.upper))
            .unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
        let _ = writeln!(out, "{i:<4} {short:<12} {lower:>10.4} {upper:>10.4}");
    }
    let _ = writeln!(out, "potential energy at q = 0 (gravity −z): {:.4} J", data.energy().potential);
    Ok(out)
}

/// What `hand-daemon sim` was asked to do.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimRequest {
    /// The grasp profile (TOML).
    pub profile: std::path::PathBuf,
    /// Replaces the profile's object (and its pose).
    pub object: Option<vm_grasp::profile::ObjectPlacement>,
    /// Simulated time (s); `None` = the controller's natural length.
    pub duration_s: Option<f64>,
    /// Print JSON instead of a table.
    pub json: bool,
    /// Pick the grasp from the object's shape and proportions, keeping the profile's strategy.
    pub auto: bool,
}

/// Runs a free-motion simulation and returns what to print: the JSON summary or a table.
///
/// Order: load and validate the profile; `--object` replaces its object (pose included);
/// `--auto` then picks the grasp from that object (the profile's parameters are kept when the
/// grasp is the profile's, else the chosen controller's defaults are used); the object is
/// checked against the final controller; the controller is built and run.
pub fn sim(request: &SimRequest) -> vm_grasp::Result<String> {
    let mut profile = vm_grasp::Profile::load(&request.profile)?;
    if request.auto {
        profile = profile.auto_grasp(request.object)?;
    } else if let Some(object) = request.object {
        profile = profile.with_object(object).map_err(|e| with_hint(e, &request.profile))?;
    }
    let hand = profile.hand()?;
    let summary = vm_grasp::sim::run(
        &profile,
        &hand,
        &vm_grasp::sim::SimOptions {
            duration_s: request.duration_s,
        },
    )?;
    Ok(if request.json {
        let mut text = serde_json::to_string_pretty(&summary).expect("the summary serialises");
        text.push('\n');
        text
    } else {
        summary.to_string()
    })
}

fn with_hint(e: vm_grasp::GraspError, profile: &std::path::Path) -> vm_grasp::GraspError {
    match e {
        vm_grasp::GraspError::Object { message } => vm_grasp::GraspError::Object {
            message: format!(
                "--object does not fit {}: {message} (pass --auto to pick the grasp from the object)",
                profile.display()
            ),
        },
        other => other,
    }
}
