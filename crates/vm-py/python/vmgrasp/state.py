"""hand-daemon's per-tick state record: its layout, and a subscriber to the daemon's shared memory.

``hand-daemon run`` publishes one :class:`StateRecord` per control tick on the iceoryx2
publish-subscribe service ``hand_daemon/state`` (``run --shm-service NAME`` picks another;
README "Shared memory"). :class:`StateSubscriber` reads them in another process with the PyPI
package ``iceoryx2==0.10.0``.

This module is the one Python definition of the record's layout (a ``ctypes.Structure``
mirroring ``#[repr(C)] hand_daemon::state_record::StateRecord``, layout version 1, 856 bytes):
:mod:`vmgrasp.recording` decodes the recorded records with it and ``scripts/shm_read.py`` loads
this file by path. It therefore imports nothing from :mod:`vmgrasp` (no ``vmgrasp._core``), and
``iceoryx2`` and ``numpy`` only where they are used.

Units: s, rad, rad/s, J. Joint arrays (24) are in URDF order (``vmgrasp.joint_names()``),
actuator arrays (20) in the Shadow driver's order (``vmgrasp.actuator_names()``).
"""

from __future__ import annotations

import ctypes
import time
from typing import Any, Dict, Iterator, List, Optional

__all__ = [
    "N_ACTUATORS",
    "N_JOINTS",
    "PHASE_NAMES",
    "STATE_RECORD_SIZE",
    "STATE_RECORD_TYPE_NAME",
    "STATE_RECORD_VERSION",
    "DEFAULT_SERVICE",
    "ShmError",
    "StateRecord",
    "StateSubscriber",
    "state_record_dtype",
]

N_JOINTS = 24
N_ACTUATORS = 20
#: Layout version (``StateRecord.version``); readers refuse any other.
STATE_RECORD_VERSION = 1
#: ``sizeof(StateRecord)`` in bytes (no padding).
STATE_RECORD_SIZE = 856
#: The iceoryx2 payload type name the daemon declares (``hand_daemon::shm::TYPE_NAME``).
STATE_RECORD_TYPE_NAME = "hand_daemon::StateRecord"
#: ``StateRecord.phase`` names by value.
PHASE_NAMES = ("waiting", "start-up", "running", "releasing", "idle")
#: The daemon's default service (``[shm] service`` of ``configs/daemon.toml``).
DEFAULT_SERVICE = "hand_daemon/state"

# The daemon's quality of service (crates/hand-daemon/src/shm.rs, `service_builder`): both
# sides open the service with the same settings, so either may create it.
HISTORY_SIZE = 16
MAX_BUFFER_SIZE = 256
MAX_BORROWED_SAMPLES = 2
MAX_SUBSCRIBERS = 8
MAX_PUBLISHERS = 1
MAX_NODES = 16


class ShmError(RuntimeError):
    """The shared-memory service cannot be opened or read, or a record has another layout
    version. The message names the service. (A ``RuntimeError``, not a ``VmGraspError``: this
    module stands alone, without the compiled extension.)"""


class StateRecord(ctypes.Structure):
    """One control tick of hand-daemon: ``#[repr(C)] hand_daemon::state_record::StateRecord``,
    layout version 1, 856 bytes, alignment 8, no padding, little-endian.

    Fields (offset, type, unit):

    * ``version`` (0, u32): layout version, 1.
    * ``phase`` (4, u32): 0 waiting, 1 start-up, 2 running, 3 releasing, 4 idle
      (:attr:`phase_name`).
    * ``seq`` (8, u64): record counter 1, 2, ... one per tick (a gap = records a reader lost).
    * ``tick`` (16, u64): tick number n.
    * ``time_s`` (24, f64): solver time n x period (s).
    * ``clock_s`` (32, f64): the daemon's monotonic clock at the tick (s since it started).
    * ``measured_version`` (40, u64): version of the joint state the tick read (0 = none yet).
    * ``measured_stamp_s`` (48, f64): its reception time on the monotonic clock (s).
    * ``measured_q`` (56, f64 x 24): its joint positions (rad).
    * ``measured_qd`` (248, f64 x 24): its joint velocities (rad/s).
    * ``virtual_q`` (440, f64 x 24): the virtual hand's joint positions after the tick (rad).
    * ``commands`` (632, f64 x 20): actuator commands after the safety filter (rad).
    * ``faults`` (792, u32): fault bits of the tick (1 no state, 2 stale, 4 input dropped,
      8 energy stop, 16 controller fault, 32 clamped, 64 slew-limited, 128 shutdown,
      256 start-up, 512 hold command, 1024 released, 2048 link lost).
    * ``published`` (796, u32): 1 if the tick sent commands, else 0.
    * ``energy_j`` (800, f64): total energy of the virtual mechanism (J).
    * ``period_s`` (808, f64): measured loop period ending at this tick (s; 0 for the first).
    * ``exec_s`` (816, f64): execution time of the previous tick (s).
    * ``input_faults`` (824, u64 x 4): joint-state messages dropped so far: non-finite,
      missing joint, unknown joint, malformed.

    Array fields read as ``ctypes`` arrays; :meth:`to_dict` gives lists or numpy arrays,
    :meth:`numpy` a structured numpy scalar (:func:`state_record_dtype`).
    """

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("phase", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("tick", ctypes.c_uint64),
        ("time_s", ctypes.c_double),
        ("clock_s", ctypes.c_double),
        ("measured_version", ctypes.c_uint64),
        ("measured_stamp_s", ctypes.c_double),
        ("measured_q", ctypes.c_double * N_JOINTS),
        ("measured_qd", ctypes.c_double * N_JOINTS),
        ("virtual_q", ctypes.c_double * N_JOINTS),
        ("commands", ctypes.c_double * N_ACTUATORS),
        ("faults", ctypes.c_uint32),
        ("published", ctypes.c_uint32),
        ("energy_j", ctypes.c_double),
        ("period_s", ctypes.c_double),
        ("exec_s", ctypes.c_double),
        ("input_faults", ctypes.c_uint64 * 4),
    ]

    @staticmethod
    def type_name() -> str:
        """The payload type name iceoryx2 compares with the Rust side's."""
        return STATE_RECORD_TYPE_NAME

    @classmethod
    def field_names(cls) -> List[str]:
        """The field names in layout order."""
        return [name for name, _ in cls._fields_]

    @property
    def phase_name(self) -> str:
        """The name of :attr:`phase` ("unknown" if out of range)."""
        return PHASE_NAMES[self.phase] if self.phase < len(PHASE_NAMES) else "unknown"

    def to_dict(self, numpy: bool = False) -> Dict[str, Any]:
        """The fields by name plus ``phase_name`` -- the object ``hand-daemon watch --json``
        prints. Arrays are lists of Python numbers, or with ``numpy=True`` numpy arrays (copies;
        float64, uint64 for ``input_faults``)."""
        if numpy:
            import numpy as np
        d: Dict[str, Any] = {}
        for name, _ in self._fields_:
            v = getattr(self, name)
            if isinstance(v, ctypes.Array):
                v = np.array(v) if numpy else list(v)
            d[name] = v
        d["phase_name"] = self.phase_name
        return d

    def numpy(self) -> Any:
        """The record as a structured numpy scalar of :func:`state_record_dtype` (a copy):
        ``r.numpy()["measured_q"]`` is a (24,) float64 array."""
        import numpy as np

        return np.frombuffer(bytes(self), dtype=state_record_dtype())[0]

    def __repr__(self) -> str:
        return (
            f"StateRecord(seq={self.seq}, tick={self.tick}, time_s={self.time_s:.3f}, "
            f"phase={self.phase_name!r}, faults={self.faults:#x}, energy_j={self.energy_j:.6g})"
        )


# The layout is the interface: a change here must be a new layout version.
if ctypes.sizeof(StateRecord) != STATE_RECORD_SIZE or ctypes.alignment(StateRecord) != 8:
    raise ImportError(
        f"vmgrasp.state: StateRecord is {ctypes.sizeof(StateRecord)} bytes, alignment "
        f"{ctypes.alignment(StateRecord)}; layout version {STATE_RECORD_VERSION} is "
        f"{STATE_RECORD_SIZE} bytes, alignment 8"
    )


def state_record_dtype(byteorder: str = "<") -> Any:
    """The numpy structured dtype of :class:`StateRecord` (same names, offsets and 856-byte
    itemsize; ``byteorder`` ``"<"`` little-endian, as the daemon writes, or ``">"``)."""
    import numpy as np

    return np.dtype(StateRecord).newbyteorder(byteorder)


class StateSubscriber:
    """A subscriber to hand-daemon's state records in shared memory (PyPI ``iceoryx2==0.10.0``).

    Opens the publish-subscribe service ``service`` -- or creates it, with the daemon's quality
    of service (safe overflow, history 16, buffers up to 256, 8 subscribers, 1 publisher,
    16 nodes), so a subscriber may start before the daemon -- and receives what the daemon
    publishes from then on (plus up to ``history`` records published before).

    Args:
        service: the service name (``run --shm-service``; default ``hand_daemon/state``).
        buffer_size: records buffered between two receives (1..256); when full, the oldest is
            lost (a gap in ``seq`` shows it).
        history: already published records to receive first (0..16).
        poll_s: polling interval of the waiting calls (s).

    Use :meth:`receive` (non-blocking), :meth:`receive_timeout`, :meth:`drain`, :meth:`records`
    or iterate (blocks until the next record, forever). Each record is a :class:`StateRecord`
    copied out of shared memory; a record whose ``version`` is not 1 raises :class:`ShmError`.
    Close it with :meth:`close` or a ``with`` block.

    Raises:
        ShmError: iceoryx2 is missing, the name is invalid, the service exists with another
            payload type or settings, or it has no room for another subscriber.
    """

    def __init__(
        self,
        service: str = DEFAULT_SERVICE,
        *,
        buffer_size: int = MAX_BUFFER_SIZE,
        history: int = 1,
        poll_s: float = 0.001,
    ) -> None:
        self._service = service
        self._subscriber: Any = None
        self._port_factory: Any = None
        self._node: Any = None
        self.poll_s = float(poll_s)
        try:
            import iceoryx2 as iox2
        except ImportError as e:
            raise ShmError(f"shared memory service '{service}': the Python package iceoryx2 is missing "
                           f"(pip install iceoryx2==0.10.0): {e}") from e
        if not 1 <= buffer_size <= MAX_BUFFER_SIZE:
            raise ValueError(f"buffer_size {buffer_size}: expected 1..{MAX_BUFFER_SIZE}")
        if not 0 <= history <= HISTORY_SIZE:
            raise ValueError(f"history {history}: expected 0..{HISTORY_SIZE}")
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        stage = "invalid service name"
        try:
            name = iox2.ServiceName.new(service)
            stage = "cannot create an iceoryx2 node (is /dev/shm writable?)"
            self._node = (
                iox2.NodeBuilder.new()
                .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                .create(iox2.ServiceType.Ipc)
            )
            stage = "cannot open (another payload type or other settings?)"
            self._port_factory = (
                self._node.service_builder(name)
                .publish_subscribe(StateRecord)
                .enable_safe_overflow(True)
                .history_size(HISTORY_SIZE)
                .subscriber_max_buffer_size(MAX_BUFFER_SIZE)
                .subscriber_max_borrowed_samples(MAX_BORROWED_SAMPLES)
                .max_subscribers(MAX_SUBSCRIBERS)
                .max_publishers(MAX_PUBLISHERS)
                .max_nodes(MAX_NODES)
                .open_or_create()
            )
            stage = "cannot create a subscriber (too many subscribers?)"
            self._subscriber = (
                self._port_factory.subscriber_builder().buffer_size(buffer_size).history_request(history).create()
            )
        except Exception as e:  # iceoryx2 raises its own exception types
            self.close()
            raise ShmError(f"shared memory service '{service}': {stage}: {e!r}") from e

    @property
    def service(self) -> str:
        """The service name."""
        return self._service

    def receive(self) -> Optional[StateRecord]:
        """The oldest buffered record, or ``None`` if there is none (non-blocking)."""
        if self._subscriber is None:
            raise ShmError(f"shared memory service '{self._service}': the subscriber is closed")
        try:
            sample = self._subscriber.receive()
        except Exception as e:
            raise ShmError(f"shared memory service '{self._service}': receive failed: {e!r}") from e
        if sample is None:
            return None
        try:
            record = StateRecord.from_buffer_copy(sample.payload().contents)
        finally:
            sample.delete()
        if record.version != STATE_RECORD_VERSION:
            raise ShmError(
                f"shared memory service '{self._service}': record seq {record.seq} has layout version "
                f"{record.version}, this reader reads {STATE_RECORD_VERSION}"
            )
        return record

    def receive_timeout(self, seconds: float) -> Optional[StateRecord]:
        """The oldest buffered record, waiting up to ``seconds`` (s) for one; ``None`` if none
        arrived (polls every :attr:`poll_s`)."""
        until = time.monotonic() + max(0.0, float(seconds))
        while True:
            record = self.receive()
            if record is not None:
                return record
            remaining = until - time.monotonic()
            if remaining <= 0:
                return None
            time.sleep(min(self.poll_s, remaining))

    def drain(self) -> List[StateRecord]:
        """Every record buffered now, oldest first (non-blocking; maybe empty)."""
        out = []
        while (record := self.receive()) is not None:
            out.append(record)
        return out

    def records(self, timeout: Optional[float] = None) -> Iterator[StateRecord]:
        """Yields records as they arrive; stops once none arrived for ``timeout`` s (never with
        ``None``)."""
        while True:
            if timeout is None:
                record = self.receive()
                if record is None:
                    time.sleep(self.poll_s)
                    continue
            else:
                record = self.receive_timeout(timeout)
                if record is None:
                    return
            yield record

    def __iter__(self) -> Iterator[StateRecord]:
        return self.records()

    def close(self) -> None:
        """Releases the subscriber, the service and the node (idempotent)."""
        if self._subscriber is not None:
            try:
                self._subscriber.delete()
            except Exception:
                pass
        self._subscriber = None
        self._port_factory = None
        self._node = None

    def __enter__(self) -> "StateSubscriber":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass

    def __repr__(self) -> str:
        state = "closed" if self._subscriber is None else "open"
        return f"StateSubscriber(service={self._service!r}, {state})"
