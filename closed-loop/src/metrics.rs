//! Tracking, effort, chattering, observer and adaptation metrics of a run (formulation
//! Section 6), accumulated sample by sample so that nothing but the run's summary is kept.
//!
//! The plant is the judge: tracking error, limits, barrier, settling, effort and chattering
//! come from its own state, its own reference trajectory and the torque it applied. The observer
//! and adaptation metrics need the controller's internals (d̂, u, Ĥ, ĥ, Ξ̂): they are computed from
//! what the controller *reports*, over the samples it reported, and are `null` when it reported
//! none.

use attitude_controller::{AxisDiagnostics, Design};
use attitude_model::AXES;
use serde::{Deserialize, Serialize};

/// Start of the steady-state window of `rmse_lambda1_after_4_5s` [s] (strictly after).
pub const STEADY_STATE_START: f64 = 4.5;
/// Settling band as a fraction of the set-point.
pub const SETTLING_BAND: f64 = 0.02;

/// One axis of one logged sample: the plant's truth, and what the controller reported.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisSample {
    /// Measured angle x1 [rad].
    pub angle: f64,
    /// Measured rate x2 [rad/s].
    pub rate: f64,
    /// Torque U [N·m] applied from this sample on.
    pub torque: f64,
    /// The plant's reference trajectory [ψ1 (rad), ψ2 (rad/s)] at this sample.
    pub reference: [f64; 2],
    /// Tracking error λ1 = x1 − ψ1 against the plant's reference [rad].
    pub tracking_error: f64,
    /// True angular acceleration x2' at this sample with U applied [rad/s²].
    pub acceleration: f64,
}

/// One logged control sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    /// Sample index k.
    pub k: u64,
    /// Sample time t_k = k·dt [s].
    pub t: f64,
    /// Roll, pitch, yaw.
    pub axes: [AxisSample; 3],
    /// The controller's diagnostics of this sample, if it reported them.
    pub reported: Option<[AxisDiagnostics; 3]>,
}

impl Sample {
    /// The true lumped disturbance d of the design model on axis `i` [rad/s²] (formulation
    /// Section 6): needs the controller's reported u and Ξ̂.
    pub fn lumped_disturbance(&self, i: usize) -> Option<f64> {
        let c = self.reported?[i];
        let s = &self.axes[i];
        let model = -s.angle - s.rate + c.mrac_input + c.xi_hat[0] * s.angle + c.xi_hat[1] * s.rate;
        Some(s.acceleration - model)
    }
}

/// The final adaptive gains of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FinalGains {
    /// Ĥ = [Ĥ1, Ĥ2].
    #[serde(rename = "H")]
    pub h: [f64; 2],
    /// ĥ1.
    pub h1: f64,
    /// ĥ2.
    pub h2: f64,
    /// Ξ̂ = [Ξ̂1, Ξ̂2].
    pub xi_hat: [f64; 2],
}

/// The metrics of one axis over the logged samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AxisMetrics {
    /// √(mean λ1²) over all samples, λ1 against the plant's reference [rad].
    pub rmse_lambda1: f64,
    /// √(mean λ1²) over samples with t > 4.5 s [rad]; `None` (JSON `null`) for a shorter run.
    pub rmse_lambda1_after_4_5s: Option<f64>,
    /// max |λ1| [rad].
    pub max_abs_lambda1: f64,
    /// Barrier width j9 of this axis [rad].
    pub barrier: f64,
    /// Whether some |λ1| ≥ j9.
    pub barrier_violated: bool,
    /// max |x1| [rad].
    pub max_abs_angle: f64,
    /// Angle limit kc of this axis [rad].
    pub angle_limit: f64,
    /// Whether max |x1| < kc.
    pub angle_within_limit: bool,
    /// 2 % settling time: t of the last sample outside the band, plus dt (0 if never outside) [s].
    pub settling_time: f64,
    /// Σ U²·dt over the applied samples [N²·m²·s].
    pub effort: f64,
    /// Σ |U_k − U_{k−1}| [N·m].
    pub tv: f64,
    /// Σ |U_k − 2U_{k−1} + U_{k−2}| [N·m].
    pub tv2: f64,
    /// Reported: √(mean (d̂ − d)²) [rad/s²].
    pub do_rmse: Option<f64>,
    /// Reported: gains at the last reported sample.
    pub gains_final: Option<FinalGains>,
    /// Reported: max over samples of |Ĥ − H*| (largest component).
    pub max_abs_h_deviation: Option<f64>,
    /// Reported: [min, max] of ĥ1.
    pub h1_range: Option<[f64; 2]>,
    /// Reported: [min, max] of ĥ2.
    pub h2_range: Option<[f64; 2]>,
    /// Reported: max |Ξ̂| (largest component).
    pub max_abs_xi_hat: Option<f64>,
    /// Reported: samples whose update clamped ĥ1 or ĥ2.
    pub projection_hits: Option<u64>,
    /// Reported: RMS of (Ĥ − H*)·x + (ĥ1 − h1*)·r − (ĥ2 − h2*)·ū [rad/s²].
    pub adaptive_mismatch_rms: Option<f64>,
    /// Cross-check: max |λ1 reported − λ1 of the plant| over the reported samples [rad].
    pub reported_lambda1_max_difference: Option<f64>,
    /// Cross-check: reported samples whose λ1 differs from the plant's own by more than
    /// [`LAMBDA1_TOLERANCE`]: diagnostics that disagree with the plant's truth (a count, not a
    /// verdict).
    pub reported_lambda1_disagreements: Option<u64>,
}

/// How far a reported λ1 may be from the plant's own before it counts as a disagreement
/// [rad]: far above rounding (a controller computing x1 − ψ1 from the published state and
/// reference agrees to the last bit), far below any barrier.
pub const LAMBDA1_TOLERANCE: f64 = 1e-9;

/// The keys of [`AxisMetrics`] that come from what the controller reported, not from the
/// plant's truth: `null` when it reported nothing.
pub const REPORTED_KEYS: [&str; 10] = [
    "do_rmse",
    "gains_final",
    "max_abs_h_deviation",
    "h1_range",
    "h2_range",
    "max_abs_xi_hat",
    "projection_hits",
    "adaptive_mismatch_rms",
    "reported_lambda1_max_difference",
    "reported_lambda1_disagreements",
];

/// Per-axis constants the metrics need.
#[derive(Debug, Clone, Copy)]
struct AxisSpec {
    setpoint: f64,
    barrier: f64,
    angle_limit: f64,
    command: f64,
}

/// What the judge needs to know of the scenario: set-points, limits and the ideal gains.
#[derive(Debug, Clone, Copy)]
pub struct JudgeSpec {
    /// Set-points θd [rad].
    pub setpoint: [f64; 3],
    /// Barrier widths j9 [rad].
    pub barrier: [f64; 3],
    /// Angle limits kc [rad].
    pub angle_limit: [f64; 3],
    /// Commands r of the set-points.
    pub command: [f64; 3],
    /// The design with the ideal gains H*, h1*, h2*.
    pub design: Design,
}

#[derive(Debug, Clone, Copy)]
struct TruthAxis {
    spec: AxisSpec,
    sum_sq_lambda1: f64,
    sum_sq_lambda1_steady: f64,
    steady_samples: u64,
    max_abs_lambda1: f64,
    max_abs_angle: f64,
    last_unsettled: Option<f64>,
    effort: f64,
    tv: f64,
    tv2: f64,
    previous_torque: [f64; 2],
}

#[derive(Debug, Clone, Copy)]
struct ReportedAxis {
    sum_sq_do_error: f64,
    last: AxisDiagnostics,
    max_abs_h_deviation: f64,
    h1_range: [f64; 2],
    h2_range: [f64; 2],
    max_abs_xi_hat: f64,
    projection_hits: u64,
    sum_sq_mismatch: f64,
    max_lambda1_difference: f64,
    lambda1_disagreements: u64,
}

/// Streaming accumulator of the metrics of all three axes.
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    dt: f64,
    h_star: [f64; 2],
    h1_star: f64,
    h2_star: f64,
    samples: u64,
    reported_samples: u64,
    truth: [TruthAxis; 3],
    reported: [ReportedAxis; 3],
}

impl MetricsAccumulator {
    /// An empty accumulator for the scenario's set-points, barriers, limits and ideal gains.
    pub fn new(spec: &JudgeSpec, dt: f64) -> MetricsAccumulator {
        let truth = |i: usize| TruthAxis {
            spec: AxisSpec { setpoint: spec.setpoint[i], barrier: spec.barrier[i], angle_limit: spec.angle_limit[i], command: spec.command[i] },
            sum_sq_lambda1: 0.0,
            sum_sq_lambda1_steady: 0.0,
            steady_samples: 0,
            max_abs_lambda1: 0.0,
            max_abs_angle: 0.0,
            last_unsettled: None,
            effort: 0.0,
            tv: 0.0,
            tv2: 0.0,
            previous_torque: [0.0; 2],
        };
        let reported = ReportedAxis {
            sum_sq_do_error: 0.0,
            last: AxisDiagnostics::default(),
            max_abs_h_deviation: 0.0,
            h1_range: [f64::INFINITY, f64::NEG_INFINITY],
            h2_range: [f64::INFINITY, f64::NEG_INFINITY],
            max_abs_xi_hat: 0.0,
            projection_hits: 0,
            sum_sq_mismatch: 0.0,
            max_lambda1_difference: 0.0,
            lambda1_disagreements: 0,
        };
        MetricsAccumulator {
            dt,
            h_star: spec.design.h_star,
            h1_star: spec.design.h1_star,
            h2_star: spec.design.h2_star,
            samples: 0,
            reported_samples: 0,
            truth: [truth(0), truth(1), truth(2)],
            reported: [reported; 3],
        }
    }

    /// Adds one sample's truth; `applied` tells whether its torque was held over a period
    /// (every sample but the last), which is what the effort integrates.
    pub fn add_truth(&mut self, sample: &Sample, applied: bool) {
        let n = self.samples;
        for (acc, s) in self.truth.iter_mut().zip(sample.axes.iter()) {
            let lambda1 = s.tracking_error;
            acc.sum_sq_lambda1 += lambda1 * lambda1;
            if sample.t > STEADY_STATE_START {
                acc.sum_sq_lambda1_steady += lambda1 * lambda1;
                acc.steady_samples += 1;
            }
            acc.max_abs_lambda1 = acc.max_abs_lambda1.max(lambda1.abs());
            acc.max_abs_angle = acc.max_abs_angle.max(s.angle.abs());
            if (s.angle - acc.spec.setpoint).abs() > SETTLING_BAND * acc.spec.setpoint.abs() {
                acc.last_unsettled = Some(sample.t);
            }
            if applied {
                acc.effort += s.torque * s.torque * self.dt;
            }
            let [u1, u2] = acc.previous_torque;
            if n >= 1 {
                acc.tv += (s.torque - u1).abs();
            }
            if n >= 2 {
                acc.tv2 += (s.torque - 2.0 * u1 + u2).abs();
            }
            acc.previous_torque = [s.torque, u1];
        }
        self.samples += 1;
    }

    /// Adds what the controller reported for one sample, in sample order.
    pub fn add_reported(&mut self, sample: &Sample) {
        let Some(reported) = sample.reported else { return };
        for (i, (acc, c)) in self.reported.iter_mut().zip(reported.iter()).enumerate() {
            let s = &sample.axes[i];
            let truth = &self.truth[i];
            let disturbance = sample.lumped_disturbance(i).unwrap_or(f64::NAN);
            let do_error = c.disturbance_estimate - disturbance;
            acc.sum_sq_do_error += do_error * do_error;
            let dh = [c.h[0] - self.h_star[0], c.h[1] - self.h_star[1]];
            acc.max_abs_h_deviation = acc.max_abs_h_deviation.max(dh[0].abs()).max(dh[1].abs());
            acc.h1_range = [acc.h1_range[0].min(c.h1), acc.h1_range[1].max(c.h1)];
            acc.h2_range = [acc.h2_range[0].min(c.h2), acc.h2_range[1].max(c.h2)];
            acc.max_abs_xi_hat = acc.max_abs_xi_hat.max(c.xi_hat[0].abs()).max(c.xi_hat[1].abs());
            acc.projection_hits += u64::from(c.projection_hit);
            let mismatch = dh[0] * s.angle + dh[1] * s.rate + (c.h1 - self.h1_star) * truth.spec.command - (c.h2 - self.h2_star) * c.robust_input;
            acc.sum_sq_mismatch += mismatch * mismatch;
            let difference = (c.lambda1 - s.tracking_error).abs();
            acc.max_lambda1_difference = acc.max_lambda1_difference.max(difference);
            acc.lambda1_disagreements += u64::from(difference > LAMBDA1_TOLERANCE || difference.is_nan());
            acc.last = *c;
        }
        self.reported_samples += 1;
    }

    /// Number of samples added so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// Number of samples the controller reported diagnostics for.
    pub fn reported_samples(&self) -> u64 {
        self.reported_samples
    }

    /// The metrics of roll, pitch and yaw over the samples added so far.
    pub fn finish(&self) -> [AxisMetrics; 3] {
        let rms = |sum: f64, count: u64| if count == 0 { f64::NAN } else { (sum / count as f64).sqrt() };
        let reported = self.reported_samples;
        fn when<T>(reported: u64, value: T) -> Option<T> {
            (reported > 0).then_some(value)
        }
        [0, 1, 2].map(|i| {
            let (acc, rep) = (&self.truth[i], &self.reported[i]);
            AxisMetrics {
                rmse_lambda1: rms(acc.sum_sq_lambda1, self.samples),
                rmse_lambda1_after_4_5s: (acc.steady_samples > 0).then(|| rms(acc.sum_sq_lambda1_steady, acc.steady_samples)),
                max_abs_lambda1: acc.max_abs_lambda1,
                barrier: acc.spec.barrier,
                barrier_violated: acc.max_abs_lambda1.partial_cmp(&acc.spec.barrier) != Some(core::cmp::Ordering::Less),
                max_abs_angle: acc.max_abs_angle,
                angle_limit: acc.spec.angle_limit,
                angle_within_limit: acc.max_abs_angle < acc.spec.angle_limit,
                settling_time: acc.last_unsettled.map_or(0.0, |t| t + self.dt),
                effort: acc.effort,
                tv: acc.tv,
                tv2: acc.tv2,
                do_rmse: when(reported, rms(rep.sum_sq_do_error, reported)),
                gains_final: when(reported, FinalGains { h: rep.last.h, h1: rep.last.h1, h2: rep.last.h2, xi_hat: rep.last.xi_hat }),
                max_abs_h_deviation: when(reported, rep.max_abs_h_deviation),
                h1_range: when(reported, rep.h1_range),
                h2_range: when(reported, rep.h2_range),
                max_abs_xi_hat: when(reported, rep.max_abs_xi_hat),
                projection_hits: when(reported, rep.projection_hits),
                adaptive_mismatch_rms: when(reported, rms(rep.sum_sq_mismatch, reported)),
                reported_lambda1_max_difference: when(reported, rep.max_lambda1_difference),
                reported_lambda1_disagreements: when(reported, rep.lambda1_disagreements),
            }
        })
    }
}

/// Metrics of the three axes by name, as they appear in the JSON report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AxesMetrics {
    /// Roll (α).
    pub roll: AxisMetrics,
    /// Pitch (β).
    pub pitch: AxisMetrics,
    /// Yaw (γ).
    pub yaw: AxisMetrics,
}

impl From<[AxisMetrics; 3]> for AxesMetrics {
    fn from([roll, pitch, yaw]: [AxisMetrics; 3]) -> Self {
        AxesMetrics { roll, pitch, yaw }
    }
}

impl AxesMetrics {
    /// The axes with their names, roll first.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, &AxisMetrics)> {
        AXES.iter().map(|a| a.name()).zip([&self.roll, &self.pitch, &self.yaw])
    }
}
