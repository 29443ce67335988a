//! The misses of one process: counted by kind with their worst case, charged by class at the
//! cycle's end, and journaled for `--miss-log`.

use attitude_bridge::attribution::{Attributor, ClassCounts, JournalEntry};
use attitude_bridge::clock::monotonic_ns;
use attitude_bridge::deadline::{DeadlineMonitor, MissKind, MissReport};
use attitude_wire::tally::Cause;
use std::io::{self, Write};
use std::path::Path;

/// Misses one process journals at most; more are counted in the report, not kept.
pub const JOURNAL_CAPACITY: usize = 16_384;

/// The header of the miss journal (CSV).
pub const JOURNAL_HEADER: &str = "t_ns,seq,process,kind,class,count,excess_us,wall_us,cpu_us,involuntary_switches,run_delay_us,steal_us";

/// Counts and charges the misses of one loop thread. Create it on that thread.
pub struct Misses {
    monitor: DeadlineMonitor,
    attributor: Attributor,
}

impl Misses {
    /// The misses of the calling thread, from `now_ns` on.
    pub fn new(now_ns: u64) -> Misses {
        Misses { monitor: DeadlineMonitor::default(), attributor: Attributor::new(JOURNAL_CAPACITY, now_ns) }
    }

    /// Records `n` misses of `kind` in this cycle: the worst instance `worst` (lateness [ns] or
    /// a count), `excess_ns` over the budget, and for a compute miss the step's `(wall, cpu)`.
    pub fn record(&mut self, kind: MissKind, n: u64, worst: u64, excess_ns: u64, step: Option<(u64, u64)>) {
        self.monitor.record(kind, n, worst);
        self.attributor.note(kind, n, excess_ns, step);
    }

    /// Ends cycle `seq` now (see [`Attributor::end_cycle`]); a lockstep cycle without a miss
    /// reads no clock (the lockstep plant charges its cycle between a torque and the next
    /// state's publish).
    pub fn end_cycle(&mut self, seq: u64, paced: bool) {
        if !self.attributor.idle(paced) {
            self.attributor.end_cycle(seq, monotonic_ns(), paced);
        }
    }

    /// The counts by kind.
    pub fn monitor(&self) -> &DeadlineMonitor {
        &self.monitor
    }

    /// The counts by kind, for the report.
    pub fn report(&self) -> MissReport {
        self.monitor.report()
    }

    /// The counts by class.
    pub fn classes(&self) -> ClassCounts {
        self.attributor.classes()
    }

    /// The journal: every miss with its class and evidence, up to [`JOURNAL_CAPACITY`].
    pub fn journal(&self) -> &[JournalEntry] {
        self.attributor.journal().0
    }

    /// Misses that did not fit in the journal.
    pub fn journal_dropped(&self) -> u64 {
        self.attributor.journal().1
    }

    /// Writes the journal as CSV to `path`, each line marked with `process`.
    pub fn write_journal(&self, path: &Path, process: &str) -> io::Result<()> {
        let mut out = io::BufWriter::new(std::fs::File::create(path)?);
        writeln!(out, "{JOURNAL_HEADER}")?;
        for entry in self.attributor.journal().0 {
            writeln!(out, "{}", journal_line(entry, process))?;
        }
        out.flush()
    }
}

fn journal_line(e: &JournalEntry, process: &str) -> String {
    let us = |ns: u64| ns as f64 / 1000.0;
    let v = &e.evidence;
    format!(
        "{},{},{process},{},{},{},{:.3},{:.3},{:.3},{},{:.3},{:.3}",
        e.t_ns,
        e.seq,
        e.kind.name(),
        e.class.name(),
        e.count,
        us(e.excess_ns),
        us(v.wall_ns),
        us(v.cpu_ns),
        v.involuntary_switches,
        us(v.run_delay_ns),
        us(v.steal_ns)
    )
}
