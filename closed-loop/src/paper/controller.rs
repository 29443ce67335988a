//! The paper world's controller: one of our three laws with its missed-sample protocol (in
//! [`AttitudeController::step`]) and the divergence check.

use super::{Measurement, PaperWorld};
use crate::sim_config::SimConfigError;
use crate::world::{Answer, Control};
use crate::DIVERGENCE_LIMIT;
use attitude_controller::{AttitudeController, AxisDiagnostics, ControlInput, ControlOutput, ControllerConfig, StepError};

/// What our controller answers to a measurement of the paper's world.
pub type PaperAnswer = Answer<ControlOutput, StepError>;

/// The controller half of the closed loop in the paper's world.
#[derive(Debug, Clone)]
pub struct ControllerSide {
    config: ControllerConfig,
    controller: AttitudeController,
    /// The control period [s].
    dt_s: f64,
}

impl ControllerSide {
    /// A controller side at its initial state for a period of `dt_s` [s].
    pub fn new(config: &ControllerConfig, dt_s: f64) -> Result<ControllerSide, SimConfigError> {
        Ok(ControllerSide { config: *config, controller: AttitudeController::new(*config).map_err(SimConfigError::Controller)?, dt_s })
    }

    /// The law's configuration.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// Starts afresh (a new plant started its run over).
    pub fn restart(&mut self) {
        if let Ok(controller) = AttitudeController::new(self.config) {
            self.controller = controller;
        }
    }

    /// One control step on `input`.
    pub fn answer(&mut self, input: &ControlInput) -> PaperAnswer {
        match self.controller.step(self.dt_s, input) {
            Ok(output) if within_limit(&output) => Answer::Command(output),
            Ok(_) | Err(StepError::NonFiniteOutput) => Answer::Diverged,
            Err(e) => Answer::Refused(e),
        }
    }
}

impl Control<PaperWorld> for ControllerSide {
    type Output = ControlOutput;
    type Refusal = StepError;

    fn control(&mut self, m: &Measurement) -> PaperAnswer {
        self.answer(&m.input())
    }

    fn command(output: &ControlOutput) -> ([f64; 3], [AxisDiagnostics; 3]) {
        (output.torque, output.axes)
    }
}

/// Whether the controller's evolving values stay within [`DIVERGENCE_LIMIT`].
fn within_limit(output: &ControlOutput) -> bool {
    let ok = |v: f64| v.is_finite() && v.abs() <= DIVERGENCE_LIMIT;
    output.axes.iter().all(|a| [a.psi[0], a.psi[1], a.disturbance_estimate, a.h[0], a.h[1], a.h1, a.h2, a.xi_hat[0], a.xi_hat[1]].into_iter().all(ok))
}
