//! Everything the plant loop counts or logs, fed from one place: the loop reports what
//! happened in a cycle as [`PlantEvent`]s, and the [`PlantRecorder`] hands each to the
//! consumers that care (the transport counters, the latency histograms, the deadline misses
//! and their attribution, the outages, the live statistics, the sample log). A new consumer
//! is added here, not in the cycle.

use super::loop_start::LoopTape;
use super::misses::Misses;
use super::outages::Outages;
use super::process_error::ProcessError;
use super::report::PlantTransportReport;
use super::stats_tap::StatsTap;
use super::world::{CommandOf, PlantTaping, PlantWorld, SampleSink, StateOf};
use super::{verdict, write_hdr_log, Recorded};
use crate::settings::Budgets;
use attitude_bridge::clock::monotonic_ns;
use attitude_bridge::deadline::MissKind;
use attitude_bridge::latency::{LatencyHistogram, LatencySummary};
use attitude_closed_loop::actuation::MissAction;
use attitude_closed_loop::SteppedOf;
use attitude_plant::faults::FaultSpec;
use attitude_wire::fault_control::{FaultRequest, FAULT_STATUS_OK};
use attitude_wire::header::StateWire;
use attitude_wire::samples::IdentitySample;
use attitude_wire::statistics::TrackingStats;
use attitude_wire::validate::TorqueRejection;
use std::path::Path;
use std::time::SystemTime;

/// What happened in a cycle of a plant of world `W`.
pub enum PlantEvent<W: PlantWorld> {
    /// The clock woke for its deadline after skipping `skipped` deadlines (real time).
    Woke {
        /// Whole periods skipped because the previous cycle overran.
        skipped: u64,
    },
    /// A state went out; `deadline_ns` is the one it served (real time).
    Published {
        /// The state, stamped with its publish time.
        state: StateOf<W::Wire>,
        /// Its wall-clock deadline [ns], if paced.
        deadline_ns: Option<u64>,
    },
    /// The awaited state went out again after a silence (lockstep).
    Republished {
        /// The state, stamped with its new publish time.
        state: StateOf<W::Wire>,
    },
    /// SIGINT or SIGTERM asked the loop to stop.
    Stopped,
    /// A torque sample arrived at `at_ns` (CLOCK_MONOTONIC), whatever it answers.
    TorqueReceived {
        /// When it was taken from the transport [ns].
        at_ns: u64,
        /// The sample.
        torque: CommandOf<W::Wire>,
    },
    /// An answer to the earlier state `seq` arrived (real time): the first to a late state,
    /// or one more to a state that had its answer.
    EarlierAnswer {
        /// The state it answers.
        seq: u64,
    },
    /// A torque sample was refused.
    Rejected(TorqueRejection),
    /// A valid answer to the awaited state arrived after `round_trip_ns`.
    Answered {
        /// State publish → torque receive [ns].
        round_trip_ns: u64,
        /// Torque publish → receive, when both stamps are on this clock [ns].
        one_way_ns: Option<u64>,
        /// Found past the round-trip budget (real time): applied, and a `torque_late` miss.
        late: bool,
    },
    /// The awaited state's wait ended without a valid answer: none came within the round-trip
    /// budget (real time), or, `refused`, what came was refused (a controller that answers
    /// wrongly is not late).
    NoAnswer {
        /// Whether refused samples came (in the budget, or as the awaited state's answer).
        refused: bool,
    },
    /// The controller's process was found dead at `t` (lockstep): the plant waits for another.
    ControllerLost {
        /// Simulation time [s].
        t: f64,
        /// The awaited state.
        seq: u64,
        /// CLOCK_MONOTONIC since when the awaited answer is missing [ns].
        silent_since_ns: u64,
    },
    /// Diagnostics that the plant side refused when it took them (once a cycle, and after the
    /// run's last step): their sample was not waiting for them.
    ReportsRefused(u64),
    /// A fault withheld the state of sample `seq` from the controller: not published.
    Withheld {
        /// The sample.
        seq: u64,
    },
    /// A request of the live fault service was answered before sample `at_sample`.
    FaultRequest {
        /// The request.
        request: FaultRequest,
        /// The sample it was taken before.
        at_sample: u64,
        /// The answer's status (`FAULT_STATUS_OK`: done).
        status: u32,
        /// The answer's sample: the first the fault covers, for an added one.
        first_sample: u64,
    },
    /// An identity sample arrived before sample `seq`; `valid`: it is of this wire version.
    Identity {
        /// The sample.
        identity: IdentitySample,
        /// Whether it was taken.
        valid: bool,
        /// The plant's sample when it came.
        seq: u64,
    },
    /// A diagnostics sample arrived; `valid`: it passed the wire's checks.
    Diagnostics {
        /// Whether it was taken.
        valid: bool,
    },
    /// The window of the fault in `slot` began (`started`) or ended at sample `k`.
    FaultEdge {
        /// The sample.
        k: u64,
        /// The fault's slot in the schedule.
        slot: usize,
        /// Whether the window began (else it ended).
        started: bool,
        /// The fault.
        spec: FaultSpec,
    },
    /// The plant stepped.
    Stepped {
        /// What the step did.
        stepped: SteppedOf<W>,
        /// The fresh command the step was given (it passed the wire's checks in time).
        fresh: Option<W::Command>,
        /// Whether no answer came at all (a silence, unlike a wrong answer).
        silent: bool,
        /// Consecutive samples without a fresh torque, after this one.
        consecutive: u32,
        /// Whether the controller was found alive, when the loop looked (after a silence).
        alive: Option<bool>,
        /// The sample as the monitor shows it.
        tracking: TrackingStats,
        /// When its state went out and its torque came: the outages' wall clock.
        clock: StepClock,
    },
}

/// When a stepped sample's state last went out and when the fresh torque it was stepped with
/// came (CLOCK_MONOTONIC, ns). A step's event carries its own: it may be recorded after the
/// next state went out (lockstep publishes that first), and the outages' wall clock must not
/// depend on that order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepClock {
    /// The last (re)publish of the sample's state; none for a withheld state.
    pub published_ns: Option<u64>,
    /// The arrival of the torque it was stepped with, if one came: always there when the
    /// step applied a fresh torque, which only an answer that came can be.
    pub answered_ns: Option<u64>,
}

impl<W: PlantWorld> Clone for PlantEvent<W> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<W: PlantWorld> Copy for PlantEvent<W> {}

/// How many of the latest states' fates the plant keeps, to tell the first answer to a late
/// state from one more answer to a state that had its answer.
pub const ANSWER_WINDOW: u64 = 4096;

/// What became of a state (real time).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Fate {
    /// Published; its answer is awaited.
    Awaited,
    /// Answered within its budget, or late and answered since.
    Answered,
    /// No answer within its budget (and none since).
    Late,
    /// Its wait ended on refused samples.
    Refused,
}

/// The fates of the latest [`ANSWER_WINDOW`] states, in a ring reserved up front.
struct Fates {
    ring: Vec<Fate>,
    awaited: u64,
}

impl Fates {
    fn new() -> Fates {
        Fates { ring: vec![Fate::Answered; ANSWER_WINDOW as usize], awaited: 0 }
    }

    fn slot(&mut self, seq: u64) -> &mut Fate {
        &mut self.ring[(seq % ANSWER_WINDOW) as usize]
    }

    /// State `seq` went out: its answer is awaited.
    fn published(&mut self, seq: u64) {
        self.awaited = seq;
        *self.slot(seq) = Fate::Awaited;
    }

    /// The awaited state's wait ended with `fate`.
    fn settle(&mut self, fate: Fate) {
        *self.slot(self.awaited) = fate;
    }

    /// An answer to the earlier state `seq` arrived: whether it is the first to a late state
    /// (which is answered from now on). One beyond the window is taken for such a first.
    fn answered_late(&mut self, seq: u64) -> bool {
        if self.awaited.saturating_sub(seq) >= ANSWER_WINDOW {
            return true;
        }
        let slot = self.slot(seq);
        let first = *slot == Fate::Late;
        if first {
            *slot = Fate::Answered;
        }
        first
    }
}

/// The plant's latency histograms.
struct Latencies {
    round_trip: LatencyHistogram,
    torque_one_way: LatencyHistogram,
    wake_up_error: LatencyHistogram,
    period_jitter: LatencyHistogram,
}

/// Slots of the plant's histograms in its live statistics.
const STATS_ROUND_TRIP: usize = 0;
const STATS_WAKE_UP: usize = 1;
const STATS_JITTER: usize = 2;

/// The plant loop's one recorder, in world `W`.
pub(super) struct PlantRecorder<W: PlantWorld> {
    budgets: Budgets,
    period_ns: u64,
    miss_limit: u32,
    paced: bool,
    counts: PlantTransportReport,
    latencies: Latencies,
    misses: Misses,
    outages: Outages,
    stats: Option<StatsTap>,
    log: W::Log,
    log_error: Option<std::io::Error>,
    started_at: SystemTime,
    /// CLOCK_MONOTONIC of the loop's first state and of this cycle's latest (re)publish [ns]:
    /// where the outages' wall clock starts, and the period jitter's previous publish.
    first_publish_ns: Option<u64>,
    cycle_ns: u64,
    fates: Fates,
    /// The run of samples without a fresh torque at the latest cycle's end.
    silent: u32,
    /// The recording, when asked for.
    tape: Option<W::Tape>,
}

impl<W: PlantWorld> PlantRecorder<W> {
    /// A recorder for a loop at `period_ns` with `budgets`, counting into `counts`.
    pub(super) fn new(
        budgets: Budgets,
        period_ns: u64,
        miss_limit: u32,
        counts: PlantTransportReport,
        stats: Option<StatsTap>,
        log: W::Log,
        tape: Option<W::Tape>,
    ) -> PlantRecorder<W> {
        PlantRecorder {
            budgets,
            period_ns,
            miss_limit,
            paced: counts.mode == crate::settings::Mode::Realtime,
            counts,
            latencies: Latencies {
                round_trip: LatencyHistogram::new("round_trip"),
                torque_one_way: LatencyHistogram::new("torque_one_way"),
                wake_up_error: LatencyHistogram::new("wake_up_error"),
                period_jitter: LatencyHistogram::new("period_jitter"),
            },
            misses: Misses::new(monotonic_ns()),
            outages: Outages::new(),
            stats,
            log,
            log_error: None,
            started_at: SystemTime::now(),
            first_publish_ns: None,
            cycle_ns: 0,
            fates: Fates::new(),
            silent: 0,
            tape,
        }
    }

    /// Hands `event` to every consumer that keeps something of it.
    pub(super) fn record(&mut self, event: PlantEvent<W>) {
        if let Some(tape) = self.tape.as_mut() {
            tape.record(&event);
        }
        let c = &mut self.counts;
        match event {
            PlantEvent::Woke { skipped } => {
                if skipped > 0 {
                    let late = skipped.saturating_mul(self.period_ns);
                    self.misses.record(MissKind::DeadlineSkipped, skipped, skipped, late, None);
                }
            }
            PlantEvent::Published { state, deadline_ns } => self.state_published(state.seq(), state.t_pub_ns(), deadline_ns),
            PlantEvent::Republished { state } => {
                c.republished += 1;
                self.cycle_ns = state.t_pub_ns();
            }
            PlantEvent::Stopped => c.stopped_by_signal = true,
            PlantEvent::TorqueReceived { .. } => c.received += 1,
            PlantEvent::EarlierAnswer { seq } => match self.fates.answered_late(seq) {
                true => c.late_answers_discarded += 1,
                false => c.duplicate_answers += 1,
            },
            PlantEvent::Rejected(why) => c.rejected.record(why),
            PlantEvent::Answered { round_trip_ns, one_way_ns, late } => self.answered(round_trip_ns, one_way_ns, late),
            PlantEvent::NoAnswer { refused: true } => self.fates.settle(Fate::Refused),
            PlantEvent::NoAnswer { refused: false } => self.no_answer(),
            PlantEvent::ControllerLost { t, silent_since_ns, .. } => self.outages.open(t, self.wall_s(silent_since_ns), t, true, 0),
            PlantEvent::ReportsRefused(n) => c.diagnostics_rejected += n,
            PlantEvent::Withheld { .. } => c.states_withheld += 1,
            PlantEvent::FaultRequest { status, .. } => {
                c.fault_requests += 1;
                c.fault_requests_refused += u64::from(status != FAULT_STATUS_OK);
            }
            PlantEvent::Identity { valid, .. } => {
                c.identities_received += 1;
                c.identities_rejected += u64::from(!valid);
            }
            PlantEvent::Diagnostics { valid } => {
                c.diagnostics_received += 1;
                c.diagnostics_rejected += u64::from(!valid);
            }
            // Only the recording keeps the faults' edges; the fault judge keeps their windows.
            PlantEvent::FaultEdge { .. } => {}
            PlantEvent::Stepped { stepped, silent, consecutive, alive, tracking, clock, .. } => {
                self.stepped(&stepped, silent, consecutive, alive, tracking, clock)
            }
        }
    }

    /// State `seq` went out at `t_pub_ns`, for its deadline `deadline_ns` in real time.
    fn state_published(&mut self, seq: u64, t_pub_ns: u64, deadline_ns: Option<u64>) {
        self.counts.published += 1;
        self.fates.published(seq);
        let previous_ns = self.first_publish_ns.map(|_| self.cycle_ns);
        self.first_publish_ns.get_or_insert(t_pub_ns);
        self.cycle_ns = t_pub_ns;
        self.wake_up(t_pub_ns, deadline_ns, previous_ns);
    }

    /// A valid answer to the awaited state came `round_trip_ns` after its state, `one_way_ns`
    /// after its stamp; `late`: found past the budget (the plant's wait overshot its deadline),
    /// applied all the same, and a `torque_late` miss.
    fn answered(&mut self, round_trip_ns: u64, one_way_ns: Option<u64>, late: bool) {
        self.fates.settle(Fate::Answered);
        self.latencies.round_trip.record(round_trip_ns);
        if let Some(ns) = one_way_ns {
            self.latencies.torque_one_way.record(ns);
        }
        if let Some(stats) = self.stats.as_mut() {
            stats.latency(STATS_ROUND_TRIP, round_trip_ns);
        }
        if late {
            self.counts.answered_past_budget += 1;
            let excess = round_trip_ns.saturating_sub(self.budgets.round_trip_ns);
            self.misses.record(MissKind::TorqueLate, 1, round_trip_ns, excess, None);
        }
    }

    /// No answer came within the budget, and none was refused.
    fn no_answer(&mut self) {
        self.counts.late += 1;
        self.fates.settle(Fate::Late);
        // How late it will be is unknown: at least the whole budget went by.
        let budget = self.budgets.round_trip_ns;
        self.misses.record(MissKind::TorqueLate, 1, budget, budget, None);
    }

    /// Wall-clock seconds from the loop's first state to `ns` (CLOCK_MONOTONIC).
    fn wall_s(&self, ns: u64) -> f64 {
        ns.saturating_sub(self.first_publish_ns.unwrap_or(ns)) as f64 / 1e9
    }

    /// The wake-up error of a publish, and its period jitter against the `previous_ns` one (a
    /// paced plant republishes nothing, so that is the previous cycle's).
    fn wake_up(&mut self, t_pub_ns: u64, deadline_ns: Option<u64>, previous_ns: Option<u64>) {
        let Some(deadline) = deadline_ns else { return };
        let l = &mut self.latencies;
        let wake_error = t_pub_ns.saturating_sub(deadline);
        l.wake_up_error.record(wake_error);
        if let Some(stats) = self.stats.as_mut() {
            stats.latency(STATS_WAKE_UP, wake_error);
        }
        if wake_error > self.budgets.wake_ns {
            self.misses.record(MissKind::LateWakeup, 1, wake_error, wake_error - self.budgets.wake_ns, None);
        }
        if let Some(previous) = previous_ns {
            let jitter = t_pub_ns.saturating_sub(previous).abs_diff(self.period_ns);
            l.period_jitter.record(jitter);
            if let Some(stats) = self.stats.as_mut() {
                stats.latency(STATS_JITTER, jitter);
            }
        }
    }

    /// What the plant applied, and whether that opens, continues or ends an outage.
    fn stepped(&mut self, stepped: &SteppedOf<W>, silent: bool, consecutive: u32, alive: Option<bool>, tracking: TrackingStats, clock: StepClock) {
        let c = &mut self.counts;
        c.diagnostics_rejected += stepped.reports_refused;
        c.torques_dropped += u64::from(stepped.torque_dropped);
        if let Some(why) = stepped.refused {
            c.rejected.record(why.into());
        }
        match stepped.actuated.action {
            MissAction::Fresh => {
                c.answered += 1;
                // An outage ends when the fresh torque arrived, not when its state went out: in
                // lockstep a restarted controller may answer a state published before it ran.
                if let Some(answered) = clock.answered_ns {
                    self.outages.fresh(stepped.t, self.wall_s(answered));
                }
            }
            action => {
                if action == MissAction::Zero {
                    c.zeroed += 1;
                } else {
                    c.held += 1;
                }
                // An outage is a silence: a controller that answers, if wrongly, is not silent.
                if let (true, Some(published)) = (silent, clock.published_ns) {
                    self.outages.missed(consecutive, self.miss_limit, stepped.t, self.wall_s(published), alive);
                }
            }
        }
        if let Some(stats) = self.stats.as_mut() {
            stats.tracking(tracking);
        }
    }

    /// Logs a sample that is final (the plant's CSV); the first error is kept for the cycle.
    pub(super) fn log(&mut self, sample: &W::Sample) {
        if self.log_error.is_none() {
            self.log_error = self.log.record(sample).err();
        }
    }

    /// The sample log's first error since the last call.
    pub(super) fn log_error(&mut self) -> Result<(), ProcessError> {
        self.log_error.take().map_or(Ok(()), |e| Err(ProcessError::Io(e)))
    }

    /// Ends a cycle: hands its record to the live statistics with the counters after it;
    /// `silent` is the run of samples without a fresh torque.
    pub(super) fn end_cycle(&mut self, silent: u32) {
        self.silent = silent;
        if let Some(stats) = self.stats.as_mut() {
            stats.end_cycle(self.counts.published, self.misses.classes().counts(), self.outages.count(), silent);
        }
    }

    /// Charges the misses of the cycle that ended, the one of state `seq`.
    pub(super) fn charge(&mut self, seq: u64) {
        self.misses.end_cycle(seq, self.paced);
    }

    /// States published so far.
    pub(super) fn published(&self) -> u64 {
        self.counts.published
    }

    /// The budgets the cycles are measured against.
    pub(super) fn budgets(&self) -> Budgets {
        self.budgets
    }

    /// What the recorder kept of the run after its last cycle `seq`: the counters,
    /// histograms, misses, outages and verdict; writes the histogram log, the miss journal and
    /// the CSV where asked. An output that cannot be written is returned with the rest (the
    /// caller makes it the exit reason unless the run had already failed).
    pub(super) fn finish(
        mut self,
        seq: u64,
        wall_ns: u64,
        hdr_log: &Option<std::path::PathBuf>,
        miss_log: Option<&Path>,
    ) -> Recorded<PlantTransportReport, W::Tape> {
        let mut failed = self.log_error.take().map(ProcessError::Io);
        let l = &self.latencies;
        let mut recorded: Vec<&LatencyHistogram> = vec![&l.round_trip, &l.torque_one_way];
        if self.paced {
            recorded.extend([&l.wake_up_error, &l.period_jitter]);
        }
        if let Err(e) = write_hdr_log(hdr_log, self.started_at, wall_ns, &recorded) {
            failed = failed.or(Some(e));
        }
        let latency: Vec<LatencySummary> = recorded.iter().map(|h| h.summary()).collect();
        self.misses.end_cycle(seq, self.paced);
        // The last cycle's misses are charged only now: the ended snapshot carries them too.
        self.end_cycle(self.silent);
        if let Some(path) = miss_log {
            if let Err(e) = self.misses.write_journal(path, "plant") {
                failed = failed.or(Some(ProcessError::Io(e)));
            }
        }
        if let Err(e) = self.log.finish() {
            failed = failed.or(Some(ProcessError::Io(e)));
        }
        let mut counts = self.counts;
        counts.lost = counts.late.saturating_sub(counts.late_answers_discarded);
        counts.outage_count = self.outages.count();
        counts.outages = self.outages.into_list();
        if let Some(tape) = self.tape.as_mut() {
            tape.journal(self.misses.journal());
        }
        let verdict = verdict(self.budgets, counts.published, self.misses.monitor(), self.misses.classes(), &latency[0], self.paced);
        Recorded {
            counts,
            latency,
            misses: self.misses.report(),
            misses_not_journaled: self.misses.journal_dropped(),
            verdict,
            failed,
            tape: self.tape,
            first_ns: self.first_publish_ns.unwrap_or(0),
        }
    }
}

#[cfg(test)]
#[path = "plant_recorder_tests.rs"]
mod tests;
