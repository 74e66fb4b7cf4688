"""`vmgrasp.StateSubscriber` and the one ctypes layout of the state record: against a running
`hand-daemon run --shm-service NAME --record F.mcap` (the same records, byte for byte, in the
recording), `hand-daemon watch --once --json` (the same dict), and `scripts/shm_read.py`."""

import ctypes
import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

import vmgrasp
import vmgrasp.state as state
from conftest import CONFIGS, REPO

PROFILE = CONFIGS / "object-centric_power-sphere.toml"
STATE_PY = REPO / "crates" / "vm-py" / "python" / "vmgrasp" / "state.py"
SHM_READ = REPO / "scripts" / "shm_read.py"

# The README "Shared memory" table: offset of each field.
OFFSETS = {
    "version": 0, "phase": 4, "seq": 8, "tick": 16, "time_s": 24, "clock_s": 32,
    "measured_version": 40, "measured_stamp_s": 48, "measured_q": 56, "measured_qd": 248,
    "virtual_q": 440, "commands": 632, "faults": 792, "published": 796, "energy_j": 800,
    "period_s": 808, "exec_s": 816, "input_faults": 824,
}


def unique_service(tag):
    return f"vmgrasp_test/{os.getpid()}/{time.monotonic_ns()}/{tag}"


# --- the layout -------------------------------------------------------------------------------


def test_layout_is_the_rust_one():
    R = vmgrasp.StateRecord
    assert R is state.StateRecord
    assert ctypes.sizeof(R) == 856 == state.STATE_RECORD_SIZE and ctypes.alignment(R) == 8
    assert R.type_name() == "hand_daemon::StateRecord"
    assert {name: getattr(R, name).offset for name in R.field_names()} == OFFSETS
    dtype = state.state_record_dtype()
    assert dtype.itemsize == 856
    assert {name: dtype.fields[name][1] for name in dtype.names} == OFFSETS
    assert dtype["measured_q"].shape == (24,) and dtype["commands"].shape == (20,)
    assert dtype["input_faults"] == np.dtype(("<u8", (4,)))
    r = R(version=1, phase=2, seq=7, tick=6, time_s=0.048)
    r.commands[19] = -0.25
    r.input_faults[3] = 9
    raw = bytes(r)
    assert int.from_bytes(raw[8:16], "little") == 7
    assert np.frombuffer(raw[632 + 19 * 8:640 + 19 * 8], "<f8")[0] == -0.25
    assert int.from_bytes(raw[824 + 24:832 + 24], "little") == 9
    d = r.to_dict()
    assert list(d) == R.field_names() + ["phase_name"]
    assert d["phase_name"] == "running" and d["commands"][19] == -0.25 and len(d["measured_q"]) == 24
    assert r.to_dict(numpy=True)["input_faults"].dtype == np.uint64
    n = r.numpy()
    assert n["seq"] == 7 and n["commands"][19] == -0.25
    assert R(phase=9).phase_name == "unknown"


def test_state_py_stands_alone_and_shm_read_reuses_it():
    # Loaded by path (as scripts/shm_read.py does), it imports nothing of vmgrasp.
    code = (
        "import importlib.util, sys\n"
        f"spec = importlib.util.spec_from_file_location('s', {str(STATE_PY)!r})\n"
        "m = importlib.util.module_from_spec(spec); sys.modules['s'] = m; spec.loader.exec_module(m)\n"
        "assert not [k for k in sys.modules if k.startswith('vmgrasp')], sorted(sys.modules)\n"
        "assert 'iceoryx2' not in sys.modules and 'numpy' not in sys.modules\n"
        "print(m.STATE_RECORD_SIZE)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd="/", timeout=60,
                         env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "856"
    text = SHM_READ.read_text()
    assert "_fields_" not in text and "ctypes.Structure" not in text
    assert "spec_from_file_location" in text and "vm-py" in text
    assert "import vmgrasp._core" not in STATE_PY.read_text() and "from ._core" not in STATE_PY.read_text()


# --- without a daemon -------------------------------------------------------------------------


def test_no_daemon_no_record():
    with vmgrasp.StateSubscriber(unique_service("nobody")) as sub:
        assert sub.receive() is None
        assert sub.drain() == []
        t = time.monotonic()
        assert sub.receive_timeout(0.15) is None
        assert 0.14 <= time.monotonic() - t < 2.0
        assert list(sub.records(timeout=0.05)) == []
    with pytest.raises(state.ShmError, match="closed"):
        sub.receive()


def test_bad_arguments():
    with pytest.raises(vmgrasp.ShmError, match="service ''"):
        vmgrasp.StateSubscriber("")
    with pytest.raises(ValueError, match="buffer_size"):
        vmgrasp.StateSubscriber(unique_service("x"), buffer_size=0)
    with pytest.raises(ValueError, match="history"):
        vmgrasp.StateSubscriber(unique_service("x"), history=17)


# --- against the daemon -----------------------------------------------------------------------


def test_receives_the_daemons_records(hand_daemon, tmp_path):
    service = unique_service("live")
    record_path = tmp_path / "live.mcap"
    # Subscribe first: this side creates the service, with the daemon's QoS, and the daemon
    # opens it (the other order is what shm_read.py does below).
    sub = vmgrasp.StateSubscriber(service)
    daemon = subprocess.Popen(
        [str(hand_daemon), "run", "--hand", "sim", "--profile", str(PROFILE), "--duration", "3",
         "--shm-service", service, "--record", str(record_path), "--json", "--quiet"],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    readers = []
    try:
        first = sub.receive_timeout(30)
        assert first is not None, "no record within 30 s"
        # Two other processes read the same service meanwhile: `watch --once --json` and the
        # script (the service exists: they open it).
        readers.append(subprocess.Popen(
            [str(hand_daemon), "watch", "--service", service, "--once", "--json", "--timeout", "20"],
            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        ))
        readers.append(subprocess.Popen(
            [sys.executable, str(SHM_READ), "--service", service, "--count", "3", "--timeout", "20"],
            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        ))
        live = [first]
        for _ in range(4):
            r = sub.receive_timeout(10)
            assert r is not None
            live.append(r)
        live += list(sub.records(timeout=3.0))  # the rest, until the daemon stops publishing
        out, err = daemon.communicate(timeout=120)
        (watch_out, watch_err), (script_out, script_err) = (p.communicate(timeout=60) for p in readers)
    finally:
        for p in [daemon, *readers]:
            if p.poll() is None:
                p.kill()
                p.communicate()
        sub.close()
    assert readers[0].returncode == 0, watch_err
    watched = json.loads(watch_out)
    assert readers[1].returncode == 0, script_err
    scripted = [json.loads(line) for line in script_out.splitlines()]
    assert daemon.returncode == 0, err
    summary = json.loads(out)
    assert summary["shm"]["error"] is None and summary["shm"]["service"] == service
    assert summary["shm"]["published"] == summary["ticks"] == 375

    seqs = [r.seq for r in live]
    assert len(live) >= 5
    assert all(b > a for a, b in zip(seqs, seqs[1:])), seqs
    for r in live:
        assert isinstance(r, vmgrasp.StateRecord)
        assert r.version == 1 and r.phase_name in vmgrasp.PHASE_NAMES
        assert abs(r.time_s - r.tick * 0.008) < 1e-9 and r.clock_s > 0
        assert np.isfinite(r.to_dict(numpy=True)["commands"]).all()
    # The buffer holds 256, the reader keeps up: none lost, through to the last tick.
    assert seqs == list(range(seqs[0], seqs[-1] + 1))
    assert seqs[-1] == 375

    # The recording of the same run holds the same records, byte for byte.
    rec = vmgrasp.read_recording(record_path)
    assert len(rec.records) == 375
    for r in live:
        i = r.seq - 1
        assert rec.records.seq[i] == r.seq
        assert bytes(rec.records.record(i)) == bytes(r), r.seq
        np.testing.assert_array_equal(rec.records.commands[i].view(np.uint64),
                                      np.array(r.commands).view(np.uint64))
    # `watch --json` prints to_dict()'s object (floats round-trip exactly through JSON).
    assert watched == rec.records.record(watched["seq"] - 1).to_dict()
    assert json.loads(json.dumps(live[0].to_dict())) == live[0].to_dict()
    # And so does scripts/shm_read.py, with the same ctypes definition.
    assert len(scripted) == 3
    for d in scripted:
        assert d == rec.records.record(d["seq"] - 1).to_dict()
