//! The plant's actuation rule, shared by `sim` and both pacing modes of the plant process: a
//! fresh torque is applied when its values are fit (finite, within the limit), otherwise the
//! miss policy chooses what to apply instead.

use attitude_wire::validate::TorqueRejection;
use serde::{Deserialize, Serialize};

/// What the plant applies: the controller's torque when it is valid and in time, otherwise what
/// the miss policy chooses. The same rule holds in `sim` and in both pacing modes of the plant
/// process.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Actuation {
    /// Largest torque magnitude accepted on any axis [N·m] (default 5); a larger one is
    /// rejected like a missing one.
    pub torque_limit: f64,
    /// What to apply instead of a missing, late or rejected torque (default `hold`).
    pub on_miss: MissPolicy,
    /// Consecutive misses that `hold` tolerates before zero torque and `abort` before it stops
    /// (default 3); also when a silent controller is reported as an outage.
    pub miss_limit: u32,
}

impl Default for Actuation {
    fn default() -> Self {
        Actuation { torque_limit: 5.0, on_miss: MissPolicy::Hold, miss_limit: 3 }
    }
}

impl Actuation {
    /// Checks a torque's values, however it arrived: finite, and at most
    /// [`Actuation::torque_limit`] in magnitude on every axis.
    pub fn check(&self, torque: &[f64; 3]) -> Result<[f64; 3], ActuationRejection> {
        if !torque.iter().all(|u| u.is_finite()) {
            return Err(ActuationRejection::NonFinite);
        }
        if torque.iter().any(|u| u.abs() > self.torque_limit) {
            return Err(ActuationRejection::OverLimit);
        }
        Ok(*torque)
    }
}

impl From<ActuationRejection> for TorqueRejection {
    /// The plant's counter of a torque refused for its values.
    fn from(why: ActuationRejection) -> TorqueRejection {
        match why {
            ActuationRejection::NonFinite => TorqueRejection::NonFinite,
            ActuationRejection::OverLimit => TorqueRejection::OverLimit,
        }
    }
}

/// Why the plant refused to apply a torque's values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActuationRejection {
    /// A torque is NaN or infinite.
    NonFinite,
    /// A torque exceeds [`Actuation::torque_limit`].
    OverLimit,
}

/// What the plant does when the torque for a state misses its budget.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum), value(rename_all = "snake_case"))]
#[serde(rename_all = "snake_case")]
pub enum MissPolicy {
    /// Hold the last torque, for at most `limit` consecutive misses; zero torque after that.
    Hold,
    /// Apply zero torque at once.
    Safe,
    /// Hold the last torque; stop the run at `limit` consecutive misses.
    Abort,
}

/// What to apply for one cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MissAction {
    /// Apply the fresh torque.
    Fresh,
    /// Apply the previous torque again.
    HoldLast,
    /// Apply zero torque.
    Zero,
    /// Stop the run.
    Abort,
}

/// Applies a [`MissPolicy`] cycle by cycle, tracking consecutive misses.
#[derive(Debug, Clone, Copy)]
pub struct MissHandler {
    policy: MissPolicy,
    limit: u32,
    consecutive: u32,
    worst_consecutive: u32,
}

impl MissHandler {
    /// A handler for `policy` with the consecutive-miss limit `limit` (at least 1).
    pub fn new(policy: MissPolicy, limit: u32) -> MissHandler {
        MissHandler { policy, limit: limit.max(1), consecutive: 0, worst_consecutive: 0 }
    }

    /// The action for this cycle: `on_time` tells whether the fresh torque met its budget.
    pub fn next(&mut self, on_time: bool) -> MissAction {
        if on_time {
            self.consecutive = 0;
            return MissAction::Fresh;
        }
        self.consecutive += 1;
        self.worst_consecutive = self.worst_consecutive.max(self.consecutive);
        match self.policy {
            MissPolicy::Safe => MissAction::Zero,
            MissPolicy::Hold if self.consecutive <= self.limit => MissAction::HoldLast,
            MissPolicy::Hold => MissAction::Zero,
            MissPolicy::Abort if self.consecutive >= self.limit => MissAction::Abort,
            MissPolicy::Abort => MissAction::HoldLast,
        }
    }

    /// The current run of consecutive misses.
    pub fn consecutive(&self) -> u32 {
        self.consecutive
    }

    /// The longest run of consecutive misses so far.
    pub fn worst_consecutive(&self) -> u32 {
        self.worst_consecutive
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hold_holds_up_to_the_limit_then_zeroes() {
        let mut h = MissHandler::new(MissPolicy::Hold, 3);
        assert_eq!(h.next(true), MissAction::Fresh);
        let actions: Vec<MissAction> = (0..5).map(|_| h.next(false)).collect();
        use MissAction::*;
        assert_eq!(actions, [HoldLast, HoldLast, HoldLast, Zero, Zero]);
        assert_eq!(h.next(true), Fresh);
        assert_eq!(h.next(false), HoldLast);
        assert_eq!(h.worst_consecutive(), 5);
    }

    #[test]
    fn safe_zeroes_at_once() {
        let mut h = MissHandler::new(MissPolicy::Safe, 3);
        assert_eq!(h.next(false), MissAction::Zero);
        assert_eq!(h.next(true), MissAction::Fresh);
    }

    #[test]
    fn abort_holds_then_aborts_at_the_limit() {
        let mut h = MissHandler::new(MissPolicy::Abort, 2);
        assert_eq!(h.next(false), MissAction::HoldLast);
        assert_eq!(h.next(true), MissAction::Fresh);
        assert_eq!(h.next(false), MissAction::HoldLast);
        assert_eq!(h.next(false), MissAction::Abort);
    }

    #[test]
    fn only_finite_torques_within_the_limit_are_fit() {
        let actuation = Actuation { torque_limit: 1.0, ..Actuation::default() };
        assert_eq!(actuation.check(&[0.5, -1.0, 0.0]), Ok([0.5, -1.0, 0.0]));
        assert_eq!(actuation.check(&[0.0, 1.5, 0.0]), Err(ActuationRejection::OverLimit));
        assert_eq!(actuation.check(&[f64::NAN, 0.0, 0.0]), Err(ActuationRejection::NonFinite));
        assert_eq!(actuation.check(&[f64::INFINITY, 9.0, 0.0]), Err(ActuationRejection::NonFinite));
    }
}
