//! The quadrotor's faults: which of the schedule's targets it takes (the pose's sensors, its
//! rotors, its IMU, its pose fix and the links), and its judgement of each fault from its truth, the position error per world axis
//! against the judge's position tolerance and the attitude (docs/faults.md, "The quadrotor").

use crate::fault_judge::{FaultJudgement, Stretch};
use crate::world::LoopEnd;
use attitude_plant::faults::{FaultSpec, FaultSpecError, FaultTarget};
use serde::{Deserialize, Serialize};

/// Whether the quadrotor takes `spec`, its IMU on or not (`imu`): every target but the
/// paper's actuator (its rotors have the `rotor` target), the IMU's only with the IMU on, with
/// the spec's own checks.
pub fn check_fault(spec: &FaultSpec, imu: bool) -> Result<(), FaultSpecError> {
    spec.validate()?;
    match spec.target {
        FaultTarget::Actuator => Err(FaultSpecError {
            field: "target",
            requirement: "actuator is the paper world's; the quadrotor takes angle, rate, rotor, gyro, accel, pose_fix, state_link and torque_link",
        }),
        FaultTarget::Gyro | FaultTarget::Accel if !imu => {
            Err(FaultSpecError { field: "target", requirement: "gyro and accel act on the IMU, which is off: set imu = true in [quadrotor]" })
        }
        _ => Ok(()),
    }
}

/// The tracking of one stretch of samples of a quadrotor fault.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FlightStretch {
    /// Samples in it.
    pub samples: u64,
    /// √(mean (ξ_i − ξ_ref,i)²) per world axis x, y, z [m] (`null` without samples).
    pub rmse_position_error: [Option<f64>; 3],
    /// max |ξ_i − ξ_ref,i| per world axis [m].
    pub max_position_error: [f64; 3],
    /// max |roll|, |pitch|, |yaw| of the truth [rad].
    pub max_abs_angle: [f64; 3],
    /// Times an axis's position error went from within the tolerance to on or beyond it.
    pub tolerance_crossings: [u64; 3],
    /// Samples at which the miss policy's command replaced a fresh one.
    pub torques_replaced: u64,
    /// Samples whose answer was refused (by the plant's checks or by the controller).
    pub answers_rejected: u64,
}

impl From<Stretch> for FlightStretch {
    /// The fault judge's stretch, fed the position error as its tracking error.
    fn from(s: Stretch) -> FlightStretch {
        FlightStretch {
            samples: s.samples,
            rmse_position_error: s.rmse_lambda1,
            max_position_error: s.max_abs_lambda1,
            max_abs_angle: s.max_abs_angle,
            tolerance_crossings: s.barrier_crossings,
            torques_replaced: s.torques_replaced,
            answers_rejected: s.answers_rejected,
        }
    }
}

/// What the quadrotor's judge found of one scheduled fault.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlightFaultJudgement {
    /// The fault as scheduled.
    pub fault: FaultSpec,
    /// During its window.
    pub during: FlightStretch,
    /// From the end of its window to the end of the run.
    pub after: FlightStretch,
    /// Per world axis, the time from the window's end until the position error stayed within
    /// the tolerance [s]: 0 if it never left it after the window, `null` if it was still
    /// beyond it at the run's end (or the run ended before the window did).
    pub back_within_tolerance_s: [Option<f64>; 3],
    /// Whether the run diverged during the window.
    pub diverged_in_window: bool,
    /// Whether the airframe crashed during the window.
    pub crashed_in_window: bool,
    /// Whether the miss policy `abort` ended the run during the window.
    pub aborted_in_window: bool,
}

impl FlightFaultJudgement {
    /// The fault judge's judgement `j` of a run that ended as `end` says: a run that ended
    /// early in the window, not aborted, diverged or crashed.
    pub fn of(j: FaultJudgement, end: &LoopEnd) -> FlightFaultJudgement {
        FlightFaultJudgement {
            fault: j.fault,
            during: j.during.into(),
            after: j.after.into(),
            back_within_tolerance_s: j.back_within_barrier_s,
            diverged_in_window: j.diverged_in_window && end.crashed.is_none(),
            crashed_in_window: j.diverged_in_window && end.crashed.is_some(),
            aborted_in_window: j.aborted_in_window,
        }
    }
}
