"""Daemon in the loop: the MuJoCo hand speaks the daemon's DDS topics, and the real
``hand-daemon run --hand ros2`` binary drives it.

The MuJoCo hand is the Shadow hand on DDS through :class:`vmgrasp.DdsHand` (hand-daemon's own
hand-side code, the one ``hand-daemon fake-hand`` runs on): every control tick the protocol's
measured joint state goes out on ``/joint_states`` (24 joints, driver order, by name) and the
command the daemon computed from it comes back (20 actuator targets, any command style, J0 =
J1 + J2) and becomes the actuator targets, exactly where the in-process controller's commands
go (:func:`.protocol.run_trial` is unchanged: :class:`DaemonController` has the controller
interface).

Lock-step, honestly: the daemon runs with ``[loop] trigger = "lock-step"`` (one tick per new
joint state, no tick without one; solver time = ticks × period, independent of the wall
clock), so the MuJoCo run may be faster or slower than real time and the daemon's controller
still sees every state once, on the same tick clock as the in-process one. The stale-state
hold (``[safety] stale_periods``) measures a state's age from its arrival to the tick that
reads it; in lock-step that tick is the state's by construction and the age is not checked,
so the hold cannot fire, however slow the simulation or the machine. (With the daemon's
``joint-states`` trigger instead, a simulation slower than real time would get ticks of the
daemon's own every period and a half, on the previous state, and the solver time would follow
the wall clock: not a lock-step.) Joint states and commands are both reliable QoS here, so
none is lost; each :meth:`DaemonController.step` waits (bounded, ``step_timeout_s``) for the
answer and raises ``TimeoutError`` naming the topics if it does not come.

The start-up: the daemon's first tick puts its virtual hand at the measured posture and moves
it to the pre-shape (``[safety] startup_s``). The protocol starts the MuJoCo hand *at* the
pre-shape, and the daemon config written here sets ``startup_s = 0``, so the start-up is
exactly one tick; :class:`DaemonController` spends that tick (the same measured state, no
physics step) before the protocol's t = 0, and from then on the daemon's tick k is the
protocol's tick k: controller time k × tick_s, same measured state, same controller code.

    python -m vmgrasp.testbed.bench --strategy object-centric --grasp power-sphere \\
        --objects tennis_ball --quick --daemon target/debug/hand-daemon
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import tempfile
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from .model import ACTUATOR_NAMES, JOINT_NAMES, project_root

#: The daemon's command styles (``[ros2] command_style``).
COMMAND_STYLES = ("shadow", "forward", "trajectory", "shadow_effort", "forward_effort")
#: The styles that carry torques (effort profiles, ``[actuation] mode = "effort"``).
EFFORT_STYLES = ("shadow_effort", "forward_effort")


def style_actuation(style: str) -> str:
    """``"effort"`` for an effort command style, else ``"position"``."""
    return "effort" if style in EFFORT_STYLES else "position"


def daemon_config_text(domain_id: int, style: str = "shadow") -> str:
    """A daemon.toml for the daemon in the loop: lock-step ticks, a start-up of one tick,
    reliable joint states, no shared memory, no real-time requests, DDS on loopback in
    ``domain_id`` (0..=232; UDP ports 7400 + 250 · domain). In an effort style the torque
    rate limit is lifted to its maximum (the testbed's motors clamp the torques as the
    daemon's limits do, and the in-process run has no rate limit to compare with); the
    daemon's own default is tested in hand-daemon's tests."""
    if style not in COMMAND_STYLES:
        raise ValueError(f"style must be one of {COMMAND_STYLES}, not {style!r}")
    effort_rate = "effort_rate_nm_s = 10000.0  # the testbed clamps; no rate limit, as in process\n" if style in EFFORT_STYLES else ""
    if not 0 <= int(domain_id) <= 232:
        raise ValueError(f"domain_id must be in 0..=232, not {domain_id}")
    return f"""# hand-daemon run for the MuJoCo testbed (vmgrasp.testbed.daemon)
[loop]
trigger = "lock-step"     # one tick per joint state: the simulation sets the pace
realtime_priority = 0
low_latency = false
precompute = false

[safety]
startup_s = 0.0           # the hand starts at the pre-shape: a one-tick start-up
{effort_rate}
[shm]
enabled = false

[ros2]
domain_id = {int(domain_id)}
loopback_only = true
command_style = "{style}"

[ros2.subscription_qos]   # joint states: reliable, as the testbed publishes them
reliability = "reliable"
depth = 10
"""


def profile_with_object(profile: os.PathLike, object_spec: Optional[str]) -> str:
    """The text of ``profile`` (a grasp profile TOML) with its ``[object]`` table replaced by
    ``object_spec`` (``--object`` syntax, no position: the placement policy places it), as
    ``Profile.with_object`` / ``Controller(profile, object)`` do in process. ``hand-daemon
    run`` has no ``--object``; it gets this text as its profile."""
    text = Path(profile).read_text()
    if object_spec is None:
        return text
    import vmgrasp

    o = vmgrasp.parse_object(object_spec)
    if o.get("position") is not None or o.get("rpy") is not None:
        raise ValueError(f"object_spec with a pose is not supported here: {object_spec!r}")
    lines = [f'shape = "{o["kind"]}"']
    for key in ("radius", "half_length"):
        if key in o:
            lines.append(f"{key} = {float(o[key])!r}")
    if "half_extents" in o:
        lines.append("half_extents = [" + ", ".join(repr(float(v)) for v in o["half_extents"]) + "]")
    out: List[str] = []
    in_object = found = False
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("["):
            in_object = stripped.split("#")[0].strip() == "[object]"
            if in_object:
                found = True
                out.append(line)
                out.extend(lines)
                continue
        if not in_object:
            out.append(line)
    if not found:
        out += ["", "[object]", *lines]
    return "\n".join(out) + "\n"


class DaemonProcess:
    """``hand-daemon run --hand ros2 --profile PROFILE --config <daemon_config_text> --json
    --quiet --no-shm`` as a child process, in its own temporary folder and DDS domain.
    :meth:`stop` sends SIGINT (the daemon holds, flushes, prints its JSON summary and exits
    0) and returns the summary. Use as a context manager: the child is killed if still
    running at the end."""

    def __init__(self, binary: os.PathLike, profile: os.PathLike, *, object_spec: Optional[str] = None, domain_id: int = 0, style: str = "shadow"):
        self.binary = Path(binary)
        if not (self.binary.is_file() and os.access(self.binary, os.X_OK)):
            raise FileNotFoundError(f"no hand-daemon binary at {self.binary} (cargo build -p hand-daemon)")
        self.domain_id = int(domain_id)
        self.style = style
        self._dir = tempfile.TemporaryDirectory(prefix="vmgrasp-daemon-")
        d = Path(self._dir.name)
        self.config_path = d / "daemon.toml"
        self.config_path.write_text(daemon_config_text(self.domain_id, style))
        self.profile_path = d / Path(profile).name
        self.profile_path.write_text(profile_with_object(profile, object_spec))
        self._stdout = open(d / "stdout.json", "w+")
        self._stderr = open(d / "stderr.txt", "w+")
        args = [str(self.binary), "run", "--hand", "ros2", "--profile", str(self.profile_path), "--config", str(self.config_path), "--json", "--quiet", "--no-shm"]
        self.proc = subprocess.Popen(args, cwd=project_root(), stdout=self._stdout, stderr=self._stderr)
        self.summary: Optional[Dict[str, Any]] = None

    def stderr(self) -> str:
        self._stderr.flush()
        self._stderr.seek(0)
        return self._stderr.read()

    def stop(self, timeout_s: float = 20.0) -> Dict[str, Any]:
        """SIGINT, wait, and the daemon's JSON summary; raises RuntimeError (with its stderr) if
        it had exited already or exits non-zero."""
        if self.summary is not None:
            return self.summary
        if self.proc.poll() is not None:
            raise RuntimeError(f"hand-daemon exited early with status {self.proc.returncode}:\n{self.stderr()}")
        self.proc.send_signal(signal.SIGINT)
        try:
            rc = self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise RuntimeError(f"hand-daemon did not stop within {timeout_s} s of SIGINT:\n{self.stderr()}") from None
        self._stdout.flush()
        self._stdout.seek(0)
        out = self._stdout.read()
        if rc != 0:
            raise RuntimeError(f"hand-daemon exited with status {rc}:\n{self.stderr()}")
        try:
            self.summary = json.loads(out)
        except ValueError as e:
            raise RuntimeError(f"hand-daemon's summary is not JSON ({e}):\n{out}\n{self.stderr()}") from None
        return self.summary

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        self._stdout.close()
        self._stderr.close()
        self._dir.cleanup()

    def __enter__(self) -> "DaemonProcess":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class DaemonController:
    """The protocol's controller interface, stepped by the daemon over DDS.

    ``step(t, q, qd)`` publishes the measured state (:meth:`vmgrasp.DdsHand.exchange`) and
    returns the daemon's answer (20 actuator targets, rad). An effort profile's answer is 20
    torques (N·m): :meth:`efforts` returns them (what the protocol gives the motors), and
    ``step`` the measured actuator posture (the testbed keeps position commands only for the
    record in effort mode). ``pre_shape``, ``object``,
    ``tick_s`` and ``natural_duration`` come from ``local``, the same profile's controller
    built in process (only read, never stepped), so the protocol places the hand and the
    object as it does for the in-process run. The first step also spends the daemon's
    one-tick start-up (see the module docs): its answer is kept in ``startup_command``.

    Records ``ticks`` (states answered after the start-up) and, with ``record``, every
    command in ``commands`` (n × 20). ``step_timeout_s`` bounds the wait for each answer;
    the first waits up to ``discovery_timeout_s`` for DDS discovery to find the daemon (a
    state published before that would be lost). The joint state carries positions and
    velocities; efforts are zeros (the daemon does not read them)."""

    def __init__(self, hand, local, *, step_timeout_s: float = 10.0, discovery_timeout_s: float = 30.0, record: bool = False):
        self.hand = hand
        self.local = local
        self.joint_names = tuple(JOINT_NAMES)
        self.actuator_names = tuple(ACTUATOR_NAMES)
        if tuple(hand.joint_names) != self.joint_names or tuple(hand.actuator_names) != self.actuator_names:
            raise ValueError("DdsHand's joint or actuator names differ from the testbed's")
        self.kind = f"daemon ({getattr(local, 'kind', type(local).__name__)})"
        #: ``"position"`` or ``"effort"``: the profile's ``[actuation] mode``.
        self.actuation = str(getattr(local, "actuation", "position"))
        self._efforts = np.zeros(20)
        self.tick_s = float(local.tick_s)
        self.natural_duration = float(getattr(local, "natural_duration", 2.5))
        self.step_timeout_s = float(step_timeout_s)
        self.discovery_timeout_s = float(discovery_timeout_s)
        self.ticks = 0
        #: The daemon's start-up answer and the state it answered (the protocol's first).
        self.startup_command: Optional[np.ndarray] = None
        self.initial_q: Optional[np.ndarray] = None
        self.record = record
        self._commands: List[np.ndarray] = []
        #: Set by :func:`run_daemon_trial` at the end: ``DdsHand.commands_received`` and
        #: ``DdsHand.published``.
        self.hand_counts: Dict[str, int] = {}
        self.hand_published = 0

    @property
    def pre_shape(self) -> np.ndarray:
        return np.asarray(self.local.pre_shape, dtype=float)

    @property
    def object(self):
        return getattr(self.local, "object", None)

    @property
    def commands(self) -> np.ndarray:
        return np.asarray(self._commands).reshape(-1, 20)

    def step(self, t: float, q_measured: Sequence[float], qd_measured: Optional[Sequence[float]] = None) -> np.ndarray:
        q = np.ascontiguousarray(q_measured, dtype=np.float64)
        qd = np.zeros(24) if qd_measured is None else np.ascontiguousarray(qd_measured, dtype=np.float64)
        if not math.isclose(float(t), self.ticks * self.tick_s, rel_tol=0.0, abs_tol=1e-6):
            raise ValueError(f"lock-step: step({t}) is not tick {self.ticks} ({self.ticks * self.tick_s} s): call it once per tick")
        if self.startup_command is None:
            self.initial_q = q.copy()
            self.hand.wait_for_daemon(self.discovery_timeout_s)
            self.startup_command = np.array(self.hand.exchange(q, qd, timeout_s=self.step_timeout_s))
        cmd = np.array(self.hand.exchange(q, qd, timeout_s=self.step_timeout_s))
        self.ticks += 1
        if self.record:
            self._commands.append(cmd)
        if self.actuation == "effort":
            from .controllers import commands_from_posture

            self._efforts = cmd
            return commands_from_posture(q)
        return cmd

    def efforts(self) -> np.ndarray:
        """Effort mode: the daemon's last answer, 20 torques (N·m, actuator order)."""
        return self._efforts.copy()


def run_daemon_trial(binary: os.PathLike, profile: os.PathLike, obj, cfg=None, options=None, *, object_spec: Optional[str] = None, domain_id: int = 0, style: Optional[str] = None, record: bool = False, step_timeout_s: float = 10.0, **trial_kw):
    """One protocol run (:func:`.protocol.run_trial`) with ``hand-daemon run --hand ros2``
    (``binary``, ``profile``, ``object_spec`` as the told object) as the controller, in DDS
    domain ``domain_id``, commands in ``style`` (default ``shadow``, or ``shadow_effort`` for
    an effort profile; the style must carry what the profile commands). Returns (TrialResult,
    DaemonController, the daemon's JSON summary)."""
    import vmgrasp

    from .controllers import vmgrasp_controller
    from .protocol import run_trial

    local = vmgrasp_controller(str(profile), object_spec)
    actuation = str(getattr(local, "actuation", "position"))
    if style is None:
        style = "shadow_effort" if actuation == "effort" else "shadow"
    if style_actuation(style) != actuation:
        raise ValueError(f"command style {style!r} sends {style_actuation(style)} commands; the profile {profile} commands by {actuation} ([actuation] mode)")
    with DaemonProcess(binary, profile, object_spec=object_spec, domain_id=domain_id, style=style) as daemon:
        with vmgrasp.DdsHand(domain_id, styles=[style]) as hand:
            controller = DaemonController(hand, local, step_timeout_s=step_timeout_s, record=record)
            try:
                result = run_trial(controller, obj, cfg, options, **trial_kw)
            except Exception as e:
                if daemon.proc.poll() is not None:
                    raise RuntimeError(f"{e}\nhand-daemon exited with status {daemon.proc.returncode}:\n{daemon.stderr()}") from e
                raise
            controller.hand_counts = dict(hand.commands_received)
            controller.hand_published = int(hand.published)
            summary = daemon.stop()
    return result, controller, summary
