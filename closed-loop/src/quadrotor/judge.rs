//! The quadrotor's judge, from the plant's truth (`docs/quadrotor.md`, "The judge"): position
//! error against the reference, the largest roll and pitch against the angle limit, λ1 against
//! the barrier j9 in `attitude`, effort and rotor saturation, and a tracking verdict. What the
//! controller reported (its own λ1, its mixer, its attitude estimate's error) is kept apart.

use super::faults::FlightFaultJudgement;
use super::maneuver::Maneuver;
use super::world::QuadSample;
use super::QuadrotorRun;
use crate::fault_judge::SampleTorque;
use crate::world::LoopEnd;
use crate::DivergedBy;
use attitude_controller::flight::estimator::AttitudeSource;
use serde::{Deserialize, Serialize};

/// What the judge holds a flight to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct JudgeLimits {
    /// Largest |roll| and |pitch| a flight may reach [rad].
    pub angle_limit: f64,
    /// Largest position error over the settling window of `hover`, `position_step` and `gust` [m].
    pub position_tolerance: f64,
    /// Largest position error over the settling window of `circle` [m].
    pub circle_tolerance: f64,
    /// The last fraction of the run that is the settling window.
    pub settle_fraction: f64,
    /// The barrier width j9 per axis that λ1 must stay inside in `attitude` [rad].
    pub j9: [f64; 3],
    /// How far below the scenario's origin the ground plane lies [m]: the truth below it,
    /// descending, is a crash.
    pub ground_clearance: f64,
    /// The hard limit on |roll| and |pitch| [rad]: beyond it the airframe has turned over, a
    /// crash.
    pub crash_angle: f64,
}

impl Default for JudgeLimits {
    /// 0.6 rad; 0.1 m; 0.25 m; the last 20 %; the paper's j9; the ground 1 m below the origin;
    /// a crash beyond 80°.
    fn default() -> JudgeLimits {
        JudgeLimits {
            angle_limit: 0.6,
            position_tolerance: 0.1,
            circle_tolerance: 0.25,
            settle_fraction: 0.2,
            j9: [0.05, 0.035, 0.01],
            ground_clearance: 1.0,
            crash_angle: 80f64.to_radians(),
        }
    }
}

/// A crash: when the run ended on it and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Crash {
    /// Simulation time of the first sample found crashed [s].
    pub t_s: f64,
    /// Why: below the ground plane, or turned over.
    pub cause: String,
}

impl Crash {
    /// The run's exit reason: when and why it crashed.
    pub fn reason(&self) -> String {
        format!("crashed at {:.3} s: {}", self.t_s, self.cause)
    }
}

/// Position error ‖ξ − ξ_ref‖ over the run [m].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PositionJudgement {
    /// Root mean square over every sample.
    pub rmse: f64,
    /// Largest.
    pub max: f64,
    /// Largest over the settling window.
    pub settled_max: f64,
    /// Largest |z − z_ref|.
    pub max_altitude: f64,
}

/// λ1 = η − ψ1 of the truth against j9, in `attitude`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AttitudeJudgement {
    /// Largest |λ1| per axis [rad].
    pub max_lambda1: [f64; 3],
    /// Samples with |λ1| ≥ j9 per axis.
    pub outside_j9: [u64; 3],
}

/// How often each rotor's command sat at a limit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RotorSaturation {
    /// Samples whose command was at or beyond ω_min or ω_max, per rotor.
    pub samples: [u64; 4],
    /// The same as a fraction of the commands applied.
    pub fraction: [f64; 4],
}

/// The error of the attitude the controller reported it ran on, against the truth of the same
/// sample: roll, pitch and yaw (wrapped to (−π, π]).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct EstimateError {
    /// √(mean error²) per angle [rad].
    pub rmse: [f64; 3],
    /// max |error| per angle [rad].
    pub max: [f64; 3],
}

/// A quadrotor run, judged.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QuadrotorSummary {
    /// The scenario.
    pub maneuver: Maneuver,
    /// The inner loop's law.
    pub law: attitude_controller::Law,
    /// Control rate [Hz].
    pub rate_hz: f64,
    /// Samples judged.
    pub samples: u64,
    /// Position error.
    pub position: PositionJudgement,
    /// Largest |roll| and |pitch| [rad].
    pub max_tilt: [f64; 2],
    /// λ1 against j9, in `attitude`.
    pub attitude: Option<AttitudeJudgement>,
    /// ∫ ‖τ‖² dt of the torque the clipped commands ask for [N²·m²·s].
    pub effort: f64,
    /// The standard deviation of each rotor's command over the settling window [rad/s]: where
    /// the reference is still, what the rotors are made to swing by.
    pub command_spread: [f64; 4],
    /// Rotor saturation.
    pub saturation: RotorSaturation,
    /// Samples at which a refused or missing command was replaced; in the JSON
    /// `torques_replaced`, as the paper world's (the commands travel on the torque service).
    #[serde(rename = "torques_replaced")]
    pub replaced: u64,
    /// Commands refused.
    pub rejected: u64,
    /// What the controller reported: its largest |λ1| per axis [rad].
    pub reported_max_lambda1: [f64; 3],
    /// What the controller reported: samples in which its mixer gave way (roll and pitch, yaw,
    /// collective).
    pub reported_mixer: [u64; 3],
    /// Samples whose diagnostics came.
    pub reported: u64,
    /// Where the controller took its attitude from.
    pub attitude_source: AttitudeSource,
    /// What the controller reported: the error of the attitude it ran on.
    pub reported_estimate_error: EstimateError,
    /// Final position [m].
    pub final_position: [f64; 3],
    /// When the run diverged [s], and who found it.
    pub diverged: Option<(f64, DivergedBy)>,
    /// Whether the run ended before its last sample.
    pub ended_early: bool,
    /// Whether the flight tracked as the scenario requires.
    pub tracking_pass: bool,
    /// Why it did not, or what it met.
    pub tracking_verdict: String,
    /// When the airframe crashed [s] and why (absent if it did not).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crashed: Option<Crash>,
    /// The judgement of each scheduled fault, in schedule order (absent without faults).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<FlightFaultJudgement>,
}

/// The judge's sums while the run goes.
#[derive(Debug, Clone, Copy)]
pub struct Judge {
    limits: JudgeLimits,
    settle_from: u64,
    samples: u64,
    applied: u64,
    sum_sq: f64,
    position: PositionJudgement,
    max_tilt: [f64; 2],
    attitude: Option<AttitudeJudgement>,
    effort: f64,
    /// Σc, Σc² and their count per rotor over the settling window.
    spread: ([f64; 4], [f64; 4], u64),
    dt: f64,
    saturated: [u64; 4],
    rejected: u64,
    reported: u64,
    reported_max_lambda1: [f64; 3],
    reported_mixer: [u64; 3],
    /// Σ error² and max |error| of the reported estimate per angle.
    estimate: ([f64; 3], [f64; 3]),
}

impl Judge {
    /// The judge of `run` over samples 0..=`intervals`.
    pub fn new(run: &QuadrotorRun, intervals: u64) -> Judge {
        let limits = run.limits;
        let window = ((intervals as f64) * limits.settle_fraction).round() as u64;
        Judge {
            limits,
            settle_from: intervals.saturating_sub(window),
            samples: 0,
            applied: 0,
            sum_sq: 0.0,
            position: PositionJudgement { rmse: 0.0, max: 0.0, settled_max: 0.0, max_altitude: 0.0 },
            max_tilt: [0.0; 2],
            attitude: (run.maneuver == Maneuver::Attitude).then_some(AttitudeJudgement { max_lambda1: [0.0; 3], outside_j9: [0; 3] }),
            effort: 0.0,
            spread: ([0.0; 4], [0.0; 4], 0),
            dt: run.dt(),
            saturated: [0; 4],
            rejected: 0,
            reported: 0,
            reported_max_lambda1: [0.0; 3],
            reported_mixer: [0; 3],
            estimate: ([0.0; 3], [0.0; 3]),
        }
    }

    /// Adds a logged sample's truth; `applied`: its command is held over a period, clipped to
    /// `omega` = [ω_min, ω_max], and gives the body torque `torque` at steady state.
    pub fn add(&mut self, s: &QuadSample, applied: bool, fate: SampleTorque, omega: [f64; 2], torque: [f64; 3]) {
        self.samples += 1;
        self.rejected += u64::from(fate.rejected);
        let target = s.reference.setpoint.position;
        let error = (0..3).map(|i| (s.position[i] - target[i]).powi(2)).sum::<f64>().sqrt();
        self.sum_sq += error * error;
        let p = &mut self.position;
        p.max = p.max.max(error);
        p.max_altitude = p.max_altitude.max((s.position[2] - target[2]).abs());
        if s.k >= self.settle_from {
            p.settled_max = p.settled_max.max(error);
        }
        self.max_tilt = [self.max_tilt[0].max(s.euler[0].abs()), self.max_tilt[1].max(s.euler[1].abs())];
        if let (Some(a), Some(psi)) = (self.attitude.as_mut(), s.psi) {
            for (i, (angle, psi)) in s.euler.iter().zip(psi).enumerate() {
                let lambda = (angle - psi).abs();
                a.max_lambda1[i] = a.max_lambda1[i].max(lambda);
                a.outside_j9[i] += u64::from(lambda.partial_cmp(&self.limits.j9[i]) != Some(core::cmp::Ordering::Less));
            }
        }
        if applied {
            self.applied += 1;
            let clipped = s.command.map(|w| w.clamp(omega[0], omega[1]));
            self.effort += (torque[0] * torque[0] + torque[1] * torque[1] + torque[2] * torque[2]) * self.dt;
            for (count, w) in self.saturated.iter_mut().zip(s.command) {
                *count += u64::from(!(w > omega[0] && w < omega[1]));
            }
            if s.k >= self.settle_from {
                let (sum, sum_sq, n) = &mut self.spread;
                for (i, c) in clipped.iter().enumerate() {
                    sum[i] += c;
                    sum_sq[i] += c * c;
                }
                *n += 1;
            }
        }
    }

    /// Adds what the controller reported of a final sample.
    pub fn add_reported(&mut self, s: &QuadSample) {
        let Some(d) = s.reported else { return };
        self.reported += 1;
        for i in 0..3 {
            self.reported_max_lambda1[i] = self.reported_max_lambda1[i].max(d.lambda1[i].abs());
        }
        for (count, gave) in self.reported_mixer.iter_mut().zip([d.mixer.roll_pitch, d.mixer.yaw, d.mixer.collective]) {
            *count += u64::from(gave);
        }
        let (sum_sq, max) = &mut self.estimate;
        for i in 0..3 {
            let d = d.estimate[i] - s.euler[i];
            let error = d.sin().atan2(d.cos());
            sum_sq[i] += error * error;
            max[i] = max[i].max(error.abs());
        }
    }

    /// The run's summary.
    pub fn summary(&self, run: &QuadrotorRun, end: &LoopEnd, final_position: [f64; 3], faults: Vec<FlightFaultJudgement>) -> QuadrotorSummary {
        let position = PositionJudgement { rmse: (self.sum_sq / self.samples.max(1) as f64).sqrt(), ..self.position };
        let fraction = self.saturated.map(|n| if self.applied > 0 { n as f64 / self.applied as f64 } else { 0.0 });
        let ended_early = end.k < end.intervals;
        let (tracking_pass, tracking_verdict) = self.verdict(run.maneuver, &position, end, ended_early);
        QuadrotorSummary {
            maneuver: run.maneuver,
            law: run.law,
            rate_hz: run.rate_hz,
            samples: self.samples,
            position,
            max_tilt: self.max_tilt,
            attitude: self.attitude,
            effort: self.effort,
            command_spread: self.command_spread(),
            saturation: RotorSaturation { samples: self.saturated, fraction },
            replaced: end.replaced,
            rejected: self.rejected,
            reported_max_lambda1: self.reported_max_lambda1,
            reported_mixer: self.reported_mixer,
            reported: self.reported,
            attitude_source: run.attitude_source,
            reported_estimate_error: EstimateError {
                rmse: self.estimate.0.map(|sum| (sum / self.reported.max(1) as f64).sqrt()),
                max: self.estimate.1,
            },
            final_position,
            diverged: end.diverged,
            ended_early,
            tracking_pass,
            tracking_verdict,
            crashed: end.crashed.map(|(t_s, why)| Crash { t_s, cause: why.to_string() }),
            faults,
        }
    }

    fn command_spread(&self) -> [f64; 4] {
        let (sum, sum_sq, n) = self.spread;
        let n = n.max(1) as f64;
        core::array::from_fn(|i| (sum_sq[i] / n - (sum[i] / n).powi(2)).max(0.0).sqrt())
    }

    fn verdict(&self, maneuver: Maneuver, position: &PositionJudgement, end: &LoopEnd, ended_early: bool) -> (bool, String) {
        let l = &self.limits;
        let tilt = self.max_tilt[0].max(self.max_tilt[1]);
        if let Some((t, by)) = end.diverged {
            return (false, format!("diverged at {t:.3} s ({})", by.name()));
        }
        if let Some((t, why)) = end.crashed {
            return (false, format!("crashed at {t:.3} s: {why}"));
        }
        if ended_early {
            return (false, format!("ended at sample {} of {}", end.k, end.intervals));
        }
        if tilt >= l.angle_limit {
            return (false, format!("tilt {tilt:.3} rad reached the limit {} rad", l.angle_limit));
        }
        match (maneuver, self.attitude) {
            (Maneuver::Attitude, Some(a)) => match (0..3).find(|&i| a.outside_j9[i] > 0) {
                Some(i) => {
                    (false, format!("|λ1| of axis {i} left j9 = {} rad in {} samples (max {:.4})", l.j9[i], a.outside_j9[i], a.max_lambda1[i]))
                }
                None => (true, format!("|λ1| inside j9 on every axis (max {:.4?} rad)", a.max_lambda1)),
            },
            _ => {
                let tolerance = if maneuver == Maneuver::Circle { l.circle_tolerance } else { l.position_tolerance };
                let pass = position.settled_max < tolerance;
                let word = if pass { "within" } else { "beyond" };
                (pass, format!("settled position error {:.4} m {word} {tolerance} m", position.settled_max))
            }
        }
    }
}
