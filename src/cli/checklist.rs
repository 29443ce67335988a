//! `attitude-rt check`: is this machine set up for a real-time loop, and can it meet a rate and
//! a budget? The items of the PREEMPT_RT set-up checklists (kernel preemption, isolated CPUs,
//! RT throttling, governor, SMT siblings, limits, clock source, virtualisation), each in force
//! or not with what to change, then a cyclictest-like wake-up histogram on the chosen CPUs
//! under the loops' own real-time settings, and a feasibility verdict.

use attitude_bridge::clock::{monotonic_ns, sleep_until, NANOS_PER_SEC};
use attitude_bridge::latency::{LatencyHistogram, LatencySummary};
use attitude_bridge::rt::{self, RtReport, RtRequest, AUTO_FIFO_PRIORITY};
use nix::sys::resource::{getrlimit, Resource};
use serde::Serialize;
use std::path::Path;

/// How one item stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Standing {
    /// Set up as a real-time loop wants it.
    Good,
    /// Works, costs latency or predictability.
    Warn,
    /// Stands in the way of a real-time loop.
    Bad,
}

impl Standing {
    fn word(self) -> &'static str {
        match self {
            Standing::Good => "ok",
            Standing::Warn => "warn",
            Standing::Bad => "BAD",
        }
    }
}

/// One item of the checklist.
#[derive(Debug, Clone, Serialize)]
pub struct Item {
    /// What is checked.
    pub name: &'static str,
    /// What this machine has.
    pub found: String,
    /// How it stands.
    pub standing: Standing,
    /// What to change (empty when good).
    pub advice: String,
}

fn item(name: &'static str, found: impl Into<String>, standing: Standing, advice: &str) -> Item {
    let advice = if standing == Standing::Good { String::new() } else { advice.to_string() };
    Item { name, found: found.into(), standing, advice }
}

fn read(path: impl AsRef<Path>) -> Option<String> {
    std::fs::read_to_string(path).ok().map(|s| s.trim().to_string())
}

/// The kernel's preemption model, from `/sys/kernel/realtime` and the kernel version string.
fn preemption() -> Item {
    let version = nix::sys::utsname::uname().map(|u| u.version().to_string_lossy().into_owned()).unwrap_or_default();
    let rt = read("/sys/kernel/realtime").as_deref() == Some("1") || version.contains("PREEMPT_RT");
    let (found, standing) = if rt {
        ("PREEMPT_RT".to_string(), Standing::Good)
    } else if version.contains("PREEMPT_DYNAMIC") || version.contains("PREEMPT ") {
        (format!("preemptible, not PREEMPT_RT ({version})"), Standing::Warn)
    } else {
        (format!("not preemptible ({version})"), Standing::Bad)
    };
    item("kernel preemption", found, standing, "boot a PREEMPT_RT kernel (linux-image-rt, CONFIG_PREEMPT_RT=y)")
}

/// `isolcpus`, `nohz_full` and `rcu_nocbs` for the `cpus` the loops run on.
fn isolation(cpus: &[usize]) -> Vec<Item> {
    let cmdline = read("/proc/cmdline").unwrap_or_default();
    let param = |key: &str| cmdline.split_whitespace().find_map(|word| word.strip_prefix(key).and_then(|v| v.strip_prefix('=')).map(str::to_string));
    // A list may start with flags (`isolcpus=domain,managed_irq,1`): those are no CPUs.
    let covers = |list: &str| {
        let set = cpu_list(list);
        cpus.iter().all(|c| set.contains(c))
    };
    let mut items = Vec::new();
    for (key, name, advice) in [
        ("isolcpus", "isolcpus", "boot with isolcpus=<loop CPUs> so that the scheduler puts nothing else there"),
        ("nohz_full", "nohz_full", "boot with nohz_full=<loop CPUs>: no scheduler tick while one task runs"),
        ("rcu_nocbs", "rcu_nocbs", "boot with rcu_nocbs=<loop CPUs>: RCU callbacks run elsewhere"),
    ] {
        items.push(match param(key) {
            Some(list) if covers(&list) => item(name, list, Standing::Good, advice),
            Some(list) => item(name, format!("{list} (not every loop CPU)"), Standing::Warn, advice),
            None => item(name, "not set", Standing::Warn, advice),
        });
    }
    items
}

/// The CPUs of a kernel CPU list such as `1-3,5` (flags such as `domain,` are skipped).
fn cpu_list(list: &str) -> Vec<usize> {
    let mut cpus = Vec::new();
    for part in list.split(',') {
        match part.split_once('-') {
            Some((a, b)) => {
                if let (Ok(a), Ok(b)) = (a.parse::<usize>(), b.parse::<usize>()) {
                    cpus.extend(a..=b.min(a + 4096));
                }
            }
            None => cpus.extend(part.parse::<usize>().ok()),
        }
    }
    cpus
}

fn throttling() -> Item {
    let runtime = read("/proc/sys/kernel/sched_rt_runtime_us").unwrap_or_default();
    let period = read("/proc/sys/kernel/sched_rt_period_us").unwrap_or_default();
    let found = format!("sched_rt_runtime_us {runtime} of sched_rt_period_us {period}");
    // Throttling caps every real-time thread at runtime/period: harmless for a loop that sleeps,
    // a forced stall of a loop that spins longer than the runtime.
    let standing = if runtime == "-1" { Standing::Good } else { Standing::Warn };
    item("RT throttling", found, standing, "a loop that never sleeps (--wait poll under FIFO) is stopped for the rest of each period; set kernel.sched_rt_runtime_us=-1 only with a watchdog")
}

fn governor(cpus: &[usize]) -> Item {
    let governors: Vec<Option<String>> = cpus.iter().map(|c| read(format!("/sys/devices/system/cpu/cpu{c}/cpufreq/scaling_governor"))).collect();
    let found: Vec<String> = cpus.iter().zip(&governors).map(|(c, g)| format!("cpu{c} {}", g.as_deref().unwrap_or("none"))).collect();
    let all_perf = governors.iter().all(|g| g.as_deref() == Some("performance"));
    let none = governors.iter().all(Option::is_none);
    let standing = if all_perf {
        Standing::Good
    } else if none {
        Standing::Warn
    } else {
        Standing::Bad
    };
    let advice = if none {
        "no cpufreq: the frequency is the host's (a VM) or fixed; check the host's governor"
    } else {
        "cpupower frequency-set -g performance (and disable deep C-states)"
    };
    item("CPU governor", found.join(", "), standing, advice)
}

fn smt(cpus: &[usize]) -> Item {
    let mut shared = Vec::new();
    for c in cpus {
        let siblings = read(format!("/sys/devices/system/cpu/cpu{c}/topology/thread_siblings_list")).unwrap_or_default();
        let others: Vec<usize> = cpu_list(&siblings).into_iter().filter(|s| s != c).collect();
        if !others.is_empty() {
            shared.push(format!("cpu{c} shares its core with {others:?}"));
        }
    }
    if shared.is_empty() {
        item("SMT siblings", "none of the loop CPUs shares a core", Standing::Good, "")
    } else {
        item("SMT siblings", shared.join("; "), Standing::Warn, "keep the siblings idle (isolcpus) or turn SMT off (nosmt)")
    }
}

fn limits() -> Vec<Item> {
    let root = nix::unistd::geteuid().is_root();
    let show = |v: u64| if v == u64::MAX { "unlimited".to_string() } else { v.to_string() };
    let (memlock, _) = getrlimit(Resource::RLIMIT_MEMLOCK).unwrap_or((0, 0));
    let (rtprio, _) = getrlimit(Resource::RLIMIT_RTPRIO).unwrap_or((0, 0));
    let memlock_ok = root || memlock == u64::MAX;
    let rtprio_ok = root || rtprio >= u64::from(AUTO_FIFO_PRIORITY);
    let who = if root { " (root: not limited)" } else { "" };
    vec![
        item(
            "memlock limit",
            format!("{}{who}", show(memlock)),
            if memlock_ok { Standing::Good } else { Standing::Bad },
            "ulimit -l unlimited (limits.conf: @realtime - memlock unlimited): mlockall needs it",
        ),
        item(
            "rtprio limit",
            format!("{}{who}", show(rtprio)),
            if rtprio_ok { Standing::Good } else { Standing::Bad },
            "limits.conf: @realtime - rtprio 99 (or CAP_SYS_NICE): SCHED_FIFO needs it",
        ),
    ]
}

fn clock_source() -> Item {
    let current = read("/sys/devices/system/clocksource/clocksource0/current_clocksource").unwrap_or_else(|| "unknown".into());
    let standing = match current.as_str() {
        "tsc" => Standing::Good,
        "kvm-clock" | "arch_sys_counter" => Standing::Warn,
        _ => Standing::Bad,
    };
    item("clock source", current, standing, "tsc is read in user space in nanoseconds; others may trap (hpet, acpi_pm) or cost more (kvm-clock)")
}

fn virtualisation() -> Item {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let hypervisor = cpuinfo.lines().any(|l| l.starts_with("flags") && l.split_whitespace().any(|f| f == "hypervisor"));
    let vendor = read("/sys/class/dmi/id/sys_vendor").unwrap_or_default();
    let steal = steal_percent();
    if hypervisor {
        let found = format!(
            "virtual machine{}{}",
            if vendor.is_empty() { String::new() } else { format!(" ({vendor})") },
            steal.map(|s| format!(", steal {s:.2} % of CPU time since boot")).unwrap_or_default()
        );
        item(
            "virtualisation",
            found,
            Standing::Warn,
            "the host can stall a vCPU for milliseconds (machine stalls): pin vCPUs to dedicated host cores, or run on bare metal",
        )
    } else {
        item("virtualisation", "bare metal", Standing::Good, "")
    }
}

/// Steal time as a share of all CPU time since boot, from `/proc/stat`.
fn steal_percent() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    let line = stat.lines().find(|l| l.starts_with("cpu "))?;
    let fields: Vec<u64> = line.split_whitespace().skip(1).filter_map(|f| f.parse().ok()).collect();
    let total: u64 = fields.iter().take(8).sum();
    Some(100.0 * *fields.get(7)? as f64 / total.max(1) as f64)
}

/// Every item of the checklist for loops on `cpus`.
pub fn checklist(cpus: &[usize]) -> Vec<Item> {
    let mut items = vec![preemption()];
    items.extend(isolation(cpus));
    items.push(throttling());
    items.push(governor(cpus));
    items.push(smt(cpus));
    items.extend(limits());
    items.push(clock_source());
    items.push(virtualisation());
    items
}

/// The wake-up lateness measured on one CPU.
#[derive(Debug, Clone, Serialize)]
pub struct WakeUps {
    /// The CPU.
    pub cpu: usize,
    /// The real-time settings in force while measuring.
    pub realtime: RtReport,
    /// Absolute sleeps to each period's deadline: how late they woke.
    pub lateness: LatencySummary,
}

/// Sleeps to `rate_hz` absolute deadlines for `seconds` on each of `cpus` at once, each on a
/// thread with the loops' real-time settings, and measures how late each wake-up is.
pub fn wake_ups(cpus: &[usize], rate_hz: f64, seconds: f64) -> Vec<WakeUps> {
    let period = (NANOS_PER_SEC as f64 / rate_hz) as u64;
    let cycles = (seconds * rate_hz) as u64;
    let threads: Vec<_> = cpus
        .iter()
        .map(|&cpu| {
            std::thread::spawn(move || {
                let realtime =
                    rt::apply(&RtRequest { cpu: Some(cpu), fifo_priority: Some(AUTO_FIFO_PRIORITY), lock_memory: true, timer_slack_ns: Some(1) });
                let mut histogram = LatencyHistogram::new("wake_up_lateness");
                let mut deadline = monotonic_ns() + period;
                for _ in 0..cycles {
                    sleep_until(deadline);
                    histogram.record(monotonic_ns().saturating_sub(deadline));
                    deadline += period;
                }
                WakeUps { cpu, realtime, lateness: histogram.summary() }
            })
        })
        .collect();
    threads.into_iter().filter_map(|t| t.join().ok()).collect()
}

/// Whether a loop at a rate and budget is feasible on this machine.
#[derive(Debug, Clone, Serialize)]
pub struct Feasibility {
    /// Whether the worst CPU's p99.99 wake-up lateness fits in the budget and the budget in the
    /// period.
    pub feasible: bool,
    /// One line with the reason.
    pub line: String,
}

/// The verdict for `budget_us` at `rate_hz` from the measured wake-ups: a cycle that wakes
/// later than its budget cannot answer within it, whatever the software does.
pub fn feasibility(rate_hz: f64, budget_us: f64, measured: &[WakeUps]) -> Feasibility {
    let period_us = 1e6 / rate_hz;
    let worst = measured.iter().max_by_key(|w| w.lateness.stats.p99_99_ns);
    let Some(worst) = worst else {
        return Feasibility { feasible: false, line: "no wake-up could be measured".into() };
    };
    let p9999 = worst.lateness.stats.p99_99_ns as f64 / 1000.0;
    let max = worst.lateness.stats.max_ns as f64 / 1000.0;
    let (feasible, line) = if budget_us > period_us {
        (false, format!("a {budget_us} µs budget is longer than the {period_us:.1} µs period at {rate_hz} Hz"))
    } else if p9999 > budget_us {
        (false, format!("this machine wakes {p9999:.1} µs late at p99.99 (cpu{}): a {budget_us} µs budget cannot be met here", worst.cpu))
    } else {
        (
            true,
            format!(
                "feasible: wake-ups late by at most {p9999:.1} µs at p99.99 (max {max:.1} µs, cpu{}) fit in a {budget_us} µs budget at {rate_hz} Hz; the calibrated spin margin absorbs them",
                worst.cpu
            ),
        )
    };
    Feasibility { feasible, line }
}

/// The whole check, as printed and as JSON.
#[derive(Debug, Clone, Serialize)]
pub struct CheckReport {
    /// The rate checked [Hz].
    pub rate_hz: f64,
    /// The round-trip budget checked [µs].
    pub budget_us: f64,
    /// The checklist.
    pub items: Vec<Item>,
    /// The wake-up histogram per CPU.
    pub wake_ups: Vec<WakeUps>,
    /// The verdict.
    pub feasibility: Feasibility,
}

/// Formats the report: one line per item, the wake-up table, the verdict.
pub fn format_check(report: &CheckReport) -> String {
    let mut s = String::from("platform check\n");
    for i in &report.items {
        s.push_str(&format!("  [{:<4}] {:<18} {}\n", i.standing.word(), i.name, i.found));
        if !i.advice.is_empty() {
            s.push_str(&format!("         {:<18} -> {}\n", "", i.advice));
        }
    }
    s.push_str(&format!("wake-up lateness at {} Hz, SCHED_FIFO {AUTO_FIFO_PRIORITY}, pinned\n{}\n", report.rate_hz, LatencySummary::header()));
    for w in &report.wake_ups {
        let mut row = w.lateness.clone();
        row.name = format!("cpu{} {}", w.cpu, if w.realtime.settings.iter().all(|s| s.in_force) { "" } else { "(rt not in force)" });
        s.push_str(&format!("{}\n", row.row()));
    }
    s.push_str(&format!("verdict: {}\n", report.feasibility.line));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_cpu_lists_are_read() {
        assert_eq!(cpu_list("1-3,5"), vec![1, 2, 3, 5]);
        assert_eq!(cpu_list("domain,0"), vec![0]);
        assert_eq!(cpu_list(""), Vec::<usize>::new());
    }

    fn measured(p9999_ns: u64) -> Vec<WakeUps> {
        let mut h = LatencyHistogram::new("wake_up_lateness");
        h.record(p9999_ns);
        vec![WakeUps { cpu: 1, realtime: RtReport::default(), lateness: h.summary() }]
    }

    #[test]
    fn a_budget_shorter_than_the_wake_up_lateness_cannot_be_met() {
        let late = feasibility(1000.0, 500.0, &measured(2_200_000));
        assert!(!late.feasible);
        assert!(late.line.starts_with("this machine wakes 2") && late.line.contains("500 µs budget cannot be met"), "{}", late.line);
        assert!(feasibility(1000.0, 500.0, &measured(40_000)).feasible);
        assert!(!feasibility(1000.0, 1500.0, &measured(40_000)).feasible, "a budget over the period");
    }
}
