//! End-to-end tests of the `hand-daemon` binary.

use std::process::Command;

fn hand_daemon() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hand-daemon"));
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    c
}

#[test]
fn info_lists_the_hand_joints_in_q_order() {
    let out = hand_daemon().arg("info").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("33 frames, 24 degrees of freedom"), "{text}");
    let wrj2 = text.find("rh_WRJ2").unwrap();
    let thj1 = text.find("rh_THJ1").unwrap();
    assert!(wrj2 < thj1);
}

#[test]
fn info_names_a_missing_file() {
    let out = hand_daemon().args(["info", "--urdf", "no/such.urdf"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no/such.urdf"));
}

#[test]
fn help_documents_every_flag() {
    let out = hand_daemon().args(["info", "--help"]).output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("--urdf") && text.contains("The URDF file to load"), "{text}");
}

fn sim_json(args: &[&str]) -> serde_json::Value {
    let out = hand_daemon().arg("sim").args(args).arg("--json").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stdout)))
}

#[test]
fn sim_prints_a_json_summary() {
    let s = sim_json(&["--profile", "configs/object-centric_medium-wrap.toml", "--duration", "3"]);
    for key in [
        "controller",
        "duration_s",
        "steps",
        "substeps",
        "final_q",
        "commands",
        "max_penetration_m",
        "final_clearance_m",
        "settle_time_s",
        "energy_j",
        "wall_time_s",
        "object",
    ] {
        assert!(s.get(key).is_some(), "no `{key}` in {s}");
    }
    assert_eq!(s["controller"], "object-centric medium-wrap");
    assert_eq!(s["duration_s"].as_f64(), Some(3.0));
    assert_eq!(s["steps"].as_u64(), Some(375), "3 s of 8 ms ticks");
    assert_eq!(s["substeps"].as_u64(), Some(10));
    let q = s["final_q"].as_object().unwrap();
    assert_eq!(q.len(), 24);
    // Closing on the cylinder: the index MCP flexes from the pre-shape's 0.
    let ffj3 = q["rh_FFJ3"].as_f64().unwrap();
    assert!(ffj3 > 0.2 && ffj3 < 1.6, "{ffj3}");
    let commands = s["commands"].as_object().unwrap();
    assert_eq!(commands.len(), 20);
    assert!(commands.contains_key("rh_FFJ0") && !commands.contains_key("rh_FFJ1"));
    for (name, v) in commands {
        assert!(v.as_f64().unwrap().is_finite(), "{name}");
    }
    let penetration = s["max_penetration_m"].as_f64().unwrap();
    assert!((0.0..0.003).contains(&penetration), "{penetration}");
    let clearance = s["final_clearance_m"].as_object().unwrap();
    assert_eq!(clearance.len(), 14);
    assert!(clearance.contains_key("ffdistal") && clearance.contains_key("thmiddle"));
    for (name, d) in clearance {
        let d = d.as_f64().unwrap();
        assert!(d > -0.003 && d < 0.1, "{name}: {d}");
    }
    assert!(s["energy_j"].as_f64().unwrap().is_finite());
    assert!(s["wall_time_s"].as_f64().unwrap() > 0.0);
    // 3 s into the wrap the fingers still close (the thesis' wrap takes about 10 s): no settle
    // time, and the final speed says why (above the 0.01 rad/s a settled joint stays below).
    let speed = s["final_max_speed_rad_s"].as_f64().unwrap();
    assert!(
        s["settle_time_s"].is_null(),
        "settled at {} with the hand still closing",
        s["settle_time_s"]
    );
    assert!(speed > vm_grasp::sim::SETTLE_SPEED, "final max speed {speed} rad/s");
    let object = &s["object"];
    assert_eq!(object["kind"], "cylinder");
    assert_eq!(object["radius"].as_f64(), Some(0.03));
    assert_eq!(object["placement"], "policy");
    assert_eq!(object["position"].as_array().unwrap().len(), 3);
}

#[test]
fn sim_auto_picks_the_power_sphere_for_a_ball() {
    let s = sim_json(&[
        "--profile",
        "configs/object-centric_medium-wrap.toml",
        "--object",
        "sphere:radius=0.04",
        "--auto",
        "--duration",
        "0.5",
    ]);
    assert_eq!(s["controller"], "object-centric power-sphere");
    assert_eq!(s["object"]["kind"], "sphere");
    assert_eq!(s["object"]["radius"].as_f64(), Some(0.04));
    assert_eq!(s["final_clearance_m"].as_object().unwrap().len(), 14);
}

#[test]
fn sim_object_override_with_a_pose() {
    let s = sim_json(&[
        "--profile",
        "configs/object-centric_lateral-pinch.toml",
        "--object",
        "box:half_extents=0.01/0.06/0.05,position=0.052/-0.03/0.37",
        "--duration",
        "0.2",
    ]);
    assert_eq!(s["object"]["placement"], "profile");
    assert_eq!(s["object"]["half_extents"][0].as_f64(), Some(0.01));
    assert_eq!(s["object"]["position"][0].as_f64(), Some(0.052));
}

#[test]
fn sim_hand_centric_has_no_object_metrics_and_a_table_by_default() {
    let s = sim_json(&["--profile", "configs/hand-centric_power-sphere.toml", "--duration", "0.2"]);
    assert_eq!(s["controller"], "hand-centric power-sphere");
    assert!(s["max_penetration_m"].is_null() && s["final_clearance_m"].is_null());
    let out = hand_daemon()
        .args(["sim", "--profile", "configs/feedback_medium-wrap.toml", "--duration", "0.1"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("feedback medium-wrap") && text.contains("rh_THJ5") && text.contains("settle time"),
        "{text}"
    );
}

fn sim_fails(args: &[&str]) -> String {
    let out = hand_daemon().arg("sim").args(args).output().unwrap();
    assert!(!out.status.success(), "{args:?} succeeded");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn sim_rejects_a_bad_profile_naming_file_and_key() {
    let dir = std::env::temp_dir().join(format!("hand-daemon-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("negative-stiffness.toml");
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/object-centric_medium-wrap.toml"
    ))
    .unwrap()
    .replace("base_stiffness = 0.05", "base_stiffness = -0.05");
    std::fs::write(&bad, text).unwrap();
    let err = sim_fails(&["--profile", bad.to_str().unwrap()]);
    assert!(
        err.contains("parameters.base_stiffness") && err.contains("negative-stiffness.toml"),
        "{err}"
    );
    let typo = dir.join("typo.toml");
    std::fs::write(
        &typo,
        "[controller]\nstrategy = \"hand-centric\"\ngrasp = \"power-sphere\"\n[parameters]\nstifness = 0.01\n",
    )
    .unwrap();
    let err = sim_fails(&["--profile", typo.to_str().unwrap()]);
    assert!(err.contains("parameters.stifness") && err.contains("typo.toml"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
    let err = sim_fails(&["--profile", "configs/no-such.toml"]);
    assert!(err.contains("no-such.toml"), "{err}");
}

#[test]
fn sim_rejects_bad_objects_and_durations() {
    let profile = "configs/object-centric_medium-wrap.toml";
    for (spec, field) in [
        ("sphere:radius=-0.04", "radius"),
        ("cylinder:radius=0.03", "half_length"),
        ("cylinder:radius=0.03,half_length=0.1,colour=red", "colour"),
        ("box:half_extents=0.01/0.02", "half_extents"),
        ("cone:radius=0.03", "shape"),
        ("sphere:radius=0.04,position=0/0", "position"),
    ] {
        let err = sim_fails(&["--profile", profile, "--object", spec]);
        assert!(err.contains(field), "{spec}: {err}");
    }
    // Right syntax, wrong primitive for the profile's grasp.
    let err = sim_fails(&["--profile", profile, "--object", "sphere:radius=0.04"]);
    assert!(err.contains("cylinder") && err.contains("--auto"), "{err}");
    // --auto without any object.
    let err = sim_fails(&["--profile", "configs/hand-centric_medium-wrap.toml", "--auto"]);
    assert!(err.contains("--object"), "{err}");
    for d in ["0", "-1", "nan", "abc"] {
        let err = sim_fails(&["--profile", profile, "--duration", d]);
        assert!(err.contains("--duration"), "{d}: {err}");
    }
}

#[test]
fn sim_help_documents_every_flag() {
    let out = hand_daemon().args(["sim", "--help"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for (flag, doc) in [
        ("--profile", "grasp profile"),
        ("--object", "sphere:radius="),
        ("--duration", "natural length"),
        ("--json", "JSON"),
        ("--auto", "Pick the grasp from the object"),
    ] {
        assert!(text.contains(flag) && text.contains(doc), "{flag}: {text}");
    }
}

fn run_json(args: &[&str]) -> serde_json::Value {
    let out = hand_daemon().arg("run").args(args).args(["--json", "--quiet"]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stdout)))
}

#[test]
fn run_with_the_sim_hand_prints_a_json_summary() {
    let s = run_json(&["--profile", "configs/object-centric_medium-wrap.toml", "--duration", "1.5"]);
    assert_eq!(s["controller"], "object-centric medium-wrap");
    assert_eq!(s["hand"], "sim");
    assert_eq!(s["rate_hz"].as_f64(), Some(125.0));
    assert_eq!(s["substeps"].as_u64(), Some(10));
    assert_eq!(s["stopped_by"], "duration");
    assert_eq!(s["ticks"].as_u64(), Some(188), "1.5 s of 8 ms ticks");
    let ticks = s["ticks"].as_u64().unwrap();
    // One execution time per tick, one period and one wake-up between two ticks' wake-ups
    // (the period is wake-to-wake); each histogram's percentiles in order.
    for (key, count) in [
        ("exec_us", ticks),
        ("wake_latency_us", ticks),
        ("period_us", ticks - 1),
        ("period_error_us", ticks - 1),
    ] {
        assert_eq!(s[key]["count"].as_u64(), Some(count), "{key}.count");
        let p: Vec<f64> = ["p50", "p99", "p999", "max"].iter().map(|p| s[key][p].as_f64().unwrap()).collect();
        assert!(
            p[0] >= 0.0 && p.windows(2).all(|w| w[0] <= w[1]),
            "{key}: p50 ≤ p99 ≤ p99.9 ≤ max: {p:?}"
        );
    }
    assert!(s["exec_us"]["p50"].as_f64().unwrap() > 0.0, "a tick takes time");
    let p50 = s["period_us"]["p50"].as_f64().unwrap();
    assert!((p50 - 8000.0).abs() < 1000.0, "{p50}");
    // A tick misses its deadline when its wake latency plus its execution time exceed the
    // period, so a miss needs max wake latency + max execution time > 8 ms.
    let misses = s["deadline_misses"].as_u64().unwrap();
    let worst = s["wake_latency_us"]["max"].as_f64().unwrap() + s["exec_us"]["max"].as_f64().unwrap();
    assert!(misses <= ticks, "{misses} misses in {ticks} ticks");
    assert!(
        misses == 0 || worst > 8000.0,
        "{misses} misses although no tick took longer than {worst} µs"
    );
    assert!(s["realtime"]["notes"].is_array());
    let measured = s["measured"].as_object().unwrap();
    assert_eq!(measured.len(), 24);
    assert!(measured.contains_key("rh_FFJ3") && measured.contains_key("rh_THJ1"));
    let commanded = s["commanded"].as_object().unwrap();
    assert_eq!(commanded.len(), 20);
    assert!(commanded.contains_key("rh_FFJ0") && !commanded.contains_key("rh_FFJ1"));
    // The sim hand starts open (0); the start-up moves the thumb to the pre-shape (THJ4 1.2).
    assert!(s["startup_s"].as_f64().unwrap() >= 1.0);
    let thj4 = commanded["rh_THJ4"].as_f64().unwrap();
    assert!(thj4 > 1.0 && thj4 <= 1.2217304763960306 + 1e-12, "{thj4}: within THJ4's limit");
    assert!(measured["rh_THJ4"].as_f64().unwrap() > 0.5, "the sim hand follows");
    let faults = s["faults"].as_object().unwrap();
    let count = |key: &str| faults[key].as_u64().unwrap_or_else(|| panic!("faults.{key}: {faults:?}"));
    // The built-in sim hand sends every joint, finite and well-formed: no message is dropped
    // and nothing stops the grasp.
    for key in [
        "non_finite",
        "missing_joint",
        "unknown_joint",
        "malformed",
        "energy_stops",
        "controller_faults",
    ] {
        assert_eq!(count(key), 0, "faults.{key}: {faults:?}");
    }
    // Its states can come late on a loaded machine (stale), or not yet at the first tick: each
    // such tick, and only such a tick, holds the command.
    assert_eq!(count("hold_ticks"), count("no_state_ticks") + count("stale_ticks"), "{faults:?}");
    assert!(count("hold_ticks") * 10 <= ticks, "{faults:?} in {ticks} ticks");
    assert_eq!(s["flushed"], true);
    assert!(s["states_received"].as_u64().unwrap() > 100);
}

#[test]
fn run_table_and_overrides() {
    let out = hand_daemon()
        .args([
            "run",
            "--profile",
            "configs/hand-centric_power-sphere.toml",
            "--duration",
            "0.2",
            "--rate-hz",
            "250",
            "--substeps",
            "2",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "hand-centric power-sphere",
        "250 Hz × 2 sub-steps",
        "ticks             50",
        "loop period",
        "rh_THJ5",
        "commanded",
    ] {
        assert!(text.contains(needle), "{needle}: {text}");
    }
}

#[test]
fn run_rejects_bad_flags_and_configs() {
    let fails = |args: &[&str]| {
        let out = hand_daemon().arg("run").args(args).output().unwrap();
        assert!(!out.status.success(), "{args:?}");
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let p = "configs/object-centric_medium-wrap.toml";
    assert!(fails(&["--profile", p, "--hand", "usb"]).contains("sim or ros2"));
    assert!(fails(&["--profile", p, "--duration", "-1"]).contains("--duration"));
    assert!(fails(&["--profile", p, "--rate-hz", "50000"]).contains("loop.rate_hz"));
    let dir = std::env::temp_dir().join(format!("hand-daemon-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("daemon.toml");
    std::fs::write(&bad, "[safety]\nslew_rads = 1.0\n").unwrap();
    let err = fails(&["--profile", p, "--config", bad.to_str().unwrap()]);
    assert!(err.contains("slew_rads") && err.contains("daemon.toml"), "{err}");
    // an effort-mode profile on DDS needs an effort command style, and a position profile a
    // position one: refused by the profile's file and key and the config's style, before any
    // port opens
    let effort = "configs/effort/object-centric_medium-wrap.toml";
    let err = fails(&["--profile", effort, "--hand", "ros2", "--duration", "0.1"]);
    assert!(
        err.contains("actuation.mode")
            && err.contains("object-centric_medium-wrap.toml")
            && err.contains("ros2.command_style = \"shadow\""),
        "{err}"
    );
    let style = dir.join("effort-style.toml");
    std::fs::write(&style, "[ros2]\ncommand_style = \"forward_effort\"\n").unwrap();
    let err = fails(&[
        "--profile",
        p,
        "--hand",
        "ros2",
        "--config",
        style.to_str().unwrap(),
        "--duration",
        "0.1",
    ]);
    assert!(
        err.contains("actuation.mode") && err.contains("\"position\"") && err.contains("forward_effort"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `hand-daemon run --hand sim` with an effort profile drives the built-in hand by torque: the
/// grasp runs to the end without a fault, the fingers close on the object (the obstacle), and
/// the final command (the shutdown) is 0 N·m everywhere.
#[test]
fn run_drives_the_simulated_hand_by_torque_with_an_effort_profile() {
    let s = run_json(&["--profile", "configs/effort/object-centric_medium-wrap.toml", "--duration", "4"]);
    assert_eq!(s["phase"], "running", "{s}");
    for kind in ["energy_stops", "controller_faults"] {
        assert_eq!(s["faults"][kind].as_u64(), Some(0), "{kind}: {s}");
    }
    let commanded = s["commanded"].as_object().unwrap();
    assert_eq!(commanded.len(), 20, "{s}");
    assert!(commanded.values().all(|v| v.as_f64() == Some(0.0)), "limp at the end: {s}");
    assert!(s["measured"]["rh_FFJ3"].as_f64().unwrap() > 0.3, "the finger closed: {s}");
}

/// `[loop] io_cpu` pins the I/O thread (the summary's `io_realtime.cpu`); a CPU that is not
/// there leaves it unpinned, with a note, and the run goes on.
#[test]
fn run_pins_the_io_thread_to_io_cpu() {
    let dir = std::env::temp_dir().join(format!("hand-daemon-io-cpu-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = "configs/object-centric_medium-wrap.toml";
    let available: Vec<usize> = core_affinity::get_core_ids().unwrap().iter().map(|c| c.id).collect();
    let last = *available.last().unwrap();
    for (io_cpu, want) in [(last, Some(last)), (4096, None)] {
        let config = dir.join(format!("daemon-{io_cpu}.toml"));
        std::fs::write(&config, format!("[loop]\nio_cpu = {io_cpu}\n")).unwrap();
        let s = run_json(&["--profile", p, "--duration", "0.3", "--config", config.to_str().unwrap()]);
        let io = &s["io_realtime"];
        assert_eq!(io["cpu"].as_u64().map(|c| c as usize), want, "{io}");
        if want.is_none() {
            assert!(io["notes"].to_string().contains("CPU 4096 not available"), "{io}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn run_help_documents_every_flag() {
    let out = hand_daemon().args(["run", "--help"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for (flag, doc) in [
        ("--profile", "grasp profile"),
        ("--hand", "built-in simulated hand"),
        ("--config", "configs/daemon.toml"),
        ("--duration", "SIGINT/SIGTERM"),
        ("--rate-hz", "Control ticks per second"),
        ("--substeps", "sub-steps per tick"),
        ("--json", "JSON"),
        ("--quiet", "progress"),
        ("--record", "MCAP file"),
        ("--shm-service", "iceoryx2 service"),
        ("--no-shm", "shared memory"),
    ] {
        assert!(text.contains(flag) && text.contains(doc), "{flag}: {text}");
    }
}

#[test]
fn replay_help_documents_every_flag() {
    let out = hand_daemon().args(["replay", "--help"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for (flag, doc) in [
        ("FILE.mcap", "run --record"),
        ("--verify", "bit for bit"),
        ("--profile", "recording was made with this profile"),
        ("--json", "JSON"),
    ] {
        assert!(text.contains(flag) && text.contains(doc), "{flag}: {text}");
    }
}

/// SIGINT (and SIGTERM): hold, flush the hold to the hand, print the summary, exit 0.
#[test]
fn run_stops_cleanly_on_sigint_and_sigterm() {
    use std::io::{BufRead, BufReader, Read};
    for (signal, name) in [(libc::SIGINT, "SIGINT"), (libc::SIGTERM, "SIGTERM")] {
        let mut child = hand_daemon()
            .args(["run", "--profile", "configs/hand-centric_power-sphere.toml", "--json"])
            // Its own shared-memory service: a daemon of a parallel test on the default one
            // would make this one say "shared memory off" before its first progress line.
            .args(["--shm-service", &format!("hand_daemon_test/{}/sigint-{name}", std::process::id())])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // The first progress line (after 1 s) says the loop is running.
        let mut stderr = BufReader::new(child.stderr.take().unwrap());
        let mut line = String::new();
        stderr.read_line(&mut line).unwrap();
        assert!(line.contains("ticks"), "{name}: {line}");
        // SAFETY: signalling our own child by pid.
        assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, signal) }, 0);
        let status = child.wait().unwrap();
        let mut out = String::new();
        child.stdout.take().unwrap().read_to_string(&mut out).unwrap();
        let mut rest = String::new();
        stderr.read_to_string(&mut rest).unwrap();
        assert_eq!(status.code(), Some(0), "{name}: {rest}");
        let s: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{name}: {e}: {out}"));
        assert_eq!(s["stopped_by"], "signal", "{name}");
        assert_eq!(s["flushed"], true, "{name}: the final hold reached the hand");
        assert!(s["ticks"].as_u64().unwrap() >= 100, "{name}");
        assert_eq!(s["commanded"].as_object().unwrap().len(), 20);
    }
}

/// Values that size memory or time, and safety keys set so that their check is off, are
/// refused when the file is read, the error naming the file, the key and the range; none
/// starts a run (each exits at once, not after a hang or an abort).
#[test]
fn run_refuses_values_out_of_range() {
    let dir = std::env::temp_dir().join(format!("hand-daemon-ranges-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let head = "[controller]\nstrategy = \"hand-centric\"\ngrasp = \"power-sphere\"\n";
    let good = "configs/hand-centric_power-sphere.toml";
    let check = |args: &[&str], needles: &[&str]| {
        let t = std::time::Instant::now();
        let out = hand_daemon()
            .arg("run")
            .args(args)
            .args(["--duration", "1", "--no-shm"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} ran: {err}");
        assert!(t.elapsed() < std::time::Duration::from_secs(10), "{args:?} took {:?}", t.elapsed());
        for n in needles {
            assert!(err.contains(n), "{args:?}: no '{n}' in: {err}");
        }
    };
    for (i, (extra, key, range)) in [
        ("[timing]\ntick_s = 1e-9\n", "timing.tick_s", "[0.00005, 0.1]"),
        ("[timing]\ntick_s = 1e-300\n", "timing.tick_s", "[0.00005, 0.1]"),
        ("[timing]\ntick_s = 1e6\n", "timing.tick_s", "[0.00005, 0.1]"),
        ("[timing]\nsubsteps = 1000000000\n", "timing.substeps", "[1, 1000]"),
        (
            "[hand]\ndisabled_actuators = { rh_RFJ0 = 1e300 }\n",
            "hand.disabled_actuators.rh_RFJ0",
            "rad",
        ),
        (
            "[hand]\ndisabled_actuators = { rh_RFJ0 = 5.0 }\n",
            "hand.disabled_actuators.rh_RFJ0",
            "actuator's range",
        ),
        ("[parameters]\nstiffness = 1e300\n", "parameters.stiffness", "N·m/rad"),
    ]
    .iter()
    .enumerate()
    {
        let p = dir.join(format!("profile{i}.toml"));
        std::fs::write(&p, format!("{head}{extra}")).unwrap();
        check(&["--profile", p.to_str().unwrap()], &[&format!("profile{i}.toml"), key, range]);
    }
    for (i, (text, key, range)) in [
        ("[safety]\nenergy_bound_j = inf\n", "safety.energy_bound_j", "[0.000001, 10] J"),
        ("[safety]\nstale_periods = 4294967295\n", "safety.stale_periods", "[1, 1000]"),
        ("[safety]\nstartup_s = 1e300\n", "safety.startup_s", "[0, 60] s"),
        ("[loop]\nrate_hz = 0.001\n", "loop.rate_hz", "[10, 20000] Hz"),
        ("[loop]\nsubsteps = 1000000000\n", "loop.substeps", "[1, 1000]"),
        ("[ros2]\nstate_delay_us = 4000000000\n", "ros2.state_delay_us", "[0, 100000]"),
    ]
    .iter()
    .enumerate()
    {
        let c = dir.join(format!("daemon{i}.toml"));
        std::fs::write(&c, text).unwrap();
        check(
            &["--profile", good, "--config", c.to_str().unwrap()],
            &[&format!("daemon{i}.toml"), key, range],
        );
    }
    for (flag, value, range) in [
        ("--rate-hz", "0.001", "[10, 20000]"),
        ("--substeps", "1000000000", "[1, 1000]"),
        ("--substeps", "0", "[1, 1000]"),
        ("--duration", "1e300", "31536000"),
    ] {
        check(&["--profile", good, flag, value], &[flag, range]);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// SIGINT/SIGTERM/SIGHUP stop the daemon within a bounded time in every phase: during the
/// start-up move (a 30 s start-up), and waiting for a first joint state that never comes
/// (`--hand ros2` with no hand on the domain).
#[test]
fn run_stops_on_a_signal_in_every_phase() {
    use std::io::{BufRead, BufReader, Read};
    let dir = std::env::temp_dir().join(format!("hand-daemon-phases-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let slow = dir.join("slow-startup.toml");
    std::fs::write(&slow, "[safety]\nstartup_s = 30.0\n").unwrap();
    let lonely = dir.join("no-hand.toml");
    std::fs::write(&lonely, "[ros2]\ndomain_id = 57\n").unwrap();
    for (config, hand, phase, signal) in [
        (&slow, "sim", "start-up", libc::SIGINT),
        (&lonely, "ros2", "waiting", libc::SIGTERM),
        (&slow, "sim", "start-up", libc::SIGHUP),
    ] {
        let mut child = hand_daemon()
            .args(["run", "--profile", "configs/hand-centric_power-sphere.toml", "--json", "--no-shm"])
            .args(["--hand", hand, "--config", config.to_str().unwrap()])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut stderr = BufReader::new(child.stderr.take().unwrap());
        let mut line = String::new();
        stderr.read_line(&mut line).unwrap();
        assert!(line.contains("ticks"), "{phase}: {line}");
        let t = std::time::Instant::now();
        // SAFETY: signalling our own child by pid.
        assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, signal) }, 0);
        let status = child.wait().unwrap();
        let took = t.elapsed();
        let mut out = String::new();
        child.stdout.take().unwrap().read_to_string(&mut out).unwrap();
        let mut rest = String::new();
        stderr.read_to_string(&mut rest).unwrap();
        assert_eq!(status.code(), Some(0), "{phase} {signal}: {rest}");
        assert!(took < std::time::Duration::from_secs(3), "{phase} {signal}: stopped after {took:?}");
        let s: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{phase}: {e}: {out}"));
        assert_eq!(s["stopped_by"], "signal", "{phase}");
        assert_eq!(s["phase"], phase, "{s}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

fn read_recording(path: &std::path::Path) -> hand_daemon::recording::Recording {
    hand_daemon::recording::Recording::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A closed stderr (the reader of the pipe went away after the first progress line) does
/// not stop the run: it runs its duration, holds, flushes, prints the summary on stdout, and
/// the summary and the exit status (3) say that stderr lines were lost.
#[test]
fn run_survives_a_closed_stderr() {
    use std::io::{BufRead, BufReader, Read};
    let mut child = hand_daemon()
        .args(["run", "--profile", "configs/hand-centric_power-sphere.toml", "--json", "--no-shm"])
        .args(["--duration", "3"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    stderr.read_line(&mut line).unwrap();
    assert!(line.contains("ticks"), "{line}");
    drop(stderr);
    let mut out = String::new();
    child.stdout.take().unwrap().read_to_string(&mut out).unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(3), "{out}");
    let s: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(s["stopped_by"], "duration", "{s}");
    assert_eq!(s["ticks"], 375, "{s}");
    assert_eq!(s["flushed"], true, "{s}");
    assert!(s["stderr_lines_lost"].as_u64().unwrap() >= 1, "{s}");
}

/// `hand-daemon run … 2>&1 | head -1`: stdout and stderr one pipe, closed after the first
/// line. The run still goes to its end (the recording is finished: its footer and end
/// metadata are there) and exits 3 (the summary could not be written), not 101 (a panic).
#[test]
fn run_survives_head_closing_its_output() {
    use std::io::{BufRead, BufReader};
    let dir = std::env::temp_dir().join(format!("hand-daemon-head-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rec = dir.join("run.mcap");
    let (reader, writer) = std::io::pipe().unwrap();
    let mut child = hand_daemon()
        .args(["run", "--profile", "configs/hand-centric_power-sphere.toml", "--no-shm"])
        .args(["--duration", "3", "--record", rec.to_str().unwrap()])
        .stdout(writer.try_clone().unwrap())
        .stderr(writer)
        .spawn()
        .unwrap();
    let mut reader = BufReader::new(reader);
    let mut line = String::new();
    reader.read_line(&mut line).unwrap();
    assert!(line.contains("ticks"), "{line}");
    drop(reader);
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(3), "{status:?}");
    let r = read_recording(&rec);
    assert_eq!(r.state_records.len(), 375, "every tick recorded");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// SIGHUP (the terminal closed) is a stop like SIGINT: hold, flush, summary, a finished
/// recording, exit 0.
#[test]
fn run_stops_cleanly_on_sighup() {
    use std::io::{BufRead, BufReader, Read};
    let dir = std::env::temp_dir().join(format!("hand-daemon-hup-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rec = dir.join("run.mcap");
    let mut child = hand_daemon()
        .args(["run", "--profile", "configs/hand-centric_power-sphere.toml", "--json", "--no-shm"])
        .args(["--record", rec.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    stderr.read_line(&mut line).unwrap();
    assert!(line.contains("ticks"), "{line}");
    // SAFETY: signalling our own child by pid.
    assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGHUP) }, 0);
    let status = child.wait().unwrap();
    let mut out = String::new();
    child.stdout.take().unwrap().read_to_string(&mut out).unwrap();
    let mut rest = String::new();
    stderr.read_to_string(&mut rest).unwrap();
    assert_eq!(status.code(), Some(0), "{rest}");
    let s: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"));
    assert_eq!(s["stopped_by"], "signal", "{s}");
    assert_eq!(s["flushed"], true, "{s}");
    let r = read_recording(&rec);
    assert_eq!(
        r.state_records.len() as u64,
        s["ticks"].as_u64().unwrap(),
        "a finished recording of every tick"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A full disk while recording (a file-size limit, RLIMIT_FSIZE, with SIGXFSZ ignored: the
/// write fails with EFBIG as on a full file system): the loop keeps its ticks, the summary
/// counts only what reached the file and the rest as lost, and the exit status is 3.
#[test]
fn run_survives_a_full_disk_while_recording() {
    use std::os::unix::process::CommandExt;
    let dir = std::env::temp_dir().join(format!("hand-daemon-full-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rec = dir.join("run.mcap");
    let mut cmd = hand_daemon();
    cmd.args([
        "run",
        "--profile",
        "configs/hand-centric_power-sphere.toml",
        "--json",
        "--quiet",
        "--no-shm",
    ])
    .args(["--duration", "4", "--record", rec.to_str().unwrap()]);
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        cmd.pre_exec(|| {
            let limit = libc::rlimit {
                rlim_cur: 48 * 1024,
                rlim_max: 48 * 1024,
            };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &limit) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            Ok(())
        });
    }
    let out = cmd.output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("recording stopped") && err.contains("outputs lost"), "{err}");
    let s: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}: {text}"));
    assert_eq!(s["ticks"], 500, "the loop ran its ticks: {s}");
    assert!(s["skipped_ticks"].as_u64().unwrap() < 25, "the loop kept its timing: {s}");
    assert_eq!(s["flushed"], true, "{s}");
    let r = &s["recording"];
    assert!(r["error"].as_str().unwrap().contains("File too large"), "{r}");
    let lost = r["lost_records"].as_u64().unwrap();
    assert!(lost > 0, "{r}");
    let n = |k: &str| r[k].as_u64().unwrap();
    // Every message is written (and counted), dropped or lost, none twice: one state record
    // per tick, one joint state per state received, a command and a virtual state per output.
    let written = n("joint_states") + n("commands") + n("virtual_joint_states") + n("state_records");
    let dropped = n("dropped_state_records") + n("dropped_joint_states") + 2 * n("dropped_outputs");
    let produced = s["ticks"].as_u64().unwrap() + s["states_received"].as_u64().unwrap() + 2 * s["outputs_sent"].as_u64().unwrap();
    assert_eq!(written + dropped + lost, produced, "{s}");
    // What the summary calls written is in the file.
    let file = hand_daemon::recording::Recording::read_recovering(&rec).unwrap();
    assert!(file.truncated.is_some(), "the file is cut off");
    assert!(
        file.state_records.len() as u64 >= n("state_records"),
        "{} in the file, {r}",
        file.state_records.len()
    );
    assert!(std::fs::metadata(&rec).unwrap().len() <= 48 * 1024);
    std::fs::remove_dir_all(&dir).unwrap();
}
