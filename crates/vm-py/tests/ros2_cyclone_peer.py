"""A foreign ROS 2 peer on Eclipse Cyclone DDS (PyPI `cyclonedds`, the C library bundled), for
the interoperability tests in test_cyclonedds_interop.py (issue 14, items 2, 6 and 8).

It speaks the ROS 2 wire conventions itself, as rmw_cyclonedds does: topics `rt/<name>`, type
names `<pkg>::msg::dds_::<Type>_`, XCDR1 (plain CDR) final structs in the IDL's field order, and
the `ros_discovery_info` node-graph topic. Cyclone is configured the way rmw_cyclonedds
configures it for ROS 2's localhost settings (`rmw_cyclonedds_cpp/src/rmw_node.cpp`,
`check_create_domain`, branches humble and jazzy):

* Humble `ROS_LOCALHOST_ONLY=1`: `<General><Interfaces><NetworkInterface address="127.0.0.1"/>`.
* Jazzy `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`: `<AllowMulticast>false</AllowMulticast>`,
  `<ParticipantIndex>auto</ParticipantIndex>`, `<MaxAutoParticipantIndex>32</...>` and
  `<Peers><Peer address="localhost"/></Peers>` (no interface: Cyclone picks the network card).

Run as a script it is one scenario (`python ros2_cyclone_peer.py interop|intruder ...`) and
prints one JSON report on stdout: the tests run it inside network namespaces of their own.
"""

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from typing import Optional

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.internal import InvalidSample
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
from cyclonedds.idl.types import array, float64, int32, sequence, uint8, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

CONFIGS = {
    "humble": '<CycloneDDS><Domain><General><Interfaces><NetworkInterface address="127.0.0.1"/>'
    "</Interfaces></General></Domain></CycloneDDS>",
    "jazzy": "<CycloneDDS><Domain><General><AllowMulticast>false</AllowMulticast></General>"
    "<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>32"
    '</MaxAutoParticipantIndex><Peers><Peer address="localhost"/></Peers></Discovery>'
    "</Domain></CycloneDDS>",
}

#: The Shadow driver's joint order on /joint_states (hand_side.rs DRIVER_JOINT_ORDER).
JOINTS = [
    "rh_FFJ1", "rh_FFJ2", "rh_FFJ3", "rh_FFJ4", "rh_MFJ1", "rh_MFJ2", "rh_MFJ3", "rh_MFJ4",
    "rh_RFJ1", "rh_RFJ2", "rh_RFJ3", "rh_RFJ4", "rh_LFJ1", "rh_LFJ2", "rh_LFJ3", "rh_LFJ4",
    "rh_LFJ5", "rh_THJ1", "rh_THJ2", "rh_THJ3", "rh_THJ4", "rh_THJ5", "rh_WRJ1", "rh_WRJ2",
]
#: The 20 actuators in vm_grasp's ACTUATOR_JOINTS order (the forward style's data order, README
#: "ROS 2 interface") and their Shadow controller topics.
ACTUATORS = [
    "rh_WRJ1", "rh_WRJ2", "rh_FFJ0", "rh_FFJ3", "rh_FFJ4", "rh_MFJ0", "rh_MFJ3", "rh_MFJ4",
    "rh_RFJ0", "rh_RFJ3", "rh_RFJ4", "rh_LFJ0", "rh_LFJ3", "rh_LFJ4", "rh_LFJ5", "rh_THJ1",
    "rh_THJ2", "rh_THJ3", "rh_THJ4", "rh_THJ5",
]
SHADOW_TOPICS = [f"/sh_rh_{a[3:].lower()}_position_controller/command" for a in ACTUATORS]
FORWARD_TOPIC = "/rh_forward_position_controller/commands"
TRAJECTORY_TOPIC = "/rh_trajectory_controller/joint_trajectory"


# ROS 2 messages as DDS types (rosidl's IDL, field order and widths).
@final
@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@final
@dataclass
class RosDuration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: int32
    nanosec: uint32


@final
@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@final
@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header
    name: sequence[str]
    position: sequence[float64]
    velocity: sequence[float64]
    effort: sequence[float64]


@final
@dataclass
class Float64(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    data: float64


@final
@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str


@final
@dataclass
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    label: str
    size: uint32
    stride: uint32


@final
@dataclass
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    dim: sequence[MultiArrayDimension]
    data_offset: uint32


@final
@dataclass
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    layout: MultiArrayLayout
    data: sequence[float64]


@final
@dataclass
class JointTrajectoryPoint(IdlStruct, typename="trajectory_msgs::msg::dds_::JointTrajectoryPoint_"):
    positions: sequence[float64]
    velocities: sequence[float64]
    accelerations: sequence[float64]
    effort: sequence[float64]
    time_from_start: RosDuration


@final
@dataclass
class JointTrajectory(IdlStruct, typename="trajectory_msgs::msg::dds_::JointTrajectory_"):
    header: Header
    joint_names: sequence[str]
    points: sequence[JointTrajectoryPoint]


def graph_types(gid_len: int):
    """rmw_dds_common's node-graph messages: Gid is uint8[24] up to Humble, uint8[16] from Iron."""

    @final
    @dataclass
    class Gid(IdlStruct, typename="rmw_dds_common::msg::dds_::Gid_"):
        data: array[uint8, gid_len]

    @final
    @dataclass
    class NodeEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::NodeEntitiesInfo_"):
        node_namespace: str
        node_name: str
        reader_gid_seq: sequence[Gid]
        writer_gid_seq: sequence[Gid]

    @final
    @dataclass
    class ParticipantEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"):
        gid: Gid
        node_entities_info_seq: sequence[NodeEntitiesInfo]

    return ParticipantEntitiesInfo


# rclcpp's QoS: default reliable keep-last 10 volatile; XCDR1 as rmw_cyclonedds writes.
XCDR1 = Policy.DataRepresentation(use_cdrv0_representation=True)
RELIABLE = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.History.KeepLast(10), Policy.Durability.Volatile, XCDR1)
BEST_EFFORT = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(10), Policy.Durability.Volatile, XCDR1)
GRAPH = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.History.KeepLast(1), Policy.Durability.TransientLocal, XCDR1)


def valid(samples):
    """The samples that carry data (not the instance-state notices Cyclone also returns)."""
    return [s for s in samples if not isinstance(s, InvalidSample)]


class Peer:
    """A ROS 2 process on Cyclone: the hand's side (joint states out, every command style in) and
    a `ros2 topic pub`-like user (run-time commands out, their results in)."""

    def __init__(self, domain_id: int, config: str, gid_len: int = 16):
        trace = os.environ.get("HAND_DAEMON_CYCLONE_TRACE")  # a file: Cyclone's discovery trace
        if trace:
            config = config.replace("</Domain>", f"<Tracing><Category>discovery</Category><OutputFile>{trace}</OutputFile></Tracing></Domain>")
        self.domain = Domain(domain_id, config)
        self.dp = DomainParticipant(domain_id)
        t = lambda name, ty: Topic(self.dp, "rt" + name, ty)  # noqa: E731
        self.js_writer = DataWriter(self.dp, t("/joint_states", JointState), qos=RELIABLE)
        self.shadow = [DataReader(self.dp, t(name, Float64), qos=BEST_EFFORT) for name in SHADOW_TOPICS]
        self.forward = DataReader(self.dp, t(FORWARD_TOPIC, Float64MultiArray), qos=BEST_EFFORT)
        self.trajectory = DataReader(self.dp, t(TRAJECTORY_TOPIC, JointTrajectory), qos=BEST_EFFORT)
        self.grasp = DataWriter(self.dp, t("/hand_daemon/grasp", String), qos=RELIABLE)
        self.object = DataWriter(self.dp, t("/hand_daemon/object", Float64MultiArray), qos=RELIABLE)
        self.object_spec = DataWriter(self.dp, t("/hand_daemon/object_spec", String), qos=RELIABLE)
        self.results = DataReader(self.dp, t("/hand_daemon/command_result", String), qos=RELIABLE)
        self.graph = DataReader(self.dp, Topic(self.dp, "ros_discovery_info", graph_types(gid_len)), qos=GRAPH)
        self.last_commands = {}
        self.counts = {"shadow": 0, "forward": 0, "trajectory": 0}
        self.first_command_t: Optional[float] = None
        self.result_lines = []
        self.graph_samples = 0
        self.graph_errors = []
        self.node_names = set()

    def publish_state(self, q: float = 0.0):
        now = time.time()
        stamp = Time(sec=int(now), nanosec=int((now % 1) * 1e9))
        n = len(JOINTS)
        self.js_writer.write(JointState(Header(stamp, ""), JOINTS, [q] * n, [0.0] * n, [0.0] * n))

    def matched(self) -> bool:
        """The daemon's joint-state subscription and at least one command publisher matched."""
        readers = self.js_writer.get_matched_subscriptions()
        writers = sum(len(r.get_matched_publications()) for r in [*self.shadow, self.forward, self.trajectory])
        return len(readers) > 0 and writers > 0

    def take(self):
        """Takes every command and result that arrived."""
        got = False
        for k, r in enumerate(self.shadow):
            for s in valid(r.take(N=100)):
                self.counts["shadow"] += 1
                self.last_commands[ACTUATORS[k]] = s.data
                got = True
        for s in valid(self.forward.take(N=100)):
            self.counts["forward"] += 1
            self.last_commands.update(zip(ACTUATORS, s.data[s.layout.data_offset:]))
            got = True
        for s in valid(self.trajectory.take(N=100)):
            self.counts["trajectory"] += 1
            if s.points:
                self.last_commands.update(zip(s.joint_names, s.points[-1].positions))
            got = True
        if got and self.first_command_t is None:
            self.first_command_t = time.monotonic()
        for s in valid(self.results.take(N=100)):
            self.result_lines.append(s.data)
        try:
            for s in valid(self.graph.take(N=100)):
                self.graph_samples += 1
                for node in s.node_entities_info_seq:
                    self.node_names.add(node.node_namespace.rstrip("/") + "/" + node.node_name)
        except Exception as e:  # a sample this layout cannot decode (another distribution's)
            self.graph_errors.append(repr(e))


class Daemon:
    """`hand-daemon run --hand ros2` as a child, its stderr read on a thread."""

    def __init__(self, binary: str, repo: str, domain_id: int, style: str, duration_s: float):
        self.config = f"/tmp/hand-daemon-interop-{os.getpid()}-{domain_id}.toml"
        with open(self.config, "w") as f:
            f.write(f'[ros2]\ndomain_id = {domain_id}\ncommand_style = "{style}"\n')
        self.proc = subprocess.Popen(
            [binary, "run", "--profile", "configs/object-centric_power-sphere.toml", "--hand", "ros2",
             "--config", self.config, "--duration", str(duration_s), "--json", "--quiet"],
            cwd=repo, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )
        self.started = time.monotonic()
        self.stderr = []
        self._t = threading.Thread(target=lambda: self.stderr.extend(self.proc.stderr), daemon=True)
        self._t.start()

    def finish(self, timeout: float = 30.0) -> dict:
        out, _ = self.proc.communicate(timeout=timeout)
        self._t.join(5)
        os.unlink(self.config)
        summary = json.loads(out) if out.strip() else None
        return {"status": self.proc.returncode, "summary": summary, "stderr": "".join(self.stderr)[-4000:]}


def interop(a) -> dict:
    """One daemon run against the peer: discovery in the given start order, the joint states in,
    the commands of `style` out, run-time commands (good and bad) and their results, the node graph."""
    report = {"distro": a.distro, "order": a.order, "style": a.style}
    daemon = None
    if a.order == "daemon-first":
        # Its head start added: the daemon then runs as long with the peer as in the other
        # order, so the plan below (its last step 4.5 s after matching) ends inside the run.
        daemon = Daemon(a.daemon, a.repo, a.domain, a.style, a.duration + a.head_start)
        time.sleep(a.head_start)
    peer = Peer(a.domain, CONFIGS[a.distro], gid_len=24 if a.graph_distro == "humble" else 16)
    peer_up = time.monotonic()
    if daemon is None:
        time.sleep(a.head_start)
        daemon = Daemon(a.daemon, a.repo, a.domain, a.style, a.duration)
    later = max(peer_up, daemon.started)
    matched_at = None
    sent = []
    end = daemon.started + a.duration + 10.0
    next_state = time.monotonic()
    plan = [
        (1.5, "grasp", "hold"),
        (2.5, "grasp", "start"),
        (3.0, "object_spec", "cube:size=0.1"),  # the wrong primitive for a sphere controller
        (3.5, "grasp", "explode"),  # no such command
        (4.0, "object", [0.03, 0.0, 0.0, 0.08, 0.0, 0.0, 0.0]),  # sphere radius + pose
        (4.5, "bad_state", None),  # a JointState whose arrays disagree in length
    ]
    while daemon.proc.poll() is None and time.monotonic() < end:
        now = time.monotonic()
        if now >= next_state:
            peer.publish_state(0.0)
            next_state += 0.008  # 125 Hz, the Shadow driver's rate
        if matched_at is None and peer.matched():
            matched_at = now
        peer.take()
        if matched_at is not None:
            while plan and now - matched_at >= plan[0][0]:
                _, what, value = plan.pop(0)
                if what == "bad_state":
                    n = len(JOINTS)
                    peer.js_writer.write(JointState(Header(Time(0, 0), ""), JOINTS, [0.0] * (n - 1), [], []))
                elif what == "object":
                    msg = Float64MultiArray(MultiArrayLayout([MultiArrayDimension("object", len(value), 1)], 0), value)
                    peer.object.write(msg)
                else:
                    getattr(peer, what).write(String(value))
                sent.append(f"{what} {value}")
        time.sleep(max(0.0, min(0.002, next_state - time.monotonic())))
    peer.take()
    report["discovery_s"] = None if matched_at is None else matched_at - later
    report["first_command_s"] = None if peer.first_command_t is None else peer.first_command_t - later
    report["counts"] = peer.counts
    report["last_commands"] = peer.last_commands
    report["sent"] = sent
    report["results"] = peer.result_lines
    report["nodes"] = sorted(peer.node_names)
    report["graph_samples"] = peer.graph_samples
    report["graph_errors"] = peer.graph_errors[:5]
    report["daemon"] = daemon.finish()
    return report


def intruder(a) -> dict:
    """A peer on another host (another namespace) that knows only the victim's non-loopback
    address: Cyclone on its own interface with the victim as a unicast peer. It must match none
    of the victim's endpoints (its joint-state writer, its run-time command readers) and receive
    no joint state."""
    config = (f'<CycloneDDS><Domain><General><Interfaces><NetworkInterface address="{a.address}"/>'
              f'</Interfaces></General><Discovery><ParticipantIndex>auto</ParticipantIndex>'
              f'<Peers><Peer address="{a.victim}"/></Peers></Discovery></Domain></CycloneDDS>')
    peer = Peer(a.domain, config)
    # (not matching the peer's own joint-state writer)
    js = DataReader(peer.dp, Topic(peer.dp, "rt/joint_states", JointState), qos=Qos(Policy.IgnoreLocal.Process, base=BEST_EFFORT))
    states = 0
    matched = 0
    end = time.monotonic() + a.duration
    while time.monotonic() < end:
        states += len(valid(js.take(N=100)))
        matched = max(matched, len(js.get_matched_publications()) + len(peer.grasp.get_matched_subscriptions()))
        time.sleep(0.05)
    return {"joint_states": states, "matched_endpoints": matched}


def main():
    p = argparse.ArgumentParser()
    sub = p.add_subparsers(dest="mode", required=True)
    i = sub.add_parser("interop")
    i.add_argument("--daemon", required=True)
    i.add_argument("--repo", required=True)
    i.add_argument("--domain", type=int, required=True)
    i.add_argument("--distro", choices=sorted(CONFIGS), required=True)
    i.add_argument("--graph-distro", choices=sorted(CONFIGS), default="jazzy")
    i.add_argument("--order", choices=["peer-first", "daemon-first"], required=True)
    i.add_argument("--style", choices=["shadow", "forward", "trajectory"], default="shadow")
    i.add_argument("--duration", type=float, default=7.0)
    i.add_argument("--head-start", type=float, default=1.5)
    x = sub.add_parser("intruder")
    x.add_argument("--domain", type=int, required=True)
    x.add_argument("--address", required=True)
    x.add_argument("--victim", required=True)
    x.add_argument("--duration", type=float, default=4.0)
    a = p.parse_args()
    report = interop(a) if a.mode == "interop" else intruder(a)
    json.dump(report, sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
