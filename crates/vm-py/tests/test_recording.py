"""`vmgrasp.read_recording` against the daemon: a recording made by the built `hand-daemon run
--record` in this test (compared with the run's JSON summary and, field for field, with the
reference decoders mcap + mcap-ros2-support), a committed fixture, and broken files."""

import json
import pathlib
import subprocess

try:
    import tomllib
except ImportError:  # Python 3.10
    tomllib = None

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from mcap_ros2.decoder import DecoderFactory

import vmgrasp
from conftest import CONFIGS, REPO

PROFILE = CONFIGS / "object-centric_power-sphere.toml"
FIXTURE = REPO / "tests" / "fixtures" / "object-centric_medium-wrap.mcap"
TICK_S = 0.008


def bits(a):
    """The IEEE-754 bit patterns of a float64 array (exact comparisons)."""
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


@pytest.fixture(scope="module")
def run(hand_daemon, tmp_path_factory):
    """A 3 s `run --hand sim --record` of this file's profile: (summary, Recording, path)."""
    path = tmp_path_factory.mktemp("recording") / "run.mcap"
    out = subprocess.run(
        [str(hand_daemon), "run", "--hand", "sim", "--profile", str(PROFILE), "--duration", "3",
         "--record", str(path), "--json", "--no-shm"],
        cwd=REPO, capture_output=True, text=True, timeout=300,
    )
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    assert summary["recording"]["error"] is None, summary["recording"]
    return summary, vmgrasp.read_recording(path), path


def reference_decode(path):
    """Every message, decoded by mcap + mcap-ros2-support: {topic: [(Message, decoded)]}."""
    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append((message, decoded))
    return out


def assert_same_as_reference(rec, path):
    """Every array of `rec` equals the reference decoders' values, bit for bit."""
    ref = reference_decode(path)
    records = [m for _, m in ref["/hand_daemon/state_record"]]
    assert len(rec.records) == len(records)
    for name in vmgrasp.StateRecord.field_names():
        got = getattr(rec.records, name)
        want = np.array([getattr(m, name) for m in records])
        assert got.shape == want.shape, name
        if got.dtype.kind == "f":
            np.testing.assert_array_equal(bits(got), bits(want), err_msg=name)
        else:
            np.testing.assert_array_equal(got, want.astype(got.dtype), err_msg=name)
    for topic, js in (("/joint_states", rec.joint_states), ("/hand_daemon/virtual_joint_states", rec.virtual_joint_states)):
        msgs = ref[topic]
        assert len(js) == len(msgs), topic
        np.testing.assert_array_equal(js.sequence, [m.sequence for m, _ in msgs])
        np.testing.assert_array_equal(js.log_time_ns, [m.log_time for m, _ in msgs])
        np.testing.assert_array_equal(bits(js.position), bits([d.position for _, d in msgs]))
        for i, (_, d) in enumerate(msgs):
            assert list(d.name) == rec.joint_names
            if d.velocity:
                np.testing.assert_array_equal(bits(js.velocity[i]), bits(d.velocity))
            assert js.has_velocity[i] == bool(d.velocity)
    msgs = ref["/hand_daemon/commands"]
    np.testing.assert_array_equal(rec.commands.seq, [m.sequence for m, _ in msgs])
    np.testing.assert_array_equal(rec.commands.log_time_ns, [m.log_time for m, _ in msgs])
    np.testing.assert_array_equal(bits(rec.commands.commands), bits([d.data for _, d in msgs]))


# --- a recording made here --------------------------------------------------------------------


def test_lengths_equal_the_run_summary(run):
    summary, rec, _ = run
    n = summary["ticks"]
    assert n == 375
    s = summary["recording"]
    assert len(rec.records) == n == s["state_records"]
    assert len(rec.joint_states) == summary["states_received"] == s["joint_states"]
    assert len(rec.commands) == summary["outputs_sent"] == s["commands"]
    assert len(rec.virtual_joint_states) == len(rec.commands) == s["virtual_joint_states"]
    assert s["dropped_state_records"] == s["dropped_joint_states"] == s["dropped_outputs"] == 0
    assert rec.records.measured_q.shape == (n, 24) and rec.records.virtual_q.shape == (n, 24)
    assert rec.records.commands.shape == (n, 20) and rec.records.input_faults.shape == (n, 4)
    assert rec.joint_states.position.shape == (len(rec.joint_states), 24)
    assert rec.commands.commands.shape == (len(rec.commands), 20)
    assert rec.truncated is None
    assert rec.end_metadata["state_records"] == str(n)


def test_ticks_are_consecutive(run):
    summary, rec, _ = run
    r = rec.records
    np.testing.assert_array_equal(r.seq, np.arange(1, len(r) + 1))
    steps = np.diff(r.tick.astype(np.int64))
    # One tick after another; deadlines skipped after an overrun (counted; the debug build on a
    # busy machine overruns) are the only gaps -- the count also holds those skipped after the
    # last tick, so it may exceed the gaps by that overrun.
    assert (steps >= 1).all()
    gaps = int((steps - 1).sum())
    assert gaps <= summary["skipped_ticks"] <= gaps + 16
    assert r.tick[-1] == len(r) - 1 + gaps
    assert r.time_s[-1] == summary["solver_time_s"]  # the last tick's n x period, exactly
    np.testing.assert_allclose(r.time_s, r.tick * TICK_S, rtol=0, atol=1e-12)
    assert (np.diff(r.clock_s) > 0).all()
    assert (r.version == 1).all()
    assert set(np.unique(r.phase)) <= set(range(len(vmgrasp.PHASE_NAMES)))
    assert r.phase[-1] == vmgrasp.PHASE_NAMES.index("running")
    assert np.isfinite(r.energy_j).all() and np.isfinite(r.virtual_q).all()


def test_last_commands_equal_the_summary_by_name(run):
    summary, rec, _ = run
    assert rec.actuator_names == vmgrasp.actuator_names()
    assert rec.joint_names == vmgrasp.joint_names()
    # Exactly (JSON floats round-trip): the last output sent, by actuator name.
    assert rec.final_commands() == summary["commanded"]
    assert list(rec.final_commands()) == list(summary["commanded"])
    np.testing.assert_array_equal(np.diff(rec.commands.seq.astype(np.int64)) > 0, True)
    assert (np.diff(rec.commands.log_time_ns.astype(np.int64)) >= 0).all()


def test_the_tick_read_the_recorded_joint_state_of_its_measured_version(run):
    _, rec, _ = run
    r, js = rec.records, rec.joint_states
    assert (js.version == np.arange(1, len(js) + 1)).all()
    assert js.has_velocity.all() and not rec.virtual_joint_states.has_velocity.any()
    used = r.measured_version > 0
    assert used.sum() >= len(r) - 1
    row = {int(v): i for i, v in enumerate(js.version)}
    idx = np.array([row[int(v)] for v in r.measured_version[used]])
    np.testing.assert_array_equal(bits(r.measured_q[used]), bits(js.position[idx]))
    np.testing.assert_array_equal(bits(r.measured_qd[used]), bits(js.velocity[idx]))
    # The monotonic reception time, recovered from the ROS-time log time exactly.
    np.testing.assert_array_equal(bits(r.measured_stamp_s[used]), bits(js.time[idx]))
    assert (np.diff(r.measured_version.astype(np.int64)) >= 0).all()


def test_log_times_are_ros_time_and_time_is_the_monotonic_clock(run):
    _, rec, path = run
    # The file was last written (finished) after its last message: the log times are wall-clock
    # ROS time of this run, not the monotonic clock (which would read as 1970).
    finished_ns = path.stat().st_mtime_ns
    for log_time in (rec.joint_states.log_time_ns, rec.commands.log_time_ns, rec.virtual_joint_states.log_time_ns):
        assert finished_ns - 60 * 10**9 < int(log_time[0]) <= int(log_time[-1]) <= finished_ns + 10**9
    offset = rec.ros_time_offset_ns
    assert int(rec.start_metadata["ros_time_offset_ns"]) == offset > 1_577_836_800 * 10**9
    np.testing.assert_array_equal(
        bits(rec.commands.time), bits((rec.commands.log_time_ns - np.uint64(offset)).astype(np.float64) * 1e-9)
    )
    assert 0 < rec.joint_states.time[0] < rec.records.clock_s[-1] < 60
    # The joint states' header stamps are the same ROS time.
    for topic, js in (("/joint_states", rec.joint_states), ("/hand_daemon/virtual_joint_states", rec.virtual_joint_states)):
        stamps = [d.header.stamp.sec * 10**9 + d.header.stamp.nanosec for _, d in reference_decode(path)[topic]]
        np.testing.assert_array_equal(js.log_time_ns, stamps, err_msg=topic)


def test_published_ticks_match_the_commands_sent(run):
    _, rec, _ = run
    r = rec.records
    # Each command message is the commands of a tick that published (the same seq numbering:
    # the k-th output of the control thread); the sent ones are a subset, in order.
    published = r.commands[r.published == 1]
    assert len(published) >= len(rec.commands) - 1
    by_output = {k + 1: c for k, c in enumerate(published)}
    matched = [seq for seq in rec.commands.seq.tolist() if seq in by_output]
    assert len(matched) >= len(rec.commands) - 1  # the last may be the shutdown hold
    for k, seq in enumerate(rec.commands.seq.tolist()):
        if seq in by_output:
            np.testing.assert_array_equal(bits(rec.commands.commands[k]), bits(by_output[seq]))
    np.testing.assert_array_equal(rec.virtual_joint_states.seq, rec.commands.seq)


def test_the_arrays_equal_the_reference_decoders(run):
    _, rec, path = run
    assert_same_as_reference(rec, path)


def test_attachments_and_metadata(run):
    summary, rec, path = run
    assert rec.profile_text == PROFILE.read_text()
    if tomllib is not None:
        config = tomllib.loads(rec.config_text)
        assert config["shm"]["enabled"] is False  # --no-shm: the effective configuration
    assert "[shm]" in rec.config_text
    m = rec.start_metadata
    assert m["controller"] == summary["controller"] == rec.controller == "object-centric power-sphere"
    assert m["hand"] == "sim" and m["state_record_version"] == "1"
    assert rec.rate_hz == 125.0 and rec.tick_s == TICK_S
    assert rec.metadata["hand_daemon_end"]["dropped_state_records"] == "0"
    assert set(rec.attachments) == {"profile.toml", "daemon.toml"}
    assert rec.topics == sorted(["/joint_states", "/hand_daemon/commands",
                                 "/hand_daemon/virtual_joint_states", "/hand_daemon/state_record"])
    assert rec.library.startswith("hand-daemon ")
    assert rec.path == pathlib.Path(path)


def test_a_row_is_the_shared_memory_record(run):
    _, rec, _ = run
    r = rec.records.record(10)
    assert isinstance(r, vmgrasp.StateRecord)
    assert r.seq == 11 and r.version == 1
    assert list(r.commands) == rec.records.commands[10].tolist()
    assert r.to_dict()["phase_name"] == vmgrasp.PHASE_NAMES[rec.records.phase[10]]
    np.testing.assert_array_equal(r.numpy()["measured_q"], rec.records.measured_q[10])


# --- a committed fixture (5 s over real DDS) --------------------------------------------------


def test_a_fixture_reads_like_the_reference_decoders():
    rec = vmgrasp.read_recording(FIXTURE)
    assert rec.controller == "object-centric medium-wrap" and rec.start_metadata["hand"] == "ros2"
    assert rec.truncated is None
    # 5.0 s of 8 ms ticks (scripts/record_fixtures.sh, FIXTURE_SECONDS)
    assert len(rec.records) == int(rec.end_metadata["state_records"]) == 625
    np.testing.assert_array_equal(rec.records.seq, np.arange(1, 626))
    assert_same_as_reference(rec, FIXTURE)
    assert "[parameters]" in rec.profile_text or "strategy" in rec.profile_text


# --- broken files -----------------------------------------------------------------------------


def expect_error(path, *words, recover=False):
    with pytest.raises(vmgrasp.RecordingError) as e:
        vmgrasp.read_recording(path, recover=recover)
    text = str(e.value)
    assert text.startswith(f"{path}: "), text
    for w in words:
        assert w in text, text
    assert e.value.file == pathlib.Path(path)
    assert isinstance(e.value, vmgrasp.VmGraspError) and isinstance(e.value, ValueError)
    return text


def test_missing_file_and_not_mcap(tmp_path):
    expect_error(tmp_path / "nothing.mcap", "cannot read", "no such file")
    expect_error(tmp_path, "cannot read")
    (tmp_path / "empty.mcap").write_bytes(b"")
    expect_error(tmp_path / "empty.mcap", "not an MCAP file")
    (tmp_path / "text.mcap").write_text("[shm]\nenabled = true\n")
    expect_error(tmp_path / "text.mcap", "not an MCAP file")
    expect_error(tmp_path / "text.mcap", "not an MCAP file", recover=True)


def test_truncated_file_is_an_error_unless_recovering(run, tmp_path):
    _, full, path = run
    data = path.read_bytes()
    for cut in (len(data) // 2, len(data) - 10):
        part = tmp_path / f"cut{cut}.mcap"
        part.write_bytes(data[:cut])
        expect_error(part, "truncated or corrupt MCAP", "recover=True")
        rec = vmgrasp.read_recording(part, recover=True)
        assert rec.truncated
        n = len(rec.records)
        assert 0 < n <= len(full.records)
        # A prefix of the complete file's arrays, bit for bit.
        for name in ("seq", "tick", "measured_q", "commands", "virtual_q", "energy_j"):
            a, b = getattr(rec.records, name), getattr(full.records, name)[:n]
            np.testing.assert_array_equal(a.view(np.uint8), np.ascontiguousarray(b).view(np.uint8))
        np.testing.assert_array_equal(rec.commands.seq, full.commands.seq[:len(rec.commands)])
        np.testing.assert_array_equal(rec.joint_states.position, full.joint_states.position[:len(rec.joint_states)])
        assert rec.profile_text == full.profile_text
    # Cut inside the data: fewer records than the whole run.
    part = tmp_path / f"cut{len(data) // 2}.mcap"
    assert len(vmgrasp.read_recording(part, recover=True).records) < len(full.records)


def test_corrupt_chunk(run, tmp_path):
    _, full, path = run
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    bad = tmp_path / "flipped.mcap"
    bad.write_bytes(bytes(data))
    expect_error(bad, "truncated or corrupt MCAP", "chunk")
    rec = vmgrasp.read_recording(bad, recover=True)
    assert "chunk" in rec.truncated and 0 < len(rec.records) < len(full.records)


def _top_level_records(data):
    """(opcode, start, end) of every top-level MCAP record, walking the lengths after the magic."""
    out, pos = [], 8
    while pos + 9 <= len(data) - 8:
        length = int.from_bytes(data[pos + 1 : pos + 9], "little")
        out.append((data[pos], pos, pos + 9 + length))
        pos += 9 + length
    return out


def test_a_changed_byte_anywhere_is_found(run, tmp_path):
    """The chunks' CRCs do not cover their headers (time bounds), the message indexes, the
    metadata or the summary: the reader checks those too (the data section's CRC, the
    summary's, chunk time bounds against the messages, message indexes against their chunk),
    so a byte changed anywhere in the file makes a strict read fail. One byte in every
    top-level record kind, each field of a chunk header, and every 997th byte."""
    _, _, path = run
    data = path.read_bytes()
    records = _top_level_records(data)
    kinds = {op for op, _, _ in records}
    assert {0x01, 0x02, 0x03, 0x04, 0x06, 0x07, 0x08, 0x09, 0x0C, 0x0F} <= kinds, kinds
    offsets = set(range(0, len(data), 997)) | {len(data) - 1}
    for op in kinds:
        _, start, end = next(r for r in records if r[0] == op)
        offsets |= {start, start + 1, (start + end) // 2, end - 1}
    _, chunk, _ = next(r for r in records if r[0] == 0x06)
    # message_start_time, message_end_time (high and low bytes), uncompressed_size, _crc
    offsets |= {chunk + 9 + i for i in (0, 7, 8, 14, 15, 16, 24, 27)}
    missed = []
    for offset in sorted(offsets):
        bad = bytearray(data)
        bad[offset] ^= 0xFF
        flipped = tmp_path / "flipped.mcap"
        flipped.write_bytes(bytes(bad))
        try:
            vmgrasp.read_recording(flipped)
        except vmgrasp.RecordingError:
            continue
        kind = next((op for op, start, end in records if start <= offset < end), None)
        missed.append((offset, kind))
    assert not missed, f"{len(missed)} of {len(offsets)} changed bytes read as a good file: {missed[:10]}"


def rewrite(src, dst, drop_topic=None, schema_name=None, schema_text=None, metadata=True, profile_suffix=b""):
    """Copies a recording with the mcap writer, changing one thing: a channel dropped, the
    schema of the state records renamed or replaced, the metadata left out, the profile
    attachment altered."""
    with open(src, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = list(reader.iter_messages(log_time_order=False))
        attachments = list(reader.iter_attachments())
        metadata_records = list(reader.iter_metadata())
    with open(dst, "wb") as out:
        w = Writer(out)
        w.start(profile="ros2", library="test")
        schema_ids, channel_ids = {}, {}
        for sid, s in summary.schemas.items():
            name, data = s.name, s.data
            if s.name == "hand_daemon_msgs/msg/StateRecord":
                name = schema_name or name
                data = schema_text.encode() if schema_text is not None else data
            schema_ids[sid] = w.register_schema(name=name, encoding=s.encoding, data=data)
        for cid, c in summary.channels.items():
            if c.topic == drop_topic:
                continue
            channel_ids[cid] = w.register_channel(topic=c.topic, message_encoding=c.message_encoding,
                                                  schema_id=schema_ids[c.schema_id], metadata=c.metadata)
        if metadata:
            for m in metadata_records:
                w.add_metadata(m.name, m.metadata)
        for a in attachments:
            data = a.data + (profile_suffix if a.name == "profile.toml" else b"")
            w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, data)
        for _, channel, message in messages:
            if channel.id in channel_ids:
                w.add_message(channel_ids[channel.id], message.log_time, message.data, message.publish_time,
                              message.sequence)
        w.finish()


def test_a_faithful_copy_reads(tmp_path):
    copy = tmp_path / "copy.mcap"
    rewrite(FIXTURE, copy)
    a, b = vmgrasp.read_recording(copy), vmgrasp.read_recording(FIXTURE)
    np.testing.assert_array_equal(a.records.measured_q, b.records.measured_q)
    assert a.final_commands() == b.final_commands()


@pytest.mark.parametrize("topic", ["/hand_daemon/state_record", "/joint_states", "/hand_daemon/commands",
                                   "/hand_daemon/virtual_joint_states"])
def test_missing_channel(tmp_path, topic):
    bad = tmp_path / "missing.mcap"
    rewrite(FIXTURE, bad, drop_topic=topic)
    expect_error(bad, f"missing channel {topic}")


def test_unexpected_schema(tmp_path):
    bad = tmp_path / "renamed.mcap"
    rewrite(FIXTURE, bad, schema_name="hand_daemon_msgs/msg/OtherRecord")
    expect_error(bad, "channel /hand_daemon/state_record", "unexpected schema 'hand_daemon_msgs/msg/OtherRecord'")
    # The right name, another layout (a field's type changed).
    with open(FIXTURE, "rb") as f:
        text = next(s for s in make_reader(f).get_summary().schemas.values()
                    if s.name == "hand_daemon_msgs/msg/StateRecord").data.decode()
    assert "float64 energy_j" in text
    bad = tmp_path / "relayout.mcap"
    rewrite(FIXTURE, bad, schema_text=text.replace("float64 energy_j", "float32 energy_j"))
    expect_error(bad, "not StateRecord layout version 1", "float32 energy_j", "float64 energy_j")


def test_not_a_hand_daemon_recording_and_altered_attachment(tmp_path):
    bad = tmp_path / "nometa.mcap"
    rewrite(FIXTURE, bad, metadata=False)
    expect_error(bad, "no metadata record 'hand_daemon'")
    bad = tmp_path / "altered.mcap"
    rewrite(FIXTURE, bad, profile_suffix=b"\n# edited\n")
    expect_error(bad, "attachment profile.toml", "CRC-32")
