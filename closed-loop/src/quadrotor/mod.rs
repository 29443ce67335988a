//! The full quadrotor's world (`docs/quadrotor.md`): the 6-DOF airframe of quadrotor-model.md
//! taking rotor-speed commands, measured as pose and IMU, flown through a scenario's reference
//! and disturbance, and judged from its truth; and its controller, the flight stack around one
//! of the paper's laws.

mod control;
mod faults;
mod fix;
mod judge;
mod maneuver;
mod world;

pub use control::{FlightControl, FlightDiagnostics};
pub use faults::{check_fault, FlightFaultJudgement, FlightStretch};
pub use fix::{FixSource, PoseFixSettings};
pub use judge::{AttitudeJudgement, Crash, EstimateError, JudgeLimits, PositionJudgement, QuadrotorSummary, RotorSaturation};
pub use maneuver::{Maneuver, Reference6};
pub use world::{QuadMeasurement, QuadSample, QuadrotorWorld};

use crate::actuation::MissPolicy;
use crate::sim_config::FaultSchedule;
use crate::simulate::{simulate_world, Observer, SimulateError, Simulated};
use attitude_controller::flight::estimator::AttitudeSource;
use attitude_controller::flight::mixer::MixerConfig;
use attitude_controller::flight::stack::{FlightConfig, FlightConfigError};
use attitude_controller::Law;
use attitude_plant::faults::FaultSpecError;
use attitude_plant::quadrotor::{QuadrotorConfig, QuadrotorConfigError};
use serde::{Deserialize, Serialize};
use std::io;

/// Why a quadrotor run cannot start.
#[derive(Debug, Clone, PartialEq)]
pub enum QuadrotorRunError {
    /// The airframe, the rate or the duration.
    Airframe(QuadrotorConfigError),
    /// The flight stack.
    Flight(FlightConfigError),
    /// A scheduled fault, by its place in the schedule.
    Fault(usize, FaultSpecError),
    /// The `[flight.pose_fix]` table.
    PoseFix(&'static str),
    /// The IMU attitude source with the IMU off.
    NoImu,
}

impl core::fmt::Display for QuadrotorRunError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            QuadrotorRunError::Airframe(e) => write!(f, "{e}"),
            QuadrotorRunError::Flight(e) => write!(f, "flight stack: {e}"),
            QuadrotorRunError::Fault(index, e) => write!(f, "faults[{index}].{} {}", e.field, e.requirement),
            QuadrotorRunError::PoseFix(e) => write!(f, "flight.pose_fix: {e}"),
            QuadrotorRunError::NoImu => write!(f, "flight.attitude_source = \"imu\" needs the IMU: set imu = true in [quadrotor]"),
        }
    }
}

impl std::error::Error for QuadrotorRunError {}

/// Runs `run` in this process, the flight stack answering every sample; `on_sample` sees each
/// logged sample in order.
pub fn simulate_quadrotor(
    run: &QuadrotorRun,
    on_sample: impl FnMut(&QuadSample) -> io::Result<()>,
) -> Result<Simulated<QuadrotorSummary>, SimulateError<QuadrotorRunError>> {
    simulate_quadrotor_observed(run, on_sample, &mut ())
}

/// [`simulate_quadrotor`], showing every sample to `observer` as it runs.
pub fn simulate_quadrotor_observed(
    run: &QuadrotorRun,
    on_sample: impl FnMut(&QuadSample) -> io::Result<()>,
    observer: &mut impl Observer<QuadrotorWorld, FlightControl>,
) -> Result<Simulated<QuadrotorSummary>, SimulateError<QuadrotorRunError>> {
    let controller = |_: &crate::PlantSide<QuadrotorWorld>| FlightControl::of(run).map_err(QuadrotorRunError::Flight);
    simulate_world(run, controller, on_sample, observer)
}

/// The `[flight]` table: the quadrotor's scenario and what its judge holds it to.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FlightSettings {
    /// The scenario [default: hover].
    pub scenario: Maneuver,
    /// The judge's limits.
    pub judge: JudgeLimits,
    /// Where the controller takes its attitude from (default `pose`).
    pub attitude_source: AttitudeSource,
    /// The pose fix the plant publishes.
    pub pose_fix: PoseFixSettings,
}

/// Everything one closed-loop run of the quadrotor is configured with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadrotorRun {
    /// The scenario: reference and disturbance.
    pub maneuver: Maneuver,
    /// The inner loop's law.
    pub law: Law,
    /// Control rate [Hz].
    pub rate_hz: f64,
    /// Simulated time [s].
    pub duration: f64,
    /// The airframe (the `[quadrotor]` table).
    pub airframe: QuadrotorConfig,
    /// What the judge holds the flight to.
    pub limits: JudgeLimits,
    /// What replaces a missing or refused command.
    pub on_miss: MissPolicy,
    /// Consecutive misses the policy tolerates.
    pub miss_limit: u32,
    /// The faults scheduled (`[[faults]]`, `--fault`): the pose's sensors and the links.
    pub faults: FaultSchedule,
    /// Where the controller takes its attitude from.
    pub attitude_source: AttitudeSource,
    /// The pose fix the plant publishes.
    pub pose_fix: PoseFixSettings,
}

impl Default for QuadrotorRun {
    /// `hover` with PBNTSMC for 10 s at 1 kHz on §2's airframe.
    fn default() -> QuadrotorRun {
        QuadrotorRun {
            maneuver: Maneuver::Hover,
            law: Law::Pbntsmc,
            rate_hz: 1000.0,
            duration: 10.0,
            airframe: QuadrotorConfig::default(),
            limits: JudgeLimits::default(),
            on_miss: MissPolicy::Hold,
            miss_limit: 3,
            faults: FaultSchedule::default(),
            attitude_source: AttitudeSource::Pose,
            pose_fix: PoseFixSettings::default(),
        }
    }
}

impl QuadrotorRun {
    /// The control period dt [s].
    pub fn dt(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// The index N of the run's last sample.
    pub fn intervals(&self) -> u64 {
        (self.duration * self.rate_hz).round() as u64
    }

    /// The airframe's rotors as the controller's mixer knows them.
    pub fn mixer(&self) -> MixerConfig {
        let a = &self.airframe;
        MixerConfig { layout: a.layout, spin: a.spin, l: a.l, k: a.k, b: a.b, omega_min: a.omega_min, omega_max: a.omega_max }
    }

    /// The flight stack this run's controller is built from.
    pub fn flight(&self) -> FlightConfig {
        FlightConfig::for_airframe(self.law, self.mixer(), self.airframe.tau_m, self.airframe.m, self.airframe.g)
    }
}
