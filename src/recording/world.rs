//! What a world records on the channels that carry its own samples (state, command, step,
//! diagnostics): the message types the recording is written against. The other channels
//! (faults, events, misses, outages, identity, statistics) are every world's. The paper's
//! world records [`PaperMessages`], the quadrotor's [`QuadrotorMessages`].

use super::msgs::{CommandMsgOf, DiagnosticsMsg, RecordMessage, RefusalCode, StateMsg, StateMsgOf, StepMsg, StepMsgOf, TorqueMsg};
use super::quadrotor_msgs::{FlightDiagnosticsMsg, QuadrotorStateMsg, RotorStepMsg, RotorsMsg};
use attitude_closed_loop::Stepped;
use attitude_wire::header::{CommandWire, StateWire, WireSet};
use attitude_wire::quadrotor::{FlightDiagnosticsSample, QuadrotorWire};
use attitude_wire::samples::{DiagnosticsSample, PaperWire};
use core::fmt::Debug;
use serde::Serialize;

/// A message of a world channel: its schema and CDR form ([`RecordMessage`]) and its times.
pub trait Recordable: RecordMessage + Debug + Copy + Send + 'static {
    /// When it was seen (CLOCK_MONOTONIC) and its simulation time at a period of
    /// `period_ns`, [ns].
    fn times(&self, period_ns: u64) -> (u64, u64);
}

/// A state message: a wire state and what was done with it.
pub trait StateRecord: Recordable {
    /// The wire sample it carries.
    type Sample: StateWire + Serialize;
    /// The message of `state`, seen at `seen_ns`, with what was done with it.
    fn record(state: &Self::Sample, event: u8, reason: u8, superseded: u64, seen_ns: u64) -> Self;
    /// What was done with it (a `state_event` code).
    fn event(&self) -> u8;
    /// When it was published or taken [ns].
    fn seen_ns(&self) -> u64;
    /// The sample.
    fn sample(&self) -> &Self::Sample;
}

impl<S: StateWire + Serialize> StateRecord for StateMsgOf<S>
where
    StateMsgOf<S>: Recordable,
{
    type Sample = S;
    fn record(state: &S, event: u8, reason: u8, superseded: u64, seen_ns: u64) -> Self {
        StateMsgOf::new(state, event, reason, superseded, seen_ns)
    }
    fn event(&self) -> u8 {
        self.event
    }
    fn seen_ns(&self) -> u64 {
        self.seen_ns
    }
    fn sample(&self) -> &S {
        &self.sample
    }
}

/// A command message: a wire command and what became of it.
pub trait CommandRecord: Recordable {
    /// The wire sample it carries.
    type Sample: CommandWire + Serialize;
    /// The message of `command`, seen at `seen_ns`, answering a state of a loop at `period_ns`.
    fn record(command: &Self::Sample, event: u8, reason: u8, seen_ns: u64, period_ns: u64) -> Self;
    /// What became of it (a `torque_event` code).
    fn event(&self) -> u8;
    /// When it was sent or taken [ns].
    fn seen_ns(&self) -> u64;
    /// The sample.
    fn sample(&self) -> &Self::Sample;
}

impl<S: CommandWire + Serialize> CommandRecord for CommandMsgOf<S>
where
    CommandMsgOf<S>: Recordable,
{
    type Sample = S;
    fn record(command: &S, event: u8, reason: u8, seen_ns: u64, period_ns: u64) -> Self {
        CommandMsgOf::new(command, event, reason, seen_ns, period_ns)
    }
    fn event(&self) -> u8 {
        self.event
    }
    fn seen_ns(&self) -> u64 {
        self.seen_ns
    }
    fn sample(&self) -> &S {
        &self.sample
    }
}

/// A plant step's message, of a world that applies `Command`.
pub trait StepRecord: Recordable {
    /// What the world applies.
    type Command: Copy + Default + bytemuck::Pod + Debug;
    /// The message of a plant step given `fresh`, seen at `seen_ns`.
    fn record<R: RefusalCode>(
        stepped: &Stepped<Self::Command, R>,
        fresh: Option<Self::Command>,
        silent: bool,
        consecutive: u32,
        seen_ns: u64,
    ) -> Self;
    /// Its sample k.
    fn k(&self) -> u64;
    /// The fresh command it was given, if any.
    fn fresh(&self) -> Option<Self::Command>;
    /// Whether an answer came for it and was refused.
    fn answer_refused(&self) -> bool;
    /// What it applied.
    fn applied(&self) -> Self::Command;
    /// Whether `replayed` is what it applied, bit for bit.
    fn applied_bits_equal(&self, replayed: &Self::Command) -> bool {
        bytemuck::bytes_of(&self.applied()) == bytemuck::bytes_of(replayed)
    }
}

impl<C: Copy + Default + bytemuck::Pod + Debug + Send + 'static> StepRecord for StepMsgOf<C>
where
    StepMsgOf<C>: Recordable,
{
    type Command = C;
    fn record<R: RefusalCode>(stepped: &Stepped<C, R>, fresh: Option<C>, silent: bool, consecutive: u32, seen_ns: u64) -> Self {
        StepMsgOf::new(stepped, fresh, silent, consecutive, seen_ns)
    }
    fn k(&self) -> u64 {
        self.k
    }
    fn fresh(&self) -> Option<C> {
        self.has_fresh.then_some(self.fresh)
    }
    fn answer_refused(&self) -> bool {
        StepMsgOf::answer_refused(self)
    }
    fn applied(&self) -> C {
        self.applied
    }
}

/// A diagnostics message of wire diagnostics `Sample`.
pub trait DiagnosticsRecord: Recordable {
    /// The wire sample it is made of.
    type Sample;
    /// The message of `sample`, sent at its own publish stamp.
    fn record(sample: &Self::Sample) -> Self;
}

impl DiagnosticsRecord for DiagnosticsMsg {
    type Sample = DiagnosticsSample;
    fn record(sample: &DiagnosticsSample) -> DiagnosticsMsg {
        DiagnosticsMsg::new(sample, sample.t_pub_ns)
    }
}

impl DiagnosticsRecord for FlightDiagnosticsMsg {
    type Sample = FlightDiagnosticsSample;
    fn record(sample: &FlightDiagnosticsSample) -> FlightDiagnosticsMsg {
        FlightDiagnosticsMsg { seen_ns: sample.t_pub_ns, sample: *sample }
    }
}

/// The messages of one world's channels, made of its wire's samples.
pub trait WorldMessages: Debug + Clone + Copy + Send + 'static {
    /// The world's name in the recording's metadata (`world`).
    const WORLD: &'static str;
    /// Its wire.
    type Wire: WireSet;
    /// What `/plant/state` and `/controller/state` carry.
    type State: StateRecord<Sample = <Self::Wire as WireSet>::State>;
    /// What `/plant/torque` and `/controller/torque` carry.
    type Torque: CommandRecord<Sample = <Self::Wire as WireSet>::Command>;
    /// What `/plant/step` carries.
    type Step: StepRecord;
    /// What `/controller/diagnostics` carries.
    type Diagnostics: DiagnosticsRecord<Sample = <Self::Wire as WireSet>::Diagnostics>;
}

/// The paper world's messages (`msg/`, docs/recording.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PaperMessages;

impl WorldMessages for PaperMessages {
    const WORLD: &'static str = "paper";
    type Wire = PaperWire;
    type State = StateMsg;
    type Torque = TorqueMsg;
    type Step = StepMsg;
    type Diagnostics = DiagnosticsMsg;
}

/// The quadrotor world's messages (`msg/QuadrotorState.msg` and the others, docs/recording.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QuadrotorMessages;

impl WorldMessages for QuadrotorMessages {
    const WORLD: &'static str = "quadrotor";
    type Wire = QuadrotorWire;
    type State = QuadrotorStateMsg;
    type Torque = RotorsMsg;
    type Step = RotorStepMsg;
    type Diagnostics = FlightDiagnosticsMsg;
}

impl Recordable for StateMsg {
    fn times(&self, _period_ns: u64) -> (u64, u64) {
        (self.seen_ns, self.sample.t_sim_ns)
    }
}

impl Recordable for QuadrotorStateMsg {
    fn times(&self, _period_ns: u64) -> (u64, u64) {
        (self.seen_ns, self.sample.t_sim_ns)
    }
}

impl<S: CommandWire + Serialize + for<'de> serde::Deserialize<'de>> Recordable for CommandMsgOf<S>
where
    CommandMsgOf<S>: RecordMessage,
{
    fn times(&self, _period_ns: u64) -> (u64, u64) {
        (self.seen_ns, self.t_sim_ns)
    }
}

impl<C: Copy + Debug + Send + 'static> Recordable for StepMsgOf<C>
where
    StepMsgOf<C>: RecordMessage,
{
    fn times(&self, period_ns: u64) -> (u64, u64) {
        (self.seen_ns, self.k.saturating_mul(period_ns))
    }
}

impl Recordable for DiagnosticsMsg {
    fn times(&self, period_ns: u64) -> (u64, u64) {
        (self.seen_ns, self.seq.saturating_mul(period_ns))
    }
}

impl Recordable for FlightDiagnosticsMsg {
    fn times(&self, period_ns: u64) -> (u64, u64) {
        (self.seen_ns, self.sample.seq.saturating_mul(period_ns))
    }
}
