//! What a world gives the processes besides what it gives the closed loop
//! ([`attitude_closed_loop::World`]): its wire and how its measurement and its controller's
//! reports travel on it, what the live monitor shows of a sample, its live faults, its report,
//! its sample log and its recording. The plant loop, its recorder and its report are written
//! against [`PlantWorld`], the controller's against [`ProcessControl`]; the paper's airframe and
//! its controller implement them in [`crate::codec`].

use super::controller_recorder::ControllerEvent;
use super::plant_recorder::PlantEvent;
use super::process_error::ProcessError;
use super::report::{Outage, RecordingReport};
use crate::exit::ExitCause;
use crate::recording::msgs::RefusalCode;
use crate::recording::world::{StepRecord, WorldMessages};
use crate::settings::{Mode, Settings, SettingsError};
use attitude_bridge::transport::Wire;
use attitude_closed_loop::{Answer, PlantSide, World};
use attitude_plant::faults::FaultSpec;
use attitude_wire::fault_control::{FaultRequest, FaultResponse};
use attitude_wire::header::{CommandWire, WireSet};
use attitude_wire::samples::IdentitySample;
use attitude_wire::statistics::TrackingStats;
use attitude_wire::validate::TorqueRejection;
use serde::Serialize;
use std::io;
use std::path::PathBuf;

/// The state sample of wire `W` (a world's `W::Wire`, a controller's `C::Wire`).
pub type StateOf<W> = <W as WireSet>::State;
/// The command sample of wire `W`.
pub type CommandOf<W> = <W as WireSet>::Command;
/// The diagnostics sample of wire `W`.
pub type DiagnosticsOf<W> = <W as WireSet>::Diagnostics;

/// A world the plant process runs: the closed loop's world, with its wire.
pub trait PlantWorld: World<Error: Into<SettingsError>, Refusal: Into<TorqueRejection>> + 'static {
    /// Its samples; a command sample carries the world's command.
    type Wire: Wire<Command: CommandWire<Values = Self::Command>>;
    /// The run's summary as the plant's report gives it.
    type Run: ProcessRun;
    /// Where its final samples go (`--csv`).
    type Log: SampleSink<Self::Sample>;
    /// Its recording (`--record`).
    type Tape: PlantTaping<Self>;

    /// The world's configuration in the process's settings.
    fn config(settings: &Settings) -> Result<Self::Config, ProcessError>;
    /// The world's summary of a run as the process reports it, before its exit is known.
    fn run(summary: Self::Summary) -> Self::Run;
    /// The state sample of `m`, published at `t_pub_ns` with the extra `flags`.
    fn state_sample(plant: &PlantSide<Self>, m: &Self::Measurement, t_pub_ns: u64, flags: u32) -> StateOf<Self::Wire>;
    /// What a (validated) diagnostics sample reports.
    fn reported(sample: &DiagnosticsOf<Self::Wire>) -> Self::Diagnostics;
    /// What the live monitor shows of the sample measured as `m` and stepped at `t` with
    /// `applied` held.
    fn tracking(plant: &PlantSide<Self>, t: f64, m: &Self::Measurement, applied: &Self::Command) -> TrackingStats;
    /// Answers a request of the live fault service (`attitude-rt fault`).
    fn answer_fault(plant: &mut PlantSide<Self>, request: &FaultRequest) -> FaultResponse;
    /// The fault in schedule slot `slot`, if any.
    fn fault_spec(plant: &PlantSide<Self>, slot: usize) -> Option<FaultSpec>;
}

/// A world whose runs are recorded (`--record`, [`super::PlantTape`]) and replayed: the
/// messages of its recording's world channels.
pub trait RecordedWorld: PlantWorld<Refusal: RefusalCode, Wire: WireSet<State: Serialize>> {
    /// What its state, command, step and diagnostics channels carry.
    type Messages: WorldMessages<Wire = Self::Wire, Step: StepRecord<Command = Self::Command>>;
}

/// A controller whose runs are recorded ([`super::ControllerTape`]) and replayed: the
/// messages of its world's recording.
pub trait RecordedControl: ProcessControl<Wire: WireSet<Command: Serialize>> {
    /// What its world's state, command, step and diagnostics channels carry.
    type Messages: WorldMessages<Wire = Self::Wire>;
}

/// The summary of a run as a process reports it: the world's, with the process's exit.
pub trait ProcessRun: Sized {
    /// Its JSON object, as the report's top level gives it.
    fn to_json(&self) -> serde_json::Result<serde_json::Value>;
    /// Reads what [`ProcessRun::to_json`] wrote.
    fn from_json(value: serde_json::Value) -> serde_json::Result<Self>;
    /// The process ended with `cause`, for `reason`.
    fn set_exit(&mut self, cause: ExitCause, reason: String);
    /// Why the run ended, in words.
    fn exit_reason(&self) -> &str;
    /// How the process ended.
    fn exit_cause(&self) -> ExitCause;
    /// The law ran in another process, under its own settings: it is named by the `law` its
    /// controller gave, `unknown` without one.
    fn judged_law(&mut self, law: String);
}

/// Where a plant's final samples go: opened before the loop, written to without allocating in
/// it (real time keeps them in memory reserved up front), finished after it.
pub trait SampleSink<S>: Sized {
    /// The log to `csv`, if asked for, of a run of `samples` samples paced by `mode`.
    fn open(csv: Option<&PathBuf>, mode: Mode, samples: u64) -> Result<Self, ProcessError>;
    /// Logs one sample.
    fn record(&mut self, sample: &S) -> io::Result<()>;
    /// Writes what is still buffered.
    fn finish(self) -> io::Result<()>;
}

/// A plant's recording: started before the loop, fed every event of it.
pub trait PlantTaping<W: PlantWorld>: super::loop_start::LoopTape {
    /// Records what `event` shows of the run.
    fn record(&mut self, event: &PlantEvent<W>);
    /// Ends the recording with the misses, the `outages` (their wall clock runs from
    /// `first_publish_ns`, the loop's first state) and what was in force.
    fn finish(self, exit_reason: &str, realtime: String, outages: &[Outage], first_publish_ns: u64) -> RecordingReport;
}

/// A controller the controller process runs: a law of one world, stepped on what that world's
/// wire carries.
pub trait ProcessControl: Clone + Sized + 'static {
    /// Its world's samples.
    type Wire: Wire;
    /// What one step takes, decoded from a validated state sample.
    type Input: Copy;
    /// What one step outputs besides its refusals.
    type Output: Copy;
    /// Why it refused an input.
    type Refusal: Copy;
    /// Its recording (`--record`).
    type Tape: ControllerTaping<Self::Wire>;

    /// The controller at its initial state, as the settings configure it.
    fn new(settings: &Settings) -> Result<Self, ProcessError>;
    /// Who it is, for the plant's report.
    fn identity(&self) -> IdentitySample;
    /// The largest command magnitude it outputs, if it is limited (the paper's torque limit
    /// [N·m]).
    fn command_limit(&self) -> Option<f64>;
    /// Starts afresh (a new plant started its run over).
    fn restart(&mut self);
    /// The input a state sample carries.
    fn input(state: &StateOf<Self::Wire>) -> Self::Input;
    /// The same measurement as the next sample: what a rehearsal steps on, which the law
    /// computes in full (the same sample again it refuses at once).
    fn next_input(input: &Self::Input) -> Self::Input;
    /// One control step on `input`.
    fn answer(&mut self, input: &Self::Input) -> Answer<Self::Output, Self::Refusal>;
    /// The command sample answering `state` with `answer`, published at `t_pub_ns`.
    fn command_sample(state: &StateOf<Self::Wire>, t_pub_ns: u64, answer: &Answer<Self::Output, Self::Refusal>) -> CommandOf<Self::Wire>;
    /// The diagnostics sample of the output for state `seq`, published at `t_pub_ns`.
    fn diagnostics_sample(seq: u64, t_pub_ns: u64, output: &Self::Output) -> DiagnosticsOf<Self::Wire>;
    /// What the controller's report counts of an output.
    fn facts(output: &Self::Output) -> StepFacts;
}

/// What the controller's report counts of one step's output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepFacts {
    /// Samples the law found missing before this one.
    pub missed: u64,
    /// Whether an output saturated at its limit.
    pub saturated: bool,
    /// Whether the law joined again at the measured state.
    pub rejoined: bool,
}

/// A controller's recording: started before the loop, fed every event of it.
pub trait ControllerTaping<W: WireSet>: super::loop_start::LoopTape {
    /// Records what `event` shows of the run.
    fn record(&mut self, event: &ControllerEvent<W>);
    /// Ends the recording with the misses and what was in force.
    fn finish(self, exit_reason: &str, realtime: String) -> RecordingReport;
}
