//! The controller process's loop. A cycle reads the newest state (wait, supersede, validate),
//! steps the controller's half of the closed loop on it, and writes the torque, then the
//! diagnostics; what happened goes to the loop's [`ControllerRecorder`].

use super::controller_recorder::{ControllerEvent, ControllerRecorder, SentKind, StateFate, StepTiming};
use super::liveness::{await_peer, peer_alive};
use super::loop_start::{start_loop, LoopStart, Margin};
use super::process_error::{loop_exit, ProcessError};
use super::report::ControllerReport;
use super::stats_tap;
use super::world::{CommandOf, ControllerTaping, ProcessControl, StateOf};
use super::Outputs;
use super::{seconds, Flow};
use crate::exit::ExitCause;
use crate::settings::{duration_ns, PlantLoss, Settings};
use attitude_bridge::clock::{monotonic_ns, sleep_until, thread_cpu_ns, SpinCalibration};
use attitude_bridge::rt::RtReport;
use attitude_bridge::signal::stop_requested;
use attitude_bridge::transport::{ControllerEndpoint, Role};
use attitude_bridge::wait::Received;
use attitude_bridge::wait::Wait;
use attitude_closed_loop::Answer;
use attitude_wire::header::{CommandWire, StateWire};
use attitude_wire::samples::{IdentitySample, TORQUE_STATUS_STATE_REJECTED};
use attitude_wire::statistics::ROLE_CONTROLLER;
use attitude_wire::validate::{check_state, PeerClock, StateRejection};
use iceoryx2::prelude::ipc;

/// Busy-wait iterations between two rehearsals of the law.
const REHEARSE_EVERY: u32 = 16;

/// A state taken within this long (or half a period, if shorter) of a look that found no
/// state is the newest there is, so the read does not look behind it (R1). The wait was
/// looking all along: its looks are under a microsecond apart, a rehearsal of the law adds
/// about one. A plant publishes one state a period (paced) or one per answer (lockstep), so
/// two states so close together come only from a plant or link out of step, and the newer is
/// then taken in the next read. A longer gap (a preemption, a stop, a block on the listener)
/// gets the look.
const STILL_LOOKING_NS: u64 = 10_000;

/// What the controller keeps in the cache while it busy-waits for a state: a scratch copy of
/// the law (copied from the real one, whose state is read each time), stepped every
/// [`REHEARSE_EVERY`] spins on the last measurement as the next sample (the last sample itself
/// would be refused as out of order before any of the law ran), and the endpoint's send path,
/// written with the last answer. The real law never sees it.
struct Rehearsal<C: ProcessControl> {
    scratch: C,
    input: C::Input,
    spins: u32,
}

impl<C: ProcessControl> Rehearsal<C> {
    /// One warm-up between two receives, writing `last_answer` (if any) into the loaned chunk.
    fn warm(&mut self, controller: &C, last_answer: Option<&CommandOf<C::Wire>>, endpoint: &mut ControllerEndpoint<ipc::Service, C::Wire>) {
        if let Some(answer) = last_answer {
            endpoint.warm(answer);
        }
        self.spins = self.spins.wrapping_add(1);
        if self.spins % REHEARSE_EVERY == 0 {
            self.scratch.clone_from(controller);
            core::hint::black_box(self.scratch.answer(&self.input));
        }
    }
}

/// A state the wait took, and when it last found none (`None`: its first look found this one).
type Awaited<S> = (S, Option<u64>);

/// Whether newer states may be buffered behind one taken at `arrived_ns` by a wait that last
/// found none at `seen_empty_ns` (`None`: never, its first look found it): unless that was
/// less than [`STILL_LOOKING_NS`], or half the period `period_ns` if shorter, before.
fn may_have_newer(seen_empty_ns: Option<u64>, arrived_ns: u64, period_ns: u64) -> bool {
    let looking_ns = STILL_LOOKING_NS.min(period_ns / 2);
    seen_empty_ns.is_none_or(|seen| arrived_ns.saturating_sub(seen) >= looking_ns)
}

/// The law and what the loop keeps of it between cycles.
struct Law<C: ProcessControl> {
    controller: C,
    /// The controller as it was before its next step, to replay a step that overran.
    before_step: C,
    rehearsal: Option<Rehearsal<C>>,
    /// The compute fault: busy work [ns] in every n-th step (`busy_step`), and steps so far.
    injected: Option<(u64, u64)>,
    steps: u64,
}

impl<C: ProcessControl> Law<C> {
    /// One control step on `input`, with the busy work asked for; whether it was injected.
    fn step(controller: &mut C, input: &C::Input, injected: Option<(u64, u64)>, n: u64) -> (Answer<C::Output, C::Refusal>, bool) {
        let busy = injected.filter(|(_, every)| n % every == 0);
        let start = busy.map(|_| monotonic_ns());
        let answer = controller.answer(input);
        if let (Some((busy_ns, _)), Some(start)) = (busy, start) {
            while monotonic_ns() < start + busy_ns {
                core::hint::spin_loop();
            }
        }
        (answer, busy.is_some())
    }

    /// The CPU time of the last step replayed from the state before it [ns].
    fn replay(&self, input: &C::Input) -> u64 {
        let mut replay = self.before_step.clone();
        let start = thread_cpu_ns();
        core::hint::black_box(Law::step(&mut replay, input, self.injected, self.steps));
        thread_cpu_ns().saturating_sub(start)
    }
}

/// The newest state a cycle read, when it arrived and how many older ones it superseded.
struct Read<S> {
    state: S,
    /// When the wait returned it, or, when it superseded others, when it was taken [ns].
    arrived_ns: u64,
    superseded: u64,
}

/// What the cycle does with a state it read.
enum StateTriage<A> {
    /// Validation refused it: it is answered with zero torque.
    Reject(StateRejection),
    /// A seq not newer than the last: ignored.
    Ignore,
    /// A lockstep plant republished the state it awaits: our answer was lost on the way (a
    /// network between, a stall). It gets the same answer again; the law steps once per state.
    Reanswer(A),
    /// The law steps on it; `restarted`: after starting over for a new plant.
    Step {
        /// Whether the law started over first.
        restarted: bool,
    },
}

/// The controller process's loop running `C`: set up by [`ControllerLoop::new`], run by
/// [`ControllerLoop::cycle`] until [`Flow::Done`], reported by [`ControllerLoop::finish`].
pub struct ControllerLoop<'a, C: ProcessControl> {
    settings: &'a Settings,
    outputs: &'a Outputs,
    law: Law<C>,
    endpoint: ControllerEndpoint<ipc::Service, C::Wire>,
    /// With a hybrid wait: how long before the state is expected polling starts, as given or
    /// calibrated [ns].
    hybrid_margin_ns: u64,
    /// The control period [ns].
    period_ns: u64,
    recorder: ControllerRecorder<C>,
    /// The real-time settings in force on the loop's thread.
    realtime: RtReport,
    /// With a hybrid wait and no margin given: the start-up measurement of the margin.
    calibration: Option<SpinCalibration>,
    /// The last state stepped on (older seqs are out of order; a lockstep plant may republish
    /// it) and the torque answering it.
    last_stepped: Option<StateOf<C::Wire>>,
    last_answer: Option<CommandOf<C::Wire>>,
    /// Who this controller is, and whether the plant still has to be told (before the first
    /// answer to a plant, and again after a new plant started over).
    identity: IdentitySample,
    identity_due: bool,
    /// A plant was found gone and one came: its first usable state starts the law afresh if
    /// its seq is not above the last one stepped on (a new plant whose seq 0 was superseded,
    /// R1 and R4); above it, the lost plant resumed.
    plant_replaced: bool,
    /// A read superseded a new plant's usable seq 0: the newest state it took is that new
    /// plant's, whatever its seq (R4).
    start_superseded: bool,
    /// When the next state is expected [ns].
    expected_ns: u64,
}

impl<'a, C: ProcessControl> ControllerLoop<'a, C> {
    /// Opens the services, waits for the plant, applies the real-time settings and allocates
    /// everything the loop needs.
    pub fn new(settings: &'a Settings, outputs: &'a Outputs) -> Result<Self, ProcessError> {
        let wait = settings.transport.wait;
        let controller = C::new(settings)?;
        let (period_ns, budgets) = (settings.period_ns(), settings.budgets());
        let template = stats_tap::template(ROLE_CONTROLLER, period_ns, &["compute", "state_one_way"]);
        // Measured before the plant publishes: only a hybrid wait spins before its wake-up.
        let margin = Margin { given_ns: settings.transport.hybrid_margin.map(duration_ns), needed: wait == Wait::Hybrid };
        let LoopStart { tape, stats, realtime, margin_ns: hybrid_margin_ns, calibration } =
            start_loop::<C::Tape>(settings, outputs, Role::Controller, template, margin)?;
        // Opened once ready: a plant starts its run when it sees the controller's ports, and a
        // controller still calibrating would miss the run's first states and join it late.
        let endpoint = ControllerEndpoint::<ipc::Service, C::Wire>::open_in(settings.domain(), settings.prefix(), wait.wake_ups())?;
        await_peer(&endpoint, settings, "plant")?;
        let rehearsal =
            settings.transport.warm_path.then(|| Rehearsal { scratch: controller.clone(), input: C::input(&StateOf::<C::Wire>::blank()), spins: 0 });
        let identity = controller.identity();
        Ok(ControllerLoop {
            settings,
            outputs,
            law: Law {
                before_step: controller.clone(),
                controller,
                rehearsal,
                injected: settings.controller_process.busy_step.map(|b| (duration_ns(b.busy), b.every)),
                steps: 0,
            },
            endpoint,
            hybrid_margin_ns,
            period_ns,
            recorder: ControllerRecorder::new(budgets, period_ns, stats, tape),
            realtime,
            calibration,
            last_stepped: None,
            last_answer: None,
            identity,
            identity_due: true,
            plant_replaced: false,
            start_superseded: false,
            expected_ns: monotonic_ns(),
        })
    }

    /// The seq of the last state stepped on.
    fn last_seq(&self) -> Option<u64> {
        self.last_stepped.map(|s| s.seq())
    }

    /// Whether the last state stepped on was paced (a real-time plant's).
    fn last_paced(&self) -> bool {
        self.last_stepped.is_some_and(|s| s.is_paced())
    }

    /// Samples published so far on the torque and diagnostics services (one iceoryx2 loan
    /// each).
    pub fn published(&self) -> u64 {
        self.recorder.published()
    }

    /// One cycle: read the newest state and check it, step the law on it, write the torque and
    /// then the diagnostics. Between the state's arrival and the torque's send there is only
    /// the check and the step: what the cycle counts is recorded after the send.
    pub fn cycle(&mut self) -> Result<Flow, ProcessError> {
        // The previous cycle's misses are charged now, before the wait for this one's state.
        self.recorder.end_cycle(self.last_seq().unwrap_or(0), self.last_paced());
        // The torque's chunk is loaned here, not right after the last send: by now the plant has
        // released the last torque, and iceoryx2 takes it back in this loan rather than in the
        // next send (reading what the plant wrote is a cache miss).
        self.endpoint.loan_ahead()?;
        let Some(read) = self.read()? else {
            return Ok(Flow::Done);
        };
        let (flow, fate) = self.answer(&read);
        self.recorder.record(ControllerEvent::Received { state: read.state, arrived_ns: read.arrived_ns, superseded: read.superseded, fate });
        flow
    }

    /// Answers the state `read`: a zero torque for a rejected one, the last answer again for a
    /// republished one, else the law's step, then the diagnostics and the identity if due.
    /// Returns, besides the flow, what was done with the state.
    fn answer(&mut self, read: &Read<StateOf<C::Wire>>) -> (Result<Flow, ProcessError>, StateFate) {
        let state = &read.state;
        let flow = if state.is_last() { Flow::Done } else { Flow::Continue };
        match self.triage(state, read.arrived_ns) {
            StateTriage::Reject(why) => {
                // Nothing of a rejected state is trusted, not its seq, stamps or flags: it is
                // answered with zero torque, and neither the law nor the loop's timing sees it.
                let zero = CommandOf::<C::Wire>::answer(state, monotonic_ns(), TORQUE_STATUS_STATE_REJECTED, Default::default());
                let sent = self.send(&zero, SentKind::Zero);
                self.recorder.record(ControllerEvent::Rejected(why));
                (sent.map(|()| Flow::Continue), StateFate::Rejected(why))
            }
            StateTriage::Ignore => {
                self.recorder.record(ControllerEvent::OutOfOrder);
                (Ok(Flow::Continue), StateFate::Ignored)
            }
            StateTriage::Reanswer(answer) => {
                let sent = self.send(&answer, SentKind::Again);
                self.recorder.record(ControllerEvent::Reanswered);
                (sent.map(|()| flow), StateFate::Reanswered)
            }
            StateTriage::Step { restarted } => {
                let fate = if restarted { StateFate::Restarted } else { StateFate::Stepped };
                let stepped = self.step_and_write(read).and_then(|()| {
                    if self.identity_due {
                        self.endpoint.publish_identity(&self.identity)?;
                        self.identity_due = false;
                    }
                    Ok(flow)
                });
                (stepped, fate)
            }
        }
    }

    /// Waits for the newest state; older buffered ones are superseded, never answered late one
    /// after the other. A state taken right after a look that found none has nothing behind
    /// it ([`may_have_newer`]): its answer goes out without another receive. `None`: the loop
    /// was asked to stop.
    fn read(&mut self) -> Result<Option<Read<StateOf<C::Wire>>>, ProcessError> {
        let Some((mut state, seen_empty_ns)) = self.await_state()? else {
            return Ok(None);
        };
        let mut arrived_ns = monotonic_ns();
        let mut superseded = 0;
        if may_have_newer(seen_empty_ns, arrived_ns, self.period_ns) {
            while let Some(newer) = self.endpoint.try_receive()? {
                superseded += 1;
                self.start_superseded |= self.starts_over(&state, arrived_ns);
                self.recorder.record(ControllerEvent::Superseded { state, arrived_ns });
                state = newer;
            }
        }
        if superseded > 0 {
            // The newest may have come after the wait returned: it arrived when it was taken.
            arrived_ns = monotonic_ns();
        }
        Ok(Some(Read { state, arrived_ns, superseded }))
    }

    /// Whether `state`, which arrived at `arrived`, is a new plant's first: a usable seq 0 that
    /// is not the state last stepped on again (R3), after other states.
    fn starts_over(&self, state: &StateOf<C::Wire>, arrived: u64) -> bool {
        state.seq() == 0 && self.last_seq().is_some() && !self.stepped_again(state) && self.check(state, arrived).is_ok()
    }

    /// Whether `state` is the state last stepped on again: its seq and its measurement (R3).
    fn stepped_again(&self, state: &StateOf<C::Wire>) -> bool {
        self.last_stepped.is_some_and(|s| s.seq() == state.seq() && s.same_measurement(state))
    }

    /// The wire's checks of a state that arrived at `arrived` (R2).
    fn check(&self, state: &StateOf<C::Wire>, arrived: u64) -> Result<(), StateRejection> {
        check_state(
            state,
            arrived,
            self.period_ns,
            self.settings.controller_process.max_state_age.map(duration_ns),
            self.settings.transport.peer_clock,
        )
    }

    /// What to do with `state`, which arrived at `arrived`: the seq-0 rule (a new plant that
    /// started over) and the re-answer of a republished state are decided here. A republished
    /// state is the same state again: the seq and the measurement (`StateWire::same_measurement`)
    /// of the state last stepped on. A seq 0 that is not that is a new plant, even when the last
    /// state stepped on was a seq 0 too.
    fn triage(&mut self, state: &StateOf<C::Wire>, arrived: u64) -> StateTriage<CommandOf<C::Wire>> {
        let same_clock = self.settings.transport.peer_clock == PeerClock::Same;
        if let Err(why) = self.check(state, arrived) {
            return StateTriage::Reject(why);
        }
        // Anchored on the plant's publish clock, not on our own (late) arrival, so that wake-up
        // errors do not accumulate; a plant on another clock leaves only the arrival.
        let anchor = if same_clock { state.t_pub_ns() } else { arrived };
        self.expected_ns = anchor.saturating_add(self.period_ns);
        let mut restarted = false;
        if let Some(last) = self.last_seq() {
            let again = self.stepped_again(state);
            // After a plant loss, a seq above the last is the same plant resumed (a gateway
            // that came back): the gap rules apply. One not above it is a new plant.
            let replaced = std::mem::take(&mut self.plant_replaced) && state.seq() <= last;
            let behind_its_start = std::mem::take(&mut self.start_superseded);
            if replaced || behind_its_start || (state.seq() == 0 && !again) {
                // A new plant started over: so does the controller, and it tells who it is.
                self.law.controller.restart();
                self.law.before_step.clone_from(&self.law.controller);
                self.recorder.record(ControllerEvent::Restarted { seq: state.seq() });
                self.identity_due = true;
                restarted = true;
            } else if again && !state.is_paced() {
                // The same answer again, echoing this publish and stamped now.
                if let Some(answer) = self.last_answer.filter(|a| a.seq() == state.seq()) {
                    return StateTriage::Reanswer(answer.restamped(state.t_pub_ns(), monotonic_ns()));
                }
                return StateTriage::Ignore;
            } else if state.seq() <= last {
                return StateTriage::Ignore;
            }
        }
        self.last_stepped = Some(*state);
        StateTriage::Step { restarted }
    }

    /// Steps the law on the state `read` and writes its torque, then its diagnostics. Between
    /// the two clock readings around the step only the step runs; whether a step over its
    /// budget was the law's own is decided after the send, by replaying it on the CPU clock
    /// (the step itself reads no CPU time: that is a system call on the way to the send).
    fn step_and_write(&mut self, read: &Read<StateOf<C::Wire>>) -> Result<(), ProcessError> {
        let state = &read.state;
        let input = C::input(state);
        let law = &mut self.law;
        law.steps += 1;
        let step_start = monotonic_ns();
        let (answer, injected) = Law::step(&mut law.controller, &input, law.injected, law.steps);
        let step_end = monotonic_ns();
        let torque = C::command_sample(state, monotonic_ns(), &answer);
        self.send(&torque, SentKind::Answer)?;
        self.last_answer = Some(torque);
        // The bookkeeping of the state waits until its answer is out.
        let wall_ns = step_end - step_start;
        let replay_cpu_ns = self.recorder.over_budget(wall_ns).then(|| self.law.replay(&input));
        self.law.before_step.clone_from(&self.law.controller);
        if let Some(r) = self.law.rehearsal.as_mut() {
            r.input = C::next_input(&input);
        }
        let same_clock = self.settings.transport.peer_clock == PeerClock::Same;
        let output = match &answer {
            Answer::Command(output) => Some(output),
            Answer::Refused(_) | Answer::Diverged => None,
        };
        let facts = output.map(C::facts);
        self.recorder.record(ControllerEvent::Stepped {
            seq: state.seq(),
            timing: StepTiming {
                before_ns: step_start.saturating_sub(read.arrived_ns),
                wall_ns,
                after_ns: torque.t_pub_ns().saturating_sub(step_end),
                replay_cpu_ns,
            },
            one_way_ns: same_clock.then(|| read.arrived_ns.saturating_sub(state.t_pub_ns())),
            paced: state.is_paced(),
            missed: facts.map_or(0, |f| f.missed),
            saturated: facts.is_some_and(|f| f.saturated),
            rejoined: facts.is_some_and(|f| f.rejoined),
            refused: output.is_none(),
            injected,
        });
        if let Some(output) = output {
            let sample = C::diagnostics_sample(state.seq(), monotonic_ns(), output);
            self.endpoint.publish_diagnostics(&sample)?;
            self.recorder.record(ControllerEvent::DiagnosticsSent { last: state.is_last(), sample });
        }
        Ok(())
    }

    /// Sends a torque sample, for the reason `kind`, in the chunk loaned at the cycle's start.
    fn send(&mut self, torque: &CommandOf<C::Wire>, kind: SentKind) -> Result<(), ProcessError> {
        self.endpoint.publish(torque)?;
        self.recorder.record(ControllerEvent::Sent { torque: *torque, kind });
        Ok(())
    }

    /// Waits for the next state; after `silence_periods` without one, checks whether the plant
    /// is gone and then exits or waits for a new one as configured. With the state, when the
    /// wait last found none (`None`: its first look found this one).
    fn await_state(&mut self) -> Result<Option<Awaited<StateOf<C::Wire>>>, ProcessError> {
        let started = monotonic_ns();
        let patience =
            duration_ns(if self.last_seq().is_none() { self.settings.transport.connect_timeout } else { self.settings.transport.peer_timeout });
        let slice = self.settings.transport.silence_periods * self.period_ns;
        let mut waited = 0;
        loop {
            let deadline = started + waited + slice;
            let (law, last_answer) = (&mut self.law, self.last_answer.as_ref());
            let warm = |endpoint: &mut ControllerEndpoint<ipc::Service, C::Wire>| {
                if let Some(r) = law.rehearsal.as_mut() {
                    r.warm(&law.controller, last_answer, endpoint);
                }
            };
            match self.settings.transport.wait.receive(self.hybrid_margin_ns, &mut self.endpoint, self.expected_ns, deadline, warm)? {
                Received::Sample { sample, seen_empty_ns } => return Ok(Some((sample, seen_empty_ns))),
                Received::Stopped => {
                    self.recorder.record(ControllerEvent::Stopped);
                    return Ok(None);
                }
                Received::TimedOut => waited += slice,
            }
            let Some(last_seq) = self.last_seq() else {
                if waited >= patience {
                    let waited_s = seconds(waited);
                    return Err(ProcessError::NoPeer { peer: "plant", prefix: self.settings.prefix().to_string(), waited_s });
                }
                continue;
            };
            if !peer_alive(&self.endpoint) {
                self.recorder.record(ControllerEvent::PlantLost { seq: self.last_seq().unwrap_or(0) });
                match self.settings.controller_process.on_plant_loss {
                    PlantLoss::Exit => {
                        let silent_s = seconds(monotonic_ns() - started);
                        return Err(ProcessError::PeerLost { peer: "plant", last_seq, silent_s });
                    }
                    PlantLoss::Wait => {
                        await_peer(&self.endpoint, self.settings, "plant")?;
                        self.plant_replaced = true;
                        waited = 0;
                    }
                }
            } else if waited >= patience {
                return Err(ProcessError::PeerSilent { peer: "plant", last_seq, silent_s: seconds(waited) });
            }
        }
    }

    /// After the last state: stays until the plant has taken the diagnostics (it leaves once it
    /// has), at most one peer timeout: samples of a publisher that is gone cannot be received.
    pub fn linger(&self) {
        if !self.recorder.ended_with_diagnostics() {
            return;
        }
        let until = monotonic_ns() + duration_ns(self.settings.transport.peer_timeout);
        while self.endpoint.peer_connected() && monotonic_ns() < until && !stop_requested() {
            sleep_until(monotonic_ns() + 200_000);
        }
    }

    /// The report of the cycles that ran, however the run `ended` (`None`: as planned), and
    /// the interval log if asked for.
    pub fn finish(self, ended: Option<ProcessError>) -> ControllerReport {
        let (seq, paced) = (self.last_seq().unwrap_or(0), self.last_paced());
        let record = self.recorder.finish(seq, paced, &self.outputs.hdr_log, self.outputs.miss_log.as_deref());
        let (exit_cause, exit_reason) =
            loop_exit(ended.or(record.failed).as_ref(), record.counts.stopped_by_signal).unwrap_or((ExitCause::Completed, "completed".into()));
        let realtime = serde_json::to_string(&self.realtime).unwrap_or_default();
        let recording = record.tape.map(|tape| tape.finish(&exit_reason, realtime));
        let hybrid = self.settings.transport.wait == Wait::Hybrid;
        ControllerReport {
            exit_cause,
            exit_reason,
            prefix: self.settings.prefix().to_string(),
            hybrid_margin_us: hybrid.then_some(self.hybrid_margin_ns as f64 / 1000.0),
            hybrid_calibration: self.calibration,
            counts: record.counts,
            misses_not_journaled: record.misses_not_journaled,
            torque_limit: self.law.controller.command_limit(),
            realtime: self.realtime,
            latency: record.latency,
            misses: record.misses,
            verdict: record.verdict,
            recording,
        }
    }
}

/// Runs the controller process until the plant's last sample. Fails only when no cycle could
/// run; after the first cycle every ending is the report's exit cause.
pub fn run_controller<C: ProcessControl>(settings: &Settings, outputs: &Outputs) -> Result<ControllerReport, ProcessError> {
    let mut controller = ControllerLoop::<C>::new(settings, outputs)?;
    let ended = loop {
        match controller.cycle() {
            Ok(Flow::Continue) => {}
            Ok(Flow::Done) => {
                controller.linger();
                break None;
            }
            Err(e) => break Some(e),
        }
    };
    Ok(controller.finish(ended))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_state_taken_while_the_wait_was_looking_has_nothing_behind_it() {
        let (arrived, period) = (5_000_000, 1_000_000);
        // Found at the first look: the controller came to a buffer that may hold several.
        assert!(may_have_newer(None, arrived, period));
        // A look found none just before: nothing newer can have come since.
        assert!(!may_have_newer(Some(arrived), arrived, period));
        assert!(!may_have_newer(Some(arrived - STILL_LOOKING_NS + 1), arrived, period));
        // A gap as long as a preemption or a stop: others may have come meanwhile.
        assert!(may_have_newer(Some(arrived - STILL_LOOKING_NS), arrived, period));
        assert!(may_have_newer(Some(0), arrived, period));
        // At 200 kHz a paced plant may publish the next state 5 µs later: half of that counts.
        assert!(!may_have_newer(Some(arrived - 2_499), arrived, 5_000));
        assert!(may_have_newer(Some(arrived - 2_500), arrived, 5_000));
    }
}
