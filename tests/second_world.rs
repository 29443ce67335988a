//! A second world through the processes' seam: a test-only double integrator x'' = u with its
//! own wire samples, flown by a PD law, run by the same plant and controller loops as the
//! paper's airframe, in lockstep over iceoryx2, and equal bit for bit to the same run in this
//! process ([`simulate_world`]). Nothing outside this file was written for it.

mod common;

use attitude_bridge::attribution::JournalEntry;
use attitude_closed_loop::actuation::MissPolicy;
use attitude_closed_loop::fault_judge::SampleTorque;
use attitude_closed_loop::world::{Logged, LoopEnd, Timing};
use attitude_closed_loop::{simulate_world, Answer, Control, PlantSide, World};
use attitude_plant::faults::FaultSpec;
use attitude_rt::exit::ExitCause;
use attitude_rt::processes::{
    run_controller, run_plant, ControllerEvent, ControllerTaping, LoopTape, Outage, PlantEvent, PlantTaping, PlantWorld, ProcessControl,
    ProcessError, ProcessRun, RecordingReport, SampleSink, StepFacts,
};
use attitude_rt::recording::{RecordTarget, SnapshotFeed};
use attitude_rt::settings::{Mode, PlantProcessSettings, RtChoice, Settings, SettingsError, TransportSettings};
use attitude_wire::fault_control::{FaultRequest, FaultResponse, FaultSpecWire, FAULT_SLOTS, FAULT_STATUS_REFUSED};
use attitude_wire::header::{CommandWire, DiagnosticsWire, StateWire, WireSet};
use attitude_wire::samples::{IdentitySample, WIRE_VERSION};
use attitude_wire::statistics::TrackingStats;
use attitude_wire::validate::{StateRejection, TorqueRejection};
use bytemuck::{Pod, Zeroable};
use common::{one_pair_at_a_time, unique_prefix};
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The target position [m] and the largest |u| the world takes [m/s²].
const TARGET: f64 = 1.0;
const LIMIT: f64 = 100.0;

/// Position and velocity, published once per period.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable, ZeroCopySend)]
#[type_name("attitude_rt_test::DoubleIntegratorState.v1")]
struct DiState {
    version: u32,
    flags: u32,
    seq: u64,
    t_pub_ns: u64,
    period_ns: u64,
    x: [f64; 2],
}

/// The acceleration answering one state.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable, ZeroCopySend)]
#[type_name("attitude_rt_test::DoubleIntegratorCommand.v1")]
struct DiCommand {
    version: u32,
    status: u32,
    seq: u64,
    state_t_pub_ns: u64,
    t_pub_ns: u64,
    u: f64,
}

/// The position error the law saw.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable, ZeroCopySend)]
#[type_name("attitude_rt_test::DoubleIntegratorDiagnostics.v1")]
struct DiDiagnostics {
    version: u32,
    reserved: u32,
    seq: u64,
    error: f64,
}

impl StateWire for DiState {
    fn blank() -> DiState {
        DiState { version: WIRE_VERSION, ..Zeroable::zeroed() }
    }
    fn version(&self) -> u32 {
        self.version
    }
    fn flags(&self) -> u32 {
        self.flags
    }
    fn seq(&self) -> u64 {
        self.seq
    }
    fn t_pub_ns(&self) -> u64 {
        self.t_pub_ns
    }
    fn period_ns(&self) -> u64 {
        self.period_ns
    }
    fn set_t_pub_ns(&mut self, t_pub_ns: u64) {
        self.t_pub_ns = t_pub_ns;
    }
    fn check_values(&self) -> Result<(), StateRejection> {
        self.x.iter().all(|v| v.is_finite()).then_some(()).ok_or(StateRejection::NonFinite)
    }
    fn same_measurement(&self, other: &DiState) -> bool {
        self.x == other.x
    }
}

impl CommandWire for DiCommand {
    type Values = f64;
    fn answer<S: StateWire>(state: &S, t_pub_ns: u64, status: u32, u: f64) -> DiCommand {
        DiCommand { version: WIRE_VERSION, status, seq: state.seq(), state_t_pub_ns: state.t_pub_ns(), t_pub_ns, u }
    }
    fn version(&self) -> u32 {
        self.version
    }
    fn status(&self) -> u32 {
        self.status
    }
    fn seq(&self) -> u64 {
        self.seq
    }
    fn state_t_pub_ns(&self) -> u64 {
        self.state_t_pub_ns
    }
    fn t_pub_ns(&self) -> u64 {
        self.t_pub_ns
    }
    fn values(&self) -> f64 {
        self.u
    }
    fn restamped(&self, state_t_pub_ns: u64, t_pub_ns: u64) -> DiCommand {
        DiCommand { state_t_pub_ns, t_pub_ns, ..*self }
    }
}

impl DiagnosticsWire for DiDiagnostics {
    fn version(&self) -> u32 {
        self.version
    }
    fn seq(&self) -> u64 {
        self.seq
    }
    fn values_finite(&self) -> bool {
        self.error.is_finite()
    }
}

/// The double integrator's wire.
struct DiWire;

impl WireSet for DiWire {
    type State = DiState;
    type Command = DiCommand;
    type Diagnostics = DiDiagnostics;
}

/// A run: period, length.
#[derive(Debug, Clone, Copy)]
struct Config {
    dt: f64,
    intervals: u64,
}

/// Position and velocity, stepped exactly under a held acceleration.
#[derive(Debug, Clone)]
struct DoubleIntegrator {
    x: [f64; 2],
    timing: Timing,
    sum_sq_error: f64,
    samples: u64,
    reported: u64,
    sum_reported: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Measured {
    k: u64,
    t: f64,
    x: [f64; 2],
}

#[derive(Debug, Clone, PartialEq)]
struct Row {
    k: u64,
    error: f64,
    reported: Option<f64>,
}

impl Logged for Row {
    type Diagnostics = f64;
    fn k(&self) -> u64 {
        self.k
    }
    fn is_reported(&self) -> bool {
        self.reported.is_some()
    }
    fn attach(&mut self, diagnostics: f64) {
        self.reported = Some(diagnostics);
    }
}

/// What the run judged, and how the process ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Summary {
    samples: u64,
    reported: u64,
    sum_reported: f64,
    replaced: u64,
    rmse: f64,
    final_x: [f64; 2],
    exit_reason: String,
    exit_cause: ExitCause,
    law: String,
}

impl World for DoubleIntegrator {
    type Config = Config;
    type Error = SettingsError;
    type State = [f64; 2];
    type Measurement = Measured;
    type Command = f64;
    type Refusal = TorqueRejection;
    type Diagnostics = f64;
    type Sample = Row;
    type Summary = Summary;

    fn new(config: &Config) -> Result<DoubleIntegrator, SettingsError> {
        let timing = Timing {
            dt: config.dt,
            period_ns: (config.dt * 1e9).round() as u64,
            intervals: config.intervals,
            on_miss: MissPolicy::Safe,
            miss_limit: 1,
        };
        Ok(DoubleIntegrator { x: [0.0; 2], timing, sum_sq_error: 0.0, samples: 0, reported: 0, sum_reported: 0.0 })
    }
    fn timing(&self) -> Timing {
        self.timing
    }
    fn truth(&self) -> [f64; 2] {
        self.x
    }
    fn measure(&self, k: u64, t: f64, _applied: Option<f64>) -> Measured {
        Measured { k, t, x: self.x }
    }
    fn renumber(m: &Measured, k: u64, t: f64) -> Measured {
        Measured { k, t, ..*m }
    }
    fn prepare(&mut self, _k: u64) {}
    fn check(&self, u: &f64) -> Result<f64, TorqueRejection> {
        match u {
            u if !u.is_finite() => Err(TorqueRejection::NonFinite),
            u if u.abs() > LIMIT => Err(TorqueRejection::OverLimit),
            u => Ok(*u),
        }
    }
    fn zero(&self) -> f64 {
        0.0
    }
    fn command_bounded(&self, u: &f64) -> bool {
        u.is_finite()
    }
    fn log(&self, k: u64, _t: f64, _u: &f64, reported: Option<f64>) -> Row {
        Row { k, error: self.x[0] - TARGET, reported }
    }
    fn judge(&mut self, row: &Row, _applied: bool, _fate: SampleTorque) {
        self.samples += 1;
        self.sum_sq_error += row.error * row.error;
    }
    fn judge_reported(&mut self, row: &Row) {
        if let Some(e) = row.reported {
            self.reported += 1;
            self.sum_reported += e;
        }
    }
    fn step(&mut self, _k: u64, _t: f64, u: &f64) -> bool {
        let dt = self.timing.dt;
        self.x = [self.x[0] + self.x[1] * dt + 0.5 * u * dt * dt, self.x[1] + u * dt];
        self.x.iter().all(|v| v.abs() < 1e6)
    }
    fn ended(&mut self, _k: u64, _aborted: bool) {}
    fn summary(&self, _config: &Config, end: &LoopEnd) -> Summary {
        Summary {
            samples: self.samples,
            reported: self.reported,
            sum_reported: self.sum_reported,
            replaced: end.replaced,
            rmse: (self.sum_sq_error / self.samples as f64).sqrt(),
            final_x: self.x,
            exit_reason: "completed".into(),
            exit_cause: ExitCause::Completed,
            law: "pd".into(),
        }
    }
}

impl ProcessRun for Summary {
    fn to_json(&self) -> serde_json::Result<serde_json::Value> {
        serde_json::to_value(self)
    }
    fn from_json(value: serde_json::Value) -> serde_json::Result<Summary> {
        serde_json::from_value(value)
    }
    fn set_exit(&mut self, cause: ExitCause, reason: String) {
        self.exit_cause = cause;
        self.exit_reason = reason;
    }
    fn exit_reason(&self) -> &str {
        &self.exit_reason
    }
    fn exit_cause(&self) -> ExitCause {
        self.exit_cause
    }
    fn judged_law(&mut self, law: String) {
        self.law = law;
    }
}

/// This world keeps no CSV and no recording: asked for either, it refuses at start.
struct NoOutputs;

fn refused<T>() -> std::io::Result<T> {
    Err(std::io::Error::other("the double integrator keeps no CSV and no recording"))
}

impl SampleSink<Row> for NoOutputs {
    fn open(csv: Option<&PathBuf>, _mode: Mode, _samples: u64) -> Result<NoOutputs, ProcessError> {
        csv.map_or(Ok(NoOutputs), |_| refused().map_err(ProcessError::Io))
    }
    fn record(&mut self, _sample: &Row) -> std::io::Result<()> {
        Ok(())
    }
    fn finish(self) -> std::io::Result<()> {
        Ok(())
    }
}

impl LoopTape for NoOutputs {
    fn start(_target: &RecordTarget, _settings: &Settings) -> std::io::Result<NoOutputs> {
        refused()
    }
    fn snapshot_feed(&mut self) -> Option<SnapshotFeed> {
        None
    }
    fn journal(&mut self, _journal: &[JournalEntry]) {}
}

impl PlantTaping<DoubleIntegrator> for NoOutputs {
    fn record(&mut self, _event: &PlantEvent<DoubleIntegrator>) {}
    fn finish(self, _exit_reason: &str, _realtime: String, _outages: &[Outage], _first_publish_ns: u64) -> RecordingReport {
        RecordingReport::default()
    }
}

impl ControllerTaping<DiWire> for NoOutputs {
    fn record(&mut self, _event: &ControllerEvent<DiWire>) {}
    fn finish(self, _exit_reason: &str, _realtime: String) -> RecordingReport {
        RecordingReport::default()
    }
}

impl PlantWorld for DoubleIntegrator {
    type Wire = DiWire;
    type Run = Summary;
    type Log = NoOutputs;
    type Tape = NoOutputs;

    fn config(settings: &Settings) -> Result<Config, ProcessError> {
        Ok(Config { dt: settings.config.period(), intervals: settings.config.intervals() })
    }
    fn run(summary: Summary) -> Summary {
        summary
    }
    fn state_sample(plant: &PlantSide<DoubleIntegrator>, m: &Measured, t_pub_ns: u64, flags: u32) -> DiState {
        DiState { flags, seq: m.k, t_pub_ns, period_ns: plant.period_ns(), x: m.x, ..DiState::blank() }
    }
    fn reported(sample: &DiDiagnostics) -> f64 {
        sample.error
    }
    fn tracking(_plant: &PlantSide<DoubleIntegrator>, t: f64, m: &Measured, u: &f64) -> TrackingStats {
        TrackingStats { t, angle: [m.x[0], 0.0, 0.0], torque: [*u, 0.0, 0.0], ..TrackingStats::default() }
    }
    fn answer_fault(plant: &mut PlantSide<DoubleIntegrator>, _request: &FaultRequest) -> FaultResponse {
        FaultResponse::new(
            FAULT_STATUS_REFUSED,
            plant.index(),
            plant.period_ns(),
            [FaultSpecWire::default(); FAULT_SLOTS],
            &["no faults in this world"],
        )
    }
    fn fault_spec(_plant: &PlantSide<DoubleIntegrator>, _slot: usize) -> Option<FaultSpec> {
        None
    }
}

/// A critically damped PD law at 4 rad/s that reports the error it saw.
#[derive(Debug, Clone)]
struct Pd {
    last: Option<u64>,
}

impl Pd {
    fn step(&mut self, k: u64, x: [f64; 2]) -> Answer<(f64, f64), ()> {
        if self.last.is_some_and(|last| k <= last) {
            return Answer::Refused(());
        }
        self.last = Some(k);
        let error = x[0] - TARGET;
        Answer::Command((-16.0 * error - 8.0 * x[1], error))
    }
}

impl Control<DoubleIntegrator> for Pd {
    type Output = (f64, f64);
    type Refusal = ();
    fn control(&mut self, m: &Measured) -> Answer<(f64, f64), ()> {
        self.step(m.k, m.x)
    }
    fn command(output: &(f64, f64)) -> (f64, f64) {
        *output
    }
}

impl ProcessControl for Pd {
    type Wire = DiWire;
    type Input = (u64, [f64; 2]);
    type Output = (f64, f64);
    type Refusal = ();
    type Tape = NoOutputs;

    fn new(_settings: &Settings) -> Result<Pd, ProcessError> {
        Ok(Pd { last: None })
    }
    fn identity(&self) -> IdentitySample {
        IdentitySample::new("second_world.rs", "pd", "test", "kp 16, kd 8")
    }
    fn command_limit(&self) -> Option<f64> {
        Some(LIMIT)
    }
    fn restart(&mut self) {
        self.last = None;
    }
    fn input(state: &DiState) -> (u64, [f64; 2]) {
        (state.seq, state.x)
    }
    fn next_input(input: &(u64, [f64; 2])) -> (u64, [f64; 2]) {
        (input.0 + 1, input.1)
    }
    fn answer(&mut self, input: &(u64, [f64; 2])) -> Answer<(f64, f64), ()> {
        self.step(input.0, input.1)
    }
    fn command_sample(state: &DiState, t_pub_ns: u64, answer: &Answer<(f64, f64), ()>) -> DiCommand {
        match answer {
            Answer::Command((u, _)) => DiCommand::answer(state, t_pub_ns, 0, *u),
            Answer::Refused(()) | Answer::Diverged => DiCommand::answer(state, t_pub_ns, 1, 0.0),
        }
    }
    fn diagnostics_sample(seq: u64, _t_pub_ns: u64, output: &(f64, f64)) -> DiDiagnostics {
        DiDiagnostics { version: WIRE_VERSION, reserved: 0, seq, error: output.1 }
    }
    fn facts(_output: &(f64, f64)) -> StepFacts {
        StepFacts { missed: 0, saturated: false, rejoined: false }
    }
}

fn settings(prefix: &str) -> Settings {
    let mut settings = Settings {
        transport: TransportSettings { prefix: Some(prefix.to_string()), rt: RtChoice::Off, ..TransportSettings::default() },
        plant_process: PlantProcessSettings { mode: Mode::Lockstep, ..PlantProcessSettings::default() },
        ..Settings::default()
    };
    settings.config.duration = 2.0;
    settings
}

#[test]
fn a_double_integrator_flies_through_the_process_loops_in_lockstep_as_in_this_process() {
    let _pair = one_pair_at_a_time();
    let settings = settings(&unique_prefix("second-world"));
    let config = DoubleIntegrator::config(&settings).unwrap();
    let sim = simulate_world(&config, |_: &PlantSide<DoubleIntegrator>| Ok(Pd { last: None }), |_| Ok(()), &mut ()).unwrap();
    assert_eq!(sim.aborted, None);
    let outputs = attitude_rt::processes::Outputs::default();
    let controller = {
        let (settings, outputs) = (settings.clone(), outputs.clone());
        std::thread::spawn(move || run_controller::<Pd>(&settings, &outputs).unwrap())
    };
    let plant = run_plant::<DoubleIntegrator>(&settings, &outputs).unwrap();
    let controller = controller.join().unwrap();
    assert_eq!((controller.exit_cause, plant.transport.published), (ExitCause::Completed, config.intervals + 1));
    // The run judged in two processes is the in-process one, bit for bit, the controller's
    // reported errors included; the plant names the law from the identity it was sent.
    assert_eq!(plant.run, Summary { law: "pd".into(), ..sim.summary.clone() });
    assert_eq!(plant.controller_identity.map(|id| id.name), Some("second_world.rs".to_string()));
    // It flew: critically damped from rest, 2 s in the error is 1 − (1 + 8)e^−8 of the step.
    let settled = 9.0 * (-8.0f64).exp();
    assert!((sim.summary.final_x[0] - TARGET).abs() < 1.5 * settled, "{:?}", sim.summary);
    assert_eq!((sim.summary.samples, sim.summary.reported), (config.intervals + 1, config.intervals + 1));
}
