//! CLOCK_MONOTONIC time and a periodic clock on absolute deadlines.

use nix::errno::Errno;
use nix::sys::time::TimeSpec;
use nix::time::{clock_gettime, clock_nanosleep, ClockId, ClockNanosleepFlags};

/// Nanoseconds per second.
pub const NANOS_PER_SEC: u64 = 1_000_000_000;

fn now_ns(clock: ClockId) -> u64 {
    // Both clocks exist on every Linux; a failure would leave the time at 0.
    clock_gettime(clock).map_or(0, |ts| ts.tv_sec() as u64 * NANOS_PER_SEC + ts.tv_nsec() as u64)
}

/// CLOCK_MONOTONIC now [ns]; the clock of every `t_pub_ns` on the wire.
pub fn monotonic_ns() -> u64 {
    now_ns(ClockId::CLOCK_MONOTONIC)
}

/// CPU time this process has used so far, user and system [ns].
pub fn process_cpu_ns() -> u64 {
    now_ns(ClockId::CLOCK_PROCESS_CPUTIME_ID)
}

/// CPU time the calling thread has used so far [ns] (CLOCK_THREAD_CPUTIME_ID, a system call).
pub fn thread_cpu_ns() -> u64 {
    now_ns(ClockId::CLOCK_THREAD_CPUTIME_ID)
}

/// Sleeps until CLOCK_MONOTONIC reaches `deadline_ns` (absolute, so no drift), retrying when
/// a signal interrupts the sleep.
pub fn sleep_until(deadline_ns: u64) {
    let deadline = TimeSpec::new((deadline_ns / NANOS_PER_SEC) as _, (deadline_ns % NANOS_PER_SEC) as _);
    while clock_nanosleep(ClockId::CLOCK_MONOTONIC, ClockNanosleepFlags::TIMER_ABSTIME, &deadline) == Err(Errno::EINTR) {}
}

/// Waits until `deadline_ns`: sleeps until `deadline_ns − spin_margin_ns`, then spins, calling
/// `warm` between clock reads.
pub fn wait_until(deadline_ns: u64, spin_margin_ns: u64, mut warm: impl FnMut()) {
    if spin_margin_ns > 0 {
        sleep_until(deadline_ns.saturating_sub(spin_margin_ns));
        while monotonic_ns() < deadline_ns {
            warm();
            core::hint::spin_loop();
        }
    } else {
        sleep_until(deadline_ns);
    }
}

/// How late this thread's absolute sleeps wake up, measured under the settings in force, and the
/// spin margin chosen from it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SpinCalibration {
    /// Sleeps measured.
    pub sleeps: u32,
    /// Median wake-up lateness [ns].
    pub p50_ns: u64,
    /// 99th-percentile wake-up lateness [ns].
    pub p99_ns: u64,
    /// Largest wake-up lateness [ns].
    pub max_ns: u64,
    /// The margin chosen: the 99th percentile plus a quarter, at least [`MIN_SPIN_MARGIN_NS`], at
    /// most a quarter of the period; the whole period when [`SpinCalibration::whole_periods`] [ns].
    pub margin_ns: u64,
    /// The median sleep woke later than a quarter period: sleeping would make most cycles late,
    /// so the loop spins whole periods instead (and must not hold SCHED_FIFO while it does).
    pub whole_periods: bool,
}

/// Smallest spin margin a calibration chooses [ns].
pub const MIN_SPIN_MARGIN_NS: u64 = 10_000;

/// Sleeps a calibration measures.
pub const CALIBRATION_SLEEPS: usize = 200;

/// Measures how late [`sleep_until`] wakes this thread for sleeps of half a `period_ns` (as a
/// cycle sleeps) and chooses a spin margin that covers it: sleep to the deadline minus the
/// margin, spin the rest. Takes about `CALIBRATION_SLEEPS` half periods; call it on the loop
/// thread after its real-time settings, before the loop.
pub fn calibrate_spin_margin(period_ns: u64) -> SpinCalibration {
    let mut lateness = [0u64; CALIBRATION_SLEEPS];
    for late in lateness.iter_mut() {
        let target = monotonic_ns() + period_ns / 2;
        sleep_until(target);
        *late = monotonic_ns().saturating_sub(target);
    }
    lateness.sort_unstable();
    let at = |q: usize| lateness[(CALIBRATION_SLEEPS * q / 100).min(CALIBRATION_SLEEPS - 1)];
    let p99 = at(99);
    let whole_periods = at(50) > period_ns / 4;
    SpinCalibration {
        sleeps: CALIBRATION_SLEEPS as u32,
        p50_ns: at(50),
        p99_ns: p99,
        max_ns: lateness[CALIBRATION_SLEEPS - 1],
        margin_ns: if whole_periods { period_ns } else { (p99 + p99 / 4).max(MIN_SPIN_MARGIN_NS).min(period_ns / 4) },
        whole_periods,
    }
}

/// One wake-up of a [`PeriodicClock`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// The deadline this wake-up served [ns, CLOCK_MONOTONIC].
    pub deadline_ns: u64,
    /// When the clock actually returned [ns].
    pub woke_ns: u64,
    /// Whole periods skipped before this deadline because the previous cycle overran.
    pub skipped: u64,
}

/// A periodic schedule on absolute deadlines `start + j·period`. A cycle that overruns makes
/// the clock skip the deadlines already missed (counted), never catch up with a burst.
#[derive(Debug, Clone)]
pub struct PeriodicClock {
    period_ns: u64,
    next_deadline_ns: u64,
    spin_margin_ns: u64,
    skipped_total: u64,
}

impl PeriodicClock {
    /// A clock whose first deadline is `start_ns`.
    pub fn new(start_ns: u64, period_ns: u64, spin_margin_ns: u64) -> PeriodicClock {
        PeriodicClock { period_ns: period_ns.max(1), next_deadline_ns: start_ns, spin_margin_ns, skipped_total: 0 }
    }

    /// Deadlines skipped so far.
    pub fn skipped_total(&self) -> u64 {
        self.skipped_total
    }

    /// The deadline the next [`PeriodicClock::tick`] serves, given the time `now_ns`, and the
    /// number of deadlines it skips to get there.
    fn plan(&self, now_ns: u64) -> (u64, u64) {
        if now_ns <= self.next_deadline_ns + self.period_ns {
            (self.next_deadline_ns, 0)
        } else {
            // Late by more than a whole period: skip to the latest deadline not after now.
            let skipped = (now_ns - self.next_deadline_ns) / self.period_ns;
            (self.next_deadline_ns + skipped * self.period_ns, skipped)
        }
    }

    /// Waits for the next deadline and returns it, calling `warm` while it spins; after an
    /// overrun, skips the deadlines already missed and counts them.
    pub fn tick(&mut self, warm: impl FnMut()) -> Tick {
        let (deadline_ns, skipped) = self.plan(monotonic_ns());
        wait_until(deadline_ns, self.spin_margin_ns, warm);
        let woke_ns = monotonic_ns();
        self.skipped_total += skipped;
        self.next_deadline_ns = deadline_ns + self.period_ns;
        Tick { deadline_ns, woke_ns, skipped }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_clock_advances() {
        let a = monotonic_ns();
        sleep_until(a + 1_000_000);
        assert!(monotonic_ns() >= a + 1_000_000);
    }

    #[test]
    fn a_calibrated_margin_covers_the_measured_lateness_within_a_quarter_period() {
        let c = calibrate_spin_margin(1_000_000);
        assert_eq!(c.sleeps as usize, CALIBRATION_SLEEPS);
        assert!(c.p50_ns <= c.p99_ns && c.p99_ns <= c.max_ns, "{c:?}");
        if c.whole_periods {
            assert!(c.p50_ns > 250_000 && c.margin_ns == 1_000_000, "{c:?}");
        } else {
            assert!(c.margin_ns >= MIN_SPIN_MARGIN_NS.min(250_000) && c.margin_ns <= 250_000, "{c:?}");
            assert!(c.margin_ns >= c.p99_ns.min(250_000), "{c:?}");
        }
        // A short period caps the margin at a quarter of it, or spins it whole when a typical
        // sleep overshoots that.
        let short = calibrate_spin_margin(20_000);
        assert!(short.margin_ns <= 5_000 || (short.whole_periods && short.margin_ns == 20_000 && short.p50_ns > 5_000), "{short:?}");
        // No sleep wakes within a nanosecond: a 4 ns period is always spun whole.
        assert!(calibrate_spin_margin(4).whole_periods);
    }

    #[test]
    fn on_time_cycles_follow_absolute_deadlines() {
        let clock = PeriodicClock::new(1_000, 100, 0);
        assert_eq!(clock.plan(0), (1_000, 0));
        assert_eq!(clock.plan(1_050), (1_000, 0));
        // Less than a period late: serve the deadline at once, nothing skipped.
        assert_eq!(clock.plan(1_100), (1_000, 0));
    }

    #[test]
    fn an_overrun_skips_and_counts_the_missed_deadlines() {
        let clock = PeriodicClock::new(1_000, 100, 0);
        // 3.5 periods late: deadlines 1000, 1100, 1200 are gone; serve 1300 now, skip 3.
        assert_eq!(clock.plan(1_350), (1_300, 3));
    }

    #[test]
    fn tick_skips_after_an_injected_slow_cycle() {
        let period = 2_000_000;
        let start = monotonic_ns() + period;
        let mut clock = PeriodicClock::new(start, period, 0);
        let first = clock.tick(|| {});
        assert_eq!((first.deadline_ns, first.skipped), (start, 0));
        // A slow step of 5.5 periods.
        sleep_until(first.deadline_ns + 11 * period / 2);
        let next = clock.tick(|| {});
        assert!(next.skipped >= 4, "skipped {}", next.skipped);
        assert_eq!(next.deadline_ns, start + (1 + next.skipped) * period);
        assert_eq!(clock.skipped_total(), next.skipped);
        // The schedule stays on the grid start + j·period, whatever this machine's noise adds.
        let after = clock.tick(|| {});
        assert_eq!(after.deadline_ns, next.deadline_ns + (1 + after.skipped) * period);
        assert_eq!(clock.skipped_total(), next.skipped + after.skipped);
    }
}
