//! Checks every received sample before use. A sample that fails is rejected and counted by
//! kind; the receiving loop then answers with its safe behaviour, and nothing of the sample
//! reaches the control law or the simulation.

use crate::wire::{StateSample, TorqueSample, TORQUE_STATUS_OK};
use attitude_controller::ControlOutput;
use attitude_plant::AttitudeState;
use core::f64::consts::FRAC_PI_2;
use serde::Serialize;

/// Why a state sample was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateRejection {
    /// An angle, rate or applied torque is NaN or infinite.
    NonFinite,
    /// Roll or pitch is outside (−π/2, π/2), the model's singularity (paper Assumption 1).
    AngleOutOfRange,
    /// Published longer ago than the allowed age, or stamped in the future.
    Stale,
}

/// Why a torque sample was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TorqueRejection {
    /// A torque or diagnostic is NaN or infinite.
    NonFinite,
    /// A torque exceeds the configured limit.
    OverLimit,
    /// It echoes another state's publish time than the state it claims to answer.
    EchoMismatch,
    /// Stamped before the state it answers, or in the future.
    BadTimestamp,
    /// The controller refused the state (status not OK).
    ControllerRefused,
}

/// Tolerance for a time stamp ahead of the receiver's clock [ns].
pub const FUTURE_TOLERANCE_NS: u64 = 1_000_000;

/// Checks a state sample (of the right version) received at `now_ns`; `max_age_ns` bounds how
/// old its publish time may be.
pub fn check_state(sample: &StateSample, now_ns: u64, max_age_ns: Option<u64>) -> Result<AttitudeState, StateRejection> {
    let state = AttitudeState {
        angle: sample.angle,
        rate: sample.rate,
    };
    if !state.is_bounded_by(f64::MAX) || !sample.applied_torque.iter().all(|u| u.is_finite()) {
        return Err(StateRejection::NonFinite);
    }
    if sample.angle[..2].iter().any(|a| a.abs() >= FRAC_PI_2) {
        return Err(StateRejection::AngleOutOfRange);
    }
    let too_old = max_age_ns.is_some_and(|age| now_ns.saturating_sub(sample.t_pub_ns) > age);
    if too_old || sample.t_pub_ns > now_ns + FUTURE_TOLERANCE_NS {
        return Err(StateRejection::Stale);
    }
    Ok(state)
}

/// Checks a torque sample (of the right version) answering `state`, received at `now_ns`.
pub fn check_torque(
    sample: &TorqueSample,
    state: &StateSample,
    now_ns: u64,
    max_abs_torque: f64,
) -> Result<ControlOutput, TorqueRejection> {
    if sample.status != TORQUE_STATUS_OK {
        return Err(TorqueRejection::ControllerRefused);
    }
    if sample.state_t_pub_ns != state.t_pub_ns {
        return Err(TorqueRejection::EchoMismatch);
    }
    if sample.t_pub_ns < state.t_pub_ns || sample.t_pub_ns > now_ns + FUTURE_TOLERANCE_NS {
        return Err(TorqueRejection::BadTimestamp);
    }
    let output = sample.output().map_err(|_| TorqueRejection::NonFinite)?;
    let finite = output.torque.iter().all(|u| u.is_finite())
        && output.axes.iter().all(|a| {
            [a.lambda1, a.lambda2, a.psi[0], a.psi[1], a.sliding, a.robust_input, a.mrac_input, a.disturbance_estimate]
                .into_iter()
                .chain([a.h[0], a.h[1], a.h1, a.h2, a.xi_hat[0], a.xi_hat[1]])
                .all(f64::is_finite)
        });
    if !finite {
        return Err(TorqueRejection::NonFinite);
    }
    if output.torque.iter().any(|u| u.abs() > max_abs_torque) {
        return Err(TorqueRejection::OverLimit);
    }
    Ok(output)
}

/// Rejected state samples by kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct StateRejections {
    /// NaN or infinite values.
    pub non_finite: u64,
    /// Roll or pitch outside (−π/2, π/2).
    pub angle_out_of_range: u64,
    /// Too old or stamped in the future.
    pub stale: u64,
    /// A seq not newer than the last one (duplicate or out of order); ignored, not answered.
    pub out_of_order: u64,
}

impl StateRejections {
    /// Counts one rejection.
    pub fn record(&mut self, why: StateRejection) {
        match why {
            StateRejection::NonFinite => self.non_finite += 1,
            StateRejection::AngleOutOfRange => self.angle_out_of_range += 1,
            StateRejection::Stale => self.stale += 1,
        }
    }

    /// All rejections.
    pub fn total(&self) -> u64 {
        self.non_finite + self.angle_out_of_range + self.stale + self.out_of_order
    }
}

/// Rejected torque samples by kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct TorqueRejections {
    /// NaN or infinite values.
    pub non_finite: u64,
    /// Torque beyond the limit.
    pub over_limit: u64,
    /// Echo of another state's publish time.
    pub echo_mismatch: u64,
    /// Time stamp before the state or in the future.
    pub bad_timestamp: u64,
    /// The controller refused the state.
    pub controller_refused: u64,
}

impl TorqueRejections {
    /// Counts one rejection.
    pub fn record(&mut self, why: TorqueRejection) {
        match why {
            TorqueRejection::NonFinite => self.non_finite += 1,
            TorqueRejection::OverLimit => self.over_limit += 1,
            TorqueRejection::EchoMismatch => self.echo_mismatch += 1,
            TorqueRejection::BadTimestamp => self.bad_timestamp += 1,
            TorqueRejection::ControllerRefused => self.controller_refused += 1,
        }
    }

    /// All rejections.
    pub fn total(&self) -> u64 {
        self.non_finite + self.over_limit + self.echo_mismatch + self.bad_timestamp + self.controller_refused
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(angle: [f64; 3], t_pub_ns: u64) -> StateSample {
        StateSample::new(5, 0, t_pub_ns, &AttitudeState { angle, rate: [0.0; 3] }, None, 0)
    }

    #[test]
    fn states_are_checked_in_order_of_severity() {
        let now = 10_000_000;
        assert!(check_state(&state([0.1, 0.2, 3.0], now), now, Some(1000)).is_ok());
        assert_eq!(check_state(&state([f64::NAN, 0.0, 0.0], now), now, None), Err(StateRejection::NonFinite));
        assert_eq!(check_state(&state([0.0, -FRAC_PI_2, 0.0], now), now, None), Err(StateRejection::AngleOutOfRange));
        assert_eq!(check_state(&state([0.0; 3], now - 2000), now, Some(1000)), Err(StateRejection::Stale));
        assert!(check_state(&state([0.0; 3], now - 2000), now, None).is_ok());
        assert_eq!(check_state(&state([0.0; 3], now + 2 * FUTURE_TOLERANCE_NS), now, None), Err(StateRejection::Stale));
    }

    #[test]
    fn torques_are_checked_against_the_state_they_answer() {
        let s = state([0.0; 3], 1_000);
        let mut output = ControlOutput::default();
        output.torque = [0.5, -0.5, 0.1];
        let good = TorqueSample::answer(&s, 2_000, &output);
        assert_eq!(check_torque(&good, &s, 3_000, 1.0), Ok(output));
        assert_eq!(check_torque(&good, &s, 3_000, 0.4), Err(TorqueRejection::OverLimit));
        let mut echo = good;
        echo.state_t_pub_ns = 999;
        assert_eq!(check_torque(&echo, &s, 3_000, 1.0), Err(TorqueRejection::EchoMismatch));
        let mut early = good;
        early.t_pub_ns = 500;
        assert_eq!(check_torque(&early, &s, 3_000, 1.0), Err(TorqueRejection::BadTimestamp));
        let mut nan = good;
        nan.diagnostics[2].h1 = f64::NAN;
        assert_eq!(check_torque(&nan, &s, 3_000, 1.0), Err(TorqueRejection::NonFinite));
        let refused = TorqueSample::rejection(&s, 2_000);
        assert_eq!(check_torque(&refused, &s, 3_000, 1.0), Err(TorqueRejection::ControllerRefused));
    }
}
