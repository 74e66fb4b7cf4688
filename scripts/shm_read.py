#!/usr/bin/env python3
"""Reads hand-daemon's state records from shared memory in Python.

Uses the PyPI package iceoryx2 0.10.0 (`pip install iceoryx2==0.10.0`) and a ctypes mirror of
the Rust `StateRecord` (crates/hand-daemon/src/state_record.rs; README "Shared memory"): the
service is opened with the same payload type name, size and alignment as the daemon's.

    python3 scripts/shm_read.py [--service hand_daemon/state] [--count N] [--timeout S]

prints N records (default 1) as JSON lines, the fields by name plus `phase_name`; exit status 1
if none arrived within S seconds (default 10).
"""

import argparse
import ctypes
import json
import sys
import time

import iceoryx2 as iox2

N_JOINTS = 24
N_ACTUATORS = 20
PHASES = ["waiting", "start-up", "running", "releasing", "idle"]
TYPE_NAME = "hand_daemon::StateRecord"
STATE_RECORD_VERSION = 1


class StateRecord(ctypes.Structure):
    """`#[repr(C)] hand_daemon::state_record::StateRecord`, layout version 1 (856 bytes)."""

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
        return TYPE_NAME


assert ctypes.sizeof(StateRecord) == 856 and ctypes.alignment(StateRecord) == 8


def as_dict(r: StateRecord) -> dict:
    """The record's fields by name (arrays as lists) plus `phase_name`."""
    d = {}
    for name, _ in StateRecord._fields_:
        v = getattr(r, name)
        d[name] = list(v) if isinstance(v, ctypes.Array) else v
    d["phase_name"] = PHASES[r.phase] if r.phase < len(PHASES) else "unknown"
    return d


def open_subscriber(service: str):
    """Opens (or creates, with the daemon's QoS) the service and subscribes."""
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    node = (
        iox2.NodeBuilder.new()
        .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
        .create(iox2.ServiceType.Ipc)
    )
    port_factory = (
        node.service_builder(iox2.ServiceName.new(service))
        .publish_subscribe(StateRecord)
        .enable_safe_overflow(True)
        .history_size(16)
        .subscriber_max_buffer_size(256)
        .subscriber_max_borrowed_samples(2)
        .max_subscribers(8)
        .max_publishers(1)
        .max_nodes(16)
        .open_or_create()
    )
    subscriber = port_factory.subscriber_builder().buffer_size(256).history_request(1).create()
    return node, port_factory, subscriber


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--service", default="hand_daemon/state")
    parser.add_argument("--count", type=int, default=1)
    parser.add_argument("--timeout", type=float, default=10.0)
    args = parser.parse_args()
    node, port_factory, subscriber = open_subscriber(args.service)
    received = 0
    last = time.monotonic()
    while received < args.count:
        sample = subscriber.receive()
        if sample is None:
            if time.monotonic() - last > args.timeout:
                print(f"shm_read: no state record on '{args.service}' within {args.timeout} s", file=sys.stderr)
                return 1
            time.sleep(0.001)
            continue
        record = StateRecord.from_buffer_copy(sample.payload().contents)
        sample.delete()
        if record.version != STATE_RECORD_VERSION:
            print(f"shm_read: layout version {record.version}, expected {STATE_RECORD_VERSION}", file=sys.stderr)
            return 1
        print(json.dumps(as_dict(record)), flush=True)
        received += 1
        last = time.monotonic()
    subscriber.delete()
    del port_factory, node
    return 0


if __name__ == "__main__":
    sys.exit(main())
