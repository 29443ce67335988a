//! The versioned `#[repr(C)]` samples exchanged between plant and controller (wire version 2).
//!
//! Field order, sizes and offsets are a stable ABI documented in `docs/wire-format.md` and
//! declared for C in `include/attitude_rt.h`; the iceoryx2 type names below (with the `iceoryx2`
//! feature, which derives iceoryx2's `ZeroCopySend`) let a process built
//! elsewhere (C, C++, Python) open the services. Only fixed-size integers and f64 (plain arrays)
//! appear, no padding: every type is `bytemuck::Pod`. A change of layout bumps
//! [`WIRE_VERSION`] and the type names.

use bytemuck::{Pod, Zeroable};
#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::ZeroCopySend;

/// Version of the wire layout carried in every sample's `version` field.
pub const WIRE_VERSION: u32 = 2;

/// iceoryx2 type name of [`StateSample`].
pub const STATE_TYPE_NAME: &str = "attitude_rt::StateSample.v2";
/// iceoryx2 type name of [`TorqueSample`].
pub const TORQUE_TYPE_NAME: &str = "attitude_rt::TorqueSample.v2";
/// iceoryx2 type name of [`DiagnosticsSample`].
pub const DIAGNOSTICS_TYPE_NAME: &str = "attitude_rt::DiagnosticsSample.v2";

/// `StateSample::flags` bit: this is the run's last sample; the controller answers it and stops.
pub const STATE_FLAG_LAST: u32 = 1;
/// `StateSample::flags` bit: `applied_torque` holds the torque the plant held over the period
/// that ended at this sample.
pub const STATE_FLAG_APPLIED: u32 = 2;
/// `StateSample::flags` bit: the plant publishes on a wall-clock schedule (real-time pacing), so
/// that a state arriving late is a miss; without it (lockstep) there is no deadline.
pub const STATE_FLAG_PACED: u32 = 4;

/// Measured attitude published by the plant (or a HIL rig) once per control period, with what a
/// controller needs to act on it alone: the period and the set-point.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::StateSample.v2"))]
pub struct StateSample {
    /// Wire layout version, [`WIRE_VERSION`].
    pub version: u32,
    /// Bit set of `STATE_FLAG_*`.
    pub flags: u32,
    /// Sample index k, increasing by one per control period from 0.
    pub seq: u64,
    /// Simulation (or rig) time of the sample t_k [ns].
    pub t_sim_ns: u64,
    /// CLOCK_MONOTONIC of the publisher at publish [ns].
    pub t_pub_ns: u64,
    /// Control period dt [ns], the same in every sample of a run.
    pub period_ns: u64,
    /// Roll, pitch, yaw angles [rad].
    pub angle: [f64; 3],
    /// Roll, pitch, yaw rates [rad/s].
    pub rate: [f64; 3],
    /// Torque actually held over the period that ended at this sample [N·m] (valid with
    /// `STATE_FLAG_APPLIED`): differs from the command when an answer was late or rejected.
    pub applied_torque: [f64; 3],
    /// Commanded attitude θd of roll, pitch, yaw at this sample [rad], each in (−π/2, π/2).
    pub setpoint: [f64; 3],
}

/// `TorqueSample::status`: the torque is the controller's output for the echoed state.
pub const TORQUE_STATUS_OK: u32 = 0;
/// `TorqueSample::status`: the echoed state was refused (invalid); the torque is zero.
pub const TORQUE_STATUS_STATE_REJECTED: u32 = 1;
/// `TorqueSample::status`: the controller's own state diverged and it cannot go on; the torque
/// is zero and the plant ends the run as diverged.
pub const TORQUE_STATUS_DIVERGED: u32 = 2;

/// Torque command published by the controller in answer to one [`StateSample`]: the command
/// only (56 bytes); diagnostics travel on their own service.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::TorqueSample.v2"))]
pub struct TorqueSample {
    /// Wire layout version, [`WIRE_VERSION`].
    pub version: u32,
    /// `TORQUE_STATUS_*`.
    pub status: u32,
    /// `seq` of the state sample this answers.
    pub seq: u64,
    /// `t_pub_ns` of the state sample this answers [ns].
    pub state_t_pub_ns: u64,
    /// CLOCK_MONOTONIC of the controller at publish [ns].
    pub t_pub_ns: u64,
    /// Torque U = [Uα, Uβ, Uγ] to hold over the next period [N·m].
    pub torque: [f64; 3],
}

/// What one controller axis computed for the answered state.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, Pod, Zeroable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::AxisDiagnostics.v2"))]
pub struct AxisDiagnosticsWire {
    /// λ1 = x1 − ψ1 [rad].
    pub lambda1: f64,
    /// λ2 [rad/s].
    pub lambda2: f64,
    /// Reference model [ψ1 (rad), ψ2 (rad/s)].
    pub psi: [f64; 2],
    /// Sliding variable Y.
    pub sliding: f64,
    /// Robust input ū [rad/s²].
    pub robust_input: f64,
    /// MRAC input u [rad/s²].
    pub mrac_input: f64,
    /// Disturbance estimate d̂ [rad/s²].
    pub disturbance_estimate: f64,
    /// Adaptive gain Ĥ = [Ĥ1, Ĥ2].
    pub h: [f64; 2],
    /// Adaptive gain ĥ1.
    pub h1: f64,
    /// Adaptive gain ĥ2.
    pub h2: f64,
    /// Uncertainty estimate Ξ̂ = [Ξ̂1, Ξ̂2].
    pub xi_hat: [f64; 2],
    /// 1 if this sample's update clamped ĥ1 or ĥ2, else 0.
    pub projection_hit: u32,
    /// Zero; keeps the size a multiple of 8.
    pub reserved: u32,
}

/// The controller's per-axis diagnostics for one answered state, published on
/// `<prefix>/diagnostics` after the torque, off the round trip. Optional for a foreign
/// controller: the plant judges from its own state either way.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::DiagnosticsSample.v2"))]
pub struct DiagnosticsSample {
    /// Wire layout version, [`WIRE_VERSION`].
    pub version: u32,
    /// Zero (reserved).
    pub flags: u32,
    /// `seq` of the state sample these diagnostics belong to.
    pub seq: u64,
    /// CLOCK_MONOTONIC of the controller at publish [ns].
    pub t_pub_ns: u64,
    /// Roll, pitch, yaw.
    pub axes: [AxisDiagnosticsWire; 3],
}

impl StateSample {
    /// An all-zero sample of the current wire version, to fill in.
    pub fn blank() -> StateSample {
        StateSample {
            version: WIRE_VERSION,
            ..Zeroable::zeroed()
        }
    }

    /// The torque held over the period that ended at this sample, if the plant reported it.
    pub fn applied(&self) -> Option<[f64; 3]> {
        (self.flags & STATE_FLAG_APPLIED != 0).then_some(self.applied_torque)
    }

    /// Whether this is the run's last sample.
    pub fn is_last(&self) -> bool {
        self.flags & STATE_FLAG_LAST != 0
    }

    /// Whether the plant publishes on a wall-clock schedule (`STATE_FLAG_PACED`).
    pub fn is_paced(&self) -> bool {
        self.flags & STATE_FLAG_PACED != 0
    }
}

impl TorqueSample {
    /// The answer to `state` with status `status` and torque `torque` [N·m].
    pub fn answer(state: &StateSample, t_pub_ns: u64, status: u32, torque: [f64; 3]) -> TorqueSample {
        TorqueSample {
            version: WIRE_VERSION,
            status,
            seq: state.seq,
            state_t_pub_ns: state.t_pub_ns,
            t_pub_ns,
            torque,
        }
    }
}

impl DiagnosticsSample {
    /// The diagnostics of the state with index `seq`.
    pub fn new(seq: u64, t_pub_ns: u64, axes: [AxisDiagnosticsWire; 3]) -> DiagnosticsSample {
        DiagnosticsSample {
            version: WIRE_VERSION,
            flags: 0,
            seq,
            t_pub_ns,
            axes,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    #[test]
    fn layout_is_the_documented_abi() {
        assert_eq!((size_of::<StateSample>(), align_of::<StateSample>()), (136, 8));
        assert_eq!(offset_of!(StateSample, seq), 8);
        assert_eq!(offset_of!(StateSample, t_pub_ns), 24);
        assert_eq!(offset_of!(StateSample, period_ns), 32);
        assert_eq!(offset_of!(StateSample, angle), 40);
        assert_eq!(offset_of!(StateSample, rate), 64);
        assert_eq!(offset_of!(StateSample, applied_torque), 88);
        assert_eq!(offset_of!(StateSample, setpoint), 112);
        assert_eq!((size_of::<TorqueSample>(), align_of::<TorqueSample>()), (56, 8));
        assert_eq!(offset_of!(TorqueSample, torque), 32);
        assert_eq!((size_of::<AxisDiagnosticsWire>(), align_of::<AxisDiagnosticsWire>()), (120, 8));
        assert_eq!(offset_of!(AxisDiagnosticsWire, projection_hit), 112);
        assert_eq!((size_of::<DiagnosticsSample>(), align_of::<DiagnosticsSample>()), (384, 8));
        assert_eq!(offset_of!(DiagnosticsSample, axes), 24);
    }

    #[test]
    #[cfg(feature = "iceoryx2")]
    fn type_names_are_the_published_constants() {
        assert_eq!(unsafe { StateSample::type_name() }, STATE_TYPE_NAME);
        assert_eq!(unsafe { TorqueSample::type_name() }, TORQUE_TYPE_NAME);
        assert_eq!(unsafe { DiagnosticsSample::type_name() }, DIAGNOSTICS_TYPE_NAME);
    }

    #[test]
    fn an_answer_echoes_its_state_and_bytes_round_trip() {
        let state = StateSample {
            seq: 7,
            t_pub_ns: 123,
            setpoint: [0.3, -1e-300, f64::MIN_POSITIVE],
            ..StateSample::blank()
        };
        let wire = TorqueSample::answer(&state, 456, TORQUE_STATUS_OK, [0.1, -0.2, 1.0 / 3.0]);
        assert_eq!((wire.seq, wire.state_t_pub_ns, wire.t_pub_ns, wire.version), (7, 123, 456, WIRE_VERSION));
        let bytes = bytemuck::bytes_of(&state);
        assert_eq!(bytemuck::pod_read_unaligned::<StateSample>(bytes), state);
    }

    #[test]
    fn the_applied_torque_travels_with_its_flag() {
        let s = StateSample {
            flags: STATE_FLAG_APPLIED | STATE_FLAG_LAST,
            applied_torque: [0.1, 0.0, -0.2],
            ..StateSample::blank()
        };
        assert_eq!(s.applied(), Some([0.1, 0.0, -0.2]));
        assert!(s.is_last());
        assert_eq!(StateSample::blank().applied(), None);
    }
}
