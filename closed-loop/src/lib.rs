//! The one closed-loop path, in two pure halves that `sim` and the two processes share.
//!
//! [`PlantSide`] owns the simulation clock, the truth plant, the scenario's reference
//! trajectory and the metrics: it is the judge, scoring tracking from its own state. It takes
//! one torque per sample and, separately, whatever diagnostics the controller reports.
//! [`ControllerSide`] owns the control law and answers each measurement with an [`Answer`].
//! [`simulate`] runs both in this process.
//!
//! With them: the plant's actuation rule ([`actuation`]), the run's configuration ([`sim_config`]),
//! the judge's metrics ([`metrics`]) and why a run ended ([`exit`]). This crate links no
//! transport, command-line or UI crate (the optional `clap` feature only derives
//! `clap::ValueEnum` on its option enums); the processes and the program are `attitude-rt`.

pub mod actuation;
pub mod exit;
pub mod fault_judge;
pub mod metrics;
pub mod sim_config;

use crate::actuation::{Actuation, ActuationRejection, MissAction, MissHandler};
use crate::sim_config::{SimConfig, SimConfigError};
use crate::metrics::{AxesMetrics, AxisSample, JudgeSpec, MetricsAccumulator, Sample};
use crate::exit::ExitCause;
use crate::fault_judge::{FaultJudge, FaultJudgement, SampleTorque};
use attitude_controller::{AttitudeController, AxisDiagnostics, ControlInput, ControlOutput, ControllerConfig, Design, StepError};
use attitude_model::{AttitudeState, Reference};
use attitude_plant::faults::{ring, FaultSpec, Faults, InjectError, MAX_DELAY};
use attitude_plant::Plant;
use attitude_wire::samples::JudgeDescription;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::io::{self, Write};

/// Magnitude beyond which a state, a torque or a controller value counts as diverged.
pub const DIVERGENCE_LIMIT: f64 = 1e3;

/// Samples the plant side keeps waiting for the controller's diagnostics before it logs them
/// as not reported (a second at 1 kHz).
pub const DIAGNOSTICS_WINDOW: usize = 1024;

/// What the plant side does after a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// The next sample is ready.
    Continue,
    /// Sample N was logged: the run is complete.
    Finished,
    /// The run stopped early: the state or torque left bounds, or the controller diverged.
    Diverged,
}

/// Who found that the run diverged.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DivergedBy {
    /// The plant: its state or the applied torque left [`DIVERGENCE_LIMIT`] or became non-finite.
    Plant,
    /// The controller: its step could not stay finite or its own state left the limit.
    Controller,
}

impl DivergedBy {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            DivergedBy::Plant => "plant",
            DivergedBy::Controller => "controller",
        }
    }
}

/// What the plant publishes at a sample: everything a controller needs to act on it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Sample index k.
    pub k: u64,
    /// Sample time t_k [s].
    pub t: f64,
    /// Measured state X_k.
    pub state: AttitudeState,
    /// Commanded attitude θd [rad].
    pub setpoint: [f64; 3],
    /// Torque held over the period that ended at this sample, from k = 1 on.
    pub applied_torque: Option<[f64; 3]>,
    /// The plant's reference [ψ1 (rad), ψ2 (rad/s)] per axis at this sample: what the judge
    /// holds the controller to (our controller computes its own and does not read it).
    pub reference: [[f64; 2]; 3],
}

impl Measurement {
    /// The controller's input for this measurement.
    pub fn input(&self) -> ControlInput {
        ControlInput {
            sample: self.k,
            state: self.state,
            setpoint: self.setpoint,
            applied_torque: self.applied_torque,
        }
    }
}

/// The torque the plant applies at one sample and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuated {
    /// The torque to apply [N·m].
    pub torque: [f64; 3],
    /// The controller's fresh torque, the last one held, or zero.
    pub action: MissAction,
}

/// What the controller reported for sample `k`: its law's diagnostics per axis.
pub type Report = (u64, [AxisDiagnostics; 3]);

/// What one [`PlantSide::step`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stepped {
    /// The sample stepped, k.
    pub k: u64,
    /// Its time t_k [s].
    pub t: f64,
    /// Why the fresh torque's values were not applied, if they were not.
    pub refused: Option<ActuationRejection>,
    /// What was applied over the period, and why.
    pub actuated: Actuated,
    /// Reports that were not taken: their sample was not waiting for diagnostics.
    pub reports_refused: u64,
    /// Whether a `torque_link` fault dropped the fresh torque on its way.
    pub torque_dropped: bool,
    /// The fault windows that began at this sample, and those that ended just before it.
    pub fault_edges: FaultEdges,
    /// Whether the run goes on.
    pub progress: Progress,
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
    /// Every edge as (slot, whether the window began).
    pub fn iter(self) -> impl Iterator<Item = (usize, bool)> {
        (0..attitude_plant::faults::MAX_FAULTS).flat_map(move |i| {
            [(self.started >> i & 1 == 1).then_some((i, true)), (self.ended >> i & 1 == 1).then_some((i, false))].into_iter().flatten()
        })
    }
}

/// The miss policy `abort` stopped the run at sample `k`, after `consecutive` misses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Aborted {
    /// Consecutive samples without a fresh torque.
    pub consecutive: u32,
    /// The sample at which the run stopped.
    pub k: u64,
}

/// The plant half of the closed loop: clock, truth plant, reference trajectory, actuation rule
/// and metrics.
#[derive(Debug, Clone)]
pub struct PlantSide {
    plant: Plant,
    actuation: Actuation,
    misses: MissHandler,
    replaced: u64,
    reference: Reference,
    setpoint: [f64; 3],
    dt: f64,
    intervals: u64,
    k: u64,
    metrics: MetricsAccumulator,
    diverged: Option<(f64, DivergedBy)>,
    last_applied: Option<[f64; 3]>,
    pending: VecDeque<Sample>,
    settled_before: u64,
    judge: JudgeDescription,
    faults: Faults,
    fault_judge: FaultJudge,
    /// What the last [`MAX_DELAY`] samples measured, at their [`ring`] places, for `state_link`
    /// delays.
    sent: [Measurement; MAX_DELAY as usize + 1],
    /// The disturbance over the period of sample `.1`, if [`PlantSide::prepare`] evaluated it.
    disturbance: (Vec<[f64; 3]>, Option<u64>),
    /// Diagnostics of the current sample that came before its step.
    early: Option<[AxisDiagnostics; 3]>,
    /// Whether the current sample's answer was refused before its step ([`PlantSide::refuse_answer`]).
    answer_refused: bool,
}

impl PlantSide {
    /// A plant side at sample k = 0 for the given configuration.
    pub fn new(config: &SimConfig) -> Result<PlantSide, SimConfigError> {
        config.validate()?;
        let design = Design::new(&config.controller).map_err(SimConfigError::Controller)?;
        let reference = Reference::new(&config.controller.reference);
        let spec = JudgeSpec {
            setpoint: config.setpoint,
            barrier: config.controller.j9,
            angle_limit: config.angle_limit,
            command: config.setpoint.map(|theta_d| reference.command(theta_d)),
            design,
        };
        let plant = Plant::new(config.plant).map_err(SimConfigError::Plant)?;
        let faults = Faults::new(config.faults.0, config.period_ns(), config.plant.initial);
        let first = Measurement {
            k: 0,
            t: 0.0,
            state: faults.measure(0, &plant.state()),
            setpoint: config.setpoint,
            applied_torque: None,
            reference: reference.psi(),
        };
        Ok(PlantSide {
            disturbance: (vec![[0.0; 3]; plant.disturbance_evaluations()], None),
            early: None,
            answer_refused: false,
            plant,
            actuation: config.actuation,
            misses: MissHandler::new(config.actuation.on_miss, config.actuation.miss_limit),
            replaced: 0,
            reference,
            setpoint: config.setpoint,
            dt: config.period(),
            intervals: config.intervals(),
            k: 0,
            metrics: MetricsAccumulator::new(&spec, config.period()),
            diverged: None,
            last_applied: None,
            pending: VecDeque::with_capacity(DIAGNOSTICS_WINDOW + 1),
            settled_before: 0,
            faults,
            sent: [first; MAX_DELAY as usize + 1],
            fault_judge: FaultJudge::new(config.period_ns(), spec.barrier),
            judge: JudgeDescription {
                barrier: spec.barrier,
                angle_limit: spec.angle_limit,
                torque_limit: [config.actuation.torque_limit; 3],
                inertia: [config.plant.airframe.ix, config.plant.airframe.iy, config.plant.airframe.iz],
                arm_length: config.plant.airframe.arm_length,
            },
        })
    }

    /// Evaluates the disturbance over the current sample's period ahead of its step, which then
    /// only integrates: a loop calls it while it waits for the torque. The step's result is
    /// the same, bit for bit, whether it was called or not.
    pub fn prepare(&mut self) {
        let (table, prepared) = &mut self.disturbance;
        if *prepared != Some(self.k) {
            self.plant.period_disturbance(self.k as f64 * self.dt, self.dt, table).expect("the table is sized by its plant");
            *prepared = Some(self.k);
        }
    }

    /// The control period dt [s].
    pub fn period(&self) -> f64 {
        self.dt
    }

    /// The control period in whole nanoseconds, the clock of fault windows.
    pub fn period_ns(&self) -> u64 {
        self.faults.period_ns()
    }

    /// The current sample index k.
    pub fn index(&self) -> u64 {
        self.k
    }

    /// The index N of the run's last sample.
    pub fn last_index(&self) -> u64 {
        self.intervals
    }

    /// The current sample time t_k = k·dt [s].
    pub fn time(&self) -> f64 {
        self.k as f64 * self.dt
    }

    /// The plant's reference ψ = [ψ1, ψ2] per axis at the current sample.
    pub fn reference(&self) -> [[f64; 2]; 3] {
        self.reference.psi()
    }

    /// What the controller measures at this sample: the truth through the sensor faults in
    /// their windows; under a `state_link` delay d, what sample k − d measured (not before
    /// sample 0), numbered and timed as this sample.
    pub fn measurement(&self) -> Measurement {
        match self.faults.state_delay(self.k) {
            Some(d) if self.k > 0 => Measurement {
                k: self.k,
                t: self.time(),
                ..self.sent[ring(self.k.saturating_sub(d))]
            },
            _ => self.own_measurement(),
        }
    }

    /// This sample's measurement before any `state_link` delay.
    fn own_measurement(&self) -> Measurement {
        Measurement {
            k: self.k,
            t: self.time(),
            state: self.faults.measure(self.k, &self.plant.state()),
            setpoint: self.setpoint,
            applied_torque: self.last_applied,
            reference: self.reference.psi(),
        }
    }

    /// Whether a fault withholds this sample's state from the controller (a sensor `off` or a
    /// dropped state): the controller never sees it, and the sample has no fresh torque. The
    /// run's last state is never withheld, so that the controller learns that the run ended.
    pub fn withheld(&self) -> bool {
        self.k < self.intervals && self.faults.withholds_state(self.k)
    }

    /// The answer to this sample was refused before its step, by the wire's checks or by the
    /// controller (status 1): the fault windows covering it count it (its torque limit the
    /// step checks itself). A withheld sample had no answer to refuse: it is not counted.
    pub fn refuse_answer(&mut self) {
        self.answer_refused = !self.withheld();
    }

    /// Takes a fault while the run runs, before this sample is applied: a window that starts
    /// before this sample starts at it. Returns the first sample it covers.
    pub fn inject(&mut self, spec: FaultSpec) -> Result<u64, InjectError> {
        self.faults.add_live(spec, self.k)
    }

    /// Ends every fault taken live: none covers this sample or a later one.
    pub fn clear_live_faults(&mut self) {
        self.faults.end_live(self.k);
    }

    /// The faults scheduled now, at their slots.
    pub fn fault_slots(&self) -> &[Option<FaultSpec>; attitude_plant::faults::MAX_FAULTS] {
        self.faults.slots()
    }

    /// The airframe's true state at this sample, whatever the sensors report.
    pub fn truth(&self) -> AttitudeState {
        self.plant.state()
    }

    /// What the judge holds the controller to, and the airframe's nominal parameters: the same
    /// at every sample of the run.
    pub fn judge(&self) -> JudgeDescription {
        self.judge
    }

    /// One sample of the plant, in the one order every caller shares: the controller's fresh
    /// torque (`None`: none came in time, or the wire refused it) is checked against the
    /// actuator's limit, the miss policy chooses what to apply, sample k is logged and the
    /// plant integrated over the period; then the controller's `reported` diagnostics are taken
    /// and every sample that is final goes to `sink`. `Err` when the policy aborts the run
    /// (nothing is applied then).
    pub fn step(&mut self, fresh: Option<[f64; 3]>, reported: &[Report], sink: impl FnMut(&Sample)) -> Result<Stepped, Aborted> {
        let stepped = self.advance(fresh)?;
        let reports_refused = self.take_reports(reported, sink);
        Ok(Stepped { reports_refused, ..stepped })
    }

    /// [`PlantSide::step`] without taking diagnostics (its `reports_refused` is 0): a loop that
    /// has the next state to publish first calls [`PlantSide::take_reports`] after it, before
    /// the next step, and gets the same samples in the same order.
    pub fn advance(&mut self, fresh: Option<[f64; 3]>) -> Result<Stepped, Aborted> {
        let (k, t) = (self.k, self.time());
        // A torque the link dropped never reached the plant; a delayed one reaches it later.
        let torque_dropped = fresh.is_some() && self.faults.drops_torque(k);
        let fresh = self.faults.deliver(k, fresh.filter(|_| !torque_dropped));
        let checked = fresh.map(|torque| self.actuation.check(&torque));
        let rejected = core::mem::take(&mut self.answer_refused) || matches!(checked, Some(Err(_)));
        let action = self.misses.next(matches!(checked, Some(Ok(_))));
        let torque = match (action, checked) {
            (MissAction::Fresh, Some(Ok(torque))) => torque,
            (MissAction::Abort, _) => {
                self.fault_judge.ended_at(self.faults.slots(), k, true);
                return Err(Aborted { consecutive: self.misses.worst_consecutive(), k });
            }
            (MissAction::Zero, _) => [0.0; 3],
            (MissAction::HoldLast | MissAction::Fresh, _) => self.last_applied.unwrap_or([0.0; 3]),
        };
        if action != MissAction::Fresh {
            self.replaced += 1;
        }
        let fault_edges = self.fault_edges(k);
        let progress = self.apply(&torque, SampleTorque { replaced: action != MissAction::Fresh, rejected });
        Ok(Stepped {
            k,
            t,
            refused: checked.and_then(Result::err),
            actuated: Actuated { torque, action },
            reports_refused: 0,
            torque_dropped,
            fault_edges,
            progress,
        })
    }

    /// The fault windows that begin or end at sample `k`.
    fn fault_edges(&self, k: u64) -> FaultEdges {
        let period_ns = self.faults.period_ns();
        let mut edges = FaultEdges::default();
        for (i, spec) in self.faults.slots().iter().enumerate() {
            let Some(spec) = spec else { continue };
            let (now, before) = (spec.covers(k, period_ns), k > 0 && spec.covers(k - 1, period_ns));
            edges.started |= u16::from(now && !before) << i;
            edges.ended |= u16::from(before && !now) << i;
        }
        edges
    }

    /// Takes the controller's `reported` diagnostics and hands every sample that is final to
    /// `sink`; returns how many reports were refused (their sample was not waiting for them).
    pub fn take_reports(&mut self, reported: &[Report], sink: impl FnMut(&Sample)) -> u64 {
        let refused = reported.iter().filter(|(k, axes)| !self.report_diagnostics(*k, axes)).count() as u64;
        self.drain(sink);
        refused
    }

    /// The current run of consecutive samples without a fresh torque.
    pub fn consecutive_misses(&self) -> u32 {
        self.misses.consecutive()
    }

    /// The longest run of consecutive samples without a fresh torque.
    pub fn worst_consecutive_misses(&self) -> u32 {
        self.misses.worst_consecutive()
    }

    /// Logs sample k with the torque to apply, then integrates the plant over [t_k, t_k + dt)
    /// with the torque held, unless k = N or the run diverged. [`PlantSide::drain`] follows
    /// each: the samples waiting for diagnostics then stay within the memory reserved up front.
    fn apply(&mut self, torque: &[f64; 3], what: SampleTorque) -> Progress {
        let t = self.time();
        let x = self.plant.state();
        // What the airframe gets: the actuation's torque through the actuator faults.
        let airframe = self.faults.actuate(self.k, torque);
        let truth = self.plant.derivative(t, &x, &airframe);
        let psi = self.reference.psi();
        let axes = [0, 1, 2].map(|i| AxisSample {
            angle: x.angle[i],
            rate: x.rate[i],
            torque: torque[i],
            reference: psi[i],
            tracking_error: x.angle[i] - psi[i][0],
            acceleration: truth.rate[i],
        });
        let sample = Sample {
            k: self.k,
            t,
            axes,
            reported: self.early.take(),
        };
        if sample.reported.is_some() {
            self.settled_before = self.settled_before.max(self.k + 1);
        }
        let applied = self.k < self.intervals;
        self.metrics.add_truth(&sample, applied);
        self.fault_judge.add(self.faults.slots(), self.k, &axes.map(|a| a.tracking_error), &x.angle, what);
        self.pending.push_back(sample);
        if self.pending.len() > DIAGNOSTICS_WINDOW {
            // The oldest has waited long enough for its diagnostics: it is final without them.
            self.settled_before = self.settled_before.max(self.pending[0].k + 1);
        }
        if !torque.iter().all(|u| u.is_finite() && u.abs() <= DIVERGENCE_LIMIT) {
            self.diverged = Some((t, DivergedBy::Plant));
            self.fault_judge.ended_at(self.faults.slots(), self.k, false);
            return Progress::Diverged;
        }
        if !applied {
            return Progress::Finished;
        }
        self.sent[ring(self.k)] = self.own_measurement();
        self.prepare();
        self.plant.advance_with(t, self.dt, &airframe, &self.disturbance.0).expect("the table is sized by its plant");
        self.faults.advance(self.k, &airframe, &self.plant.state());
        self.reference.advance(&self.setpoint, self.dt);
        self.last_applied = Some(*torque);
        self.k += 1;
        if !self.plant.state().is_bounded_by(DIVERGENCE_LIMIT) {
            self.diverged = Some((self.time(), DivergedBy::Plant));
            self.fault_judge.ended_at(self.faults.slots(), self.k, false);
            return Progress::Diverged;
        }
        Progress::Continue
    }

    /// Records what the controller reported for sample `k`; samples before `k` that are still
    /// without diagnostics will not get any (diagnostics arrive in order). Returns false when
    /// sample `k` is not one waiting for its diagnostics.
    fn report_diagnostics(&mut self, k: u64, reported: &[AxisDiagnostics; 3]) -> bool {
        let waiting = self.pending.back().is_some_and(|s| s.k >= k);
        if k == self.k && !waiting {
            // The current sample's, taken before its step (a loop that takes diagnostics while
            // it waits for the torque): it waits for its sample.
            if self.early.is_some() {
                return false;
            }
            self.early = Some(*reported);
            return true;
        }
        let Some(first) = self.pending.front().map(|s| s.k) else { return false };
        let Some(offset) = k.checked_sub(first).and_then(|o| usize::try_from(o).ok()) else { return false };
        let Some(sample) = self.pending.get_mut(offset) else { return false };
        if sample.reported.is_some() {
            return false;
        }
        sample.reported = Some(*reported);
        self.settled_before = self.settled_before.max(k.saturating_add(1));
        true
    }

    /// Hands every sample that is final (its diagnostics arrived, or can no longer arrive) to
    /// `sink`, in order, and adds what was reported to the metrics.
    fn drain(&mut self, mut sink: impl FnMut(&Sample)) {
        while self.pending.front().is_some_and(|s| s.k < self.settled_before) {
            if let Some(sample) = self.pending.pop_front() {
                self.metrics.add_reported(&sample);
                sink(&sample);
            }
        }
    }

    /// Hands every sample still waiting to `sink` (the run is over: no more diagnostics).
    pub fn drain_all(&mut self, sink: impl FnMut(&Sample)) {
        self.settled_before = u64::MAX;
        self.drain(sink);
    }

    /// Ends the run as diverged at the current sample, as found by the controller.
    pub fn end_diverged(&mut self) {
        self.diverged = Some((self.time(), DivergedBy::Controller));
        self.fault_judge.ended_at(self.faults.slots(), self.k, false);
    }

    /// The run's summary over the samples logged so far, as completed (or diverged); a caller
    /// that ended it otherwise sets the exit cause.
    pub fn report(&self, config: &SimConfig) -> RunReport {
        let exit_reason = match self.diverged {
            Some((t, by)) => format!("completed: diverged at t = {t} s, found by the {}", by.name()),
            None if self.k == self.intervals && self.metrics.samples() > self.intervals => "completed".to_string(),
            None => format!("completed {} of {} samples", self.metrics.samples(), self.intervals + 1),
        };
        RunReport {
            exit_cause: ExitCause::Completed,
            exit_reason,
            controller: config.controller.law.name().to_string(),
            scenario: config.scenario.name().to_string(),
            rate_hz: config.rate_hz,
            duration: config.duration,
            samples: self.metrics.samples(),
            torques_replaced: self.replaced,
            reported_samples: self.metrics.reported_samples(),
            diverged: self.diverged.is_some(),
            diverged_at: self.diverged.map(|d| d.0),
            diverged_by: self.diverged.map(|d| d.1),
            setpoint: config.setpoint,
            uncertainty: config.plant.uncertainty,
            inertia_scale: config.plant.inertia_scale,
            omega_r: config.plant.omega_r,
            dist_axes: config.plant.disturbance_axes,
            adapt: config.controller.adapt,
            barrier: config.controller.barrier,
            projection: config.controller.projection,
            epsilon: config.controller.epsilon,
            axes: self.metrics.finish().into(),
            faults: self.fault_judge.finish(self.faults.slots()),
        }
    }
}

/// What the controller side answers to a measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
// Returned by value in the control cycle: boxing the large variant would allocate there.
#[allow(clippy::large_enum_variant)]
pub enum Answer {
    /// The torque to apply, with the law's diagnostics.
    Torque(ControlOutput),
    /// The input was refused (invalid or out of order); nothing of it reached the law.
    Refused(StepError),
    /// The law could not stay finite, or its own state left [`DIVERGENCE_LIMIT`]: it stops.
    Diverged,
}

/// The controller half of the closed loop: the law, its missed-sample protocol (in
/// [`AttitudeController::step`]) and the divergence check.
#[derive(Debug, Clone)]
pub struct ControllerSide {
    config: ControllerConfig,
    controller: AttitudeController,
    dt: f64,
}

impl ControllerSide {
    /// A controller side at its initial state for a period of `dt` [s].
    pub fn new(config: &ControllerConfig, dt: f64) -> Result<ControllerSide, SimConfigError> {
        Ok(ControllerSide {
            config: *config,
            controller: AttitudeController::new(*config).map_err(SimConfigError::Controller)?,
            dt,
        })
    }

    /// Starts afresh (a new plant started its run over).
    pub fn restart(&mut self) {
        if let Ok(controller) = AttitudeController::new(self.config) {
            self.controller = controller;
        }
    }

    /// One control step on `input`.
    pub fn answer(&mut self, input: &ControlInput) -> Answer {
        match self.controller.step(self.dt, input) {
            Ok(output) if within_limit(&output) => Answer::Torque(output),
            Ok(_) | Err(StepError::NonFiniteOutput) => Answer::Diverged,
            Err(e) => Answer::Refused(e),
        }
    }
}

/// Whether the controller's evolving values stay within [`DIVERGENCE_LIMIT`].
fn within_limit(output: &ControlOutput) -> bool {
    let ok = |v: f64| v.is_finite() && v.abs() <= DIVERGENCE_LIMIT;
    output.axes.iter().all(|a| {
        [a.psi[0], a.psi[1], a.disturbance_estimate, a.h[0], a.h[1], a.h1, a.h2, a.xi_hat[0], a.xi_hat[1]]
            .into_iter()
            .all(ok)
    })
}

/// The summary of one run: its options, its length and the per-axis metrics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunReport {
    /// Why the run ended.
    pub exit_cause: ExitCause,
    /// Why the run ended, in words.
    pub exit_reason: String,
    /// Control law name.
    pub controller: String,
    /// Scenario name.
    pub scenario: String,
    /// Control rate [Hz].
    pub rate_hz: f64,
    /// Requested simulated time [s].
    pub duration: f64,
    /// Logged samples (N + 1 for a complete run).
    pub samples: u64,
    /// Samples at which the plant applied the miss policy's torque instead of a fresh one
    /// (missing, late or rejected).
    pub torques_replaced: u64,
    /// Samples for which the controller reported its diagnostics.
    pub reported_samples: u64,
    /// Whether the run stopped early on a non-finite or out-of-range state, torque or
    /// controller value.
    pub diverged: bool,
    /// Simulation time of the divergence [s].
    pub diverged_at: Option<f64>,
    /// Who found the divergence.
    pub diverged_by: Option<DivergedBy>,
    /// Set-points θd [rad].
    pub setpoint: [f64; 3],
    /// Whether the plant's matched uncertainty was on.
    pub uncertainty: bool,
    /// Plant inertia scale.
    pub inertia_scale: f64,
    /// Residual rotor speed [rad/s].
    pub omega_r: f64,
    /// Axes the disturbance acts on.
    pub dist_axes: attitude_plant::DisturbanceAxes,
    /// Adaptive-law signs.
    pub adapt: attitude_controller::Adaptation,
    /// Barrier-term form.
    pub barrier: attitude_controller::BarrierForm,
    /// Whether the projection of ĥ1, ĥ2 was on.
    pub projection: bool,
    /// Boundary layer ε.
    pub epsilon: f64,
    /// Per-axis metrics.
    pub axes: AxesMetrics,
    /// What the plant judged of each scheduled fault, in schedule order (absent without faults).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<FaultJudgement>,
}

/// Why an in-process simulation stopped with an error.
#[derive(Debug)]
pub enum SimulateError {
    /// The configuration was refused.
    Config(SimConfigError),
    /// Writing the time series failed.
    Io(io::Error),
}

impl core::fmt::Display for SimulateError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SimulateError::Config(e) => e.fmt(f),
            SimulateError::Io(e) => write!(f, "writing the time series failed: {e}"),
        }
    }
}

impl std::error::Error for SimulateError {}

/// The exit reason of a run the miss policy `abort` stopped.
pub fn aborted_reason(consecutive: u32, seq: u64) -> String {
    format!("aborted by the miss policy: {consecutive} consecutive torques missing or rejected at seq {seq}")
}

/// What [`simulate_observed`] shows of every sample as it runs: the plant before the
/// controller sees its measurement, the controller's answer, and the plant's step. Each
/// method does nothing unless implemented.
pub trait Observer {
    /// The plant at sample k, before the controller answers; `withheld`: the controller
    /// never sees this sample.
    fn measured(&mut self, _plant: &PlantSide, _withheld: bool) {}
    /// The controller's answer to the measurement of sample k.
    fn answered(&mut self, _measurement: &Measurement, _answer: &Answer) {}
    /// The `plant` stepped, given `fresh`.
    fn stepped(&mut self, _plant: &PlantSide, _fresh: Option<[f64; 3]>, _stepped: &Stepped) {}
}

/// Observes nothing.
impl Observer for () {}

/// Runs the closed loop in this process, handing every logged sample to `on_sample`; a run the
/// miss policy aborts is reported with the exit cause [`ExitCause::Aborted`].
pub fn simulate(config: &SimConfig, on_sample: impl FnMut(&Sample) -> io::Result<()>) -> Result<RunReport, SimulateError> {
    simulate_observed(config, on_sample, &mut ())
}

/// [`simulate`], showing every sample to `observer` as it runs.
pub fn simulate_observed(
    config: &SimConfig,
    mut on_sample: impl FnMut(&Sample) -> io::Result<()>,
    observer: &mut impl Observer,
) -> Result<RunReport, SimulateError> {
    let mut plant = PlantSide::new(config).map_err(SimulateError::Config)?;
    let mut controller = ControllerSide::new(&config.controller_config(), plant.period()).map_err(SimulateError::Config)?;
    let mut written = Ok(());
    let mut sink = |sample: &Sample| {
        if written.is_ok() {
            written = on_sample(sample);
        }
    };
    let aborted = loop {
        let measurement = plant.measurement();
        observer.measured(&plant, plant.withheld());
        // A withheld state never reaches the controller: nothing answers it.
        let answer = (!plant.withheld()).then(|| controller.answer(&measurement.input()));
        if let Some(answer) = &answer {
            observer.answered(&measurement, answer);
        }
        let (fresh, reported) = match answer {
            Some(Answer::Torque(output)) => (Some(output.torque), Some((measurement.k, output.axes))),
            Some(Answer::Refused(_)) => {
                plant.refuse_answer();
                (None, None)
            }
            None => (None, None),
            Some(Answer::Diverged) => {
                plant.end_diverged();
                break None;
            }
        };
        let stepped = plant.step(fresh, reported.as_slice(), &mut sink);
        if let Ok(stepped) = &stepped {
            observer.stepped(&plant, fresh, stepped);
        }
        match stepped {
            Ok(stepped) if stepped.progress == Progress::Continue => {}
            Ok(_) => break None,
            Err(aborted) => break Some(aborted_reason(aborted.consecutive, aborted.k)),
        }
    };
    plant.drain_all(&mut sink);
    written.map_err(SimulateError::Io)?;
    let mut report = plant.report(config);
    if let Some(reason) = aborted {
        report.exit_cause = ExitCause::Aborted;
        report.exit_reason = reason;
    }
    Ok(report)
}

/// Writes the time series as CSV: a header, then one row per control sample, each value in
/// Rust's shortest round-trip form so that a reader recovers the exact f64. Columns the
/// controller did not report are left empty.
pub struct CsvWriter<W: Write> {
    out: W,
}

/// The columns of each axis from the plant's own truth.
const CSV_TRUTH_COLUMNS: [&str; 6] = ["psi1", "psi2", "x1", "x2", "lambda1", "U"];

/// How the columns from the controller's diagnostics are named.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiagnosticsColumns {
    /// By the paper's symbols (`sim`: our own controller, in the same process).
    Paper,
    /// As what the controller reported (the plant process: any controller): `reported_u_bar`,
    /// `d_from_reported` (the plant's acceleration less the model with the reported u and Ξ̂),
    /// `reported_d_hat`, `reported_H1`, …
    Reported,
}

impl DiagnosticsColumns {
    /// The names of the columns from the diagnostics, per axis.
    fn names(self) -> [&'static str; 9] {
        match self {
            DiagnosticsColumns::Paper => ["u_bar", "d", "d_hat", "H1", "H2", "h1", "h2", "xi_hat1", "xi_hat2"],
            DiagnosticsColumns::Reported => [
                "reported_u_bar",
                "d_from_reported",
                "reported_d_hat",
                "reported_H1",
                "reported_H2",
                "reported_h1",
                "reported_h2",
                "reported_xi_hat1",
                "reported_xi_hat2",
            ],
        }
    }
}

impl<W: Write> CsvWriter<W> {
    /// Writes the header line, naming the diagnostics' columns by the paper's symbols, and
    /// returns the writer.
    pub fn new(out: W) -> io::Result<CsvWriter<W>> {
        CsvWriter::with_columns(out, DiagnosticsColumns::Paper)
    }

    /// Writes the header line, naming the diagnostics' columns as `columns` says, and returns
    /// the writer.
    pub fn with_columns(mut out: W, columns: DiagnosticsColumns) -> io::Result<CsvWriter<W>> {
        write!(out, "t")?;
        for axis in attitude_model::AXES {
            for column in CSV_TRUTH_COLUMNS.into_iter().chain(columns.names()) {
                write!(out, ",{}_{}", axis.name(), column)?;
            }
        }
        writeln!(out)?;
        Ok(CsvWriter { out })
    }

    /// Appends one sample as a row.
    pub fn write(&mut self, sample: &Sample) -> io::Result<()> {
        write!(self.out, "{}", sample.t)?;
        for (i, a) in sample.axes.iter().enumerate() {
            for v in [a.reference[0], a.reference[1], a.angle, a.rate, a.tracking_error, a.torque] {
                write!(self.out, ",{v}")?;
            }
            match (sample.reported, sample.lumped_disturbance(i)) {
                (Some(reported), Some(d)) => {
                    let c = &reported[i];
                    for v in [c.robust_input, d, c.disturbance_estimate, c.h[0], c.h[1], c.h1, c.h2, c.xi_hat[0], c.xi_hat[1]] {
                        write!(self.out, ",{v}")?;
                    }
                }
                _ => write!(self.out, ",,,,,,,,,")?,
            }
        }
        writeln!(self.out)
    }

    /// Flushes and returns the underlying writer.
    pub fn finish(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::actuation::MissPolicy;

    #[test]
    fn the_judge_ignores_what_the_controller_reports() {
        let config = SimConfig {
            duration: 0.5,
            ..SimConfig::default()
        };
        let run = |report: &dyn Fn(&ControlOutput) -> Option<[AxisDiagnostics; 3]>| {
            let mut plant = PlantSide::new(&config).unwrap();
            let mut controller = ControllerSide::new(&config.controller_config(), plant.period()).unwrap();
            loop {
                let m = plant.measurement();
                let Answer::Torque(output) = controller.answer(&m.input()) else { panic!("no torque") };
                let reported = report(&output).map(|diagnostics| (m.k, diagnostics));
                let stepped = plant.step(Some(output.torque), reported.as_slice(), |_| {}).unwrap();
                if stepped.progress != Progress::Continue {
                    plant.drain_all(|_| {});
                    return plant.report(&config);
                }
            }
        };
        let honest = run(&|o| Some(o.axes));
        let silent = run(&|_| None);
        let garbage = run(&|_| {
            Some([AxisDiagnostics {
                lambda1: 0.0,
                h1: 99.0,
                ..AxisDiagnostics::default()
            }; 3])
        });
        for other in [&silent, &garbage] {
            for ((_, a), (_, b)) in honest.axes.iter().zip(other.axes.iter()) {
                assert_eq!(
                    (a.rmse_lambda1, a.max_abs_lambda1, a.barrier_violated, a.max_abs_angle, a.angle_within_limit, a.effort, a.tv),
                    (b.rmse_lambda1, b.max_abs_lambda1, b.barrier_violated, b.max_abs_angle, b.angle_within_limit, b.effort, b.tv)
                );
            }
        }
        assert_eq!((honest.reported_samples, silent.reported_samples), (501, 0));
        assert_eq!(honest.axes.roll.reported_lambda1_max_difference, Some(0.0));
        assert_eq!(honest.axes.roll.reported_lambda1_disagreements, Some(0));
        assert_eq!((silent.axes.roll.do_rmse, silent.axes.roll.gains_final), (None, None));
        let difference = garbage.axes.roll.reported_lambda1_max_difference.unwrap();
        assert_eq!(difference, honest.axes.roll.max_abs_lambda1);
        // Reported λ1 = 0: wrong wherever the plant's own |λ1| exceeds the tolerance.
        let off = garbage.axes.roll.reported_lambda1_disagreements.unwrap();
        assert!(off > 400 && off <= 501, "{off}");
        // Every key that is null without diagnostics is one of the reported keys, and the
        // other way round (the time window of a shorter run aside).
        let json = serde_json::to_value(silent.axes.roll).unwrap();
        let nulls: Vec<&str> = json.as_object().unwrap().iter().filter(|(k, v)| v.is_null() && *k != "rmse_lambda1_after_4_5s").map(|(k, _)| k.as_str()).collect();
        assert_eq!(nulls.len(), metrics::REPORTED_KEYS.len(), "{nulls:?}");
        assert!(nulls.iter().all(|k| metrics::REPORTED_KEYS.contains(k)), "{nulls:?}");
    }

    #[test]
    fn diagnostics_that_never_come_leave_the_window_unreported() {
        let mut plant = PlantSide::new(&SimConfig::default()).unwrap();
        let mut logged = Vec::new();
        for _ in 0..DIAGNOSTICS_WINDOW + 10 {
            plant.step(Some([0.0; 3]), &[], |s| logged.push(s.k)).unwrap();
        }
        assert_eq!(logged, (0..10).collect::<Vec<u64>>());
        // A late report for a sample already logged is refused; one in the window is taken,
        // and settles every sample before it; a second one for it is refused.
        let report = |k: u64| (k, [AxisDiagnostics::default(); 3]);
        assert_eq!(plant.take_reports(&[report(3), report(20), report(20)], |s| logged.push(s.k)), 2);
        assert_eq!(logged.len(), 21);
    }

    #[test]
    fn diagnostics_taken_before_their_samples_step_wait_for_it() {
        // As a plant loop that takes diagnostics while it waits for the torque: the answer to
        // sample k can come with its diagnostics before k is stepped. The log is the same as
        // when they are taken after the step (sim's order); one for a later sample is refused.
        let config = SimConfig { duration: 0.05, ..SimConfig::default() };
        let (mut early, mut after) = (PlantSide::new(&config).unwrap(), PlantSide::new(&config).unwrap());
        let mut controller = ControllerSide::new(&config.controller_config(), early.period()).unwrap();
        let (mut early_log, mut after_log) = (Vec::new(), Vec::new());
        loop {
            let m = after.measurement();
            let Answer::Torque(out) = controller.answer(&m.input()) else { panic!("the law refused") };
            let reports = [(m.k, out.axes)];
            assert_eq!(early.take_reports(&[(m.k + 1, out.axes)], |s| early_log.push(*s)), 1);
            assert_eq!(early.take_reports(&reports, |s| early_log.push(*s)), 0);
            let stepped = early.advance(Some(out.torque)).unwrap();
            after.step(Some(out.torque), &reports, |s| after_log.push(*s)).unwrap();
            if stepped.progress != Progress::Continue {
                break;
            }
        }
        early.drain_all(|s| early_log.push(*s));
        after.drain_all(|s| after_log.push(*s));
        assert_eq!(early_log.len(), 51);
        assert!(early_log.iter().all(|s| s.reported.is_some()));
        assert_eq!(early_log, after_log);
    }

    #[test]
    fn a_torque_over_the_limit_is_replaced_by_the_miss_policy() {
        let config = SimConfig {
            actuation: Actuation {
                torque_limit: 1.0,
                on_miss: MissPolicy::Hold,
                miss_limit: 2,
            },
            ..SimConfig::default()
        };
        let mut plant = PlantSide::new(&config).unwrap();
        let mut applied = Vec::new();
        for fresh in [Some([0.5; 3]), None, Some([0.0, 1.5, 0.0]), Some([f64::NAN, 0.0, 0.0]), Some([0.25; 3])] {
            let s = plant.step(fresh, &[], |_| {}).unwrap();
            applied.push((s.refused, s.actuated.action, s.actuated.torque[0]));
        }
        use ActuationRejection::*;
        use MissAction::*;
        assert_eq!(
            applied,
            [(None, Fresh, 0.5), (None, HoldLast, 0.5), (Some(OverLimit), HoldLast, 0.5), (Some(NonFinite), Zero, 0.0), (None, Fresh, 0.25)]
        );
        assert_eq!((plant.worst_consecutive_misses(), plant.consecutive_misses()), (3, 0));
        assert_eq!(plant.report(&config).torques_replaced, 3);
    }

    #[test]
    fn simulate_applies_the_same_rule_and_can_abort() {
        let mut config = SimConfig {
            duration: 0.5,
            ..SimConfig::default()
        };
        // The default torques peak near 0.13 N·m: a 0.1 N·m limit rejects some of them, from a
        // controller that saturates at 1 N·m.
        config.actuation.torque_limit = 0.1;
        config.controller.torque_limit = Some(1.0);
        let held = simulate(&config, |_| Ok(())).unwrap();
        assert!(held.torques_replaced > 0, "{held:?}");
        config.actuation.on_miss = MissPolicy::Abort;
        let aborted = simulate(&config, |_| Ok(())).unwrap();
        assert_eq!(aborted.exit_cause, ExitCause::Aborted);
        assert!(aborted.exit_reason.starts_with("aborted by the miss policy: 3 consecutive"), "{}", aborted.exit_reason);
        assert!(aborted.samples > 0 && aborted.samples < held.samples, "{aborted:?}");
    }

    mod faults {
        use super::*;
        use crate::sim_config::{parse_fault, FaultSchedule};
        use attitude_plant::faults::normal;

        /// The torque every sample gets, so that the truth moves.
        const U: [f64; 3] = [0.01, -0.02, 0.03];

        fn config(specs: &[&str]) -> SimConfig {
            let mut faults = FaultSchedule::default();
            for spec in specs {
                faults.push(parse_fault(spec).unwrap()).unwrap();
            }
            SimConfig { duration: 0.02, faults, ..SimConfig::default() }
        }

        /// (truth, measurement, withheld) of samples 0..=20 under `specs`, each stepped with `U`.
        fn observed(specs: &[&str]) -> Vec<(AttitudeState, AttitudeState, bool)> {
            let mut plant = PlantSide::new(&config(specs)).unwrap();
            let mut seen = Vec::new();
            loop {
                seen.push((plant.truth(), plant.measurement().state, plant.withheld()));
                if plant.step(Some(U), &[], |_| {}).unwrap().progress != Progress::Continue {
                    return seen;
                }
            }
        }

        /// Samples 3 and 4: a window from 2.5 ms lasting 2 ms at 1 kHz (3 ms, 4 ms are in it).
        const WINDOW: &str = "start=0.0025,duration=0.002";

        fn in_window(k: usize) -> bool {
            k == 3 || k == 4
        }

        #[test]
        fn a_window_covers_the_samples_whose_time_is_in_it_in_whole_nanoseconds() {
            let spec = parse_fault(&format!("target=rate,type=bias,value=1,{WINDOW}")).unwrap();
            let covered: Vec<u64> = (0..10).filter(|&k| spec.covers(k, 1_000_000)).collect();
            assert_eq!(covered, [3, 4]);
            // [2 ms, 3 ms) holds sample 2 only: the end is open.
            let exact = parse_fault("target=rate,type=bias,value=1,start=0.002,duration=0.001").unwrap();
            assert_eq!((0..10).filter(|&k| exact.covers(k, 1_000_000)).collect::<Vec<u64>>(), [2]);
        }

        #[test]
        fn sensor_faults_change_only_the_measurement_by_their_formula() {
            let clean = observed(&[]);
            type Expect = fn(&[(AttitudeState, AttitudeState, bool)], usize) -> f64;
            let cases: [(&str, bool, usize, Expect); 6] = [
                ("target=rate,type=bias,value=0.5,axes=roll", true, 0, |s, k| s[k].0.rate[0] + 0.5),
                ("target=angle,type=scale,value=2,axes=pitch", false, 1, |s, k| 2.0 * s[k].0.angle[1]),
                ("target=angle,type=stuck,axes=yaw", false, 2, |s, _| s[2].0.angle[2]),
                ("target=rate,type=delay,value=2,axes=pitch", true, 1, |s, k| s[k - 2].0.rate[1]),
                ("target=rate,type=noise,value=0.1,axes=yaw,seed=9", true, 2, |s, k| s[k].0.rate[2] + 0.1 * normal(9, k as u64, 2)),
                ("target=angle,type=garbage,axes=roll", false, 0, |_, _| f64::NAN),
            ];
            for (spec, rate, axis, expect) in cases {
                let seen = observed(&[&format!("{spec},{WINDOW}")]);
                for (k, (truth, measured, withheld)) in seen.iter().enumerate() {
                    // The truth is untouched: the controller's answers are the same torque U.
                    assert_eq!(*truth, clean[k].0, "{spec}: the truth at {k}");
                    assert!(!withheld);
                    for (a, (&m, &t)) in measured.angle.iter().chain(&measured.rate).zip(truth.angle.iter().chain(&truth.rate)).enumerate() {
                        let faulted = in_window(k) && a == axis + if rate { 3 } else { 0 };
                        let want = if faulted { expect(&seen, k) } else { t };
                        assert!(m.to_bits() == want.to_bits() || (m.is_nan() && want.is_nan()), "{spec}: sample {k} value {a}: {m} vs {want}");
                    }
                }
            }
            let off = observed(&[&format!("target=angle,type=off,{WINDOW}")]);
            assert_eq!(off.iter().map(|s| s.2).collect::<Vec<_>>(), (0..=20).map(in_window).collect::<Vec<_>>());
        }

        /// The truth of samples 0..=20 under `specs` when the plant applies `torque(k)`.
        fn truths(specs: &[&str], torque: impl Fn(usize) -> [f64; 3]) -> Vec<AttitudeState> {
            let mut plant = PlantSide::new(&config(specs)).unwrap();
            let mut seen = Vec::new();
            loop {
                seen.push(plant.truth());
                if plant.step(Some(torque(seen.len() - 1)), &[], |_| {}).unwrap().progress != Progress::Continue {
                    return seen;
                }
            }
        }

        #[test]
        fn actuator_faults_change_only_what_the_airframe_gets_by_their_formula() {
            let u = |_: usize| U;
            type Torque = fn(usize) -> [f64; 3];
            let cases: [(&str, Torque); 3] = [
                ("type=effectiveness,value=0.5,axes=roll", |k| if in_window(k) { [0.5 * U[0], U[1], U[2]] } else { U }),
                ("type=offset,value=0.25,axes=pitch", |k| if in_window(k) { [U[0], U[1] + 0.25, U[2]] } else { U }),
                ("type=limit,value=0.015,axes=roll+yaw", |k| if in_window(k) { [0.01, U[1], 0.015] } else { U }),
            ];
            for (spec, equivalent) in cases {
                let faulted = truths(&[&format!("target=actuator,{spec},{WINDOW}")], u);
                assert_eq!(faulted, truths(&[], equivalent), "{spec}");
            }
            // Stuck holds the torque of the sample before the window, not the one commanded.
            let stuck = truths(&["target=actuator,type=stuck,axes=roll,start=0.0025,duration=0.002"], |k| [k as f64 * 1e-3, 0.0, 0.0]);
            let held = truths(&[], |k| [if in_window(k) { 2e-3 } else { k as f64 * 1e-3 }, 0.0, 0.0]);
            assert_eq!(stuck, held);
        }

        #[test]
        fn link_faults_drop_states_and_torques_as_the_miss_policy_sees_them() {
            let mut plant = PlantSide::new(&config(&[&format!("target=torque_link,type=drop,value=1,{WINDOW}"), "target=state_link,type=drop,value=1,start=0.010,duration=0.001"])).unwrap();
            let mut dropped = Vec::new();
            let mut withheld = Vec::new();
            loop {
                withheld.push(plant.withheld());
                let stepped = plant.step(Some(U), &[], |_| {}).unwrap();
                if stepped.torque_dropped {
                    assert_ne!(stepped.actuated.action, MissAction::Fresh, "a dropped torque is a miss");
                    dropped.push(stepped.k);
                }
                if stepped.progress != Progress::Continue {
                    break;
                }
            }
            assert_eq!(dropped, [3, 4]);
            // A delay of two periods: samples 3 and 4 get the answers to 1 and 2.
            let ramp = |k: usize| [k as f64 * 1e-3, 0.0, 0.0];
            let delayed = truths(&[&format!("target=torque_link,type=delay,value=2,{WINDOW}")], ramp);
            assert_eq!(delayed, truths(&[], |k| ramp(if in_window(k) { k - 2 } else { k })));
            assert_eq!(withheld.iter().enumerate().filter(|(_, w)| **w).map(|(k, _)| k).collect::<Vec<_>>(), [10]);
            // A state delay of two: samples 3 and 4 carry what 1 and 2 measured (state,
            // set-point, applied torque, reference) under their own number and time.
            let measurements = |specs: &[&str]| {
                let mut plant = PlantSide::new(&config(specs)).unwrap();
                let mut seen = vec![plant.measurement()];
                while !plant.withheld() && plant.step(Some(ramp(seen.len() - 1)), &[], |_| {}).unwrap().progress == Progress::Continue {
                    seen.push(plant.measurement());
                }
                assert!(!plant.withheld(), "a delayed state is published");
                seen
            };
            let clean = measurements(&[]);
            let late = measurements(&[&format!("target=state_link,type=delay,value=2,{WINDOW}")]);
            for (k, m) in late.iter().enumerate() {
                let want = if in_window(k) { Measurement { k: k as u64, t: clean[k].t, ..clean[k - 2] } } else { clean[k] };
                assert_eq!(*m, want, "sample {k}");
            }
            assert_ne!(late[3].state, clean[3].state);
            // From sample 0 it does not reach before sample 0.
            let early = measurements(&["target=state_link,type=delay,value=5,start=0,duration=0.003"]);
            assert_eq!(early[..3].iter().map(|m| (m.k, m.state)).collect::<Vec<_>>(), [0, 1, 2].map(|k| (k, clean[0].state)));
            // With p = 0.3 the drops are the generator's, the same in every run.
            let spec = parse_fault("target=state_link,type=drop,value=0.3,start=0,duration=1,seed=5").unwrap();
            let drops = (0..1000).filter(|&k| attitude_plant::faults::dropped(spec.seed, k, spec.value)).count();
            assert!((230..370).contains(&drops), "{drops} of 1000 at p = 0.3");
        }

        #[test]
        fn a_bad_fault_spec_names_its_field() {
            for (spec, says) in [
                ("target=rate,type=bais,start=0,duration=1", "unknown variant `bais`"),
                ("target=rate,type=bias,value=1,duration=1", "missing field `start`"),
                ("target=rate,type=delay,value=1.5,start=0,duration=1", "value of a delay"),
                ("target=actuator,type=noise,value=1,start=0,duration=1", "type does not fit the target"),
                ("target=rate,type=bias,value=1,start=0,duration=0", "duration must be"),
                ("target=rate,type=bias,value=1,axes=roll+tail,start=0,duration=1", "unknown axis `tail`"),
                ("target=rate,type=bias,value=x,start=0,duration=1", "value must be a number"),
                ("target=rate,type=bias,start=0,start=1,duration=1", "start is given twice"),
            ] {
                let err = parse_fault(spec).unwrap_err();
                assert!(err.contains(says), "{spec}: {err}");
            }
            let mut c = config(&[]);
            c.faults.push(parse_fault("target=rate,type=bias,value=1,start=0,duration=1").unwrap()).unwrap();
            c.faults.0[0].as_mut().unwrap().value = f64::NAN;
            assert_eq!(c.validate().unwrap_err().to_string(), "faults[0].value must be finite");
        }

        #[test]
        fn no_fault_leaves_the_run_as_it_was_and_a_schedule_survives_the_toml() {
            let with = config(&["target=rate,type=noise,value=0.01,start=0.001,duration=0.005,seed=3", "target=actuator,type=limit,value=0.1,axes=yaw,start=0,duration=1"]);
            assert_eq!(SimConfig::from_toml(&with.to_toml()).unwrap(), with);
            assert!(!SimConfig::default().to_toml().contains("faults"));
        }
    }
}
