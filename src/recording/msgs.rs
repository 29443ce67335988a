//! The recording's messages: one Rust struct per ROS 2 message definition in `msg/`, field for
//! field in the definition's order, so that CDR (the `cdr` crate, little endian) encodes them as
//! any ROS 2 reader decodes the definition.

use attitude_closed_loop::actuation::{ActuationRejection, MissAction};
use attitude_closed_loop::Stepped;
use attitude_wire::fault_control::FaultSpecWire;
use attitude_wire::header::CommandWire;
use attitude_wire::samples::{DiagnosticsSample, IdentitySample, StateSample, TorqueSample, OUR_CONTROLLER_NAME};
use attitude_wire::statistics::{HistogramStats, LatencyStats, StatsSample, STATS_HISTOGRAMS};
use attitude_wire::tally::Cause;
use attitude_wire::validate::TorqueRejection;
use serde::{Deserialize, Serialize};

/// The code of a rejection in a message's `reason`: its position among its causes, plus one.
pub fn reason_code<C: Cause>(why: C) -> u8 {
    (why.index() + 1) as u8
}

/// The ROS 2 package the definitions belong to.
pub const PACKAGE: &str = "attitude_rt_msgs";

/// A message type of the recording: its ROS 2 name and definition.
pub trait RecordMessage: Serialize + for<'de> Deserialize<'de> {
    /// The type name, `attitude_rt_msgs/msg/…`.
    const NAME: &'static str;
    /// The `.msg` definition, the schema's data.
    const DEFINITION: &'static str;
}

macro_rules! message {
    ($ty:ty, $file:literal) => {
        impl RecordMessage for $ty {
            const NAME: &'static str = concat!("attitude_rt_msgs/msg/", $file);
            const DEFINITION: &'static str = include_str!(concat!("../../msg/", $file, ".msg"));
        }
    };
}
pub(super) use message;

/// A state sample of a world's wire (`S`) and what the recording process did with it. In CDR a
/// nested struct is its fields in order, so the wire sample is carried whole.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StateMsgOf<S> {
    /// What was done with it (a [`state_event`] code).
    pub event: u8,
    /// With a rejection, its code ([`reason_code`]); else 0.
    pub reason: u8,
    /// Older states it superseded in the same read.
    pub superseded: u64,
    /// When it was published or taken, CLOCK_MONOTONIC [ns]; 0 in sim.
    pub seen_ns: u64,
    /// The sample.
    pub sample: S,
}
/// `State.msg`: the paper world's state.
pub type StateMsg = StateMsgOf<StateSample>;
message!(StateMsg, "State");

/// Values of [`StateMsg::event`].
pub mod state_event {
    /// The plant published it.
    pub const PUBLISHED: u8 = 0;
    /// The plant published it again (lockstep, after a silence).
    pub const REPUBLISHED: u8 = 1;
    /// The controller's law stepped on it.
    pub const STEPPED: u8 = 2;
    /// A new plant: the law started over, then stepped on it.
    pub const RESTARTED: u8 = 3;
    /// Validation refused it; it was answered with zero torque.
    pub const REJECTED: u8 = 4;
    /// Not newer than the last state stepped on: ignored.
    pub const IGNORED: u8 = 5;
    /// A republished state: answered again with the last answer.
    pub const REANSWERED: u8 = 6;
    /// A newer state was taken in the same read: never answered.
    pub const SUPERSEDED: u8 = 7;
}

impl<S: Copy> StateMsgOf<S> {
    /// The message of `state`, seen at `seen_ns`, with what was done with it.
    pub fn new(state: &S, event: u8, reason: u8, superseded: u64, seen_ns: u64) -> StateMsgOf<S> {
        StateMsgOf { event, reason, superseded, seen_ns, sample: *state }
    }

    /// Whether the controller's law stepped on it (after starting over, for `RESTARTED`).
    pub fn stepped(&self) -> bool {
        self.event == state_event::STEPPED || self.event == state_event::RESTARTED
    }
}

/// A command sample of a world's wire (`S`) and what became of it, the wire sample carried
/// whole.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CommandMsgOf<S> {
    /// What was done with it (a [`torque_event`] code).
    pub event: u8,
    /// With a refusal, its code ([`reason_code`]); else 0.
    pub reason: u8,
    /// When it was sent or taken, CLOCK_MONOTONIC [ns]; 0 in sim.
    pub seen_ns: u64,
    /// Simulation time of the state it answers [ns].
    pub t_sim_ns: u64,
    /// The sample.
    pub sample: S,
}
/// `Torque.msg`: the paper world's command.
pub type TorqueMsg = CommandMsgOf<TorqueSample>;
message!(TorqueMsg, "Torque");

/// Values of [`TorqueMsg::event`].
pub mod torque_event {
    /// The controller sent the law's answer.
    pub const SENT: u8 = 0;
    /// The controller sent its last answer again, to a republished state.
    pub const SENT_AGAIN: u8 = 1;
    /// The controller sent zero torque, answering a rejected state.
    pub const SENT_ZERO: u8 = 2;
    /// The plant took it as its sample's fresh torque.
    pub const TAKEN: u8 = 3;
    /// The plant got it as an answer to an earlier state.
    pub const EARLIER: u8 = 4;
    /// The plant refused it.
    pub const REFUSED: u8 = 5;
    /// The run ended before the plant judged it.
    pub const UNJUDGED: u8 = 6;
}

impl<S: CommandWire> CommandMsgOf<S> {
    /// The message of `command`, seen at `seen_ns`, answering a state of a loop at `period_ns`.
    pub fn new(command: &S, event: u8, reason: u8, seen_ns: u64, period_ns: u64) -> CommandMsgOf<S> {
        CommandMsgOf { event, reason, seen_ns, t_sim_ns: command.seq().saturating_mul(period_ns), sample: *command }
    }
}

/// One sample of the plant, of a world that applies `C` (body torques [N m], rotor speeds
/// [rad/s]). Its definition names `applied` as its world does (`torque`, `rotors`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct StepMsgOf<C> {
    pub seen_ns: u64,
    pub k: u64,
    pub t: f64,
    pub has_fresh: bool,
    pub fresh: C,
    pub action: u8,
    pub applied: C,
    pub refused: u8,
    pub torque_dropped: bool,
    pub silent: bool,
    pub consecutive: u32,
}
/// `Step.msg`: one sample of the paper world's plant.
pub type StepMsg = StepMsgOf<[f64; 3]>;
message!(StepMsg, "Step");

/// The code of a refusal of the actuation in a step message's `refused` (0: none).
pub trait RefusalCode: Copy {
    /// Its code.
    fn code(self) -> u8;
}

/// The paper world's: `NON_FINITE` and `OVER_LIMIT` (`Step.msg`).
impl RefusalCode for ActuationRejection {
    fn code(self) -> u8 {
        match self {
            ActuationRejection::NonFinite => 1,
            ActuationRejection::OverLimit => 2,
        }
    }
}

/// The quadrotor's: the torque rejection's code (`RotorStep.msg`).
impl RefusalCode for TorqueRejection {
    fn code(self) -> u8 {
        reason_code(self)
    }
}

impl<C: Copy + Default> StepMsgOf<C> {
    /// Whether an answer came for the sample and was refused: no fresh command, and not for
    /// silence (or a withheld state, which `PlantSide::advance` tells apart: neither is
    /// silent).
    pub fn answer_refused(&self) -> bool {
        !self.has_fresh && !self.silent
    }

    /// The message of a plant step given `fresh`, seen at `seen_ns`.
    pub fn new<R: RefusalCode>(stepped: &Stepped<C, R>, fresh: Option<C>, silent: bool, consecutive: u32, seen_ns: u64) -> StepMsgOf<C> {
        StepMsgOf {
            seen_ns,
            k: stepped.k,
            t: stepped.t,
            has_fresh: fresh.is_some(),
            fresh: fresh.unwrap_or_default(),
            action: match stepped.actuated.action {
                MissAction::Fresh => 0,
                MissAction::HoldLast => 1,
                MissAction::Zero | MissAction::Abort => 2,
            },
            applied: stepped.actuated.command,
            refused: stepped.refused.map_or(0, RefusalCode::code),
            torque_dropped: stepped.torque_dropped,
            silent,
            consecutive,
        }
    }
}

/// `Diagnostics.msg`: the law's diagnostics for one state, per axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct DiagnosticsMsg {
    pub seen_ns: u64,
    pub version: u32,
    pub flags: u32,
    pub seq: u64,
    pub t_pub_ns: u64,
    pub lambda1: [f64; 3],
    pub lambda2: [f64; 3],
    pub psi1: [f64; 3],
    pub psi2: [f64; 3],
    pub sliding: [f64; 3],
    pub robust_input: [f64; 3],
    pub mrac_input: [f64; 3],
    pub disturbance_estimate: [f64; 3],
    pub h_1: [f64; 3],
    pub h_2: [f64; 3],
    pub h1: [f64; 3],
    pub h2: [f64; 3],
    pub xi_hat_1: [f64; 3],
    pub xi_hat_2: [f64; 3],
    pub projection_hit: [u32; 3],
}
message!(DiagnosticsMsg, "Diagnostics");

impl DiagnosticsMsg {
    /// The message of `d`, sent at `seen_ns`.
    pub fn new(d: &DiagnosticsSample, seen_ns: u64) -> DiagnosticsMsg {
        let a = d.axes;
        DiagnosticsMsg {
            seen_ns,
            version: d.version,
            flags: d.flags,
            seq: d.seq,
            t_pub_ns: d.t_pub_ns,
            lambda1: a.map(|x| x.lambda1),
            lambda2: a.map(|x| x.lambda2),
            psi1: a.map(|x| x.psi[0]),
            psi2: a.map(|x| x.psi[1]),
            sliding: a.map(|x| x.sliding),
            robust_input: a.map(|x| x.robust_input),
            mrac_input: a.map(|x| x.mrac_input),
            disturbance_estimate: a.map(|x| x.disturbance_estimate),
            h_1: a.map(|x| x.h[0]),
            h_2: a.map(|x| x.h[1]),
            h1: a.map(|x| x.h1),
            h2: a.map(|x| x.h2),
            xi_hat_1: a.map(|x| x.xi_hat[0]),
            xi_hat_2: a.map(|x| x.xi_hat[1]),
            projection_hit: a.map(|x| x.projection_hit),
        }
    }
}

/// `Fault.msg`: a request of the live fault service and its answer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct FaultMsg {
    pub seen_ns: u64,
    pub at_sample: u64,
    pub op: u32,
    pub status: u32,
    pub first_sample: u64,
    pub slot: u32,
    pub spec: FaultSpecWire,
}
message!(FaultMsg, "Fault");

/// Values of [`FaultMsg::op`] beyond the fault service's request codes (1 add, 2 clear, 3 list).
pub mod fault_op {
    /// A fault window began at the sample.
    pub const STARTED: u32 = 4;
    /// A fault window ended just before the sample.
    pub const ENDED: u32 = 5;
}

impl FaultMsg {
    /// Whether it is a request of the live fault service (not a window's edge).
    pub fn is_request(&self) -> bool {
        self.op < fault_op::STARTED
    }

    /// The message of the window of `spec` (in `slot`) beginning or ending at sample `k`.
    pub fn edge(spec: &FaultSpecWire, slot: usize, started: bool, k: u64, seen_ns: u64) -> FaultMsg {
        FaultMsg {
            seen_ns,
            at_sample: k,
            op: if started { fault_op::STARTED } else { fault_op::ENDED },
            status: 0,
            first_sample: k,
            slot: slot as u32,
            spec: *spec,
        }
    }
}

/// `Event.msg`: a change in the life of the loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct EventMsg {
    pub kind: u8,
    pub seen_ns: u64,
    pub seq: u64,
}
message!(EventMsg, "Event");

/// `Identity.msg`: an identity the controller published, as the plant took it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct IdentityMsg {
    pub seen_ns: u64,
    pub seq: u64,
    pub accepted: bool,
    pub name: String,
    pub law: String,
    pub software: String,
    pub summary: String,
}
message!(IdentityMsg, "Identity");

impl IdentityMsg {
    /// The message of `identity`, seen at `seen_ns` at the plant's sample `seq`.
    pub fn new(identity: &IdentitySample, accepted: bool, seen_ns: u64, seq: u64) -> IdentityMsg {
        let [name, law, software, summary] = identity.texts();
        IdentityMsg { seen_ns, seq, accepted, name, law, software, summary }
    }

    /// Whether it names our controller (`attitude-rt controller`).
    pub fn is_ours(&self) -> bool {
        self.accepted && self.name == OUR_CONTROLLER_NAME
    }

    /// The controller it names, in one line.
    pub fn line(&self) -> String {
        format!("{} (law {}, version {}): {}", self.name, self.law, self.software, self.summary)
    }
}

/// Values of [`EventMsg::kind`].
pub mod event_kind {
    /// The other process was found gone.
    pub const PEER_LOST: u8 = 0;
    /// Controller: a new plant started over.
    pub const RESTARTED: u8 = 1;
    /// Controller: the law joined again at the measured state after missed samples.
    pub const REJOINED: u8 = 2;
    /// SIGINT or SIGTERM stopped the loop.
    pub const STOPPED: u8 = 3;
    /// Plant: a fault kept this sample's state back.
    pub const WITHHELD: u8 = 4;
}

/// `Miss.msg`: one deadline miss as the miss journal has it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct MissMsg {
    pub t_ns: u64,
    pub seq: u64,
    pub kind: String,
    pub class: String,
    pub count: u64,
    pub excess_ns: u64,
    pub wall_ns: u64,
    pub cpu_ns: u64,
    pub involuntary_switches: u64,
    pub run_delay_ns: u64,
    pub steal_ns: u64,
}
message!(MissMsg, "Miss");

/// `Outage.msg`: one outage of control as the plant's report lists it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct OutageMsg {
    pub from_t: f64,
    pub detected_t: f64,
    pub peer_dead: bool,
    pub cycles: u64,
    pub resumed: bool,
    pub resumed_t: f64,
    pub from_wall_s: f64,
    pub ended: bool,
    pub wall_s: f64,
}
message!(OutageMsg, "Outage");

/// `Stats.msg`: one live statistics snapshot, its histograms as one array per percentile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct StatsMsg {
    pub version: u32,
    pub role: u32,
    pub seq: u64,
    pub t_pub_ns: u64,
    pub period_ns: u64,
    pub cycles: u64,
    pub flags: u32,
    pub fifo_priority: u32,
    pub cpu: i32,
    pub silent_cycles: u32,
    pub cpu_percent: f64,
    pub histogram: [String; STATS_HISTOGRAMS],
    pub total: [[u64; STATS_HISTOGRAMS]; 7],
    pub second: [[u64; STATS_HISTOGRAMS]; 7],
    pub misses: [u64; 4],
    pub outages: u64,
    pub t: f64,
    pub angle: [f64; 3],
    pub setpoint: [f64; 3],
    pub reference: [f64; 3],
    pub torque: [f64; 3],
    pub angle_limit: [f64; 3],
    pub torque_limit: f64,
}
message!(StatsMsg, "Stats");

/// The seven fields of a latency summary, in `Stats.msg`'s order (count, p50 … p99.99, max).
fn latency_fields(l: &LatencyStats) -> [u64; 7] {
    let [p50, p90, p99, p99_9, p99_99, max] = l.percentiles_ns();
    [l.count, p50, p90, p99, p99_9, p99_99, max]
}

/// `[field][slot]` of one summary of every histogram (`Stats.msg` has one array per field).
fn by_field(h: &[HistogramStats; STATS_HISTOGRAMS], summary: impl Fn(&HistogramStats) -> &LatencyStats) -> [[u64; STATS_HISTOGRAMS]; 7] {
    let fields = h.each_ref().map(|h| latency_fields(summary(h)));
    std::array::from_fn(|f| std::array::from_fn(|slot| fields[slot][f]))
}

impl StatsMsg {
    /// The message of snapshot `s`.
    pub fn new(s: &StatsSample) -> StatsMsg {
        let tracking = &s.tracking;
        StatsMsg {
            version: s.version,
            role: s.role,
            seq: s.seq,
            t_pub_ns: s.t_pub_ns,
            period_ns: s.period_ns,
            cycles: s.cycles,
            flags: s.flags,
            fifo_priority: s.fifo_priority,
            cpu: s.cpu,
            silent_cycles: s.silent_cycles,
            cpu_percent: s.cpu_percent,
            histogram: s.histograms.each_ref().map(|h| h.name().to_string()),
            total: by_field(&s.histograms, |h| &h.total),
            second: by_field(&s.histograms, |h| &h.last_second),
            misses: s.misses,
            outages: s.outages,
            t: tracking.t,
            angle: tracking.angle,
            setpoint: tracking.setpoint,
            reference: tracking.reference,
            torque: tracking.torque,
            angle_limit: tracking.angle_limit,
            torque_limit: tracking.torque_limit,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::quadrotor_msgs::{FlightDiagnosticsMsg, QuadrotorStateMsg, RotorStepMsg, RotorsMsg};

    #[test]
    fn docs_recording_md_has_every_definition_as_it_is() {
        let docs = include_str!("../../docs/recording.md");
        for (name, definition) in [
            (StateMsg::NAME, StateMsg::DEFINITION),
            (TorqueMsg::NAME, TorqueMsg::DEFINITION),
            (StepMsg::NAME, StepMsg::DEFINITION),
            (DiagnosticsMsg::NAME, DiagnosticsMsg::DEFINITION),
            (FaultMsg::NAME, FaultMsg::DEFINITION),
            (EventMsg::NAME, EventMsg::DEFINITION),
            (MissMsg::NAME, MissMsg::DEFINITION),
            (OutageMsg::NAME, OutageMsg::DEFINITION),
            (IdentityMsg::NAME, IdentityMsg::DEFINITION),
            (StatsMsg::NAME, StatsMsg::DEFINITION),
            (QuadrotorStateMsg::NAME, QuadrotorStateMsg::DEFINITION),
            (RotorsMsg::NAME, RotorsMsg::DEFINITION),
            (RotorStepMsg::NAME, RotorStepMsg::DEFINITION),
            (FlightDiagnosticsMsg::NAME, FlightDiagnosticsMsg::DEFINITION),
        ] {
            assert!(docs.contains(&format!("### `{name}`\n\n```\n{definition}```")), "docs/recording.md lacks {name} as in msg/");
        }
    }

    #[test]
    fn a_state_goes_through_cdr_and_back_unchanged() {
        let state = StateSample { seq: 42, angle: [0.1, -0.0, f64::MIN_POSITIVE], ..StateSample::blank() };
        let msg = StateMsg::new(&state, state_event::SUPERSEDED, 3, 9, 77);
        let bytes = crate::recording::cdr_encode(&msg);
        // CDR little endian's encapsulation header, then the fields aligned to their size.
        assert_eq!(&bytes[..4], &[0, 1, 0, 0]);
        let back: StateMsg = cdr::deserialize(&bytes).unwrap();
        assert_eq!(bytemuck::bytes_of(&back.sample), bytemuck::bytes_of(&state));
        assert_eq!((back.event, back.reason, back.superseded, back.seen_ns), (state_event::SUPERSEDED, 3, 9, 77));
    }
}
