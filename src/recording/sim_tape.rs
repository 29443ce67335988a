//! `sim --record`: the in-process closed loop recorded on the channels of both processes, on
//! simulation time, so that a simulated run and a lockstep run compare record for record.
//! Written against a world ([`RecordedWorld`]) and its controller ([`ProcessControl`]), whose
//! samples it records as the processes would publish them.

use super::msgs::{event_kind, state_event, torque_event, EventMsg, FaultMsg};
use super::world::{CommandRecord, StateRecord, StepRecord, WorldMessages};
use super::{Channel, Ending, Overflow, Record, RecordTarget, Recording, RecordingSummary, Role};
use crate::codec::fault_wire;
use crate::processes::{ProcessControl, RecordedWorld, StateOf};
use attitude_closed_loop::{Answer, Control, Observer, PaperWorld, PlantSide, SteppedOf};
use attitude_wire::header::StateWire;
use attitude_wire::samples::STATE_FLAG_LAST;
use std::io;

/// The recording of a `sim` run of world `W`, as an [`Observer`] of the closed loop.
pub struct SimTape<W: RecordedWorld = PaperWorld> {
    recording: Recording<W::Messages>,
    period_ns: u64,
    /// The state of the current sample, as the plant process would publish it.
    state: StateOf<W::Wire>,
}

impl<W: RecordedWorld> SimTape<W> {
    /// Starts recording to `target` a run at `period_ns` with the resolved `settings_toml`.
    pub fn start(target: &RecordTarget, period_ns: u64, settings_toml: &str) -> io::Result<SimTape<W>> {
        let recording = Recording::start(target, Role::Sim, period_ns, settings_toml, Overflow::Wait)?;
        Ok(SimTape { recording, period_ns, state: StateWire::blank() })
    }

    /// Ends the recording.
    pub fn finish(self, exit_reason: &str) -> io::Result<RecordingSummary> {
        self.recording.finish(Ending { exit_reason: exit_reason.to_string(), ..Ending::default() })
    }
}

impl<W, C> Observer<W, C> for SimTape<W>
where
    W: RecordedWorld,
    C: Control<W> + ProcessControl<Wire = W::Wire, Output = <C as Control<W>>::Output, Refusal = <C as Control<W>>::Refusal>,
{
    fn measured(&mut self, plant: &PlantSide<W>, withheld: bool) {
        let flags = if plant.index() == plant.last_index() { STATE_FLAG_LAST } else { 0 };
        self.state = W::state_sample(plant, &plant.measurement(), 0, flags);
        if withheld {
            self.recording.push(Record::Event(Channel::PlantEvent, EventMsg { kind: event_kind::WITHHELD, seen_ns: 0, seq: plant.index() }));
        } else {
            let msg = <W::Messages as WorldMessages>::State::record(&self.state, state_event::PUBLISHED, 0, 0, 0);
            self.recording.push(Record::State(Channel::PlantState, msg));
        }
    }

    fn answered(&mut self, _measurement: &W::Measurement, answer: &Answer<<C as Control<W>>::Output, <C as Control<W>>::Refusal>) {
        let state = <W::Messages as WorldMessages>::State::record(&self.state, state_event::STEPPED, 0, 0, 0);
        self.recording.push(Record::State(Channel::ControllerState, state));
        let command = C::command_sample(&self.state, 0, answer);
        let msg = <W::Messages as WorldMessages>::Torque::record(&command, torque_event::SENT, 0, 0, self.period_ns);
        self.recording.push(Record::Torque(Channel::ControllerTorque, msg));
    }

    fn stepped(&mut self, plant: &PlantSide<W>, fresh: Option<W::Command>, stepped: &SteppedOf<W>) {
        for (slot, started) in stepped.fault_edges.iter() {
            if let Some(spec) = W::fault_spec(plant, slot) {
                self.recording.push(Record::Fault(FaultMsg::edge(&fault_wire(&spec), slot, started, stepped.k, 0)));
            }
        }
        let msg = <W::Messages as WorldMessages>::Step::record(stepped, fresh, false, plant.consecutive_misses(), 0);
        self.recording.push(Record::Step(msg));
    }
}
