//! `[ros2] loopback_only = true` binds loopback only (issue 14, item 2): every UDP socket of
//! a DDS participant (discovery and user traffic, unicast and multicast, listeners and the
//! sender) is bound to 127.0.0.1 or, for multicast, to the group address, never to 0.0.0.0
//! (which takes datagrams sent to any address of the machine). The sockets are the process's
//! own: its `/proc/<pid>/fd` links `socket:[inode]` matched against `/proc/<pid>/net/udp`.
//! With `loopback_only = false` they bind 0.0.0.0, so the listing does tell the two apart.
//!
//! Own DDS domains (73, 74; UDP ports 7400 + 250 · domain), apart from the other DDS tests'.

mod dds_support;

use std::collections::HashSet;
use std::net::Ipv4Addr;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use dds_support::{repo_root, ChildGuard};

/// The local (address, port) of every IPv4 UDP socket that process `pid` holds open.
fn udp_sockets(pid: u32) -> Vec<(Ipv4Addr, u16)> {
    let mut inodes = HashSet::new();
    for fd in std::fs::read_dir(format!("/proc/{pid}/fd")).unwrap().flatten() {
        if let Ok(target) = std::fs::read_link(fd.path()) {
            let t = target.to_string_lossy();
            if let Some(inode) = t.strip_prefix("socket:[").and_then(|s| s.strip_suffix(']')) {
                inodes.insert(inode.to_string());
            }
        }
    }
    let table = std::fs::read_to_string(format!("/proc/{pid}/net/udp")).unwrap();
    table
        .lines()
        .skip(1)
        .filter_map(|line| {
            let f: Vec<&str> = line.split_whitespace().collect();
            // sl local_address rem_address st tx:rx tr:when retrnsmt uid timeout inode …
            if f.len() < 10 || !inodes.contains(f[9]) {
                return None;
            }
            let (addr, port) = f[1].split_once(':')?;
            // The kernel prints the address as the in-memory u32, network order: on a
            // little-endian machine 127.0.0.1 is "0100007F".
            let a = u32::from_str_radix(addr, 16).ok()?;
            Some((Ipv4Addr::from(u32::from_be(a)), u16::from_str_radix(port, 16).ok()?))
        })
        .collect()
}

fn fake_hand_sockets(domain: u16, loopback_only: bool) -> Vec<(Ipv4Addr, u16)> {
    let dir = std::env::temp_dir().join(format!("hand-daemon-dds-bind-{domain}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("daemon.toml");
    std::fs::write(&config, format!("[ros2]\ndomain_id = {domain}\nloopback_only = {loopback_only}\n")).unwrap();
    let args: Vec<String> = ["fake-hand", "--json", "--config", config.to_str().unwrap(), "--duration", "20"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let child = ChildGuard::spawn(&PathBuf::from(env!("CARGO_BIN_EXE_hand-daemon")), &args, &repo_root(), "fake-hand");
    let pid = child.pid().unwrap();
    // The participant's sockets exist once it publishes; wait until the set stops growing.
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut sockets = Vec::new();
    while Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(500));
        let now = udp_sockets(pid);
        if now.len() >= 3 && now.len() == sockets.len() {
            break;
        }
        sockets = now;
    }
    drop(child);
    std::fs::remove_dir_all(&dir).ok();
    sockets
}

#[test]
fn loopback_only_binds_every_socket_to_loopback() {
    let sockets = fake_hand_sockets(73, true);
    // Discovery and user-traffic unicast listeners and the sender at least (the multicast
    // listeners only where the loopback interface can join the group).
    assert!(sockets.len() >= 3, "UDP sockets of the participant: {sockets:?}");
    let group = Ipv4Addr::new(239, 255, 0, 1);
    for (addr, port) in &sockets {
        assert!(
            *addr == Ipv4Addr::LOCALHOST || *addr == group,
            "{addr}:{port} is not loopback (all sockets: {sockets:?})"
        );
    }
    // The spec's well-known discovery port of domain 73, participant 0 (7400 + 250·73 + 10).
    assert!(sockets.contains(&(Ipv4Addr::LOCALHOST, 7400 + 250 * 73 + 10)), "{sockets:?}");
}

#[test]
fn without_loopback_only_the_sockets_bind_every_address() {
    let sockets = fake_hand_sockets(74, false);
    assert!(sockets.len() >= 3, "UDP sockets of the participant: {sockets:?}");
    assert!(
        sockets.iter().any(|(a, _)| a.is_unspecified()),
        "loopback_only = false binds 0.0.0.0: {sockets:?}"
    );
}
