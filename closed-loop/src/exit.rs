//! How a run of the closed loop ended: the two ends a pure run can have. A process adds its own
//! (a lost peer, a signal, a refused option) in its report; this crate knows none of them.

use serde::{Deserialize, Serialize};

/// How a run of the closed loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunEnd {
    /// The run reached its last sample, or diverged (an outcome the report states, not a failure).
    Completed,
    /// The miss policy `abort` stopped the run.
    Aborted,
}
