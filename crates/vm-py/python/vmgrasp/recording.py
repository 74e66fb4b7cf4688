"""Reading hand-daemon's MCAP recordings (``hand-daemon run --record FILE.mcap``) into numpy.

:func:`read_recording` returns a :class:`Recording`: the per-tick state records, the joint states
as received, the commands and virtual joint states as sent, each as numpy arrays over messages
in file order, plus the joint and actuator names, the recorded profile and daemon configuration
(attachments ``profile.toml``, ``daemon.toml``) and the metadata (``hand_daemon``,
``hand_daemon_end``). Layout of a recording: README "Recording and replay (MCAP)".

Pure Python on the ``mcap`` (1.6) and ``mcap-ros2-support`` (0.6) packages: the MCAP records
are walked here (bounded by the file size; chunk CRCs checked), joint states and commands are
decoded with ``mcap_ros2`` from the ``ros2msg`` schemas in the file, and the state records --
whose CDR payload is the ``#[repr(C)]`` layout -- with the numpy dtype of
:class:`vmgrasp.state.StateRecord`, after checking the file's schema field for field.

``log_time_ns`` arrays are the files' MCAP log times: ROS time (ns since 1970, wall clock), as
ROS 2 tools and Foxglove show them. ``time`` arrays and the state records' ``clock_s`` and
``measured_stamp_s`` are the daemon's monotonic clock (s since the daemon started):
``time = (log_time_ns - ros_time_offset_ns) * 1e-9`` with the offset of metadata
``ros_time_offset_ns`` (:attr:`Recording.ros_time_offset_ns`; 0 in format-1 files, whose log
times were the monotonic clock). Units: s, rad, rad/s, J.
"""

from __future__ import annotations

import ctypes
import io
import os
import pathlib
import struct
import zlib
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np

from ._core import VmGraspError
from .state import N_ACTUATORS, N_JOINTS, STATE_RECORD_SIZE, STATE_RECORD_VERSION, StateRecord, state_record_dtype

__all__ = [
    "Commands",
    "JointStates",
    "Recording",
    "RecordingError",
    "StateRecords",
    "read_recording",
]

PathLike = Union[str, "os.PathLike[str]"]

JOINT_STATE = "sensor_msgs/msg/JointState"
FLOAT64_MULTI_ARRAY = "std_msgs/msg/Float64MultiArray"
STATE_RECORD = "hand_daemon_msgs/msg/StateRecord"
COMMANDS_TOPIC = "/hand_daemon/commands"
STATE_RECORD_TOPIC = "/hand_daemon/state_record"
PROFILE_ATTACHMENT = "profile.toml"
CONFIG_ATTACHMENT = "daemon.toml"
START_METADATA = "hand_daemon"
END_METADATA = "hand_daemon_end"

_MAGIC = b"\x89MCAP0\r\n"
# MCAP opcodes.
_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
_MESSAGE_INDEX, _ATTACHMENT, _METADATA, _DATA_END = 0x07, 0x09, 0x0C, 0x0F
# The largest chunk decompressed (the daemon writes ~64 KiB chunks).
_MAX_CHUNK = 256 << 20


class RecordingError(VmGraspError):
    """A recording cannot be read: missing file, not MCAP, truncated or corrupt (see
    ``recover=True``), not a hand-daemon recording, a missing channel, an unexpected schema, a
    message that does not decode. ``str(e)`` is ``"<file>: <problem>"``; a ``VmGraspError``
    (a ``ValueError``).

    Attributes:
        file: the recording's path.
        problem: what is wrong (naming the channel, schema, key or attachment where it applies).
    """

    def __init__(self, file: PathLike, problem: str) -> None:
        super().__init__(f"{os.fspath(file)}: {problem}")
        self.file = pathlib.Path(file)
        self.problem = problem


@dataclass
class StateRecords:
    """The per-tick state records (topic ``/hand_daemon/state_record``), one row per tick in
    file order; the fields of :class:`vmgrasp.state.StateRecord` as arrays (N = ticks).

    Attributes:
        version: (N,) uint32 layout version (1).
        phase: (N,) uint32: 0 waiting, 1 start-up, 2 running, 3 releasing, 4 idle.
        seq: (N,) uint64 record counter 1, 2, ...
        tick: (N,) uint64 tick number n.
        time_s: (N,) solver time n x period (s).
        clock_s: (N,) the daemon's monotonic clock at the tick (s).
        measured_version: (N,) uint64 version of the joint state the tick read (0 = none);
            :attr:`JointStates.version` of the row that has it.
        measured_stamp_s: (N,) its reception time (s, monotonic clock).
        measured_q: (N, 24) its joint positions (rad).
        measured_qd: (N, 24) its joint velocities (rad/s).
        virtual_q: (N, 24) the virtual hand's joint positions after the tick (rad).
        commands: (N, 20) actuator commands after the safety filter (rad).
        faults: (N,) uint32 fault bits.
        published: (N,) uint32: 1 if the tick sent commands.
        energy_j: (N,) total energy of the virtual mechanism (J).
        period_s: (N,) measured loop period ending at the tick (s).
        exec_s: (N,) execution time of the previous tick (s).
        input_faults: (N, 4) uint64 joint-state messages dropped so far (non-finite, missing
            joint, unknown joint, malformed).
    """

    version: np.ndarray
    phase: np.ndarray
    seq: np.ndarray
    tick: np.ndarray
    time_s: np.ndarray
    clock_s: np.ndarray
    measured_version: np.ndarray
    measured_stamp_s: np.ndarray
    measured_q: np.ndarray
    measured_qd: np.ndarray
    virtual_q: np.ndarray
    commands: np.ndarray
    faults: np.ndarray
    published: np.ndarray
    energy_j: np.ndarray
    period_s: np.ndarray
    exec_s: np.ndarray
    input_faults: np.ndarray

    @classmethod
    def from_structured(cls, array: np.ndarray) -> "StateRecords":
        """From a structured array of :func:`vmgrasp.state.state_record_dtype` (copies each
        field into a native-endian contiguous array)."""
        native = state_record_dtype("=")
        return cls(**{name: np.ascontiguousarray(array[name]).astype(native[name].base, copy=False)
                      for name in StateRecord.field_names()})

    def __len__(self) -> int:
        return len(self.seq)

    def record(self, i: int) -> StateRecord:
        """Row ``i`` as a :class:`vmgrasp.state.StateRecord` (the shared-memory type)."""
        r = StateRecord()
        for name in StateRecord.field_names():
            v = getattr(self, name)[i]
            if isinstance(v, np.ndarray):
                getattr(r, name)[:] = v.tolist()
            else:
                setattr(r, name, v.item())
        return r


@dataclass
class JointStates:
    """Joint-state messages (``sensor_msgs/msg/JointState``), one row per message in file order
    (M messages); the 24 joints in :attr:`Recording.joint_names` order.

    For ``/joint_states``: every joint state the daemon received, as mapped, at its reception
    time; ``sequence`` is its version (:attr:`StateRecords.measured_version`). For
    ``/hand_daemon/virtual_joint_states``: the virtual hand of each output sent, at its send
    time; ``sequence`` is the output's ``seq`` (:attr:`Commands.seq`), no velocities.

    Attributes:
        time: (M,) reception/send time on the daemon's monotonic clock (s;
            ``(log_time_ns - ros_time_offset_ns) * 1e-9``, the daemon's clock reading).
        log_time_ns: (M,) uint64 ``log_time`` (ROS time, ns since 1970; = the header stamp).
        sequence: (M,) uint64 MCAP sequence (see above).
        position: (M, 24) joint positions (rad).
        velocity: (M, 24) joint velocities (rad/s); 0 where the message had none.
        has_velocity: (M,) bool: whether the message had velocities.
    """

    time: np.ndarray
    log_time_ns: np.ndarray
    sequence: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    has_velocity: np.ndarray

    @property
    def version(self) -> np.ndarray:
        """(M,) the joint state's version (``/joint_states``): :attr:`sequence`."""
        return self.sequence

    @property
    def seq(self) -> np.ndarray:
        """(M,) the output's seq (virtual joint states): :attr:`sequence`."""
        return self.sequence

    def __len__(self) -> int:
        return len(self.sequence)


@dataclass
class Commands:
    """The outputs sent to the hand (``/hand_daemon/commands``, ``std_msgs/msg/Float64MultiArray``),
    one row per message in file order (K messages).

    Attributes:
        time: (K,) send time (s, monotonic clock; ``(log_time_ns - ros_time_offset_ns) * 1e-9``).
        log_time_ns: (K,) uint64 send time (ROS time, ns since 1970).
        seq: (K,) uint64 the output's seq (MCAP sequence).
        commands: (K, 20) actuator commands (rad), :attr:`Recording.actuator_names` order.
    """

    time: np.ndarray
    log_time_ns: np.ndarray
    seq: np.ndarray
    commands: np.ndarray

    def __len__(self) -> int:
        return len(self.seq)


@dataclass
class Recording:
    """A hand-daemon recording read by :func:`read_recording`.

    Attributes:
        path: the file.
        records: the per-tick state records (:class:`StateRecords`).
        joint_states: the measured joint states as received (:class:`JointStates`).
        commands: the commands as sent (:class:`Commands`).
        virtual_joint_states: the virtual hand of each output sent (:class:`JointStates`).
        joint_names: the 24 joint names (metadata ``joint_names``).
        actuator_names: the 20 actuator names (metadata ``actuator_names``).
        profile_text: the profile's TOML text (attachment ``profile.toml``, CRC-checked).
        config_text: the effective daemon configuration, TOML (attachment ``daemon.toml``).
        metadata: metadata records by name: ``hand_daemon`` (versions, controller, loop
            settings, topics, names, CRC-32 of the attachments) and, after a clean end,
            ``hand_daemon_end`` (dropped records, run-time commands applied); values are strings.
        attachments: every attachment's bytes by name.
        topics: the channels' topics, sorted.
        library: the MCAP header's library (``hand-daemon <version>``).
        truncated: why the file ends early (read with ``recover=True``), else ``None``.
        ros_time_offset_ns: ROS time (ns) = the daemon's monotonic clock (ns) + this (metadata
            ``ros_time_offset_ns``; 0 for a format-1 file).
    """

    path: pathlib.Path
    records: StateRecords
    joint_states: JointStates
    commands: Commands
    virtual_joint_states: JointStates
    joint_names: List[str]
    actuator_names: List[str]
    profile_text: str
    config_text: str
    metadata: Dict[str, Dict[str, str]]
    attachments: Dict[str, bytes] = field(repr=False)
    topics: List[str]
    library: str
    truncated: Optional[str] = None
    ros_time_offset_ns: int = 0

    @property
    def start_metadata(self) -> Dict[str, str]:
        """The ``hand_daemon`` metadata record."""
        return self.metadata[START_METADATA]

    @property
    def end_metadata(self) -> Optional[Dict[str, str]]:
        """The ``hand_daemon_end`` metadata record (``None`` if the run did not end cleanly)."""
        return self.metadata.get(END_METADATA)

    @property
    def controller(self) -> str:
        """E.g. ``"object-centric power-sphere"``."""
        return self.start_metadata.get("controller", "")

    @property
    def rate_hz(self) -> float:
        """Control ticks per second."""
        return float(self.start_metadata["rate_hz"])

    @property
    def tick_s(self) -> float:
        """Control period (s)."""
        return 1.0 / self.rate_hz

    def final_commands(self) -> Dict[str, float]:
        """The last command message sent, by actuator name (rad); empty if none was sent."""
        if len(self.commands) == 0:
            return {}
        return dict(zip(self.actuator_names, self.commands.commands[-1].tolist()))


def read_recording(path: PathLike, recover: bool = False) -> Recording:
    """Reads a recording of ``hand-daemon run --record FILE.mcap`` into numpy arrays.

    Args:
        path: the MCAP file.
        recover: for a file cut off mid-write (e.g. the daemon was SIGKILLed) or corrupt
            further on: read everything up to the last complete chunk and say why it ends in
            :attr:`Recording.truncated`, as the Rust reader's ``Recording::read_recovering``;
            by default such a file is an error.

    Returns:
        A :class:`Recording`.

    Raises:
        RecordingError: (``"<file>: <problem>"``) the file is missing or unreadable, not MCAP,
            truncated or corrupt (without ``recover``), not a ROS 2 profile hand-daemon
            recording (no ``hand_daemon`` metadata), lacks one of the four channels, has an
            unexpected schema or encoding on one, another ``StateRecord`` layout version, a
            message that does not decode, or an attachment missing or altered (CRC-32).
    """
    return _Reader(pathlib.Path(os.fspath(path))).read(recover)


def _expected_state_record_fields() -> List[Tuple[str, str]]:
    """(ros2msg type, name) of each field of the StateRecord layout."""
    def ros(t: Any) -> str:
        if issubclass(t, ctypes.Array):
            return f"{ros(t._type_)}[{t._length_}]"
        if t._type_ == "d":
            return "float64"
        return f"uint{8 * ctypes.sizeof(t)}"
    return [(ros(t), name) for name, t in StateRecord._fields_]


def _msg_fields(text: str) -> List[Tuple[str, str]]:
    """(type, name) of each field line of a ros2msg definition's top-level message."""
    out = []
    for line in text.splitlines():
        if line.startswith("=" * 10):
            break
        line = line.split("#", 1)[0].strip()
        if line:
            parts = line.split()
            out.append((parts[0], parts[1] if len(parts) > 1 else ""))
    return out


class _Truncated(Exception):
    pass


def _mcap() -> Tuple[Any, ...]:
    try:
        from mcap.data_stream import ReadDataStream
        from mcap.records import Attachment, Channel, Chunk, Footer, Header, Message, Metadata, Schema
    except ImportError as e:
        raise ImportError(
            f"vmgrasp.read_recording needs the Python packages mcap and mcap-ros2-support "
            f"(pip install 'mcap>=1.1' 'mcap-ros2-support>=0.5', or vmgrasp[recording]): {e}"
        ) from e
    return ReadDataStream, Attachment, Channel, Chunk, Footer, Header, Message, Metadata, Schema


class _Reader:
    def __init__(self, path: pathlib.Path) -> None:
        self.path = path
        self.schemas: Dict[int, Any] = {}
        self.channels: Dict[int, Tuple[str, str]] = {}  # id -> (kind, topic)
        self.decoders: Dict[int, Any] = {}
        self.metadata: Dict[str, Dict[str, str]] = {}
        self.attachments: Dict[str, bytes] = {}
        self.library = ""
        self.header = False
        self.footer = False
        #: The last chunk's messages: (channel id, log time, offset in its records), file order.
        self.chunk_messages: List[Tuple[int, int, int]] = []
        self.data_end = False
        self.js: List[Tuple[int, int, Any]] = []
        self.vjs: List[Tuple[int, int, Any]] = []
        self.cmds: List[Tuple[int, int, Any]] = []
        self.recs: List[bytes] = []
        self.rec_seqs: List[int] = []

    def error(self, problem: str) -> RecordingError:
        return RecordingError(self.path, problem)

    # -- the MCAP walk ---------------------------------------------------------------------
    def read(self, recover: bool) -> Recording:
        try:
            data = self.path.read_bytes()
        except FileNotFoundError:
            raise self.error("cannot read: no such file") from None
        except OSError as e:
            raise self.error(f"cannot read: {e.strerror or e}") from None
        if len(data) < 8 or data[:8] != _MAGIC:
            raise self.error("not an MCAP file (no MCAP magic at the start)")
        truncated: Optional[str] = None
        try:
            self.walk(data, 8, len(data), top=True)
        except _Truncated as e:
            truncated = str(e)
        if not self.header:
            raise self.error("no MCAP header record")
        if truncated is None and not self.footer:
            truncated = "no footer (the file ends before the end of the recording)"
        if truncated is not None and not recover:
            raise self.error(
                f"truncated or corrupt MCAP: {truncated} ({len(self.recs)} state records readable "
                "before it; read_recording(path, recover=True) reads them)"
            )
        return self.build(truncated)

    def walk(self, data: bytes, pos: int, end: int, top: bool) -> None:
        ReadDataStream, Attachment, Channel, Chunk, Footer, Header, Message, Metadata, Schema = _mcap()
        where = "" if top else "inside a chunk: "
        while pos < end:
            if pos + 9 > end:
                raise _Truncated(f"{where}record at byte {pos} cut off ({end - pos} bytes left)")
            opcode = data[pos]
            (length,) = struct.unpack_from("<Q", data, pos + 1)
            body_start = pos + 9
            if length > end - body_start:
                raise _Truncated(
                    f"{where}record at byte {pos} (opcode {opcode:#04x}) cut off: {length} bytes, "
                    f"{end - body_start} left"
                )
            body = data[body_start:body_start + length]
            pos = body_start + length
            stream = ReadDataStream(io.BytesIO(body))
            try:
                if opcode == _HEADER:
                    header = Header.read(stream)
                    self.header = True
                    self.library = header.library
                    if header.profile != "ros2":
                        raise self.error(f"header profile is '{header.profile}', expected 'ros2'")
                elif opcode == _SCHEMA:
                    schema = Schema.read(stream)
                    self.schemas[schema.id] = schema
                elif opcode == _CHANNEL:
                    self.channel(Channel.read(stream))
                elif opcode == _MESSAGE:
                    self.message(Message.read(stream, length))
                elif opcode == _CHUNK:
                    self.chunk(Chunk.read(stream), data_offset=body_start)
                elif opcode == _ATTACHMENT:
                    if length >= 4 and body[-4:] != b"\0\0\0\0":
                        (crc,) = struct.unpack("<I", body[-4:])
                        if zlib.crc32(body[:-4]) != crc:
                            raise _Truncated(f"{where}corrupt attachment at byte {body_start - 9}: CRC mismatch")
                    a = Attachment.read(stream)
                    self.attachments[a.name] = a.data
                elif opcode == _METADATA:
                    m = Metadata.read(stream)
                    self.metadata[m.name] = dict(m.metadata)
                elif opcode == _MESSAGE_INDEX:
                    self.message_index(body)
                elif opcode == _DATA_END:
                    self.data_end = True
                    (saved,) = struct.unpack_from("<I", body)
                    computed = zlib.crc32(data[: body_start - 9])
                    if saved != 0 and computed != saved:
                        raise _Truncated(
                            f"data section CRC mismatch (saved {saved:08x}, computed {computed:08x}): a record "
                            "outside the chunks (a message index, metadata, a chunk header) is corrupt"
                        )
                elif opcode == _FOOTER:
                    footer = Footer.read(stream)
                    if not self.data_end:
                        raise _Truncated("corrupt data end: no data end record before the footer")
                    self.summary(data, footer, body_start - 9)
                    if data[pos:] != _MAGIC:
                        raise _Truncated("corrupt end: the footer is not followed by the MCAP magic")
                    self.footer = True
                    return
            except (RecordingError, _Truncated):
                raise
            except Exception as e:  # a body that does not parse: struct, EOF, UTF-8 errors
                raise _Truncated(f"{where}corrupt record at byte {body_start - 9} (opcode {opcode:#04x}): {e!r}") from None

    def chunk(self, chunk: Any, data_offset: int) -> None:
        if chunk.uncompressed_size > _MAX_CHUNK:
            raise _Truncated(f"corrupt chunk: uncompressed size {chunk.uncompressed_size} bytes")
        if chunk.compression == "zstd":
            import zstandard

            try:
                inner = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
            except zstandard.ZstdError as e:
                raise _Truncated(f"corrupt zstd chunk at byte {data_offset - 9}: {e}") from None
        elif chunk.compression == "":
            inner = bytes(chunk.data)
        else:
            raise _Truncated(f"chunk compression '{chunk.compression}' is not supported (hand-daemon writes zstd)")
        if len(inner) != chunk.uncompressed_size:
            raise _Truncated(
                f"corrupt chunk at byte {data_offset - 9}: {len(inner)} bytes decompressed, header says "
                f"{chunk.uncompressed_size}"
            )
        if chunk.uncompressed_crc != 0 and zlib.crc32(inner) != chunk.uncompressed_crc:
            raise _Truncated(f"corrupt chunk at byte {data_offset - 9}: CRC mismatch")
        self.list_chunk_messages(inner, chunk, data_offset)
        self.walk(inner, 0, len(inner), top=False)

    # The chunks' CRCs cover their records only: what else a changed byte can hit is checked
    # here (as the Rust reader does): the chunk's time bounds, the message indexes, the data
    # section's CRC (data end record) and the summary's (footer).
    def list_chunk_messages(self, inner: bytes, chunk: Any, data_offset: int) -> None:
        """Lists the chunk's messages and checks its time bounds against them (the earliest
        and the latest log time; zero without messages)."""
        self.chunk_messages = []
        pos = 0
        while pos + 9 <= len(inner):
            (length,) = struct.unpack_from("<Q", inner, pos + 1)
            if inner[pos] == _MESSAGE and length >= 14 and pos + 9 + length <= len(inner):
                channel, _, log_time = struct.unpack_from("<HIQ", inner, pos + 9)
                self.chunk_messages.append((channel, log_time, pos))
            pos += 9 + length
        times = [t for _, t, _ in self.chunk_messages]
        bounds = (min(times), max(times)) if times else (0, 0)
        if bounds != (chunk.message_start_time, chunk.message_end_time):
            raise _Truncated(
                f"corrupt chunk at byte {data_offset - 9}: its time bounds [{chunk.message_start_time}, "
                f"{chunk.message_end_time}] ns are not its messages' [{bounds[0]}, {bounds[1]}] ns"
            )

    def message_index(self, body: bytes) -> None:
        """A message index lists, in order, the (log time, offset) of every message of its
        channel in the chunk before it."""
        (channel,) = struct.unpack_from("<H", body)
        (n_bytes,) = struct.unpack_from("<I", body, 2)
        if n_bytes % 16 or 6 + n_bytes != len(body):
            raise _Truncated(f"corrupt message index of channel {channel}: {n_bytes} bytes of entries")
        listed = [struct.unpack_from("<QQ", body, 6 + 16 * i) for i in range(n_bytes // 16)]
        if listed != [(t, o) for c, t, o in self.chunk_messages if c == channel]:
            raise _Truncated(f"corrupt message index of channel {channel} after a chunk: it does not list that chunk's messages")

    def summary(self, data: bytes, footer: Any, at: int) -> None:
        """The footer's CRC: of the summary section and the footer up to the CRC."""
        if footer.summary_crc == 0:
            return
        start = footer.summary_start or at
        if start > at:
            raise _Truncated(f"corrupt footer: summary start {footer.summary_start} is past the footer")
        computed = zlib.crc32(data[start : at + 25])
        if computed != footer.summary_crc:
            raise _Truncated(
                f"summary section CRC mismatch (saved {footer.summary_crc:08x}, computed {computed:08x}): an "
                "index or statistics record is corrupt"
            )

    # -- records ---------------------------------------------------------------------------
    def start(self, key: str, default: str) -> str:
        return self.metadata.get(START_METADATA, {}).get(key, default)

    def channel(self, c: Any) -> None:
        js_topic = self.start("joint_states_topic", "/joint_states")
        vjs_topic = self.start("virtual_joint_states_topic", "/hand_daemon/virtual_joint_states")
        if c.topic == js_topic:
            kind, expected = "js", JOINT_STATE
        elif c.topic == vjs_topic:
            kind, expected = "vjs", JOINT_STATE
        elif c.topic == COMMANDS_TOPIC:
            kind, expected = "cmd", FLOAT64_MULTI_ARRAY
        elif c.topic == STATE_RECORD_TOPIC:
            kind, expected = "rec", STATE_RECORD
        else:
            kind, expected = "other", ""
        if kind != "other":
            schema = self.schemas.get(c.schema_id)
            name = schema.name if schema is not None else ""
            if name != expected:
                raise self.error(f"channel {c.topic}: unexpected schema '{name}' (expected '{expected}')")
            if schema.encoding != "ros2msg" or c.message_encoding != "cdr":
                raise self.error(
                    f"channel {c.topic}: schema encoding '{schema.encoding}' / message encoding "
                    f"'{c.message_encoding}' (expected 'ros2msg' / 'cdr')"
                )
            text = schema.data.decode("utf-8", "replace")
            if kind == "rec":
                got, want = _msg_fields(text), _expected_state_record_fields()
                if got != want:
                    diff = next((i for i, (a, b) in enumerate(zip(got, want)) if a != b), min(len(got), len(want)))
                    show = lambda fs: " ".join(fs[diff]) if diff < len(fs) else "(end)"  # noqa: E731
                    raise self.error(
                        f"channel {c.topic}: schema {STATE_RECORD} is not StateRecord layout version "
                        f"{STATE_RECORD_VERSION}: field {diff} is '{show(got)}', expected '{show(want)}'"
                    )
            else:
                from mcap_ros2.decoder import DecoderFactory

                try:
                    self.decoders[c.id] = DecoderFactory().decoder_for("cdr", schema)
                except Exception as e:
                    raise self.error(f"channel {c.topic}: schema {name} does not parse: {e}") from None
        self.channels[c.id] = (kind, c.topic)

    def message(self, m: Any) -> None:
        entry = self.channels.get(m.channel_id)
        if entry is None:
            raise self.error(f"a message on unknown channel id {m.channel_id}")
        kind, topic = entry
        if kind == "other":
            return
        if kind == "rec":
            d = m.data
            if len(d) != 4 + STATE_RECORD_SIZE or d[0] != 0 or d[1] not in (0, 1):
                raise self.error(
                    f"channel {topic}: message {m.sequence}: {len(d)} bytes with CDR header {bytes(d[:4]).hex()}, "
                    f"expected {4 + STATE_RECORD_SIZE} bytes with 00010000 (a StateRecord)"
                )
            self.recs.append(bytes(d))
            self.rec_seqs.append(m.sequence)
            return
        try:
            msg = self.decoders[m.channel_id](m.data)
        except Exception as e:
            raise self.error(f"channel {topic}: message {m.sequence}: CDR: {e!r}") from None
        (self.js if kind == "js" else self.vjs if kind == "vjs" else self.cmds).append((m.sequence, m.log_time, msg))

    # -- the arrays ------------------------------------------------------------------------
    def build(self, truncated: Optional[str]) -> Recording:
        if START_METADATA not in self.metadata:
            raise self.error(f"no metadata record '{START_METADATA}' (not a hand-daemon recording?)")
        start = self.metadata[START_METADATA]
        topics = sorted(t for _, t in self.channels.values())
        for topic in (
            self.start("joint_states_topic", "/joint_states"),
            COMMANDS_TOPIC,
            self.start("virtual_joint_states_topic", "/hand_daemon/virtual_joint_states"),
            STATE_RECORD_TOPIC,
        ):
            if topic not in topics:
                raise self.error(f"missing channel {topic}")
        v = start.get("state_record_version")
        if v is None:
            raise self.error(f"metadata {START_METADATA}: no key state_record_version")
        if v != str(STATE_RECORD_VERSION):
            raise self.error(f"metadata {START_METADATA}: state_record_version {v}, this reader reads {STATE_RECORD_VERSION}")
        for key in ("joint_names", "actuator_names"):
            if key not in start:
                raise self.error(f"metadata {START_METADATA}: no key {key}")
        joint_names = start["joint_names"].split(",")
        actuator_names = start["actuator_names"].split(",")
        if len(joint_names) != N_JOINTS:
            raise self.error(f"metadata {START_METADATA}: {len(joint_names)} joint names, expected {N_JOINTS}")
        if len(actuator_names) != N_ACTUATORS:
            raise self.error(f"metadata {START_METADATA}: {len(actuator_names)} actuator names, expected {N_ACTUATORS}")
        offset = self.ros_time_offset(start)
        texts = {}
        for name, key in ((PROFILE_ATTACHMENT, "profile_crc32"), (CONFIG_ATTACHMENT, "config_crc32")):
            if name not in self.attachments:
                raise self.error(f"no attachment {name}")
            data = self.attachments[name]
            got = f"{zlib.crc32(data):08x}"
            if key in start and start[key] != got:
                raise self.error(
                    f"attachment {name}: CRC-32 {got} does not match {start[key]} in metadata "
                    f"{START_METADATA}.{key} (altered after recording?)"
                )
            try:
                texts[name] = data.decode("utf-8")
            except UnicodeDecodeError as e:
                raise self.error(f"attachment {name}: not UTF-8: {e}") from None
        return Recording(
            path=self.path,
            records=self.state_records(),
            joint_states=self.joint_states(self.js, self.start("joint_states_topic", "/joint_states"), joint_names, offset),
            commands=self.commands(actuator_names, offset),
            virtual_joint_states=self.joint_states(
                self.vjs, self.start("virtual_joint_states_topic", "/hand_daemon/virtual_joint_states"), joint_names, offset
            ),
            joint_names=joint_names,
            actuator_names=actuator_names,
            profile_text=texts[PROFILE_ATTACHMENT],
            config_text=texts[CONFIG_ATTACHMENT],
            metadata=self.metadata,
            attachments=self.attachments,
            topics=topics,
            library=self.library,
            truncated=truncated,
            ros_time_offset_ns=offset,
        )

    def ros_time_offset(self, start: Dict[str, str]) -> int:
        """Format 2: metadata ``ros_time_offset_ns``; format 1 logged the monotonic clock."""
        version = start.get("format_version")
        if version is None:
            raise self.error(f"metadata {START_METADATA}: no key format_version")
        if version == "1":
            return 0
        if version != "2":
            raise self.error(f"metadata {START_METADATA}: format_version {version}, this reader reads 1 and 2")
        v = start.get("ros_time_offset_ns")
        if v is None:
            raise self.error(f"metadata {START_METADATA}: no key ros_time_offset_ns")
        if not v.isdigit():
            raise self.error(
                f"metadata {START_METADATA}: ros_time_offset_ns '{v}' is not a whole number of nanoseconds"
            )
        return int(v)

    def state_records(self) -> StateRecords:
        n = len(self.recs)
        le = state_record_dtype("<")
        array = np.empty(n, dtype=le)
        if n:
            big = [i for i, d in enumerate(self.recs) if d[1] == 0]
            array[:] = np.frombuffer(b"".join(d[4:] for d in self.recs), dtype=le)
            for i in big:
                array[i] = np.frombuffer(self.recs[i][4:], dtype=state_record_dtype(">"))[0]
        bad = np.flatnonzero(array["version"] != STATE_RECORD_VERSION)
        if bad.size:
            i = int(bad[0])
            raise self.error(
                f"channel {STATE_RECORD_TOPIC}: message {self.rec_seqs[i]}: StateRecord layout version "
                f"{int(array['version'][i])}, this reader reads {STATE_RECORD_VERSION}"
            )
        return StateRecords.from_structured(array)

    def joint_states(self, msgs: List[Tuple[int, int, Any]], topic: str, names: List[str], offset: int) -> JointStates:
        n, nj = len(msgs), len(names)
        position = np.zeros((n, nj))
        velocity = np.zeros((n, nj))
        has_velocity = np.zeros(n, dtype=bool)
        for i, (seq, _, m) in enumerate(msgs):
            if list(m.name) != names:
                raise self.error(f"channel {topic}: message {seq}: joint names are not the {nj} hand joints in order")
            if len(m.position) != nj:
                raise self.error(f"channel {topic}: message {seq}: {len(m.position)} positions, expected {nj}")
            position[i] = m.position
            if len(m.velocity) == nj:
                velocity[i] = m.velocity
                has_velocity[i] = True
            elif len(m.velocity) != 0:
                raise self.error(f"channel {topic}: message {seq}: {len(m.velocity)} velocities, expected {nj} or none")
        log_time = np.array([t for _, t, _ in msgs], dtype=np.uint64)
        return JointStates(
            time=(log_time - np.uint64(offset)).astype(np.float64) * 1e-9,
            log_time_ns=log_time,
            sequence=np.array([s for s, _, _ in msgs], dtype=np.uint64),
            position=position,
            velocity=velocity,
            has_velocity=has_velocity,
        )

    def commands(self, names: List[str], offset: int) -> Commands:
        n, na = len(self.cmds), len(names)
        commands = np.zeros((n, na))
        for i, (seq, _, m) in enumerate(self.cmds):
            if len(m.data) != na:
                raise self.error(f"channel {COMMANDS_TOPIC}: message {seq}: {len(m.data)} commands, expected {na}")
            commands[i] = m.data
        log_time = np.array([t for _, t, _ in self.cmds], dtype=np.uint64)
        return Commands(
            time=(log_time - np.uint64(offset)).astype(np.float64) * 1e-9,
            log_time_ns=log_time,
            seq=np.array([s for s, _, _ in self.cmds], dtype=np.uint64),
            commands=commands,
        )
