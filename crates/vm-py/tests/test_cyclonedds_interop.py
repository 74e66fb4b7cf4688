"""Interoperability with a real ROS 2 middleware (issue 14, items 2, 6 and 8): Eclipse Cyclone DDS
(PyPI `cyclonedds`, the middleware of rmw_cyclonedds) as a foreign ROS 2 peer of the real
`hand-daemon` binary, configured as rmw_cyclonedds configures it for ROS 2's localhost settings
(ros2_cyclone_peer.py says how, and where that comes from).

* Under Humble's `ROS_LOCALHOST_ONLY=1` and Jazzy's `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`,
  whichever side starts first, the peer and the daemon discover each other within 1 s of the
  later one's start; the peer publishes `/joint_states`, receives the daemon's commands (each of
  the three command styles in one of the runs, to the last one sent), sends run-time commands
  (good ones and bad ones) and a malformed joint state, and reads the daemon's node in the ROS 2
  node graph (`ros_discovery_info`, the layout of the distribution the daemon was built for).
* `loopback_only = true`: a peer on another host (another network namespace, joined by a veth
  pair) that knows the machine's address does not discover the daemon's participant; with
  `loopback_only = false` the same peer does (so the test can tell).

Each scenario runs in network namespaces of its own (`unshare --net`, root): loopback plus a
veth pair standing in for the network card (Cyclone binds that under the Jazzy setting, as on a
real machine); no datagram leaves them. Needs root, `unshare`, `nsenter` and `ip` (CI has them:
it runs as root); without them the tests fail under VMGRASP_REQUIRE_DAEMON=1 (scripts/test.sh)
and are skipped otherwise. Own DDS domains 81–86.
"""

import json
import os
import pathlib
import shutil
import subprocess
import sys

import pytest

from conftest import REPO

PEER = pathlib.Path(__file__).with_name("ros2_cyclone_peer.py")
#: What a ROS 2 node sees of the daemon: the node `/hand_daemon` in the graph.
NODE = "/hand_daemon"
#: The network card stand-in inside the scenario's namespace.
NIC = ("ip link set lo up && ip link add hd0 type veth peer name hd1 && "
       "ip addr add 10.251.0.1/24 dev hd0 && ip link set hd1 up && ip link set hd0 up")


@pytest.fixture(scope="module")
def namespaces():
    missing = [t for t in ("unshare", "nsenter", "ip") if shutil.which(t) is None]
    if os.geteuid() != 0 or missing:
        message = f"network namespaces need root and {missing or 'unshare, nsenter, ip'}"
        if os.environ.get("VMGRASP_REQUIRE_DAEMON") == "1":
            pytest.fail(message)
        pytest.skip(message)


def _json(out: subprocess.CompletedProcess) -> dict:
    assert out.returncode == 0, f"scenario failed ({out.returncode}):\n{out.stdout}\n{out.stderr[-4000:]}"
    return json.loads(out.stdout.strip().splitlines()[-1])


def built_distribution(hand_daemon) -> str:
    """The ROS 2 distribution the daemon was built for (`hand-daemon --version`: "… (ROS 2 jazzy)")."""
    out = subprocess.run([str(hand_daemon), "--version"], capture_output=True, text=True, timeout=30, check=True)
    return out.stdout.split("(ROS 2 ")[1].split(")")[0]


def run_interop(hand_daemon, domain, distro, order, style) -> dict:
    cmd = [sys.executable, str(PEER), "interop", "--daemon", str(hand_daemon), "--repo", str(REPO),
           "--domain", str(domain), "--distro", distro, "--order", order, "--style", style, "--duration", "6",
           "--graph-distro", built_distribution(hand_daemon)]
    out = subprocess.run(["unshare", "--net", "--", "sh", "-c", NIC + ' && exec "$@"', "sh", *cmd],
                         capture_output=True, text=True, timeout=90)
    return _json(out)


# (distro, start order, command style): every style once, both orders under both distributions.
CASES = [
    ("jazzy", "peer-first", "shadow", 81),
    ("jazzy", "daemon-first", "forward", 82),
    ("humble", "peer-first", "trajectory", 83),
    ("humble", "daemon-first", "shadow", 84),
]


@pytest.mark.parametrize("distro,order,style,domain", CASES, ids=[f"{c[0]}-{c[1]}-{c[2]}" for c in CASES])
def test_a_cyclone_ros2_peer_and_the_daemon(namespaces, hand_daemon, distro, order, style, domain):
    r = run_interop(hand_daemon, domain, distro, order, style)
    d = r["daemon"]
    s = d["summary"]
    assert d["status"] == 0 and s is not None, d
    # Discovery: the daemon's joint-state reader and command writers matched the peer within
    # 1 s of the later start (peer-first: from the daemon's spawn, its start-up included).
    assert r["discovery_s"] is not None, f"never discovered: {r}"
    assert r["discovery_s"] < 1.0, r
    # The daemon ran on the peer's joint states and commanded in its style, nothing else.
    assert s["hand"] == "ros2" and s["states_received"] > 400, s
    assert r["counts"][style] > 100 and sum(r["counts"].values()) == r["counts"][style], r["counts"]
    # The last command the daemon sent (the shutdown hold) is what the peer has, all 20.
    assert len(r["last_commands"]) == 20, r["last_commands"]
    for name, sent in s["commanded"].items():
        assert abs(r["last_commands"][name] - sent) < 1e-9, (name, sent, r["last_commands"][name])
    # Run-time commands: hold, start and an object are applied; an unknown word and the wrong
    # primitive are rejected with their reason; each verdict came back on command_result.
    results = r["results"]
    assert "accepted grasp hold" in results and "accepted grasp start" in results, results
    assert any(x.startswith("accepted object sphere radius=0.03") for x in results), results
    assert any("rejected /hand_daemon/grasp 'explode'" in x for x in results), results
    assert any("rejected /hand_daemon/object_spec 'cube:size=0.1'" in x for x in results), results
    assert s["runtime_commands"] == {"accepted": 3, "rejected": 2}, s["runtime_commands"]
    assert s["phase"] == "running", s["phase"]
    # The malformed joint state (arrays of different lengths) was dropped and counted.
    assert s["faults"]["malformed"] == 1, s["faults"]
    # The node graph: the daemon's node, decoded with this build's distribution's layout.
    assert NODE in r["nodes"] and not r["graph_errors"], (r["nodes"], r["graph_errors"])


INTRUDER = r"""
set -e
ip link set lo up
unshare --net sleep 60 >/dev/null 2>&1 & B=$!
trap 'kill $B 2>/dev/null || true' EXIT
sleep 0.3
ip link add va type veth peer name vb
ip link set vb netns $B
ip addr add 10.252.0.1/24 dev va && ip link set va up
nsenter -t $B -n sh -c 'ip link set lo up && ip addr add 10.252.0.2/24 dev vb && ip link set vb up'
"$HD" fake-hand --config "$CFG" --duration 10 --json >/dev/null 2>&1 & F=$!
sleep 1
nsenter -t $B -n "$PY" "$PEER" intruder --domain "$DOMAIN" --address 10.252.0.2 --victim 10.252.0.1 --duration 4
kill -INT $F; wait $F || true
"""


def run_intruder(hand_daemon, tmp_path, domain, loopback_only) -> dict:
    cfg = tmp_path / "daemon.toml"
    cfg.write_text(f"[ros2]\ndomain_id = {domain}\nloopback_only = {'true' if loopback_only else 'false'}\n")
    env = dict(os.environ, HD=str(hand_daemon), CFG=str(cfg), PY=sys.executable, PEER=str(PEER), DOMAIN=str(domain))
    out = subprocess.run(["unshare", "--net", "--", "sh", "-c", INTRUDER], capture_output=True, text=True,
                         timeout=60, env=env, cwd=REPO)
    return _json(out)


def test_loopback_only_is_out_of_reach_of_another_host(namespaces, hand_daemon, tmp_path):
    """The peer (Cyclone on 10.252.0.2, the machine's 10.252.0.1 as its unicast peer) matches
    no endpoint of a loopback_only participant (`fake-hand`: the daemon's RosNode) and gets no
    joint state; with loopback_only = false it matches and receives them."""
    closed = run_intruder(hand_daemon, tmp_path, 85, loopback_only=True)
    assert closed == {"joint_states": 0, "matched_endpoints": 0}, closed
    open_ = run_intruder(hand_daemon, tmp_path, 86, loopback_only=False)
    assert open_["matched_endpoints"] > 0 and open_["joint_states"] > 0, open_
