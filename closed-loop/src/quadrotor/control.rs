//! The quadrotor's controller: the flight stack (outer loop, one of the paper's laws, mixer)
//! answering each pose measurement with four rotor-speed commands.

use super::world::{QuadMeasurement, QuadrotorWorld};
use crate::world::{Answer, Control};
use attitude_controller::flight::mixer::Saturation;
use attitude_controller::flight::stack::{FlightConfig, FlightConfigError, FlightInput, FlightOutput, FlightStack};
use attitude_controller::StepError;

/// What the flight stack reports of a sample besides its rotor commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightDiagnostics {
    /// The inner law's λ1 per axis [rad].
    pub lambda1: [f64; 3],
    /// The attitude the inner loop tracked [rad].
    pub attitude: [f64; 3],
    /// The collective thrust asked of the mixer [N].
    pub thrust: f64,
    /// What gave way in the mixer.
    pub mixer: Saturation,
}

impl FlightDiagnostics {
    /// The diagnostics of one step's output.
    pub fn of(output: &FlightOutput) -> FlightDiagnostics {
        FlightDiagnostics {
            lambda1: output.inner.axes.map(|a| a.lambda1),
            attitude: output.attitude,
            thrust: output.outer.thrust,
            mixer: output.saturation,
        }
    }
}

/// The flight stack as the quadrotor world's controller, stepping at the run's period.
#[derive(Debug, Clone)]
pub struct FlightControl {
    config: FlightConfig,
    stack: FlightStack,
    dt: f64,
}

impl FlightControl {
    /// The controller of `config` at period `dt` [s].
    pub fn new(config: &FlightConfig, dt: f64) -> Result<FlightControl, FlightConfigError> {
        Ok(FlightControl { config: *config, stack: FlightStack::new(config)?, dt })
    }

    /// What it was built from.
    pub fn config(&self) -> &FlightConfig {
        &self.config
    }

    /// Starts afresh, as built.
    pub fn restart(&mut self) {
        self.stack = FlightStack::new(&self.config).expect("a configuration that built once builds again");
    }

    /// One step on `input`: the command, a refusal, or the law's divergence.
    pub fn answer(&mut self, input: &FlightInput) -> Answer<FlightOutput, StepError> {
        match self.stack.step(self.dt, input) {
            Ok(output) => Answer::Command(output),
            Err(StepError::NonFiniteOutput) => Answer::Diverged,
            Err(e) => Answer::Refused(e),
        }
    }

    /// The flight stack's input for a measurement: the pose, not the IMU.
    pub fn input(m: &QuadMeasurement) -> FlightInput {
        FlightInput {
            sample: m.k,
            position: m.position,
            velocity: m.velocity,
            euler: m.euler,
            rates: m.rates,
            setpoint: m.reference.setpoint,
            attitude: m.reference.attitude,
        }
    }
}

impl Control<QuadrotorWorld> for FlightControl {
    type Output = FlightOutput;
    type Refusal = StepError;

    fn control(&mut self, m: &QuadMeasurement) -> Answer<FlightOutput, StepError> {
        self.answer(&Self::input(m))
    }

    fn command(output: &FlightOutput) -> ([f64; 4], FlightDiagnostics) {
        (output.rotors, FlightDiagnostics::of(output))
    }
}
