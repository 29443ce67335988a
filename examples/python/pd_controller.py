"""An external controller for the attitude-rt plant: a PD law tracking the plant's reference.

    python3 pd_controller.py [--prefix P] [--kp 400] [--kd 40]

Start it next to `attitude-rt plant --prefix P` (docs/outside-controller.md has the commands);
it tells the plant who it is on P/identity, answers each state with a torque that makes each
angle track the reference psi1 the state carries, and stops after the plant's last sample. The
answering rules (republished states, seq 0, out of order) are in answering.py. It publishes no
diagnostics: the plant judges it from its own state.
"""

import argparse
import sys

from answering import serve
from attitude_rt_wire import DEFAULT_PREFIX, StateSample, TorqueSample
from pd_law import DEFAULT_KD, DEFAULT_KP, CPdController, PdController, identity


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--prefix", default=DEFAULT_PREFIX)
    parser.add_argument("--kp", type=float, default=DEFAULT_KP, help="stiffness [1/s^2] of the tracking error")
    parser.add_argument("--kd", type=float, default=DEFAULT_KD, help="damping [1/s] of the tracking error")
    parser.add_argument("--timeout", type=float, default=10.0, help="give up after this long without a state [s]")
    parser.add_argument("--c-law", metavar="LIB", help="answer with the C controller of examples/c/pd_answer.c built as this shared library")
    args = parser.parse_args()
    me = identity("pd_answer.c" if args.c_law else "pd_controller.py", args.kp, args.kd)
    controller = CPdController(args.c_law, args.kp, args.kd) if args.c_law else PdController(args.kp, args.kd)
    return serve(args.prefix, StateSample, TorqueSample, controller, me, args.timeout, "pd_controller")


if __name__ == "__main__":
    sys.exit(main())
