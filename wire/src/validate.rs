//! Checks every received sample before use. A sample that fails is rejected and counted by
//! kind; the receiving loop then answers with its safe behaviour, and nothing of the sample
//! reaches the control law or the simulation. Every peer-supplied integer is compared with
//! checked or saturating arithmetic: a hostile value cannot overflow.

use crate::header::{CommandWire, DiagnosticsWire, StateWire};
use crate::samples::{IdentitySample, TORQUE_STATUS_DIVERGED, TORQUE_STATUS_OK, TORQUE_STATUS_STATE_REJECTED, WIRE_VERSION};
use crate::tally::{Cause, Tally};
use serde::{Deserialize, Serialize};

/// Why a state sample was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateRejection {
    /// Its `version` is not its world's wire version.
    WrongVersion,
    /// An angle, rate, applied torque or set-point is NaN or infinite.
    NonFinite,
    /// Roll or pitch (or a set-point) is outside (−π/2, π/2), the model's singularity (paper
    /// Assumption 1).
    AngleOutOfRange,
    /// The period is not the receiver's (more than 1 ns apart: a plant at another rate).
    BadPeriod,
    /// Published longer ago than the allowed age, or stamped in the future.
    Stale,
    /// A seq not newer than the last one (duplicate or out of order): ignored, not answered.
    /// The receiving loop decides it; [`check_state`] never returns it.
    OutOfOrder,
}

impl Cause for StateRejection {
    const ALL: &'static [StateRejection] = &[
        StateRejection::WrongVersion,
        StateRejection::NonFinite,
        StateRejection::AngleOutOfRange,
        StateRejection::BadPeriod,
        StateRejection::Stale,
        StateRejection::OutOfOrder,
    ];

    fn name(self) -> &'static str {
        match self {
            StateRejection::WrongVersion => "wrong_version",
            StateRejection::NonFinite => "non_finite",
            StateRejection::AngleOutOfRange => "angle_out_of_range",
            StateRejection::BadPeriod => "bad_period",
            StateRejection::Stale => "stale",
            StateRejection::OutOfOrder => "out_of_order",
        }
    }
}

/// Why a torque sample was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TorqueRejection {
    /// Its `version` is not its world's wire version.
    WrongVersion,
    /// It answers a state older than the one awaited a second time (lockstep; in real time
    /// such an answer is a late one, discarded).
    SeqPast,
    /// It claims to answer a state not yet published.
    SeqFuture,
    /// A torque is NaN or infinite.
    NonFinite,
    /// A torque exceeds the configured limit.
    OverLimit,
    /// It echoes another state's publish time than the state it claims to answer.
    EchoMismatch,
    /// Stamped before the state it answers, or in the future.
    BadTimestamp,
    /// The controller refused the state (status [`TORQUE_STATUS_STATE_REJECTED`]).
    ControllerRefused,
    /// The controller's own state diverged (status [`TORQUE_STATUS_DIVERGED`]).
    ControllerDiverged,
    /// A status this version does not define.
    UnknownStatus,
}

impl Cause for TorqueRejection {
    const ALL: &'static [TorqueRejection] = &[
        TorqueRejection::WrongVersion,
        TorqueRejection::SeqPast,
        TorqueRejection::SeqFuture,
        TorqueRejection::NonFinite,
        TorqueRejection::OverLimit,
        TorqueRejection::EchoMismatch,
        TorqueRejection::BadTimestamp,
        TorqueRejection::ControllerRefused,
        TorqueRejection::ControllerDiverged,
        TorqueRejection::UnknownStatus,
    ];

    fn name(self) -> &'static str {
        match self {
            TorqueRejection::WrongVersion => "wrong_version",
            TorqueRejection::SeqPast => "seq_past",
            TorqueRejection::SeqFuture => "seq_future",
            TorqueRejection::NonFinite => "non_finite",
            TorqueRejection::OverLimit => "over_limit",
            TorqueRejection::EchoMismatch => "echo_mismatch",
            TorqueRejection::BadTimestamp => "bad_timestamp",
            TorqueRejection::ControllerRefused => "controller_refused",
            TorqueRejection::ControllerDiverged => "controller_diverged",
            TorqueRejection::UnknownStatus => "unknown_status",
        }
    }
}

/// Tolerance for a time stamp ahead of the receiver's clock [ns].
pub const FUTURE_TOLERANCE_NS: u64 = 1_000_000;

/// Whose clock the peer's `t_pub_ns` stamps are read on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum), value(rename_all = "snake_case"))]
#[serde(rename_all = "snake_case")]
pub enum PeerClock {
    /// This host's CLOCK_MONOTONIC: the peer runs here (or behind a gateway on this host).
    #[default]
    Same,
    /// Another host's: its stamps are not compared with ours, only echoes of our own are.
    Other,
}

/// Checks a state sample received at `now_ns` by a controller running at `period_ns`;
/// `max_age_ns` bounds how old its publish time may be, on a plant of the `same` clock.
pub fn check_state<S: StateWire>(sample: &S, now_ns: u64, period_ns: u64, max_age_ns: Option<u64>, clock: PeerClock) -> Result<(), StateRejection> {
    if sample.version() != S::VERSION {
        return Err(StateRejection::WrongVersion);
    }
    sample.check_values()?;
    if sample.period_ns().abs_diff(period_ns) > 1 {
        return Err(StateRejection::BadPeriod);
    }
    let too_old = max_age_ns.is_some_and(|age| now_ns.saturating_sub(sample.t_pub_ns()) > age);
    if clock == PeerClock::Same && (too_old || sample.t_pub_ns() > now_ns.saturating_add(FUTURE_TOLERANCE_NS)) {
        return Err(StateRejection::Stale);
    }
    Ok(())
}

/// Checks a torque sample whose `seq` is the awaited state's, published at `state_t_pub_ns`,
/// received at `now_ns` from a controller on `clock`, as a sample: version, status, echo and
/// stamp. Returns its values (the paper's torque [N·m]); whether they may be applied (finite,
/// within the actuator's limit) is the world's rule, not the wire's.
pub fn check_torque<C: CommandWire>(sample: &C, state_t_pub_ns: u64, now_ns: u64, clock: PeerClock) -> Result<C::Values, TorqueRejection> {
    if sample.version() != C::VERSION {
        return Err(TorqueRejection::WrongVersion);
    }
    match sample.status() {
        TORQUE_STATUS_OK => {}
        TORQUE_STATUS_STATE_REJECTED => return Err(TorqueRejection::ControllerRefused),
        TORQUE_STATUS_DIVERGED => return Err(TorqueRejection::ControllerDiverged),
        _ => return Err(TorqueRejection::UnknownStatus),
    }
    if sample.state_t_pub_ns() != state_t_pub_ns {
        return Err(TorqueRejection::EchoMismatch);
    }
    let outside = sample.t_pub_ns() < state_t_pub_ns || sample.t_pub_ns() > now_ns.saturating_add(FUTURE_TOLERANCE_NS);
    if clock == PeerClock::Same && outside {
        return Err(TorqueRejection::BadTimestamp);
    }
    Ok(sample.values())
}

/// Whether a diagnostics sample is of its world's wire version and every value is finite.
pub fn diagnostics_are_valid<D: DiagnosticsWire>(sample: &D) -> bool {
    sample.version() == D::VERSION && sample.values_finite()
}

pub fn identity_is_valid(sample: &IdentitySample) -> bool {
    sample.version == WIRE_VERSION
}

/// Rejected state samples by why.
pub type StateRejections = Tally<StateRejection, 6>;

/// Rejected torque samples by why.
pub type TorqueRejections = Tally<TorqueRejection, 10>;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::samples::{AxisDiagnosticsWire, DiagnosticsSample, StateSample, TorqueSample};
    use core::f64::consts::FRAC_PI_2;
    use PeerClock::{Other, Same};

    fn state(angle: [f64; 3], t_pub_ns: u64) -> StateSample {
        StateSample { seq: 5, t_pub_ns, period_ns: 1_000_000, angle, setpoint: [0.3, 0.25, 0.2], ..StateSample::blank() }
    }

    #[test]
    fn states_are_checked_in_order_of_severity() {
        let now = 10_000_000;
        assert!(check_state(&state([0.1, 0.2, 3.0], now), now, 1_000_000, Some(1000), Same).is_ok());
        assert_eq!(check_state(&state([f64::NAN, 0.0, 0.0], now), now, 1_000_000, None, Same), Err(StateRejection::NonFinite));
        assert_eq!(check_state(&state([0.0, -FRAC_PI_2, 0.0], now), now, 1_000_000, None, Same), Err(StateRejection::AngleOutOfRange));
        let mut wild = state([0.0; 3], now);
        wild.setpoint[2] = 2.0;
        assert_eq!(check_state(&wild, now, 1_000_000, None, Same), Err(StateRejection::AngleOutOfRange));
        wild.setpoint[2] = f64::INFINITY;
        assert_eq!(check_state(&wild, now, 1_000_000, None, Same), Err(StateRejection::NonFinite));
        let mut no_period = state([0.0; 3], now);
        no_period.period_ns = 0;
        assert_eq!(check_state(&no_period, now, 1_000_000, None, Same), Err(StateRejection::BadPeriod));
        no_period.period_ns = 2_000_000;
        assert_eq!(check_state(&no_period, now, 1_000_000, None, Same), Err(StateRejection::BadPeriod));
        no_period.period_ns = 1_000_001;
        assert_eq!(check_state(&no_period, now, 1_000_000, None, Same), Ok(()));
        let foreign = StateSample { version: 1, ..state([f64::NAN; 3], now) };
        assert_eq!(check_state(&foreign, now, 1_000_000, None, Same), Err(StateRejection::WrongVersion));
        assert_eq!(check_state(&state([0.0; 3], now - 2000), now, 1_000_000, Some(1000), Same), Err(StateRejection::Stale));
        assert!(check_state(&state([0.0; 3], now - 2000), now, 1_000_000, None, Same).is_ok());
        assert_eq!(check_state(&state([0.0; 3], now + 2 * FUTURE_TOLERANCE_NS), now, 1_000_000, None, Same), Err(StateRejection::Stale));
        // Hostile stamps at the ends of the range overflow nothing.
        assert_eq!(check_state(&state([0.0; 3], u64::MAX), u64::MAX - 1, 1_000_000, Some(u64::MAX), Same), Ok(()));
        assert_eq!(check_state(&state([0.0; 3], u64::MAX), 0, 1_000_000, Some(0), Same), Err(StateRejection::Stale));
    }

    #[test]
    fn torques_are_checked_against_the_state_they_answer() {
        let s = state([0.0; 3], 1_000);
        let good = TorqueSample::answer(&s, 2_000, TORQUE_STATUS_OK, [0.5, -0.5, 0.1]);
        assert_eq!(check_torque(&good, 1_000, 3_000, Same), Ok([0.5, -0.5, 0.1]));
        assert_eq!(check_torque(&good, 999, 3_000, Same), Err(TorqueRejection::EchoMismatch));
        let mut early = good;
        early.t_pub_ns = 500;
        assert_eq!(check_torque(&early, 1_000, 3_000, Same), Err(TorqueRejection::BadTimestamp));
        // A controller on another host: its stamp is its own clock's, the echo is still ours.
        assert_eq!(check_torque(&early, 1_000, 3_000, Other), Ok(good.torque));
        assert_eq!(check_torque(&early, 999, 3_000, Other), Err(TorqueRejection::EchoMismatch));
        let mut late = good;
        late.t_pub_ns = u64::MAX;
        assert_eq!(check_torque(&late, 1_000, u64::MAX - 1, Same), Ok(good.torque));
        let foreign = TorqueSample { version: WIRE_VERSION + 1, ..good };
        assert_eq!(check_torque(&foreign, 1_000, 3_000, Same), Err(TorqueRejection::WrongVersion));
        for (status, why) in [
            (TORQUE_STATUS_STATE_REJECTED, TorqueRejection::ControllerRefused),
            (TORQUE_STATUS_DIVERGED, TorqueRejection::ControllerDiverged),
            (7, TorqueRejection::UnknownStatus),
        ] {
            let answer = TorqueSample::answer(&s, 2_000, status, [0.0; 3]);
            assert_eq!(check_torque(&answer, 1_000, 3_000, Same), Err(why));
        }
        let mut counts = TorqueRejections::default();
        counts.record(TorqueRejection::UnknownStatus);
        counts.record(TorqueRejection::ControllerDiverged);
        assert_eq!((counts[TorqueRejection::UnknownStatus], counts[TorqueRejection::ControllerDiverged], counts.total()), (1, 1, 2));
    }

    #[test]
    fn diagnostics_with_a_non_finite_value_are_refused() {
        let mut d = DiagnosticsSample::new(1, 0, [AxisDiagnosticsWire::default(); 3]);
        assert!(diagnostics_are_valid(&d));
        d.axes[2].xi_hat[1] = f64::NAN;
        assert!(!diagnostics_are_valid(&d));
    }

    #[test]
    fn an_identity_of_another_version_is_refused() {
        let mut id = IdentitySample::new("pd", "pd", "1", "");
        assert!(identity_is_valid(&id));
        id.version = WIRE_VERSION - 1;
        assert!(!identity_is_valid(&id));
    }
}
