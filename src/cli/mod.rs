//! The `attitude-rt` program's subcommands: option parsing and the thin shells over the
//! libraries, with what only the program shows: the tables, the figures, the monitor's view and
//! the machine checklist.

pub mod args;
pub mod bench;
pub mod bench_args;
pub mod check;
pub mod checklist;
pub mod commands;
pub mod fault_report;
pub mod figures;
pub mod live_fault;
pub mod monitor;
pub mod monitor_view;
pub mod pairs;
pub mod paper_report;
pub mod quadrotor_fault_report;
pub mod quadrotor_report;
pub mod quadrotor_sim;
pub mod recording_cost;
pub mod replay_inspect;
pub mod scenario_args;
pub mod scenario_name;
pub mod table;

use attitude_rt::exit::ExitCause;

/// A failure to report, each with its exit code (`ExitCause::code`).
pub enum Failure {
    /// Bad option, config or input file.
    Usage(String),
    /// The command itself failed (an output, a child process).
    Run(String),
    /// The run completed but missed a budget.
    BudgetMissed,
    /// A run ended for this cause; its report was written.
    Ended(ExitCause, String),
}

impl Failure {
    /// The exit cause, whose code the process exits with.
    pub fn cause(&self) -> ExitCause {
        match self {
            Failure::Usage(_) => ExitCause::BadConfig,
            Failure::Run(_) => ExitCause::Failed,
            Failure::BudgetMissed => ExitCause::BudgetMissed,
            Failure::Ended(cause, _) => *cause,
        }
    }
}
