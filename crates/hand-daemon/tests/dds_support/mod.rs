//! Shared by the DDS tests and the latency benchmark: a child-process guard for
//! `hand-daemon fake-hand` and a reactive test driver (each joint state → one controller tick
//! → one output), standing in for the daemon's fixed-rate loop.
#![allow(dead_code)]

use std::io::Read;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use hand_daemon::io::{HandPort, InputFault, MeasuredState, Output};
use vm_grasp::{Commands, Controller, N_ACTUATORS, N_JOINTS};

/// `hand-daemon fake-hand` (the binary `program`) in `domain` for `duration_s` (summary as
/// JSON on stdout), in `style` (its default when `None`).
pub fn fake_hand(program: &Path, domain: u16, style: Option<&str>, duration_s: f64) -> ChildGuard {
    match style {
        Some(s) => fake_hand_with(program, domain, &["--style", s], duration_s),
        None => fake_hand_with(program, domain, &[], duration_s),
    }
}

/// [`fake_hand`] with the extra flags `extra` (e.g. `--effort`).
pub fn fake_hand_with(program: &Path, domain: u16, extra: &[&str], duration_s: f64) -> ChildGuard {
    let mut args: Vec<String> = [
        "fake-hand",
        "--json",
        "--domain-id",
        &domain.to_string(),
        "--duration",
        &duration_s.to_string(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.extend(extra.iter().map(|s| s.to_string()));
    ChildGuard::spawn(program, &args, &repo_root(), "fake-hand")
}

/// `hand-daemon run --profile PROFILE --hand ros2 --config CONFIG --duration S --json` and the
/// `extra` flags (the binary `program`), from the repository root, as the child `name`.
pub fn run_on_ros2(program: &Path, profile: &str, config: &Path, duration_s: f64, extra: &[&str], name: &str) -> ChildGuard {
    let mut args: Vec<String> = [
        "run",
        "--profile",
        profile,
        "--hand",
        "ros2",
        "--config",
        config.to_str().unwrap(),
        "--duration",
        &duration_s.to_string(),
        "--json",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.extend(extra.iter().map(|s| s.to_string()));
    ChildGuard::spawn(program, &args, &repo_root(), name)
}

/// A child process that is killed (and reaped) when dropped, e.g. when a test fails.
pub struct ChildGuard {
    child: Option<Child>,
    name: String,
}

impl ChildGuard {
    /// Starts `program args…` in `dir` with stdout and stderr captured.
    pub fn spawn(program: &Path, args: &[String], dir: &Path, name: &str) -> ChildGuard {
        let child = Command::new(program)
            .args(args)
            .current_dir(dir)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name} ({}): {e}", program.display()));
        ChildGuard {
            child: Some(child),
            name: name.to_owned(),
        }
    }

    /// The process id, while not waited for.
    pub fn pid(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    /// Sends SIGINT (a clean stop).
    pub fn interrupt(&self) {
        if let Some(c) = &self.child {
            // SAFETY: plain kill(2) on our own child's pid.
            unsafe { libc::kill(c.id() as libc::pid_t, libc::SIGINT) };
        }
    }

    /// Waits up to `timeout` for the exit; returns (success, stdout, stderr). Kills it on timeout.
    pub fn wait(self, timeout: Duration) -> (bool, String, String) {
        let (code, out, err) = self.wait_code(timeout);
        (code == Some(0), out, err)
    }

    /// As [`ChildGuard::wait`], with the exit code (`None`: killed by a signal or the timeout).
    pub fn wait_code(mut self, timeout: Duration) -> (Option<i32>, String, String) {
        let mut child = self.child.take().expect("not waited yet");
        let deadline = Instant::now() + timeout;
        let status = loop {
            match child.try_wait().expect("try_wait") {
                Some(s) => break Some(s),
                None if Instant::now() >= deadline => {
                    let _ = child.kill();
                    let _ = child.wait();
                    break None;
                }
                None => std::thread::sleep(Duration::from_millis(20)),
            }
        };
        let mut out = String::new();
        let mut err = String::new();
        if let Some(mut s) = child.stdout.take() {
            let _ = s.read_to_string(&mut out);
        }
        if let Some(mut s) = child.stderr.take() {
            let _ = s.read_to_string(&mut err);
        }
        match status {
            Some(s) => (s.code(), out, err),
            None => (None, out, format!("{err}\n{} did not exit within {timeout:?}: killed", self.name)),
        }
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// What a driver run saw.
#[derive(Debug, Default)]
pub struct DriveReport {
    /// Good joint states.
    pub states: u64,
    /// Bad ones, by `InputFault`.
    pub faults: Vec<InputFault>,
    /// First and last measured state.
    pub first: Option<MeasuredState>,
    /// Last measured state.
    pub last: Option<MeasuredState>,
    /// The last commands sent.
    pub commands: Commands,
    /// Outputs sent.
    pub outputs: u64,
    /// Time from taking a state out of the port to `send` returning (ns), per output.
    pub turnaround_ns: Vec<u64>,
}

/// Each good joint state → `tick(t, state, &mut commands, &mut virtual_q)` → `port.send`, for
/// `duration` (t = ticks × `tick_s`). Ticks only once a state arrived.
pub fn drive(
    port: &mut dyn HandPort,
    duration: Duration,
    tick_s: f64,
    mut tick: impl FnMut(f64, &MeasuredState, &mut Commands, &mut [f64; N_JOINTS]),
) -> DriveReport {
    let start = Instant::now();
    let mut report = DriveReport::default();
    let mut virtual_q = [0.0; N_JOINTS];
    let mut commands = [0.0; N_ACTUATORS];
    let mut last_tick: Option<Instant> = None;
    while start.elapsed() < duration {
        match port.poll(Duration::from_millis(20)) {
            Some(Ok(state)) => {
                let t0 = Instant::now();
                report.states += 1;
                report.first.get_or_insert(state);
                report.last = Some(state);
                tick(report.outputs as f64 * tick_s, &state, &mut commands, &mut virtual_q);
                report.outputs += 1;
                let output = Output {
                    seq: report.outputs,
                    time_s: report.outputs as f64 * tick_s,
                    commands,
                    virtual_q,
                    faults: 0,
                    period_s: last_tick.map_or(tick_s, |t| t.elapsed().as_secs_f64()),
                    exec_s: t0.elapsed().as_secs_f64(),
                    energy_j: 0.0,
                };
                last_tick = Some(t0);
                port.send(&output);
                report.turnaround_ns.push(t0.elapsed().as_nanos() as u64);
            }
            Some(Err(f)) => report.faults.push(f),
            None => {}
        }
    }
    report.commands = commands;
    report
}

/// A tick function running a grasp controller.
pub fn controller_tick(controller: &mut Controller) -> impl FnMut(f64, &MeasuredState, &mut Commands, &mut [f64; N_JOINTS]) + '_ {
    move |t, state, commands, virtual_q| {
        controller.step(t, &state.position, &state.velocity).expect("controller step");
        controller.commands(commands);
        *virtual_q = controller.virtual_posture();
    }
}

/// The repository root.
pub fn repo_root() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}
