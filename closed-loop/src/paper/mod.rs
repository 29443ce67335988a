//! The paper's world: its 3-axis airframe (Eq. 1–2) taking body torques, with perfect angles
//! and rates measured through the sensor faults, judged per axis against the reference model's
//! trajectory (formulation Section 6), and its controller, our three laws.

mod controller;
mod report;

pub use controller::{ControllerSide, PaperAnswer};
pub use report::{LawSettings, RunReport, TrackingVerdict};

use crate::actuation::{Actuation, ActuationRejection};
use crate::fault_judge::{FaultJudge, SampleTorque};
use crate::metrics::{AxisSample, JudgeSpec, MetricsAccumulator, Sample};
use crate::sim_config::{SimConfig, SimConfigError};
use crate::world::{FaultedWorld, Logged, LoopEnd, Timing, World};
use crate::{PlantSide, DIVERGENCE_LIMIT};
use attitude_controller::{AxisDiagnostics, ControlInput, Design};
use attitude_model::{AttitudeState, Reference};
use attitude_plant::faults::{FaultSpec, FaultSpecError, FaultTarget, Faults, InjectError, MAX_FAULTS};
use attitude_plant::Plant;
use attitude_wire::samples::JudgeDescription;

// A fault's window edges are one bit per slot of a u16.
const _: () = assert!(MAX_FAULTS <= u16::BITS as usize);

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
        ControlInput { sample: self.k, state: self.state, setpoint: self.setpoint, applied_torque: self.applied_torque }
    }
}

/// What the controller reported for sample `k`: its law's diagnostics per axis.
pub type Report = (u64, [AxisDiagnostics; 3]);

impl Logged for Sample {
    type Diagnostics = [AxisDiagnostics; 3];

    fn k(&self) -> u64 {
        self.k
    }

    fn is_reported(&self) -> bool {
        self.reported.is_some()
    }

    fn attach(&mut self, diagnostics: [AxisDiagnostics; 3]) {
        self.reported = Some(diagnostics);
    }
}

/// The paper's 3-axis airframe with its reference trajectory, faults, actuator limit and
/// judge.
#[derive(Debug, Clone)]
pub struct PaperWorld {
    plant: Plant,
    actuation: Actuation,
    reference: Reference,
    setpoint: [f64; 3],
    timing: Timing,
    metrics: MetricsAccumulator,
    faults: Faults,
    fault_judge: FaultJudge,
    /// The disturbance over the period of sample `.1`, if [`World::prepare`] evaluated it.
    disturbance: (Vec<[f64; 3]>, Option<u64>),
    judge: JudgeDescription,
}

impl PaperWorld {
    /// The plant's reference ψ = [ψ1, ψ2] per axis now.
    pub fn reference(&self) -> [[f64; 2]; 3] {
        self.reference.psi()
    }

    /// What the judge holds the controller to, and the airframe's nominal parameters: the same
    /// at every sample of the run.
    pub fn judge_description(&self) -> JudgeDescription {
        self.judge
    }
}

impl World for PaperWorld {
    type Config = SimConfig;
    type Error = SimConfigError;
    type State = AttitudeState;
    type Measurement = Measurement;
    type Command = [f64; 3];
    type Refusal = ActuationRejection;
    type Diagnostics = [AxisDiagnostics; 3];
    type Sample = Sample;
    type Summary = RunReport;

    fn new(config: &SimConfig) -> Result<PaperWorld, SimConfigError> {
        config.validate()?;
        for (index, spec) in config.faults.iter().enumerate() {
            check_paper_fault(spec).map_err(|error| SimConfigError::Fault { index, error })?;
        }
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
        let airframe = &config.plant.airframe;
        Ok(PaperWorld {
            disturbance: (vec![[0.0; 3]; plant.disturbance_evaluations()], None),
            plant,
            actuation: config.actuation,
            reference,
            setpoint: config.setpoint,
            timing: Timing {
                dt: config.period(),
                period_ns: config.period_ns(),
                intervals: config.intervals(),
                on_miss: config.actuation.on_miss,
                miss_limit: config.actuation.miss_limit,
            },
            metrics: MetricsAccumulator::new(&spec, config.period()),
            faults: Faults::new(config.faults.0, config.period_ns(), config.plant.initial),
            fault_judge: FaultJudge::new(config.period_ns(), spec.barrier),
            judge: JudgeDescription {
                barrier: spec.barrier,
                angle_limit: spec.angle_limit,
                torque_limit: [config.actuation.torque_limit; 3],
                inertia: [airframe.ix, airframe.iy, airframe.iz],
                arm_length: airframe.arm_length,
            },
        })
    }

    fn timing(&self) -> Timing {
        self.timing
    }

    fn truth(&self) -> AttitudeState {
        self.plant.state()
    }

    /// The truth through the sensor faults in their windows.
    fn measure(&self, k: u64, t: f64, applied: Option<[f64; 3]>) -> Measurement {
        Measurement {
            k,
            t,
            state: self.faults.measure(k, &self.plant.state()),
            setpoint: self.setpoint,
            applied_torque: applied,
            reference: self.reference.psi(),
        }
    }

    fn renumber(m: &Measurement, k: u64, t: f64) -> Measurement {
        Measurement { k, t, ..*m }
    }

    /// Evaluates the disturbance over sample `k`'s period, which the step then only integrates.
    fn prepare(&mut self, k: u64) {
        let (table, prepared) = &mut self.disturbance;
        if *prepared != Some(k) {
            let dt = self.timing.dt;
            self.plant.period_disturbance(k as f64 * dt, dt, table).expect("the table is sized by its plant");
            *prepared = Some(k);
        }
    }

    fn check(&self, torque: &[f64; 3]) -> Result<[f64; 3], ActuationRejection> {
        self.actuation.check(torque)
    }

    fn zero(&self) -> [f64; 3] {
        [0.0; 3]
    }

    fn command_bounded(&self, torque: &[f64; 3]) -> bool {
        torque.iter().all(|u| u.is_finite() && u.abs() <= DIVERGENCE_LIMIT)
    }

    /// The truth at sample `k`, with the true acceleration under what the airframe gets: the
    /// torque through the actuator faults.
    fn log(&self, k: u64, t: f64, torque: &[f64; 3], reported: Option<[AxisDiagnostics; 3]>) -> Sample {
        let x = self.plant.state();
        let airframe = self.faults.actuate(k, torque);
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
        Sample { k, t, axes, reported }
    }

    fn judge(&mut self, sample: &Sample, applied: bool, fate: SampleTorque) {
        self.metrics.add_truth(sample, applied);
        let lambda1 = sample.axes.map(|a| a.tracking_error);
        let angle = sample.axes.map(|a| a.angle);
        self.fault_judge.add(self.faults.slots(), sample.k, &lambda1, &angle, fate);
    }

    fn judge_reported(&mut self, sample: &Sample) {
        self.metrics.add_reported(sample);
    }

    fn step(&mut self, k: u64, t: f64, torque: &[f64; 3]) -> bool {
        let airframe = self.faults.actuate(k, torque);
        self.plant.advance_with(t, self.timing.dt, &airframe, &self.disturbance.0).expect("the table is sized by its plant");
        self.faults.applied(&airframe);
        self.faults.advance(k, &self.plant.state());
        self.reference.advance(&self.setpoint, self.timing.dt);
        self.plant.state().is_bounded_by(DIVERGENCE_LIMIT)
    }

    fn ended(&mut self, k: u64, aborted: bool) {
        self.fault_judge.ended_at(self.faults.slots(), k, aborted);
    }

    fn summary(&self, config: &SimConfig, end: &LoopEnd) -> RunReport {
        RunReport::new(config, end, &self.metrics, self.fault_judge.finish(self.faults.slots()))
    }

    fn schedule(&self) -> Option<&Faults<[f64; 3]>> {
        Some(&self.faults)
    }

    fn schedule_mut(&mut self) -> Option<&mut Faults<[f64; 3]>> {
        Some(&mut self.faults)
    }
}

/// Whether the paper's airframe takes `spec`: every target but the quadrotor's rotors, IMU and
/// pose fix.
pub fn check_paper_fault(spec: &FaultSpec) -> Result<(), FaultSpecError> {
    match spec.target {
        FaultTarget::Rotor | FaultTarget::Gyro | FaultTarget::Accel | FaultTarget::PoseFix => Err(FaultSpecError {
            field: "target",
            requirement: "rotor, gyro, accel and pose_fix are the quadrotor's; the paper's airframe has the actuator, angle and rate",
        }),
        _ => Ok(()),
    }
}

/// Its faults are the schedule's, every target but the quadrotor's.
impl FaultedWorld for PaperWorld {
    fn fault_slots(&self) -> &[Option<FaultSpec>; MAX_FAULTS] {
        self.faults.slots()
    }

    fn inject(&mut self, spec: FaultSpec, k: u64) -> Result<u64, InjectError> {
        check_paper_fault(&spec).map_err(InjectError::Invalid)?;
        self.faults.add_live(spec, k)
    }

    fn end_live_faults(&mut self, k: u64) {
        self.faults.end_live(k);
    }
}

/// The paper world's operations on a running plant side that only it has.
impl PlantSide<PaperWorld> {
    /// The plant's reference ψ = [ψ1, ψ2] per axis at the current sample.
    pub fn reference(&self) -> [[f64; 2]; 3] {
        self.world().reference()
    }

    /// What the judge holds the controller to, and the airframe's nominal parameters.
    pub fn judge(&self) -> JudgeDescription {
        self.world().judge_description()
    }
}
