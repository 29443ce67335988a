"""An outside flight controller for the attitude-rt quadrotor plant: a cascaded PID.

    python3 flight_controller.py [--prefix P]

Start it next to `attitude-rt plant --world quadrotor --prefix P` (docs/outside-controller.md,
"A flight controller for the quadrotor", has the commands); it tells the plant who it is on
P/identity, answers each state with four rotor-speed commands that fly the reference the state
carries, and stops after the plant's last sample. The law is in flight_pid.py, the answering
rules in answering.py. It publishes no diagnostics: the plant judges it from its own truth.
"""

import argparse
import sys

from answering import serve
from attitude_rt_wire import DEFAULT_PREFIX, QuadrotorStateSample, RotorSample
from flight_pid import DEFAULT_INERTIA, FlightController, identity


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--prefix", default=DEFAULT_PREFIX)
    parser.add_argument("--inertia", type=float, nargs=3, default=DEFAULT_INERTIA, metavar=("IXX", "IYY", "IZZ"), help="the airframe's inertia [kg m^2]")
    parser.add_argument("--timeout", type=float, default=10.0, help="give up after this long without a state [s]")
    args = parser.parse_args()
    controller = FlightController(tuple(args.inertia))
    return serve(args.prefix, QuadrotorStateSample, RotorSample, controller, identity("flight_controller.py"), args.timeout, "flight_controller")


if __name__ == "__main__":
    sys.exit(main())
