//! The plant process's loop: publish state k (on its deadline in real-time mode), wait for its
//! torque, apply it or the miss policy's choice, integrate one period, take in the
//! controller's diagnostics.

use super::liveness::{await_peer, peer_alive};
use super::options::{period_ns, LoopOptions, Mode, PlantOptions};
use super::outages::Outages;
use super::report::{loop_exit, verdict, PlantReport, PlantTransportReport, ProcessError};
use super::misses::Misses;
use super::stats::{self, StatsTap};
use super::sample_log::SampleLog;
use super::{cpu_percent, enter_realtime, seconds, spin_whole_periods_if_needed, write_hdr_log, Flow};
use crate::closed_loop::{PlantSide, Progress};
use crate::config::SimConfig;
use crate::wire::{reported_axes, state_sample};
use attitude_bridge::clock::{calibrate_spin_margin, monotonic_ns, process_cpu_ns, sleep_until, PeriodicClock};
use attitude_bridge::deadline::{MissAction, MissKind};
use attitude_bridge::latency::{LatencyHistogram, LatencySummary};
use attitude_bridge::rt::RtReport;
use attitude_bridge::signal::stop_requested;
use attitude_bridge::stats::{TrackingStats, ROLE_PLANT, STATS_FLAG_PACED};
use attitude_bridge::transport::PlantEndpoint;
use attitude_bridge::validate::{check_torque, diagnostics_are_valid, PeerClock, TorqueRejection, TorqueRejections};
use attitude_bridge::wait::Received;
use attitude_bridge::wire::{StateSample, STATE_FLAG_LAST, STATE_FLAG_PACED, WIRE_VERSION};
use core::cmp::Ordering;
use iceoryx2::prelude::ipc;
use std::time::SystemTime;

/// How the wait for one torque ended.
enum Answered {
    /// A valid torque in time.
    Torque([f64; 3]),
    /// None within the budget (real time), or the run was stopped while waiting.
    Late,
    /// An answer to this state (or, in lockstep, one with a wrong seq) that failed validation.
    Rejected,
    /// The controller reported that it diverged.
    Diverged,
}

/// The plant process's loop: set up by [`PlantLoop::new`], run by [`PlantLoop::cycle`] until
/// [`Flow::Done`], reported by [`PlantLoop::finish`]. Only `cycle` runs in steady state.
pub struct PlantLoop<'a> {
    config: &'a SimConfig,
    options: &'a LoopOptions,
    plant_options: PlantOptions,
    plant: PlantSide,
    endpoint: PlantEndpoint<ipc::Service>,
    log: SampleLog,
    log_error: Option<std::io::Error>,
    realtime_settings: RtReport,
    period: u64,
    round_trip: LatencyHistogram,
    torque_one_way: LatencyHistogram,
    wake_up_error: LatencyHistogram,
    period_jitter: LatencyHistogram,
    misses: Misses,
    counts: PlantTransportReport,
    outages: Outages,
    clock: PeriodicClock,
    last_publish_ns: Option<u64>,
    last_seq: u64,
    last_reported: Option<u64>,
    started_at: SystemTime,
    started: u64,
    cpu_started: u64,
    stats: Option<StatsTap>,
}

/// Slots of the plant's histograms in its live statistics.
const STATS_ROUND_TRIP: usize = 0;
const STATS_WAKE_UP: usize = 1;
const STATS_JITTER: usize = 2;

impl<'a> PlantLoop<'a> {
    /// Opens the services, waits for the controller, applies the real-time settings and
    /// allocates everything the loop needs.
    pub fn new(config: &'a SimConfig, options: &'a LoopOptions, plant_options: &PlantOptions) -> Result<Self, ProcessError> {
        let plant = PlantSide::new(config).map_err(ProcessError::Config)?;
        let log = SampleLog::open(plant_options, config.intervals() + 1)?;
        let wake_ups = options.wait.wake_ups();
        let endpoint = PlantEndpoint::<ipc::Service>::open_in(&options.domain, &options.prefix, wake_ups)?;
        let period = period_ns(config);
        // Started before the real-time settings, so that its thread keeps the normal ones.
        let mut template = stats::template(ROLE_PLANT, period, &["round_trip", "wake_up_error", "period_jitter"]);
        if plant_options.mode == Mode::Realtime {
            template.flags |= STATS_FLAG_PACED;
        }
        let mut stats = StatsTap::start(&options.domain, &options.prefix, template);
        let mut realtime_settings = enter_realtime(&options.rt);
        // Measured under the settings just applied, on this thread, before the controller is
        // there to wait for us; lockstep has no schedule.
        let calibration = (plant_options.mode == Mode::Realtime && plant_options.spin_margin_ns.is_none())
            .then(|| calibrate_spin_margin(period));
        spin_whole_periods_if_needed(calibration.as_ref(), &mut realtime_settings, "plant");
        if let Some(stats) = stats.as_mut() {
            stats.settings(&realtime_settings);
        }
        await_peer(&endpoint, options, "controller")?;
        let spin_margin_ns = plant_options.spin_margin_ns.or(calibration.map(|c| c.margin_ns)).unwrap_or(0);
        Ok(PlantLoop {
            config,
            options,
            plant_options: plant_options.clone(),
            plant,
            endpoint,
            log,
            log_error: None,
            realtime_settings,
            period,
            round_trip: LatencyHistogram::new("round_trip"),
            torque_one_way: LatencyHistogram::new("torque_one_way"),
            wake_up_error: LatencyHistogram::new("wake_up_error"),
            period_jitter: LatencyHistogram::new("period_jitter"),
            misses: Misses::new(monotonic_ns()),
            counts: PlantTransportReport {
                mode: plant_options.mode,
                prefix: options.prefix.clone(),
                published: 0,
                received: 0,
                answered: 0,
                late: 0,
                late_answers_discarded: 0,
                republished: 0,
                spin_margin_us: spin_margin_ns as f64 / 1000.0,
                spin_calibration: calibration,
                lost: 0,
                held: 0,
                zeroed: 0,
                worst_consecutive_late: 0,
                rejected: TorqueRejections::default(),
                diagnostics_received: 0,
                diagnostics_rejected: 0,
                outages: Vec::new(),
                stopped_by_signal: false,
                wall_time_s: 0.0,
                steps_per_s: 0.0,
                cpu_percent: 0.0,
            },
            outages: Outages::new(),
            clock: PeriodicClock::new(monotonic_ns() + period, period, spin_margin_ns),
            last_publish_ns: None,
            last_seq: 0,
            last_reported: None,
            started_at: SystemTime::now(),
            started: monotonic_ns(),
            cpu_started: process_cpu_ns(),
            stats,
        })
    }

    /// Lockstep: waits for a restarted controller after the previous one died.
    fn await_new_controller(&mut self, k: u64) -> Result<(), ProcessError> {
        let t = self.plant.time();
        self.outages.open(t, t, true);
        match await_peer(&self.endpoint, self.options, "controller") {
            Err(ProcessError::NoPeer { .. }) if stop_requested() => {
                self.counts.stopped_by_signal = true;
                Ok(())
            }
            Err(ProcessError::NoPeer { waited_s, .. }) => Err(ProcessError::PeerLost {
                peer: "controller",
                last_seq: k,
                silent_s: waited_s,
            }),
            other => other,
        }
    }

    /// Publishes one state sample.
    fn publish(&mut self, state: &StateSample) -> Result<(), ProcessError> {
        self.endpoint.send(state)?;
        self.counts.published += 1;
        self.last_seq = state.seq;
        Ok(())
    }

    /// Waits for the torque answering `state`.
    fn await_answer(&mut self, state: &mut StateSample) -> Result<Answered, ProcessError> {
        let budgets = self.options.budgets;
        let realtime = self.plant_options.mode == Mode::Realtime;
        let k = state.seq;
        // Lockstep waits in slices of a few periods and checks on the controller in between.
        let slice = if realtime { budgets.round_trip_ns } else { self.options.silence_periods * self.period };
        let mut waited = 0;
        // The first publish of this state: a republished state keeps its budget and accepts
        // answers echoing any of its publish times.
        let mut first_pub = state.t_pub_ns;
        loop {
            let deadline = first_pub + waited + slice;
            match self.options.wait.receive(&mut self.endpoint, state.t_pub_ns, deadline, |_| {})? {
                Received::Sample(torque) => {
                    let now = monotonic_ns();
                    self.counts.received += 1;
                    // A sample of another version cannot be read, its seq included.
                    if torque.version != WIRE_VERSION {
                        self.counts.rejected.record(TorqueRejection::WrongVersion);
                        if realtime {
                            continue;
                        }
                        return Ok(Answered::Rejected);
                    }
                    // An older seq answers an earlier state: in real time after its budget (late),
                    // in lockstep a second time (a republished state answered twice); either
                    // way this state may still be answered. A newer seq answers no state: in
                    // lockstep, where only this state is outstanding, it is the wrong answer to it.
                    match (torque.seq.cmp(&k), realtime) {
                        (Ordering::Equal, _) => {}
                        (Ordering::Less, true) => {
                            self.counts.late_answers_discarded += 1;
                            continue;
                        }
                        (Ordering::Less, false) => {
                            self.counts.rejected.record(TorqueRejection::SeqPast);
                            continue;
                        }
                        (Ordering::Greater, true) => {
                            self.counts.rejected.record(TorqueRejection::SeqFuture);
                            continue;
                        }
                        (Ordering::Greater, false) => {
                            self.counts.rejected.record(TorqueRejection::SeqFuture);
                            return Ok(Answered::Rejected);
                        }
                    }
                    let echoed = torque.state_t_pub_ns;
                    let published = if (first_pub..=state.t_pub_ns).contains(&echoed) { echoed } else { state.t_pub_ns };
                    let rtt = now - published;
                    self.round_trip.record(rtt);
                    if let Some(stats) = self.stats.as_mut() {
                        stats.latency(STATS_ROUND_TRIP, rtt);
                    }
                    if self.options.peer_clock == PeerClock::Same {
                        self.torque_one_way.record(now.saturating_sub(torque.t_pub_ns));
                    }
                    if realtime && rtt > budgets.round_trip_ns {
                        self.misses.record(MissKind::TorqueLate, 1, rtt, rtt - budgets.round_trip_ns, None);
                    }
                    return Ok(match check_torque(&torque, published, now, self.config.actuation.torque_limit, self.options.peer_clock) {
                        Ok(torque) => Answered::Torque(torque),
                        Err(why) => {
                            self.counts.rejected.record(why);
                            if why == TorqueRejection::ControllerDiverged {
                                Answered::Diverged
                            } else {
                                Answered::Rejected
                            }
                        }
                    });
                }
                Received::TimedOut if realtime => {
                    self.counts.late += 1;
                    // How late it will be is unknown: at least the whole budget went by.
                    self.misses.record(MissKind::TorqueLate, 1, budgets.round_trip_ns, budgets.round_trip_ns, None);
                    return Ok(Answered::Late);
                }
                Received::TimedOut => {
                    waited += slice;
                    if !peer_alive(&self.endpoint) {
                        self.await_new_controller(k)?;
                        if self.counts.stopped_by_signal {
                            return Ok(Answered::Late);
                        }
                        waited = 0;
                        first_pub = monotonic_ns();
                    } else if waited >= self.options.peer_timeout_ns {
                        return Err(ProcessError::PeerSilent {
                            peer: "controller",
                            last_seq: k,
                            silent_s: seconds(waited),
                        });
                    }
                    // A new controller has not seen this state, a stalled one may have lost
                    // it: publish it again (a controller ignores a seq it has already seen).
                    state.t_pub_ns = monotonic_ns();
                    self.endpoint.send(state)?;
                    self.counts.republished += 1;
                }
                Received::Stopped => {
                    self.counts.stopped_by_signal = true;
                    return Ok(Answered::Late);
                }
            }
        }
    }

    /// Takes in the controller's diagnostics received so far and logs the samples that are
    /// final.
    fn take_diagnostics(&mut self) -> Result<(), ProcessError> {
        while let Some(d) = self.endpoint.try_receive_diagnostics()? {
            self.counts.diagnostics_received += 1;
            if diagnostics_are_valid(&d) && self.plant.report_diagnostics(d.seq, &reported_axes(&d)) {
                self.last_reported = Some(d.seq);
            } else {
                self.counts.diagnostics_rejected += 1;
            }
        }
        let (log, error) = (&mut self.log, &mut self.log_error);
        self.plant.drain(|sample| {
            if error.is_none() {
                *error = log.record(sample).err();
            }
        });
        match self.log_error.take() {
            Some(e) => Err(ProcessError::Io(e)),
            None => Ok(()),
        }
    }

    /// State samples published so far.
    pub fn published(&self) -> u64 {
        self.counts.published
    }

    /// Keeps the services up until the controller has read the last state: until its
    /// diagnostics of that state arrived, or it left, at most one peer timeout. A controller
    /// that publishes diagnostics waits for the plant to take them before it leaves.
    pub fn linger(&mut self) -> Result<(), ProcessError> {
        let until = monotonic_ns() + self.options.peer_timeout_ns;
        while self.endpoint.peer_connected() && monotonic_ns() < until && !stop_requested() {
            self.take_diagnostics()?;
            if self.last_reported == Some(self.last_seq) {
                break;
            }
            sleep_until(monotonic_ns() + 200_000);
        }
        self.take_diagnostics()
    }

    /// Tells the controller the run ends early: a last state it answers into the void.
    fn send_end(&mut self) -> Result<(), ProcessError> {
        let mut measurement = self.plant.measurement();
        measurement.k = self.plant.index() + 1;
        let paced = if self.plant_options.mode == Mode::Realtime { STATE_FLAG_PACED } else { 0 };
        let end = state_sample(&measurement, self.period, monotonic_ns(), STATE_FLAG_LAST | paced);
        self.publish(&end)
    }

    /// One cycle: publish state k (on its deadline in real-time mode), wait for its torque,
    /// apply it or the miss policy's choice, integrate one period.
    pub fn cycle(&mut self) -> Result<Flow, ProcessError> {
        let budgets = self.options.budgets;
        let realtime = self.plant_options.mode == Mode::Realtime;
        // The previous cycle's misses are charged now, before the sleep to this one's deadline.
        self.misses.end_cycle(self.last_seq, monotonic_ns(), realtime);
        let deadline = if realtime {
            let (plant, endpoint, period) = (&self.plant, &mut self.endpoint, self.period);
            let warm_path = self.options.warm_path;
            // While the clock spins, the state this cycle will publish is built and written into
            // the loaned chunk, again and again, so that publishing finds it all in the cache.
            let tick = self.clock.tick(|| {
                if warm_path {
                    endpoint.warm(&state_sample(&plant.measurement(), period, monotonic_ns(), 0));
                }
            });
            if tick.skipped > 0 {
                let late = tick.skipped.saturating_mul(self.period);
                self.misses.record(MissKind::DeadlineSkipped, tick.skipped, tick.skipped, late, None);
            }
            Some(tick.deadline_ns)
        } else {
            None
        };
        let measurement = self.plant.measurement();
        let last = if measurement.k == self.plant.last_index() { STATE_FLAG_LAST } else { 0 };
        let flags = last | if realtime { STATE_FLAG_PACED } else { 0 };
        let mut state = state_sample(&measurement, self.period, monotonic_ns(), flags);
        self.publish(&state)?;
        if let Some(deadline) = deadline {
            let wake_error = state.t_pub_ns.saturating_sub(deadline);
            self.wake_up_error.record(wake_error);
            if let Some(stats) = self.stats.as_mut() {
                stats.latency(STATS_WAKE_UP, wake_error);
            }
            if wake_error > budgets.wake_ns {
                self.misses.record(MissKind::LateWakeup, 1, wake_error, wake_error - budgets.wake_ns, None);
            }
            if let Some(previous) = self.last_publish_ns {
                let jitter = (state.t_pub_ns - previous).abs_diff(self.period);
                self.period_jitter.record(jitter);
                if let Some(stats) = self.stats.as_mut() {
                    stats.latency(STATS_JITTER, jitter);
                }
            }
        }
        self.last_publish_ns = Some(state.t_pub_ns);

        // The round-trip budget runs from the publish: a late wake-up is the plant's own miss.
        let answer = self.await_answer(&mut state)?;
        if self.counts.stopped_by_signal {
            self.send_end()?;
            return Ok(Flow::Done);
        }
        let fresh = match answer {
            Answered::Diverged => {
                self.plant.end_diverged();
                self.send_end()?;
                return Ok(Flow::Done);
            }
            Answered::Torque(torque) => Some(torque),
            Answered::Late | Answered::Rejected => None,
        };
        let t = self.plant.time();
        let Some(actuated) = self.plant.actuate(fresh) else {
            return Err(ProcessError::Aborted {
                consecutive: self.plant.worst_consecutive_misses(),
                seq: measurement.k,
            });
        };
        match actuated.action {
            MissAction::Fresh => {
                self.counts.answered += 1;
                self.outages.fresh(t);
            }
            action => {
                if action == MissAction::Zero {
                    self.counts.zeroed += 1;
                } else {
                    self.counts.held += 1;
                }
                // An outage is a silence: a controller that answers, if wrongly, is not silent.
                if matches!(answer, Answered::Late) {
                    let endpoint = &self.endpoint;
                    let limit = self.config.actuation.miss_limit;
                    self.outages.missed(self.plant.consecutive_misses(), limit, t, || peer_alive(endpoint));
                }
            }
        }
        let progress = self.plant.apply(&actuated.torque);
        if let Some(stats) = self.stats.as_mut() {
            let psi = self.plant.reference();
            stats.tracking(TrackingStats {
                t,
                angle: measurement.state.angle,
                setpoint: measurement.setpoint,
                reference: psi.map(|p| p[0]),
                torque: actuated.torque,
                angle_limit: self.config.angle_limit,
                torque_limit: self.config.actuation.torque_limit,
            });
            let silent = self.plant.consecutive_misses();
            stats.end_cycle(self.counts.published, self.misses.classes().counts(), self.outages.count() as u64, silent);
        }
        self.take_diagnostics()?;
        match progress {
            Progress::Continue => Ok(Flow::Continue),
            Progress::Finished => Ok(Flow::Done),
            Progress::Diverged => {
                self.send_end()?;
                Ok(Flow::Done)
            }
        }
    }

    /// The report of the cycles that ran, however the run `ended` (`None`: as planned); writes
    /// the CSV and the interval log if asked for. An output that cannot be written is the exit
    /// reason unless the run had already failed.
    pub fn finish(mut self, ended: Option<ProcessError>) -> PlantReport {
        let wall = monotonic_ns() - self.started;
        if ended.is_some() && self.endpoint.peer_connected() {
            // The controller is told the run ends, so that it ends too; it may be gone already.
            let _ = self.send_end();
        }
        let (log, error) = (&mut self.log, &mut self.log_error);
        self.plant.drain_all(|sample| {
            if error.is_none() {
                *error = log.record(sample).err();
            }
        });
        let mut ended = ended.or_else(|| self.log_error.take().map(ProcessError::Io));
        let counts = &mut self.counts;
        counts.cpu_percent = cpu_percent(process_cpu_ns() - self.cpu_started, wall);
        counts.lost = counts.late.saturating_sub(counts.late_answers_discarded);
        counts.worst_consecutive_late = self.plant.worst_consecutive_misses();
        counts.wall_time_s = seconds(wall);
        counts.steps_per_s = self.plant.index() as f64 / counts.wall_time_s.max(1e-12);
        counts.outages = self.outages.into_list();
        let mut recorded: Vec<&LatencyHistogram> = vec![&self.round_trip, &self.torque_one_way];
        if self.plant_options.mode == Mode::Realtime {
            recorded.extend([&self.wake_up_error, &self.period_jitter]);
        }
        if let Err(e) = write_hdr_log(&self.options.hdr_log, self.started_at, wall, &recorded) {
            ended = ended.or(Some(e));
        }
        let latency: Vec<LatencySummary> = recorded.iter().map(|h| h.summary()).collect();
        let paced = self.plant_options.mode == Mode::Realtime;
        self.misses.end_cycle(self.last_seq, monotonic_ns(), paced);
        if let Some(path) = &self.options.miss_log {
            if let Err(e) = self.misses.write_journal(path, "plant") {
                ended = ended.or(Some(ProcessError::Io(e)));
            }
        }
        let verdict = verdict(self.options.budgets, self.counts.published, self.misses.monitor(), self.misses.classes(), &latency[0], paced);
        if let Err(e) = self.log.finish() {
            ended = ended.or(Some(ProcessError::Io(e)));
        }
        let mut run = self.plant.report(self.config);
        if let Some(exit) = loop_exit(ended.as_ref(), self.counts.stopped_by_signal) {
            (run.exit_cause, run.exit_reason) = exit;
        }
        PlantReport {
            run,
            transport: self.counts,
            realtime: self.realtime_settings,
            latency,
            misses: self.misses.report(),
            misses_not_journaled: self.misses.journal_dropped(),
            verdict,
        }
    }
}

/// Runs the plant process to the end of the run. Fails only when no cycle could run (bad
/// configuration, no controller); after the first cycle every ending is the report's exit cause.
pub fn run_plant(config: &SimConfig, options: &LoopOptions, plant_options: &PlantOptions) -> Result<PlantReport, ProcessError> {
    let mut plant = PlantLoop::new(config, options, plant_options)?;
    let ended = loop {
        match plant.cycle() {
            Ok(Flow::Continue) => {}
            Ok(Flow::Done) => break plant.linger().err(),
            Err(e) => break Some(e),
        }
    };
    Ok(plant.finish(ended))
}
