"""The attitude-rt wire format (version 3) as ctypes structures, and the service settings.

Layout-compatible with wire/src/samples.rs and wire/include/attitude_rt.h; documented in
docs/wire-format.md. The services (`open_service`, `create_node`) need the `iceoryx2` package at
exactly the Rust crate's version, 0.10.0; the structures alone need nothing (a client on Zenoh,
`zenoh_controller.py`, uses only them).
"""

import ctypes
import time

WIRE_VERSION = 3
STATE_FLAG_LAST = 1
STATE_FLAG_APPLIED = 2
STATE_FLAG_PACED = 4
TORQUE_STATUS_OK = 0
TORQUE_STATUS_STATE_REJECTED = 1
TORQUE_STATUS_DIVERGED = 2
DIAGNOSTICS_BUFFER = 1024
IDENTITY_FIELD_BYTES = 32
IDENTITY_SUMMARY_BYTES = 256
DEFAULT_PREFIX = "attitude-rt"


class StateSample(ctypes.Structure):
    """Measured attitude, plant -> controller (288 bytes), with the period, the set-point, the
    reference the plant judges against and the judge's limits."""

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("t_sim_ns", ctypes.c_uint64),
        ("t_pub_ns", ctypes.c_uint64),
        ("period_ns", ctypes.c_uint64),
        ("angle", ctypes.c_double * 3),
        ("rate", ctypes.c_double * 3),
        ("applied_torque", ctypes.c_double * 3),
        ("setpoint", ctypes.c_double * 3),
        ("reference_angle", ctypes.c_double * 3),
        ("reference_rate", ctypes.c_double * 3),
        ("barrier", ctypes.c_double * 3),
        ("angle_limit", ctypes.c_double * 3),
        ("torque_limit", ctypes.c_double * 3),
        ("inertia", ctypes.c_double * 3),
        ("arm_length", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name shared with the Rust and C definitions."""
        return "attitude_rt::StateSample.v3"


class AxisDiagnostics(ctypes.Structure):
    """What one controller axis computed (120 bytes)."""

    _fields_ = [
        ("lambda1", ctypes.c_double),
        ("lambda2", ctypes.c_double),
        ("psi", ctypes.c_double * 2),
        ("sliding", ctypes.c_double),
        ("robust_input", ctypes.c_double),
        ("mrac_input", ctypes.c_double),
        ("disturbance_estimate", ctypes.c_double),
        ("h", ctypes.c_double * 2),
        ("h1", ctypes.c_double),
        ("h2", ctypes.c_double),
        ("xi_hat", ctypes.c_double * 2),
        ("projection_hit", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
    ]


class TorqueSample(ctypes.Structure):
    """Torque command, controller -> plant (56 bytes): the command only."""

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("status", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("state_t_pub_ns", ctypes.c_uint64),
        ("t_pub_ns", ctypes.c_uint64),
        ("torque", ctypes.c_double * 3),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name shared with the Rust and C definitions."""
        return "attitude_rt::TorqueSample.v3"


class DiagnosticsSample(ctypes.Structure):
    """The controller's per-axis diagnostics of one state, on <prefix>/diagnostics (384 bytes)."""

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("t_pub_ns", ctypes.c_uint64),
        ("axes", AxisDiagnostics * 3),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name shared with the Rust and C definitions."""
        return "attitude_rt::DiagnosticsSample.v3"


class IdentitySample(ctypes.Structure):
    """Who the controller is, controller -> plant on <prefix>/identity (360 bytes): UTF-8 texts,
    NUL-padded."""

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("name", ctypes.c_char * IDENTITY_FIELD_BYTES),
        ("law", ctypes.c_char * IDENTITY_FIELD_BYTES),
        ("software", ctypes.c_char * IDENTITY_FIELD_BYTES),
        ("summary", ctypes.c_char * IDENTITY_SUMMARY_BYTES),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name shared with the Rust and C definitions."""
        return "attitude_rt::IdentitySample.v3"

    @staticmethod
    def of(name: str, law: str, software: str, summary: str) -> "IdentitySample":
        """The identity with these texts, each cut to its field."""
        def cut(text: str, size: int) -> bytes:
            return text.encode()[:size].decode(errors="ignore").encode()

        return IdentitySample(
            version=WIRE_VERSION,
            name=cut(name, IDENTITY_FIELD_BYTES),
            law=cut(law, IDENTITY_FIELD_BYTES),
            software=cut(software, IDENTITY_FIELD_BYTES),
            summary=cut(summary, IDENTITY_SUMMARY_BYTES),
        )


# The full quadrotor's samples: the same services, header, flags and statuses, other payloads
# (docs/wire-format.md, "The quadrotor's samples"). World frame z up, body frame FLU.
QUADROTOR_WIRE_VERSION = 4
QUAD_FLAG_IMU = 8
QUAD_FLAG_ATTITUDE = 16
QUAD_FLAG_FIX = 32
LAYOUT_PLUS = 0
LAYOUT_X = 1
MIXER_ROLL_PITCH = 1
MIXER_YAW = 2
MIXER_COLLECTIVE = 4
MIXER_ROTOR1_AT_LIMIT = 8


class QuadrotorStateSample(ctypes.Structure):
    """The quadrotor measured, plant -> controller (520 bytes): pose, IMU, the scenario's
    reference, the judge's angle limit, the rotor limits, the airframe and the pose fix."""

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("t_sim_ns", ctypes.c_uint64),
        ("t_pub_ns", ctypes.c_uint64),
        ("period_ns", ctypes.c_uint64),
        ("position", ctypes.c_double * 3),
        ("velocity", ctypes.c_double * 3),
        ("quaternion", ctypes.c_double * 4),
        ("euler", ctypes.c_double * 3),
        ("rates", ctypes.c_double * 3),
        ("gyro", ctypes.c_double * 3),
        ("accel", ctypes.c_double * 3),
        ("applied_rotors", ctypes.c_double * 4),
        ("reference_position", ctypes.c_double * 3),
        ("reference_velocity", ctypes.c_double * 3),
        ("reference_acceleration", ctypes.c_double * 3),
        ("reference_yaw", ctypes.c_double),
        ("reference_attitude", ctypes.c_double * 3),
        ("angle_limit", ctypes.c_double),
        ("omega_min", ctypes.c_double),
        ("omega_max", ctypes.c_double),
        ("mass", ctypes.c_double),
        ("gravity", ctypes.c_double),
        ("arm_length", ctypes.c_double),
        ("thrust_coefficient", ctypes.c_double),
        ("torque_coefficient", ctypes.c_double),
        ("spin", ctypes.c_double * 4),
        ("layout", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("fix_seq", ctypes.c_uint64),
        ("fix_position", ctypes.c_double * 3),
        ("fix_velocity", ctypes.c_double * 3),
        ("fix_yaw", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name shared with the Rust and C definitions."""
        return "attitude_rt::QuadrotorStateSample.v4"


class RotorSample(ctypes.Structure):
    """Four rotor-speed commands [rad/s], controller -> plant (64 bytes)."""

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("status", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("state_t_pub_ns", ctypes.c_uint64),
        ("t_pub_ns", ctypes.c_uint64),
        ("omega", ctypes.c_double * 4),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name shared with the Rust and C definitions."""
        return "attitude_rt::RotorSample.v4"


class FlightDiagnosticsSample(ctypes.Structure):
    """What a flight stack reports of one answered state (104 bytes)."""

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("mixer", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("t_pub_ns", ctypes.c_uint64),
        ("lambda1", ctypes.c_double * 3),
        ("attitude", ctypes.c_double * 3),
        ("thrust", ctypes.c_double),
        ("estimate", ctypes.c_double * 3),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name shared with the Rust and C definitions."""
        return "attitude_rt::FlightDiagnosticsSample.v4"


STATS_VERSION = 1
STATS_ROLE_PLANT = 1
STATS_ROLE_CONTROLLER = 2
STATS_FLAG_ENDED = 1
STATS_CLASSES = ("own_overrun", "preempted", "machine_stall", "peer_late")


class LatencyStats(ctypes.Structure):
    """Percentiles of one histogram [ns] (56 bytes)."""

    _fields_ = [
        ("count", ctypes.c_uint64),
        ("p50_ns", ctypes.c_uint64),
        ("p90_ns", ctypes.c_uint64),
        ("p99_ns", ctypes.c_uint64),
        ("p99_9_ns", ctypes.c_uint64),
        ("p99_99_ns", ctypes.c_uint64),
        ("max_ns", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name shared with the Rust definition."""
        return "attitude_rt::LatencyStats.v1"


class HistogramStats(ctypes.Structure):
    """One named histogram since the start and over the last whole second (128 bytes)."""

    _fields_ = [("name", ctypes.c_char * 16), ("total", LatencyStats), ("last_second", LatencyStats)]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name shared with the Rust definition."""
        return "attitude_rt::HistogramStats.v1"


class TrackingStats(ctypes.Structure):
    """The plant's latest sample (136 bytes)."""

    _fields_ = [
        ("t", ctypes.c_double),
        ("angle", ctypes.c_double * 3),
        ("setpoint", ctypes.c_double * 3),
        ("reference", ctypes.c_double * 3),
        ("torque", ctypes.c_double * 3),
        ("angle_limit", ctypes.c_double * 3),
        ("torque_limit", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name shared with the Rust definition."""
        return "attitude_rt::TrackingStats.v1"


class StatsSample(ctypes.Structure):
    """One process's live statistics on <prefix>/stats (624 bytes), about ten a second."""

    _fields_ = [
        ("version", ctypes.c_uint32),
        ("role", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("t_pub_ns", ctypes.c_uint64),
        ("period_ns", ctypes.c_uint64),
        ("cycles", ctypes.c_uint64),
        ("flags", ctypes.c_uint32),
        ("fifo_priority", ctypes.c_uint32),
        ("cpu", ctypes.c_int32),
        ("silent_cycles", ctypes.c_uint32),
        ("cpu_percent", ctypes.c_double),
        ("histograms", HistogramStats * 3),
        ("misses", ctypes.c_uint64 * 4),
        ("outages", ctypes.c_uint64),
        ("tracking", TrackingStats),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name shared with the Rust definition."""
        return "attitude_rt::StatsSample.v1"

    def histogram(self, name: str):
        """The histogram called `name`, or None."""
        for h in self.histograms:
            if h.name.decode() == name:
                return h
        return None


def open_stats_service(node, prefix: str):
    """Opens (or creates) <prefix>/stats with the settings of the Rust processes."""
    import iceoryx2 as iox2

    return (
        node.service_builder(iox2.ServiceName.new(f"{prefix}/stats"))
        .publish_subscribe(StatsSample)
        .max_publishers(2)
        .max_subscribers(8)
        .subscriber_max_buffer_size(64)
        .history_size(1)
        .enable_safe_overflow(True)
        .open_or_create()
    )


def monotonic_ns() -> int:
    """CLOCK_MONOTONIC [ns], the clock of every t_pub_ns."""
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


def open_service(node, name: str, payload, buffer: int = 4):
    """Opens (or creates) one of the loop's publish-subscribe services with its fixed settings
    (`buffer` is DIAGNOSTICS_BUFFER for <prefix>/diagnostics, 4 for the others: state, torque,
    identity)."""
    import iceoryx2 as iox2

    return (
        node.service_builder(iox2.ServiceName.new(name))
        .publish_subscribe(payload)
        .max_publishers(1)
        .max_subscribers(8)
        .subscriber_max_buffer_size(buffer)
        .history_size(0)
        .enable_safe_overflow(True)
        .open_or_create()
    )


def open_notifier(node, name: str):
    """A notifier on the event service of the same name as a loop's state or torque service, with
    iceoryx2's defaults as the Rust processes open it: a peer that waits with `--wait event` or
    `hybrid` wakes on it (a polling one does not need it)."""
    import iceoryx2 as iox2

    return node.service_builder(iox2.ServiceName.new(name)).event().open_or_create().notifier_builder().create()


def create_node():
    """An ipc node with iceoryx2's built-in defaults, as the Rust processes use."""
    import iceoryx2 as iox2

    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    return iox2.NodeBuilder.new().config(iox2.config.default()).create(iox2.ServiceType.Ipc)
