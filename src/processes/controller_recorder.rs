//! Everything the controller loop counts or logs, fed from one place: the loop reports what
//! happened in a cycle as [`ControllerEvent`]s, and the [`ControllerRecorder`] hands each to
//! the consumers that care (the report's counters, the latency histograms, the deadline misses
//! and their attribution, the live statistics). A new consumer is added here, not in the cycle.

use super::loop_start::LoopTape;
use super::misses::Misses;
use super::process_error::ProcessError;
use super::report::ControllerCounts;
use super::stats_tap::StatsTap;
use super::world::{ControllerTaping, ProcessControl};
use super::write_hdr_log;
use super::Recorded;
use crate::settings::Budgets;
use attitude_bridge::clock::{monotonic_ns, process_cpu_ns};
use attitude_bridge::deadline::{compute_miss, MissKind};
use attitude_bridge::latency::LatencyHistogram;
use attitude_wire::header::WireSet;
use attitude_wire::validate::StateRejection;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// How long one control step and the stretches around it took, and, for a step over its
/// budget, the CPU time of its replay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepTiming {
    /// The state's arrival to the step's start: looking for newer states, validation [ns].
    pub before_ns: u64,
    /// Wall time of the step [ns].
    pub wall_ns: u64,
    /// The step's end to the torque's publish stamp [ns].
    pub after_ns: u64,
    /// CPU time of the same step replayed from the same state on the same input, when the
    /// step took longer than its budget [ns].
    pub replay_cpu_ns: Option<u64>,
}

/// What the controller did with a state it received.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateFate {
    /// The law stepped on it.
    Stepped,
    /// A new plant: the law started over, then stepped on it.
    Restarted,
    /// Validation refused it; it was answered with zero torque.
    Rejected(StateRejection),
    /// Not newer than the last state stepped on: ignored.
    Ignored,
    /// A republished state: answered again with the last answer.
    Reanswered,
}

/// Why a torque went out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SentKind {
    /// The law's answer.
    Answer,
    /// The last answer again, to a republished state.
    Again,
    /// Zero torque, answering a rejected state.
    Zero,
}

/// What happened in a cycle of a controller on world wire `W`.
pub enum ControllerEvent<W: WireSet> {
    /// A state arrived at `arrived_ns` (the first of the run starts the wall-time count).
    Received {
        /// The state.
        state: W::State,
        /// When it arrived [ns].
        arrived_ns: u64,
        /// Older states buffered before it, superseded by it without an answer.
        superseded: u64,
        /// What the cycle did with it.
        fate: StateFate,
    },
    /// A state arrived at `arrived_ns` and a newer one was taken in the same read: it goes
    /// unanswered.
    Superseded {
        /// The state.
        state: W::State,
        /// When the read took it [ns].
        arrived_ns: u64,
    },
    /// A state failed validation; it is answered with zero torque.
    Rejected(StateRejection),
    /// A state with a seq not newer than the last one's was ignored.
    OutOfOrder,
    /// A new plant started its run over at state `seq`: the law starts afresh.
    Restarted {
        /// The state's seq.
        seq: u64,
    },
    /// A lockstep plant republished the state it awaits: it got the last answer again.
    Reanswered,
    /// A torque went out.
    Sent {
        /// The sample.
        torque: W::Command,
        /// Why.
        kind: SentKind,
    },
    /// The law stepped on a state published `one_way_ns` before it arrived (when both stamps
    /// are on this clock).
    Stepped {
        /// The state's seq.
        seq: u64,
        /// How long the step took.
        timing: StepTiming,
        /// State publish → arrival [ns], on one clock only.
        one_way_ns: Option<u64>,
        /// Whether the state was paced (it had a deadline to be late for).
        paced: bool,
        /// Samples the law found missing before this one.
        missed: u64,
        /// Whether an axis saturated at the torque limit.
        saturated: bool,
        /// Whether the law joined again at the measured state.
        rejoined: bool,
        /// Whether the law refused the state or diverged instead of answering.
        refused: bool,
        /// Whether the test-only busy work was injected into the step.
        injected: bool,
    },
    /// The law's diagnostics went out; `last`: for the run's last state.
    DiagnosticsSent {
        /// Whether the state was the run's last.
        last: bool,
        /// The sample.
        sample: W::Diagnostics,
    },
    /// The plant's process was found gone, after state `seq`.
    PlantLost {
        /// The last state's seq.
        seq: u64,
    },
    /// SIGINT or SIGTERM asked the loop to stop.
    Stopped,
}

impl<W: WireSet> Clone for ControllerEvent<W> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<W: WireSet> Copy for ControllerEvent<W> {}

/// Slots of the controller's histograms in its live statistics.
const STATS_COMPUTE: usize = 0;
const STATS_ONE_WAY: usize = 1;

/// The controller loop's one recorder.
pub(super) struct ControllerRecorder<C: ProcessControl> {
    budgets: Budgets,
    period_ns: u64,
    counts: ControllerCounts,
    compute: LatencyHistogram,
    state_one_way: LatencyHistogram,
    before_step: LatencyHistogram,
    after_step: LatencyHistogram,
    misses: Misses,
    stats: Option<StatsTap>,
    /// When the first state arrived [ns], and the process's CPU time then.
    first: Option<(u64, u64)>,
    /// Whether the last diagnostics sent were the run's last state's.
    ended_with_diagnostics: bool,
    started_at: SystemTime,
    /// The recording, when asked for.
    tape: Option<C::Tape>,
}

impl<C: ProcessControl> ControllerRecorder<C> {
    /// A recorder for a loop at `period_ns` with `budgets`, counting from zero.
    pub(super) fn new(budgets: Budgets, period_ns: u64, stats: Option<StatsTap>, tape: Option<C::Tape>) -> ControllerRecorder<C> {
        ControllerRecorder {
            budgets,
            period_ns,
            counts: ControllerCounts::default(),
            compute: LatencyHistogram::new("compute"),
            state_one_way: LatencyHistogram::new("state_one_way"),
            before_step: LatencyHistogram::new("before_step"),
            after_step: LatencyHistogram::new("after_step"),
            misses: Misses::new(monotonic_ns()),
            stats,
            first: None,
            ended_with_diagnostics: false,
            started_at: SystemTime::now(),
            tape,
        }
    }

    /// Hands `event` to every consumer that keeps something of it.
    pub(super) fn record(&mut self, event: ControllerEvent<C::Wire>) {
        if let Some(tape) = self.tape.as_mut() {
            tape.record(&event);
        }
        let r = &mut self.counts;
        match event {
            ControllerEvent::Received { arrived_ns, superseded, .. } => {
                r.received += 1 + superseded;
                r.superseded += superseded;
                if self.first.is_none() {
                    self.first = Some((arrived_ns, process_cpu_ns()));
                }
            }
            ControllerEvent::Rejected(why) => r.rejected.record(why),
            ControllerEvent::OutOfOrder => r.rejected.record(StateRejection::OutOfOrder),
            ControllerEvent::Restarted { .. } => r.restarts += 1,
            ControllerEvent::Reanswered => r.reanswered += 1,
            ControllerEvent::Sent { .. } => r.published += 1,
            ControllerEvent::Superseded { .. } => {}
            ControllerEvent::Stepped { timing, one_way_ns, paced, missed, saturated, rejoined, refused, injected, .. } => {
                r.injected_busy_steps += u64::from(injected);
                r.saturated += u64::from(saturated);
                r.rejoined += u64::from(rejoined);
                r.step_refused += u64::from(refused);
                self.stepped(timing, one_way_ns, paced, missed);
            }
            ControllerEvent::DiagnosticsSent { last, .. } => {
                r.diagnostics_published += 1;
                self.ended_with_diagnostics = last;
            }
            ControllerEvent::PlantLost { .. } => r.plant_losses += 1,
            ControllerEvent::Stopped => r.stopped_by_signal = true,
        }
    }

    /// The step's latencies and misses: a state late on arrival, a step over its budget (its
    /// own overrun only if its replay overran on the CPU too: the replay is the same work on
    /// the same input, so a replay within the budget shows that the step lost its time to a
    /// preemption or a stall; a virtual machine counts the time the host stole as the thread's
    /// CPU time, which a replay seldom meets again), samples the law found missing.
    fn stepped(&mut self, timing: StepTiming, one_way_ns: Option<u64>, paced: bool, missed: u64) {
        let half_round_trip = self.budgets.round_trip_ns / 2;
        if let Some(one_way) = one_way_ns {
            self.state_one_way.record(one_way);
            if let Some(stats) = self.stats.as_mut() {
                stats.latency(STATS_ONE_WAY, one_way);
            }
            if paced && one_way > half_round_trip {
                self.misses.record(MissKind::StateLate, 1, one_way, one_way - half_round_trip, None);
            }
        }
        let StepTiming { before_ns, wall_ns, after_ns, replay_cpu_ns } = timing;
        self.before_step.record(before_ns);
        self.after_step.record(after_ns);
        self.compute.record(wall_ns);
        if let Some(stats) = self.stats.as_mut() {
            stats.latency(STATS_COMPUTE, wall_ns);
        }
        let budget = self.budgets.compute_ns;
        if let Some(cpu_ns) = replay_cpu_ns {
            if let Some(kind) = compute_miss(wall_ns, cpu_ns, budget) {
                self.misses.record(kind, 1, wall_ns, wall_ns - budget, Some((wall_ns, cpu_ns)));
            }
        }
        if missed > 0 {
            let late = missed.saturating_mul(self.period_ns);
            self.misses.record(MissKind::StateMissing, missed, missed, late, None);
        }
    }

    /// Whether a step of `wall_ns` took longer than its budget: its replay classifies it.
    pub(super) fn over_budget(&self, wall_ns: u64) -> bool {
        wall_ns > self.budgets.compute_ns
    }

    /// Ends a cycle, the one of state `seq`: charges its misses and hands its record to the
    /// live statistics.
    pub(super) fn end_cycle(&mut self, seq: u64, paced: bool) {
        self.misses.end_cycle(seq, paced);
        if let Some(stats) = self.stats.as_mut() {
            stats.end_cycle(self.counts.received, self.misses.classes().counts(), self.counts.plant_losses, 0);
        }
    }

    /// Torque and diagnostics samples published so far.
    pub(super) fn published(&self) -> u64 {
        self.counts.published + self.counts.diagnostics_published
    }

    /// Whether the last state answered was the run's last and got diagnostics.
    pub(super) fn ended_with_diagnostics(&self) -> bool {
        self.ended_with_diagnostics
    }

    /// What the recorder kept of the run after its last cycle `seq`, with the histogram log
    /// and the miss journal written where asked; an output that cannot be written is returned
    /// with it, and so is the recording, to be ended once the report has its exit reason.
    pub(super) fn finish(mut self, seq: u64, paced: bool, hdr_log: &Option<PathBuf>, miss_log: Option<&Path>) -> Recorded<ControllerCounts, C::Tape> {
        let (first, cpu_started) = self.first.unwrap_or_else(|| (monotonic_ns(), process_cpu_ns()));
        let wall = monotonic_ns() - first;
        self.counts.wall_time_s = super::seconds(wall);
        self.counts.cpu_percent = super::cpu_percent(process_cpu_ns() - cpu_started, wall);
        let logged = write_hdr_log(hdr_log, self.started_at, wall, &[&self.compute, &self.state_one_way, &self.before_step, &self.after_step]);
        let latency = vec![self.compute.summary(), self.state_one_way.summary(), self.before_step.summary(), self.after_step.summary()];
        self.end_cycle(seq, paced);
        let journaled = miss_log.and_then(|path| self.misses.write_journal(path, "controller").map_err(ProcessError::Io).err());
        // The compute budget is the controller's own in either pacing mode.
        let verdict = super::verdict(self.budgets, self.counts.received, self.misses.monitor(), self.misses.classes(), &latency[0], true);
        if let Some(tape) = self.tape.as_mut() {
            tape.journal(self.misses.journal());
        }
        Recorded {
            counts: self.counts,
            latency,
            misses: self.misses.report(),
            misses_not_journaled: self.misses.journal_dropped(),
            verdict,
            failed: logged.err().or(journaled),
            tape: self.tape,
            first_ns: first,
        }
    }
}
