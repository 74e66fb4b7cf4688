//! Hostile run-time commands to the running daemon (`hand-daemon run --hand ros2`) over DDS:
//! profile paths naming a file far over the size limit, `/dev/zero`, a FIFO nobody writes
//! and a directory, and a command text far over the text limit. Each is rejected with a
//! reason, quickly, without reading it whole (or blocking on it); the joint states keep
//! flowing meanwhile (no stale or missing-state ticks) and SIGINT still stops the daemon
//! within a bounded time, with the final hold flushed.

mod dds_support;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use dds_support::{repo_root, ChildGuard};
use hand_daemon::ros::msg::StringMsg;
use hand_daemon::ros::node::RosNode;
use hand_daemon::ros::QosConfig;

fn spawn(args: &[&str], name: &str) -> ChildGuard {
    let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    ChildGuard::spawn(&PathBuf::from(env!("CARGO_BIN_EXE_hand-daemon")), &args, &repo_root(), name)
}

#[test]
fn hostile_profile_commands_are_refused_and_the_loop_keeps_running() {
    let domain = 53;
    let dir = std::env::temp_dir().join(format!("hand-daemon-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("daemon.toml");
    std::fs::write(&config, format!("[ros2]\ndomain_id = {domain}\n")).unwrap();
    // 200 MB, sparse: created at once, would take seconds and 200 MB to read and parse.
    let big = dir.join("big.toml");
    std::fs::File::create(&big).unwrap().set_len(200_000_000).unwrap();
    let fifo = dir.join("fifo.toml");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let subdir = dir.join("profile.d");
    std::fs::create_dir_all(&subdir).unwrap();

    let hand = spawn(
        &["fake-hand", "--json", "--domain-id", &domain.to_string(), "--duration", "40"],
        "fake-hand",
    );
    let daemon = spawn(
        &[
            "run",
            "--profile",
            "configs/object-centric_power-sphere.toml",
            "--hand",
            "ros2",
            "--config",
            config.to_str().unwrap(),
            "--json",
            "--quiet",
        ],
        "hand-daemon run",
    );
    let mut node = RosNode::new(domain, true, "hostile_peer").unwrap();
    let q = QosConfig::RELIABLE;
    let profile = node.publisher::<StringMsg>("/hand_daemon/profile", &q).unwrap();
    let grasp = node.publisher::<StringMsg>("/hand_daemon/grasp", &q).unwrap();
    let results = node.subscription::<StringMsg>("/hand_daemon/command_result", &q).unwrap();
    let mut reports: Vec<String> = Vec::new();
    // Publishes until the verdict arrives; returns it and how long it took after the first
    // publication that was answered at all (discovery excluded: the first command waits for it).
    let mut until = |publish: &dyn Fn(), verdict: &str| -> String {
        let deadline = Instant::now() + Duration::from_secs(10);
        let mut next = Instant::now();
        loop {
            assert!(Instant::now() < deadline, "no '{verdict}' within 10 s: {reports:?}");
            if Instant::now() >= next {
                publish();
                next = Instant::now() + Duration::from_millis(500);
            }
            match results.take() {
                Ok(Some((m, _))) => {
                    let line = m.data.clone();
                    reports.push(m.data);
                    if line.contains(verdict) {
                        return line;
                    }
                }
                _ => std::thread::sleep(Duration::from_millis(5)),
            }
        }
    };
    let s = |t: &str| StringMsg { data: t.into() };
    until(&|| grasp.publish(s("start")).unwrap(), "accepted grasp start");
    let started = Instant::now();
    for (path, why) in [
        (big.clone(), "too large: 200000000 bytes"),
        (PathBuf::from("/dev/zero"), "not a regular file (a character device)"),
        (fifo.clone(), "not a regular file (a FIFO)"),
        (subdir.clone(), "not a regular file (a directory)"),
    ] {
        let t = Instant::now();
        let p = path.display().to_string();
        let line = until(&|| profile.publish(s(&p)).unwrap(), why);
        assert!(line.starts_with("rejected profile"), "{line}");
        // Discovery is done: a verdict comes at once, not after a read of the file.
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "{}: {:?} for '{line}'",
            path.display(),
            t.elapsed()
        );
    }
    // A text far over the limit is refused unread, and echoed only in part.
    let long = "x".repeat(100_000);
    let line = until(&|| profile.publish(s(&long)).unwrap(), "more than the 4096");
    assert!(line.chars().count() < 600, "echoed in full: {} characters", line.chars().count());
    // Let it run a little more, then stop it with SIGINT.
    std::thread::sleep(Duration::from_millis(500));
    let elapsed = started.elapsed().as_secs_f64();
    daemon.interrupt();
    let stop_sent = Instant::now();
    let (ok, out, err) = daemon.wait(Duration::from_secs(15));
    let stop_took = stop_sent.elapsed();
    assert!(ok, "hand-daemon run failed:\n{out}\n{err}");
    hand.interrupt();
    let _ = hand.wait(Duration::from_secs(10));
    std::fs::remove_dir_all(&dir).ok();
    let run: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}\n{err}"));
    assert!(stop_took < Duration::from_secs(5), "SIGINT took {stop_took:?} to stop the daemon");
    assert_eq!(run["stopped_by"], "signal", "{run}");
    assert_eq!(run["flushed"], true, "{run}");
    // A read of the 200 MB file on the I/O thread held the joint states up for seconds
    // (hundreds of stale ticks); a busy test machine may delay a few.
    let stale = run["faults"]["stale_ticks"].as_u64().unwrap();
    assert!(stale < 60, "joint states stalled for {stale} ticks: {run}");
    let states = run["states_received"].as_u64().unwrap() as f64;
    assert!(
        states > 125.0 * elapsed * 0.8,
        "{states} joint states in {elapsed} s of commands: {run}"
    );
    assert!(run["runtime_commands"]["rejected"].as_u64().unwrap() >= 5, "{run}");
    assert!(err.lines().all(|l| l.chars().count() < 700), "an unbounded line on stderr");
}
