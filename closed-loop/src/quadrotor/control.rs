//! The quadrotor's controller: the flight stack (outer loop, one of the paper's laws, mixer)
//! answering each pose measurement with four rotor-speed commands.

use super::world::{QuadMeasurement, QuadrotorWorld};
use super::QuadrotorRun;
use crate::world::{Answer, Control};
use attitude_controller::flight::estimator::{AttitudeSource, Estimator, ImuReading, Sensed, ESTIMATOR_GAINS};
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
    /// The roll, pitch, yaw the inner law ran on: the pose's, or the estimator's [rad].
    pub estimate: [f64; 3],
}

impl FlightDiagnostics {
    /// The diagnostics of one step's output.
    pub fn of(output: &FlightOutput) -> FlightDiagnostics {
        FlightDiagnostics {
            lambda1: output.inner.axes.map(|a| a.lambda1),
            attitude: output.attitude,
            thrust: output.outer.thrust,
            mixer: output.saturation,
            estimate: output.euler,
        }
    }
}

/// The flight stack as the quadrotor world's controller, stepping at the run's period, on the
/// attitude of its source.
#[derive(Debug, Clone)]
pub struct FlightControl {
    config: FlightConfig,
    stack: FlightStack,
    dt: f64,
    source: AttitudeSource,
    estimator: Estimator,
}

impl FlightControl {
    /// The controller of `config` at period `dt` [s], on the attitude of `source`.
    pub fn new(config: &FlightConfig, dt: f64, source: AttitudeSource) -> Result<FlightControl, FlightConfigError> {
        let estimator = Estimator::new(ESTIMATOR_GAINS, config.outer.g);
        Ok(FlightControl { config: *config, stack: FlightStack::new(config)?, dt, source, estimator })
    }

    /// The controller of `run`.
    pub fn of(run: &QuadrotorRun) -> Result<FlightControl, FlightConfigError> {
        FlightControl::new(&run.flight(), run.dt(), run.attitude_source)
    }

    /// Where it takes its attitude from.
    pub fn source(&self) -> AttitudeSource {
        self.source
    }

    /// What it was built from.
    pub fn config(&self) -> &FlightConfig {
        &self.config
    }

    /// Starts afresh, as built.
    pub fn restart(&mut self) {
        self.stack = FlightStack::new(&self.config).expect("a configuration that built once builds again");
        self.estimator = Estimator::new(ESTIMATOR_GAINS, self.config.outer.g);
    }

    /// One step on `sensed`: the command, a refusal, or the law's divergence. The estimator
    /// keeps the sample only when the stack takes it.
    pub fn answer(&mut self, sensed: &Sensed) -> Answer<FlightOutput, StepError> {
        let mut estimator = self.estimator;
        let input = match self.source {
            AttitudeSource::Pose => Ok(sensed.pose),
            AttitudeSource::Imu => estimator.estimate(self.dt, sensed),
        };
        match input.and_then(|input| self.stack.step(self.dt, &input)) {
            Ok(output) => {
                self.estimator = estimator;
                Answer::Command(output)
            }
            Err(StepError::NonFiniteOutput) => Answer::Diverged,
            Err(e) => Answer::Refused(e),
        }
    }

    /// What the flight stack is given of a measurement: the pose, the IMU and the fix.
    pub fn input(m: &QuadMeasurement) -> Sensed {
        let pose = FlightInput {
            sample: m.k,
            position: m.position,
            velocity: m.velocity,
            euler: m.euler,
            rates: m.rates,
            setpoint: m.reference.setpoint,
            attitude: m.reference.attitude,
        };
        Sensed { pose, imu: m.imu.map(|s| ImuReading { gyro: s.gyro, accel: s.accel }), fix: m.fix }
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
