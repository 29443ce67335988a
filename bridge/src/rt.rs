//! Real-time setup of the loop thread: core pinning, SCHED_FIFO, locked memory, a pre-faulted
//! stack and a 1 ns timer slack. Each step is tried when requested and reported as in force or
//! not, with the OS error; nothing here aborts a run.

use nix::sys::mman::{mlockall, MlockAllFlags};
use nix::sys::prctl::set_timerslack;
use nix::unistd::{sysconf, SysconfVar};
use serde::{Deserialize, Serialize};
use thread_priority::{
    set_thread_priority_and_policy, thread_native_id, RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue, ThreadSchedulePolicy,
};

/// Stack the loop may touch, pre-faulted so that the first deep call takes no page fault [bytes].
pub const PREFAULT_STACK_BYTES: usize = 256 * 1024;

/// The real-time settings to try for the calling thread.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RtRequest {
    /// Pin to this CPU (an id from [`available_cpus`]).
    pub cpu: Option<usize>,
    /// Run under SCHED_FIFO at this priority (1..=99).
    pub fifo_priority: Option<u8>,
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)` and pre-fault the stack.
    pub lock_memory: bool,
    /// Set the timer slack to this many nanoseconds.
    pub timer_slack_ns: Option<u64>,
}

/// One real-time setting that [`apply`] tries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RtKind {
    /// Pin the thread to this CPU.
    Pin {
        /// The CPU's id.
        cpu: usize,
    },
    /// SCHED_FIFO at this priority.
    Fifo {
        /// 1..=99.
        priority: u8,
    },
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)` and a pre-faulted stack.
    LockMemory,
    /// The thread's timer slack.
    TimerSlack {
        /// Slack [ns].
        ns: u64,
    },
}

impl core::fmt::Display for RtKind {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            RtKind::Pin { cpu } => write!(f, "pin to cpu {cpu}"),
            RtKind::Fifo { priority } => write!(f, "SCHED_FIFO priority {priority}"),
            RtKind::LockMemory => write!(f, "mlockall + pre-faulted stack"),
            RtKind::TimerSlack { ns } => write!(f, "timer slack {ns} ns"),
        }
    }
}

/// One real-time setting and whether it is in force.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RtSetting {
    /// What was tried.
    pub kind: RtKind,
    /// The same in words, e.g. `pin to cpu 1`, for people and for readers of the JSON.
    pub setting: String,
    /// Whether the OS accepted it.
    pub in_force: bool,
    /// Empty when in force, else why not.
    pub error: String,
}

/// The outcome of [`apply`]: every requested setting, in force or not.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct RtReport {
    /// Settings in the order they were tried.
    pub settings: Vec<RtSetting>,
}

impl RtReport {
    fn record(&mut self, kind: RtKind, result: Result<(), String>) {
        let (in_force, error) = match result {
            Ok(()) => (true, String::new()),
            Err(e) => (false, e),
        };
        self.settings.push(RtSetting { kind, setting: kind.to_string(), in_force, error });
    }

    /// The settings in force, latest last.
    fn in_force(&self) -> impl DoubleEndedIterator<Item = RtKind> + '_ {
        self.settings.iter().filter(|s| s.in_force).map(|s| s.kind)
    }

    /// The SCHED_FIFO priority in force, if any.
    pub fn fifo_priority(&self) -> Option<u32> {
        self.in_force().rev().find_map(|k| match k {
            RtKind::Fifo { priority } => Some(u32::from(priority)),
            _ => None,
        })
    }

    /// The CPU the thread is pinned to, if pinning is in force.
    pub fn pinned_cpu(&self) -> Option<usize> {
        self.in_force().rev().find_map(|k| match k {
            RtKind::Pin { cpu } => Some(cpu),
            _ => None,
        })
    }

    /// Whether the process's memory is locked.
    pub fn memory_locked(&self) -> bool {
        self.in_force().any(|k| k == RtKind::LockMemory)
    }

    /// Leaves SCHED_FIFO if it is in force (for a loop that is about to spin whole periods, which
    /// a FIFO thread must not: it would hold its CPU against every other thread) and marks the
    /// setting not in force with `why`. Returns whether it did.
    pub fn leave_fifo(&mut self, why: &str) -> bool {
        let Some(setting) = self.settings.iter_mut().find(|s| s.in_force && matches!(s.kind, RtKind::Fifo { .. })) else {
            return false;
        };
        let normal = set_thread_priority_and_policy(
            thread_native_id(),
            ThreadPriority::Crossplatform(ThreadPriorityValue::try_from(0u8).expect("0 is a priority")),
            ThreadSchedulePolicy::Normal(thread_priority::NormalThreadSchedulePolicy::Other),
        );
        if normal.is_err() {
            return false;
        }
        setting.in_force = false;
        setting.error = why.to_string();
        true
    }

    /// One warning line naming every setting that is not in force, if any.
    pub fn warning(&self) -> Option<String> {
        let missing: Vec<String> = self.settings.iter().filter(|s| !s.in_force).map(|s| format!("{} ({})", s.setting, s.error)).collect();
        (!missing.is_empty()).then(|| format!("warning: running without some real-time settings, timing will be noisier: {}", missing.join("; ")))
    }

    /// One line listing each setting as `in force` or `NOT in force`.
    pub fn summary(&self) -> String {
        if self.settings.is_empty() {
            return "real-time settings: none requested".into();
        }
        let items: Vec<String> =
            self.settings.iter().map(|s| format!("{}: {}", s.setting, if s.in_force { "in force" } else { "NOT in force" })).collect();
        format!("real-time settings: {}", items.join(", "))
    }
}

/// SCHED_FIFO priority of the loop thread when chosen automatically.
pub const AUTO_FIFO_PRIORITY: u8 = 80;

impl RtRequest {
    /// The settings chosen for one side of the loop: the plant on the first allowed CPU, the
    /// controller on the last (when there are two or more), locked memory, 1 ns timer slack,
    /// and SCHED_FIFO only for a side that does not busy-poll without end, so that FIFO
    /// busy-polling never holds every core.
    pub fn automatic(role: crate::transport::Role, busy_polls: bool) -> RtRequest {
        let cpus = available_cpus();
        let cpu = match (cpus.len() >= 2, role) {
            (false, _) => None,
            (true, crate::transport::Role::Plant) => cpus.first().copied(),
            (true, crate::transport::Role::Controller) => cpus.last().copied(),
        };
        RtRequest { cpu, fifo_priority: (!busy_polls).then_some(AUTO_FIFO_PRIORITY), lock_memory: true, timer_slack_ns: Some(1) }
    }
}

/// The CPUs this thread may run on, read before anything is pinned.
pub fn available_cpus() -> Vec<usize> {
    core_affinity::get_core_ids().map(|ids| ids.into_iter().map(|c| c.id).collect()).unwrap_or_default()
}

fn last_os_error() -> String {
    std::io::Error::last_os_error().to_string()
}

/// CPUs online on this machine, whatever this thread's affinity mask.
fn online_cpus() -> usize {
    match sysconf(SysconfVar::_NPROCESSORS_ONLN) {
        Ok(Some(n)) => usize::try_from(n).unwrap_or(0),
        _ => 0,
    }
}

fn pin(cpu: usize) -> Result<(), String> {
    if cpu >= online_cpus() {
        return Err(format!("cpu {cpu} does not exist: {} CPUs online", online_cpus()));
    }
    if core_affinity::set_for_current(core_affinity::CoreId { id: cpu }) {
        Ok(())
    } else {
        Err(last_os_error())
    }
}

fn fifo(priority: u8) -> Result<(), String> {
    let value = ThreadPriorityValue::try_from(priority).map_err(|e| format!("priority {priority}: {e}"))?;
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Crossplatform(value),
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
    )
    .map_err(|e| format!("{e:?}"))
}

fn lock_memory() -> Result<(), String> {
    mlockall(MlockAllFlags::MCL_CURRENT | MlockAllFlags::MCL_FUTURE).map_err(|e| e.desc().to_string())?;
    prefault_stack();
    Ok(())
}

#[inline(never)]
fn prefault_stack() {
    let mut stack = [0u8; PREFAULT_STACK_BYTES];
    for page in stack.chunks_mut(4096) {
        page[0] = 1;
    }
    core::hint::black_box(&stack);
}

fn timer_slack(ns: u64) -> Result<(), String> {
    set_timerslack(ns).map_err(|e| e.desc().to_string())
}

/// Tries every requested setting on the calling thread and reports each.
pub fn apply(request: &RtRequest) -> RtReport {
    let mut report = RtReport::default();
    if let Some(cpu) = request.cpu {
        report.record(RtKind::Pin { cpu }, pin(cpu));
    }
    if let Some(priority) = request.fifo_priority {
        report.record(RtKind::Fifo { priority }, fifo(priority));
    }
    if request.lock_memory {
        report.record(RtKind::LockMemory, lock_memory());
    }
    if let Some(ns) = request.timer_slack_ns {
        report.record(RtKind::TimerSlack { ns }, timer_slack(ns));
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_impossible_cpu_is_reported_not_in_force_with_the_reason() {
        let report = apply(&RtRequest { cpu: Some(100_000), ..RtRequest::default() });
        assert_eq!(report.settings.len(), 1);
        assert!(!report.settings[0].in_force);
        assert!(report.settings[0].error.contains("does not exist"), "{:?}", report.settings[0]);
        let warning = report.warning().unwrap();
        assert!(warning.contains("pin to cpu 100000"), "{warning}");
        assert!(report.summary().contains("NOT in force"));
    }

    #[test]
    fn nothing_requested_reports_nothing() {
        let report = apply(&RtRequest::default());
        assert!(report.settings.is_empty());
        assert_eq!(report.warning(), None);
    }

    #[test]
    fn timer_slack_is_unprivileged_and_in_force() {
        let report = std::thread::spawn(|| apply(&RtRequest { timer_slack_ns: Some(1), ..RtRequest::default() })).join().unwrap();
        assert!(report.settings[0].in_force, "{:?}", report.settings[0]);
        assert_eq!(report.warning(), None);
    }

    #[test]
    fn the_settings_in_force_are_read_from_their_kinds() {
        let mut report = RtReport::default();
        report.record(RtKind::Pin { cpu: 1 }, Ok(()));
        report.record(RtKind::Fifo { priority: 80 }, Err("not permitted".into()));
        report.record(RtKind::LockMemory, Ok(()));
        assert_eq!((report.pinned_cpu(), report.fifo_priority(), report.memory_locked()), (Some(1), None, true));
        report.record(RtKind::Fifo { priority: 70 }, Ok(()));
        assert_eq!(report.fifo_priority(), Some(70));
        assert_eq!(report.settings[0].setting, "pin to cpu 1");
    }
}
