//! Conversions between the bridge's wire samples (plain arrays) and the libraries' types: the
//! only place that knows both.

use crate::exit::{reported, ReportedRun};
use crate::processes::{ControllerTape, PlantTape, PlantWorld, ProcessControl, ProcessError, RecordedControl, RecordedWorld, SampleLog, StepFacts};
use crate::recording::world::PaperMessages;
use crate::settings::Settings;
use attitude_closed_loop::sim_config::SimConfig;
use attitude_closed_loop::{Answer, ControllerSide, FaultedWorld, Measurement, PaperAnswer, PaperWorld, PlantSide, RunReport};
use attitude_controller::{AxisDiagnostics, ControlInput, ControlOutput, StepError};
use attitude_model::AttitudeState;
use attitude_plant::faults::{FaultSpec, FaultTarget, FaultType, InjectError};
use attitude_wire::fault_control::{
    FaultRequest, FaultResponse, FaultSpecWire, FAULT_CONTROL_VERSION, FAULT_OP_ADD, FAULT_OP_CLEAR, FAULT_OP_LIST, FAULT_STATUS_OK,
    FAULT_STATUS_REFUSED,
};
use attitude_wire::header::CommandWire;
use attitude_wire::samples::{
    AxisDiagnosticsWire, DiagnosticsSample, IdentitySample, JudgeDescription, PaperWire, StateSample, TorqueSample, OUR_CONTROLLER_NAME,
    STATE_FLAG_APPLIED, TORQUE_STATUS_DIVERGED, TORQUE_STATUS_OK, TORQUE_STATUS_STATE_REJECTED,
};
use attitude_wire::statistics::TrackingStats;

/// Simulation time `t` [s] in whole nanoseconds.
pub fn nanos(t: f64) -> u64 {
    (t * 1e9).round() as u64
}

/// The state sample of a measurement under the run's `judge`, published at `t_pub_ns` with the
/// extra `flags`.
pub fn state_sample(m: &Measurement, judge: &JudgeDescription, period_ns: u64, t_pub_ns: u64, flags: u32) -> StateSample {
    StateSample {
        flags: flags | if m.applied_torque.is_some() { STATE_FLAG_APPLIED } else { 0 },
        seq: m.k,
        t_sim_ns: nanos(m.t),
        t_pub_ns,
        period_ns,
        angle: m.state.angle,
        rate: m.state.rate,
        applied_torque: m.applied_torque.unwrap_or([0.0; 3]),
        setpoint: m.setpoint,
        reference_angle: m.reference.map(|psi| psi[0]),
        reference_rate: m.reference.map(|psi| psi[1]),
        barrier: judge.barrier,
        angle_limit: judge.angle_limit,
        torque_limit: judge.torque_limit,
        inertia: judge.inertia,
        arm_length: judge.arm_length,
        ..StateSample::blank()
    }
}

/// The controller's input from a (validated) state sample.
pub fn control_input(s: &StateSample) -> ControlInput {
    ControlInput { sample: s.seq, state: AttitudeState { angle: s.angle, rate: s.rate }, setpoint: s.setpoint, applied_torque: s.applied() }
}

/// The torque sample answering `state` with the controller side's answer.
pub fn torque_sample(state: &StateSample, t_pub_ns: u64, answer: &PaperAnswer) -> TorqueSample {
    match answer {
        Answer::Command(output) => TorqueSample::answer(state, t_pub_ns, TORQUE_STATUS_OK, output.torque),
        Answer::Refused(_) => TorqueSample::answer(state, t_pub_ns, TORQUE_STATUS_STATE_REJECTED, [0.0; 3]),
        Answer::Diverged => TorqueSample::answer(state, t_pub_ns, TORQUE_STATUS_DIVERGED, [0.0; 3]),
    }
}

fn axis_to_wire(d: &AxisDiagnostics) -> AxisDiagnosticsWire {
    AxisDiagnosticsWire {
        lambda1: d.lambda1,
        lambda2: d.lambda2,
        psi: d.psi,
        sliding: d.sliding,
        robust_input: d.robust_input,
        mrac_input: d.mrac_input,
        disturbance_estimate: d.disturbance_estimate,
        h: d.h,
        h1: d.h1,
        h2: d.h2,
        xi_hat: d.xi_hat,
        projection_hit: u32::from(d.projection_hit),
        reserved: 0,
    }
}

fn axis_from_wire(d: &AxisDiagnosticsWire) -> AxisDiagnostics {
    AxisDiagnostics {
        lambda1: d.lambda1,
        lambda2: d.lambda2,
        psi: d.psi,
        sliding: d.sliding,
        robust_input: d.robust_input,
        mrac_input: d.mrac_input,
        disturbance_estimate: d.disturbance_estimate,
        h: d.h,
        h1: d.h1,
        h2: d.h2,
        xi_hat: d.xi_hat,
        projection_hit: d.projection_hit != 0,
    }
}

/// The diagnostics sample of state `seq`.
pub fn diagnostics_sample(seq: u64, t_pub_ns: u64, axes: &[AxisDiagnostics; 3]) -> DiagnosticsSample {
    DiagnosticsSample::new(seq, t_pub_ns, axes.each_ref().map(axis_to_wire))
}

/// The per-axis diagnostics a (validated) diagnostics sample carries.
pub fn reported_axes(sample: &DiagnosticsSample) -> [AxisDiagnostics; 3] {
    sample.axes.each_ref().map(axis_from_wire)
}

// A fault-service response lists the plant's whole schedule.
const _: () = assert!(attitude_wire::fault_control::FAULT_SLOTS == attitude_plant::faults::MAX_FAULTS);

/// A fault on the fault service's wire.
pub fn fault_wire(spec: &FaultSpec) -> FaultSpecWire {
    FaultSpecWire {
        target: spec.target.code(),
        kind: spec.kind.code(),
        axes: spec.axes.iter().enumerate().map(|(i, &on)| u32::from(on) << i).sum::<u32>()
            | spec.rotors.iter().enumerate().map(|(i, &on)| u32::from(on) << (ROTOR_BITS + i as u32)).sum::<u32>(),
        present: 1,
        value: spec.value,
        seed: spec.seed,
        start: spec.start,
        duration: spec.duration,
    }
}

/// Where a rotor fault's rotors 1..4 are in the wire's `axes`: bits 8 to 11.
const ROTOR_BITS: u32 = 8;

/// The fault a wire fault describes, if its codes are known (checked further by
/// [`FaultSpec::validate`]).
pub fn fault_from_wire(w: &FaultSpecWire) -> Option<FaultSpec> {
    Some(FaultSpec {
        target: FaultTarget::from_code(w.target)?,
        kind: FaultType::from_code(w.kind)?,
        value: w.value,
        axes: [0, 1, 2].map(|i| w.axes & (1 << i) != 0),
        start: w.start,
        duration: w.duration,
        seed: w.seed,
        rotors: [0, 1, 2, 3].map(|i| w.axes & (1 << (ROTOR_BITS + i)) != 0),
    })
}

/// The plant side's answer to a request of the fault service (between cycles: no allocation).
pub fn answer_fault_request<W: FaultedWorld>(plant: &mut PlantSide<W>, request: &FaultRequest) -> FaultResponse {
    let slots = |plant: &PlantSide<W>| plant.fault_slots().map(|s| s.as_ref().map_or(FaultSpecWire::default(), fault_wire));
    let period_ns = plant.period_ns();
    let refused = |plant: &PlantSide<W>, parts: &[&str]| FaultResponse::new(FAULT_STATUS_REFUSED, plant.index(), period_ns, slots(plant), parts);
    if request.version != FAULT_CONTROL_VERSION {
        return refused(plant, &["another version of the fault service; this plant speaks version 1"]);
    }
    match request.op {
        FAULT_OP_ADD => {
            let Some(spec) = fault_from_wire(&request.spec) else {
                return refused(plant, &["unknown target or type code"]);
            };
            match plant.inject(spec) {
                Ok(first) => FaultResponse::new(FAULT_STATUS_OK, first, period_ns, slots(plant), &[]),
                Err(InjectError::Invalid(e)) => refused(plant, &[e.field, " ", e.requirement]),
                Err(InjectError::Full) => refused(plant, &["the plant holds 16 faults already"]),
            }
        }
        FAULT_OP_CLEAR => {
            plant.clear_live_faults();
            FaultResponse::new(FAULT_STATUS_OK, plant.index(), period_ns, slots(plant), &[])
        }
        FAULT_OP_LIST => FaultResponse::new(FAULT_STATUS_OK, plant.index(), period_ns, slots(plant), &[]),
        _ => refused(plant, &["unknown operation"]),
    }
}

/// The paper's airframe in the plant process.
impl PlantWorld for PaperWorld {
    type Wire = PaperWire;
    type Run = ReportedRun;
    type Log = SampleLog;
    type Tape = PlantTape;

    fn config(settings: &Settings) -> Result<SimConfig, ProcessError> {
        Ok(settings.config)
    }

    fn run(summary: RunReport) -> ReportedRun {
        reported(summary)
    }

    fn state_sample(plant: &PlantSide<PaperWorld>, m: &Measurement, t_pub_ns: u64, flags: u32) -> StateSample {
        state_sample(m, &plant.judge(), plant.period_ns(), t_pub_ns, flags)
    }

    fn reported(sample: &DiagnosticsSample) -> [AxisDiagnostics; 3] {
        reported_axes(sample)
    }

    fn tracking(plant: &PlantSide<PaperWorld>, t: f64, m: &Measurement, applied: &[f64; 3]) -> TrackingStats {
        let judge = plant.judge();
        TrackingStats {
            t,
            angle: plant.truth().angle,
            setpoint: m.setpoint,
            reference: plant.reference().map(|p| p[0]),
            torque: *applied,
            angle_limit: judge.angle_limit,
            torque_limit: judge.torque_limit[0],
        }
    }

    fn answer_fault(plant: &mut PlantSide<PaperWorld>, request: &FaultRequest) -> FaultResponse {
        answer_fault_request(plant, request)
    }

    fn fault_spec(plant: &PlantSide<PaperWorld>, slot: usize) -> Option<FaultSpec> {
        plant.fault_slots().get(slot).copied().flatten()
    }
}

/// Our three laws in the controller process.
impl ProcessControl for ControllerSide {
    type Wire = PaperWire;
    type Input = ControlInput;
    type Output = ControlOutput;
    type Refusal = StepError;
    type Tape = ControllerTape;

    fn new(settings: &Settings) -> Result<ControllerSide, ProcessError> {
        ControllerSide::new(&settings.config.controller_config(), settings.config.period()).map_err(|e| ProcessError::Config(e.into()))
    }

    fn identity(&self) -> IdentitySample {
        let config = self.config();
        IdentitySample::new(OUR_CONTROLLER_NAME, config.law.name(), env!("CARGO_PKG_VERSION"), &config.summary())
    }

    fn command_limit(&self) -> Option<f64> {
        self.config().torque_limit
    }

    fn restart(&mut self) {
        ControllerSide::restart(self);
    }

    fn input(state: &StateSample) -> ControlInput {
        control_input(state)
    }

    fn next_input(input: &ControlInput) -> ControlInput {
        ControlInput { sample: input.sample.saturating_add(1), ..*input }
    }

    fn answer(&mut self, input: &ControlInput) -> PaperAnswer {
        ControllerSide::answer(self, input)
    }

    fn command_sample(state: &StateSample, t_pub_ns: u64, answer: &PaperAnswer) -> TorqueSample {
        torque_sample(state, t_pub_ns, answer)
    }

    fn diagnostics_sample(seq: u64, t_pub_ns: u64, output: &ControlOutput) -> DiagnosticsSample {
        diagnostics_sample(seq, t_pub_ns, &output.axes)
    }

    fn facts(output: &ControlOutput) -> StepFacts {
        StepFacts { missed: output.missed, saturated: output.saturated.contains(&true), rejoined: output.rejoined }
    }
}

/// Its runs are recorded and replayed.
impl RecordedWorld for PaperWorld {
    type Messages = PaperMessages;
}

/// Its runs are recorded and replayed.
impl RecordedControl for ControllerSide {
    type Messages = PaperMessages;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diagnostics_and_states_survive_the_wire_bit_for_bit() {
        let mut axes = [AxisDiagnostics::default(); 3];
        axes[1].h = [-15.000000000000002, -1.0];
        axes[2].projection_hit = true;
        axes[0].disturbance_estimate = 1.0 / 3.0;
        let wire = diagnostics_sample(7, 456, &axes);
        assert_eq!((wire.seq, wire.t_pub_ns), (7, 456));
        assert_eq!(reported_axes(&wire), axes);
        let m = Measurement {
            k: 3,
            t: 0.003,
            state: AttitudeState { angle: [0.1, -1e-300, 0.2], rate: [f64::MIN_POSITIVE, 0.0, -0.5] },
            setpoint: [0.3, 0.25, 0.2],
            applied_torque: Some([0.01, 0.0, -0.02]),
            reference: [[0.01, 0.1], [0.02, 0.2], [0.03, -0.3]],
        };
        let judge = JudgeDescription { barrier: [0.05, 0.035, 0.01], arm_length: 0.225, ..JudgeDescription::default() };
        let s = state_sample(&m, &judge, 1_000_000, 99, 0);
        assert_eq!((s.t_sim_ns, s.period_ns, s.flags), (3_000_000, 1_000_000, STATE_FLAG_APPLIED));
        assert_eq!((s.reference_angle, s.reference_rate), ([0.01, 0.02, 0.03], [0.1, 0.2, -0.3]));
        assert_eq!(s.judge(), judge);
        assert_eq!(control_input(&s), m.input());
    }

    #[test]
    fn a_rehearsal_runs_the_whole_law() {
        let config = SimConfig::default();
        let mut real = ControllerSide::new(&config.controller_config(), config.period()).unwrap();
        let input = <ControllerSide as ProcessControl>::input(&StateSample { seq: 7, angle: [0.01, -0.02, 0.005], ..StateSample::blank() });
        assert!(matches!(real.answer(&input), Answer::Command(_)));
        let mut scratch = real.clone();
        // The last input again is refused before any of the law runs: it would warm nothing.
        assert!(matches!(scratch.clone().answer(&input), Answer::Refused(_)));
        assert!(matches!(scratch.answer(&ControllerSide::next_input(&input)), Answer::Command(_)));
    }
}
