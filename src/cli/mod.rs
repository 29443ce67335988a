//! The `attitude-rt` program's subcommands: option parsing and the thin shells over the
//! libraries.

pub mod args;
pub mod bench;
pub mod commands;
pub mod report;

/// Exit code of a run that completed but missed a budget under `--fail-on-miss`.
pub const BUDGET_MISSED_EXIT: u8 = 3;

/// A failure to report: a user error (exit code 2), a run that failed (1), or a run that missed
/// its budget under `--fail-on-miss` (3).
pub enum Failure {
    /// Bad option, config or input file.
    Usage(String),
    /// The run itself failed.
    Run(String),
    /// The run completed but missed a budget.
    BudgetMissed,
}
