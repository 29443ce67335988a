//! The recording's messages: one Rust struct per ROS 2 message definition in `msg/`, field for
//! field in the definition's order, so that CDR (the `cdr` crate, little endian) encodes them as
//! any ROS 2 reader decodes the definition.

use attitude_wire::samples::{DiagnosticsSample, StateSample, TorqueSample};
use attitude_closed_loop::actuation::{ActuationRejection, MissAction};
use attitude_closed_loop::Stepped;
use attitude_wire::tally::Cause;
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
    ($ty:ident, $file:literal) => {
        impl RecordMessage for $ty {
            const NAME: &'static str = concat!("attitude_rt_msgs/msg/", $file);
            const DEFINITION: &'static str = include_str!(concat!("../../msg/", $file, ".msg"));
        }
    };
}

/// `State.msg`: a state sample and what the recording process did with it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct StateMsg {
    pub event: u8,
    pub reason: u8,
    pub superseded: u64,
    pub seen_ns: u64,
    pub version: u32,
    pub flags: u32,
    pub seq: u64,
    pub t_sim_ns: u64,
    pub t_pub_ns: u64,
    pub period_ns: u64,
    pub angle: [f64; 3],
    pub rate: [f64; 3],
    pub applied_torque: [f64; 3],
    pub setpoint: [f64; 3],
    pub reference_angle: [f64; 3],
    pub reference_rate: [f64; 3],
    pub barrier: [f64; 3],
    pub angle_limit: [f64; 3],
    pub torque_limit: [f64; 3],
    pub inertia: [f64; 3],
    pub arm_length: f64,
}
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

impl StateMsg {
    /// The message of `state`, seen at `seen_ns`, with what was done with it.
    pub fn new(state: &StateSample, event: u8, reason: u8, superseded: u64, seen_ns: u64) -> StateMsg {
        let s = *state;
        StateMsg {
            event,
            reason,
            superseded,
            seen_ns,
            version: s.version,
            flags: s.flags,
            seq: s.seq,
            t_sim_ns: s.t_sim_ns,
            t_pub_ns: s.t_pub_ns,
            period_ns: s.period_ns,
            angle: s.angle,
            rate: s.rate,
            applied_torque: s.applied_torque,
            setpoint: s.setpoint,
            reference_angle: s.reference_angle,
            reference_rate: s.reference_rate,
            barrier: s.barrier,
            angle_limit: s.angle_limit,
            torque_limit: s.torque_limit,
            inertia: s.inertia,
            arm_length: s.arm_length,
        }
    }

    /// The wire sample it carries.
    pub fn sample(&self) -> StateSample {
        StateSample {
            version: self.version,
            flags: self.flags,
            seq: self.seq,
            t_sim_ns: self.t_sim_ns,
            t_pub_ns: self.t_pub_ns,
            period_ns: self.period_ns,
            angle: self.angle,
            rate: self.rate,
            applied_torque: self.applied_torque,
            setpoint: self.setpoint,
            reference_angle: self.reference_angle,
            reference_rate: self.reference_rate,
            barrier: self.barrier,
            angle_limit: self.angle_limit,
            torque_limit: self.torque_limit,
            inertia: self.inertia,
            arm_length: self.arm_length,
        }
    }
}

/// `Torque.msg`: a torque sample and what became of it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct TorqueMsg {
    pub event: u8,
    pub reason: u8,
    pub seen_ns: u64,
    pub t_sim_ns: u64,
    pub version: u32,
    pub status: u32,
    pub seq: u64,
    pub state_t_pub_ns: u64,
    pub t_pub_ns: u64,
    pub torque: [f64; 3],
}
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

impl TorqueMsg {
    /// The message of `torque`, seen at `seen_ns`, answering a state of a loop at `period_ns`.
    pub fn new(torque: &TorqueSample, event: u8, reason: u8, seen_ns: u64, period_ns: u64) -> TorqueMsg {
        TorqueMsg {
            event,
            reason,
            seen_ns,
            t_sim_ns: torque.seq.saturating_mul(period_ns),
            version: torque.version,
            status: torque.status,
            seq: torque.seq,
            state_t_pub_ns: torque.state_t_pub_ns,
            t_pub_ns: torque.t_pub_ns,
            torque: torque.torque,
        }
    }

    /// The wire sample it carries.
    pub fn sample(&self) -> TorqueSample {
        TorqueSample {
            version: self.version,
            status: self.status,
            seq: self.seq,
            state_t_pub_ns: self.state_t_pub_ns,
            t_pub_ns: self.t_pub_ns,
            torque: self.torque,
        }
    }
}

/// `Step.msg`: one sample of the plant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct StepMsg {
    pub seen_ns: u64,
    pub k: u64,
    pub t: f64,
    pub has_fresh: bool,
    pub fresh: [f64; 3],
    pub action: u8,
    pub torque: [f64; 3],
    pub refused: u8,
    pub torque_dropped: bool,
    pub silent: bool,
    pub consecutive: u32,
}
message!(StepMsg, "Step");

impl StepMsg {
    /// The message of a plant step given `fresh`, seen at `seen_ns`.
    pub fn new(stepped: &Stepped, fresh: Option<[f64; 3]>, silent: bool, consecutive: u32, seen_ns: u64) -> StepMsg {
        StepMsg {
            seen_ns,
            k: stepped.k,
            t: stepped.t,
            has_fresh: fresh.is_some(),
            fresh: fresh.unwrap_or([0.0; 3]),
            action: match stepped.actuated.action {
                MissAction::Fresh => 0,
                MissAction::HoldLast => 1,
                MissAction::Zero | MissAction::Abort => 2,
            },
            torque: stepped.actuated.torque,
            refused: match stepped.refused {
                None => 0,
                Some(ActuationRejection::NonFinite) => 1,
                Some(ActuationRejection::OverLimit) => 2,
            },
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
    pub target: u32,
    pub kind: u32,
    pub axes: u32,
    pub present: u32,
    pub value: f64,
    pub seed: u64,
    pub start: f64,
    pub duration: f64,
}
message!(FaultMsg, "Fault");

/// `Event.msg`: a change in the life of the loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct EventMsg {
    pub kind: u8,
    pub seen_ns: u64,
    pub seq: u64,
}
message!(EventMsg, "Event");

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

#[cfg(test)]
mod tests {
    use super::*;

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
        assert_eq!(bytemuck::bytes_of(&back.sample()), bytemuck::bytes_of(&state));
        assert_eq!((back.event, back.reason, back.superseded, back.seen_ns), (state_event::SUPERSEDED, 3, 9, 77));
    }
}
