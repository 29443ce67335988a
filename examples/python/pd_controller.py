"""An external controller for the attitude-rt plant: a PD law tracking the plant's reference.

    python3 pd_controller.py [--prefix P] [--kp 400] [--kd 40]

Start it next to `attitude-rt plant --prefix P` (docs/outside-controller.md has the commands);
it tells the plant who it is on P/identity, answers each state with a torque that makes each
angle track the reference psi1 the state carries, and stops after the plant's last sample. The
answering rules (republished states, seq 0, out of order) are in pd_law.py. It publishes no
diagnostics: the plant judges it from its own state.
"""

import argparse
import sys

from attitude_rt_wire import (
    DEFAULT_PREFIX,
    IdentitySample,
    StateSample,
    TorqueSample,
    create_node,
    monotonic_ns,
    open_notifier,
    open_service,
)
from pd_law import DEFAULT_KD, DEFAULT_KP, CPdController, PdController, identity


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--prefix", default=DEFAULT_PREFIX)
    parser.add_argument("--kp", type=float, default=DEFAULT_KP, help="stiffness [1/s^2] of the tracking error")
    parser.add_argument("--kd", type=float, default=DEFAULT_KD, help="damping [1/s] of the tracking error")
    parser.add_argument("--timeout", type=float, default=10.0, help="give up after this long without a state [s]")
    parser.add_argument("--c-law", metavar="LIB", help="answer with the C controller of examples/c/pd_answer.c built as this shared library")
    args = parser.parse_args()

    node = create_node()
    states = open_service(node, f"{args.prefix}/state", StateSample).subscriber_builder().create()
    torques = open_service(node, f"{args.prefix}/torque", TorqueSample).publisher_builder().create()
    # Wakes a plant that waits for the torque's event (--wait event or hybrid).
    torque_sent = open_notifier(node, f"{args.prefix}/torque")
    identities = open_service(node, f"{args.prefix}/identity", IdentitySample).publisher_builder().create()
    me = identity("pd_answer.c" if args.c_law else "pd_controller.py", args.kp, args.kd)

    controller = CPdController(args.c_law, args.kp, args.kd) if args.c_law else PdController(args.kp, args.kd)
    introduced = False
    last_heard = monotonic_ns()
    while monotonic_ns() - last_heard < args.timeout * 1e9:
        sample = states.receive()
        if sample is None:
            continue
        state = sample.payload().contents
        last_heard = monotonic_ns()
        restarts = controller.restarts
        answer = controller.answer(state, monotonic_ns())
        last = controller.is_last(state)
        del sample
        if answer is None:
            continue
        torques.send_copy(answer)
        torque_sent.notify()
        # Once a plant is there (its state came), and again for a new plant.
        if not introduced or controller.restarts != restarts:
            identities.send_copy(me)
            introduced = True
        if last:
            print(f"pd_controller: answered {controller.answered} states, {controller.answered_again} again, {controller.restarts} restarts")
            return 0
    print(f"pd_controller: no state for {args.timeout} s after {controller.answered} answers", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
