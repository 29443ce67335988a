//! Tracking, effort, chattering, observer and adaptation metrics of a run (formulation
//! Section 6), accumulated sample by sample so that nothing but the run's summary is kept.

use attitude_controller::{AttitudeController, AxisDiagnostics};
use attitude_plant::AXES;
use serde::Serialize;

/// Start of the steady-state window of `rmse_lambda1_after_4_5s` [s] (strictly after).
pub const STEADY_STATE_START: f64 = 4.5;
/// Settling band as a fraction of the set-point.
pub const SETTLING_BAND: f64 = 0.02;

/// One axis of one logged sample, as written to the CSV.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisSample {
    /// Measured angle x1 [rad].
    pub angle: f64,
    /// Measured rate x2 [rad/s].
    pub rate: f64,
    /// Torque U [N·m] commanded at this sample.
    pub torque: f64,
    /// True lumped disturbance d of the design model [rad/s²].
    pub disturbance: f64,
    /// The controller's diagnostics at this sample.
    pub control: AxisDiagnostics,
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
}

/// The final adaptive gains of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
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
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AxisMetrics {
    /// √(mean λ1²) over all samples [rad].
    pub rmse_lambda1: f64,
    /// √(mean λ1²) over samples with t > 4.5 s [rad].
    pub rmse_lambda1_after_4_5s: f64,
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
    /// √(mean (d̂ − d)²) [rad/s²].
    pub do_rmse: f64,
    /// Gains at the last logged sample.
    pub gains_final: FinalGains,
    /// max over samples of |Ĥ − H*| (largest component).
    pub max_abs_h_deviation: f64,
    /// [min, max] of ĥ1.
    pub h1_range: [f64; 2],
    /// [min, max] of ĥ2.
    pub h2_range: [f64; 2],
    /// max |Ξ̂| (largest component).
    pub max_abs_xi_hat: f64,
    /// Samples whose update clamped ĥ1 or ĥ2.
    pub projection_hits: u64,
    /// RMS of (Ĥ − H*)·x + (ĥ1 − h1*)·r − (ĥ2 − h2*)·ū [rad/s²].
    pub adaptive_mismatch_rms: f64,
}

/// Per-axis constants the metrics need.
#[derive(Debug, Clone, Copy)]
struct AxisSpec {
    setpoint: f64,
    barrier: f64,
    angle_limit: f64,
    command: f64,
}

#[derive(Debug, Clone, Copy)]
struct AxisAccumulator {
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
    sum_sq_do_error: f64,
    last: AxisDiagnostics,
    max_abs_h_deviation: f64,
    h1_range: [f64; 2],
    h2_range: [f64; 2],
    max_abs_xi_hat: f64,
    projection_hits: u64,
    sum_sq_mismatch: f64,
}

/// Streaming accumulator of the metrics of all three axes.
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    dt: f64,
    h_star: [f64; 2],
    h1_star: f64,
    h2_star: f64,
    samples: u64,
    axes: [AxisAccumulator; 3],
}

impl MetricsAccumulator {
    /// An empty accumulator for the given controller's set-points, barriers and ideal gains.
    pub fn new(controller: &AttitudeController, dt: f64) -> MetricsAccumulator {
        let config = controller.config();
        let design = controller.design();
        let axis = |i: usize| AxisAccumulator {
            spec: AxisSpec {
                setpoint: config.setpoint[i],
                barrier: config.j9[i],
                angle_limit: config.angle_limit[i],
                command: design.command[i],
            },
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
            sum_sq_do_error: 0.0,
            last: AxisDiagnostics::default(),
            max_abs_h_deviation: 0.0,
            h1_range: [f64::INFINITY, f64::NEG_INFINITY],
            h2_range: [f64::INFINITY, f64::NEG_INFINITY],
            max_abs_xi_hat: 0.0,
            projection_hits: 0,
            sum_sq_mismatch: 0.0,
        };
        MetricsAccumulator {
            dt,
            h_star: design.h_star,
            h1_star: design.h1_star,
            h2_star: design.h2_star,
            samples: 0,
            axes: [axis(0), axis(1), axis(2)],
        }
    }

    /// Adds one logged sample; `applied` tells whether its torque was held over a period
    /// (every sample but the last), which is what the effort integrates.
    pub fn add(&mut self, sample: &Sample, applied: bool) {
        let n = self.samples;
        for (acc, s) in self.axes.iter_mut().zip(sample.axes.iter()) {
            let c = &s.control;
            let lambda1 = c.lambda1;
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
            let do_error = c.disturbance_estimate - s.disturbance;
            acc.sum_sq_do_error += do_error * do_error;
            let dh = [c.h[0] - self.h_star[0], c.h[1] - self.h_star[1]];
            acc.max_abs_h_deviation = acc.max_abs_h_deviation.max(dh[0].abs()).max(dh[1].abs());
            acc.h1_range = [acc.h1_range[0].min(c.h1), acc.h1_range[1].max(c.h1)];
            acc.h2_range = [acc.h2_range[0].min(c.h2), acc.h2_range[1].max(c.h2)];
            acc.max_abs_xi_hat = acc.max_abs_xi_hat.max(c.xi_hat[0].abs()).max(c.xi_hat[1].abs());
            acc.projection_hits += u64::from(c.projection_hit);
            let mismatch = dh[0] * s.angle + dh[1] * s.rate + (c.h1 - self.h1_star) * acc.spec.command
                - (c.h2 - self.h2_star) * c.robust_input;
            acc.sum_sq_mismatch += mismatch * mismatch;
            acc.last = *c;
        }
        self.samples += 1;
    }

    /// Number of samples added so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// The metrics of roll, pitch and yaw over the samples added so far.
    pub fn finish(&self) -> [AxisMetrics; 3] {
        let rms = |sum: f64, count: u64| if count == 0 { f64::NAN } else { (sum / count as f64).sqrt() };
        self.axes.map(|acc| AxisMetrics {
            rmse_lambda1: rms(acc.sum_sq_lambda1, self.samples),
            rmse_lambda1_after_4_5s: rms(acc.sum_sq_lambda1_steady, acc.steady_samples),
            max_abs_lambda1: acc.max_abs_lambda1,
            barrier: acc.spec.barrier,
            barrier_violated: !(acc.max_abs_lambda1 < acc.spec.barrier),
            max_abs_angle: acc.max_abs_angle,
            angle_limit: acc.spec.angle_limit,
            angle_within_limit: acc.max_abs_angle < acc.spec.angle_limit,
            settling_time: acc.last_unsettled.map_or(0.0, |t| t + self.dt),
            effort: acc.effort,
            tv: acc.tv,
            tv2: acc.tv2,
            do_rmse: rms(acc.sum_sq_do_error, self.samples),
            gains_final: FinalGains {
                h: acc.last.h,
                h1: acc.last.h1,
                h2: acc.last.h2,
                xi_hat: acc.last.xi_hat,
            },
            max_abs_h_deviation: acc.max_abs_h_deviation,
            h1_range: acc.h1_range,
            h2_range: acc.h2_range,
            max_abs_xi_hat: acc.max_abs_xi_hat,
            projection_hits: acc.projection_hits,
            adaptive_mismatch_rms: rms(acc.sum_sq_mismatch, self.samples),
        })
    }
}

/// Metrics of the three axes by name, as they appear in the JSON report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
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
