"""A controller on another host that speaks only Zenoh: the PD law of pd_law.py, tracking the
reference of a plant behind `attitude-gateway --side plant`.

    python3 zenoh_controller.py --connect tls/PLANT_HOST:7447 --keys DIR [--prefix P] [--kp 400] [--kd 40]

With `--keys DIR` (the controller's directory of `attitude-gateway keys`: ca.pem, cert.pem,
key.pem) it joins a plant gateway started with `--keys` over mutual TLS, as the controller: the
gateway's access control lets that certificate take states and answer with torques and an
identity. Without it, plain TCP, which a gateway takes off loopback only with `--insecure`.

Needs the `eclipse-zenoh` package (1.10.2, the version the gateway is built with) and nothing of
iceoryx2: the gateway puts every state sample, its bytes unchanged (docs/wire-format.md), on the
key expression `attitude-rt/P/state` and forwards what arrives on `attitude-rt/P/torque` to the
plant, and `attitude-rt/P/identity` to the plant's P/identity. The answer echoes the state's seq
and publish time; its own `t_pub_ns` is this host's clock, so the plant runs with `--peer-clock
other`. The answering rules (republished states, seq 0, out of order) are in pd_law.py. It
publishes no diagnostics: the plant judges it from its own state.
"""

import argparse
import ctypes
import json
import os
import sys
import threading
import time

import zenoh

from attitude_rt_wire import DEFAULT_PREFIX, StateSample, monotonic_ns
from pd_law import DEFAULT_KD, DEFAULT_KP, PdController, identity


class ZenohPdController:
    """Answers state samples (bytes) with torque samples (bytes), stamped on this host's clock."""

    def __init__(self, kp: float, kd: float, clock_offset_ns: int):
        self.controller = PdController(kp, kd)
        self.clock_offset_ns = clock_offset_ns
        self.malformed = 0

    def answer(self, payload: bytes):
        """The torque sample for one state sample and whether the state was the run's last, or
        None for a state not to answer."""
        if len(payload) != ctypes.sizeof(StateSample):
            self.malformed += 1
            return None
        state = StateSample.from_buffer_copy(payload)
        answer = self.controller.answer(state, monotonic_ns() + self.clock_offset_ns)
        if answer is None:
            return None
        return bytes(answer), self.controller.is_last(state)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--prefix", default=DEFAULT_PREFIX)
    parser.add_argument("--connect", action="append", required=True, help="Zenoh endpoint of the plant's gateway (repeatable)")
    parser.add_argument("--keys", help="the controller's keys (ca.pem, cert.pem, key.pem) for mutual TLS on tls/ endpoints")
    parser.add_argument("--kp", type=float, default=DEFAULT_KP, help="stiffness [1/s^2] of the tracking error")
    parser.add_argument("--kd", type=float, default=DEFAULT_KD, help="damping [1/s] of the tracking error")
    parser.add_argument("--timeout", type=float, default=10.0, help="give up after this long without a state [s]")
    parser.add_argument(
        "--clock-offset-s", type=float, default=0.0,
        help="add this to every time stamp, as a host whose clock started elsewhere would (tests)",
    )
    args = parser.parse_args()

    config = zenoh.Config()
    config.insert_json5("mode", '"peer"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("connect/endpoints", json.dumps(args.connect))
    config.insert_json5("listen/endpoints", "[]")
    if args.keys:
        tls = "transport/link/tls/"
        config.insert_json5(tls + "root_ca_certificate", json.dumps(os.path.join(args.keys, "ca.pem")))
        config.insert_json5(tls + "connect_certificate", json.dumps(os.path.join(args.keys, "cert.pem")))
        config.insert_json5(tls + "connect_private_key", json.dumps(os.path.join(args.keys, "key.pem")))
        config.insert_json5(tls + "enable_mtls", "true")
        # The loop's CA signs two certificates; which side a peer is, its common name says.
        config.insert_json5(tls + "verify_name_on_connect", "false")
    session = zenoh.open(config)
    torques = session.declare_publisher(
        f"attitude-rt/{args.prefix}/torque",
        congestion_control=zenoh.CongestionControl.DROP,
        priority=zenoh.Priority.REAL_TIME,
        express=True,
    )
    identities = session.declare_publisher(f"attitude-rt/{args.prefix}/identity")
    me = bytes(identity("zenoh_controller.py", args.kp, args.kd))
    zenoh_controller = ZenohPdController(args.kp, args.kd, int(args.clock_offset_s * 1e9))
    controller = zenoh_controller.controller
    heard = {"last": monotonic_ns(), "restarts": None}
    done = threading.Event()

    def on_state(sample):
        heard["last"] = monotonic_ns()
        answer = zenoh_controller.answer(sample.payload.to_bytes())
        if answer is None:
            return
        payload, last = answer
        torques.put(payload)
        # Once a plant is there (its state came), and again for a new plant.
        if heard["restarts"] != controller.restarts:
            identities.put(me)
            heard["restarts"] = controller.restarts
        if last:
            done.set()

    states = session.declare_subscriber(f"attitude-rt/{args.prefix}/state", on_state)
    while not done.wait(0.05):
        if monotonic_ns() - heard["last"] > args.timeout * 1e9:
            print(f"zenoh_controller: no state for {args.timeout} s after {controller.answered} answers", file=sys.stderr)
            return 1
    # The last answer is on its way; give Zenoh a moment before the session closes.
    time.sleep(0.2)
    states.undeclare()
    session.close()
    print(
        f"zenoh_controller: answered {controller.answered} states, {controller.answered_again} again, "
        f"refused {controller.refused + zenoh_controller.malformed}, {controller.restarts} restarts"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
