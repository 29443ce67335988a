//! What a world records on the channels that carry its own samples (state, command, step,
//! diagnostics): the message types the recording is written against. The other channels
//! (faults, events, misses, outages, identity, statistics) are every world's. The paper's
//! world records [`PaperMessages`].

use super::msgs::{DiagnosticsMsg, RecordMessage, StateMsg, StepMsg, TorqueMsg};
use core::fmt::Debug;

/// A message of a world channel: its schema and CDR form ([`RecordMessage`]) and its times.
pub trait Recordable: RecordMessage + Debug + Copy + Send + 'static {
    /// When it was seen (CLOCK_MONOTONIC) and its simulation time at a period of
    /// `period_ns`, [ns].
    fn times(&self, period_ns: u64) -> (u64, u64);
}

/// The messages of one world's channels.
pub trait WorldMessages: Debug + Clone + Copy + Send + 'static {
    /// What `/plant/state` and `/controller/state` carry.
    type State: Recordable;
    /// What `/plant/torque` and `/controller/torque` carry.
    type Torque: Recordable;
    /// What `/plant/step` carries.
    type Step: Recordable;
    /// What `/controller/diagnostics` carries.
    type Diagnostics: Recordable;
}

/// The paper world's messages (`msg/`, docs/recording.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PaperMessages;

impl WorldMessages for PaperMessages {
    type State = StateMsg;
    type Torque = TorqueMsg;
    type Step = StepMsg;
    type Diagnostics = DiagnosticsMsg;
}

impl Recordable for StateMsg {
    fn times(&self, _period_ns: u64) -> (u64, u64) {
        (self.seen_ns, self.sample.t_sim_ns)
    }
}

impl Recordable for TorqueMsg {
    fn times(&self, _period_ns: u64) -> (u64, u64) {
        (self.seen_ns, self.t_sim_ns)
    }
}

impl Recordable for StepMsg {
    fn times(&self, period_ns: u64) -> (u64, u64) {
        (self.seen_ns, self.k.saturating_mul(period_ns))
    }
}

impl Recordable for DiagnosticsMsg {
    fn times(&self, period_ns: u64) -> (u64, u64) {
        (self.seen_ns, self.seq.saturating_mul(period_ns))
    }
}
