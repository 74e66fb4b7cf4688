#!/usr/bin/env python3
"""Reads hand-daemon's state records from shared memory in Python.

Uses the PyPI package iceoryx2 0.10.0 (`pip install iceoryx2==0.10.0`) and the package's one
ctypes mirror of the Rust `StateRecord` (`crates/vm-py/python/vmgrasp/state.py`, loaded here by
path, so neither vmgrasp nor its compiled extension needs to be installed; README "Shared
memory"): the service is opened with the same payload type name, size, alignment and quality of
service as the daemon's.

    python3 scripts/shm_read.py [--service hand_daemon/state] [--count N] [--timeout S]

prints N records (default 1) as JSON lines, the fields by name plus `phase_name`; exit status 1
if none arrived within S seconds (default 10).
"""

import argparse
import importlib.util
import json
import pathlib
import sys

STATE_PY = pathlib.Path(__file__).resolve().parents[1] / "crates" / "vm-py" / "python" / "vmgrasp" / "state.py"


def load_state_module():
    """`vmgrasp/state.py` as a stand-alone module (it imports nothing from vmgrasp)."""
    spec = importlib.util.spec_from_file_location("_vmgrasp_state", STATE_PY)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load {STATE_PY}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--service", default="hand_daemon/state")
    parser.add_argument("--count", type=int, default=1)
    parser.add_argument("--timeout", type=float, default=10.0)
    args = parser.parse_args()
    state = load_state_module()
    try:
        with state.StateSubscriber(args.service) as subscriber:
            for _ in range(args.count):
                record = subscriber.receive_timeout(args.timeout)
                if record is None:
                    print(f"shm_read: no state record on '{args.service}' within {args.timeout} s", file=sys.stderr)
                    return 1
                print(json.dumps(record.to_dict()), flush=True)
    except state.ShmError as e:
        print(f"shm_read: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
