//! End to end over real DDS on loopback: `hand-daemon fake-hand` in its own process, the
//! daemon side (the ROS port and a grasp controller) in this one. Every test has its own DDS
//! domain (UDP ports 7400 + 250·domain), so they can run in parallel with each other and with
//! anything on the default domain. Children are killed if a test fails.

mod dds_support;

use std::path::PathBuf;
use std::time::{Duration, Instant};

use dds_support::{controller_tick, drive, fake_hand, fake_hand_with, repo_root, ChildGuard};
use hand_daemon::io::{HandPort, InputFault, Output};
use hand_daemon::ros::msg::{Float64MultiArray, Header, JointState, StringMsg};
use hand_daemon::ros::node::RosNode;
use hand_daemon::ros::{CommandStyle, GraspCommand, QosConfig, RosConfig, RosPort, RuntimeCommand};
use vm_grasp::{ShadowHand, JOINT_NAMES, N_ACTUATORS, N_JOINTS};

fn binary() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_hand-daemon"))
}

fn config(domain: u16, style: CommandStyle) -> RosConfig {
    RosConfig {
        domain_id: domain,
        command_style: style,
        ..RosConfig::default()
    }
}

fn summary(child: ChildGuard, timeout: Duration) -> serde_json::Value {
    let (ok, out, err) = child.wait(timeout);
    assert!(ok, "fake-hand failed:\n{out}\n{err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}\n{err}"))
}

fn named(v: &serde_json::Value, key: &str, name: &str) -> f64 {
    v[key][name].as_f64().unwrap_or_else(|| panic!("no {key}.{name} in {v}"))
}

/// The grasp: an object-centric power sphere runs against the fake hand over the 20 Shadow
/// controller topics. The commands arrive (every topic, to the last value sent), the hand's
/// published joint states follow the commanded posture, and the grasp closes the hand.
#[test]
fn a_grasp_runs_against_the_fake_hand_over_dds() {
    let domain = 23;
    let hand = ShadowHand::project_default().unwrap();
    let profile = vm_grasp::Profile::load(repo_root().join("configs/object-centric_power-sphere.toml")).unwrap();
    let mut controller = profile.controller(&hand).unwrap();
    let child = fake_hand(&binary(), domain, Some("shadow"), 12.0);
    let mut port = RosPort::open(&config(domain, CommandStyle::Shadow), &hand).unwrap();
    let report = drive(&mut port, Duration::from_secs(7), profile.tick_s, controller_tick(&mut controller));
    let stats = port.stats();
    drop(port);
    child.interrupt();
    let s = summary(child, Duration::from_secs(10));

    assert!(report.states > 400, "joint states over ~6 s at 125 Hz: {report:?}");
    assert!(report.faults.is_empty(), "{:?}", report.faults);
    assert_eq!(stats.dropped, [0; 4], "{stats:?}");
    assert_eq!(stats.outputs_published, report.outputs, "{stats:?}");
    assert_eq!(stats.publish_failures, 0, "{stats:?}");
    let shadow = s["commands_received"]["shadow"].as_u64().unwrap();
    assert!(shadow >= 20 * 300, "Float64 commands received: {shadow} ({s})");
    assert_eq!(s["commands_received"]["forward"].as_u64(), Some(0));
    // The last command sent on every topic is the fake hand's target (reliable QoS).
    for (k, a) in hand.actuators().iter().enumerate() {
        let got = named(&s, "final_commands", a.name);
        assert!(
            (got - report.commands[k]).abs() < 1e-12,
            "{}: sent {}, fake hand has {got}",
            a.name,
            report.commands[k]
        );
    }
    // The measured hand followed: at the end it is close to the commanded posture, and it
    // moved a long way from where it started (all zeros) toward it.
    let first = report.first.unwrap().position;
    let last = report.last.unwrap().position;
    let mut target = [0.0; 24];
    hand.joint_targets(&report.commands, &mut target);
    let dist = |a: &[f64; 24], b: &[f64; 24]| a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt();
    let (start_err, end_err) = (dist(&first, &target), dist(&last, &target));
    assert!(start_err > 0.5, "the grasp posture is far from the start: {start_err}");
    assert!(
        end_err < 0.1 * start_err,
        "tracking: {end_err} rad at the end vs {start_err} at the start"
    );
    // The grasp closed the fingers (power sphere: the MCP flexions J3 move toward the object).
    for j in ["rh_FFJ3", "rh_MFJ3", "rh_RFJ3"] {
        let i = hand.joint_index(j).unwrap();
        assert!(last[i] > 0.2, "{j} = {} rad: the finger did not close", last[i]);
    }
    assert!(s["latency"]["count"].as_u64().unwrap() > 100, "{s}");
}

/// The daemon itself (`hand-daemon run --hand ros2`, its fixed-rate loop and safety
/// supervisor) and the fake hand as two processes over DDS: the start-up move and the grasp
/// run, the commands arrive (the final hold included), and the measured hand follows.
#[test]
fn the_daemon_runs_a_grasp_against_the_fake_hand() {
    let domain = 27;
    let dir = std::env::temp_dir().join(format!("hand-daemon-dds-e2e-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("daemon.toml");
    std::fs::write(&config, format!("[ros2]\ndomain_id = {domain}\n")).unwrap();
    let child = fake_hand(&binary(), domain, None, 20.0);
    let daemon = run_on_ros2("configs/object-centric_power-sphere.toml", &config, 6.0, "hand-daemon run");
    let (ok, out, err) = daemon.wait(Duration::from_secs(30));
    assert!(ok, "hand-daemon run --hand ros2 failed:\n{out}\n{err}");
    child.interrupt();
    let fake = summary(child, Duration::from_secs(10));
    std::fs::remove_dir_all(&dir).ok();
    let run: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}\n{err}"));

    assert_eq!(run["hand"], "ros2", "{run}");
    assert_eq!(run["phase"], "running", "the grasp was not stopped: {run}");
    assert!(run["states_received"].as_u64().unwrap() > 300, "{run}");
    assert!(run["outputs_sent"].as_u64().unwrap() > 300, "{run}");
    assert_eq!(run["flushed"], true, "{run}");
    for kind in ["non_finite", "missing_joint", "unknown_joint", "malformed"] {
        assert_eq!(run["faults"][kind].as_u64(), Some(0), "{kind}: {run}");
    }
    let shadow = fake["commands_received"]["shadow"].as_u64().unwrap();
    assert!(shadow >= 20 * 300, "Float64 commands received by the fake hand: {shadow}");
    let hand = ShadowHand::project_default().unwrap();
    let mut commanded = [0.0; N_ACTUATORS];
    for (k, a) in hand.actuators().iter().enumerate() {
        commanded[k] = named(&run, "commanded", a.name);
        // The last command sent (the shutdown hold) is the fake hand's target.
        let got = named(&fake, "final_commands", a.name);
        assert!(
            (got - commanded[k]).abs() < 1e-9,
            "{}: daemon sent {}, fake hand has {got}",
            a.name,
            commanded[k]
        );
    }
    let mut target = [0.0; 24];
    hand.joint_targets(&commanded, &mut target);
    for (i, j) in JOINT_NAMES.iter().enumerate() {
        let q = named(&run, "measured", j);
        assert!((q - target[i]).abs() < 0.05, "{j}: measured {q}, commanded {}", target[i]);
    }
    for j in ["rh_FFJ3", "rh_MFJ3", "rh_RFJ3"] {
        assert!(named(&run, "measured", j) > 0.2, "{j}: the finger did not close ({run})");
    }
}

/// Run-time commands to the running daemon (`hand-daemon run --hand ros2`) over DDS:
/// `release` then `hold` are applied (reported on the command-result topic, the final phase
/// is "held"), and an object of the wrong primitive for the controller is rejected with a
/// reason and counted.
#[test]
fn the_daemon_applies_and_rejects_run_time_commands() {
    let domain = 41;
    let dir = std::env::temp_dir().join(format!("hand-daemon-dds-cmd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("daemon.toml");
    std::fs::write(&config, format!("[ros2]\ndomain_id = {domain}\n")).unwrap();
    let child = fake_hand(&binary(), domain, None, 30.0);
    let daemon = run_on_ros2("configs/object-centric_power-sphere.toml", &config, 10.0, "hand-daemon run");
    let mut node = RosNode::new(domain, true, "ros2_topic_pub").unwrap();
    let q = QosConfig::RELIABLE;
    let grasp = node.publisher::<StringMsg>("/hand_daemon/grasp", &q).unwrap();
    let object = node.publisher::<Float64MultiArray>("/hand_daemon/object", &q).unwrap();
    let results = node.subscription::<StringMsg>("/hand_daemon/command_result", &q).unwrap();
    let mut reports: Vec<String> = Vec::new();
    // Publish each command until its verdict arrives (the first ones may precede discovery).
    let mut until = |publish: &dyn Fn(), verdict: &str| {
        let deadline = Instant::now() + Duration::from_secs(8);
        let mut next = Instant::now();
        loop {
            assert!(Instant::now() < deadline, "no '{verdict}' within 8 s: {reports:?}");
            if Instant::now() >= next {
                publish();
                next = Instant::now() + Duration::from_millis(300);
            }
            match results.take() {
                Ok(Some((m, _))) => {
                    let done = m.data.starts_with(verdict);
                    reports.push(m.data);
                    if done {
                        break;
                    }
                }
                _ => std::thread::sleep(Duration::from_millis(10)),
            }
        }
    };
    let s = |t: &str| StringMsg { data: t.into() };
    until(&|| grasp.publish(s("release")).unwrap(), "accepted grasp release");
    std::thread::sleep(Duration::from_millis(500));
    until(&|| grasp.publish(s("hold")).unwrap(), "accepted grasp hold");
    until(
        &|| object.publish(Float64MultiArray::vector("cylinder", vec![0.03, 0.1])).unwrap(),
        "rejected object cylinder",
    );
    let (ok, out, err) = daemon.wait(Duration::from_secs(40));
    assert!(ok, "hand-daemon run --hand ros2 failed:\n{out}\n{err}");
    child.interrupt();
    let _ = summary(child, Duration::from_secs(10));
    std::fs::remove_dir_all(&dir).ok();
    let run: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}\n{err}"));
    let rejected = reports.iter().find(|r| r.starts_with("rejected object cylinder")).unwrap();
    assert!(rejected.contains("models a sphere, not a cylinder"), "{rejected}");
    assert!(err.contains("rejected object cylinder"), "logged on stderr: {err}");
    assert_eq!(run["phase"], "held", "{run}");
    let accepted = run["runtime_commands"]["accepted"].as_u64().unwrap();
    let rejected = run["runtime_commands"]["rejected"].as_u64().unwrap();
    assert!(accepted >= 2, "{run}");
    assert!(rejected >= 1, "{run}");
    assert_eq!(run["flushed"], true, "{run}");
    assert!(run["faults"]["hold_ticks"].as_u64().unwrap() > 0, "{run}");
    // Released before the hold: the virtual hand went back towards the open pre-shape.
    let hand = ShadowHand::project_default().unwrap();
    let profile = vm_grasp::Profile::load(repo_root().join("configs/object-centric_power-sphere.toml")).unwrap();
    let pre = *profile.controller(&hand).unwrap().pre_shape();
    let ffj3 = hand.joint_index("FFJ3").unwrap();
    let v = named(&run, "virtual_q", "rh_FFJ3");
    assert!(v <= pre[ffj3] + 0.3, "FFJ3 virtual {v}, pre-shape {}", pre[ffj3]);
}

/// A fixed target posture sent in `style` reaches the fake hand and the hand gets there.
fn fixed_target_reaches_the_hand(domain: u16, style: CommandStyle, style_name: &str) {
    let hand = ShadowHand::project_default().unwrap();
    let child = fake_hand(&binary(), domain, None, 10.0);
    let mut port = RosPort::open(&config(domain, style), &hand).unwrap();
    let mut target = [0.0; N_ACTUATORS];
    for (k, a) in hand.actuators().iter().enumerate() {
        target[k] = a.lower + 0.3 * (a.upper - a.lower);
    }
    let report = drive(&mut port, Duration::from_secs(3), 0.008, |_, _, commands, _| *commands = target);
    drop(port);
    child.interrupt();
    let s = summary(child, Duration::from_secs(10));
    assert!(report.states > 150, "{report:?}");
    let received = s["commands_received"][style_name].as_u64().unwrap();
    assert!(received > 100, "{style_name}: {received} messages ({s})");
    for (k, a) in hand.actuators().iter().enumerate() {
        assert!((named(&s, "final_commands", a.name) - target[k]).abs() < 1e-12, "{}: {s}", a.name);
    }
    assert!(s["final_tracking_error_rad"].as_f64().unwrap() < 0.02, "{s}");
    assert_eq!(s["commands_rejected"].as_u64(), Some(0), "{s}");
}

/// Fixed torques sent in an effort `style` reach `fake-hand --effort` as the same N·m
/// (`shadow_effort` goes through the driver's units and back), and the torque-driven hand
/// moves with them.
fn fixed_torque_reaches_the_hand(domain: u16, style: CommandStyle, style_name: &str) {
    let hand = ShadowHand::project_default().unwrap();
    let child = fake_hand_effort(domain, 10.0);
    let mut port = RosPort::open(&config(domain, style), &hand).unwrap();
    let torque: [f64; N_ACTUATORS] = std::array::from_fn(|k| 0.01 + 0.001 * k as f64);
    let report = drive(&mut port, Duration::from_secs(3), 0.008, |_, _, commands, _| *commands = torque);
    drop(port);
    child.interrupt();
    let s = summary(child, Duration::from_secs(10));
    assert!(report.states > 150, "{report:?}");
    assert_eq!(s["actuation"], "effort", "{s}");
    assert!(s["final_tracking_error_rad"].is_null(), "{s}");
    let received = s["commands_received"][style_name].as_u64().unwrap();
    assert!(received > 100, "{style_name}: {received} messages ({s})");
    for (k, a) in hand.actuators().iter().enumerate() {
        let got = named(&s, "final_commands", a.name);
        assert!(
            (got - torque[k]).abs() < 1e-12 * (1.0 + a.full_scale_effort),
            "{}: {got} N·m ({s})",
            a.name
        );
    }
    // Positive torques on a free hand: every finger joint moved the positive way.
    for j in ["rh_FFJ3", "rh_MFJ3", "rh_THJ5"] {
        assert!(named(&s, "final_position", j) > 0.05, "{j}: {s}");
    }
    assert_eq!(s["commands_rejected"].as_u64(), Some(0), "{s}");
}

/// `hand-daemon run … --hand ros2 --json --quiet` (dds_support::run_on_ros2) as the child `name`.
fn run_on_ros2(profile: &str, config: &std::path::Path, duration_s: f64, name: &str) -> ChildGuard {
    dds_support::run_on_ros2(&binary(), profile, config, duration_s, &["--quiet"], name)
}

/// `hand-daemon fake-hand --effort` for `duration_s`.
fn fake_hand_effort(domain: u16, duration_s: f64) -> ChildGuard {
    fake_hand_with(&binary(), domain, &["--effort"], duration_s)
}

#[test]
fn shadow_effort_style_reaches_the_fake_hand_in_newton_metres() {
    fixed_torque_reaches_the_hand(42, CommandStyle::ShadowEffort, "shadow");
}

#[test]
fn forward_effort_style_reaches_the_fake_hand() {
    fixed_torque_reaches_the_hand(43, CommandStyle::ForwardEffort, "forward");
}

/// The daemon in effort mode end to end: `hand-daemon run --hand ros2` with an effort profile
/// and `command_style = "shadow_effort"` against `fake-hand --effort` (a torque-driven hand in
/// another process): the grasp runs without a fault, the fingers close, the real hand ends
/// where the virtual hand is (the coupling pulled it there), every torque within its limit,
/// and the shutdown leaves the hand limp (0 N·m, not the last torque).
#[test]
fn the_daemon_runs_an_effort_grasp_against_the_torque_driven_fake_hand() {
    let domain = 44;
    let dir = std::env::temp_dir().join(format!("hand-daemon-dds-effort-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("daemon.toml");
    std::fs::write(
        &config,
        format!("[ros2]\ndomain_id = {domain}\ncommand_style = \"shadow_effort\"\n"),
    )
    .unwrap();
    let profile = dir.join("effort.toml");
    let position = std::fs::read_to_string(repo_root().join("configs/object-centric_power-sphere.toml")).unwrap();
    std::fs::write(&profile, format!("{position}\n[actuation]\nmode = \"effort\"\n")).unwrap();
    let child = fake_hand_effort(domain, 20.0);
    let daemon = run_on_ros2(profile.to_str().unwrap(), &config, 6.0, "hand-daemon run (effort)");
    let (ok, out, err) = daemon.wait(Duration::from_secs(30));
    assert!(ok, "hand-daemon run --hand ros2 (effort) failed:\n{out}\n{err}");
    child.interrupt();
    let fake = summary(child, Duration::from_secs(10));
    std::fs::remove_dir_all(&dir).ok();
    let run: serde_json::Value = serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}\n{err}"));
    assert_eq!(run["phase"], "running", "the grasp was not stopped: {run}");
    assert!(run["outputs_sent"].as_u64().unwrap() > 300, "{run}");
    for kind in ["energy_stops", "controller_faults", "non_finite", "malformed"] {
        assert_eq!(run["faults"][kind].as_u64(), Some(0), "{kind}: {run}");
    }
    assert_eq!(fake["actuation"], "effort", "{fake}");
    assert!(fake["commands_received"]["shadow"].as_u64().unwrap() >= 20 * 300, "{fake}");
    let hand = ShadowHand::project_default().unwrap();
    for a in hand.actuators() {
        assert_eq!(
            named(&run, "commanded", a.name),
            0.0,
            "{}: the shutdown sends 0 N·m ({run})",
            a.name
        );
        assert!(named(&fake, "final_commands", a.name).abs() < 1e-12, "{}: {fake}", a.name);
    }
    for j in ["rh_FFJ3", "rh_MFJ3", "rh_RFJ3"] {
        let q = named(&run, "measured", j);
        let v = named(&run, "virtual_q", j);
        assert!(q > 0.2, "{j}: the finger did not close ({run})");
        assert!(
            (q - v).abs() < 0.1,
            "{j}: measured {q}, virtual {v}: the coupling did not pull it there"
        );
    }
}

#[test]
fn forward_controller_style_reaches_the_fake_hand() {
    fixed_target_reaches_the_hand(24, CommandStyle::Forward, "forward");
}

#[test]
fn trajectory_style_reaches_the_fake_hand() {
    fixed_target_reaches_the_hand(25, CommandStyle::Trajectory, "trajectory");
}

fn good_state() -> JointState {
    JointState {
        header: Header::default(),
        name: JOINT_NAMES.iter().rev().map(|s| s.to_string()).collect(),
        position: vec![0.1; 24],
        velocity: vec![0.0; 24],
        effort: vec![],
    }
}

/// Waits for the next port event (state or fault), up to `timeout`.
fn next_event(port: &mut RosPort, timeout: Duration) -> Option<Result<hand_daemon::io::MeasuredState, InputFault>> {
    let deadline = Instant::now() + timeout;
    while Instant::now() < deadline {
        if let Some(e) = port.poll(Duration::from_millis(20)) {
            return Some(e);
        }
    }
    None
}

/// Bad joint states (NaN, missing joint, unknown joint, arrays that disagree, undecodable
/// bytes) are dropped, reported as the matching fault and counted; good ones still pass.
#[test]
fn bad_joint_states_are_dropped_and_counted() {
    let domain = 31;
    let hand = ShadowHand::project_default().unwrap();
    let mut port = RosPort::open(&config(domain, CommandStyle::Forward), &hand).unwrap();
    let mut node = RosNode::new(domain, true, "bad_publisher").unwrap();
    let publisher = node.publisher::<JointState>("/joint_states", &QosConfig::RELIABLE).unwrap();
    // Until discovery has matched the two, publish good states.
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        publisher.publish(good_state()).unwrap();
        if let Some(Ok(s)) = port.poll(Duration::from_millis(50)) {
            assert!((s.position[0] - 0.1).abs() < 1e-12);
            break;
        }
        assert!(Instant::now() < deadline, "no joint state arrived over DDS within 10 s");
    }
    while port.poll(Duration::from_millis(100)).is_some() {}
    let before = port.stats();

    let mut nan = good_state();
    nan.position[2] = f64::NAN; // rh_THJ3 (reversed order)
    let mut missing = good_state();
    missing.name.pop();
    missing.position.pop();
    missing.velocity.pop();
    let mut unknown = good_state();
    unknown.name[0] = "rh_XXJ1".into();
    let mut ragged = good_state();
    ragged.position.pop();
    let cases = [
        (nan, InputFault::NonFinite { joint: "rh_THJ3" }),
        (missing, InputFault::Missing { joint: "rh_WRJ2" }),
        (unknown, InputFault::Unknown),
        (ragged, InputFault::Malformed),
    ];
    for (m, want) in cases.iter().cloned() {
        publisher.publish(m).unwrap();
        match next_event(&mut port, Duration::from_secs(5)) {
            Some(Err(f)) => assert_eq!(f, want),
            other => panic!("expected {want:?}, got {other:?}"),
        }
    }
    // Bytes that do not decode as a JointState (a Float64MultiArray under the JointState type name).
    #[derive(Debug, serde::Serialize, serde::Deserialize)]
    struct NotAJointState {
        data: u8,
    }
    impl hand_daemon::ros::msg::RosMessage for NotAJointState {
        const TYPE: (&'static str, &'static str) = ("sensor_msgs", "JointState");
    }
    let mut node2 = RosNode::new(domain, true, "garbage_publisher").unwrap();
    let garbage = node2.publisher::<NotAJointState>("/joint_states", &QosConfig::RELIABLE).unwrap();
    let deadline = Instant::now() + Duration::from_secs(10);
    let got = loop {
        garbage.publish(NotAJointState { data: 7 }).unwrap();
        if let Some(e) = port.poll(Duration::from_millis(50)) {
            break e;
        }
        assert!(Instant::now() < deadline, "the undecodable message never arrived");
    };
    assert_eq!(got, Err(InputFault::Malformed));
    while port.poll(Duration::from_millis(100)).is_some() {}
    // And a good one still passes.
    publisher.publish(good_state()).unwrap();
    assert!(matches!(next_event(&mut port, Duration::from_secs(5)), Some(Ok(_))));

    let after = port.stats();
    assert_eq!(after.dropped[0] - before.dropped[0], 1, "non-finite: {after:?}");
    assert_eq!(after.dropped[1] - before.dropped[1], 1, "missing: {after:?}");
    assert_eq!(after.dropped[2] - before.dropped[2], 1, "unknown: {after:?}");
    assert!(
        after.dropped[3] - before.dropped[3] >= 2,
        "malformed (ragged + undecodable): {after:?}"
    );
}

/// Run-time commands over DDS with standard types: good ones reach `take_command`, bad ones are
/// rejected (counted, reported on /hand_daemon/command_result) and never reach the queue.
#[test]
fn runtime_commands_arrive_and_bad_ones_are_rejected() {
    let domain = 33;
    let hand = ShadowHand::project_default().unwrap();
    let mut port = RosPort::open(&config(domain, CommandStyle::Forward), &hand).unwrap();
    let mut node = RosNode::new(domain, true, "ros2_topic_pub").unwrap();
    let q = QosConfig::RELIABLE;
    let grasp = node.publisher::<StringMsg>("/hand_daemon/grasp", &q).unwrap();
    let profile = node.publisher::<StringMsg>("/hand_daemon/profile", &q).unwrap();
    let object = node.publisher::<Float64MultiArray>("/hand_daemon/object", &q).unwrap();
    let object_spec = node.publisher::<StringMsg>("/hand_daemon/object_spec", &q).unwrap();
    let results = node.subscription::<StringMsg>("/hand_daemon/command_result", &q).unwrap();
    let path = |p: &str| repo_root().join(p).display().to_string();
    // Wait for discovery: publish a good command on each topic until the port has it.
    let s = |t: &str| StringMsg { data: t.into() };
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut matched = [false; 4];
    while matched.contains(&false) {
        assert!(Instant::now() < deadline, "command topics not matched within 10 s: {matched:?}");
        if !matched[0] {
            grasp.publish(s("hold")).unwrap();
        }
        if !matched[1] {
            profile.publish(s(&path("configs/hand-centric_power-sphere.toml"))).unwrap();
        }
        if !matched[2] {
            object.publish(Float64MultiArray::vector("sphere", vec![0.04])).unwrap();
        }
        if !matched[3] {
            object_spec.publish(s("box:half_extents=0.01/0.05/0.05")).unwrap();
        }
        // Commands are taken from DDS while the I/O thread polls.
        let _ = port.poll(Duration::from_millis(50));
        while let Some(c) = port.take_command() {
            match c {
                RuntimeCommand::Grasp(_) => matched[0] = true,
                RuntimeCommand::ProfilePath(_) | RuntimeCommand::SwitchProfile { .. } => matched[1] = true,
                RuntimeCommand::SetObject(o) if o.spec.kind() == "sphere" => matched[2] = true,
                RuntimeCommand::SetObject(_) => matched[3] = true,
            }
        }
    }
    let _ = port.poll(Duration::from_millis(300));
    while port.take_command().is_some() {}
    let before = port.stats();
    while let Ok(Some(_)) = results.take() {}
    grasp.publish(s("start")).unwrap();
    grasp.publish(s("squeeze")).unwrap();
    profile.publish(s(&path("configs/object-centric_medium-wrap.toml"))).unwrap();
    profile.publish(s(&path("configs/no-such-profile.toml"))).unwrap();
    object
        .publish(Float64MultiArray::vector("cylinder", vec![0.03, 0.1, 0.0, 0.0, 0.1, 0.0, 0.0, 0.0]))
        .unwrap();
    object.publish(Float64MultiArray::vector("", vec![-0.03])).unwrap();
    object_spec.publish(s("sphere:radius=0.04,position=0.05/0/0.1")).unwrap();
    object_spec.publish(s("cone:radius=0.04")).unwrap();
    grasp.publish(s("release")).unwrap();

    let mut got = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(10);
    while got.len() < 6 && Instant::now() < deadline {
        match port.take_command() {
            Some(c) => got.push(c),
            None => {
                let _ = port.poll(Duration::from_millis(10));
            }
        }
    }
    let _ = port.poll(Duration::from_millis(200));
    assert!(port.take_command().is_none(), "only the good commands are queued");
    // Both profile paths are queued: the port checks a path's form only; the file is read by
    // the consumer (the daemon's command thread), off the I/O thread.
    assert_eq!(got.len(), 6, "{got:?}");
    // Commands of one topic keep their order.
    let grasps: Vec<GraspCommand> = got
        .iter()
        .filter_map(|c| match c {
            RuntimeCommand::Grasp(g) => Some(*g),
            _ => None,
        })
        .collect();
    assert_eq!(grasps, [GraspCommand::Start, GraspCommand::Release], "{got:?}");
    let paths: Vec<&std::path::PathBuf> = got
        .iter()
        .filter_map(|c| match c {
            RuntimeCommand::ProfilePath(p) => Some(p),
            _ => None,
        })
        .collect();
    assert_eq!(paths.len(), 2, "{got:?}");
    assert!(matches!(
        hand_daemon::ros::commands::load_profile(paths[0]),
        Ok(RuntimeCommand::SwitchProfile { profile, .. }) if profile.config.params.kind().to_string() == "object-centric medium-wrap"
    ));
    assert!(hand_daemon::ros::commands::load_profile(paths[1])
        .unwrap_err()
        .to_string()
        .contains("no-such-profile"));
    assert!(got
        .iter()
        .any(|c| matches!(c, RuntimeCommand::SetObject(o) if o.position == Some([0.0, 0.0, 0.1]))));
    assert!(got
        .iter()
        .any(|c| matches!(c, RuntimeCommand::SetObject(o) if o.position == Some([0.05, 0.0, 0.1]))));
    let stats = port.stats();
    assert_eq!(
        (
            stats.commands_accepted - before.commands_accepted,
            stats.commands_rejected - before.commands_rejected
        ),
        (6, 3),
        "{stats:?}"
    );
    let mut reports = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(5);
    while reports.len() < 9 && Instant::now() < deadline {
        match results.take() {
            Ok(Some((m, _))) => reports.push(m.data),
            _ => std::thread::sleep(Duration::from_millis(10)),
        }
    }
    assert!(
        reports.iter().any(|r| r.starts_with("rejected /hand_daemon/grasp 'squeeze'")),
        "{reports:?}"
    );
    assert!(reports.iter().any(|r| r.contains("no-such-profile")), "{reports:?}");
    assert!(reports.iter().any(|r| r.starts_with("accepted grasp start")), "{reports:?}");
    assert!(
        reports.iter().any(|r| r.starts_with("rejected /hand_daemon/object_spec 'cone")),
        "{reports:?}"
    );
    assert!(
        reports.iter().any(|r| r.starts_with("rejected /hand_daemon/object '[-0.03]'")),
        "{reports:?}"
    );
}

/// `PortWaker::wake` from another thread makes a blocked `poll` return at once (so a new
/// output can be sent without waiting for the poll timeout or the next joint state).
/// The virtual joint states and the loop statistics of an output follow its commands
/// `state_delay_us` later (published from `poll`, off the state-to-command path); outputs sent
/// faster than that lose none of them (in order), and `flush` sends the last one at once.
#[test]
fn the_virtual_hand_and_loop_stats_follow_the_commands_by_the_state_delay() {
    let domain = 36;
    let delay = Duration::from_millis(40);
    let hand = ShadowHand::project_default().unwrap();
    let ros = RosConfig {
        state_delay_us: delay.as_micros() as u32,
        ..config(domain, CommandStyle::Forward)
    };
    let mut port = RosPort::open(&ros, &hand).unwrap();
    let mut node = RosNode::new(domain, true, "observer").unwrap();
    let q = QosConfig::RELIABLE;
    let commands = node.subscription::<Float64MultiArray>(&ros.forward_topic(), &q).unwrap();
    let virtual_states = node.subscription::<JointState>(&ros.virtual_joint_states_topic, &q).unwrap();
    let stats = node.subscription::<Float64MultiArray>(&ros.loop_stats_topic, &q).unwrap();
    let output = |seq: u64| {
        let mut o = Output {
            seq,
            time_s: seq as f64 * 0.008,
            commands: [0.0; N_ACTUATORS],
            virtual_q: [0.0; N_JOINTS],
            faults: 0,
            period_s: 0.008,
            exec_s: 1e-4,
            energy_j: 0.0,
        };
        o.commands[0] = seq as f64;
        o.virtual_q[0] = seq as f64;
        o
    };
    /// What the observer saw: per seq the arrival of [command, virtual joint state, loop
    /// stats]; the loop-stats rows in arrival order; per seq how old the virtual joint state's
    /// stamp was on arrival.
    #[derive(Default)]
    struct Observed {
        arrived: std::collections::BTreeMap<u64, [Option<Instant>; 3]>,
        stats_rows: Vec<Vec<f64>>,
        virtual_age: std::collections::BTreeMap<u64, Duration>,
    }
    let mut seen = Observed::default();
    let observe = |seen: &mut Observed| {
        let now = Instant::now();
        while let Ok(Some((m, _))) = commands.take() {
            seen.arrived.entry(m.data[0] as u64).or_default()[0].get_or_insert(now);
        }
        while let Ok(Some((m, _))) = virtual_states.take() {
            let seq = m.position[0] as u64;
            seen.arrived.entry(seq).or_default()[1].get_or_insert(now);
            let stamp = std::time::UNIX_EPOCH + Duration::new(m.header.stamp.sec as u64, m.header.stamp.nanosec);
            let age = std::time::SystemTime::now().duration_since(stamp).unwrap_or_default();
            seen.virtual_age.insert(seq, age);
        }
        while let Ok(Some((m, _))) = stats.take() {
            seen.arrived.entry(m.data[0] as u64).or_default()[2].get_or_insert(now);
            seen.stats_rows.push(m.data);
        }
    };
    let pump = |port: &mut RosPort, seen: &mut Observed, for_: Duration| {
        let until = Instant::now() + for_;
        while Instant::now() < until {
            port.poll(Duration::from_millis(2));
            observe(seen);
        }
    };
    // Until discovery matched all three topics: outputs 1, 2, … (volatile: the early ones are lost).
    let mut seq = 0;
    let deadline = Instant::now() + Duration::from_secs(15);
    loop {
        seq += 1;
        port.send(&output(seq));
        pump(&mut port, &mut seen, 3 * delay);
        if seen.arrived.get(&seq).is_some_and(|a| a.iter().all(Option::is_some)) {
            break;
        }
        assert!(
            Instant::now() < deadline,
            "the observer never got all three topics: {:?}",
            seen.arrived
        );
    }
    // Spaced outputs: each one's virtual joint state and statistics come `delay` after its command.
    let spaced: Vec<u64> = (seq + 1..=seq + 5).collect();
    for &s in &spaced {
        port.send(&output(s));
        pump(&mut port, &mut seen, 3 * delay);
    }
    for s in &spaced {
        let [Some(c), Some(v), Some(l)] = seen.arrived[s] else {
            panic!("seq {s}: {:?}", seen.arrived[s])
        };
        for (what, t) in [("virtual joint state", v), ("loop stats", l)] {
            let gap = t.duration_since(c);
            assert!(
                gap >= delay * 3 / 4 && gap < delay + Duration::from_millis(500),
                "seq {s}: {what} {gap:?} after its command"
            );
        }
        // Stamped when its commands went out, not when it was published.
        let age = seen.virtual_age[s];
        assert!(
            age >= delay * 3 / 4,
            "seq {s}: the virtual joint state's stamp was {age:?} old on arrival"
        );
    }
    // Faster than the delay: every output's virtual joint state and statistics still go out, in order.
    let burst: Vec<u64> = (spaced[4] + 1..=spaced[4] + 5).collect();
    for &s in &burst {
        port.send(&output(s));
    }
    pump(&mut port, &mut seen, 4 * delay);
    for s in &burst {
        assert!(seen.arrived[s].iter().all(Option::is_some), "seq {s}: {:?}", seen.arrived[s]);
    }
    let seqs: Vec<u64> = seen.stats_rows.iter().map(|r| r[0] as u64).collect();
    assert!(seqs.windows(2).all(|w| w[0] < w[1]), "loop stats out of order: {seqs:?}");
    // "outputs_published" (index 12) counts the output's own commands, whenever its row goes out.
    let last = seen.stats_rows.last().unwrap();
    assert_eq!(last[0] as u64, *burst.last().unwrap());
    assert_eq!(last[12], port.stats().outputs_published as f64, "{last:?}");
    // The last output before the port stops: `flush` publishes its state without a `poll`.
    let s = burst[4] + 1;
    port.send(&output(s));
    port.flush();
    let until = Instant::now() + Duration::from_secs(5);
    while seen.arrived.get(&s).is_none_or(|a| a[1].is_none()) && Instant::now() < until {
        std::thread::sleep(Duration::from_millis(2));
        observe(&mut seen);
    }
    let [Some(c), Some(v), _] = seen.arrived[&s] else {
        panic!("seq {s} after flush: {:?}", seen.arrived[&s])
    };
    assert!(
        v.duration_since(c) < delay / 2,
        "flushed state {:?} after its command",
        v.duration_since(c)
    );
}

#[test]
fn a_waker_interrupts_a_blocked_poll() {
    let hand = ShadowHand::project_default().unwrap();
    let mut port = RosPort::open(&config(35, CommandStyle::Forward), &hand).unwrap();
    let waker = port.waker();
    let t = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(200));
        waker.wake();
    });
    let start = Instant::now();
    assert!(port.poll(Duration::from_secs(10)).is_none());
    let waited = start.elapsed();
    t.join().unwrap();
    assert!(
        waited >= Duration::from_millis(150) && waited < Duration::from_secs(3),
        "{waited:?}"
    );
}

#[test]
fn command_results_that_cannot_wait_are_dropped_and_counted() {
    let hand = ShadowHand::project_default().unwrap();
    let mut port = RosPort::open(&config(48, CommandStyle::Forward), &hand).unwrap();
    let (_queue, results) = port.command_queue_with_results().unwrap();
    let before = port.stats().publish_failures;
    // nobody polls the port meanwhile: 64 lines wait, the next 3 have no room
    for i in 0..67 {
        results.send(format!("accepted command {i}"));
    }
    assert_eq!(port.stats().publish_failures - before, 3);
}

#[test]
fn fake_hand_rejects_bad_arguments() {
    let run = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_hand-daemon"))
            .arg("fake-hand")
            .args(args)
            .current_dir(repo_root())
            .output()
            .unwrap();
        (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
    };
    let (ok, err) = run(&["--domain-id", "300", "--duration", "1"]);
    assert!(!ok && err.contains("domain_id"), "{err}");
    let (ok, err) = run(&["--style", "telepathy"]);
    assert!(
        !ok && err.contains("shadow, forward, trajectory, shadow_effort or forward_effort"),
        "{err}"
    );
    let (ok, err) = run(&["--config", "no/such/daemon.toml", "--duration", "1"]);
    assert!(!ok && err.contains("no/such/daemon.toml"), "{err}");
    let (ok, err) = run(&["--cpu", "first"]);
    assert!(!ok && err.contains("--cpu"), "{err}");
    // A CPU that is not there is not an error: the hand runs unpinned and says so.
    let (ok, err) = run(&["--cpu", "4096", "--domain-id", "39", "--duration", "0.3"]);
    assert!(ok && err.contains("CPU 4096 not available"), "{err}");
}
