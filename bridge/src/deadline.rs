//! The deadline monitor: every missed budget is classified and counted with its worst case, and
//! a policy decides what the plant applies instead of a torque that missed its budget.

use attitude_wire::tally::{Cause, Count, Tally};
use serde::{Deserialize, Serialize};

/// The kinds of deadline miss.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissKind {
    /// The plant published its state later than the wake-up budget after its deadline.
    LateWakeup,
    /// Whole periods skipped by the plant's clock after an overrun.
    DeadlineSkipped,
    /// The control step took longer than the compute budget on the CPU, and so did its replay
    /// from the same state: the software's own miss.
    ComputeOverrun,
    /// The control step took longer than the compute budget in wall time while its on-CPU time,
    /// or that of its replay, stayed within it: the OS (another thread) or the machine (a
    /// stalled vCPU, whose stolen time a VM counts as the thread's) took the CPU.
    ComputePreempted,
    /// A state reached the controller later than half the round-trip budget after its publish.
    StateLate,
    /// States the controller never stepped on (superseded by a newer one, or never received).
    StateMissing,
    /// No torque answered the state within the round-trip budget at the plant.
    TorqueLate,
}

/// Every [`MissKind`], in report order.
pub const MISS_KINDS: [MissKind; 7] = [
    MissKind::LateWakeup,
    MissKind::DeadlineSkipped,
    MissKind::ComputeOverrun,
    MissKind::ComputePreempted,
    MissKind::StateLate,
    MissKind::StateMissing,
    MissKind::TorqueLate,
];

impl MissKind {
    /// Snake-case name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            MissKind::LateWakeup => "late_wakeup",
            MissKind::DeadlineSkipped => "deadline_skipped",
            MissKind::ComputeOverrun => "compute_overrun",
            MissKind::ComputePreempted => "compute_preempted",
            MissKind::StateLate => "state_late",
            MissKind::StateMissing => "state_missing",
            MissKind::TorqueLate => "torque_late",
        }
    }
}

impl Cause for MissKind {
    const ALL: &'static [MissKind] = &MISS_KINDS;

    fn name(self) -> &'static str {
        MissKind::name(self)
    }
}

/// The miss of a control step that took `wall_ns` of wall time and `cpu_ns` on the CPU against a
/// budget of `budget_ns`: none within the budget, the software's own overrun when its CPU time
/// alone exceeds it, else a preemption or stall of the thread.
pub fn compute_miss(wall_ns: u64, cpu_ns: u64, budget_ns: u64) -> Option<MissKind> {
    match (wall_ns > budget_ns, cpu_ns > budget_ns) {
        (false, _) => None,
        (true, true) => Some(MissKind::ComputeOverrun),
        (true, false) => Some(MissKind::ComputePreempted),
    }
}

/// Count and worst case of one kind of miss.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct MissCount {
    /// How many times it happened.
    pub count: u64,
    /// The worst lateness seen [ns] (for `deadline_skipped` and `state_missing`: the most
    /// periods or states at once).
    pub worst: u64,
}

impl Count for MissCount {
    fn count(&self) -> u64 {
        self.count
    }

    fn merge(&mut self, other: &MissCount) {
        self.count = self.count.saturating_add(other.count);
        self.worst = self.worst.max(other.worst);
    }
}

/// Every miss counted by kind, with its worst case.
pub type MissCounts = Tally<MissKind, 7, MissCount>;

/// Counts every miss by kind; fixed size, no allocation.
#[derive(Debug, Clone, Default)]
pub struct DeadlineMonitor {
    counts: MissCounts,
}

/// The monitor's counts by kind, for the report (`kinds` by kind name).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissReport {
    /// Total misses of every kind.
    pub total: u64,
    /// Per kind: count and worst.
    pub kinds: MissCounts,
}

impl DeadlineMonitor {
    /// Counts `n` misses of one kind whose worst instance is `worst`.
    #[inline]
    pub fn record(&mut self, kind: MissKind, n: u64, worst: u64) {
        self.counts.get_mut(kind).merge(&MissCount { count: n, worst });
    }

    /// The count of one kind.
    pub fn count(&self, kind: MissKind) -> MissCount {
        self.counts.get(kind)
    }

    /// All misses.
    pub fn total(&self) -> u64 {
        self.counts.total()
    }

    /// The counts by kind.
    pub fn report(&self) -> MissReport {
        MissReport { total: self.total(), kinds: self.counts }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_over_budget_is_its_own_overrun_only_when_its_cpu_time_is() {
        assert_eq!(compute_miss(90, 80, 100), None);
        assert_eq!(compute_miss(150, 120, 100), Some(MissKind::ComputeOverrun));
        // 116 µs of wall time for a step that ran 0.8 µs on the CPU: the CPU was taken.
        assert_eq!(compute_miss(116_000, 800, 100_000), Some(MissKind::ComputePreempted));
    }

    #[test]
    fn monitor_counts_by_kind_with_the_worst_case() {
        let mut m = DeadlineMonitor::default();
        m.record(MissKind::TorqueLate, 1, 700_000);
        m.record(MissKind::TorqueLate, 1, 900_000);
        m.record(MissKind::DeadlineSkipped, 3, 3);
        assert_eq!(m.count(MissKind::TorqueLate), MissCount { count: 2, worst: 900_000 });
        assert_eq!(m.total(), 5);
        let r = m.report();
        assert_eq!(r.kinds[MissKind::DeadlineSkipped], MissCount { count: 3, worst: 3 });
        assert_eq!(r.kinds.iter().count(), MISS_KINDS.len());
    }
}
