//! Quadrotor attitude control laws as a pure library: MRA-BLF-PBNTSMC and its two comparison
//! controllers MRA-BLF-BNTSMC and MRA-BLF-BSMC (Shah et al.), as specified by
//! `docs/formulation.md` of the attitude-rt project.
//!
//! Each axis combines a disturbance observer, a dynamic-surface filter, a barrier-Lyapunov term,
//! a sliding-mode robust input ū, an MRAC layer with projection and feedback linearization.
//! [`AttitudeController::step`] is pure: no I/O, no clock reads and no allocation. The caller
//! passes the period and the measured state and receives the torque and per-axis diagnostics.
//!
//! ```
//! use attitude_controller::{AttitudeController, ControllerConfig};
//! use attitude_plant::AttitudeState;
//!
//! let mut controller = AttitudeController::new(ControllerConfig::default()).unwrap();
//! let output = controller.step(1e-3, &AttitudeState::default()).unwrap();
//! assert!((output.torque[0] - 0.1035946667).abs() < 1e-9);
//! ```

mod axis;
mod config;
mod design;

pub use config::{Adaptation, BarrierForm, ConfigError, ControllerConfig, Law, ReferenceModel};
pub use design::Design;

use attitude_plant::{AttitudeState, Coefficients};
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

/// The result of one control step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlOutput {
    /// Torque command U = [Uα, Uβ, Uγ] [N·m] to hold over the next period.
    pub torque: [f64; 3],
    /// Per-axis diagnostics, roll, pitch, yaw.
    pub axes: [AxisDiagnostics; 3],
}

/// Why a step was refused; the controller state is left untouched.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepError {
    /// The period is not a finite number > 0.
    InvalidPeriod,
    /// An angle or rate of the measured state is NaN or infinite.
    NonFiniteState,
    /// The state was so extreme that the torque or an internal state would not be finite.
    NonFiniteOutput,
}

impl core::fmt::Display for StepError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            StepError::InvalidPeriod => "control period is not a finite number > 0",
            StepError::NonFiniteState => "measured state contains NaN or infinity",
            StepError::NonFiniteOutput => "the step would produce a non-finite torque or state",
        })
    }
}

impl std::error::Error for StepError {}

/// A three-axis attitude controller: one independent copy of the law per axis.
#[derive(Debug, Clone)]
pub struct AttitudeController {
    config: ControllerConfig,
    design: Design,
    gains: Gains,
    model: Coefficients,
    constants: [AxisConstants; 3],
    axes: [AxisController; 3],
    decay_period: f64,
    decay: f64,
    last_torque: Option<[f64; 3]>,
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
            command: design.command[i],
            input_gain: input_gain[i],
        });
        Ok(AttitudeController {
            config,
            design,
            gains,
            model,
            constants,
            axes: [AxisController::new(&design); 3],
            decay_period: f64::NAN,
            decay: f64::NAN,
            last_torque: None,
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

    /// Computes the torque for the measured state `x` and advances the controller by `dt` [s].
    ///
    /// The first call initializes the dynamic-surface filter Λ = c(0) and the observer
    /// z = −ζ·x2(0) from `x`. An invalid `dt`, a non-finite `x`, or a step whose result would
    /// not be finite is refused without changing any state.
    pub fn step(&mut self, dt: f64, x: &AttitudeState) -> Result<ControlOutput, StepError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(StepError::InvalidPeriod);
        }
        if !x.is_bounded_by(f64::MAX) {
            return Err(StepError::NonFiniteState);
        }
        if dt != self.decay_period {
            self.decay_period = dt;
            self.decay = self.gains.dsc_decay(dt);
        }
        let drift = self.model.drift(&x.rate, self.config.omega_r);
        let mut out = ControlOutput::default();
        // Stepped on a copy: a step whose output or state is not finite is refused whole.
        let mut axes = self.axes;
        for i in 0..3 {
            let measurement = AxisMeasurement {
                angle: x.angle[i],
                rate: x.rate[i],
                drift: drift[i],
            };
            (out.torque[i], out.axes[i]) = axes[i].step(&self.gains, &self.constants[i], measurement, dt, self.decay);
        }
        if !(out.torque.iter().all(|u| u.is_finite()) && axes.iter().all(|a| a.is_bounded_by(f64::MAX))) {
            return Err(StepError::NonFiniteOutput);
        }
        self.axes = axes;
        self.last_torque = Some(out.torque);
        Ok(out)
    }

    /// Tells the controller which torque the plant actually held over the period of the last
    /// step (late or rejected answers make it differ from the command), so that the disturbance
    /// observer integrates the applied input (formulation D7). Equal torques change nothing.
    pub fn correct_applied_torque(&mut self, applied: &[f64; 3]) {
        let Some(commanded) = self.last_torque else { return };
        if !applied.iter().all(|u| u.is_finite()) {
            return;
        }
        for i in 0..3 {
            let delta_u = self.constants[i].input_gain * (applied[i] - commanded[i]);
            self.axes[i].correct_observer(&self.gains, self.decay_period, delta_u);
        }
        self.last_torque = Some(*applied);
    }

    /// Advances only the reference model by `periods` steps of `dt` [s]: the reference is a
    /// function of time, so control samples that were missed must not make it lag, while the
    /// rest of the state keeps its per-sample discretization.
    pub fn advance_reference(&mut self, dt: f64, periods: u64) {
        if !(dt.is_finite() && dt > 0.0) {
            return;
        }
        for (axis, constants) in self.axes.iter_mut().zip(self.constants.iter()) {
            for _ in 0..periods {
                axis.advance_reference(&self.gains, constants, dt);
            }
        }
    }

    /// Starts the reference model at the measured state instead of at rest, so that a
    /// controller joining a running loop commands no jump; call before the first step.
    pub fn start_at(&mut self, x: &AttitudeState) {
        for (i, axis) in self.axes.iter_mut().enumerate() {
            axis.start_reference_at([x.angle[i], x.rate[i]]);
        }
    }
}

#[cfg(test)]
mod tests;
