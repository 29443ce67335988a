//! Who missed: every deadline miss is charged to the software's own time, to another thread
//! of this OS, to the machine under the OS, or to the peer, from evidence gathered by the
//! thread that missed.
//!
//! Per cycle, one `getrusage(RUSAGE_THREAD)` after the cycle's time-critical part gives the
//! thread's on-CPU time and its involuntary context switches. At a miss only, the thread's run
//! delay (`/proc/thread-self/schedstat`, time runnable but not running) and the steal time of
//! its CPU (`/proc/stat`) are read from files opened before the loop, into fixed buffers.

use crate::deadline::MissKind;
use attitude_wire::tally::Cause;
use attitude_wire::tally::Tally;
use nix::sys::resource::{getrusage, UsageWho};
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::os::unix::fs::FileExt;

/// Who a miss is charged to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissClass {
    /// The software's own on-CPU time exceeded its budget.
    OwnOverrun,
    /// Another thread of this OS had the CPU: an involuntary context switch, or run delay
    /// covering the lateness.
    Preempted,
    /// Wall time passed without this thread running and without the OS scheduling anything
    /// else on it: the hypervisor (steal) or the kernel took the CPU.
    MachineStall,
    /// This side ran undisturbed; the sample the peer owed came late.
    PeerLate,
}

/// Every [`MissClass`], in report order.
pub const MISS_CLASSES: [MissClass; 4] = [MissClass::OwnOverrun, MissClass::Preempted, MissClass::MachineStall, MissClass::PeerLate];

impl Cause for MissClass {
    const ALL: &'static [MissClass] = &MISS_CLASSES;

    /// Snake-case name used in reports and the miss journal.
    fn name(self) -> &'static str {
        match self {
            MissClass::OwnOverrun => "own_overrun",
            MissClass::Preempted => "preempted",
            MissClass::MachineStall => "machine_stall",
            MissClass::PeerLate => "peer_late",
        }
    }
}

impl MissClass {
    /// Whether the miss is the software's own (the rest are the platform's or the peer's).
    pub fn is_software(self) -> bool {
        self == MissClass::OwnOverrun
    }
}

/// What one cycle's thread did, as the evidence of its misses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Evidence {
    /// Wall time of the cycle (or of the step, for a compute miss) [ns].
    pub wall_ns: u64,
    /// On-CPU time over the same window [ns].
    pub cpu_ns: u64,
    /// Involuntary context switches of the thread during the cycle.
    pub involuntary_switches: u64,
    /// Run delay of the thread since the previous miss (or the start) [ns].
    pub run_delay_ns: u64,
    /// Steal time of the thread's CPU since the previous miss (or the start) [ns]; the kernel
    /// counts it in ticks of 10 ms.
    pub steal_ns: u64,
}

/// Charges one miss of `kind`, late by `excess_ns` over its budget, given its `evidence`.
///
/// A compute miss whose on-CPU time alone exceeds the budget is the software's own. Otherwise
/// an involuntary switch, or run delay covering half the excess, means another thread had the
/// CPU. What is left is a stall of the machine when this side had the miss itself (it woke
/// late, its step took long in wall time) or when its CPU's steal time covers half the excess;
/// a missing or late sample with this side undisturbed is the peer's.
pub fn classify(kind: MissKind, excess_ns: u64, evidence: &Evidence) -> MissClass {
    if kind == MissKind::ComputeOverrun {
        return MissClass::OwnOverrun;
    }
    if evidence.involuntary_switches > 0 || evidence.run_delay_ns.saturating_mul(2) >= excess_ns.max(1) {
        return MissClass::Preempted;
    }
    let own_timing = matches!(kind, MissKind::LateWakeup | MissKind::DeadlineSkipped | MissKind::ComputePreempted);
    if own_timing || evidence.steal_ns.saturating_mul(2) >= excess_ns.max(1) {
        MissClass::MachineStall
    } else {
        MissClass::PeerLate
    }
}

/// The calling thread's on-CPU time [ns] and involuntary context switches so far (one
/// `getrusage(RUSAGE_THREAD)`; the CPU time has a resolution of 1 µs).
pub fn thread_usage() -> (u64, u64) {
    match getrusage(UsageWho::RUSAGE_THREAD) {
        Ok(u) => {
            let us = |t: nix::sys::time::TimeVal| t.tv_sec() as u64 * 1_000_000 + t.tv_usec() as u64;
            ((us(u.user_time()) + us(u.system_time())) * 1000, u.involuntary_context_switches() as u64)
        }
        Err(_) => (0, 0),
    }
}

/// Length of the buffers the probe reads `/proc` files into; `/proc/stat` of a large machine
/// is cut there, so only CPUs whose line fits are read.
const PROC_BUFFER: usize = 8192;

/// Nanoseconds per kernel tick (`USER_HZ` = 100 on Linux).
const NANOS_PER_TICK: u64 = 10_000_000;

/// Reads the thread's run delay and its CPU's steal time at a miss, without allocating.
pub struct SchedProbe {
    schedstat: Option<File>,
    stat: Option<File>,
    buffer: [u8; PROC_BUFFER],
    last_run_delay_ns: u64,
    last_steal_ns: u64,
}

impl SchedProbe {
    /// Opens the files of the calling thread and takes the first readings.
    pub fn open() -> SchedProbe {
        let mut probe = SchedProbe {
            schedstat: File::open("/proc/thread-self/schedstat").ok(),
            stat: File::open("/proc/stat").ok(),
            buffer: [0; PROC_BUFFER],
            last_run_delay_ns: 0,
            last_steal_ns: 0,
        };
        probe.last_run_delay_ns = probe.run_delay_ns().unwrap_or(0);
        probe.last_steal_ns = probe.steal_ns().unwrap_or(0);
        probe
    }

    /// Whether the run delay can be read on this machine.
    pub fn has_run_delay(&self) -> bool {
        self.schedstat.is_some()
    }

    fn read(file: &Option<File>, buffer: &mut [u8; PROC_BUFFER]) -> Option<usize> {
        file.as_ref()?.read_at(buffer, 0).ok()
    }

    /// The thread's run delay so far [ns]: the second field of its schedstat.
    fn run_delay_ns(&mut self) -> Option<u64> {
        let n = Self::read(&self.schedstat, &mut self.buffer)?;
        field(&self.buffer[..n], 1)
    }

    /// The steal time of the CPU the thread runs on so far [ns]: the eighth value of its
    /// `cpuN` line (a pinned thread stays on one CPU; an unpinned one is read where it is now).
    fn steal_ns(&mut self) -> Option<u64> {
        let cpu = nix::sched::sched_getcpu().ok()?;
        let n = Self::read(&self.stat, &mut self.buffer)?;
        let text = &self.buffer[..n];
        text.split(|b| *b == b'\n').find(|line| cpu_line_is(line, cpu)).and_then(|line| field(line, 8)).map(|ticks| ticks * NANOS_PER_TICK)
    }

    /// Run delay and steal since the previous call (or the start) [ns].
    pub fn since_last(&mut self) -> (u64, u64) {
        let run_delay = self.run_delay_ns().unwrap_or(self.last_run_delay_ns);
        let steal = self.steal_ns().unwrap_or(self.last_steal_ns);
        let delta = (run_delay.saturating_sub(self.last_run_delay_ns), steal.saturating_sub(self.last_steal_ns));
        (self.last_run_delay_ns, self.last_steal_ns) = (run_delay, steal);
        delta
    }
}

/// Whether `line` of `/proc/stat` is the one of CPU `cpu` (`cpu<N> …`).
fn cpu_line_is(line: &[u8], cpu: usize) -> bool {
    let Some(rest) = line.strip_prefix(b"cpu") else { return false };
    let digits = rest.iter().take_while(|b| b.is_ascii_digit()).count();
    digits > 0 && rest.get(digits) == Some(&b' ') && parse(&rest[..digits]) == Some(cpu as u64)
}

/// The `index`-th whitespace-separated field of `line` as an integer.
fn field(line: &[u8], index: usize) -> Option<u64> {
    line.split(|b| b.is_ascii_whitespace()).filter(|f| !f.is_empty()).nth(index).and_then(parse)
}

fn parse(digits: &[u8]) -> Option<u64> {
    if digits.is_empty() {
        return None;
    }
    digits.iter().try_fold(0u64, |n, d| {
        d.is_ascii_digit().then_some(())?;
        n.checked_mul(10)?.checked_add(u64::from(d - b'0'))
    })
}

/// Misses counted by class.
pub type ClassCounts = Tally<MissClass, 4>;

/// The misses of `classes` that are the platform's (preempted or machine stall).
pub fn platform_misses(classes: &ClassCounts) -> u64 {
    classes[MissClass::Preempted] + classes[MissClass::MachineStall]
}

/// One line of the miss journal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct JournalEntry {
    /// CLOCK_MONOTONIC time of the cycle's end [ns].
    pub t_ns: u64,
    /// The cycle's seq.
    pub seq: u64,
    /// What was missed.
    pub kind: MissKind,
    /// How many at once (skipped deadlines, missing states), else 1.
    pub count: u64,
    /// Lateness over the budget [ns] (for counts: 0).
    pub excess_ns: u64,
    /// Who it is charged to.
    pub class: MissClass,
    /// The evidence.
    pub evidence: Evidence,
}

/// Most misses one cycle can record before its end.
const PENDING: usize = 8;

/// A miss noted in the current cycle, not yet charged.
#[derive(Debug, Clone, Copy)]
struct Pending {
    kind: MissKind,
    count: u64,
    excess_ns: u64,
    /// A compute miss's own (wall, cpu) window.
    step: Option<(u64, u64)>,
}

/// Attributes each cycle's misses at the cycle's end and keeps them in a journal allocated
/// before the loop; what does not fit is counted, not kept.
pub struct Attributor {
    probe: SchedProbe,
    pending: [Pending; PENDING],
    pending_len: usize,
    cycle_start: (u64, u64, u64),
    classes: ClassCounts,
    journal: Vec<JournalEntry>,
    journal_dropped: u64,
}

impl Attributor {
    /// An attributor for the calling thread, journaling up to `capacity` misses.
    pub fn new(capacity: usize, now_ns: u64) -> Attributor {
        let (cpu_ns, switches) = thread_usage();
        Attributor {
            probe: SchedProbe::open(),
            pending: [Pending { kind: MissKind::LateWakeup, count: 0, excess_ns: 0, step: None }; PENDING],
            pending_len: 0,
            cycle_start: (now_ns, cpu_ns, switches),
            classes: ClassCounts::default(),
            journal: Vec::with_capacity(capacity),
            journal_dropped: 0,
        }
    }

    /// Notes `count` misses of `kind`, `excess_ns` over budget, in the current cycle; a
    /// compute miss brings the step's own `(wall, cpu)` window.
    pub fn note(&mut self, kind: MissKind, count: u64, excess_ns: u64, window: Option<(u64, u64)>) {
        if self.pending_len < PENDING {
            self.pending[self.pending_len] = Pending { kind, count, excess_ns, step: window };
            self.pending_len += 1;
        } else {
            // More kinds than one cycle can have: charge to the last noted evidence.
            self.pending[PENDING - 1].count += count;
        }
    }

    /// Whether [`Attributor::end_cycle`] has nothing to do: the cycle was not `paced` and
    /// nothing missed in it. Its caller need not read the clock then.
    pub fn idle(&self, paced: bool) -> bool {
        !paced && self.pending_len == 0
    }

    /// Ends cycle `seq` at `now_ns`: one `getrusage` if the cycle was `paced` or missed, and at
    /// a miss the run delay and steal; each noted miss is classified, counted and journaled.
    /// An unpaced cycle (lockstep) without a miss makes no system call.
    pub fn end_cycle(&mut self, seq: u64, now_ns: u64, paced: bool) {
        if self.idle(paced) {
            return;
        }
        let (cpu_ns, switches) = thread_usage();
        let (start, start_cpu, start_switches) = self.cycle_start;
        self.cycle_start = (now_ns, cpu_ns, switches);
        if self.pending_len == 0 {
            return;
        }
        let (run_delay_ns, steal_ns) = self.probe.since_last();
        for i in 0..self.pending_len {
            let Pending { kind, count, excess_ns, step } = self.pending[i];
            let (wall_ns, window_cpu) = step.unwrap_or((now_ns.saturating_sub(start), cpu_ns.saturating_sub(start_cpu)));
            let evidence =
                Evidence { wall_ns, cpu_ns: window_cpu, involuntary_switches: switches.saturating_sub(start_switches), run_delay_ns, steal_ns };
            let class = classify(kind, excess_ns, &evidence);
            self.classes.add(class, count);
            if self.journal.len() < self.journal.capacity() {
                self.journal.push(JournalEntry { t_ns: now_ns, seq, kind, count, excess_ns, class, evidence });
            } else {
                self.journal_dropped += 1;
            }
        }
        self.pending_len = 0;
    }

    /// Misses counted by class so far.
    pub fn classes(&self) -> ClassCounts {
        self.classes
    }

    /// Whether the run delay could be read (else preemption is seen only in context switches).
    pub fn has_run_delay(&self) -> bool {
        self.probe.has_run_delay()
    }

    /// The misses journaled, and how many did not fit.
    pub fn journal(&self) -> (&[JournalEntry], u64) {
        (&self.journal, self.journal_dropped)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quiet() -> Evidence {
        Evidence { wall_ns: 1_000_000, cpu_ns: 900_000, ..Evidence::default() }
    }

    #[test]
    fn the_software_owns_only_the_step_over_budget_on_the_cpu() {
        assert_eq!(classify(MissKind::ComputeOverrun, 10_000, &quiet()), MissClass::OwnOverrun);
        assert_eq!(classify(MissKind::ComputePreempted, 10_000, &quiet()), MissClass::MachineStall);
    }

    #[test]
    fn a_switch_or_run_delay_covering_the_lateness_is_a_preemption() {
        let switched = Evidence { involuntary_switches: 1, ..quiet() };
        assert_eq!(classify(MissKind::LateWakeup, 50_000, &switched), MissClass::Preempted);
        let delayed = Evidence { run_delay_ns: 30_000, ..quiet() };
        assert_eq!(classify(MissKind::LateWakeup, 50_000, &delayed), MissClass::Preempted);
        // A few microseconds of run delay do not explain 50 µs.
        let brief = Evidence { run_delay_ns: 3_000, ..quiet() };
        assert_eq!(classify(MissKind::LateWakeup, 50_000, &brief), MissClass::MachineStall);
    }

    #[test]
    fn a_late_sample_with_this_side_undisturbed_is_the_peers_unless_steal_covers_it() {
        assert_eq!(classify(MissKind::TorqueLate, 400_000, &quiet()), MissClass::PeerLate);
        assert_eq!(classify(MissKind::StateMissing, 0, &quiet()), MissClass::PeerLate);
        let stolen = Evidence { steal_ns: 10_000_000, ..quiet() };
        assert_eq!(classify(MissKind::TorqueLate, 400_000, &stolen), MissClass::MachineStall);
    }

    #[test]
    fn proc_lines_are_parsed_field_by_field() {
        let stat = b"cpu  1 2 3 4 5 6 7 8 0 0\ncpu0 10 0 0 0 0 0 0 4 0 0\ncpu1 11 0 0 0 0 0 0 9 0 0\n";
        let line = stat.split(|b| *b == b'\n').find(|l| cpu_line_is(l, 1)).unwrap();
        assert_eq!(field(line, 8), Some(9));
        assert!(!cpu_line_is(b"cpu  1 2", 0));
        assert!(!cpu_line_is(b"cpu10 1 2", 1));
        assert_eq!(field(b"123 456 7\n", 1), Some(456));
        assert_eq!(parse(b"99999999999999999999999"), None);
    }

    #[test]
    fn a_spinning_thread_shows_the_cpu_time_its_clock_counts_and_no_more_run_delay_than_wall_time() {
        use crate::clock::{monotonic_ns, thread_cpu_ns};
        let start = monotonic_ns();
        let mut probe = SchedProbe::open();
        assert!(probe.has_run_delay(), "no /proc/thread-self/schedstat");
        let (usage, _) = thread_usage();
        // Spun until the thread's own CPU clock has counted 2 ms, however long the machine
        // keeps it off the CPU: what getrusage reports is the same CPU time, rounded to
        // microseconds at both ends.
        let cpu_start = thread_cpu_ns();
        while thread_cpu_ns() < cpu_start + 2_000_000 {}
        let spun = thread_cpu_ns() - cpu_start;
        let busy = thread_usage().0 - usage;
        let (run_delay, _) = probe.since_last();
        let wall = monotonic_ns() - start;
        assert!(busy + 2_000 >= 2_000_000 && busy <= spun + 1_000_000, "getrusage {busy} ns for {spun} ns of the thread's CPU clock");
        // Waiting to run is part of the time the test took, never more.
        assert!(run_delay <= wall, "run delay {run_delay} ns over {wall} ns of wall time");
    }
}
