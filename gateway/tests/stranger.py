"""A stranger on the loop's network, for tests/strangers.rs: a Zenoh peer (the eclipse-zenoh
package) that connects to a gateway's endpoints, subscribes to every key of the loop, and for
every state the plant published (hex lines on stdin, which the test reads off the plant's own
host) puts what would move the airframe: a torque answering it with its seq and echo, or a
forged state. Prints `ready` once its session is open and its subscriber and publisher are
declared, and a JSON line of what it received and put when stdin ends.

    python3 stranger.py --prefix P --connect EP... [--ca F] [--cert F --key F] --put torque|state
"""

import argparse
import ctypes
import json
import os
import sys
import threading

import zenoh

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../examples/python"))
from attitude_rt_wire import StateSample, TorqueSample, monotonic_ns  # noqa: E402

WIRE_VERSION = 3
TORQUE_STATUS_OK = 0


def config_of(args) -> zenoh.Config:
    """A peer that only connects, with whatever certificate the stranger holds."""
    config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("listen/endpoints", "[]")
    config.insert_json5("connect/endpoints", json.dumps(args.connect))
    config.insert_json5("connect/exit_on_failure", "false")
    tls = "transport/link/tls/"
    if args.ca:
        config.insert_json5(tls + "root_ca_certificate", json.dumps(args.ca))
        config.insert_json5(tls + "verify_name_on_connect", "false")
    if args.cert:
        config.insert_json5(tls + "enable_mtls", "true")
        config.insert_json5(tls + "connect_certificate", json.dumps(args.cert))
        config.insert_json5(tls + "connect_private_key", json.dumps(args.key))
    return config


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--prefix", required=True)
    parser.add_argument("--connect", action="append", required=True)
    parser.add_argument("--ca")
    parser.add_argument("--cert")
    parser.add_argument("--key")
    parser.add_argument("--put", choices=["torque", "state"], required=True)
    args = parser.parse_args()
    session = zenoh.open(config_of(args))
    received = {"samples": 0}
    lock = threading.Lock()

    def on_sample(_sample):
        with lock:
            received["samples"] += 1

    # Only what comes from elsewhere counts, and what it puts goes only elsewhere.
    subscriber = session.declare_subscriber(f"attitude-rt/{args.prefix}/**", on_sample, allowed_origin=zenoh.Locality.REMOTE)
    publisher = session.declare_publisher(f"attitude-rt/{args.prefix}/{args.put}", allowed_destination=zenoh.Locality.REMOTE)
    print("ready", flush=True)
    puts, peers = 0, set()
    for line in sys.stdin:
        state = StateSample.from_buffer_copy(bytes.fromhex(line.strip()))
        if args.put == "torque":
            torque = TorqueSample(WIRE_VERSION, TORQUE_STATUS_OK, state.seq, state.t_pub_ns, monotonic_ns())
            torque.torque[:] = [0.4, -0.4, 0.4]
            publisher.put(bytes(torque))
        else:
            # The next state, early: a controller that took it would answer a state to come.
            state.seq += 1
            state.t_pub_ns = monotonic_ns()
            publisher.put(bytes(state))
        puts += 1
        peers.update(str(z) for z in session.info.peers_zid())
    subscriber.undeclare()
    session.close()
    with lock:
        print(json.dumps({"received": received["samples"], "puts": puts, "peers": len(peers)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
