//! Physical airframe parameters (the paper's Table 1) and the model coefficients v1..v8.

use serde::{Deserialize, Serialize};

/// Rigid-body parameters of the quadrotor (paper Table 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Airframe {
    /// Moment of inertia about the body x axis [kg·m²]. Default 4.856e-3.
    pub ix: f64,
    /// Moment of inertia about the body y axis [kg·m²]. Default 4.856e-3.
    pub iy: f64,
    /// Moment of inertia about the body z axis [kg·m²]. Default 8.801e-3.
    pub iz: f64,
    /// Arm length from the centre to a rotor [m]. Default 0.225.
    pub arm_length: f64,
    /// Rotor inertia J [kg·m²] (Table 1 calls it a drag coefficient; see D8). Default 1.14e-7.
    pub rotor_inertia: f64,
}

impl Default for Airframe {
    fn default() -> Self {
        Airframe { ix: 4.856e-3, iy: 4.856e-3, iz: 8.801e-3, arm_length: 0.225, rotor_inertia: 1.14e-7 }
    }
}

impl Airframe {
    /// The same airframe with all three inertias multiplied by `scale` (arm and rotor unchanged).
    #[must_use]
    pub fn with_inertia_scale(&self, scale: f64) -> Airframe {
        Airframe { ix: self.ix * scale, iy: self.iy * scale, iz: self.iz * scale, ..*self }
    }

    /// The coefficients v1..v8 of the paper's Eq. 1–2 for this airframe.
    pub fn coefficients(&self) -> Coefficients {
        Coefficients {
            v1: (self.iy - self.iz) / self.ix,
            v2: self.rotor_inertia / self.ix,
            v3: (self.iz - self.ix) / self.iy,
            v4: self.rotor_inertia / self.iy,
            v5: (self.ix - self.iy) / self.iz,
            v6: self.arm_length / self.ix,
            v7: self.arm_length / self.iy,
            v8: self.arm_length / self.iz,
        }
    }

    /// Names the first parameter that is not finite and strictly positive, with its value.
    pub fn invalid_field(&self) -> Option<(&'static str, f64)> {
        [("ix", self.ix), ("iy", self.iy), ("iz", self.iz), ("arm_length", self.arm_length), ("rotor_inertia", self.rotor_inertia)]
            .into_iter()
            .find(|(_, v)| !(v.is_finite() && *v > 0.0))
    }
}

/// The coefficients of the attitude model, Eq. 1–2 of the paper.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficients {
    /// (Iy − Iz)/Ix, gyroscopic coupling into roll.
    pub v1: f64,
    /// J/Ix, rotor gyroscopic term into roll.
    pub v2: f64,
    /// (Iz − Ix)/Iy, gyroscopic coupling into pitch.
    pub v3: f64,
    /// J/Iy, rotor gyroscopic term into pitch.
    pub v4: f64,
    /// (Ix − Iy)/Iz, gyroscopic coupling into yaw.
    pub v5: f64,
    /// l/Ix, roll torque gain [1/(kg·m)].
    pub v6: f64,
    /// l/Iy, pitch torque gain [1/(kg·m)].
    pub v7: f64,
    /// l/Iz, yaw torque gain [1/(kg·m)].
    pub v8: f64,
}

impl Coefficients {
    /// Drift accelerations ξ [rad/s²] of roll, pitch and yaw for the given rates and residual
    /// rotor speed `omega_r` [rad/s].
    pub fn drift(&self, rate: &[f64; 3], omega_r: f64) -> [f64; 3] {
        let [xb, xd, xf] = *rate;
        [self.v1 * xd * xf + self.v2 * omega_r * xd, self.v3 * xb * xf - self.v4 * omega_r * xb, self.v5 * xb * xd]
    }

    /// Torque-to-acceleration gains [v6, v7, v8] of roll, pitch and yaw.
    pub fn input_gain(&self) -> [f64; 3] {
        [self.v6, self.v7, self.v8]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nominal_coefficients_match_the_formulation() {
        let c = Airframe::default().coefficients();
        assert!((c.v1 + 0.81239703).abs() < 1e-8);
        assert!((c.v3 - 0.81239703).abs() < 1e-8);
        assert_eq!(c.v5, 0.0);
        assert!((c.v2 - 2.34761e-5).abs() < 1e-10);
        assert!((c.v6 - 46.334432).abs() < 1e-6);
        assert!((c.v8 - 25.565277).abs() < 1e-6);
    }

    #[test]
    fn inertia_scale_leaves_ratios_and_divides_gains() {
        let nominal = Airframe::default().coefficients();
        let scaled = Airframe::default().with_inertia_scale(1.2).coefficients();
        assert!((scaled.v1 - nominal.v1).abs() < 1e-15);
        assert!((scaled.v6 * 1.2 - nominal.v6).abs() < 1e-12);
    }

    #[test]
    fn invalid_field_names_the_first_bad_parameter() {
        let mut a = Airframe::default();
        assert_eq!(a.invalid_field(), None);
        a.iz = f64::NAN;
        assert_eq!(a.invalid_field().map(|f| f.0), Some("iz"));
        a.ix = -1.0;
        assert_eq!(a.invalid_field(), Some(("ix", -1.0)));
    }
}
