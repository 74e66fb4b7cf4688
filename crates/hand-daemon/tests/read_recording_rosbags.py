#!/usr/bin/env python3
"""Reads a hand-daemon recording with an independent reader -- PyPI ``rosbags`` (pure Python,
its own MCAP parser, message types built from the ``ros2msg`` schemas in the file, its own
``offered_qos_profiles`` parser) -- and checks each chunk's zstd frame with PyPI ``zstandard``.
Prints what it found as JSON; crates/hand-daemon/tests/recording.rs compares it with the
daemon's run summary. Floats are printed as their IEEE-754 bit patterns (unsigned 64-bit
integers) so that the comparison is exact.

    python3 read_recording_rosbags.py FILE.mcap
"""
import json
import struct
import sys
from pathlib import Path

import zstandard
from rosbags.highlevel import AnyReader


def bits(x):
    return struct.unpack("<Q", struct.pack("<d", x))[0]


def chunks(path):
    """Each chunk record's header fields, its zstd frame's declared content size (None when the
    frame header does not carry one) and the size `zstandard` decompresses it to without a size
    hint (or its error). MCAP layout: magic (8 bytes), then records of
    opcode (u8), length (u64) and content; a Chunk (0x06) starts with message_start_time,
    message_end_time, uncompressed_size (u64 each), uncompressed_crc (u32), compression
    (u32 length + text) and the records (u64 length + bytes)."""
    data = Path(path).read_bytes()
    pos, out = 8, []
    while pos + 9 <= len(data):
        op, length = data[pos], struct.unpack_from("<Q", data, pos + 1)[0]
        body = pos + 9
        if op == 0x06:
            _, _, uncompressed, _ = struct.unpack_from("<QQQI", data, body)
            n = struct.unpack_from("<I", data, body + 28)[0]
            compression = data[body + 32 : body + 32 + n].decode()
            size = struct.unpack_from("<Q", data, body + 32 + n)[0]
            frame = data[body + 40 + n : body + 40 + n + size]
            chunk = {"compression": compression, "uncompressed_size": uncompressed, "frame_content_size": None,
                     "decompressed_size": None, "error": None}
            if compression == "zstd":
                declared = zstandard.get_frame_parameters(frame).content_size
                if declared != zstandard.CONTENTSIZE_UNKNOWN:
                    chunk["frame_content_size"] = declared
                # Without a size hint, as readers built on `zstandard` decompress a chunk: it
                # needs the content size in the frame header.
                try:
                    chunk["decompressed_size"] = len(zstandard.ZstdDecompressor().decompress(frame))
                except zstandard.ZstdError as e:
                    chunk["error"] = str(e)
            out.append(chunk)
        if op == 0x02:  # footer
            break
        pos = body + length
    return out


def qos(profile):
    return {
        "history": profile.history.name,
        "depth": profile.depth,
        "reliability": profile.reliability.name,
        "durability": profile.durability.name,
        "deadline": [profile.deadline.sec, profile.deadline.nsec],
        "lifespan": [profile.lifespan.sec, profile.lifespan.nsec],
        "liveliness": profile.liveliness.name,
        "liveliness_lease_duration": [profile.liveliness_lease_duration.sec, profile.liveliness_lease_duration.nsec],
        "avoid_ros_namespace_conventions": profile.avoid_ros_namespace_conventions,
    }


def main(path):
    out = {"topics": {}, "chunks": chunks(path)}
    with AnyReader([Path(path)]) as reader:
        out["start_time"], out["end_time"] = reader.start_time, reader.end_time
        for c in reader.connections:
            out["topics"][c.topic] = {
                "msgtype": c.msgtype,
                "qos": [qos(p) for p in c.ext.offered_qos_profiles],
                "count": 0,
            }
        for c, log_time, raw in reader.messages():
            t = out["topics"][c.topic]
            m = reader.deserialize(raw, c.msgtype)
            t["count"] += 1
            t.setdefault("first_log_time", log_time)
            t["last_log_time"] = log_time
            if c.msgtype == "sensor_msgs/msg/JointState":
                stamp = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                t["header_stamp_equals_log_time"] = t.get("header_stamp_equals_log_time", True) and stamp == log_time
                t["last"] = {"name": list(m.name), "position": [bits(v) for v in m.position],
                             "velocity": [bits(v) for v in m.velocity]}
            elif c.msgtype == "std_msgs/msg/Float64MultiArray":
                t["last"] = {"data": [bits(v) for v in m.data], "label": m.layout.dim[0].label}
            elif c.msgtype == "hand_daemon_msgs/msg/StateRecord":
                t["last"] = {"seq": int(m.seq), "tick": int(m.tick), "phase": int(m.phase),
                             "clock_s": bits(m.clock_s), "time_s": bits(m.time_s),
                             "commands": [bits(v) for v in m.commands]}
    json.dump(out, sys.stdout)
    print()


if __name__ == "__main__":
    main(sys.argv[1])
