//! The one closed-loop path: the plant side owns the simulation clock, the plant and the
//! metrics and accepts one controller output per sample; [`simulate`] runs it with the
//! controller in the same process.

use crate::config::{SimConfig, SimConfigError};
use crate::metrics::{AxesMetrics, AxisSample, MetricsAccumulator, Sample};
use attitude_controller::{AttitudeController, ControlOutput, StepError};
use attitude_plant::{AttitudeState, Plant};
use serde::Serialize;
use std::io::{self, Write};

/// Magnitude beyond which a state counts as diverged.
pub const DIVERGENCE_LIMIT: f64 = 1e3;

/// What the plant side does after a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// The next sample is ready.
    Continue,
    /// Sample N was logged: the run is complete.
    Finished,
    /// A state became non-finite or exceeded [`DIVERGENCE_LIMIT`]; the run stopped early.
    Diverged,
}

/// The plant half of the closed loop: clock, truth plant and metrics.
#[derive(Debug, Clone)]
pub struct PlantSide {
    plant: Plant,
    dt: f64,
    intervals: u64,
    k: u64,
    metrics: MetricsAccumulator,
    diverged_at: Option<f64>,
    last_sample: Sample,
}

impl PlantSide {
    /// A plant side at sample k = 0 for the given (validated) configuration.
    pub fn new(config: &SimConfig) -> Result<PlantSide, SimConfigError> {
        config.validate()?;
        let controller = AttitudeController::new(config.controller).map_err(SimConfigError::Controller)?;
        Ok(PlantSide {
            plant: Plant::new(config.plant).map_err(SimConfigError::Plant)?,
            dt: config.period(),
            intervals: config.intervals(),
            k: 0,
            metrics: MetricsAccumulator::new(&controller, config.period()),
            diverged_at: None,
            last_sample: Sample::default(),
        })
    }

    /// The control period dt [s].
    pub fn period(&self) -> f64 {
        self.dt
    }

    /// The current sample index k.
    pub fn index(&self) -> u64 {
        self.k
    }

    /// The current sample time t_k = k·dt [s].
    pub fn time(&self) -> f64 {
        self.k as f64 * self.dt
    }

    /// The state X_k the controller measures at this sample.
    pub fn measurement(&self) -> AttitudeState {
        self.plant.state()
    }

    /// The sample logged by the last [`PlantSide::apply`].
    pub fn last_sample(&self) -> &Sample {
        &self.last_sample
    }

    /// Logs sample k with the controller's output, then integrates the plant over
    /// [t_k, t_k + dt) with the torque held, unless k = N or the run diverged.
    pub fn apply(&mut self, output: &ControlOutput) -> Progress {
        let t = self.time();
        let x = self.plant.state();
        let truth = self.plant.derivative(t, &x, &output.torque);
        let mut axes = [AxisSample::default(); 3];
        for (i, axis) in axes.iter_mut().enumerate() {
            let c = output.axes[i];
            let (x1, x2) = (x.angle[i], x.rate[i]);
            let model = -x1 - x2 + c.mrac_input + c.xi_hat[0] * x1 + c.xi_hat[1] * x2;
            *axis = AxisSample {
                angle: x1,
                rate: x2,
                torque: output.torque[i],
                disturbance: truth.rate[i] - model,
                control: c,
            };
        }
        self.last_sample = Sample { k: self.k, t, axes };
        let applied = self.k < self.intervals;
        self.metrics.add(&self.last_sample, applied);
        if !output_is_bounded(output) {
            self.diverged_at = Some(t);
            return Progress::Diverged;
        }
        if !applied {
            return Progress::Finished;
        }
        self.plant.advance(t, self.dt, &output.torque);
        self.k += 1;
        if !self.plant.state().is_bounded_by(DIVERGENCE_LIMIT) {
            self.diverged_at = Some(self.time());
            return Progress::Diverged;
        }
        Progress::Continue
    }

    /// Ends the run as diverged at the current sample.
    pub fn mark_diverged(&mut self) {
        self.diverged_at = Some(self.time());
    }

    /// The run's summary over the samples logged so far.
    pub fn report(&self, config: &SimConfig) -> RunReport {
        RunReport {
            controller: config.controller.law.name().to_string(),
            scenario: config.scenario.name().to_string(),
            rate_hz: config.rate_hz,
            duration: config.duration,
            samples: self.metrics.samples(),
            diverged: self.diverged_at.is_some(),
            diverged_at: self.diverged_at,
            uncertainty: config.plant.uncertainty,
            inertia_scale: config.plant.inertia_scale,
            omega_r: config.plant.omega_r,
            dist_axes: config.plant.disturbance_axes,
            adapt: config.controller.adapt,
            barrier: config.controller.barrier,
            projection: config.controller.projection,
            epsilon: config.controller.epsilon,
            axes: self.metrics.finish().into(),
        }
    }
}

/// Whether the torque and the controller's evolving values are finite and bounded.
fn output_is_bounded(output: &ControlOutput) -> bool {
    let ok = |v: f64| v.is_finite() && v.abs() <= DIVERGENCE_LIMIT;
    output.torque.iter().all(|&u| ok(u))
        && output.axes.iter().all(|a| {
            [a.psi[0], a.psi[1], a.disturbance_estimate, a.h[0], a.h[1], a.h1, a.h2, a.xi_hat[0], a.xi_hat[1]]
                .into_iter()
                .all(ok)
        })
}

/// The summary of one run: its options, its length and the per-axis metrics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunReport {
    /// Control law name.
    pub controller: String,
    /// Scenario name.
    pub scenario: String,
    /// Control rate [Hz].
    pub rate_hz: f64,
    /// Requested simulated time [s].
    pub duration: f64,
    /// Logged samples (N + 1 for a complete run).
    pub samples: u64,
    /// Whether the run stopped early on a non-finite or out-of-range state.
    pub diverged: bool,
    /// Simulated time of the divergence [s].
    pub diverged_at: Option<f64>,
    /// Whether the plant's matched uncertainty was on.
    pub uncertainty: bool,
    /// Plant inertia scale.
    pub inertia_scale: f64,
    /// Residual rotor speed [rad/s].
    pub omega_r: f64,
    /// Axes the disturbance acts on.
    pub dist_axes: attitude_plant::DisturbanceAxes,
    /// Adaptive-law signs.
    pub adapt: attitude_controller::Adaptation,
    /// Barrier-term form.
    pub barrier: attitude_controller::BarrierForm,
    /// Whether the projection of ĥ1, ĥ2 was on.
    pub projection: bool,
    /// Boundary layer ε.
    pub epsilon: f64,
    /// Per-axis metrics.
    pub axes: AxesMetrics,
}

/// Why an in-process simulation stopped with an error.
#[derive(Debug)]
pub enum SimulateError {
    /// The configuration was refused.
    Config(SimConfigError),
    /// The controller refused a step.
    Step(StepError),
    /// Writing the time series failed.
    Io(io::Error),
}

impl core::fmt::Display for SimulateError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SimulateError::Config(e) => e.fmt(f),
            SimulateError::Step(e) => write!(f, "controller step refused: {e}"),
            SimulateError::Io(e) => write!(f, "writing the time series failed: {e}"),
        }
    }
}

impl std::error::Error for SimulateError {}

/// Runs the closed loop in this process, handing every logged sample to `on_sample`.
pub fn simulate(
    config: &SimConfig,
    mut on_sample: impl FnMut(&Sample) -> io::Result<()>,
) -> Result<RunReport, SimulateError> {
    let mut plant = PlantSide::new(config).map_err(SimulateError::Config)?;
    let mut controller = AttitudeController::new(config.controller)
        .map_err(|e| SimulateError::Config(SimConfigError::Controller(e)))?;
    loop {
        let output = match controller.step(plant.period(), &plant.measurement()) {
            Ok(output) => output,
            // The controller refuses a step it cannot keep finite: the run has diverged.
            Err(StepError::NonFiniteOutput) => {
                plant.mark_diverged();
                return Ok(plant.report(config));
            }
            Err(e) => return Err(SimulateError::Step(e)),
        };
        let progress = plant.apply(&output);
        on_sample(plant.last_sample()).map_err(SimulateError::Io)?;
        if progress != Progress::Continue {
            return Ok(plant.report(config));
        }
    }
}

/// Writes the time series as CSV: a header, then one row per control sample, each value in
/// Rust's shortest round-trip form so that a reader recovers the exact f64.
pub struct CsvWriter<W: Write> {
    out: W,
}

const CSV_AXIS_COLUMNS: [&str; 15] = [
    "psi1", "psi2", "x1", "x2", "lambda1", "U", "u_bar", "d", "d_hat", "H1", "H2", "h1", "h2", "xi_hat1", "xi_hat2",
];

impl<W: Write> CsvWriter<W> {
    /// Writes the header line and returns the writer.
    pub fn new(mut out: W) -> io::Result<CsvWriter<W>> {
        write!(out, "t")?;
        for axis in attitude_plant::AXES {
            for column in CSV_AXIS_COLUMNS {
                write!(out, ",{}_{}", axis.name(), column)?;
            }
        }
        writeln!(out)?;
        Ok(CsvWriter { out })
    }

    /// Appends one sample as a row.
    pub fn write(&mut self, sample: &Sample) -> io::Result<()> {
        write!(self.out, "{}", sample.t)?;
        for a in &sample.axes {
            let c = &a.control;
            for v in [
                c.psi[0],
                c.psi[1],
                a.angle,
                a.rate,
                c.lambda1,
                a.torque,
                c.robust_input,
                a.disturbance,
                c.disturbance_estimate,
                c.h[0],
                c.h[1],
                c.h1,
                c.h2,
                c.xi_hat[0],
                c.xi_hat[1],
            ] {
                write!(self.out, ",{v}")?;
            }
        }
        writeln!(self.out)
    }

    /// Flushes and returns the underlying writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}
