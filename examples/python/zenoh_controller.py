"""A controller on another host that speaks only Zenoh: a PD law on every state sample of a plant
behind `attitude-gateway --side plant`.

    python3 zenoh_controller.py --connect tcp/PLANT_HOST:7447 [--prefix P] [--kp 25] [--kd 4]

Needs the `eclipse-zenoh` package (1.10.2, the version the gateway is built with) and nothing of
iceoryx2: the gateway puts every state sample, its bytes unchanged (docs/wire-format.md), on the
key expression `attitude-rt/P/state` and forwards what arrives on `attitude-rt/P/torque` to the
plant. The answer echoes the state's seq and publish time; its own `t_pub_ns` is this host's
clock, so the plant runs with `--peer-clock other`. A state the plant republished after a
silence (lockstep, not PACED) gets the same answer again: the first one was lost on the way.
It publishes no diagnostics: the plant judges it from its own state.
"""

import argparse
import ctypes
import json
import sys
import threading
import time

import zenoh

from attitude_rt_wire import (
    DEFAULT_PREFIX,
    STATE_FLAG_LAST,
    STATE_FLAG_PACED,
    TORQUE_STATUS_OK,
    WIRE_VERSION,
    StateSample,
    TorqueSample,
    monotonic_ns,
)
from pd_law import pd_torque



class PdController:
    """Answers state samples (bytes) with torque samples (bytes)."""

    def __init__(self, kp: float, kd: float, clock_offset_ns: int):
        self.kp, self.kd, self.clock_offset_ns = kp, kd, clock_offset_ns
        self.last_seq = None
        self.last_answer = None
        self.answered = 0
        self.answered_again = 0
        self.refused = 0

    def answer(self, payload: bytes):
        """The torque sample for one state sample and whether the state was the run's last, or
        None for a state not to answer."""
        if len(payload) != ctypes.sizeof(StateSample):
            self.refused += 1
            return None
        state = StateSample.from_buffer_copy(payload)
        if state.version != WIRE_VERSION:
            self.refused += 1
            return None
        last = bool(state.flags & STATE_FLAG_LAST)
        if self.last_seq is not None and state.seq == self.last_seq:
            # Republished by a lockstep plant (seq 0 included): the first answer was lost.
            if state.flags & STATE_FLAG_PACED:
                return None
            self.answered_again += 1
            return self.last_answer, last
        if self.last_seq is not None and 0 < state.seq < self.last_seq:
            return None
        self.last_seq = state.seq
        answer = TorqueSample(version=WIRE_VERSION, status=TORQUE_STATUS_OK, seq=state.seq, state_t_pub_ns=state.t_pub_ns)
        answer.torque[:] = pd_torque(state, self.kp, self.kd)
        answer.t_pub_ns = monotonic_ns() + self.clock_offset_ns
        self.last_answer = bytes(answer)
        self.answered += 1
        return self.last_answer, last


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--prefix", default=DEFAULT_PREFIX)
    parser.add_argument("--connect", action="append", required=True, help="Zenoh endpoint of the plant's gateway (repeatable)")
    parser.add_argument("--kp", type=float, default=25.0, help="stiffness [1/s^2] of the closed loop")
    parser.add_argument("--kd", type=float, default=4.0, help="damping [1/s] of the closed loop")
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
    session = zenoh.open(config)
    torques = session.declare_publisher(
        f"attitude-rt/{args.prefix}/torque",
        congestion_control=zenoh.CongestionControl.DROP,
        priority=zenoh.Priority.REAL_TIME,
        express=True,
    )
    controller = PdController(args.kp, args.kd, int(args.clock_offset_s * 1e9))
    heard = {"last": monotonic_ns()}
    done = threading.Event()

    def on_state(sample):
        heard["last"] = monotonic_ns()
        answer = controller.answer(sample.payload.to_bytes())
        if answer is None:
            return
        payload, last = answer
        torques.put(payload)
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
        f"refused {controller.refused}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
