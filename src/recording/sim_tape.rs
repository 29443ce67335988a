//! `sim --record`: the in-process closed loop recorded on the channels of both processes, on
//! simulation time, so that a simulated run and a lockstep run compare record for record.

use super::msgs::{event_kind, state_event, torque_event, EventMsg, FaultMsg, StateMsg, StepMsg, TorqueMsg};
use super::{Channel, Ending, Overflow, Record, RecordTarget, Recording, RecordingSummary, Role};
use crate::codec::{fault_wire, state_sample, torque_sample};
use attitude_closed_loop::{ControllerSide, Measurement, Observer, PaperAnswer, PaperWorld, PlantSide, SteppedOf};
use attitude_wire::samples::{StateSample, STATE_FLAG_LAST};
use std::io;

/// The recording of a `sim` run, as an [`Observer`] of the closed loop.
pub struct SimTape {
    recording: Recording,
    period_ns: u64,
    /// The state of the current sample, as the plant process would publish it.
    state: StateSample,
}

impl SimTape {
    /// Starts recording to `target` a run at `period_ns` with the resolved `settings_toml`.
    pub fn start(target: &RecordTarget, period_ns: u64, settings_toml: &str) -> io::Result<SimTape> {
        let recording = Recording::start(target, Role::Sim, period_ns, settings_toml, Overflow::Wait)?;
        Ok(SimTape { recording, period_ns, state: StateSample::blank() })
    }

    /// Ends the recording.
    pub fn finish(self, exit_reason: &str) -> io::Result<RecordingSummary> {
        self.recording.finish(Ending { exit_reason: exit_reason.to_string(), ..Ending::default() })
    }
}

impl Observer<PaperWorld, ControllerSide> for SimTape {
    fn measured(&mut self, plant: &PlantSide<PaperWorld>, withheld: bool) {
        let flags = if plant.index() == plant.last_index() { STATE_FLAG_LAST } else { 0 };
        self.state = state_sample(&plant.measurement(), &plant.judge(), self.period_ns, 0, flags);
        if withheld {
            self.recording.push(Record::Event(Channel::PlantEvent, EventMsg { kind: event_kind::WITHHELD, seen_ns: 0, seq: plant.index() }));
        } else {
            self.recording.push(Record::State(Channel::PlantState, StateMsg::new(&self.state, state_event::PUBLISHED, 0, 0, 0)));
        }
    }

    fn answered(&mut self, _measurement: &Measurement, answer: &PaperAnswer) {
        self.recording.push(Record::State(Channel::ControllerState, StateMsg::new(&self.state, state_event::STEPPED, 0, 0, 0)));
        let torque = torque_sample(&self.state, 0, answer);
        self.recording.push(Record::Torque(Channel::ControllerTorque, TorqueMsg::new(&torque, torque_event::SENT, 0, 0, self.period_ns)));
    }

    fn stepped(&mut self, plant: &PlantSide<PaperWorld>, fresh: Option<[f64; 3]>, stepped: &SteppedOf<PaperWorld>) {
        for (slot, started) in stepped.fault_edges.iter() {
            if let Some(spec) = &plant.fault_slots()[slot] {
                self.recording.push(Record::Fault(FaultMsg::edge(&fault_wire(spec), slot, started, stepped.k, 0)));
            }
        }
        self.recording.push(Record::Step(StepMsg::new(stepped, fresh, false, plant.consecutive_misses(), 0)));
    }
}
