//! DDS latency benchmark: from a `/joint_states` message to the resulting command, against
//! `hand-daemon fake-hand` in its own process over loopback.
//!
//! For each command style, this process opens the ROS port and runs a grasp controller
//! reactively: every joint state is one controller tick (10 sub-steps) and one output. The
//! fake hand measures, on its own clock, the time from publishing a joint state to receiving
//! the complete command computed from it (all 20 topics in the `shadow` style). That is two DDS
//! hops, both DDS threads, decode, name mapping, the controller tick and the encode.
//!
//! ```sh
//! cargo build --release -p hand-daemon --bins --examples
//! target/release/examples/dds_latency [--duration S] [--rate HZ] [--domain-id N] [--style shadow|forward|trajectory] [--profile FILE|none] [--no-low-latency]
//! ```

#[path = "../tests/dds_support/mod.rs"]
mod dds_support;

use std::path::PathBuf;
use std::time::Duration;

use dds_support::{controller_tick, drive, repo_root, ChildGuard};
use hand_daemon::cmd::fake_hand::LatencyStats;
use hand_daemon::ros::{CommandStyle, RosConfig, RosPort};

fn arg<T: std::str::FromStr>(args: &[String], name: &str) -> Option<T> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map(|v| v.parse().unwrap_or_else(|_| panic!("bad value for {name}: {v}")))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let duration: f64 = arg(&args, "--duration").unwrap_or(20.0);
    let rate: f64 = arg(&args, "--rate").unwrap_or(125.0);
    let domain: u16 = arg(&args, "--domain-id").unwrap_or(37);
    // `--profile none`: no controller, the command is the measured posture (DDS path only).
    let profile_arg: Option<String> = arg(&args, "--profile");
    let echo = profile_arg.as_deref() == Some("none");
    let profile_path: PathBuf = match profile_arg {
        Some(p) if p != "none" => PathBuf::from(p),
        _ => repo_root().join("configs/object-centric_power-sphere.toml"),
    };
    let styles: Vec<&str> = match arg::<String>(&args, "--style") {
        Some(s) => vec![Box::leak(s.into_boxed_str())],
        None => vec!["forward", "trajectory", "shadow"],
    };
    // As the daemon does by default ([loop] low_latency): mlockall + /dev/cpu_dma_latency = 0
    // (machine-wide: no deep CPU idle states, which also speeds up the fake hand's wake-ups).
    let _low_latency = (!args.iter().any(|a| a == "--no-low-latency")).then(|| {
        let l = hand_daemon::rt::LowLatency::request();
        for note in &l.notes {
            println!("note: {note}");
        }
        l
    });
    let exe = std::env::current_exe().unwrap();
    let fake_hand = exe.parent().and_then(|p| p.parent()).unwrap().join("hand-daemon");
    assert!(
        fake_hand.exists(),
        "{} not found: build it (cargo build --release -p hand-daemon --bins)",
        fake_hand.display()
    );
    let hand = vm_grasp::ShadowHand::project_default().unwrap();
    let profile = vm_grasp::Profile::load(&profile_path).unwrap();
    println!(
        "dds latency: {} at {rate} Hz, {duration} s per style, domain {domain}, low latency {}, controller {}",
        fake_hand.display(),
        if _low_latency.is_some() { "on" } else { "off" },
        if echo {
            "none (echo the measured posture)".to_string()
        } else {
            profile.config.params.kind().to_string()
        }
    );
    for style_name in styles {
        let style = match style_name {
            "shadow" => CommandStyle::Shadow,
            "forward" => CommandStyle::Forward,
            "trajectory" => CommandStyle::Trajectory,
            other => panic!("unknown style {other}"),
        };
        let child_args: Vec<String> = [
            "fake-hand",
            "--json",
            "--domain-id",
            &domain.to_string(),
            "--duration",
            &(duration + 5.0).to_string(),
            "--rate",
            &rate.to_string(),
            "--style",
            style_name,
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let child = ChildGuard::spawn(&fake_hand, &child_args, &repo_root(), "fake-hand");
        let config = RosConfig {
            domain_id: domain,
            command_style: style,
            ..RosConfig::default()
        };
        let mut port = RosPort::open(&config, &hand).unwrap();
        let mut controller = profile.controller(&hand).unwrap();
        let run = Duration::from_secs_f64(duration);
        let mut report = if echo {
            let disabled = vm_grasp::DisabledActuators::default();
            drive(&mut port, run, profile.tick_s, |_, state, commands, virtual_q| {
                hand.commands(&state.position, &disabled, commands);
                *virtual_q = state.position;
            })
        } else {
            drive(&mut port, run, profile.tick_s, controller_tick(&mut controller))
        };
        let stats = port.stats();
        drop(port);
        child.interrupt();
        let (ok, out, err) = child.wait(Duration::from_secs(10));
        assert!(ok, "fake-hand failed: {out}\n{err}");
        let summary: serde_json::Value = serde_json::from_str(&out).unwrap();
        let l = &summary["latency"];
        let local = LatencyStats::from_ns(&mut report.turnaround_ns).unwrap_or_default();
        let hop = &summary["command_hop_latency"];
        println!(
            "figure: dds_latency style={style_name} samples={} p50 {:.0} us p90 {:.0} us p99 {:.0} us p99.9 {:.0} us max {:.0} us",
            l["count"],
            l["p50_us"].as_f64().unwrap_or(f64::NAN),
            l["p90_us"].as_f64().unwrap_or(f64::NAN),
            l["p99_us"].as_f64().unwrap_or(f64::NAN),
            l["p999_us"].as_f64().unwrap_or(f64::NAN),
            l["max_us"].as_f64().unwrap_or(f64::NAN)
        );
        println!(
            "detail: style={style_name} daemon side (state returned by poll -> controller tick -> send published): p50 {:.0} us p99 {:.0} us max {:.0} us; \
             command hop (source timestamp -> taken by the fake hand): p50 {:.0} us p99 {:.0} us; \
             states {} dropped {:?} outputs published {} publish failures {}",
            local.p50_us, local.p99_us, local.max_us, hop["p50_us"].as_f64().unwrap_or(f64::NAN), hop["p99_us"].as_f64().unwrap_or(f64::NAN), stats.joint_states_received, stats.dropped, stats.outputs_published,
            stats.publish_failures
        );
    }
}
