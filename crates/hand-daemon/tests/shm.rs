//! The state records in shared memory (iceoryx2), end to end: `hand-daemon run` publishes,
//! `hand-daemon watch` and library subscribers read, in other processes. Absent, slow (never
//! reading) and crashed (SIGKILLed) subscribers leave the loop alone: every tick runs, every
//! record is published, the run exits 0. Each test uses its own service name.
#![cfg(feature = "shm")]

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use hand_daemon::shm::{StateSubscriber, SubscriberOptions};
use hand_daemon::state_record::{phase, STATE_RECORD_VERSION};

fn hand_daemon() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hand-daemon"));
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    c
}

/// A service name no other test (or test run) uses.
fn unique_service(tag: &str) -> String {
    format!("hand_daemon_test/{}/{tag}", std::process::id())
}

/// Kills the child when dropped (a failing test leaves no daemon behind).
struct Guard(Option<Child>);

impl Guard {
    fn spawn(c: &mut Command) -> Guard {
        Guard(Some(c.spawn().unwrap()))
    }
    fn child(&mut self) -> &mut Child {
        self.0.as_mut().unwrap()
    }
    /// Waits up to `limit` for the exit; (success, stdout, stderr).
    fn wait(mut self, limit: Duration) -> (bool, String, String) {
        let mut child = self.0.take().unwrap();
        let until = Instant::now() + limit;
        while child.try_wait().unwrap().is_none() {
            if Instant::now() > until {
                let _ = child.kill();
                let out = child.wait_with_output().unwrap();
                panic!(
                    "timed out after {limit:?}:\n{}\n{}",
                    String::from_utf8_lossy(&out.stdout),
                    String::from_utf8_lossy(&out.stderr)
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let out = child.wait_with_output().unwrap();
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        if let Some(c) = self.0.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

fn run(service: &str, duration: &str) -> Guard {
    Guard::spawn(
        hand_daemon()
            .args([
                "run",
                "--profile",
                "configs/object-centric_medium-wrap.toml",
                "--duration",
                duration,
            ])
            .args(["--shm-service", service, "--json", "--quiet"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    )
}

fn summary(daemon: Guard) -> serde_json::Value {
    let (ok, out, err) = daemon.wait(Duration::from_secs(60));
    assert!(ok, "hand-daemon run failed:\n{out}\n{err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}\n{err}"))
}

/// Every tick ran, every record was published (none dropped by the tap, no send errors),
/// and no gross loss of deadlines (the bound is loose: a noisy 2-core machine misses some;
/// a publisher that held up the loop would miss nearly all).
fn assert_every_tick_published(s: &serde_json::Value, ticks: u64) {
    assert_eq!(s["ticks"].as_u64(), Some(ticks), "{s}");
    assert_eq!(s["stopped_by"], "duration");
    let shm = &s["shm"];
    assert!(shm["error"].is_null(), "{shm}");
    assert_eq!(shm["published"].as_u64(), Some(ticks), "{shm}");
    assert_eq!(shm["dropped"].as_u64(), Some(0), "{shm}");
    assert_eq!(shm["send_errors"].as_u64(), Some(0), "{shm}");
    let misses = s["deadline_misses"].as_u64().unwrap();
    assert!(misses * 4 <= ticks, "{misses} deadline misses in {ticks} ticks");
}

fn watch_once_json(service: &str) -> serde_json::Value {
    let out = hand_daemon()
        .args(["watch", "--service", service, "--once", "--json", "--timeout", "20"])
        .output()
        .unwrap();
    assert!(out.status.success(), "watch: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 1, "--once prints one record: {text}");
    serde_json::from_str(lines[0]).unwrap_or_else(|e| panic!("{e}: {text}"))
}

fn assert_valid_record(r: &serde_json::Value) {
    assert!(r["seq"].as_u64().unwrap() > 0, "{r}");
    assert_eq!(r["version"].as_u64(), Some(STATE_RECORD_VERSION as u64), "{r}");
    let name = r["phase_name"].as_str().unwrap();
    assert!(phase::NAMES.contains(&name), "{name}");
    assert_eq!(phase::NAMES[r["phase"].as_u64().unwrap() as usize], name);
    for (key, len) in [
        ("measured_q", 24),
        ("measured_qd", 24),
        ("virtual_q", 24),
        ("commands", 20),
        ("input_faults", 4),
    ] {
        let v = r[key].as_array().unwrap_or_else(|| panic!("{key}: {r}"));
        assert_eq!(v.len(), len, "{key}");
        assert!(v.iter().all(|x| x.as_f64().is_some_and(f64::is_finite)), "{key}: {r}");
    }
    let time = r["time_s"].as_f64().unwrap();
    let tick = r["tick"].as_u64().unwrap();
    assert!((time - tick as f64 * 0.008).abs() < 1e-9, "time = tick × 8 ms: {r}");
    assert!(r["clock_s"].as_f64().unwrap() > 0.0);
    for key in ["energy_j", "period_s", "exec_s", "measured_stamp_s"] {
        assert!(r[key].as_f64().is_some_and(f64::is_finite), "{key}: {r}");
    }
}

/// `run` in one process, `watch --once --json` in another: one valid record; the run
/// publishes every tick.
#[test]
fn watch_once_json_reads_the_running_daemon() {
    let service = unique_service("watch-once");
    let daemon = run(&service, "3");
    let r = watch_once_json(&service);
    assert_valid_record(&r);
    // The daemon's sim hand reports from the start: the record carries a measured state.
    let s = summary(daemon);
    assert_every_tick_published(&s, 375);
    assert_eq!(s["shm"]["service"], service.as_str());
    assert!(r["seq"].as_u64().unwrap() <= 375);
}

/// A reader that starts before the daemon (and so creates the service) still receives; the
/// human format names the phase and the joints.
#[test]
fn watch_started_before_the_daemon_prints_human_lines() {
    let service = unique_service("watch-first");
    let mut watch = Guard::spawn(
        hand_daemon()
            .args(["watch", "--service", &service, "--timeout", "60"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    );
    std::thread::sleep(Duration::from_millis(300));
    let daemon = run(&service, "1.5");
    let s = summary(daemon);
    assert_every_tick_published(&s, 188);
    // SIGINT ends it (exit status 0).
    std::thread::sleep(Duration::from_millis(100));
    // SAFETY: signalling our own child by pid.
    assert_eq!(unsafe { libc::kill(watch.child().id() as libc::pid_t, libc::SIGINT) }, 0);
    let (ok, out, err) = watch.wait(Duration::from_secs(20));
    assert!(ok, "watch: {err}");
    let lines: Vec<&str> = out.lines().collect();
    // 1.5 s at most 5 lines a second (plus the last): a readable rate, not one per tick.
    assert!((2..=12).contains(&lines.len()), "{out}");
    for line in &lines {
        assert!(line.contains("seq") && line.contains("FFJ3") && line.contains("period"), "{line}");
        assert!(phase::NAMES.iter().any(|p| line.contains(p)), "{line}");
    }
}

/// No daemon: `watch --timeout` gives up with exit status 1 and says why.
#[test]
fn watch_without_a_daemon_times_out() {
    let service = unique_service("nobody");
    let out = hand_daemon()
        .args(["watch", "--service", &service, "--once", "--timeout", "0.3"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no state record") && err.contains(&service), "{err}");
}

/// No subscriber at all: every record is still published (and goes nowhere).
#[test]
fn an_absent_subscriber_does_not_matter() {
    let service = unique_service("absent");
    let s = summary(run(&service, "1"));
    assert_every_tick_published(&s, 125);
}

/// A subscriber that never reads (its buffer overflows), a `watch` process SIGKILLed mid-run
/// with its samples unreleased, and a late subscriber that reads only once, long after it
/// joined: the loop runs every tick, every record is published, the run exits 0, and the loop
/// runs as a daemon without subscribers started at the same time (same machine load): median
/// tick execution time within 1.5× + 20 µs of it, deadline misses within 2 % of the ticks of
/// its misses.
#[test]
fn slow_and_crashed_subscribers_do_not_affect_the_loop() {
    let service = unique_service("slow-crashed");
    let baseline = run(&unique_service("slow-crashed-baseline"), "6");
    let never_reads = StateSubscriber::open(
        &service,
        SubscriberOptions {
            buffer_size: 1,
            ..SubscriberOptions::default()
        },
    )
    .unwrap();
    let daemon = run(&service, "6");
    let mut crashing = Guard::spawn(
        hand_daemon()
            .args(["watch", "--service", &service, "--json"])
            .stdout(Stdio::piped())
            .stderr(Stdio::null()),
    );
    let mut lines = BufReader::new(crashing.child().stdout.take().unwrap()).lines();
    let mut seen = 0;
    for _ in 0..5 {
        let r: serde_json::Value = serde_json::from_str(&lines.next().unwrap().unwrap()).unwrap();
        assert_valid_record(&r);
        seen = r["seq"].as_u64().unwrap();
    }
    crashing.child().kill().unwrap();
    crashing.child().wait().unwrap();
    let slow = StateSubscriber::open(&service, SubscriberOptions::default()).unwrap();
    std::thread::sleep(Duration::from_millis(2500));
    // Still running (6 s): the one-record buffer holds only the newest record,
    let newest = never_reads.try_recv().unwrap().expect("a buffered record");
    assert!(newest.seq > seen + 100, "{} after {seen}", newest.seq);
    assert!(never_reads.try_recv().unwrap().is_none_or(|r| r.seq == newest.seq + 1));
    // and the slow reader's full buffer the newest 256, in order, without gaps.
    let seqs: Vec<u64> = std::iter::from_fn(|| slow.try_recv().unwrap()).map(|r| r.seq).collect();
    assert!(seqs.len() >= 200, "{}", seqs.len());
    assert!(seqs.windows(2).all(|w| w[1] == w[0] + 1), "{seqs:?}");
    let s = summary(daemon);
    assert_every_tick_published(&s, 750);
    let b = summary(baseline);
    assert_every_tick_published(&b, 750);
    let exec_p50 = |s: &serde_json::Value| s["exec_us"]["p50"].as_f64().unwrap();
    let misses = |s: &serde_json::Value| s["deadline_misses"].as_u64().unwrap();
    eprintln!(
        "with subscribers: exec p50 {:.1} µs, {} misses; without: {:.1} µs, {} misses",
        exec_p50(&s),
        misses(&s),
        exec_p50(&b),
        misses(&b)
    );
    assert!(
        exec_p50(&s) <= 1.5 * exec_p50(&b) + 20.0,
        "median tick {:.1} µs with the subscribers, {:.1} µs without",
        exec_p50(&s),
        exec_p50(&b)
    );
    assert!(
        misses(&s) <= misses(&b) + 750 / 50,
        "{} deadline misses with the subscribers, {} without",
        misses(&s),
        misses(&b)
    );
}

/// A daemon killed with SIGKILL leaves its publisher's resources behind; the next daemon on
/// the same service name removes them and publishes.
#[test]
fn a_daemon_restarted_after_a_crash_publishes_again() {
    let service = unique_service("restart");
    let mut crashed = Guard::spawn(
        hand_daemon()
            .args(["run", "--profile", "configs/hand-centric_power-sphere.toml", "--quiet"])
            .args(["--shm-service", &service])
            .stdout(Stdio::null())
            .stderr(Stdio::null()),
    );
    let r = watch_once_json(&service);
    assert_valid_record(&r);
    crashed.child().kill().unwrap();
    crashed.child().wait().unwrap();
    let s = summary(run(&service, "0.5"));
    assert_every_tick_published(&s, 63);
}

/// `--no-shm` (and `[shm] enabled = false`) turn it off; the table says so.
#[test]
fn no_shm_turns_it_off() {
    let out = hand_daemon()
        .args([
            "run",
            "--profile",
            "configs/hand-centric_power-sphere.toml",
            "--duration",
            "0.1",
            "--no-shm",
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("shared memory     off"), "{text}");
    let out = hand_daemon()
        .args([
            "run",
            "--profile",
            "configs/hand-centric_power-sphere.toml",
            "--duration",
            "0.2",
            "--quiet",
        ])
        .args(["--shm-service", &unique_service("table")])
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("25 records published, 0 dropped by the tap"), "{text}");
}

#[test]
fn watch_help_documents_every_flag() {
    let out = hand_daemon().args(["watch", "--help"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for (flag, doc) in [
        ("--service", "hand_daemon/state"),
        ("--once", "first record"),
        ("--json", "JSON object per record"),
        ("--timeout", "no record arrived"),
    ] {
        assert!(text.contains(flag) && text.contains(doc), "{flag}: {text}");
    }
    let out = hand_daemon().args(["--help"]).output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("watch") && text.contains("shared memory"), "{text}");
}

/// Python (PyPI iceoryx2 0.10.0, `scripts/shm_read.py`: a ctypes mirror of the record under
/// the same type name) receives the daemon's records. Fails, saying what to install, when
/// that Python package is missing (`scripts/setup.sh` installs it); `HAND_DAEMON_PYTHON`
/// picks the interpreter (default `python3`).
#[test]
fn python_reads_the_records_with_pypi_iceoryx2() {
    let python = std::env::var("HAND_DAEMON_PYTHON").unwrap_or_else(|_| "python3".into());
    let probe = Command::new(&python)
        .args([
            "-c",
            "import importlib.metadata as m, iceoryx2; assert m.version('iceoryx2') == '0.10.0'",
        ])
        .output();
    assert!(
        probe.as_ref().is_ok_and(|o| o.status.success()),
        "{python} has no iceoryx2 0.10.0: run scripts/setup.sh (pip install iceoryx2==0.10.0)"
    );
    let service = unique_service("python");
    let daemon = run(&service, "3");
    let out = Command::new(&python)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .args(["scripts/shm_read.py", "--service", &service, "--count", "5", "--timeout", "20"])
        .output()
        .unwrap();
    assert!(out.status.success(), "shm_read.py: {}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    let records: Vec<serde_json::Value> = text.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(records.len(), 5, "{text}");
    for r in &records {
        assert_valid_record(r);
    }
    let seqs: Vec<u64> = records.iter().map(|r| r["seq"].as_u64().unwrap()).collect();
    assert!(seqs.windows(2).all(|w| w[1] > w[0]), "{seqs:?}");
    assert_every_tick_published(&summary(daemon), 375);
}
