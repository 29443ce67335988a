"""An external controller for the attitude-rt plant: a PD law on every state sample.

    python3 pd_controller.py [--prefix P] [--kp 25] [--kd 4]

Start it next to `attitude-rt plant --prefix P`; it answers each state with a torque towards the
state's set-point that echoes the state's seq and publish time, and stops after the plant's last
sample. A state that a lockstep plant republished (its answer was lost or slow) gets the same
answer again. It publishes no diagnostics: the plant judges it from its own state.
"""

import argparse
import sys

from attitude_rt_wire import (
    DEFAULT_PREFIX,
    STATE_FLAG_LAST,
    STATE_FLAG_PACED,
    TORQUE_STATUS_OK,
    WIRE_VERSION,
    StateSample,
    TorqueSample,
    create_node,
    monotonic_ns,
    open_service,
)
from pd_law import pd_torque



def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--prefix", default=DEFAULT_PREFIX)
    parser.add_argument("--kp", type=float, default=25.0, help="stiffness [1/s^2] of the closed loop")
    parser.add_argument("--kd", type=float, default=4.0, help="damping [1/s] of the closed loop")
    parser.add_argument("--timeout", type=float, default=10.0, help="give up after this long without a state [s]")
    args = parser.parse_args()

    node = create_node()
    states = open_service(node, f"{args.prefix}/state", StateSample).subscriber_builder().create()
    torques = open_service(node, f"{args.prefix}/torque", TorqueSample).publisher_builder().create()

    answered = 0
    last_seq = None
    last_answer = None
    last_heard = monotonic_ns()
    while monotonic_ns() - last_heard < args.timeout * 1e9:
        sample = states.receive()
        if sample is None:
            continue
        state = sample.payload().contents
        last_heard = monotonic_ns()
        if state.version != WIRE_VERSION:
            print(f"refusing a state of wire version {state.version}", file=sys.stderr)
            return 1
        # A state a lockstep plant republished after a silence (seq 0 included): our answer was
        # lost or slow; it gets the same one again. An older one is out of order; seq 0 after
        # others is a plant that started over.
        if last_seq is not None and state.seq == last_seq:
            if not state.flags & STATE_FLAG_PACED:
                torques.send_copy(last_answer)
            continue
        if last_seq is not None and 0 < state.seq < last_seq:
            continue
        last_seq = state.seq
        answer = TorqueSample(version=WIRE_VERSION, status=TORQUE_STATUS_OK, seq=state.seq, state_t_pub_ns=state.t_pub_ns)
        answer.torque[:] = pd_torque(state, args.kp, args.kd)
        answer.t_pub_ns = monotonic_ns()
        torques.send_copy(answer)
        last_answer = answer
        answered += 1
        last = state.flags & STATE_FLAG_LAST
        del sample
        if last:
            print(f"pd_controller: answered {answered} states")
            return 0
    print(f"pd_controller: no state for {args.timeout} s after {answered} answers", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
