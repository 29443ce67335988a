"""The PD controller of the examples, written from docs/wire-format.md alone: a law that makes
each angle track the plant's reference psi1 (every state sample carries it, with its rate psi2,
the judge's limits and the nominal airframe), and the answering rules of the wire."""

import math

from answering import RuleKeeper
from attitude_rt_wire import WIRE_VERSION, IdentitySample, TorqueSample

# Gains that pass the judge of the default scenario at 1 kHz (docs/outside-controller.md).
DEFAULT_KP = 400.0
DEFAULT_KD = 40.0


class PdLaw:
    """Per axis, the angular acceleration psi2' + kp*(psi1 - x1) + kd*(psi2 - x2), as a torque
    through the nominal airframe's acceleration per torque l/I, within the torque limit. psi2' is
    the difference of the last two reference rates (zero at the first sample)."""

    def __init__(self, kp: float, kd: float):
        self.kp = kp
        self.kd = kd
        self.last_rate = None

    def restart(self):
        """Forgets the previous sample (a new plant started over)."""
        self.last_rate = None

    def torque(self, state):
        """The torque [N m] per axis answering `state`; called once per new state, in order."""
        dt = state.period_ns * 1e-9
        rate = list(state.reference_rate)
        accel = [0.0] * 3 if self.last_rate is None else [(rate[i] - self.last_rate[i]) / dt for i in range(3)]
        self.last_rate = rate
        torque = []
        for i in range(3):
            wanted = accel[i] + self.kp * (state.reference_angle[i] - state.angle[i]) + self.kd * (rate[i] - state.rate[i])
            limit = state.torque_limit[i]
            torque.append(max(-limit, min(limit, wanted * state.inertia[i] / state.arm_length)))
        return torque


def identity(name: str, kp: float, kd: float) -> IdentitySample:
    """What the example tells the plant about itself."""
    return IdentitySample.of(name, "pd", "1", f"psi-tracking PD, kp {kp}, kd {kd}")


# Roll, pitch and every set-point must lie inside (-pi/2, pi/2) (docs/wire-format.md, R2).
ANGLE_RANGE = math.pi / 2


def usable(state) -> bool:
    """Rule R2 of docs/wire-format.md ("Answering rules"): this wire version, every value
    finite, roll, pitch and the set-points inside (-pi/2, pi/2), and a period (this law takes dt
    from period_ns, so any period above 0 is its own)."""
    values = list(state.angle) + list(state.rate) + list(state.applied_torque) + list(state.setpoint)
    if state.version != WIRE_VERSION or not all(math.isfinite(v) for v in values):
        return False
    if any(abs(a) >= ANGLE_RANGE for a in list(state.angle)[:2] + list(state.setpoint)):
        return False
    return state.period_ns > 0


class PdController(RuleKeeper):
    """The PD law answering state samples with torque samples by the answering rules
    (answering.py)."""

    zero = (0.0, 0.0, 0.0)

    def __init__(self, kp: float, kd: float):
        super().__init__()
        self.law = PdLaw(kp, kd)

    usable = staticmethod(usable)

    @staticmethod
    def measurement(state):
        """What makes two samples of one seq the same state published twice."""
        return (state.t_sim_ns, tuple(state.angle), tuple(state.rate), tuple(state.setpoint))

    def step(self, state):
        """The law's torque for a new state."""
        return self.law.torque(state)

    def restart_law(self):
        """A new plant: the law starts over."""
        self.law.restart()

    @staticmethod
    def command_sample(state, torque, now_ns: int, status: int) -> TorqueSample:
        """The torque sample answering `state`."""
        answer = TorqueSample(version=WIRE_VERSION, status=status, seq=state.seq, state_t_pub_ns=state.t_pub_ns, t_pub_ns=now_ns)
        answer.torque[:] = torque
        return answer


class CPdController:
    """The same controller in C (examples/c/pd_answer.c, built as a shared library `library`),
    called through ctypes: the answers are the Python controller's, bit for bit."""

    def __init__(self, library: str, kp: float, kd: float):
        import ctypes

        self.lib = ctypes.CDLL(library)
        self.lib.pd_size.restype = ctypes.c_ulong
        self.lib.pd_init.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double]
        self.lib.pd_answer.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_uint64, ctypes.c_void_p]
        self.lib.pd_answer.restype = ctypes.c_int
        self.lib.pd_counts.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        self.state = ctypes.create_string_buffer(self.lib.pd_size())
        self.lib.pd_init(self.state, kp, kd)
        self.counts = (ctypes.c_ulonglong * 4)()

    def answer(self, state, now_ns: int):
        """The TorqueSample answering `state` at `now_ns`, or None for a state not to answer."""
        import ctypes

        answer = TorqueSample()
        if not self.lib.pd_answer(self.state, ctypes.byref(state), now_ns, ctypes.byref(answer)):
            return None
        return answer

    def _count(self, i: int) -> int:
        self.lib.pd_counts(self.state, self.counts)
        return self.counts[i]

    @property
    def answered(self) -> int:
        """States stepped on."""
        return self._count(0)

    @property
    def answered_again(self) -> int:
        """Republished states answered again."""
        return self._count(1)

    @property
    def restarts(self) -> int:
        """New plants found."""
        return self._count(2)

    is_last = staticmethod(RuleKeeper.is_last)
