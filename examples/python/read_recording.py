"""Reads an attitude-rt recording (`--record FILE.mcap`) with the PyPI packages `mcap` and
`mcap-ros2-support` alone: no code of ours, the ROS 2 message definitions come from the file.

    python read_recording.py FILE.mcap

prints, as JSON, the number of messages per topic and the first and last log time on each
(CLOCK_MONOTONIC ns), the metadata records' names, each
process's last live statistics snapshot (cycles, flags, histograms' names and counts, misses
by class), and the plant's published states and steps (seq, angle, rate, reference, applied
torque; in a quadrotor recording, seq, position, quaternion, rates and the rotor speeds
applied), each float
as the text of Python's repr, from which any reader recovers the exact f64 (a JSON number
need not be read back exactly). Every message of the file is decoded on the way;
docs/recording.md lists the channels and fields.
"""

import json
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

PUBLISHED = 0


def exact(values):
    """The floats as their shortest round-trip text."""
    return [repr(v) for v in values]


def state(msg):
    """A published state: the paper world's angles, or the quadrotor's pose."""
    if hasattr(msg, "position"):
        return {
            "seq": msg.seq,
            "position": exact(msg.position),
            "quaternion": exact(msg.quaternion),
            "rates": exact(msg.rates),
        }
    return {
        "seq": msg.seq,
        "angle": exact(msg.angle),
        "rate": exact(msg.rate),
        "reference_angle": exact(msg.reference_angle),
    }


def step(msg):
    """A plant step: the torque applied (paper) or the rotor speeds commanded (quadrotor)."""
    applied = "rotors" if hasattr(msg, "rotors") else "torque"
    return {"k": msg.k, "action": msg.action, applied: exact(getattr(msg, applied))}


def main(path):
    counts, log_time_span = {}, {}
    states, steps, last_stats = [], [], {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, msg in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            low, high = log_time_span.get(channel.topic, (message.log_time, message.log_time))
            log_time_span[channel.topic] = (min(low, message.log_time), max(high, message.log_time))
            if channel.topic == "/plant/state" and msg.event == PUBLISHED:
                states.append(state(msg))
            elif channel.topic == "/plant/step":
                steps.append(step(msg))
            elif channel.topic in ("/plant/stats", "/controller/stats"):
                last_stats[channel.topic] = {
                    "seq": msg.seq,
                    "cycles": msg.cycles,
                    "flags": msg.flags,
                    "histogram": list(msg.histogram),
                    "total_count": list(msg.total_count),
                    "misses": list(msg.misses),
                }
        metadata = sorted(m.name for m in reader.iter_metadata())
    json.dump(
        {
            "counts": counts,
            "log_time_span": log_time_span,
            "metadata": metadata,
            "last_stats": last_stats,
            "states": states,
            "steps": steps,
        },
        sys.stdout,
    )


if __name__ == "__main__":
    main(sys.argv[1])
