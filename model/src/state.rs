//! Attitude state and axis naming.

use serde::{Deserialize, Serialize};

/// One rotational axis of the airframe.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// Rotation about the body x axis (α).
    Roll,
    /// Rotation about the body y axis (β).
    Pitch,
    /// Rotation about the body z axis (γ).
    Yaw,
}

/// The three axes in the order every array of this crate uses: roll, pitch, yaw.
pub const AXES: [Axis; 3] = [Axis::Roll, Axis::Pitch, Axis::Yaw];

impl Axis {
    /// Lower-case name of the axis (`roll`, `pitch`, `yaw`).
    pub const fn name(self) -> &'static str {
        match self {
            Axis::Roll => "roll",
            Axis::Pitch => "pitch",
            Axis::Yaw => "yaw",
        }
    }
}

/// Euler angles [rad] and their rates [rad/s], indexed roll, pitch, yaw.
///
/// `angle = [α, β, γ]`, `rate = [α', β', γ']`: the paper's X = [xa, xb, xc, xd, xe, xf]
/// with xa = angle[0], xb = rate[0], xc = angle[1], and so on.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct AttitudeState {
    /// Roll, pitch and yaw angles [rad].
    pub angle: [f64; 3],
    /// Roll, pitch and yaw angular rates [rad/s].
    pub rate: [f64; 3],
}

impl AttitudeState {
    /// `self + h·d`, component-wise.
    #[must_use]
    pub fn add_scaled(&self, h: f64, d: &AttitudeState) -> AttitudeState {
        let mut out = *self;
        for i in 0..3 {
            out.angle[i] += h * d.angle[i];
            out.rate[i] += h * d.rate[i];
        }
        out
    }

    /// True when every component is finite and no larger than `limit` in magnitude.
    pub fn is_bounded_by(&self, limit: f64) -> bool {
        self.angle.iter().chain(self.rate.iter()).all(|v| v.is_finite() && v.abs() <= limit)
    }
}
