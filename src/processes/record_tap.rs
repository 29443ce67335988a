//! The recording as one more consumer of the loops' events: each recorder hands its events to
//! a tape, which turns them into [`Record`]s for the writer thread's ring (no allocation, no
//! system call), and at the end adds the misses, the outages and what was in force.

use super::controller_recorder::{ControllerEvent, SentKind, StateFate};
use super::loop_start::LoopTape;
use super::plant_recorder::PlantEvent;
use super::report::{Outage, RecordingReport};
use super::world::{CommandOf, ControllerTaping, PlantTaping, RecordedWorld, StateOf};
use crate::codec::fault_wire;
use crate::recording::msgs::{event_kind, reason_code, state_event, torque_event, EventMsg, FaultMsg, MissMsg, OutageMsg};
use crate::recording::world::{CommandRecord, DiagnosticsRecord, PaperMessages, StateRecord, StepRecord, WorldMessages};
use crate::recording::{Channel, Ending, Overflow, Record, RecordTarget, Recording, Role, SnapshotFeed};
use crate::settings::{Mode, Settings};
use attitude_bridge::attribution::JournalEntry;
use attitude_bridge::clock::monotonic_ns;
use attitude_closed_loop::PaperWorld;
use attitude_wire::header::{CommandWire, StateWire};
use attitude_wire::tally::Cause;
use std::io;

/// A miss journal's entry as a `Miss.msg`.
pub fn miss_msg(e: &JournalEntry) -> MissMsg {
    let v = &e.evidence;
    MissMsg {
        t_ns: e.t_ns,
        seq: e.seq,
        kind: e.kind.name().to_string(),
        class: e.class.name().to_string(),
        count: e.count,
        excess_ns: e.excess_ns,
        wall_ns: v.wall_ns,
        cpu_ns: v.cpu_ns,
        involuntary_switches: v.involuntary_switches,
        run_delay_ns: v.run_delay_ns,
        steal_ns: v.steal_ns,
    }
}

fn outage_msg(o: &Outage) -> OutageMsg {
    OutageMsg {
        from_t: o.from_t,
        detected_t: o.detected_t,
        peer_dead: o.peer_dead,
        cycles: o.cycles,
        resumed: o.resumed_t.is_some(),
        resumed_t: o.resumed_t.unwrap_or(0.0),
        from_wall_s: o.from_wall_s,
        ended: o.wall_s.is_some(),
        wall_s: o.wall_s.unwrap_or(0.0),
    }
}

/// A recording of a world that records `M`, and what the process ended with.
struct Tape<M: WorldMessages = PaperMessages> {
    recording: Recording<M>,
    period_ns: u64,
    /// The miss journal, once the run ended.
    misses: Vec<MissMsg>,
}

impl<M: WorldMessages> Tape<M> {
    /// Starts recording as `role`. A real-time loop never waits for the disk (a full ring
    /// drops the record): the plant knows its own pacing; the controller drops until the states
    /// tell it that its plant is a lockstep one ([`ControllerTaping::record`]). A lockstep loop
    /// has no deadline to miss and waits for room, so that its recording is whole.
    fn start(target: &RecordTarget, role: Role, settings: &Settings) -> io::Result<Tape<M>> {
        let lockstep = role == Role::Plant && settings.plant_process.mode == Mode::Lockstep;
        let overflow = if lockstep { Overflow::Wait } else { Overflow::Drop };
        let period_ns = settings.period_ns();
        let recording = Recording::start(target, role, period_ns, &settings.to_toml(), overflow)?;
        Ok(Tape { recording, period_ns, misses: Vec::new() })
    }

    /// Keeps the miss journal for the end of the recording.
    fn keep_journal(&mut self, journal: &[JournalEntry]) {
        self.misses = journal.iter().map(miss_msg).collect();
    }

    fn finish(self, ending: Ending) -> RecordingReport {
        let path = self.recording.path().display().to_string();
        match self.recording.finish(ending) {
            Ok(summary) => RecordingReport {
                path,
                dropped: summary.dropped.values().sum(),
                written: summary.written.into_iter().map(|(k, v)| (k.to_string(), v)).collect(),
                dropped_by_channel: summary.dropped.into_iter().map(|(k, v)| (k.to_string(), v)).collect(),
                writer_cpu_s: summary.writer_cpu_ns as f64 / 1e9,
                bytes: summary.bytes,
                error: None,
            },
            Err(e) => RecordingReport { path, error: Some(e.to_string()), ..RecordingReport::default() },
        }
    }
}

/// The plant loop's tape, of the world `W`.
pub struct PlantTape<W: RecordedWorld = PaperWorld> {
    tape: Tape<W::Messages>,
    /// The command taken last, until its fate is known.
    pending: Option<(CommandOf<W::Wire>, u64)>,
}

impl<W: RecordedWorld> LoopTape for PlantTape<W> {
    fn start(target: &RecordTarget, settings: &Settings) -> io::Result<PlantTape<W>> {
        Ok(PlantTape { tape: Tape::start(target, Role::Plant, settings)?, pending: None })
    }

    fn snapshot_feed(&mut self) -> Option<SnapshotFeed> {
        self.tape.recording.snapshot_feed()
    }

    fn journal(&mut self, journal: &[JournalEntry]) {
        self.tape.keep_journal(journal);
    }
}

impl<W: RecordedWorld> PlantTape<W> {
    fn torque(&mut self, event: u8, reason: u8) {
        if let Some((torque, at_ns)) = self.pending.take() {
            let msg = <W::Messages as WorldMessages>::Torque::record(&torque, event, reason, at_ns, self.tape.period_ns);
            self.tape.recording.push(Record::Torque(Channel::PlantTorque, msg));
        }
    }

    fn event(&mut self, kind: u8, seq: u64) {
        self.tape.recording.push(Record::Event(Channel::PlantEvent, EventMsg { kind, seen_ns: monotonic_ns(), seq }));
    }
}

impl<W: RecordedWorld> PlantTaping<W> for PlantTape<W> {
    fn record(&mut self, event: &PlantEvent<W>) {
        let push_state = |tape: &mut Tape<W::Messages>, state: &StateOf<W::Wire>, kind| {
            let msg = <W::Messages as WorldMessages>::State::record(state, kind, 0, 0, state.t_pub_ns());
            tape.recording.push(Record::State(Channel::PlantState, msg))
        };
        match *event {
            PlantEvent::Published { state, .. } => push_state(&mut self.tape, &state, state_event::PUBLISHED),
            PlantEvent::Republished { state } => push_state(&mut self.tape, &state, state_event::REPUBLISHED),
            PlantEvent::TorqueReceived { at_ns, torque } => {
                self.torque(torque_event::UNJUDGED, 0);
                self.pending = Some((torque, at_ns));
            }
            PlantEvent::Rejected(why) => self.torque(torque_event::REFUSED, reason_code(why)),
            PlantEvent::EarlierAnswer { .. } => self.torque(torque_event::EARLIER, 0),
            PlantEvent::Stepped { stepped, fresh, silent, consecutive, .. } => {
                self.torque(torque_event::TAKEN, 0);
                let msg = <W::Messages as WorldMessages>::Step::record(&stepped, fresh, silent, consecutive, monotonic_ns());
                self.tape.recording.push(Record::Step(msg));
            }
            PlantEvent::FaultEdge { k, slot, started, spec } => {
                self.tape.recording.push(Record::Fault(FaultMsg::edge(&fault_wire(&spec), slot, started, k, monotonic_ns())));
            }
            PlantEvent::FaultRequest { request, at_sample, status, first_sample } => {
                let msg = FaultMsg { seen_ns: monotonic_ns(), at_sample, op: request.op, status, first_sample, slot: 0, spec: request.spec };
                self.tape.recording.push(Record::Fault(msg));
            }
            PlantEvent::Withheld { seq } => self.event(event_kind::WITHHELD, seq),
            PlantEvent::Identity { identity, valid, seq } => self.tape.recording.push(Record::Identity(identity, valid, monotonic_ns(), seq)),
            PlantEvent::ControllerLost { seq, .. } => self.event(event_kind::PEER_LOST, seq),
            PlantEvent::Stopped => self.event(event_kind::STOPPED, 0),
            _ => {}
        }
    }

    fn finish(mut self, exit_reason: &str, realtime: String, outages: &[Outage], first_publish_ns: u64) -> RecordingReport {
        self.torque(torque_event::UNJUDGED, 0);
        let misses = std::mem::take(&mut self.tape.misses);
        let outages = outages.iter().map(|o| (first_publish_ns.saturating_add((o.from_wall_s * 1e9).round() as u64), outage_msg(o))).collect();
        self.tape.finish(Ending { exit_reason: exit_reason.to_string(), realtime, misses, outages })
    }
}

/// The controller loop's tape, of a world that records `M`.
pub struct ControllerTape<M: WorldMessages = PaperMessages> {
    tape: Tape<M>,
}

impl<M: WorldMessages> LoopTape for ControllerTape<M> {
    fn start(target: &RecordTarget, settings: &Settings) -> io::Result<ControllerTape<M>> {
        Ok(ControllerTape { tape: Tape::start(target, Role::Controller, settings)? })
    }

    fn snapshot_feed(&mut self) -> Option<SnapshotFeed> {
        self.tape.recording.snapshot_feed()
    }

    fn journal(&mut self, journal: &[JournalEntry]) {
        self.tape.keep_journal(journal);
    }
}

impl<M: WorldMessages> ControllerTape<M> {
    fn event(&mut self, kind: u8, seq: u64) {
        self.tape.recording.push(Record::Event(Channel::ControllerEvent, EventMsg { kind, seen_ns: monotonic_ns(), seq }));
    }
}

impl<M: WorldMessages> ControllerTaping<M::Wire> for ControllerTape<M> {
    fn record(&mut self, event: &ControllerEvent<M::Wire>) {
        let r = &mut self.tape.recording;
        match *event {
            ControllerEvent::Received { state, arrived_ns, superseded, fate } => {
                // Beside a real-time plant (its states are paced) a full ring drops; beside a
                // lockstep one, which waits for every answer, the recording may wait too.
                r.set_overflow(if state.is_paced() { Overflow::Drop } else { Overflow::Wait });
                let (code, reason) = state_fate_code(fate);
                r.push(Record::State(Channel::ControllerState, M::State::record(&state, code, reason, superseded, arrived_ns)));
            }
            ControllerEvent::Superseded { state, arrived_ns } => {
                r.push(Record::State(Channel::ControllerState, M::State::record(&state, state_event::SUPERSEDED, 0, 0, arrived_ns)));
            }
            ControllerEvent::Sent { torque, kind } => {
                let msg = M::Torque::record(&torque, sent_kind_code(kind), 0, torque.t_pub_ns(), self.tape.period_ns);
                r.push(Record::Torque(Channel::ControllerTorque, msg));
            }
            ControllerEvent::DiagnosticsSent { sample, .. } => r.push(Record::Diagnostics(M::Diagnostics::record(&sample))),
            ControllerEvent::Restarted { seq } => self.event(event_kind::RESTARTED, seq),
            ControllerEvent::Stepped { rejoined: true, seq, .. } => self.event(event_kind::REJOINED, seq),
            ControllerEvent::PlantLost { seq } => self.event(event_kind::PEER_LOST, seq),
            ControllerEvent::Stopped => self.event(event_kind::STOPPED, 0),
            _ => {}
        }
    }

    fn finish(mut self, exit_reason: &str, realtime: String) -> RecordingReport {
        let misses = std::mem::take(&mut self.tape.misses);
        self.tape.finish(Ending { exit_reason: exit_reason.to_string(), realtime, misses, outages: Vec::new() })
    }
}

/// The recording's `state_event` code of a state's fate, and a rejection's reason code (else 0).
fn state_fate_code(fate: StateFate) -> (u8, u8) {
    match fate {
        StateFate::Stepped => (state_event::STEPPED, 0),
        StateFate::Restarted => (state_event::RESTARTED, 0),
        StateFate::Rejected(why) => (state_event::REJECTED, reason_code(why)),
        StateFate::Ignored => (state_event::IGNORED, 0),
        StateFate::Reanswered => (state_event::REANSWERED, 0),
    }
}

/// The recording's `torque_event` code of a torque the controller sent.
fn sent_kind_code(kind: SentKind) -> u8 {
    match kind {
        SentKind::Answer => torque_event::SENT,
        SentKind::Again => torque_event::SENT_AGAIN,
        SentKind::Zero => torque_event::SENT_ZERO,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::processes::controller_recorder::StateFate;
    use crate::recording::Compression;
    use attitude_wire::samples::{PaperWire, StateSample, STATE_FLAG_PACED};

    #[test]
    fn the_controllers_recording_waits_only_beside_a_lockstep_plant() {
        let dir = std::env::temp_dir().join(format!("attitude-rt-tape-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let target = RecordTarget::new(dir.join("controller.mcap"), Compression::None);
        // The controller's settings say lockstep (the default) whatever its plant does.
        let mut tape = ControllerTape::<PaperMessages>::start(&target, &Settings::default()).unwrap();
        assert_eq!(tape.tape.recording.overflow(), Overflow::Drop, "no state seen yet");
        let received = |flags: u32| ControllerEvent::Received {
            state: StateSample { flags, ..StateSample::blank() },
            arrived_ns: 0,
            superseded: 0,
            fate: StateFate::Stepped,
        };
        ControllerTaping::<PaperWire>::record(&mut tape, &received(0));
        assert_eq!(tape.tape.recording.overflow(), Overflow::Wait, "a lockstep plant's state");
        ControllerTaping::<PaperWire>::record(&mut tape, &received(STATE_FLAG_PACED));
        assert_eq!(tape.tape.recording.overflow(), Overflow::Drop, "a real-time plant's state");
        ControllerTaping::<PaperWire>::finish(tape, "completed", String::new());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
