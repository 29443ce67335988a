//! The quadrotor in the two processes: its samples to and from the closed loop's types, its
//! plant ([`PlantWorld`] for [`QuadrotorWorld`]) and its controller ([`ProcessControl`] for the
//! flight stack).

use crate::codec::{answer_fault_request, nanos};
use crate::exit::ExitCause;
use crate::processes::{
    ControllerTape, PlantTape, PlantWorld, ProcessControl, ProcessError, ProcessRun, RecordedControl, RecordedWorld, SampleLog, StepFacts,
};
use crate::recording::world::QuadrotorMessages;
use crate::sample_csv::FlightCsv;
use crate::settings::{Settings, SettingsError};
use attitude_closed_loop::quadrotor::{
    FlightControl, FlightDiagnostics, QuadMeasurement, QuadSample, QuadrotorRun, QuadrotorRunError, QuadrotorSummary, QuadrotorWorld,
};
use attitude_closed_loop::sim_config::SimConfigError;
use attitude_closed_loop::{Answer, PlantSide};
use attitude_controller::flight::estimator::{ImuReading, PoseFix, Sensed};
use attitude_controller::flight::mixer::Saturation;
use attitude_controller::flight::outer::Setpoint;
use attitude_controller::flight::stack::{FlightInput, FlightOutput};
use attitude_controller::StepError;
use attitude_plant::faults::FaultSpec;
use attitude_plant::quadrotor::Layout;
use attitude_wire::fault_control::{FaultRequest, FaultResponse};
use attitude_wire::header::CommandWire;
use attitude_wire::quadrotor::{
    FlightDiagnosticsSample, QuadrotorStateSample, QuadrotorWire, RotorSample, LAYOUT_PLUS, LAYOUT_X, MIXER_COLLECTIVE, MIXER_ROLL_PITCH,
    MIXER_ROTOR1_AT_LIMIT, MIXER_YAW, QUADROTOR_WIRE_VERSION, QUAD_FLAG_ATTITUDE, QUAD_FLAG_FIX, QUAD_FLAG_IMU,
};
use attitude_wire::samples::{
    IdentitySample, OUR_CONTROLLER_NAME, STATE_FLAG_APPLIED, TORQUE_STATUS_DIVERGED, TORQUE_STATUS_OK, TORQUE_STATUS_STATE_REJECTED,
};
use attitude_wire::statistics::TrackingStats;
use serde::{Deserialize, Serialize};
use std::io::BufWriter;

impl From<QuadrotorRunError> for SettingsError {
    /// The airframe's refusal as the `[quadrotor]` table's; the flight stack's in words.
    fn from(e: QuadrotorRunError) -> SettingsError {
        match e {
            QuadrotorRunError::Airframe(e) => SettingsError::Quadrotor(e),
            QuadrotorRunError::Flight(e) => SettingsError::Parse(format!("flight stack: {e}")),
            e @ (QuadrotorRunError::PoseFix(_) | QuadrotorRunError::NoImu) => SettingsError::Parse(e.to_string()),
            QuadrotorRunError::Fault(index, error) => SettingsError::Loop(SimConfigError::Fault { index, error }),
        }
    }
}

/// A quadrotor run as the plant process reports it: the judgement, who was judged, and how the
/// process ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlightRun {
    /// `quadrotor`.
    pub world: String,
    /// How the process ended.
    pub exit_cause: ExitCause,
    /// Why, in words.
    pub exit_reason: String,
    /// The law named by the controller's identity (`unknown` without one).
    pub judged_law: String,
    /// The judge's summary.
    #[serde(flatten)]
    pub summary: QuadrotorSummary,
}

impl ProcessRun for FlightRun {
    fn to_json(&self) -> serde_json::Result<serde_json::Value> {
        serde_json::to_value(self)
    }
    fn from_json(value: serde_json::Value) -> serde_json::Result<FlightRun> {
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
        self.judged_law = law;
    }
}

/// The state sample of measurement `m` of `run`, with the extra `flags`.
pub fn quadrotor_state(run: &QuadrotorRun, m: &QuadMeasurement, period_ns: u64, t_pub_ns: u64, flags: u32) -> QuadrotorStateSample {
    let a = &run.airframe;
    let sp = &m.reference.setpoint;
    let mut flags = flags;
    let bits = [
        (m.applied.is_some(), STATE_FLAG_APPLIED),
        (m.imu.is_some(), QUAD_FLAG_IMU),
        (m.reference.attitude.is_some(), QUAD_FLAG_ATTITUDE),
        (m.fix.is_some(), QUAD_FLAG_FIX),
    ];
    for (set, bit) in bits {
        flags |= if set { bit } else { 0 };
    }
    let fix = m.fix.unwrap_or(PoseFix { sample: 0, position: [0.0; 3], velocity: [0.0; 3], yaw: 0.0 });
    QuadrotorStateSample {
        version: QUADROTOR_WIRE_VERSION,
        flags,
        seq: m.k,
        t_sim_ns: nanos(m.t),
        t_pub_ns,
        period_ns,
        position: m.position,
        velocity: m.velocity,
        quaternion: m.quaternion,
        euler: m.euler,
        rates: m.rates,
        gyro: m.imu.map_or([0.0; 3], |s| s.gyro),
        accel: m.imu.map_or([0.0; 3], |s| s.accel),
        applied_rotors: m.applied.unwrap_or([0.0; 4]),
        reference_position: sp.position,
        reference_velocity: sp.velocity,
        reference_acceleration: sp.acceleration,
        reference_yaw: sp.yaw,
        reference_attitude: m.reference.attitude.unwrap_or([0.0; 3]),
        angle_limit: run.limits.angle_limit,
        omega_min: a.omega_min,
        omega_max: a.omega_max,
        mass: a.m,
        gravity: a.g,
        arm_length: a.l,
        thrust_coefficient: a.k,
        torque_coefficient: a.b,
        spin: a.spin,
        layout: if a.layout == Layout::Plus { LAYOUT_PLUS } else { LAYOUT_X },
        reserved: 0,
        fix_seq: fix.sample,
        fix_position: fix.position,
        fix_velocity: fix.velocity,
        fix_yaw: fix.yaw,
    }
}

/// What the flight stack is given of a state sample: the pose, the IMU and the fix.
pub fn flight_input(s: &QuadrotorStateSample) -> Sensed {
    let pose = FlightInput {
        sample: s.seq,
        position: s.position,
        velocity: s.velocity,
        euler: s.euler,
        rates: s.rates,
        setpoint: Setpoint {
            position: s.reference_position,
            velocity: s.reference_velocity,
            acceleration: s.reference_acceleration,
            yaw: s.reference_yaw,
        },
        attitude: s.attitude_setpoints(),
    };
    let imu = s.imu().map(|(gyro, accel)| ImuReading { gyro, accel });
    let fix = s.fix().map(|(sample, position, velocity, yaw)| PoseFix { sample, position, velocity, yaw });
    Sensed { pose, imu, fix }
}

/// The diagnostics sample of one output of the flight stack.
pub fn flight_diagnostics(seq: u64, t_pub_ns: u64, d: &FlightDiagnostics) -> FlightDiagnosticsSample {
    let m = d.mixer;
    let mut mixer = 0;
    for (set, bit) in [(m.roll_pitch, MIXER_ROLL_PITCH), (m.yaw, MIXER_YAW), (m.collective, MIXER_COLLECTIVE)] {
        mixer |= if set { bit } else { 0 };
    }
    for (i, at_limit) in m.rotors.iter().enumerate() {
        mixer |= if *at_limit { MIXER_ROTOR1_AT_LIMIT << i } else { 0 };
    }
    FlightDiagnosticsSample {
        version: QUADROTOR_WIRE_VERSION,
        mixer,
        seq,
        t_pub_ns,
        lambda1: d.lambda1,
        attitude: d.attitude,
        thrust: d.thrust,
        estimate: d.estimate,
    }
}

/// What a diagnostics sample reports.
pub fn reported_flight(s: &FlightDiagnosticsSample) -> FlightDiagnostics {
    let bit = |b: u32| s.mixer & b != 0;
    let mixer = Saturation {
        roll_pitch: bit(MIXER_ROLL_PITCH),
        yaw: bit(MIXER_YAW),
        collective: bit(MIXER_COLLECTIVE),
        rotors: core::array::from_fn(|i| bit(MIXER_ROTOR1_AT_LIMIT << i)),
    };
    FlightDiagnostics { lambda1: s.lambda1, attitude: s.attitude, thrust: s.thrust, mixer, estimate: s.estimate }
}

/// The quadrotor in the plant process.
impl PlantWorld for QuadrotorWorld {
    type Wire = QuadrotorWire;
    type Run = FlightRun;
    type Log = SampleLog<QuadSample, FlightCsv<BufWriter<std::fs::File>>>;
    type Tape = PlantTape<QuadrotorWorld>;

    fn config(settings: &Settings) -> Result<QuadrotorRun, ProcessError> {
        Ok(settings.quadrotor_run())
    }

    /// A crashed run ends with its own cause ([`ExitCause::Crashed`]).
    fn run(summary: QuadrotorSummary) -> FlightRun {
        let (exit_cause, exit_reason) = match &summary.crashed {
            Some(crash) => (ExitCause::Crashed, crash.reason()),
            None => (ExitCause::Completed, "completed".into()),
        };
        FlightRun { world: "quadrotor".into(), exit_cause, exit_reason, judged_law: summary.law.name().into(), summary }
    }

    fn state_sample(plant: &PlantSide<QuadrotorWorld>, m: &QuadMeasurement, t_pub_ns: u64, flags: u32) -> QuadrotorStateSample {
        quadrotor_state(plant.world().run(), m, plant.period_ns(), t_pub_ns, flags)
    }

    fn reported(sample: &FlightDiagnosticsSample) -> FlightDiagnostics {
        reported_flight(sample)
    }

    /// The monitor's angle is the truth's roll, pitch, yaw (not the measured, which a sensor
    /// fault may change); its torque the body torque the applied rotor speeds give at steady
    /// state.
    fn tracking(plant: &PlantSide<QuadrotorWorld>, t: f64, m: &QuadMeasurement, applied: &[f64; 4]) -> TrackingStats {
        let world = plant.world();
        let run = world.run();
        TrackingStats {
            t,
            angle: world.attitude(),
            setpoint: m.reference.attitude.unwrap_or([0.0; 3]),
            reference: m.reference.attitude.unwrap_or([0.0; 3]),
            torque: world.torque_of(applied),
            angle_limit: [run.limits.angle_limit; 3],
            torque_limit: run.airframe.l * run.airframe.k * run.airframe.omega_max * run.airframe.omega_max,
        }
    }

    fn answer_fault(plant: &mut PlantSide<QuadrotorWorld>, request: &FaultRequest) -> FaultResponse {
        answer_fault_request(plant, request)
    }

    fn fault_spec(plant: &PlantSide<QuadrotorWorld>, slot: usize) -> Option<FaultSpec> {
        plant.fault_slots().get(slot).copied().flatten()
    }
}

/// The flight stack in the controller process.
impl ProcessControl for FlightControl {
    type Wire = QuadrotorWire;
    type Input = Sensed;
    type Output = FlightOutput;
    type Refusal = StepError;
    type Tape = ControllerTape<QuadrotorMessages>;

    fn new(settings: &Settings) -> Result<FlightControl, ProcessError> {
        let run = settings.quadrotor_run();
        FlightControl::of(&run).map_err(|e| ProcessError::Config(QuadrotorRunError::Flight(e).into()))
    }

    fn identity(&self) -> IdentitySample {
        let law = self.config().law.law.name();
        IdentitySample::new(
            OUR_CONTROLLER_NAME,
            law,
            env!("CARGO_PKG_VERSION"),
            &format!("flight stack (docs/quadrotor.md) on {}, inner {law} {}", self.source().name(), self.config().law.summary()),
        )
    }

    /// None: the rotor limits are the plant's, in every state sample.
    fn command_limit(&self) -> Option<f64> {
        None
    }

    fn restart(&mut self) {
        FlightControl::restart(self);
    }

    fn input(state: &QuadrotorStateSample) -> Sensed {
        flight_input(state)
    }

    fn next_input(input: &Sensed) -> Sensed {
        Sensed { pose: FlightInput { sample: input.pose.sample.saturating_add(1), ..input.pose }, ..*input }
    }

    fn answer(&mut self, input: &Sensed) -> Answer<FlightOutput, StepError> {
        FlightControl::answer(self, input)
    }

    fn command_sample(state: &QuadrotorStateSample, t_pub_ns: u64, answer: &Answer<FlightOutput, StepError>) -> RotorSample {
        match answer {
            Answer::Command(output) => RotorSample::answer(state, t_pub_ns, TORQUE_STATUS_OK, output.rotors),
            Answer::Refused(_) => RotorSample::answer(state, t_pub_ns, TORQUE_STATUS_STATE_REJECTED, [0.0; 4]),
            Answer::Diverged => RotorSample::answer(state, t_pub_ns, TORQUE_STATUS_DIVERGED, [0.0; 4]),
        }
    }

    fn diagnostics_sample(seq: u64, t_pub_ns: u64, output: &FlightOutput) -> FlightDiagnosticsSample {
        flight_diagnostics(seq, t_pub_ns, &FlightDiagnostics::of(output))
    }

    fn facts(output: &FlightOutput) -> StepFacts {
        StepFacts { missed: output.inner.missed, saturated: output.saturation.any(), rejoined: output.inner.rejoined }
    }
}

/// Its runs are recorded and replayed.
impl RecordedWorld for QuadrotorWorld {
    type Messages = QuadrotorMessages;
}

/// Its runs are recorded and replayed.
impl RecordedControl for FlightControl {
    type Messages = QuadrotorMessages;
}
