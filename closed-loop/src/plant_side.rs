//! The plant half of the closed loop, for any [`World`]: the clock, the miss policy, the
//! window in which the controller's diagnostics may still come, the state-link delay ring and
//! the run's divergence. The world brings its dynamics, sensors, limits and judge.

use crate::actuation::{MissAction, MissHandler};
use crate::fault_judge::SampleTorque;
use crate::world::{Delivery, FaultEdges, FaultedWorld, Logged, LoopEnd, Timing, World};
use crate::{DivergedBy, DIAGNOSTICS_WINDOW};
use attitude_plant::faults::{ring, FaultSpec, InjectError, MAX_DELAY, MAX_FAULTS};
use std::collections::VecDeque;

/// What the plant side does after a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// The next sample is ready.
    Continue,
    /// Sample N was logged: the run is complete.
    Finished,
    /// The run stopped early: the state or command left bounds, or the controller diverged.
    Diverged,
    /// The run stopped early: the world's truth crashed ([`World::crashed`]).
    Crashed,
}

/// The command the plant applies at one sample and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuated<C> {
    /// The command to apply.
    pub command: C,
    /// The controller's fresh command, the last one held, or zero.
    pub action: MissAction,
}

/// What one [`PlantSide::step`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stepped<C, R> {
    /// The sample stepped, k.
    pub k: u64,
    /// Its time t_k [s].
    pub t: f64,
    /// Why the fresh command's values were not applied, if they were not.
    pub refused: Option<R>,
    /// What was applied over the period, and why.
    pub actuated: Actuated<C>,
    /// Reports that were not taken: their sample was not waiting for diagnostics.
    pub reports_refused: u64,
    /// Whether a link fault dropped the fresh command on its way.
    pub torque_dropped: bool,
    /// The fault windows that began at this sample, and those that ended just before it.
    pub fault_edges: FaultEdges,
    /// Whether the run goes on.
    pub progress: Progress,
}

/// The [`Stepped`] of world `W`.
pub type SteppedOf<W> = Stepped<<W as World>::Command, <W as World>::Refusal>;

/// The miss policy `abort` stopped the run at sample `k`, after `consecutive` misses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Aborted {
    /// Consecutive samples without a fresh command.
    pub consecutive: u32,
    /// The sample at which the run stopped.
    pub k: u64,
}

/// The plant half of the closed loop over world `W`.
#[derive(Debug, Clone)]
pub struct PlantSide<W: World> {
    world: W,
    timing: Timing,
    misses: MissHandler,
    replaced: u64,
    k: u64,
    diverged: Option<(f64, DivergedBy)>,
    crashed: Option<(f64, &'static str)>,
    last_applied: Option<W::Command>,
    pending: VecDeque<W::Sample>,
    settled_before: u64,
    /// What the last [`MAX_DELAY`] samples measured, at their [`ring`] places, for state-link
    /// delays.
    sent: [W::Measurement; MAX_DELAY as usize + 1],
    /// Diagnostics of the current sample that came before its step.
    early: Option<W::Diagnostics>,
    /// The last sample stepped, not judged yet (the newest in `pending`), and how.
    unjudged: Option<(bool, SampleTorque)>,
}

impl<W: World> PlantSide<W> {
    /// A plant side at sample k = 0 for the given configuration.
    pub fn new(config: &W::Config) -> Result<PlantSide<W>, W::Error> {
        let world = W::new(config)?;
        let timing = world.timing();
        let first = world.measure(0, 0.0, None);
        Ok(PlantSide {
            world,
            timing,
            misses: MissHandler::new(timing.on_miss, timing.miss_limit),
            replaced: 0,
            k: 0,
            diverged: None,
            crashed: None,
            last_applied: None,
            pending: VecDeque::with_capacity(DIAGNOSTICS_WINDOW + 1),
            settled_before: 0,
            sent: [first; MAX_DELAY as usize + 1],
            early: None,
            unjudged: None,
        })
    }

    /// The world.
    pub fn world(&self) -> &W {
        &self.world
    }

    /// Does the work of the current sample's step that needs no command ahead of it: a loop
    /// calls it while it waits for the command. The step's result is the same, bit for bit,
    /// whether it was called or not.
    pub fn prepare(&mut self) {
        self.world.prepare(self.k);
    }

    /// The control period dt [s].
    pub fn period(&self) -> f64 {
        self.timing.dt
    }

    /// The control period in whole nanoseconds, the clock of fault windows.
    pub fn period_ns(&self) -> u64 {
        self.timing.period_ns
    }

    /// The current sample index k.
    pub fn index(&self) -> u64 {
        self.k
    }

    /// The index N of the run's last sample.
    pub fn last_index(&self) -> u64 {
        self.timing.intervals
    }

    /// The current sample time t_k = k·dt [s].
    pub fn time(&self) -> f64 {
        self.k as f64 * self.timing.dt
    }

    /// What the controller measures at this sample; under a state-link delay d, what sample
    /// k − d measured (not before sample 0), numbered and timed as this sample.
    pub fn measurement(&self) -> W::Measurement {
        match self.world.state_delay(self.k) {
            Some(d) if self.k > 0 => W::renumber(&self.sent[ring(self.k.saturating_sub(d))], self.k, self.time()),
            _ => self.own_measurement(),
        }
    }

    /// This sample's measurement before any state-link delay.
    fn own_measurement(&self) -> W::Measurement {
        self.world.measure(self.k, self.time(), self.last_applied)
    }

    /// Whether a fault withholds this sample's state from the controller: the controller never
    /// sees it, and the sample has no fresh command. The run's last state is never withheld,
    /// so that the controller learns that the run ended.
    pub fn withheld(&self) -> bool {
        self.k < self.timing.intervals && self.world.withholds_state(self.k)
    }

    /// The world's true state at this sample, whatever the sensors report.
    pub fn truth(&self) -> W::State {
        self.world.truth()
    }

    /// One sample of the plant, in the one order every caller shares: what reached the plant
    /// (`delivery`) is checked against the world's limits, the miss policy chooses what to
    /// apply, sample k is logged and the world stepped over the period; then the controller's
    /// `reported` diagnostics are taken and every sample that is final goes to `sink`. `Err`
    /// when the policy aborts the run (nothing is applied then).
    pub fn step(
        &mut self,
        delivery: Delivery<W::Command>,
        reported: &[(u64, W::Diagnostics)],
        sink: impl FnMut(&W::Sample),
    ) -> Result<SteppedOf<W>, Aborted> {
        let stepped = self.advance(delivery)?;
        let reports_refused = self.take_reports(reported, sink);
        Ok(Stepped { reports_refused, ..stepped })
    }

    /// [`PlantSide::step`] without taking diagnostics (its `reports_refused` is 0): a loop that
    /// has the next state to publish first calls [`PlantSide::take_reports`] after it, before
    /// the next step, and gets the same samples in the same order. A refused answer to a
    /// withheld sample is not counted as refused: that sample had no answer to refuse.
    pub fn advance(&mut self, delivery: Delivery<W::Command>) -> Result<SteppedOf<W>, Aborted> {
        self.judge_stepped();
        let (k, t) = (self.k, self.time());
        let answer_refused = delivery == Delivery::Refused && !self.withheld();
        let fresh = delivery.command();
        // A command the link dropped never reached the plant; a delayed one reaches it later.
        let torque_dropped = fresh.is_some() && self.world.drops_command(k);
        let fresh = self.world.deliver(k, fresh.filter(|_| !torque_dropped));
        let checked = fresh.map(|command| self.world.check(&command));
        let rejected = answer_refused || matches!(checked, Some(Err(_)));
        let action = self.misses.next(matches!(checked, Some(Ok(_))));
        let command = match (action, checked) {
            (MissAction::Fresh, Some(Ok(command))) => command,
            (MissAction::Abort, _) => {
                self.end(true);
                return Err(Aborted { consecutive: self.misses.worst_consecutive(), k });
            }
            (MissAction::Zero, _) => self.world.zero(),
            (MissAction::HoldLast | MissAction::Fresh, _) => self.last_applied.unwrap_or_else(|| self.world.zero()),
        };
        if action != MissAction::Fresh {
            self.replaced += 1;
        }
        let fault_edges = self.world.fault_edges(k);
        let progress = self.apply(&command, SampleTorque { replaced: action != MissAction::Fresh, rejected });
        Ok(Stepped {
            k,
            t,
            refused: checked.and_then(Result::err),
            actuated: Actuated { command, action },
            reports_refused: 0,
            torque_dropped,
            fault_edges,
            progress,
        })
    }

    /// Takes the controller's `reported` diagnostics and hands every sample that is final to
    /// `sink`; returns how many reports were refused (their sample was not waiting for them).
    pub fn take_reports(&mut self, reported: &[(u64, W::Diagnostics)], sink: impl FnMut(&W::Sample)) -> u64 {
        self.judge_stepped();
        let refused = reported.iter().filter(|(k, diagnostics)| !self.report_diagnostics(*k, diagnostics)).count() as u64;
        self.drain(sink);
        refused
    }

    /// The current run of consecutive samples without a fresh command.
    pub fn consecutive_misses(&self) -> u32 {
        self.misses.consecutive()
    }

    /// The longest run of consecutive samples without a fresh command.
    pub fn worst_consecutive_misses(&self) -> u32 {
        self.misses.worst_consecutive()
    }

    /// Logs sample k with the command to apply, then steps the world over [t_k, t_k + dt)
    /// with the command held, unless k = N or the run diverged. [`PlantSide::drain`] follows
    /// each: the samples waiting for diagnostics then stay within the memory reserved up front.
    fn apply(&mut self, command: &W::Command, fate: SampleTorque) -> Progress {
        let t = self.time();
        let sample = self.world.log(self.k, t, command, self.early.take());
        if sample.is_reported() {
            self.settled_before = self.settled_before.max(self.k + 1);
        }
        let applied = self.k < self.timing.intervals;
        self.pending.push_back(sample);
        self.unjudged = Some((applied, fate));
        if self.pending.len() > DIAGNOSTICS_WINDOW {
            // The oldest has waited long enough for its diagnostics: it is final without them.
            self.settled_before = self.settled_before.max(self.pending[0].k() + 1);
        }
        if !self.world.command_bounded(command) {
            return self.diverge(t, DivergedBy::Plant);
        }
        if !applied {
            return Progress::Finished;
        }
        self.sent[ring(self.k)] = self.own_measurement();
        self.prepare();
        let bounded = self.world.step(self.k, t, command);
        self.last_applied = Some(*command);
        self.k += 1;
        if !bounded {
            return self.diverge(self.time(), DivergedBy::Plant);
        }
        if let Some(why) = self.world.crashed() {
            self.crashed = Some((self.time(), why));
            self.end(false);
            return Progress::Crashed;
        }
        Progress::Continue
    }

    /// Judges the last sample stepped, if that is still to do. A step leaves its sample's
    /// judgment for later, so that a loop can publish the next state first; every call that
    /// reads or changes what the judge reads does it first, so the judgments are the same,
    /// bit for bit, whenever it runs.
    pub fn judge_stepped(&mut self) {
        let Some((applied, fate)) = self.unjudged.take() else { return };
        if let Some(sample) = self.pending.back() {
            self.world.judge(sample, applied, fate);
        }
    }

    /// Ends the run at the current sample; `aborted`: by the miss policy.
    fn end(&mut self, aborted: bool) {
        self.judge_stepped();
        self.world.ended(self.k, aborted);
    }

    /// Ends the run as diverged at `t`, found by `by`.
    fn diverge(&mut self, t: f64, by: DivergedBy) -> Progress {
        self.diverged = Some((t, by));
        self.end(false);
        Progress::Diverged
    }

    /// Records what the controller reported for sample `k`; samples before `k` that are still
    /// without diagnostics will not get any (diagnostics arrive in order). Returns false when
    /// sample `k` is not one waiting for its diagnostics.
    fn report_diagnostics(&mut self, k: u64, reported: &W::Diagnostics) -> bool {
        let waiting = self.pending.back().is_some_and(|s| s.k() >= k);
        if k == self.k && !waiting {
            // The current sample's, taken before its step (a loop that takes diagnostics while
            // it waits for the command): it waits for its sample.
            if self.early.is_some() {
                return false;
            }
            self.early = Some(*reported);
            return true;
        }
        let Some(first) = self.pending.front().map(|s| s.k()) else { return false };
        let Some(offset) = k.checked_sub(first).and_then(|o| usize::try_from(o).ok()) else { return false };
        let Some(sample) = self.pending.get_mut(offset) else { return false };
        if sample.is_reported() {
            return false;
        }
        sample.attach(*reported);
        self.settled_before = self.settled_before.max(k.saturating_add(1));
        true
    }

    /// Hands every sample that is final (its diagnostics arrived, or can no longer arrive) to
    /// `sink`, in order, and adds what was reported to the metrics.
    fn drain(&mut self, mut sink: impl FnMut(&W::Sample)) {
        while self.pending.front().is_some_and(|s| s.k() < self.settled_before) {
            if let Some(sample) = self.pending.pop_front() {
                self.world.judge_reported(&sample);
                sink(&sample);
            }
        }
    }

    /// Hands every sample still waiting to `sink` (the run is over: no more diagnostics).
    pub fn drain_all(&mut self, sink: impl FnMut(&W::Sample)) {
        self.judge_stepped();
        self.settled_before = u64::MAX;
        self.drain(sink);
    }

    /// Ends the run as diverged at the current sample, as found by the controller.
    pub fn end_diverged(&mut self) {
        self.diverge(self.time(), DivergedBy::Controller);
    }

    /// The run's summary over the samples logged so far, as completed (or diverged); a caller
    /// that ended it otherwise sets the exit cause.
    pub fn report(&mut self, config: &W::Config) -> W::Summary {
        self.judge_stepped();
        let end = LoopEnd { k: self.k, intervals: self.timing.intervals, replaced: self.replaced, diverged: self.diverged, crashed: self.crashed };
        self.world.summary(config, &end)
    }

    /// The world, for its own operations between cycles (live faults), once the last sample
    /// stepped is judged.
    pub fn world_mut(&mut self) -> &mut W {
        self.judge_stepped();
        &mut self.world
    }
}

/// The live faults of a world that takes them.
impl<W: FaultedWorld> PlantSide<W> {
    /// The faults scheduled now, at their slots.
    pub fn fault_slots(&self) -> &[Option<FaultSpec>; MAX_FAULTS] {
        self.world().fault_slots()
    }

    /// Takes a fault while the run runs, before this sample is applied: a window that starts
    /// before this sample starts at it. Returns the first sample it covers.
    pub fn inject(&mut self, spec: FaultSpec) -> Result<u64, InjectError> {
        let k = self.index();
        self.world_mut().inject(spec, k)
    }

    /// Ends every fault taken live: none covers this sample or a later one.
    pub fn clear_live_faults(&mut self) {
        let k = self.index();
        self.world_mut().end_live_faults(k);
    }
}
