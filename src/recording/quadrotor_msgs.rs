//! The quadrotor world's messages (`msg/QuadrotorState.msg`, `Rotors.msg`, `RotorStep.msg`,
//! `FlightDiagnostics.msg`): its state, rotor commands and plant steps carried as the paper
//! world's are, and what its flight stack reports.

use super::msgs::{message, CommandMsgOf, RecordMessage, StateMsgOf, StepMsgOf};
use attitude_wire::quadrotor::{FlightDiagnosticsSample, QuadrotorStateSample, RotorSample};
use serde::{Deserialize, Serialize};

/// `QuadrotorState.msg`: a quadrotor state sample and what the recording process did with it.
pub type QuadrotorStateMsg = StateMsgOf<QuadrotorStateSample>;
message!(QuadrotorStateMsg, "QuadrotorState");

/// `Rotors.msg`: a rotor command sample and what became of it.
pub type RotorsMsg = CommandMsgOf<RotorSample>;
message!(RotorsMsg, "Rotors");

/// `RotorStep.msg`: one sample of the quadrotor plant.
pub type RotorStepMsg = StepMsgOf<[f64; 4]>;
message!(RotorStepMsg, "RotorStep");

/// `FlightDiagnostics.msg`: what the flight stack reported of one state, the wire sample
/// carried whole.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FlightDiagnosticsMsg {
    /// When it was sent, CLOCK_MONOTONIC [ns]; 0 in sim.
    pub seen_ns: u64,
    /// The sample.
    pub sample: FlightDiagnosticsSample,
}
message!(FlightDiagnosticsMsg, "FlightDiagnostics");
