//! The summary of one run of the paper's world: its options, its length and the per-axis
//! metrics.

use crate::exit::RunEnd;
use crate::fault_judge::FaultJudgement;
use crate::metrics::{AxesMetrics, MetricsAccumulator};
use crate::sim_config::SimConfig;
use crate::world::LoopEnd;
use crate::DivergedBy;
use serde::{Deserialize, Serialize};

/// The summary of one run: its options, its length and the per-axis metrics. `C` says why it
/// ended: the run's own end here, or what a process that ran it reports instead.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunReport<C = RunEnd> {
    /// Why the run ended.
    pub exit_cause: C,
    /// Why the run ended, in words.
    pub exit_reason: String,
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
    /// Samples at which the plant applied the miss policy's torque instead of a fresh one
    /// (missing, late or rejected).
    pub torques_replaced: u64,
    /// Samples for which the controller reported its diagnostics.
    pub reported_samples: u64,
    /// Whether the run stopped early on a non-finite or out-of-range state, torque or
    /// controller value.
    pub diverged: bool,
    /// Simulation time of the divergence [s].
    pub diverged_at: Option<f64>,
    /// Who found the divergence.
    pub diverged_by: Option<DivergedBy>,
    /// The tracking verdict: the judge's limits held on every axis at every sample.
    pub tracking_verdict: TrackingVerdict,
    /// Set-points θd [rad].
    pub setpoint: [f64; 3],
    /// Whether the plant's matched uncertainty was on.
    pub uncertainty: bool,
    /// Plant inertia scale.
    pub inertia_scale: f64,
    /// Residual rotor speed [rad/s].
    pub omega_r: f64,
    /// Axes the disturbance acts on.
    pub dist_axes: attitude_plant::DisturbanceAxes,
    /// The settings of our law when this process ran it (`sim`); absent when the law ran in
    /// another process (the plant's: the controller's identity gives its settings).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law_settings: Option<LawSettings>,
    /// Per-axis metrics.
    pub axes: AxesMetrics,
    /// What the plant judged of each scheduled fault, in schedule order (absent without faults).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<FaultJudgement>,
}

/// Our law's settings a report names besides its law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LawSettings {
    /// Adaptive-law signs.
    pub adapt: attitude_controller::Adaptation,
    /// Barrier-term form.
    pub barrier: attitude_controller::BarrierForm,
    /// Whether the projection of ĥ1, ĥ2 was on.
    pub projection: bool,
    /// Boundary layer ε.
    pub epsilon: f64,
}

/// Whether the tracking limits held: |x1 − ψ1| under the barrier j9 and |x1| under kc at every
/// sample, on every axis.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TrackingVerdict {
    /// The limits held on every axis.
    pub pass: bool,
    /// The axes on which one did not, roll first.
    pub failed_axes: Vec<String>,
}

impl TrackingVerdict {
    /// The verdict of the per-axis metrics.
    pub fn of(axes: &AxesMetrics) -> TrackingVerdict {
        let failed_axes: Vec<String> =
            axes.iter().filter(|(_, a)| a.barrier_violated || !a.angle_within_limit).map(|(name, _)| name.to_string()).collect();
        TrackingVerdict { pass: failed_axes.is_empty(), failed_axes }
    }
}

impl<C> RunReport<C> {
    /// The same report with its exit cause mapped by `f`.
    pub fn with_cause<D>(self, f: impl FnOnce(C) -> D) -> RunReport<D> {
        let RunReport {
            exit_cause,
            exit_reason,
            controller,
            scenario,
            rate_hz,
            duration,
            samples,
            torques_replaced,
            reported_samples,
            diverged,
            diverged_at,
            diverged_by,
            tracking_verdict,
            setpoint,
            uncertainty,
            inertia_scale,
            omega_r,
            dist_axes,
            law_settings,
            axes,
            faults,
        } = self;
        RunReport {
            exit_cause: f(exit_cause),
            exit_reason,
            controller,
            scenario,
            rate_hz,
            duration,
            samples,
            torques_replaced,
            reported_samples,
            diverged,
            diverged_at,
            diverged_by,
            tracking_verdict,
            setpoint,
            uncertainty,
            inertia_scale,
            omega_r,
            dist_axes,
            law_settings,
            axes,
            faults,
        }
    }
}

impl RunReport {
    /// The report of a run of `config` that ended as `end` says, as completed (or diverged).
    pub fn new(config: &SimConfig, end: &LoopEnd, metrics: &MetricsAccumulator, faults: Vec<FaultJudgement>) -> RunReport {
        let exit_reason = match end.diverged {
            Some((t, by)) => format!("completed: diverged at t = {t} s, found by the {}", by.name()),
            None if end.k == end.intervals && metrics.samples() > end.intervals => "completed".to_string(),
            None => format!("completed {} of {} samples", metrics.samples(), end.intervals + 1),
        };
        let axes: AxesMetrics = metrics.finish().into();
        RunReport {
            exit_cause: RunEnd::Completed,
            exit_reason,
            controller: config.controller.law.name().to_string(),
            scenario: config.scenario.name().to_string(),
            rate_hz: config.rate_hz,
            duration: config.duration,
            samples: metrics.samples(),
            torques_replaced: end.replaced,
            reported_samples: metrics.reported_samples(),
            diverged: end.diverged.is_some(),
            diverged_at: end.diverged.map(|d| d.0),
            diverged_by: end.diverged.map(|d| d.1),
            tracking_verdict: TrackingVerdict::of(&axes),
            setpoint: config.setpoint,
            uncertainty: config.plant.uncertainty,
            inertia_scale: config.plant.inertia_scale,
            omega_r: config.plant.omega_r,
            dist_axes: config.plant.disturbance_axes,
            law_settings: Some(LawSettings {
                adapt: config.controller.adapt,
                barrier: config.controller.barrier,
                projection: config.controller.projection,
                epsilon: config.controller.epsilon,
            }),
            axes,
            faults,
        }
    }
}
