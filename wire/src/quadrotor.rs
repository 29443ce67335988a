//! The full quadrotor's samples (their own wire version, [`QUADROTOR_WIRE_VERSION`], and type
//! names): the measured pose, the IMU, the pose fix and the scenario's reference out, four
//! rotor-speed commands back, and what the flight stack reports. The header (version, flags,
//! seq, stamps, period) is laid out as the paper world's; the paper world's samples do not
//! change. Layout, sizes and offsets: `docs/wire-format.md`,
//! "The quadrotor's samples", and `include/attitude_rt.h`.

use crate::header::{CommandWire, DiagnosticsWire, StateWire, WireSet};
use crate::validate::StateRejection;
use bytemuck::{Pod, Zeroable};
use core::f64::consts::FRAC_PI_2;
#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Wire layout version of the quadrotor's samples (4: the pose fix and the estimate joined the
/// layouts of version 3).
pub const QUADROTOR_WIRE_VERSION: u32 = 4;
/// iceoryx2 type name of [`QuadrotorStateSample`].
pub const QUADROTOR_STATE_TYPE_NAME: &str = "attitude_rt::QuadrotorStateSample.v4";
/// iceoryx2 type name of [`RotorSample`].
pub const ROTOR_TYPE_NAME: &str = "attitude_rt::RotorSample.v4";
/// iceoryx2 type name of [`FlightDiagnosticsSample`].
pub const FLIGHT_DIAGNOSTICS_TYPE_NAME: &str = "attitude_rt::FlightDiagnosticsSample.v4";

/// `QuadrotorStateSample::flags` bit: `gyro` and `accel` hold the IMU sample k.
pub const QUAD_FLAG_IMU: u32 = 8;
/// `QuadrotorStateSample::flags` bit: `reference_attitude` holds set-points for the inner loop
/// (the `attitude` scenario).
pub const QUAD_FLAG_ATTITUDE: u32 = 16;
/// `QuadrotorStateSample::flags` bit: `fix_seq` through `fix_yaw` hold a pose fix (none has
/// arrived before the first).
pub const QUAD_FLAG_FIX: u32 = 32;

/// `QuadrotorStateSample::layout`: rotor 1 on +x_B ('+').
pub const LAYOUT_PLUS: u32 = 0;
/// `QuadrotorStateSample::layout`: rotor 1 front-left ('x').
pub const LAYOUT_X: u32 = 1;

/// The quadrotor measured once per control period, with what a flight controller needs to act
/// on it alone: pose, IMU, the scenario's reference, the judge's limits and the airframe. The
/// world frame is z up and the body frame FLU (`docs/quadrotor.md`, "Frames"). The header's
/// flags are the paper's (`STATE_FLAG_LAST`, `STATE_FLAG_APPLIED`, `STATE_FLAG_PACED`) and
/// [`QUAD_FLAG_IMU`], [`QUAD_FLAG_ATTITUDE`], [`QUAD_FLAG_FIX`]. Its serde form is its fields in
/// order.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable, Serialize, Deserialize)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::QuadrotorStateSample.v4"))]
pub struct QuadrotorStateSample {
    /// Wire layout version, [`QUADROTOR_WIRE_VERSION`].
    pub version: u32,
    /// Bit set of the state flags.
    pub flags: u32,
    /// Sample index k.
    pub seq: u64,
    /// Simulation (or rig) time t_k [ns].
    pub t_sim_ns: u64,
    /// CLOCK_MONOTONIC of the publisher at publish [ns].
    pub t_pub_ns: u64,
    /// Control period dt [ns].
    pub period_ns: u64,
    /// Position ξ [m], world frame.
    pub position: [f64; 3],
    /// Velocity v [m/s], world frame.
    pub velocity: [f64; 3],
    /// Attitude quaternion (w, x, y, z), body to world.
    pub quaternion: [f64; 4],
    /// Roll, pitch, yaw of the quaternion (intrinsic ZYX) [rad].
    pub euler: [f64; 3],
    /// Body rates (p, q, r) [rad/s].
    pub rates: [f64; 3],
    /// Gyro of the IMU sample k [rad/s] (valid with [`QUAD_FLAG_IMU`]).
    pub gyro: [f64; 3],
    /// Accelerometer of the IMU sample k [m/s²] (valid with [`QUAD_FLAG_IMU`]).
    pub accel: [f64; 3],
    /// Rotor speeds commanded over the period that ended at this sample, before the plant's
    /// clip [rad/s] (valid with `STATE_FLAG_APPLIED`).
    pub applied_rotors: [f64; 4],
    /// Reference position ξ_ref [m].
    pub reference_position: [f64; 3],
    /// Reference velocity v_ref [m/s].
    pub reference_velocity: [f64; 3],
    /// Reference acceleration a_ref [m/s²].
    pub reference_acceleration: [f64; 3],
    /// Reference yaw ψ_ref [rad].
    pub reference_yaw: f64,
    /// Roll, pitch, yaw set-points for the inner loop [rad] (valid with [`QUAD_FLAG_ATTITUDE`]).
    pub reference_attitude: [f64; 3],
    /// The judge's limit on |roll| and |pitch| [rad].
    pub angle_limit: f64,
    /// Lowest rotor speed the plant applies [rad/s].
    pub omega_min: f64,
    /// Highest rotor speed the plant applies [rad/s].
    pub omega_max: f64,
    /// Mass m [kg].
    pub mass: f64,
    /// Gravity g [m/s²].
    pub gravity: f64,
    /// Centre of mass to each hub l [m].
    pub arm_length: f64,
    /// Thrust coefficient k [N/(rad/s)²].
    pub thrust_coefficient: f64,
    /// Reaction-torque coefficient b [N·m/(rad/s)²].
    pub torque_coefficient: f64,
    /// Spin direction s_i of each rotor, +1 counter-clockwise seen from above.
    pub spin: [f64; 4],
    /// [`LAYOUT_PLUS`] or [`LAYOUT_X`].
    pub layout: u32,
    /// Zero; keeps the size a multiple of 8.
    pub reserved: u32,
    /// The sample index whose truth the latest pose fix measured (valid with [`QUAD_FLAG_FIX`]).
    pub fix_seq: u64,
    /// The fix's position ξ [m], world frame.
    pub fix_position: [f64; 3],
    /// The fix's velocity v [m/s], world frame.
    pub fix_velocity: [f64; 3],
    /// The fix's yaw ψ [rad].
    pub fix_yaw: f64,
}

/// Four rotor-speed commands answering one [`QuadrotorStateSample`] (64 bytes), with the
/// paper's command header and `TORQUE_STATUS_*`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable, Serialize, Deserialize)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::RotorSample.v4"))]
pub struct RotorSample {
    /// Wire layout version, [`QUADROTOR_WIRE_VERSION`].
    pub version: u32,
    /// `TORQUE_STATUS_*`.
    pub status: u32,
    /// `seq` of the state sample this answers.
    pub seq: u64,
    /// `t_pub_ns` of the state sample this answers [ns].
    pub state_t_pub_ns: u64,
    /// CLOCK_MONOTONIC of the controller at publish [ns].
    pub t_pub_ns: u64,
    /// Rotor-speed commands ω1..ω4 to hold over the next period [rad/s].
    pub omega: [f64; 4],
}

/// `FlightDiagnosticsSample::mixer` bit: roll and pitch were scaled down (and yaw dropped).
pub const MIXER_ROLL_PITCH: u32 = 1;
/// `FlightDiagnosticsSample::mixer` bit: yaw was scaled down.
pub const MIXER_YAW: u32 = 2;
/// `FlightDiagnosticsSample::mixer` bit: the collective thrust was moved.
pub const MIXER_COLLECTIVE: u32 = 4;
/// `FlightDiagnosticsSample::mixer` bit of rotor 1 commanded at a limit; rotor i is this
/// shifted left by i − 1.
pub const MIXER_ROTOR1_AT_LIMIT: u32 = 8;

/// What the flight stack reports of one answered state, on `<prefix>/diagnostics`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable, Serialize, Deserialize)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::FlightDiagnosticsSample.v4"))]
pub struct FlightDiagnosticsSample {
    /// Wire layout version, [`QUADROTOR_WIRE_VERSION`].
    pub version: u32,
    /// Bit set of `MIXER_*`: what gave way in the mixer.
    pub mixer: u32,
    /// `seq` of the state sample these diagnostics belong to.
    pub seq: u64,
    /// CLOCK_MONOTONIC of the controller at publish [ns].
    pub t_pub_ns: u64,
    /// The inner law's λ1 per axis [rad].
    pub lambda1: [f64; 3],
    /// The attitude the inner loop tracked [rad].
    pub attitude: [f64; 3],
    /// The collective thrust asked of the mixer [N].
    pub thrust: f64,
    /// The roll, pitch, yaw the inner law ran on: the pose's, or the estimator's [rad].
    pub estimate: [f64; 3],
}

/// The quadrotor's wire: [`QuadrotorStateSample`], [`RotorSample`], [`FlightDiagnosticsSample`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QuadrotorWire;

impl WireSet for QuadrotorWire {
    type State = QuadrotorStateSample;
    type Command = RotorSample;
    type Diagnostics = FlightDiagnosticsSample;
}

impl QuadrotorStateSample {
    /// The IMU sample, if the plant sent one.
    pub fn imu(&self) -> Option<([f64; 3], [f64; 3])> {
        (self.flags & QUAD_FLAG_IMU != 0).then_some((self.gyro, self.accel))
    }

    /// The inner loop's set-points, if the scenario gives them.
    pub fn attitude_setpoints(&self) -> Option<[f64; 3]> {
        (self.flags & QUAD_FLAG_ATTITUDE != 0).then_some(self.reference_attitude)
    }

    /// The latest pose fix (the sample it measured, position, velocity, yaw), once one arrived.
    pub fn fix(&self) -> Option<(u64, [f64; 3], [f64; 3], f64)> {
        (self.flags & QUAD_FLAG_FIX != 0).then_some((self.fix_seq, self.fix_position, self.fix_velocity, self.fix_yaw))
    }
}

impl StateWire for QuadrotorStateSample {
    const VERSION: u32 = QUADROTOR_WIRE_VERSION;

    fn blank() -> QuadrotorStateSample {
        QuadrotorStateSample { version: QUADROTOR_WIRE_VERSION, ..Zeroable::zeroed() }
    }

    fn version(&self) -> u32 {
        self.version
    }

    fn flags(&self) -> u32 {
        self.flags
    }

    fn seq(&self) -> u64 {
        self.seq
    }

    fn t_pub_ns(&self) -> u64 {
        self.t_pub_ns
    }

    fn period_ns(&self) -> u64 {
        self.period_ns
    }

    fn set_t_pub_ns(&mut self, t_pub_ns: u64) {
        self.t_pub_ns = t_pub_ns;
    }

    /// Finite pose, rates, IMU, applied rotors, fix and reference; roll, pitch and the attitude
    /// set-points within (−π/2, π/2), where the inner law's Euler angles are defined.
    fn check_values(&self) -> Result<(), StateRejection> {
        let sensed = [&self.gyro[..], &self.accel, &self.applied_rotors, &self.fix_position, &self.fix_velocity, &[self.fix_yaw]];
        let pose = [&self.position[..], &self.velocity, &self.quaternion, &self.euler, &self.rates].into_iter().chain(sensed);
        let reference =
            [&self.reference_position[..], &self.reference_velocity, &self.reference_acceleration, &self.reference_attitude, &[self.reference_yaw]];
        if !pose.chain(reference).flat_map(|part| part.iter()).all(|v| v.is_finite()) {
            return Err(StateRejection::NonFinite);
        }
        let setpoints = self.attitude_setpoints().unwrap_or_default();
        if self.euler[..2].iter().chain(&setpoints).any(|a| a.abs() >= FRAC_PI_2) {
            return Err(StateRejection::AngleOutOfRange);
        }
        Ok(())
    }

    /// The same t_sim_ns, pose and rates.
    fn same_measurement(&self, other: &QuadrotorStateSample) -> bool {
        (self.t_sim_ns, self.position, self.velocity, self.quaternion, self.rates)
            == (other.t_sim_ns, other.position, other.velocity, other.quaternion, other.rates)
    }
}

impl CommandWire for RotorSample {
    type Values = [f64; 4];
    const VERSION: u32 = QUADROTOR_WIRE_VERSION;

    fn answer<S: StateWire>(state: &S, t_pub_ns: u64, status: u32, omega: [f64; 4]) -> RotorSample {
        RotorSample { version: QUADROTOR_WIRE_VERSION, status, seq: state.seq(), state_t_pub_ns: state.t_pub_ns(), t_pub_ns, omega }
    }

    fn version(&self) -> u32 {
        self.version
    }

    fn status(&self) -> u32 {
        self.status
    }

    fn seq(&self) -> u64 {
        self.seq
    }

    fn state_t_pub_ns(&self) -> u64 {
        self.state_t_pub_ns
    }

    fn t_pub_ns(&self) -> u64 {
        self.t_pub_ns
    }

    fn values(&self) -> [f64; 4] {
        self.omega
    }

    fn restamped(&self, state_t_pub_ns: u64, t_pub_ns: u64) -> RotorSample {
        RotorSample { state_t_pub_ns, t_pub_ns, ..*self }
    }
}

impl DiagnosticsWire for FlightDiagnosticsSample {
    const VERSION: u32 = QUADROTOR_WIRE_VERSION;

    fn version(&self) -> u32 {
        self.version
    }

    fn seq(&self) -> u64 {
        self.seq
    }

    fn values_finite(&self) -> bool {
        self.lambda1.iter().chain(&self.attitude).chain([&self.thrust]).chain(&self.estimate).all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validate::{check_state, check_torque, diagnostics_are_valid, PeerClock};

    fn hovering() -> QuadrotorStateSample {
        QuadrotorStateSample { seq: 3, t_pub_ns: 1_000, period_ns: 1_000_000, quaternion: [1.0, 0.0, 0.0, 0.0], ..QuadrotorStateSample::blank() }
    }

    #[test]
    fn the_layouts_have_no_padding_and_the_documented_sizes() {
        assert_eq!(core::mem::size_of::<QuadrotorStateSample>(), 40 + 8 * 51 + 8 + 8 * 8);
        assert_eq!(core::mem::size_of::<RotorSample>(), 64);
        assert_eq!(core::mem::size_of::<FlightDiagnosticsSample>(), 24 + 8 * 10);
        assert_eq!(core::mem::align_of::<QuadrotorStateSample>(), 8);
    }

    #[test]
    fn a_state_is_checked_by_its_own_values_and_the_shared_header() {
        let good = hovering();
        assert_eq!(check_state(&good, 2_000, 1_000_000, None, PeerClock::Same), Ok(()));
        let mut nan = good;
        nan.rates[1] = f64::NAN;
        assert_eq!(nan.check_values(), Err(StateRejection::NonFinite));
        let mut tipped = good;
        tipped.euler[1] = 1.6;
        assert_eq!(tipped.check_values(), Err(StateRejection::AngleOutOfRange));
        // Set-points out of range count only when the flag says they are there.
        let mut setpoints = good;
        setpoints.reference_attitude = [0.3, 2.0, 0.0];
        assert_eq!(setpoints.check_values(), Ok(()));
        setpoints.flags |= QUAD_FLAG_ATTITUDE;
        assert_eq!(setpoints.check_values(), Err(StateRejection::AngleOutOfRange));
        let mut other_time = good;
        other_time.t_sim_ns = 1;
        assert!(good.same_measurement(&good) && !good.same_measurement(&other_time));
        assert_eq!((good.imu(), good.attitude_setpoints(), good.fix()), (None, None, None));
        // A fix's values are checked whether or not the flag says one arrived.
        let mut bad_fix = good;
        bad_fix.fix_yaw = f64::NAN;
        assert_eq!(bad_fix.check_values(), Err(StateRejection::NonFinite));
        let mut foreign = good;
        foreign.version = 3;
        assert_eq!(check_state(&foreign, 2_000, 1_000_000, None, PeerClock::Same), Err(StateRejection::WrongVersion));
    }

    #[test]
    fn a_rotor_command_answers_its_state_and_diagnostics_are_checked_for_finiteness() {
        let state = hovering();
        let answer = RotorSample::answer(&state, 2_000, 0, [600.0, 610.0, 620.0, 630.0]);
        assert_eq!((answer.seq, answer.state_t_pub_ns), (3, 1_000));
        assert_eq!(check_torque(&answer, 1_000, 3_000, PeerClock::Same), Ok([600.0, 610.0, 620.0, 630.0]));
        assert_eq!(answer.restamped(5, 6).values(), answer.omega);
        let mut d = FlightDiagnosticsSample { version: QUADROTOR_WIRE_VERSION, seq: 3, ..Zeroable::zeroed() };
        assert!(diagnostics_are_valid(&d));
        d.estimate[2] = f64::INFINITY;
        assert!(!diagnostics_are_valid(&d));
        d.estimate[2] = 0.0;
        d.version = 3;
        assert!(!diagnostics_are_valid(&d));
    }
}
