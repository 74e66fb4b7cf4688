#!/usr/bin/env python3
"""Decodes a hand-daemon recording with the reference Python readers (mcap 1.6.0 +
mcap-ros2-support 0.6.0) and prints what it found as JSON. Floats are printed as their
IEEE-754 bit patterns (unsigned 64-bit integers) so the comparison in
tests/recording.rs is exact.

    python3 decode_recording.py FILE.mcap
"""
import json
import struct
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def bits(x):
    return struct.unpack("<Q", struct.pack("<d", x))[0]


def main(path):
    out = {"counts": {}, "attachments": [], "metadata": {}}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        out["profile"] = reader.get_header().profile
        for schema, channel, message, m in reader.iter_decoded_messages(log_time_order=False):
            topic = channel.topic
            out["counts"][topic] = out["counts"].get(topic, 0) + 1
            if topic == "/hand_daemon/commands":
                out["last_command"] = {"seq": message.sequence, "data": [bits(v) for v in m.data],
                                       "label": m.layout.dim[0].label}
            elif topic == "/hand_daemon/state_record":
                out["last_record"] = {
                    "seq": m.seq, "tick": m.tick, "phase": m.phase, "clock_s": bits(m.clock_s),
                    "measured_version": m.measured_version,
                    "commands": [bits(v) for v in m.commands],
                    "measured_q": [bits(v) for v in m.measured_q],
                    "input_faults": list(m.input_faults),
                }
            elif topic == "/joint_states" and "first_joint_state" not in out:
                out["first_joint_state"] = {"seq": message.sequence, "log_time": message.log_time,
                                            "name": list(m.name), "position": [bits(v) for v in m.position]}
        for a in reader.iter_attachments():
            out["attachments"].append(a.name)
        for md in reader.iter_metadata():
            out["metadata"][md.name] = dict(md.metadata)
        for channel in reader.get_summary().channels.values():
            out.setdefault("qos", {})[channel.topic] = "offered_qos_profiles" in channel.metadata
    json.dump(out, sys.stdout)
    print()


if __name__ == "__main__":
    main(sys.argv[1])
