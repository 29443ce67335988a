//! The versioned `#[repr(C)]` samples exchanged between plant and controller (wire version 3).
//!
//! Field order, sizes and offsets are a stable ABI documented in `docs/wire-format.md` and
//! declared for C in `include/attitude_rt.h`; the iceoryx2 type names below (with the `iceoryx2`
//! feature, which derives iceoryx2's `ZeroCopySend`) let a process built
//! elsewhere (C, C++, Python) open the services. Only fixed-size integers and f64 (plain arrays)
//! appear, no padding: every type is `bytemuck::Pod`. A change of layout bumps
//! [`WIRE_VERSION`] and the type names.

use crate::header::{CommandWire, DiagnosticsWire, StateWire, WireSet};
use crate::validate::StateRejection;
use bytemuck::{Pod, Zeroable};
use core::f64::consts::FRAC_PI_2;
#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Version of the wire layout carried in every sample's `version` field.
pub const WIRE_VERSION: u32 = 3;

/// iceoryx2 type name of [`StateSample`].
pub const STATE_TYPE_NAME: &str = "attitude_rt::StateSample.v3";
/// iceoryx2 type name of [`TorqueSample`].
pub const TORQUE_TYPE_NAME: &str = "attitude_rt::TorqueSample.v3";
/// iceoryx2 type name of [`DiagnosticsSample`].
pub const DIAGNOSTICS_TYPE_NAME: &str = "attitude_rt::DiagnosticsSample.v3";
/// iceoryx2 type name of [`IdentitySample`].
pub const IDENTITY_TYPE_NAME: &str = "attitude_rt::IdentitySample.v3";
/// The name attitude-rt's own controller process gives in its identity.
pub const OUR_CONTROLLER_NAME: &str = "attitude-rt";

/// `StateSample::flags` bit: this is the run's last sample; the controller answers it and stops.
pub const STATE_FLAG_LAST: u32 = 1;
/// `StateSample::flags` bit: `applied_torque` holds the torque the plant held over the period
/// that ended at this sample.
pub const STATE_FLAG_APPLIED: u32 = 2;
/// `StateSample::flags` bit: the plant publishes on a wall-clock schedule (real-time pacing), so
/// that a state arriving late is a miss; without it (lockstep) there is no deadline.
pub const STATE_FLAG_PACED: u32 = 4;

/// Measured attitude published by the plant (or a HIL rig) once per control period, with what a
/// controller needs to act on it alone: the period, the set-point, the reference trajectory the
/// plant judges the controller against, and the judge's limits and the airframe's nominal
/// inertias (the same in every sample of a run). Its serde form is its fields in order: the
/// recording's messages carry it so.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable, Serialize, Deserialize)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::StateSample.v3"))]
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
    /// The plant's reference angle ψ1 of roll, pitch, yaw at this sample [rad]: the judge's
    /// tracking error is λ1 = angle − ψ1.
    pub reference_angle: [f64; 3],
    /// The plant's reference rate ψ2 = dψ1/dt of roll, pitch, yaw at this sample [rad/s].
    pub reference_rate: [f64; 3],
    /// Barrier j9 of roll, pitch, yaw [rad]: the judge requires |angle − ψ1| < j9 at every sample.
    pub barrier: [f64; 3],
    /// Angle limit kc of roll, pitch, yaw [rad]: the judge requires |angle| < kc at every sample.
    pub angle_limit: [f64; 3],
    /// Torque limit of roll, pitch, yaw [N·m]: the plant refuses a torque with |U| above it.
    pub torque_limit: [f64; 3],
    /// Nominal moments of inertia Ix, Iy, Iz of the airframe [kg·m²].
    pub inertia: [f64; 3],
    /// Nominal arm length l [m]: an axis' angular acceleration per torque is l/I.
    pub arm_length: f64,
}

/// What the plant judges against and what a controller may assume of the airframe: the same in
/// every state sample of a run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JudgeDescription {
    /// Barrier j9 on |angle − ψ1| per axis [rad].
    pub barrier: [f64; 3],
    /// Angle limit kc on |angle| per axis [rad].
    pub angle_limit: [f64; 3],
    /// Torque limit per axis [N·m].
    pub torque_limit: [f64; 3],
    /// Nominal moments of inertia Ix, Iy, Iz [kg·m²].
    pub inertia: [f64; 3],
    /// Nominal arm length l [m].
    pub arm_length: f64,
}

/// `TorqueSample::status`: the torque is the controller's output for the echoed state.
pub const TORQUE_STATUS_OK: u32 = 0;
/// `TorqueSample::status`: the echoed state was refused (invalid); the torque is zero.
pub const TORQUE_STATUS_STATE_REJECTED: u32 = 1;
/// `TorqueSample::status`: the controller's own state diverged and it cannot go on; the torque
/// is zero and the plant ends the run as diverged.
pub const TORQUE_STATUS_DIVERGED: u32 = 2;

/// Torque command published by the controller in answer to one [`StateSample`]: the command
/// only (56 bytes); diagnostics travel on their own service. Its serde form is its fields in
/// order.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable, Serialize, Deserialize)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::TorqueSample.v3"))]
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
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::AxisDiagnostics.v3"))]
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
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::DiagnosticsSample.v3"))]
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

/// Bytes of [`IdentitySample::name`], [`IdentitySample::law`] and [`IdentitySample::software`].
pub const IDENTITY_FIELD_BYTES: usize = 32;
/// Bytes of [`IdentitySample::summary`].
pub const IDENTITY_SUMMARY_BYTES: usize = 256;

/// Who the controller is, published on `<prefix>/identity` before its first answer to a plant
/// (and again after it found a new plant), so that the plant's report names the controller it
/// judged. Each text is UTF-8, padded with NUL bytes; a text filling its field has no NUL.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
#[cfg_attr(feature = "iceoryx2", derive(ZeroCopySend), type_name("attitude_rt::IdentitySample.v3"))]
pub struct IdentitySample {
    /// Wire layout version, [`WIRE_VERSION`].
    pub version: u32,
    /// Zero (reserved).
    pub flags: u32,
    /// The controller's name, e.g. `attitude-rt` or `pd_controller.py`.
    pub name: [u8; IDENTITY_FIELD_BYTES],
    /// Its control law, e.g. `pbntsmc` or `pd`.
    pub law: [u8; IDENTITY_FIELD_BYTES],
    /// Its software version.
    pub software: [u8; IDENTITY_FIELD_BYTES],
    /// Free text: its gains or settings in one line.
    pub summary: [u8; IDENTITY_SUMMARY_BYTES],
}

/// `text` as a NUL-padded field of `N` bytes, cut at a character boundary if longer.
fn text_field<const N: usize>(text: &str) -> [u8; N] {
    let mut end = text.len().min(N);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    let mut field = [0u8; N];
    field[..end].copy_from_slice(&text.as_bytes()[..end]);
    field
}

/// The text of a NUL-padded field: up to its first NUL, invalid UTF-8 replaced.
fn field_text(field: &[u8]) -> String {
    let end = field.iter().position(|&b| b == 0).unwrap_or(field.len());
    String::from_utf8_lossy(&field[..end]).into_owned()
}

impl IdentitySample {
    /// The identity of controller `name` with control law `law`, software version `software`
    /// and a one-line `summary`; each text is cut to its field.
    pub fn new(name: &str, law: &str, software: &str, summary: &str) -> IdentitySample {
        IdentitySample {
            version: WIRE_VERSION,
            flags: 0,
            name: text_field(name),
            law: text_field(law),
            software: text_field(software),
            summary: text_field(summary),
        }
    }

    /// The texts [name, law, software, summary], each up to its first NUL.
    pub fn texts(&self) -> [String; 4] {
        [field_text(&self.name), field_text(&self.law), field_text(&self.software), field_text(&self.summary)]
    }
}
impl StateSample {
    /// The judge's description this sample carries.
    pub fn judge(&self) -> JudgeDescription {
        JudgeDescription {
            barrier: self.barrier,
            angle_limit: self.angle_limit,
            torque_limit: self.torque_limit,
            inertia: self.inertia,
            arm_length: self.arm_length,
        }
    }

    /// An all-zero sample of the current wire version, to fill in.
    pub fn blank() -> StateSample {
        StateSample { version: WIRE_VERSION, ..Zeroable::zeroed() }
    }

    /// The torque held over the period that ended at this sample, if the plant reported it.
    pub fn applied(&self) -> Option<[f64; 3]> {
        (self.flags & STATE_FLAG_APPLIED != 0).then_some(self.applied_torque)
    }
}

/// The paper world's wire: [`StateSample`], [`TorqueSample`], [`DiagnosticsSample`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PaperWire;

impl WireSet for PaperWire {
    type State = StateSample;
    type Command = TorqueSample;
    type Diagnostics = DiagnosticsSample;
}

impl StateWire for StateSample {
    fn blank() -> StateSample {
        StateSample::blank()
    }

    fn version(&self) -> u32 {
        self.version
    }

    fn flags(&self) -> u32 {
        self.flags
    }

    fn seq(&self) -> u64 {
        self.seq
    }

    fn t_pub_ns(&self) -> u64 {
        self.t_pub_ns
    }

    fn period_ns(&self) -> u64 {
        self.period_ns
    }

    fn set_t_pub_ns(&mut self, t_pub_ns: u64) {
        self.t_pub_ns = t_pub_ns;
    }

    /// Finite angles, rates, applied torque and set-point; roll, pitch and every set-point angle
    /// within (−π/2, π/2), where the law's Euler angles are defined.
    fn check_values(&self) -> Result<(), StateRejection> {
        if ![&self.angle, &self.rate, &self.applied_torque, &self.setpoint].into_iter().flatten().all(|v| v.is_finite()) {
            return Err(StateRejection::NonFinite);
        }
        if self.angle[..2].iter().chain(self.setpoint.iter()).any(|a| a.abs() >= FRAC_PI_2) {
            return Err(StateRejection::AngleOutOfRange);
        }
        Ok(())
    }

    /// The same t_sim_ns, angles, rates and set-point.
    fn same_measurement(&self, other: &StateSample) -> bool {
        (self.t_sim_ns, self.angle, self.rate, self.setpoint) == (other.t_sim_ns, other.angle, other.rate, other.setpoint)
    }
}

impl CommandWire for TorqueSample {
    type Values = [f64; 3];

    fn answer<S: StateWire>(state: &S, t_pub_ns: u64, status: u32, torque: [f64; 3]) -> TorqueSample {
        TorqueSample { version: WIRE_VERSION, status, seq: state.seq(), state_t_pub_ns: state.t_pub_ns(), t_pub_ns, torque }
    }

    fn version(&self) -> u32 {
        self.version
    }

    fn status(&self) -> u32 {
        self.status
    }

    fn seq(&self) -> u64 {
        self.seq
    }

    fn state_t_pub_ns(&self) -> u64 {
        self.state_t_pub_ns
    }

    fn t_pub_ns(&self) -> u64 {
        self.t_pub_ns
    }

    fn values(&self) -> [f64; 3] {
        self.torque
    }

    fn restamped(&self, state_t_pub_ns: u64, t_pub_ns: u64) -> TorqueSample {
        TorqueSample { state_t_pub_ns, t_pub_ns, ..*self }
    }
}

impl DiagnosticsWire for DiagnosticsSample {
    fn version(&self) -> u32 {
        self.version
    }

    fn seq(&self) -> u64 {
        self.seq
    }

    fn values_finite(&self) -> bool {
        self.axes.iter().all(|a| {
            [a.lambda1, a.lambda2, a.psi[0], a.psi[1], a.sliding, a.robust_input, a.mrac_input]
                .into_iter()
                .chain([a.disturbance_estimate, a.h[0], a.h[1], a.h1, a.h2, a.xi_hat[0], a.xi_hat[1]])
                .all(f64::is_finite)
        })
    }
}

impl DiagnosticsSample {
    /// The diagnostics of the state with index `seq`.
    pub fn new(seq: u64, t_pub_ns: u64, axes: [AxisDiagnosticsWire; 3]) -> DiagnosticsSample {
        DiagnosticsSample { version: WIRE_VERSION, flags: 0, seq, t_pub_ns, axes }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    #[test]
    fn layout_is_the_documented_abi() {
        assert_eq!((size_of::<StateSample>(), align_of::<StateSample>()), (288, 8));
        assert_eq!(offset_of!(StateSample, seq), 8);
        assert_eq!(offset_of!(StateSample, t_pub_ns), 24);
        assert_eq!(offset_of!(StateSample, period_ns), 32);
        assert_eq!(offset_of!(StateSample, angle), 40);
        assert_eq!(offset_of!(StateSample, rate), 64);
        assert_eq!(offset_of!(StateSample, applied_torque), 88);
        assert_eq!(offset_of!(StateSample, setpoint), 112);
        assert_eq!(offset_of!(StateSample, reference_angle), 136);
        assert_eq!(offset_of!(StateSample, reference_rate), 160);
        assert_eq!(offset_of!(StateSample, barrier), 184);
        assert_eq!(offset_of!(StateSample, angle_limit), 208);
        assert_eq!(offset_of!(StateSample, torque_limit), 232);
        assert_eq!(offset_of!(StateSample, inertia), 256);
        assert_eq!(offset_of!(StateSample, arm_length), 280);
        assert_eq!((size_of::<IdentitySample>(), align_of::<IdentitySample>()), (360, 4));
        assert_eq!(offset_of!(IdentitySample, name), 8);
        assert_eq!(offset_of!(IdentitySample, law), 40);
        assert_eq!(offset_of!(IdentitySample, software), 72);
        assert_eq!(offset_of!(IdentitySample, summary), 104);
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
        assert_eq!(unsafe { IdentitySample::type_name() }, IDENTITY_TYPE_NAME);
    }

    #[test]
    fn an_answer_echoes_its_state_and_bytes_round_trip() {
        let state = StateSample { seq: 7, t_pub_ns: 123, setpoint: [0.3, -1e-300, f64::MIN_POSITIVE], ..StateSample::blank() };
        let wire = TorqueSample::answer(&state, 456, TORQUE_STATUS_OK, [0.1, -0.2, 1.0 / 3.0]);
        assert_eq!((wire.seq, wire.state_t_pub_ns, wire.t_pub_ns, wire.version), (7, 123, 456, WIRE_VERSION));
        let bytes = bytemuck::bytes_of(&state);
        assert_eq!(bytemuck::pod_read_unaligned::<StateSample>(bytes), state);
    }

    #[test]
    fn the_applied_torque_travels_with_its_flag() {
        let s = StateSample { flags: STATE_FLAG_APPLIED | STATE_FLAG_LAST, applied_torque: [0.1, 0.0, -0.2], ..StateSample::blank() };
        assert_eq!(s.applied(), Some([0.1, 0.0, -0.2]));
        assert!(s.is_last());
        assert_eq!(StateSample::blank().applied(), None);
    }

    #[test]
    fn identity_texts_are_nul_padded_and_cut_at_a_character() {
        let id = IdentitySample::new("attitude-rt", "pbntsmc", "0.1.0", "");
        assert_eq!(id.texts(), ["attitude-rt", "pbntsmc", "0.1.0", ""].map(String::from));
        assert_eq!(&id.name[..12], b"attitude-rt\0");
        // 31 ASCII bytes then a two-byte character: the character does not fit and is left out.
        let long = format!("{}é", "a".repeat(31));
        let cut = IdentitySample::new(&long, "", "", "");
        assert_eq!(cut.texts()[0], "a".repeat(31));
        // A field full to its last byte has no NUL and is read whole; bad UTF-8 is replaced.
        let mut full = IdentitySample::new(&"b".repeat(40), "", "", "");
        assert_eq!(full.texts()[0], "b".repeat(32));
        full.law[0] = 0xff;
        assert_eq!(full.texts()[1], "\u{fffd}");
    }
}
