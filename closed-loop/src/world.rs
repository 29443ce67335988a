//! The seam between the closed loop and a world: what a simulated airframe gives
//! [`PlantSide`](crate::PlantSide) (its truth, the measurement it publishes, the command it
//! takes, its step and its judge) and what a controller of it gives
//! [`simulate_world`](crate::simulate_world).
//!
//! The closed loop owns what every world shares: the clock, the miss policy, the window in
//! which the controller's diagnostics may still come, the state-link delay ring and the
//! divergence of the run. A world owns its dynamics, sensors, actuator limits, fault windows
//! and metrics. The paper's 3-axis airframe is [`PaperWorld`](crate::paper::PaperWorld).

use crate::actuation::MissPolicy;
use crate::fault_judge::SampleTorque;
use attitude_plant::faults::{FaultSpec, Faults, InjectError, MAX_FAULTS};
use core::fmt::Debug;

/// The timing and miss policy of one run of a world, fixed when it starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// The control period dt [s].
    pub dt: f64,
    /// The control period in whole nanoseconds, the clock of fault windows.
    pub period_ns: u64,
    /// The index N of the run's last sample.
    pub intervals: u64,
    /// What replaces a missing or refused command.
    pub on_miss: MissPolicy,
    /// Consecutive misses the policy tolerates.
    pub miss_limit: u32,
}

/// How the closed loop's part of a run ended, for the world's summary.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopEnd {
    /// The sample the run stopped at.
    pub k: u64,
    /// The index N of the run's last sample.
    pub intervals: u64,
    /// Samples at which the miss policy's command replaced a fresh one.
    pub replaced: u64,
    /// When the run diverged [s], and who found it.
    pub diverged: Option<(f64, crate::DivergedBy)>,
    /// When the world's truth crashed [s], and why ([`World::crashed`]).
    pub crashed: Option<(f64, &'static str)>,
}

/// What a world's judge logs of one sample: its index and, once they came, the controller's
/// diagnostics of it.
pub trait Logged {
    /// What the controller reports of a sample.
    type Diagnostics;
    /// The sample's index k.
    fn k(&self) -> u64;
    /// Whether the controller's diagnostics of it came.
    fn is_reported(&self) -> bool;
    /// Attaches the controller's diagnostics.
    fn attach(&mut self, diagnostics: Self::Diagnostics);
}

/// A simulated world the closed loop runs: the paper's 3-axis airframe, or a test's double
/// integrator. Every method is pure of I/O and, after [`World::new`], allocates nothing.
pub trait World: Sized {
    /// Everything a run of this world is configured with.
    type Config;
    /// Why a configuration cannot be run.
    type Error;
    /// The world's true state at a sample.
    type State: Copy + Debug + PartialEq;
    /// What the world publishes to the controller at a sample.
    type Measurement: Copy + Debug + PartialEq;
    /// What the world takes over one period (body torques, rotor speeds).
    type Command: Copy + Debug + PartialEq;
    /// Why the world refused a command's values.
    type Refusal: Copy + Debug + PartialEq;
    /// What the controller reports of a sample besides its command.
    type Diagnostics: Copy + Debug + PartialEq;
    /// What the judge logs of a sample.
    type Sample: Logged<Diagnostics = Self::Diagnostics> + Clone + Debug;
    /// The run's summary.
    type Summary;

    /// The world at sample 0.
    fn new(config: &Self::Config) -> Result<Self, Self::Error>;
    /// The run's timing and miss policy.
    fn timing(&self) -> Timing;
    /// The true state now.
    fn truth(&self) -> Self::State;
    /// What the controller measures at sample `k` (time `t`), with `applied` the command held
    /// over the period before.
    fn measure(&self, k: u64, t: f64, applied: Option<Self::Command>) -> Self::Measurement;
    /// `m` numbered and timed as sample `k` at `t`: an older measurement sent under a later
    /// sample's number.
    fn renumber(m: &Self::Measurement, k: u64, t: f64) -> Self::Measurement;
    /// Work for sample `k`'s step that needs no command, done ahead while the command is
    /// awaited; the step's result is the same, bit for bit, whether it was called or not.
    fn prepare(&mut self, k: u64);
    /// Checks a command's values, however it arrived.
    fn check(&self, command: &Self::Command) -> Result<Self::Command, Self::Refusal>;
    /// The command applied when the miss policy says zero.
    fn zero(&self) -> Self::Command;
    /// Whether a command applied stays within the run's divergence limit.
    fn command_bounded(&self, command: &Self::Command) -> bool;
    /// What the judge logs of sample `k` at `t` with `command` applied from it on.
    fn log(&self, k: u64, t: f64, command: &Self::Command, diagnostics: Option<Self::Diagnostics>) -> Self::Sample;
    /// Adds a logged sample's truth to the metrics; `applied`: its command is held over a
    /// period (every sample but the last). It reads the sample, the fault schedule and what
    /// the world was configured with, never its state, so it may run after the sample's step
    /// ([`crate::PlantSide::judge_stepped`]).
    fn judge(&mut self, sample: &Self::Sample, applied: bool, fate: SampleTorque);
    /// Adds what the controller reported of a final sample to the metrics.
    fn judge_reported(&mut self, sample: &Self::Sample);
    /// Integrates sample `k`'s period from `t` with `command` held; false when the state left
    /// the divergence limit.
    fn step(&mut self, k: u64, t: f64, command: &Self::Command) -> bool;
    /// The run ended at sample `k`: diverged, or `aborted` by the miss policy.
    fn ended(&mut self, k: u64, aborted: bool);
    /// The run's summary.
    fn summary(&self, config: &Self::Config, end: &LoopEnd) -> Self::Summary;

    /// Why the truth has crashed (it hit the ground, it turned over), which ends the run; a
    /// world that cannot crash never does.
    fn crashed(&self) -> Option<&'static str> {
        None
    }
    /// The schedule of `attitude_plant::faults`, if the world takes its faults: the defaults
    /// below read the link faults and the windows' edges from it.
    fn schedule(&self) -> Option<&Faults<Self::Command>> {
        None
    }
    /// [`World::schedule`], which keeps the commands a delay holds back.
    fn schedule_mut(&mut self) -> Option<&mut Faults<Self::Command>> {
        None
    }
    /// Whether a fault withholds sample `k`'s state from the controller.
    fn withholds_state(&self, k: u64) -> bool {
        self.schedule().is_some_and(|f| f.withholds_state(k))
    }
    /// The whole periods a state-link fault delays sample `k`'s state by.
    fn state_delay(&self, k: u64) -> Option<u64> {
        self.schedule().and_then(|f| f.state_delay(k))
    }
    /// Whether a fault drops sample `k`'s fresh command on its way.
    fn drops_command(&self, k: u64) -> bool {
        self.schedule().is_some_and(|f| f.drops_torque(k))
    }
    /// The command that reaches the world at sample `k` when `fresh` was sent.
    fn deliver(&mut self, k: u64, fresh: Option<Self::Command>) -> Option<Self::Command> {
        match self.schedule_mut() {
            Some(faults) => faults.deliver(k, fresh),
            None => fresh,
        }
    }
    /// The fault windows that begin or end at sample `k`.
    fn fault_edges(&self, k: u64) -> FaultEdges {
        self.schedule().map_or_else(FaultEdges::default, |f| FaultEdges::of(f.slots(), k, f.period_ns()))
    }
}

/// What a controller answers to a measurement: its output (the command and what it reports),
/// a refusal, or its divergence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Answer<O, E> {
    /// The law's output: the command to apply, with its diagnostics.
    Command(O),
    /// The input was refused (invalid or out of order); nothing of it reached the law.
    Refused(E),
    /// The law could not stay finite, or its own state left the divergence limit: it stops.
    Diverged,
}

/// A controller of world `W`, run in this process by [`simulate_world`](crate::simulate_world).
pub trait Control<W: World> {
    /// What one step outputs besides its refusals.
    type Output: Copy + Debug;
    /// Why it refused an input.
    type Refusal: Copy + Debug;
    /// One control step on the measurement `m`.
    fn control(&mut self, m: &W::Measurement) -> Answer<Self::Output, Self::Refusal>;
    /// The command an output sends the world and the diagnostics it reports.
    fn command(output: &Self::Output) -> (W::Command, W::Diagnostics);
}

/// What reached the plant for one sample: the controller's command, an answer refused before
/// the step (by the wire's checks or by the controller), or nothing (none came in time, or the
/// state was withheld).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Delivery<C> {
    /// A command that passed the wire's checks.
    Command(C),
    /// The answer was refused.
    Refused,
    /// No answer.
    Missing,
}

impl<C: Copy> Delivery<C> {
    /// The command, if one came.
    pub fn command(&self) -> Option<C> {
        match self {
            Delivery::Command(c) => Some(*c),
            Delivery::Refused | Delivery::Missing => None,
        }
    }
}

impl<C> From<Option<C>> for Delivery<C> {
    /// A command, or none.
    fn from(fresh: Option<C>) -> Delivery<C> {
        fresh.map_or(Delivery::Missing, Delivery::Command)
    }
}

/// Fault windows that begin or end at a sample: one bit per slot of the schedule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FaultEdges {
    /// Slots whose window covers this sample and did not cover the one before.
    pub started: u16,
    /// Slots whose window covered the sample before and does not cover this one.
    pub ended: u16,
}

impl FaultEdges {
    /// The edges at sample `k` of the schedule `slots` at `period_ns`.
    pub fn of(slots: &[Option<FaultSpec>; MAX_FAULTS], k: u64, period_ns: u64) -> FaultEdges {
        let mut edges = FaultEdges::default();
        for (i, spec) in slots.iter().enumerate() {
            let Some(spec) = spec else { continue };
            let (now, before) = (spec.covers(k, period_ns), k > 0 && spec.covers(k - 1, period_ns));
            edges.started |= u16::from(now && !before) << i;
            edges.ended |= u16::from(before && !now) << i;
        }
        edges
    }

    /// Every edge as (slot, whether the window began).
    pub fn iter(self) -> impl Iterator<Item = (usize, bool)> {
        (0..u16::BITS as usize).flat_map(move |i| {
            [(self.started >> i & 1 == 1).then_some((i, true)), (self.ended >> i & 1 == 1).then_some((i, false))].into_iter().flatten()
        })
    }
}

/// A world that takes faults of the schedule (`attitude_plant::faults`), scheduled and live.
pub trait FaultedWorld: World {
    /// The faults scheduled now, at their slots.
    fn fault_slots(&self) -> &[Option<FaultSpec>; MAX_FAULTS];
    /// Takes `spec` while the run is at sample `k` (not yet applied); returns the first sample
    /// it covers.
    fn inject(&mut self, spec: FaultSpec, k: u64) -> Result<u64, InjectError>;
    /// Ends every fault taken live at sample `k`.
    fn end_live_faults(&mut self, k: u64);
}
