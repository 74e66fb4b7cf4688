//! A watcher of the daemon's diagnostics, as `ros2 topic echo` or rviz would be: subscribes
//! (reliable, as `ros2 topic echo` does by default) to the virtual joint states and the loop
//! statistics of `[ros2]` in `--config`, takes every message, and prints how many arrived.
//! The latency benchmark runs it beside the daemon (`OBSERVED=1 scripts/bench_latency.sh`) so
//! that those topics have a matched reader and their samples really go on the wire.
//!
//! ```sh
//! cargo build --release -p hand-daemon --examples
//! target/release/examples/dds_observer [--config FILE] [--duration S]
//! ```

use std::path::PathBuf;
use std::time::{Duration, Instant};

use hand_daemon::ros::msg::{Float64MultiArray, JointState};
use hand_daemon::ros::node::RosNode;
use hand_daemon::ros::{QosConfig, RosConfig};
use rustdds::mio1::{Events, Interest, Poll, Token};

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).cloned()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let config = match arg(&args, "--config") {
        Some(path) => RosConfig::load(&PathBuf::from(path)).unwrap_or_else(|e| panic!("{e}")),
        None => RosConfig::default(),
    };
    let duration = Duration::from_secs_f64(arg(&args, "--duration").map_or(20.0, |s| s.parse().expect("--duration S")));
    let mut node = RosNode::from_config(&config, "diagnostics_observer").expect("a DDS participant");
    let qos = QosConfig::RELIABLE;
    let mut virtual_states = node
        .subscription::<JointState>(&config.virtual_joint_states_topic, &qos)
        .expect("the virtual joint-state subscription");
    let mut stats = node
        .subscription::<Float64MultiArray>(&config.loop_stats_topic, &qos)
        .expect("the loop-statistics subscription");
    let mut poll = Poll::new().expect("mio poll");
    poll.registry()
        .register(&mut virtual_states, Token(0), Interest::READABLE)
        .expect("register");
    poll.registry()
        .register(&mut stats, Token(1), Interest::READABLE)
        .expect("register");
    let mut events = Events::with_capacity(4);
    let (mut virtual_count, mut stats_count) = (0u64, 0u64);
    let end = Instant::now() + duration;
    while Instant::now() < end {
        let _ = poll.poll(&mut events, Some(Duration::from_millis(50)));
        while let Ok(Some(_)) = virtual_states.take() {
            virtual_count += 1;
        }
        while let Ok(Some(_)) = stats.take() {
            stats_count += 1;
        }
    }
    println!("{{\"virtual_joint_states\": {virtual_count}, \"loop_stats\": {stats_count}}}");
}
