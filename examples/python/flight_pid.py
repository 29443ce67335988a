"""A cascaded PID flight controller for the quadrotor wire, written from docs/wire-format.md and
docs/outside-controller.md alone: position -> attitude -> body rates -> mixer, answering by the
rules of the wire (answering.py). World frame z up, body frame FLU, Euler angles intrinsic ZYX."""

import math

from answering import RuleKeeper
from attitude_rt_wire import QUAD_FLAG_ATTITUDE, QUADROTOR_WIRE_VERSION, IdentitySample, RotorSample

# The airframe's inertia, which the state sample does not carry: quadrotor-model.md §2
# (Ixx = Iyy, Izz) [kg m^2].
DEFAULT_INERTIA = (4.856e-3, 4.856e-3, 8.801e-3)


class Gains:
    """The cascade's gains: per world axis x, y, z for position; per body axis for the rest."""

    def __init__(self):
        self.kp_position = (4.0, 4.0, 9.0)  # [1/s^2]
        self.kd_position = (4.0, 4.0, 6.0)  # [1/s]
        self.ki_position = (1.0, 1.0, 2.0)  # [1/s^3]
        self.max_integral = 2.0  # |ki * integral| per axis [m/s^2]
        self.integral_zone = 0.25  # the position integral grows only this near the reference [m]
        self.max_accel = 5.0  # |a_d| per axis [m/s^2]
        self.max_tilt = 0.5  # commanded roll, pitch [rad]
        self.k_attitude = (8.0, 8.0, 4.0)  # attitude error -> rate set-point [1/s]
        self.max_rate = (3.0, 3.0, 2.0)  # rate set-points [rad/s]
        self.k_rate = (20.0, 20.0, 10.0)  # rate error -> angular acceleration [1/s]
        self.ki_rate = (10.0, 10.0, 5.0)  # [1/s^2]
        self.max_rate_integral = 5.0  # |ki * integral| per axis [rad/s^2]


def clip(v: float, limit: float) -> float:
    return max(-limit, min(limit, v))


def wrap(angle: float) -> float:
    """The angle in (-pi, pi]."""
    return math.atan2(math.sin(angle), math.cos(angle))


def allocation(state):
    """The 4x4 matrix from the squared rotor speeds to (T, tau_x, tau_y, tau_z), from the
    state's airframe: rotor i at r_i (layout 0 '+': rotor 1 on +x_B; 1 'x': front-left; numbered
    clockwise seen from above), thrust k w^2, reaction torque -s_i b w^2 (quadrotor-model.md §3)."""
    l, k, b = state.arm_length, state.thrust_coefficient, state.torque_coefficient
    if state.layout == 0:
        positions = [(l, 0.0), (0.0, -l), (-l, 0.0), (0.0, l)]
    else:
        a = l * math.sqrt(0.5)
        positions = [(a, a), (a, -a), (-a, -a), (-a, a)]
    columns = [(k, y * k, -x * k, -s * b) for (x, y), s in zip(positions, state.spin)]
    return [[columns[i][row] for i in range(4)] for row in range(4)]


def inverse(m):
    """The inverse of a 4x4 matrix by Gauss-Jordan elimination with partial pivoting."""
    n = len(m)
    a = [list(row) + [1.0 if i == j else 0.0 for j in range(n)] for i, row in enumerate(m)]
    for col in range(n):
        pivot = max(range(col, n), key=lambda r: abs(a[r][col]))
        if abs(a[pivot][col]) < 1e-300:
            raise ValueError("the rotor layout and spin set cannot be inverted")
        a[col], a[pivot] = a[pivot], a[col]
        p = a[col][col]
        a[col] = [v / p for v in a[col]]
        for r in range(n):
            if r != col and a[r][col] != 0.0:
                f = a[r][col]
                a[r] = [v - f * w for v, w in zip(a[r], a[col])]
    return [row[n:] for row in a]


class FlightPid:
    """Position PID (its integral growing only near the reference) -> desired acceleration ->
    roll, pitch and thrust; attitude P -> body-rate
    set-points; rate PI -> body torques; the inverse of the allocation -> rotor speeds, each
    clipped to [omega_min, omega_max] (no priority between the axes)."""

    def __init__(self, inertia=DEFAULT_INERTIA, gains: Gains = None):
        self.inertia = inertia
        self.gains = gains or Gains()
        self.restart()

    def restart(self):
        """Forgets the integrals and the mixer (a new plant started over)."""
        self.position_integral = [0.0, 0.0, 0.0]
        self.rate_integral = [0.0, 0.0, 0.0]
        self.mixer = None

    def rotors(self, state):
        """The rotor-speed commands [rad/s] answering `state`; called once per new state, in order."""
        dt = state.period_ns * 1e-9
        g = self.gains
        if self.mixer is None:
            self.mixer = inverse(allocation(state))
        accel = []
        for i in range(3):
            error = state.reference_position[i] - state.position[i]
            wanted = state.reference_acceleration[i] + g.kp_position[i] * error
            wanted += g.kd_position[i] * (state.reference_velocity[i] - state.velocity[i]) + self.position_integral[i]
            accel.append(clip(wanted, g.max_accel))
            if abs(error) < g.integral_zone:
                self.position_integral[i] = clip(self.position_integral[i] + g.ki_position[i] * error * dt, g.max_integral)
        roll, pitch, yaw = state.euler
        psi = state.reference_yaw
        forward = math.cos(psi) * accel[0] + math.sin(psi) * accel[1]
        left = -math.sin(psi) * accel[0] + math.cos(psi) * accel[1]
        up = state.gravity + accel[2]
        norm = math.sqrt(forward * forward + left * left + up * up)
        wanted = [clip(math.asin(clip(-left / norm, 1.0)), g.max_tilt), clip(math.atan2(forward, up), g.max_tilt), psi]
        if state.flags & QUAD_FLAG_ATTITUDE:
            wanted = list(state.reference_attitude)
        thrust = state.mass * up / (math.cos(roll) * math.cos(pitch))
        thrust = max(0.0, min(thrust, 4.0 * state.thrust_coefficient * state.omega_max**2))
        errors = [wanted[0] - roll, wanted[1] - pitch, wrap(wanted[2] - yaw)]
        torque = []
        for i in range(3):
            rate_setpoint = clip(g.k_attitude[i] * errors[i], g.max_rate[i])
            rate_error = rate_setpoint - state.rates[i]
            angular = g.k_rate[i] * rate_error + self.rate_integral[i]
            self.rate_integral[i] = clip(self.rate_integral[i] + g.ki_rate[i] * rate_error * dt, g.max_rate_integral)
            torque.append(self.inertia[i] * angular)
        wrench = [thrust] + torque
        lo, hi = state.omega_min**2, state.omega_max**2
        squares = [sum(self.mixer[r][c] * wrench[c] for c in range(4)) for r in range(4)]
        return [math.sqrt(max(lo, min(hi, w2))) for w2 in squares]


def identity(name: str) -> IdentitySample:
    """What the example tells the plant about itself."""
    return IdentitySample.of(name, "cascaded_pid", "1", "cascaded PID: position -> attitude -> rates -> mixer (examples/python/flight_pid.py)")


# Roll, pitch and every flagged set-point must lie inside (-pi/2, pi/2) (docs/wire-format.md, R2).
ANGLE_RANGE = math.pi / 2


def usable(state) -> bool:
    """Rule R2 of docs/wire-format.md ("Answering rules") for the quadrotor's state: its wire
    version, every value finite, roll, pitch and the flagged set-points inside (-pi/2, pi/2),
    and a period above 0."""
    values = list(state.position) + list(state.velocity) + list(state.quaternion) + list(state.euler) + list(state.rates)
    values += list(state.gyro) + list(state.accel) + list(state.applied_rotors) + list(state.fix_position) + list(state.fix_velocity)
    values += list(state.reference_position) + list(state.reference_velocity) + list(state.reference_acceleration)
    values += list(state.reference_attitude) + [state.reference_yaw, state.fix_yaw]
    if state.version != QUADROTOR_WIRE_VERSION or not all(math.isfinite(v) for v in values):
        return False
    angles = list(state.euler)[:2] + (list(state.reference_attitude) if state.flags & QUAD_FLAG_ATTITUDE else [])
    if any(abs(a) >= ANGLE_RANGE for a in angles):
        return False
    return state.period_ns > 0


class FlightController(RuleKeeper):
    """The cascaded PID answering quadrotor state samples with rotor samples by the answering
    rules (answering.py), as pd_law.py's controller does in the paper's world."""

    zero = (0.0, 0.0, 0.0, 0.0)

    def __init__(self, inertia=DEFAULT_INERTIA):
        super().__init__()
        self.law = FlightPid(inertia)

    usable = staticmethod(usable)

    @staticmethod
    def measurement(state):
        """What makes two samples of one seq the same state published twice."""
        return (state.t_sim_ns, tuple(state.position), tuple(state.velocity), tuple(state.quaternion), tuple(state.rates))

    def step(self, state):
        """The law's rotor speeds for a new state."""
        return self.law.rotors(state)

    def restart_law(self):
        """A new plant: the law starts over."""
        self.law.restart()

    @staticmethod
    def command_sample(state, omega, now_ns: int, status: int) -> RotorSample:
        """The rotor sample answering `state`."""
        answer = RotorSample(version=QUADROTOR_WIRE_VERSION, status=status, seq=state.seq, state_t_pub_ns=state.t_pub_ns, t_pub_ns=now_ns)
        answer.omega[:] = omega
        return answer
