//! The plant process's loop. A cycle writes state k (on its deadline in real time), reads the
//! torque answering it, and steps the plant's half of the closed loop with it; what happened
//! goes to the loop's [`PlantRecorder`]. How the plant paces and waits is its [`Pacing`].

mod reports;

use super::fault_desk::FaultDesk;
use super::liveness::{await_peer, peer_alive};
use super::loop_start::{start_loop, Margin};
use super::plant_recorder::{PlantEvent, PlantRecorder, StepClock};
use super::process_error::{loop_exit, ProcessError};
use super::report::{ControllerIdentity, PlantReport, PlantTransportReport};
use super::stats_tap;
use super::world::{CommandOf, PlantTaping, PlantWorld, ProcessRun, SampleSink, StateOf};
use super::Outputs;
use super::{cpu_percent, seconds, Flow};
use crate::settings::{duration_ns, Budgets, Mode, Settings};
use attitude_bridge::clock::{monotonic_ns, process_cpu_ns, PeriodicClock};
use attitude_bridge::rt::RtReport;
use attitude_bridge::signal::stop_requested;
use attitude_bridge::transport::{PlantEndpoint, Role};
use attitude_bridge::wait::Received;
use attitude_closed_loop::{Delivery, PlantSide, Progress, SteppedOf};
use attitude_wire::header::{CommandWire, StateWire};
use attitude_wire::samples::{IdentitySample, STATE_FLAG_LAST, STATE_FLAG_PACED};
use attitude_wire::statistics::{ROLE_PLANT, STATS_FLAG_PACED};
use attitude_wire::validate::{check_torque, PeerClock, TorqueRejection};
use core::cmp::Ordering;
use iceoryx2::prelude::ipc;
use reports::Take;

/// How the wait for one command ended.
enum Answered<C> {
    /// A command that passed the wire's checks, in time, and when it came [ns].
    Command(C, u64),
    /// No answer within the budget (real time).
    Late,
    /// An answer to this state (or, in lockstep, one with a wrong seq) that failed validation.
    Rejected,
    /// The controller reported that it diverged.
    Diverged,
    /// SIGINT or SIGTERM asked the loop to stop.
    Stopped,
}

/// What looking after a controller that did not answer in lockstep found.
enum Lookout {
    /// It is alive (silent within the peer timeout): the state went out again.
    Republished,
    /// It was gone and a new controller connected: the state went out to it.
    Replaced,
    /// SIGINT or SIGTERM asked the loop to stop while it waited for a new one.
    Stopped,
}

/// What the wait does with a command sample for the awaited state.
enum TorqueTriage<W: PlantWorld> {
    /// It answers the awaited state.
    Take,
    /// Counted as the event; the state may still be answered.
    Skip(PlantEvent<W>),
    /// Counted as the event; the wait ends without an answer.
    End(PlantEvent<W>),
}

/// How the plant paces its cycles: two policies.
enum Pacing {
    /// Publish, wait for the answer however long it takes (in slices of a few periods, between
    /// which the controller is looked after), integrate, repeat.
    Lockstep,
    /// Publish on each wall-clock deadline of the clock, take what answers within the
    /// round-trip budget, integrate with it or with the miss policy's choice.
    Paced(PeriodicClock),
}

impl Pacing {
    /// The flags of the states this pacing publishes.
    fn flags(&self) -> u32 {
        match self {
            Pacing::Lockstep => 0,
            Pacing::Paced(_) => STATE_FLAG_PACED,
        }
    }

    /// Whether a step's bookkeeping (its judgment and its event) waits until the next state
    /// is out: in lockstep that state waits for nothing else, so it goes first; in real time
    /// it waits for its deadline, and the bookkeeping is done in the slack before it.
    fn settles_after_publish(&self) -> bool {
        matches!(self, Pacing::Lockstep)
    }

    /// How long one wait for an answer lasts before the loop looks again [ns].
    fn slice(&self, settings: &Settings, budgets: &Budgets) -> u64 {
        match self {
            Pacing::Lockstep => duration_ns(settings.transport.lockstep_silence),
            Pacing::Paced(_) => budgets.round_trip_ns,
        }
    }

    /// What a torque sample is to the wait for state `k`. A sample of another version cannot
    /// be read, its seq included. An older seq answers an earlier state: in real time after
    /// its budget (late), in lockstep a second time; either way this state may still be
    /// answered. A newer seq answers no state: in lockstep, where only this state is
    /// outstanding, it is the wrong answer to it.
    fn triage<W: PlantWorld>(&self, torque: &CommandOf<W::Wire>, k: u64) -> TorqueTriage<W> {
        let paced = matches!(self, Pacing::Paced(_));
        if torque.version() != <CommandOf<W::Wire> as CommandWire>::VERSION {
            let event = PlantEvent::Rejected(TorqueRejection::WrongVersion);
            return if paced { TorqueTriage::Skip(event) } else { TorqueTriage::End(event) };
        }
        match (torque.seq().cmp(&k), paced) {
            (Ordering::Equal, _) => TorqueTriage::Take,
            (Ordering::Less, true) => TorqueTriage::Skip(PlantEvent::EarlierAnswer { seq: torque.seq() }),
            (Ordering::Less, false) => TorqueTriage::Skip(PlantEvent::Rejected(TorqueRejection::SeqPast)),
            (Ordering::Greater, true) => TorqueTriage::Skip(PlantEvent::Rejected(TorqueRejection::SeqFuture)),
            (Ordering::Greater, false) => TorqueTriage::End(PlantEvent::Rejected(TorqueRejection::SeqFuture)),
        }
    }
}

/// Diagnostics samples taken in per cycle at most; more wait for the next one.
const REPORTS_PER_CYCLE: usize = 64;

/// The plant process's loop over world `W`: set up by [`PlantLoop::new`], run by
/// [`PlantLoop::cycle`] until [`Flow::Done`], reported by [`PlantLoop::finish`]. Only `cycle`
/// runs in steady state.
pub struct PlantLoop<'a, W: PlantWorld> {
    settings: &'a Settings,
    outputs: &'a Outputs,
    /// The world's configuration, which its summary is written from.
    config: W::Config,
    plant: PlantSide<W>,
    endpoint: PlantEndpoint<ipc::Service, W::Wire>,
    /// The live fault service `<prefix>/faults`: its requests are answered between cycles.
    fault_desk: FaultDesk,
    pacing: Pacing,
    recorder: PlantRecorder<W>,
    /// The controller's diagnostics received this cycle, in room reserved up front.
    reports: Vec<(u64, W::Diagnostics)>,
    realtime_settings: RtReport,
    /// The controller's identity, once it sent one.
    identity: Option<IdentitySample>,
    /// The seq of the last state published, and the newest the controller reported on.
    last_seq: u64,
    last_reported: Option<u64>,
    /// When the loop started [ns], and the process's CPU time then.
    started: (u64, u64),
    /// The last step, until its bookkeeping is done ([`PlantLoop::settle`]).
    unsettled: Option<Unsettled<W>>,
}

/// A step whose judgment and event wait for the next state's publish (lockstep).
struct Unsettled<W: PlantWorld> {
    stepped: SteppedOf<W>,
    fresh: Option<W::Command>,
    silent: bool,
    alive: Option<bool>,
    clock: StepClock,
    /// What the sample measured, which the monitor's view of it shows.
    measurement: W::Measurement,
}

impl<'a, W: PlantWorld> PlantLoop<'a, W> {
    /// Opens the services, waits for the controller, applies the real-time settings and
    /// allocates everything the loop needs.
    pub fn new(settings: &'a Settings, outputs: &'a Outputs) -> Result<Self, ProcessError> {
        let (mode, wait) = (settings.plant_process.mode, settings.transport.wait);
        let config = W::config(settings)?;
        let plant = PlantSide::<W>::new(&config).map_err(|e| ProcessError::Config(e.into()))?;
        let timing = plant.world().timing();
        let log = W::Log::open(outputs.csv.as_ref(), mode, timing.intervals + 1)?;
        let endpoint = PlantEndpoint::<ipc::Service, W::Wire>::open_in(settings.domain(), settings.prefix(), wait.wake_ups())?;
        let fault_desk = FaultDesk::start(settings.domain(), settings.prefix())?;
        let period = settings.period_ns();
        let realtime = mode == Mode::Realtime;
        let mut template = stats_tap::template(ROLE_PLANT, period, &["round_trip", "wake_up_error", "period_jitter"]);
        if realtime {
            template.flags |= STATS_FLAG_PACED;
        }
        // Measured before the controller is there to wait for us; lockstep has no schedule.
        let margin = Margin { given_ns: settings.plant_process.spin_margin.map(duration_ns), needed: realtime };
        let start = start_loop::<W::Tape>(settings, outputs, Role::Plant, template, margin)?;
        await_peer(&endpoint, settings, "controller")?;
        let counts = PlantTransportReport::new(mode, settings.prefix(), start.margin_ns, start.calibration);
        let recorder = PlantRecorder::new(settings.budgets(), period, timing.miss_limit, counts, start.stats, log, start.tape);
        let pacing = match mode {
            Mode::Lockstep => Pacing::Lockstep,
            Mode::Realtime => Pacing::Paced(PeriodicClock::new(monotonic_ns() + period, period, start.margin_ns)),
        };
        Ok(PlantLoop {
            settings,
            outputs,
            config,
            plant,
            endpoint,
            fault_desk,
            pacing,
            recorder,
            reports: Vec::with_capacity(REPORTS_PER_CYCLE),
            realtime_settings: start.realtime,
            identity: None,
            last_seq: 0,
            last_reported: None,
            started: (monotonic_ns(), process_cpu_ns()),
            unsettled: None,
        })
    }

    /// State samples published so far.
    pub fn published(&self) -> u64 {
        self.recorder.published()
    }

    /// With a hybrid wait: how long before the torque is expected polling starts [ns] (the
    /// plant's is never calibrated: unset, it polls from the publish).
    fn hybrid_margin_ns(&self) -> u64 {
        self.settings.transport.hybrid_margin.map_or(0, duration_ns)
    }

    /// One cycle: write state k (on its deadline in real time), read the torque answering it,
    /// step the plant with it or with the miss policy's choice.
    pub fn cycle(&mut self) -> Result<Flow, ProcessError> {
        // The previous cycle's misses are charged now, before the sleep to this one's deadline.
        self.recorder.charge(self.last_seq);
        self.serve_fault_requests();
        let deadline = self.wait_for_deadline();
        let flow = self.exchange(deadline)?;
        if deadline.is_some() && flow == Flow::Continue {
            // Real time: after the step, in the slack before the next deadline, so that the
            // plant is waiting when the next torque comes.
            self.unhurried()?;
        }
        Ok(flow)
    }

    /// Publishes state k (for `deadline`), reads its answer and steps; without a deadline
    /// (lockstep), settles the last step and does [`PlantLoop::unhurried`] while the controller
    /// computes.
    fn exchange(&mut self, deadline: Option<u64>) -> Result<Flow, ProcessError> {
        let measurement = self.plant.measurement();
        if self.plant.withheld() {
            // A fault keeps this state from the controller: nothing to publish or wait for.
            self.settle();
            self.recorder.record(PlantEvent::Withheld { seq: self.plant.index() });
            self.take_reports(Take::Cycle)?;
            let clock = StepClock { published_ns: None, answered_ns: None };
            return self.step(Delivery::Missing, &measurement, false, clock);
        }
        let last = if self.plant.index() == self.plant.last_index() { STATE_FLAG_LAST } else { 0 };
        let mut state = self.publish(&measurement, last, deadline)?;
        if deadline.is_none() {
            self.settle();
            self.unhurried()?;
            if self.settings.transport.warm_path {
                // The loaned chunk's lines, which the controller read when it last held them,
                // are made ours now rather than by the next publish.
                self.endpoint.warm(&state);
            }
        }
        // The round-trip budget runs from the publish: a late wake-up is the plant's own miss.
        let answered = self.read(&mut state)?;
        let mut clock = StepClock { published_ns: Some(state.t_pub_ns()), answered_ns: None };
        let delivery = match answered {
            Answered::Command(command, at_ns) => {
                clock.answered_ns = Some(at_ns);
                Delivery::Command(command)
            }
            Answered::Late => return self.step(Delivery::Missing, &measurement, true, clock),
            Answered::Rejected => return self.step(Delivery::Refused, &measurement, false, clock),
            Answered::Diverged => {
                self.plant.end_diverged();
                return self.send_end().map(|()| Flow::Done);
            }
            Answered::Stopped => return self.send_end().map(|()| Flow::Done),
        };
        self.step(delivery, &measurement, false, clock)
    }

    /// The work no torque waits for: the disturbance of the sample to step next (it depends on
    /// time alone), the diagnostics and samples of the cycles before, and the next state's
    /// chunk loaned. None of it changes what a step computes. The loan comes last: iceoryx2
    /// takes back the chunks the controller released in every loan and every send, and by
    /// now the controller has released the state just published, so the next publish finds
    /// nothing to take back (reading what the controller wrote is a cache miss).
    fn unhurried(&mut self) -> Result<(), ProcessError> {
        self.plant.prepare();
        self.take_reports(Take::Cycle)?;
        Ok(self.endpoint.loan_ahead()?)
    }

    /// Takes what `attitude-rt fault` asked for since the last cycle, before this cycle's sample.
    fn serve_fault_requests(&mut self) {
        let (plant, recorder) = (&mut self.plant, &mut self.recorder);
        self.fault_desk.answer(|request| {
            let at_sample = plant.index();
            let response = W::answer_fault(plant, request);
            recorder.record(PlantEvent::FaultRequest { request: *request, at_sample, status: response.status, first_sample: response.seq });
            response
        });
    }

    /// Real time: sleeps and spins to the next deadline, keeping the state it will publish in
    /// the cache meanwhile; returns the deadline. Lockstep has none.
    fn wait_for_deadline(&mut self) -> Option<u64> {
        let Pacing::Paced(clock) = &mut self.pacing else { return None };
        let (plant, endpoint, warm_path) = (&self.plant, &mut self.endpoint, self.settings.transport.warm_path);
        // While the clock spins, the state this cycle will publish is built and written into
        // the loaned chunk, again and again, so that publishing finds it all in the cache, and
        // so is the queue the torque will come in.
        let tick = clock.tick(|| {
            if warm_path {
                endpoint.warm(&W::state_sample(plant, &plant.measurement(), monotonic_ns(), 0));
                endpoint.warm_receive();
            }
        });
        self.recorder.record(PlantEvent::Woke { skipped: tick.skipped });
        Some(tick.deadline_ns)
    }

    /// Publishes the state of `measurement` with `flags` (and the pacing's), serving `deadline`.
    fn publish(&mut self, measurement: &W::Measurement, flags: u32, deadline: Option<u64>) -> Result<StateOf<W::Wire>, ProcessError> {
        let state = W::state_sample(&self.plant, measurement, monotonic_ns(), flags | self.pacing.flags());
        self.endpoint.publish(&state)?;
        self.last_seq = state.seq();
        self.recorder.record(PlantEvent::Published { state, deadline_ns: deadline });
        Ok(state)
    }

    /// Waits for the torque answering `state`, as the pacing says; a republished state keeps
    /// its first publish's budget and accepts answers echoing any of its publish times.
    fn read(&mut self, state: &mut StateOf<W::Wire>) -> Result<Answered<W::Command>, ProcessError> {
        let slice = self.pacing.slice(self.settings, &self.recorder.budgets());
        let (mut waited, mut first_pub) = (0, state.t_pub_ns());
        // Real time: a wait that saw only refused samples ends refused, not late.
        let mut refused = false;
        loop {
            let torque = match self.settings.transport.wait.receive(
                self.hybrid_margin_ns(),
                &mut self.endpoint,
                state.t_pub_ns(),
                first_pub + waited + slice,
                |_| {},
            )? {
                Received::Sample { sample: torque, .. } => torque,
                Received::Stopped => return Ok(self.stopped()),
                Received::TimedOut if matches!(self.pacing, Pacing::Paced(_)) => {
                    self.recorder.record(PlantEvent::NoAnswer { refused });
                    return Ok(if refused { Answered::Rejected } else { Answered::Late });
                }
                Received::TimedOut => {
                    waited += slice;
                    match self.look_after_controller(state, first_pub, waited)? {
                        Lookout::Stopped => return Ok(self.stopped()),
                        Lookout::Replaced => (waited, first_pub) = (0, state.t_pub_ns()),
                        Lookout::Republished => {}
                    }
                    continue;
                }
            };
            let now = monotonic_ns();
            self.recorder.record(PlantEvent::TorqueReceived { at_ns: now, torque });
            match self.pacing.triage(&torque, state.seq()) {
                TorqueTriage::Take => return Ok(self.answered(&torque, first_pub..=state.t_pub_ns(), now)),
                TorqueTriage::Skip(event) => {
                    refused |= matches!(event, PlantEvent::Rejected(_));
                    self.recorder.record(event);
                }
                TorqueTriage::End(event) => {
                    self.recorder.record(event);
                    return Ok(Answered::Rejected);
                }
            }
        }
    }

    /// The answer to the awaited state, received at `now`, whose state went out at the times
    /// in `published` (its first publish to its last). Only an answer that passed the wire's
    /// checks is timed: a refused one's stamps feed no latency figure and its wait ends
    /// refused, not late.
    fn answered(&mut self, torque: &CommandOf<W::Wire>, published: core::ops::RangeInclusive<u64>, now: u64) -> Answered<W::Command> {
        let echoed = torque.state_t_pub_ns();
        let answered_pub = if published.contains(&echoed) { echoed } else { *published.end() };
        let same_clock = self.settings.transport.peer_clock == PeerClock::Same;
        match check_torque(torque, answered_pub, now, self.settings.transport.peer_clock) {
            // The world refuses the command's values in the step (`non_finite`, `over_limit`).
            Ok(command) if self.plant.world().check(&command).is_err() => {
                self.recorder.record(PlantEvent::NoAnswer { refused: true });
                Answered::Command(command, now)
            }
            Ok(command) => {
                let round_trip_ns = now - answered_pub;
                let one_way_ns = same_clock.then(|| now.saturating_sub(torque.t_pub_ns()));
                // Found after its deadline (a wake-up that overshot it): applied, the freshest
                // torque there is, and counted a miss of the budget.
                let late = matches!(self.pacing, Pacing::Paced(_)) && round_trip_ns > self.recorder.budgets().round_trip_ns;
                self.recorder.record(PlantEvent::Answered { round_trip_ns, one_way_ns, late });
                Answered::Command(command, now)
            }
            Err(why) => {
                self.recorder.record(PlantEvent::Rejected(why));
                self.recorder.record(PlantEvent::NoAnswer { refused: true });
                if why == TorqueRejection::ControllerDiverged {
                    Answered::Diverged
                } else {
                    Answered::Rejected
                }
            }
        }
    }

    /// Lockstep, `waited` after `first_pub` (the awaited state's first publish, where a lost
    /// controller's silence starts) without an answer: a dead controller is waited for until a
    /// new one connects, a silent one fails the run after the peer timeout. Either way the state
    /// goes out again: a new controller has not seen it, a stalled one may have lost it (a
    /// controller ignores a seq it has already seen).
    fn look_after_controller(&mut self, state: &mut StateOf<W::Wire>, first_pub: u64, waited: u64) -> Result<Lookout, ProcessError> {
        let mut found = Lookout::Republished;
        if !peer_alive(&self.endpoint) {
            let t = self.plant.time();
            self.recorder.record(PlantEvent::ControllerLost { t, seq: state.seq(), silent_since_ns: first_pub });
            match await_peer(&self.endpoint, self.settings, "controller") {
                Err(ProcessError::NoPeer { .. }) if stop_requested() => return Ok(Lookout::Stopped),
                Err(ProcessError::NoPeer { waited_s, .. }) => {
                    return Err(ProcessError::PeerLost { peer: "controller", last_seq: state.seq(), silent_s: waited_s })
                }
                other => other?,
            }
            found = Lookout::Replaced;
        } else if waited >= duration_ns(self.settings.transport.peer_timeout) {
            return Err(ProcessError::PeerSilent { peer: "controller", last_seq: state.seq(), silent_s: seconds(waited) });
        }
        state.set_t_pub_ns(monotonic_ns());
        self.endpoint.send(state)?;
        self.recorder.record(PlantEvent::Republished { state: *state });
        Ok(found)
    }

    /// Records a stop on request.
    fn stopped(&mut self) -> Answered<W::Command> {
        self.recorder.record(PlantEvent::Stopped);
        Answered::Stopped
    }

    /// Steps the plant with what was delivered (or the miss policy's choice); `silent`: no
    /// answer came at all. The diagnostics are taken between two steps
    /// ([`PlantLoop::take_reports`]); the step is settled now, or in lockstep after the next
    /// state's publish.
    fn step(&mut self, delivery: Delivery<W::Command>, measurement: &W::Measurement, silent: bool, clock: StepClock) -> Result<Flow, ProcessError> {
        let fresh = delivery.command();
        let stepped = self.plant.advance(delivery).map_err(|a| ProcessError::Aborted { consecutive: a.consecutive, seq: a.k })?;
        // A silent controller is looked for at `miss_limit` silent samples, and every
        // `miss_limit` more (the look reads iceoryx2's node list: never in a steady cycle).
        let limit = self.plant.world().timing().miss_limit.max(1);
        let alive = (silent && self.plant.consecutive_misses() % limit == 0).then(|| peer_alive(&self.endpoint));
        for (slot, started) in stepped.fault_edges.iter() {
            if let Some(spec) = W::fault_spec(&self.plant, slot) {
                self.recorder.record(PlantEvent::FaultEdge { k: stepped.k, slot, started, spec });
            }
        }
        self.unsettled = Some(Unsettled { stepped, fresh, silent, alive, clock, measurement: *measurement });
        let goes_on = stepped.progress == Progress::Continue;
        if !goes_on || !self.pacing.settles_after_publish() {
            self.settle();
        }
        match stepped.progress {
            Progress::Continue => Ok(Flow::Continue),
            Progress::Finished => Ok(Flow::Done),
            Progress::Diverged | Progress::Crashed => self.send_end().map(|()| Flow::Done),
        }
    }

    /// The last step's bookkeeping, if it is still to do: the plant judges its sample, the
    /// recorder gets its event and ends its cycle. Nothing of it changes the next state.
    fn settle(&mut self) {
        self.plant.judge_stepped();
        let Some(Unsettled { stepped, fresh, silent, alive, clock, measurement }) = self.unsettled.take() else { return };
        let consecutive = self.plant.consecutive_misses();
        let tracking = W::tracking(&self.plant, stepped.t, &measurement, &stepped.actuated.command);
        self.recorder.record(PlantEvent::Stepped { stepped, fresh, silent, consecutive, alive, tracking, clock });
        self.recorder.end_cycle(consecutive);
    }

    /// Tells the controller the run ends early: a last state it answers into the void.
    fn send_end(&mut self) -> Result<(), ProcessError> {
        // Numbered after the last sample that ran, at its time.
        let measurement = W::renumber(&self.plant.measurement(), self.plant.index() + 1, self.plant.time());
        self.publish(&measurement, STATE_FLAG_LAST, None).map(drop)
    }

    /// The report of the cycles that ran, however the run `ended` (`None`: as planned); writes
    /// the CSV, the interval log and the miss journal if asked for. An output that cannot be
    /// written is the exit reason unless the run had already failed.
    pub fn finish(mut self, ended: Option<ProcessError>) -> PlantReport<W::Run> {
        let wall = monotonic_ns() - self.started.0;
        self.settle();
        if ended.is_some() && self.endpoint.peer_connected() {
            // The controller is told the run ends, so that it ends too; it may be gone already.
            let _ = self.send_end();
        }
        let recorder = &mut self.recorder;
        self.plant.drain_all(|sample| recorder.log(sample));
        let record = self.recorder.finish(self.last_seq, wall, &self.outputs.hdr_log, self.outputs.miss_log.as_deref());
        let ended = ended.or(record.failed);
        let mut counts = record.counts;
        counts.cpu_percent = cpu_percent(process_cpu_ns() - self.started.1, wall);
        counts.worst_consecutive_misses = self.plant.worst_consecutive_misses();
        counts.wall_time_s = seconds(wall);
        counts.steps_per_s = self.plant.index() as f64 / counts.wall_time_s.max(1e-12);
        let mut run = W::run(self.plant.report(&self.config));
        if let Some((cause, reason)) = loop_exit(ended.as_ref(), counts.stopped_by_signal) {
            run.set_exit(cause, reason);
        }
        let controller_identity = self.identity.map(|identity| {
            let [name, law, software, summary] = identity.texts();
            ControllerIdentity { name, law, software, summary }
        });
        run.judged_law(controller_identity.as_ref().map_or_else(|| "unknown".to_string(), |id| id.law.clone()));
        let realtime = serde_json::to_string(&self.realtime_settings).unwrap_or_default();
        let recording = record.tape.map(|tape| tape.finish(run.exit_reason(), realtime, &counts.outages, record.first_ns));
        PlantReport {
            run,
            controller_identity,
            transport: counts,
            realtime: self.realtime_settings,
            latency: record.latency,
            misses: record.misses,
            misses_not_journaled: record.misses_not_journaled,
            verdict: record.verdict,
            recording,
        }
    }
}

/// Runs the plant process to the end of the run. Fails only when no cycle could run (bad
/// configuration, no controller); after the first cycle every ending is the report's exit cause.
pub fn run_plant<W: PlantWorld>(settings: &Settings, outputs: &Outputs) -> Result<PlantReport<W::Run>, ProcessError> {
    let mut plant = PlantLoop::<W>::new(settings, outputs)?;
    let ended = loop {
        match plant.cycle() {
            Ok(Flow::Continue) => {}
            Ok(Flow::Done) => break plant.linger().err(),
            Err(e) => break Some(e),
        }
    };
    Ok(plant.finish(ended))
}
