//! The flight stack: the outer loop, one of the paper's laws as the inner loop, and the mixer,
//! one pure step per sample (`docs/quadrotor.md`, "The flight stack").
//!
//! - The outer loop turns the position reference into the attitude to track and the collective
//!   thrust ([`OuterLoop`]). When the scenario commands the attitude itself, the outer loop's
//!   roll, pitch and yaw give way to it and only its collective (the altitude hold) is kept.
//! - The inner loop is the paper's law on the Euler angles and their rates η̇ = W⁻¹(η) ν, with
//!   its design model from Table 1 and U = τ/l (quadrotor-model.md §8).
//! - The mixer turns (T, l·U) into rotor-speed commands, giving way by priority.
//!
//! What the rotors give is fed back: the next step tells the law the torque that its rotors
//! produce (its `applied_torque`), so that its disturbance observer integrates what the airframe
//! got, not what the law wished. The rotors are modelled as the airframe's first-order lag
//! τ_m behind the mixed commands, started at hover, ω̂ ← ω̂ + (1 − e^(−dt/τ_m))(ω_cmd − ω̂) per
//! period, and the torque told is that of ω̂ at the period's end (τ_m = 0: the mixed commands'
//! own). This carries both the mixer's cuts (the per-axis actuator limit of the inner loop,
//! whichever axis was cut) and the motors' lag, which the law's design model lacks.

use super::mixer::{Mixer, MixerConfig, MixerError, Saturation};
use super::outer::{OuterCommand, OuterConfig, OuterLoop, Setpoint};
use crate::{AttitudeController, ConfigError, ControlInput, ControlOutput, ControllerConfig, Law, ReferenceModel, StepError};
use attitude_model::{AttitudeState, Rotors};

/// Everything a flight stack is built from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightConfig {
    /// The outer position loop.
    pub outer: OuterConfig,
    /// The inner loop: one of the paper's laws and its gains.
    pub law: ControllerConfig,
    /// The airframe's rotors as the mixer knows them.
    pub mixer: MixerConfig,
    /// The motors' first-order lag τ_m the stack models [s]; 0: the rotors take each command
    /// at once.
    pub motor_lag: f64,
}

/// The inner law's reference model in the flight stack: critically damped at 8 rad/s, four
/// times the outer loop's horizontal bandwidth (the paper's w = 4 rad/s, ζr = 0.25 rings for
/// seconds under an outer loop at 2 rad/s).
pub const FLIGHT_REFERENCE: ReferenceModel = ReferenceModel { natural_frequency: 8.0, damping: 1.0, input_gain: 2.0 };

/// The inner law's disturbance-observer gain ζ [1/s] in the flight stack: below the motors'
/// 1/τ_m = 50 rad/s, which the paper's 70 is not.
pub const FLIGHT_OBSERVER_GAIN: f64 = 20.0;

/// The inner law's reaching gain j13 in the flight stack (the paper's is 100).
pub const FLIGHT_REACHING_GAIN: f64 = 10.0;

/// The inner law's limit on each U [N] in the flight stack: τ = 0.225 N·m on Table 1's arm,
/// within the rotors' roll and pitch authority at hover; the mixer cuts what yaw cannot have.
pub const FLIGHT_U_LIMIT: f64 = 1.0;

impl FlightConfig {
    /// The flight stack of `law` for an airframe with rotors `mixer`, motor lag `motor_lag` [s],
    /// mass `m` [kg] and gravity `g` [m/s²]: the outer loop's defaults, and the law with
    /// Table 1's design model and the flight stack's reference model, observer, reaching gain
    /// and U limit.
    pub fn for_airframe(law: Law, mixer: MixerConfig, motor_lag: f64, m: f64, g: f64) -> FlightConfig {
        let inner = ControllerConfig {
            law,
            reference: FLIGHT_REFERENCE,
            zeta: FLIGHT_OBSERVER_GAIN,
            j13: FLIGHT_REACHING_GAIN,
            torque_limit: Some(FLIGHT_U_LIMIT),
            ..ControllerConfig::default()
        };
        let max_thrust = 4.0 * mixer.k * mixer.omega_max * mixer.omega_max;
        FlightConfig { outer: OuterConfig { m, g, max_thrust, ..OuterConfig::default() }, law: inner, mixer, motor_lag }
    }
}

/// Why a flight stack cannot be built.
#[derive(Debug, Clone, PartialEq)]
pub enum FlightConfigError {
    /// The inner law's configuration.
    Law(ConfigError),
    /// The mixer's airframe.
    Mixer(MixerError),
    /// The motor lag is negative or not finite.
    MotorLag,
}

impl core::fmt::Display for FlightConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            FlightConfigError::Law(e) => write!(f, "{e}"),
            FlightConfigError::Mixer(MixerError::Parameters) => write!(f, "the mixer needs l, k, b, omega_max > 0 and 0 ≤ omega_min < omega_max"),
            FlightConfigError::Mixer(MixerError::Allocation) => write!(f, "the rotor layout and spin set cannot be inverted"),
            FlightConfigError::MotorLag => write!(f, "the motor lag must be a finite number ≥ 0"),
        }
    }
}

impl std::error::Error for FlightConfigError {}

/// What the flight stack measures at one sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightInput {
    /// Sample index k.
    pub sample: u64,
    /// Position ξ [m], world frame, z up.
    pub position: [f64; 3],
    /// Velocity v [m/s], world frame.
    pub velocity: [f64; 3],
    /// Roll, pitch, yaw (ZYX) [rad].
    pub euler: [f64; 3],
    /// Body rates ν = (p, q, r) [rad/s].
    pub rates: [f64; 3],
    /// The position reference.
    pub setpoint: Setpoint,
    /// Attitude set-points commanded straight to the inner loop, when the scenario gives them.
    pub attitude: Option<[f64; 3]>,
}

/// What one step of the flight stack computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightOutput {
    /// Rotor-speed commands [rad/s].
    pub rotors: [f64; 4],
    /// The outer loop's attitude command, thrust and acceleration.
    pub outer: OuterCommand,
    /// The attitude the inner loop tracked [rad].
    pub attitude: [f64; 3],
    /// The roll, pitch, yaw it ran on: its input's [rad].
    pub euler: [f64; 3],
    /// The inner law's output (U and its per-axis diagnostics).
    pub inner: ControlOutput,
    /// The wrench the rotor commands produce at steady state: T [N], τ [N·m].
    pub wrench: [f64; 4],
    /// What gave way in the mixer.
    pub saturation: Saturation,
}

/// The outer loop, the inner law and the mixer of one airframe.
#[derive(Debug, Clone)]
pub struct FlightStack {
    outer: OuterLoop,
    law: AttitudeController,
    mixer: Mixer,
    mixer_config: MixerConfig,
    rotors: Rotors,
    /// U the rotors give at the end of the last period, told to the law at the next sample.
    delivered: Option<[f64; 3]>,
    /// τ_m [s].
    motor_lag: f64,
    /// The modelled rotor speeds ω̂ [rad/s].
    speeds: [f64; 4],
    /// The period the lag's gain was computed for, and the gain 1 − e^(−dt/τ_m).
    lag_gain: (f64, f64),
}

impl FlightStack {
    /// The stack at its initial state.
    pub fn new(config: &FlightConfig) -> Result<FlightStack, FlightConfigError> {
        let law = AttitudeController::new(config.law).map_err(FlightConfigError::Law)?;
        let mixer = Mixer::new(&config.mixer).map_err(FlightConfigError::Mixer)?;
        if !(config.motor_lag.is_finite() && config.motor_lag >= 0.0) {
            return Err(FlightConfigError::MotorLag);
        }
        let m = &config.mixer;
        let hover = (config.outer.m * config.outer.g / (4.0 * m.k)).sqrt();
        Ok(FlightStack {
            outer: OuterLoop::new(config.outer),
            law,
            mixer,
            mixer_config: *m,
            rotors: Rotors::new(m.layout, m.l, m.spin),
            delivered: None,
            motor_lag: config.motor_lag,
            speeds: [hover; 4],
            lag_gain: (f64::NAN, f64::NAN),
        })
    }

    /// One step at `input`, `dt` [s] after the last; a refusal of the law changes nothing.
    pub fn step(&mut self, dt: f64, input: &FlightInput) -> Result<FlightOutput, StepError> {
        let mut outer_loop = self.outer;
        let outer = outer_loop.step(dt, &input.setpoint, &input.position, &input.velocity, &input.euler);
        let attitude = input.attitude.unwrap_or(outer.attitude);
        let state = AttitudeState { angle: input.euler, rate: euler_rates(&input.euler, &input.rates) };
        let law_input = ControlInput { applied_torque: self.delivered, ..ControlInput::new(input.sample, state, attitude) };
        let inner = self.law.step(dt, &law_input)?;
        self.outer = outer_loop;
        let l = self.mixer_config.l;
        let (rotors, saturation) = self.mixer.mix(&[outer.thrust, l * inner.torque[0], l * inner.torque[1], l * inner.torque[2]]);
        let (k, b) = (self.mixer_config.k, self.mixer_config.b);
        let wrench = self.rotors.wrench(k, b, &rotors.map(|w| w * w));
        let given = match self.motor_lag > 0.0 {
            true => {
                let gain = self.lag_gain(dt);
                self.speeds = core::array::from_fn(|i| self.speeds[i] + gain * (rotors[i] - self.speeds[i]));
                self.rotors.wrench(k, b, &self.speeds.map(|w| w * w))
            }
            false => wrench,
        };
        self.delivered = Some([given[1] / l, given[2] / l, given[3] / l]);
        Ok(FlightOutput { rotors, outer, attitude, euler: input.euler, inner, wrench, saturation })
    }

    /// 1 − e^(−dt/τ_m), computed again only when the period changes.
    fn lag_gain(&mut self, dt: f64) -> f64 {
        if self.lag_gain.0 != dt {
            self.lag_gain = (dt, 1.0 - (-dt / self.motor_lag).exp());
        }
        self.lag_gain.1
    }
}

/// η̇ = W⁻¹(η) ν: the Euler-angle rates of body rates ν at attitude η (ZYX).
pub fn euler_rates(euler: &[f64; 3], nu: &[f64; 3]) -> [f64; 3] {
    let (sf, cf) = euler[0].sin_cos();
    let (tt, ct) = (euler[1].tan(), euler[1].cos());
    [nu[0] + sf * tt * nu[1] + cf * tt * nu[2], cf * nu[1] - sf * nu[2], (sf * nu[1] + cf * nu[2]) / ct]
}
