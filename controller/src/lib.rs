//! Quadrotor attitude control laws as a pure library: MRA-BLF-PBNTSMC and its two comparison
//! controllers MRA-BLF-BNTSMC and MRA-BLF-BSMC (Shah et al.), as specified by
//! `docs/formulation.md` of the attitude-rt project.
//!
//! Each axis combines a disturbance observer, a dynamic-surface filter, a barrier-Lyapunov term,
//! a sliding-mode robust input ū, an MRAC layer with projection and feedback linearization.
//! [`AttitudeController::step`] is pure: no I/O, no clock reads and no allocation. The caller
//! passes the period and one [`ControlInput`] per sample and receives the torque and per-axis
//! diagnostics.
//!
//! # Missed samples
//! A controller embedded in a real loop does not always see every sample. The input's `sample`
//! index tells it how many it missed, and [`AttitudeController::step`] applies the protocol
//! itself (formulation O10–O11 of `docs/paper-mapping.md`):
//! - **join**: a first step at `sample > 0` starts the reference model at the measured state, so
//!   that a controller joining a running loop commands no jump;
//! - **catch-up**: after a gap of `g > 1` samples the reference model first advances `g − 1`
//!   periods (it is a function of time), and the disturbance observer restarts from its last
//!   estimate at the measured rate (it integrated one period, not the gap, and would otherwise
//!   take the rate change it did not see for a disturbance); the rest of the state keeps its
//!   per-sample discretization;
//! - **re-join**: when, after the catch-up, any axis' tracking error lies outside its barrier
//!   width j9 (the region in which the barrier-Lyapunov design holds), the gap has left the
//!   state where the caught-up law no longer applies: the controller then starts afresh and joins
//!   at the measured state, as a restarted controller would;
//! - **saturation**: with a `torque_limit`, each axis' torque saturates at ±limit and the
//!   observer integrates the saturated torque, so that a command the actuator cannot apply is
//!   not mistaken for a disturbance;
//! - **applied torque**: when the sample directly follows the last step and carries the torque
//!   the plant actually held (`applied_torque`), the observer integrates that instead of the
//!   command (formulation D7); equal torques change nothing;
//! - a `sample` not newer than the last step's is refused ([`StepError::OutOfOrder`]).
//!
//! ```
//! use attitude_controller::{AttitudeController, ControlInput, ControllerConfig};
//! use attitude_model::AttitudeState;
//!
//! let mut controller = AttitudeController::new(ControllerConfig::default()).unwrap();
//! let input = ControlInput::new(0, AttitudeState::default(), [0.3, 0.25, 0.2]);
//! let output = controller.step(1e-3, &input).unwrap();
//! assert!((output.torque[0] - 0.1035946667).abs() < 1e-9);
//! ```

mod axis;
mod config;
mod design;
pub mod flight;

pub use attitude_model::ReferenceModel;
pub use config::{Adaptation, BarrierForm, ConfigError, ControllerConfig, Law};
pub use design::Design;

use attitude_model::{AttitudeState, Coefficients, Reference};
use axis::{AxisConstants, AxisController, AxisMeasurement, Gains};

/// What one axis of the controller computed at a sample (values before that sample's update).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisDiagnostics {
    /// Tracking error λ1 = x1 − ψ1 [rad].
    pub lambda1: f64,
    /// Second backstepping error λ2 = x2 − ψ2 − Λ [rad/s].
    pub lambda2: f64,
    /// Reference-model state [ψ1 (rad), ψ2 (rad/s)].
    pub psi: [f64; 2],
    /// Sliding variable Y.
    pub sliding: f64,
    /// Robust input ū [rad/s²].
    pub robust_input: f64,
    /// MRAC input u of Eq. 10 [rad/s²].
    pub mrac_input: f64,
    /// Disturbance-observer estimate d̂ [rad/s²].
    pub disturbance_estimate: f64,
    /// Adaptive feedback gain Ĥ = [Ĥ1, Ĥ2].
    pub h: [f64; 2],
    /// Adaptive command gain ĥ1.
    pub h1: f64,
    /// Adaptive robust-input gain ĥ2.
    pub h2: f64,
    /// Uncertainty estimate Ξ̂ = [Ξ̂1, Ξ̂2].
    pub xi_hat: [f64; 2],
    /// Whether this sample's update clamped ĥ1 or ĥ2 to its projection bounds.
    pub projection_hit: bool,
}

/// What the controller measures at one sample of the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlInput {
    /// Index k of this sample in the loop (0 at the loop's start, +1 per period).
    pub sample: u64,
    /// Measured angles [rad] and rates [rad/s].
    pub state: AttitudeState,
    /// Set-point θd of roll, pitch, yaw [rad], each in (−π/2, π/2).
    pub setpoint: [f64; 3],
    /// Torque [N·m] the plant actually held over the period that ended at this sample, when it
    /// reports one (it differs from the last command after a late or rejected answer).
    pub applied_torque: Option<[f64; 3]>,
}

impl ControlInput {
    /// The input of sample `sample` with no applied torque reported.
    pub fn new(sample: u64, state: AttitudeState, setpoint: [f64; 3]) -> ControlInput {
        ControlInput { sample, state, setpoint, applied_torque: None }
    }
}

/// The result of one control step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlOutput {
    /// Torque command U = [Uα, Uβ, Uγ] [N·m] to hold over the next period.
    pub torque: [f64; 3],
    /// Per-axis diagnostics, roll, pitch, yaw.
    pub axes: [AxisDiagnostics; 3],
    /// Samples missed between the previous step and this one (0 in an unbroken loop).
    pub missed: u64,
    /// Whether the gap before this sample left the state outside the barrier, so that the
    /// controller joined again at the measured state.
    pub rejoined: bool,
    /// Per axis, whether the torque was saturated at the configured torque limit.
    pub saturated: [bool; 3],
}

/// Why a step was refused; the controller state is left untouched.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepError {
    /// The period is not a finite number > 0.
    InvalidPeriod,
    /// An angle or rate of the measured state is NaN or infinite.
    NonFiniteState,
    /// A set-point is not a finite angle in (−π/2, π/2).
    InvalidSetpoint,
    /// The sample index is not newer than the last step's.
    OutOfOrder,
    /// The state was so extreme that the torque or an internal state would not be finite.
    NonFiniteOutput,
    /// The attitude source needs a sensor the sample does not carry (the IMU).
    MissingSensor,
}

impl core::fmt::Display for StepError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            StepError::InvalidPeriod => "control period is not a finite number > 0",
            StepError::NonFiniteState => "measured state contains NaN or infinity",
            StepError::InvalidSetpoint => "set-point is not a finite angle in (-pi/2, pi/2) rad",
            StepError::OutOfOrder => "sample index is not newer than the last step's",
            StepError::NonFiniteOutput => "the step would produce a non-finite torque or state",
            StepError::MissingSensor => "the attitude source needs an IMU sample, which the state does not carry",
        })
    }
}

impl std::error::Error for StepError {}

/// Most periods the reference model catches up after a gap: it settles within seconds, so a
/// longer catch-up (at 1 kHz, over a minute of missed samples) changes nothing but the cost.
pub const MAX_REFERENCE_CATCH_UP: u64 = 65_536;

/// A three-axis attitude controller: one independent copy of the law per axis.
#[derive(Debug, Clone)]
pub struct AttitudeController {
    config: ControllerConfig,
    design: Design,
    gains: Gains,
    model: Coefficients,
    constants: [AxisConstants; 3],
    axes: [AxisController; 3],
    reference: Reference,
    decay_period: f64,
    decay: f64,
    last_torque: Option<[f64; 3]>,
    last_sample: Option<u64>,
}

impl AttitudeController {
    /// A controller at its initial state; fails, naming the field, on an invalid configuration.
    pub fn new(config: ControllerConfig) -> Result<AttitudeController, ConfigError> {
        config.validate_fields()?;
        let design = Design::new(&config)?;
        let gains = Gains::new(&config, &design);
        let model = config.model.coefficients();
        let input_gain = model.input_gain();
        let constants = [0, 1, 2].map(|i| AxisConstants {
            j9: config.j9[i],
            input_gain: input_gain[i],
            torque_limit: config.torque_limit.unwrap_or(f64::INFINITY),
        });
        Ok(AttitudeController {
            config,
            design,
            gains,
            model,
            constants,
            axes: [AxisController::new(&design); 3],
            reference: Reference::new(&config.reference),
            decay_period: f64::NAN,
            decay: f64::NAN,
            last_torque: None,
            last_sample: None,
        })
    }

    /// The configuration the controller was built from.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The derived design (H*, h1*, h2*, P, P̄2, commands).
    pub fn design(&self) -> &Design {
        &self.design
    }

    /// Computes the torque for one sample and advances the controller by `dt` [s], applying
    /// the missed-sample protocol of the crate documentation first.
    ///
    /// The first step initializes the dynamic-surface filter Λ = c(0) and the observer
    /// z = −ζ·x2(0) from the measured state. An invalid `dt`, state, set-point or sample index,
    /// or a step whose result would not be finite, is refused without changing any state (a
    /// refused sample then counts as missed).
    pub fn step(&mut self, dt: f64, input: &ControlInput) -> Result<ControlOutput, StepError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(StepError::InvalidPeriod);
        }
        let x = &input.state;
        if !x.is_bounded_by(f64::MAX) {
            return Err(StepError::NonFiniteState);
        }
        if !input.setpoint.iter().all(|v| v.is_finite() && v.abs() < core::f64::consts::FRAC_PI_2) {
            return Err(StepError::InvalidSetpoint);
        }
        let gap = match self.last_sample {
            Some(last) if input.sample <= last => return Err(StepError::OutOfOrder),
            Some(last) => input.sample - last,
            None => 1,
        };
        if dt != self.decay_period {
            self.decay_period = dt;
            self.decay = self.gains.dsc_decay(dt);
        }
        // Stepped on copies: a step whose output or state is not finite is refused whole.
        let mut axes = self.axes;
        let mut reference = self.reference;
        let command = input.setpoint.map(|theta_d| reference.command(theta_d));
        match (self.last_sample, self.last_torque, input.applied_torque) {
            (None, _, _) if input.sample > 0 => {
                for i in 0..3 {
                    reference.start_axis_at(i, [x.angle[i], x.rate[i]]);
                }
            }
            (Some(_), Some(commanded), Some(applied)) if gap == 1 && applied != commanded && applied.iter().all(|u| u.is_finite()) => {
                for i in 0..3 {
                    let delta_u = self.constants[i].input_gain * (applied[i] - commanded[i]);
                    axes[i].correct_observer(&self.gains, self.decay_period, delta_u);
                }
            }
            (Some(_), _, _) if gap > 1 => {
                for (i, axis) in axes.iter_mut().enumerate() {
                    axis.bridge_gap(&self.gains, x.rate[i]);
                }
            }
            _ => {}
        }
        for _ in 1..gap.min(MAX_REFERENCE_CATCH_UP + 1) {
            for (i, &r) in command.iter().enumerate() {
                reference.advance_axis(i, r, dt);
            }
        }
        // Outside unless strictly inside: a NaN error counts as outside.
        let outside_barrier = |i: usize| (x.angle[i] - reference.axis(i)[0]).abs().partial_cmp(&self.config.j9[i]) != Some(core::cmp::Ordering::Less);
        let rejoined = gap > 1 && (0..3).any(outside_barrier);
        if rejoined {
            axes = [AxisController::new(&self.design); 3];
            for i in 0..3 {
                reference.start_axis_at(i, [x.angle[i], x.rate[i]]);
            }
        }
        let drift = self.model.drift(&x.rate, self.config.omega_r);
        let mut out = ControlOutput { missed: gap - 1, rejoined, ..ControlOutput::default() };
        for i in 0..3 {
            let measurement = AxisMeasurement { angle: x.angle[i], rate: x.rate[i], drift: drift[i], psi: reference.axis(i), command: command[i] };
            (out.torque[i], out.saturated[i], out.axes[i]) = axes[i].step(&self.gains, &self.constants[i], measurement, dt, self.decay);
            reference.advance_axis(i, command[i], dt);
        }
        let reference_finite = reference.psi().iter().flatten().all(|v| v.is_finite());
        if !(out.torque.iter().all(|u| u.is_finite()) && reference_finite && axes.iter().all(|a| a.is_bounded_by(f64::MAX))) {
            return Err(StepError::NonFiniteOutput);
        }
        self.axes = axes;
        self.reference = reference;
        self.last_torque = Some(out.torque);
        self.last_sample = Some(input.sample);
        Ok(out)
    }
}

#[cfg(test)]
mod tests;
