//! The versioned `#[repr(C)]` samples exchanged between plant and controller.
//!
//! Field order, sizes and offsets are a stable ABI documented in `docs/wire-format.md`; the
//! iceoryx2 type names below let a process built elsewhere (C, C++, Python) open the services.
//! Only fixed-size integers and f64 appear. A change of layout bumps [`WIRE_VERSION`] and the
//! type names.

use attitude_controller::{AxisDiagnostics, ControlOutput};
use attitude_plant::AttitudeState;
use iceoryx2::prelude::ZeroCopySend;

/// Version of the wire layout carried in every sample's `version` field.
pub const WIRE_VERSION: u32 = 1;

/// iceoryx2 type name of [`StateSample`].
pub const STATE_TYPE_NAME: &str = "attitude_rt::StateSample.v1";
/// iceoryx2 type name of [`TorqueSample`].
pub const TORQUE_TYPE_NAME: &str = "attitude_rt::TorqueSample.v1";

/// `StateSample::flags` bit: this is the run's last sample; the controller answers it and stops.
pub const STATE_FLAG_LAST: u32 = 1;
/// `StateSample::flags` bit: `applied_torque` holds the torque the plant held over the period
/// that ended at this sample.
pub const STATE_FLAG_APPLIED: u32 = 2;

/// Measured attitude published by the plant (or a HIL rig) once per control period.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("attitude_rt::StateSample.v1")]
pub struct StateSample {
    /// Wire layout version, [`WIRE_VERSION`].
    pub version: u32,
    /// Bit set of `STATE_FLAG_*`.
    pub flags: u32,
    /// Sample index k, strictly increasing by one per control period.
    pub seq: u64,
    /// Simulation (or rig) time of the sample t_k [ns].
    pub t_sim_ns: u64,
    /// CLOCK_MONOTONIC of the publisher at publish [ns].
    pub t_pub_ns: u64,
    /// Roll, pitch, yaw angles [rad].
    pub angle: [f64; 3],
    /// Roll, pitch, yaw rates [rad/s].
    pub rate: [f64; 3],
    /// Torque actually held over the period that ended at this sample [N·m] (valid with
    /// `STATE_FLAG_APPLIED`): differs from the command when an answer was late or rejected.
    pub applied_torque: [f64; 3],
}

/// `TorqueSample::status`: the torque is the controller's output for the echoed state.
pub const TORQUE_STATUS_OK: u32 = 0;
/// `TorqueSample::status`: the echoed state was refused (non-finite); the torque is zero.
pub const TORQUE_STATUS_STATE_REJECTED: u32 = 1;

/// What one controller axis computed for the answered state, as carried on the wire.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("attitude_rt::AxisDiagnostics.v1")]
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

/// Torque command published by the controller in answer to one [`StateSample`].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("attitude_rt::TorqueSample.v1")]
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
    /// Controller diagnostics, roll, pitch, yaw.
    pub diagnostics: [AxisDiagnosticsWire; 3],
}

/// Why a received sample cannot be used.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleError {
    /// The `version` field is not [`WIRE_VERSION`]: the peer uses another layout.
    VersionMismatch {
        /// The version found in the sample.
        found: u32,
    },
}

impl core::fmt::Display for SampleError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SampleError::VersionMismatch { found } => write!(
                f,
                "sample has wire version {found}, this build speaks version {WIRE_VERSION}: refusing to read it"
            ),
        }
    }
}

impl std::error::Error for SampleError {}

fn check_version(found: u32) -> Result<(), SampleError> {
    if found == WIRE_VERSION {
        Ok(())
    } else {
        Err(SampleError::VersionMismatch { found })
    }
}

impl StateSample {
    /// A state sample of the current wire version; `applied` is the torque held over the
    /// period that ended at this sample, when there was one.
    pub fn new(
        seq: u64,
        t_sim_ns: u64,
        t_pub_ns: u64,
        state: &AttitudeState,
        applied: Option<[f64; 3]>,
        flags: u32,
    ) -> StateSample {
        StateSample {
            version: WIRE_VERSION,
            flags: flags | if applied.is_some() { STATE_FLAG_APPLIED } else { 0 },
            seq,
            t_sim_ns,
            t_pub_ns,
            angle: state.angle,
            rate: state.rate,
            applied_torque: applied.unwrap_or([0.0; 3]),
        }
    }

    /// Refuses a sample of another wire version.
    pub fn check_version(&self) -> Result<(), SampleError> {
        check_version(self.version)
    }

    /// The torque held over the period that ended at this sample, if the plant reported it.
    pub fn applied(&self) -> Option<[f64; 3]> {
        (self.flags & STATE_FLAG_APPLIED != 0).then_some(self.applied_torque)
    }

    /// The measured state, once the version is checked.
    pub fn state(&self) -> Result<AttitudeState, SampleError> {
        check_version(self.version)?;
        Ok(AttitudeState {
            angle: self.angle,
            rate: self.rate,
        })
    }

    /// Whether this is the run's last sample.
    pub fn is_last(&self) -> bool {
        self.flags & STATE_FLAG_LAST != 0
    }
}

impl From<&AxisDiagnostics> for AxisDiagnosticsWire {
    fn from(d: &AxisDiagnostics) -> Self {
        AxisDiagnosticsWire {
            lambda1: d.lambda1,
            lambda2: d.lambda2,
            psi: d.psi,
            sliding: d.sliding,
            robust_input: d.robust_input,
            mrac_input: d.mrac_input,
            disturbance_estimate: d.disturbance_estimate,
            h: d.h,
            h1: d.h1,
            h2: d.h2,
            xi_hat: d.xi_hat,
            projection_hit: u32::from(d.projection_hit),
            reserved: 0,
        }
    }
}

impl From<&AxisDiagnosticsWire> for AxisDiagnostics {
    fn from(d: &AxisDiagnosticsWire) -> Self {
        AxisDiagnostics {
            lambda1: d.lambda1,
            lambda2: d.lambda2,
            psi: d.psi,
            sliding: d.sliding,
            robust_input: d.robust_input,
            mrac_input: d.mrac_input,
            disturbance_estimate: d.disturbance_estimate,
            h: d.h,
            h1: d.h1,
            h2: d.h2,
            xi_hat: d.xi_hat,
            projection_hit: d.projection_hit != 0,
        }
    }
}

impl TorqueSample {
    /// The answer to `state` carrying the controller's output.
    pub fn answer(state: &StateSample, t_pub_ns: u64, output: &ControlOutput) -> TorqueSample {
        TorqueSample {
            version: WIRE_VERSION,
            status: TORQUE_STATUS_OK,
            seq: state.seq,
            state_t_pub_ns: state.t_pub_ns,
            t_pub_ns,
            torque: output.torque,
            diagnostics: [
                (&output.axes[0]).into(),
                (&output.axes[1]).into(),
                (&output.axes[2]).into(),
            ],
        }
    }

    /// The answer to a refused `state`: zero torque, status [`TORQUE_STATUS_STATE_REJECTED`].
    pub fn rejection(state: &StateSample, t_pub_ns: u64) -> TorqueSample {
        TorqueSample {
            status: TORQUE_STATUS_STATE_REJECTED,
            ..TorqueSample::answer(state, t_pub_ns, &ControlOutput::default())
        }
    }

    /// Refuses a sample of another wire version.
    pub fn check_version(&self) -> Result<(), SampleError> {
        check_version(self.version)
    }

    /// The controller output it carries, once the version is checked.
    pub fn output(&self) -> Result<ControlOutput, SampleError> {
        check_version(self.version)?;
        Ok(ControlOutput {
            torque: self.torque,
            axes: [
                (&self.diagnostics[0]).into(),
                (&self.diagnostics[1]).into(),
                (&self.diagnostics[2]).into(),
            ],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{align_of, offset_of, size_of};

    #[test]
    fn layout_is_the_documented_abi() {
        assert_eq!((size_of::<StateSample>(), align_of::<StateSample>()), (104, 8));
        assert_eq!(offset_of!(StateSample, seq), 8);
        assert_eq!(offset_of!(StateSample, t_pub_ns), 24);
        assert_eq!(offset_of!(StateSample, angle), 32);
        assert_eq!(offset_of!(StateSample, rate), 56);
        assert_eq!(offset_of!(StateSample, applied_torque), 80);
        assert_eq!((size_of::<AxisDiagnosticsWire>(), align_of::<AxisDiagnosticsWire>()), (120, 8));
        assert_eq!(offset_of!(AxisDiagnosticsWire, projection_hit), 112);
        assert_eq!((size_of::<TorqueSample>(), align_of::<TorqueSample>()), (416, 8));
        assert_eq!(offset_of!(TorqueSample, torque), 32);
        assert_eq!(offset_of!(TorqueSample, diagnostics), 56);
    }

    #[test]
    fn type_names_are_the_published_constants() {
        assert_eq!(unsafe { StateSample::type_name() }, STATE_TYPE_NAME);
        assert_eq!(unsafe { TorqueSample::type_name() }, TORQUE_TYPE_NAME);
    }

    #[test]
    fn output_survives_the_wire_bit_for_bit() {
        let mut output = ControlOutput::default();
        output.torque = [0.1, -1e-300, f64::MIN_POSITIVE];
        output.axes[1].h = [-15.000000000000002, -1.0];
        output.axes[2].projection_hit = true;
        output.axes[0].disturbance_estimate = 1.0 / 3.0;
        let state = StateSample::new(7, 7_000_000, 123, &AttitudeState::default(), None, 0);
        let wire = TorqueSample::answer(&state, 456, &output);
        assert_eq!((wire.seq, wire.state_t_pub_ns, wire.t_pub_ns), (7, 123, 456));
        assert_eq!(wire.output().unwrap(), output);
    }

    #[test]
    fn the_applied_torque_travels_with_its_flag() {
        let s = StateSample::new(2, 0, 0, &AttitudeState::default(), Some([0.1, 0.0, -0.2]), STATE_FLAG_LAST);
        assert_eq!(s.applied(), Some([0.1, 0.0, -0.2]));
        assert!(s.is_last());
        assert_eq!(StateSample::new(0, 0, 0, &AttitudeState::default(), None, 0).applied(), None);
    }

    #[test]
    fn a_foreign_version_is_refused() {
        let mut state = StateSample::new(1, 0, 0, &AttitudeState::default(), None, 0);
        state.version = 2;
        assert_eq!(state.state(), Err(SampleError::VersionMismatch { found: 2 }));
        let mut torque = TorqueSample::rejection(&StateSample::new(1, 0, 0, &AttitudeState::default(), None, 0), 0);
        assert_eq!(torque.status, TORQUE_STATUS_STATE_REJECTED);
        torque.version = 0;
        let err = torque.output().unwrap_err();
        assert!(err.to_string().contains("wire version 0"), "{err}");
    }
}
