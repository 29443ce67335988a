//! Why a process or an in-process run ended: one cause per way of ending, each with its own exit
//! code, written into every report (`exit_cause`, `exit_reason`) so that no ending loses the
//! cycles that ran. A run's own ends ([`RunEnd`]) are two of them; the rest are the processes'.

use attitude_closed_loop::exit::RunEnd;
use attitude_closed_loop::RunReport;
use serde::{Deserialize, Serialize};

/// Why a process or an in-process run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExitCause {
    /// The run reached its last sample, or diverged (an outcome the report states, not a failure).
    Completed,
    /// SIGINT or SIGTERM asked the process to stop; the report covers the cycles that ran.
    Stopped,
    /// The transport or writing an output failed.
    Failed,
    /// An option or the configuration was refused.
    BadConfig,
    /// A cycle missed its budget and `--fail-on-miss` was given.
    BudgetMissed,
    /// The peer never connected within `--connect-timeout`.
    NoPeer,
    /// The peer's process died and no new one connected within `--connect-timeout`.
    PeerLost,
    /// The peer stayed alive but answered nothing.
    PeerSilent,
    /// The miss policy `abort` stopped the run.
    Aborted,
    /// The peer's services have another payload layout (another wire version).
    Incompatible,
    /// Another process already holds this role on the prefix.
    RoleTaken,
    /// The world's truth crashed (the quadrotor hit the ground or turned over): the run ended
    /// there, its report says when and why.
    Crashed,
}

impl ExitCause {
    /// Every cause, in the order of their exit codes.
    pub const ALL: [ExitCause; 12] = [
        ExitCause::Completed,
        ExitCause::Failed,
        ExitCause::BadConfig,
        ExitCause::BudgetMissed,
        ExitCause::NoPeer,
        ExitCause::PeerLost,
        ExitCause::PeerSilent,
        ExitCause::Aborted,
        ExitCause::Incompatible,
        ExitCause::RoleTaken,
        ExitCause::Stopped,
        ExitCause::Crashed,
    ];

    /// The process exit code of this cause.
    pub const fn code(self) -> u8 {
        match self {
            ExitCause::Completed => 0,
            ExitCause::Failed => 1,
            ExitCause::BadConfig => 2,
            ExitCause::BudgetMissed => 3,
            ExitCause::NoPeer => 4,
            ExitCause::PeerLost => 5,
            ExitCause::PeerSilent => 6,
            ExitCause::Aborted => 7,
            ExitCause::Incompatible => 8,
            ExitCause::RoleTaken => 9,
            ExitCause::Stopped => 10,
            ExitCause::Crashed => 11,
        }
    }

    /// The cause of an exit code, if it is one of ours.
    pub fn of_code(code: i32) -> Option<ExitCause> {
        ExitCause::ALL.into_iter().find(|c| i32::from(c.code()) == code)
    }
}

impl From<RunEnd> for ExitCause {
    /// The cause of a run's own end.
    fn from(end: RunEnd) -> ExitCause {
        match end {
            RunEnd::Completed => ExitCause::Completed,
            RunEnd::Aborted => ExitCause::Aborted,
        }
    }
}

/// The paper world's summary as a process or command reports it: its run's end, or what ended
/// the process first.
pub type ReportedRun = RunReport<ExitCause>;

/// The summary of an in-process run, with its run's end as the exit cause.
pub fn reported(run: RunReport) -> ReportedRun {
    run.with_cause(ExitCause::from)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_cause_has_its_own_code() {
        for (i, a) in ExitCause::ALL.iter().enumerate() {
            assert_eq!(ExitCause::of_code(i32::from(a.code())), Some(*a));
            for b in &ExitCause::ALL[i + 1..] {
                assert_ne!(a.code(), b.code(), "{a:?} and {b:?}");
            }
        }
        assert_eq!(ExitCause::of_code(99), None);
    }
}
