//! The DDS link under the faults of real use (issue 14, item 1), with the real binaries:
//! `hand-daemon run --hand ros2` against `hand-daemon fake-hand`, each in its own process.
//!
//! * A stop and continue (`kill -STOP` / `-CONT`, what Ctrl-Z + `fg`, a debugger attach or
//!   `strace -p` do) of either process makes `epoll_wait` in RustDDS's threads return `EINTR`;
//!   the joint states and commands must flow again afterwards.
//! * A hand that falls silent is a lost link: the daemon says so (phase `link-lost`, the
//!   fault count, the progress line) instead of reporting `running`.
//!
//! Own DDS domains (71, 72; UDP ports 7400 + 250 · domain), apart from the other DDS tests'.

mod dds_support;

use std::path::PathBuf;
use std::time::Duration;

use dds_support::{fake_hand, ChildGuard};
use vm_grasp::ShadowHand;

fn binary() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_hand-daemon"))
}

/// `hand-daemon run --hand ros2` for `duration_s` in `domain`, summary as JSON on stdout,
/// progress lines on stderr unless `quiet`.
fn daemon(domain: u16, duration_s: f64, quiet: bool, dir: &std::path::Path) -> ChildGuard {
    let config = dir.join("daemon.toml");
    std::fs::write(&config, format!("[ros2]\ndomain_id = {domain}\n")).unwrap();
    let extra: &[&str] = if quiet { &["--quiet"] } else { &[] };
    dds_support::run_on_ros2(
        &binary(),
        "configs/object-centric_power-sphere.toml",
        &config,
        duration_s,
        extra,
        "hand-daemon run",
    )
}

fn signal(child: &ChildGuard, sig: libc::c_int) {
    let pid = child.pid().expect("running");
    // SAFETY: plain kill(2) on our own child's pid.
    assert_eq!(unsafe { libc::kill(pid as libc::pid_t, sig) }, 0, "kill({pid}, {sig})");
}

/// Stops `child` for `pause` and continues it.
fn stop_and_continue(child: &ChildGuard, pause: Duration) {
    signal(child, libc::SIGSTOP);
    std::thread::sleep(pause);
    signal(child, libc::SIGCONT);
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hand-daemon-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The daemon stopped for 0.1 s, later the fake hand for 2 s (longer than `[safety]
/// link_lost_periods` = 125 periods = 1 s): joint states flow again after both, the daemon's
/// commands reach the hand to the last one (the shutdown hold), the one loss is counted and
/// over by the end (phase `running`).
#[test]
fn dds_survives_a_stop_and_continue_of_either_process() {
    let domain = 71;
    let dir = temp_dir("dds-stop");
    let hand_proc = fake_hand(&binary(), domain, None, 40.0);
    let run = daemon(domain, 12.0, true, &dir);
    // The grasp is running (discovery and the 1 s start-up are over).
    std::thread::sleep(Duration::from_secs(4));
    stop_and_continue(&run, Duration::from_millis(100));
    std::thread::sleep(Duration::from_secs(1));
    stop_and_continue(&hand_proc, Duration::from_secs(2));
    let (ok, out, err) = run.wait(Duration::from_secs(40));
    assert!(ok, "hand-daemon run failed:\n{out}\n{err}");
    hand_proc.interrupt();
    let (fake_ok, fake_out, fake_err) = hand_proc.wait(Duration::from_secs(10));
    assert!(fake_ok, "fake-hand failed:\n{fake_out}\n{fake_err}");
    std::fs::remove_dir_all(&dir).ok();
    let run: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}\n{err}"));
    let fake: serde_json::Value = serde_json::from_str(&fake_out).unwrap_or_else(|e| panic!("{e}: {fake_out}\n{fake_err}"));

    // 12 s at 125 Hz less the 2 s stop, discovery and slack: the states resumed after both
    // stops (without the fix they end at the first one, 4 s in: ~400).
    let states = run["states_received"].as_u64().unwrap();
    assert!(states > 900, "joint states received: {states} ({run})");
    assert_eq!(run["flushed"], true, "{run}");
    let hand = ShadowHand::project_default().unwrap();
    for a in hand.actuators() {
        let sent = run["commanded"][a.name].as_f64().unwrap();
        let got = fake["final_commands"][a.name].as_f64().unwrap();
        assert!(
            (sent - got).abs() < 1e-9,
            "{}: the daemon sent {sent} last, the hand has {got}",
            a.name
        );
    }
    assert_eq!(run["phase"], "running", "the link came back: {run}");
    assert_eq!(run["faults"]["link_losses"], 1, "the fake hand's 2 s stop, and only it: {run}");
}

/// The hand goes away mid-run (fake-hand ends after 5 s, the daemon runs 9 s): no joint
/// state for more than `link_lost_periods` → the progress line says LINK LOST, the summary's
/// phase is `link-lost`, the loss is counted and the exit status is 4; the commands were held.
#[test]
fn a_silent_hand_is_reported_as_a_lost_link() {
    let domain = 72;
    let dir = temp_dir("dds-silent");
    let hand_proc = fake_hand(&binary(), domain, None, 5.0);
    let run = daemon(domain, 9.0, false, &dir);
    let (code, out, err) = run.wait_code(Duration::from_secs(40));
    assert_eq!(code, Some(4), "a run that ends with the link lost exits 4:\n{out}\n{err}");
    let _ = hand_proc.wait(Duration::from_secs(10));
    std::fs::remove_dir_all(&dir).ok();
    let run: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}\n{err}"));
    assert!(run["states_received"].as_u64().unwrap() > 200, "the hand was there first: {run}");
    assert_eq!(run["phase"], "link-lost", "{run}");
    assert_eq!(run["faults"]["link_losses"], 1, "{run}");
    assert!(run["faults"]["stale_ticks"].as_u64().unwrap() > 125, "{run}");
    assert!(err.contains("LINK LOST"), "the progress line says so:\n{err}");
}
