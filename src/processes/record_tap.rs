//! The recording as one more consumer of the loops' events: each recorder hands its events to
//! a tape, which turns them into [`Record`]s for the writer thread's ring (no allocation, no
//! system call), and at the end adds the misses, the outages and what was in force.

use super::controller_recorder::ControllerEvent;
use super::plant_recorder::PlantEvent;
use super::report::{Outage, RecordingReport};
use crate::recording::msgs::{reason_code, event_kind, state_event, torque_event, DiagnosticsMsg, EventMsg, FaultMsg, MissMsg, OutageMsg, StateMsg, StepMsg, TorqueMsg};
use crate::recording::{Channel, Ending, Overflow, Record, RecordTarget, Recording, Role, SnapshotFeed};
use attitude_wire::tally::Cause;
use attitude_bridge::attribution::JournalEntry;
use attitude_bridge::clock::monotonic_ns;
use crate::codec::fault_wire;
use attitude_wire::samples::{StateSample, TorqueSample};
use crate::settings::{Mode, Settings};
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

/// A recording and what the process ended with.
struct Tape {
    recording: Recording,
    period_ns: u64,
    /// The miss journal, once the run ended.
    misses: Vec<MissMsg>,
}

impl Tape {
    /// A real-time loop never waits for the writer (a full ring drops the record); a lockstep
    /// loop has no deadline to miss and waits for room, so that its recording is whole.
    fn start(target: &RecordTarget, role: Role, settings: &Settings) -> io::Result<Tape> {
        let overflow = if settings.plant_process.mode == Mode::Realtime { Overflow::Drop } else { Overflow::Wait };
        let period_ns = settings.period_ns();
        let recording = Recording::start(target, role, period_ns, &settings.to_toml(), overflow)?;
        Ok(Tape { recording, period_ns, misses: Vec::new() })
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

/// The plant loop's tape.
pub(super) struct PlantTape {
    tape: Tape,
    /// The torque taken last, until its fate is known.
    pending: Option<(TorqueSample, u64)>,
}

impl PlantTape {
    /// Starts the recording to `target` (before the loop takes its real-time settings).
    pub(super) fn start(target: &RecordTarget, settings: &Settings) -> io::Result<PlantTape> {
        Ok(PlantTape { tape: Tape::start(target, Role::Plant, settings)?, pending: None })
    }

    /// The feed of the statistics thread's snapshots into the recording.
    pub(super) fn snapshot_feed(&mut self) -> Option<SnapshotFeed> {
        self.tape.recording.snapshot_feed()
    }

    fn torque(&mut self, event: u8, reason: u8) {
        if let Some((torque, at_ns)) = self.pending.take() {
            let msg = TorqueMsg::new(&torque, event, reason, at_ns, self.tape.period_ns);
            self.tape.recording.push(Record::Torque(Channel::PlantTorque, msg));
        }
    }

    fn event(&mut self, kind: u8, seq: u64) {
        self.tape.recording.push(Record::Event(Channel::PlantEvent, EventMsg { kind, seen_ns: monotonic_ns(), seq }));
    }

    /// Records what `event` shows of the run.
    pub(super) fn record(&mut self, event: &PlantEvent) {
        let push_state = |tape: &mut Tape, state: &StateSample, kind| tape.recording.push(Record::State(Channel::PlantState, StateMsg::new(state, kind, 0, 0, state.t_pub_ns)));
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
                self.tape.recording.push(Record::Step(StepMsg::new(&stepped, fresh, silent, consecutive, monotonic_ns())));
            }
            PlantEvent::FaultEdge { k, slot, started, spec } => {
                self.tape.recording.push(Record::Fault(FaultMsg::edge(&fault_wire(&spec), slot, started, k, monotonic_ns())));
            }
            PlantEvent::FaultRequest { request, at_sample, status, first_sample } => {
                let msg = FaultMsg { seen_ns: monotonic_ns(), at_sample, op: request.op, status, first_sample, slot: 0, spec: request.spec };
                self.tape.recording.push(Record::Fault(msg));
            }
            PlantEvent::Withheld { seq } => self.event(event_kind::WITHHELD, seq),
            PlantEvent::ControllerLost { seq, .. } => self.event(event_kind::PEER_LOST, seq),
            PlantEvent::Stopped => self.event(event_kind::STOPPED, 0),
            _ => {}
        }
    }

    /// Keeps the miss journal for the end of the recording.
    pub(super) fn journal(&mut self, journal: &[JournalEntry]) {
        self.tape.misses = journal.iter().map(miss_msg).collect();
    }

    /// Ends the recording with the misses, the `outages` and what was in force.
    pub(super) fn finish(mut self, exit_reason: &str, realtime: String, outages: &[Outage]) -> RecordingReport {
        self.torque(torque_event::UNJUDGED, 0);
        let misses = std::mem::take(&mut self.tape.misses);
        self.tape.finish(Ending { exit_reason: exit_reason.to_string(), realtime, misses, outages: outages.iter().map(outage_msg).collect() })
    }
}

/// The controller loop's tape.
pub(super) struct ControllerTape {
    tape: Tape,
}

impl ControllerTape {
    /// Starts the recording to `target` (before the loop takes its real-time settings).
    pub(super) fn start(target: &RecordTarget, settings: &Settings) -> io::Result<ControllerTape> {
        Ok(ControllerTape { tape: Tape::start(target, Role::Controller, settings)? })
    }

    /// The feed of the statistics thread's snapshots into the recording.
    pub(super) fn snapshot_feed(&mut self) -> Option<SnapshotFeed> {
        self.tape.recording.snapshot_feed()
    }

    fn event(&mut self, kind: u8, seq: u64) {
        self.tape.recording.push(Record::Event(Channel::ControllerEvent, EventMsg { kind, seen_ns: monotonic_ns(), seq }));
    }

    /// Records what `event` shows of the run.
    pub(super) fn record(&mut self, event: &ControllerEvent) {
        let r = &mut self.tape.recording;
        match *event {
            ControllerEvent::Received { state, arrived_ns, superseded, fate, reason } => {
                r.push(Record::State(Channel::ControllerState, StateMsg::new(&state, fate, reason, superseded, arrived_ns)));
            }
            ControllerEvent::Superseded { state, arrived_ns } => {
                r.push(Record::State(Channel::ControllerState, StateMsg::new(&state, state_event::SUPERSEDED, 0, 0, arrived_ns)));
            }
            ControllerEvent::Sent { torque, kind } => {
                r.push(Record::Torque(Channel::ControllerTorque, TorqueMsg::new(&torque, kind, 0, torque.t_pub_ns, self.tape.period_ns)));
            }
            ControllerEvent::DiagnosticsSent { sample, .. } => r.push(Record::Diagnostics(DiagnosticsMsg::new(&sample, sample.t_pub_ns))),
            ControllerEvent::Restarted { seq } => self.event(event_kind::RESTARTED, seq),
            ControllerEvent::Stepped { rejoined: true, seq, .. } => self.event(event_kind::REJOINED, seq),
            ControllerEvent::PlantLost { seq } => self.event(event_kind::PEER_LOST, seq),
            ControllerEvent::Stopped => self.event(event_kind::STOPPED, 0),
            _ => {}
        }
    }

    /// Keeps the miss journal for the end of the recording.
    pub(super) fn journal(&mut self, journal: &[JournalEntry]) {
        self.tape.misses = journal.iter().map(miss_msg).collect();
    }

    /// Ends the recording with the misses and what was in force.
    pub(super) fn finish(mut self, exit_reason: &str, realtime: String) -> RecordingReport {
        let misses = std::mem::take(&mut self.tape.misses);
        self.tape.finish(Ending { exit_reason: exit_reason.to_string(), realtime, misses, outages: Vec::new() })
    }
}
