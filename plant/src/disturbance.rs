//! External disturbance torques n(t) [rad/s²] (the paper's Eq. 52 and the stress tests).

use core::f64::consts::PI;
use serde::{Deserialize, Serialize};

/// An external disturbance acceleration n(t) [rad/s²] added to the rate equation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Disturbance {
    /// n ≡ 0.
    None,
    /// Linear chirp n(t) = A·sin(2π(f0·t + (f1 − f0)·t²/(2T))), paper Eq. 52.
    Chirp {
        /// Amplitude A [rad/s²].
        amplitude: f64,
        /// Start frequency f0 [Hz].
        f0: f64,
        /// Frequency f1 [Hz] reached at the sweep time.
        f1: f64,
        /// Sweep time T [s].
        sweep_time: f64,
    },
    /// Step n = magnitude for t ≥ onset, else 0.
    Step {
        /// Step height [rad/s²].
        magnitude: f64,
        /// Onset time [s].
        onset: f64,
    },
}

impl Disturbance {
    /// Paper scenario (a): A = 0.5, 0.1 → 1 Hz over 10 s.
    pub const CHIRP_A: Disturbance = Disturbance::Chirp { amplitude: 0.5, f0: 0.1, f1: 1.0, sweep_time: 10.0 };
    /// Paper scenario (b): A = 5, 1 → 10 Hz over 10 s.
    pub const CHIRP_B: Disturbance = Disturbance::Chirp { amplitude: 5.0, f0: 1.0, f1: 10.0, sweep_time: 10.0 };
    /// Stress test (not in the paper): A = 20, 0.1 → 1 Hz over 10 s.
    pub const CHIRP_STRESS: Disturbance = Disturbance::Chirp { amplitude: 20.0, f0: 0.1, f1: 1.0, sweep_time: 10.0 };
    /// Stress test (not in the paper): n = 10 from t = 2 s on.
    pub const STEP: Disturbance = Disturbance::Step { magnitude: 10.0, onset: 2.0 };

    /// n(t) at time `t` [s].
    pub fn at(&self, t: f64) -> f64 {
        match *self {
            Disturbance::None => 0.0,
            Disturbance::Chirp { amplitude, f0, f1, sweep_time } => amplitude * (2.0 * PI * (f0 * t + (f1 - f0) * t * t / (2.0 * sweep_time))).sin(),
            Disturbance::Step { magnitude, onset } => {
                if t >= onset {
                    magnitude
                } else {
                    0.0
                }
            }
        }
    }

    /// Names the first parameter that is not finite (or, for the sweep time, not positive).
    pub fn invalid_field(&self) -> Option<&'static str> {
        match *self {
            Disturbance::None => None,
            Disturbance::Chirp { amplitude, f0, f1, sweep_time } => [("amplitude", amplitude), ("f0", f0), ("f1", f1)]
                .into_iter()
                .find(|(_, v)| !v.is_finite())
                .map(|(name, _)| name)
                .or((!(sweep_time.is_finite() && sweep_time > 0.0)).then_some("sweep_time")),
            Disturbance::Step { magnitude, onset } => {
                [("magnitude", magnitude), ("onset", onset)].into_iter().find(|(_, v)| !v.is_finite()).map(|(name, _)| name)
            }
        }
    }
}

/// Which axes the disturbance acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum), value(rename_all = "snake_case"))]
#[serde(rename_all = "snake_case")]
pub enum DisturbanceAxes {
    /// Roll only (the paper's scenarios).
    Roll,
    /// The same n(t) on roll, pitch and yaw.
    All,
}

impl DisturbanceAxes {
    /// Per-axis multiplier of n(t): 1 where the disturbance acts, 0 elsewhere.
    pub fn mask(self) -> [f64; 3] {
        match self {
            DisturbanceAxes::Roll => [1.0, 0.0, 0.0],
            DisturbanceAxes::All => [1.0, 1.0, 1.0],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chirp_starts_at_zero_and_sweeps_to_f1() {
        assert_eq!(Disturbance::CHIRP_B.at(0.0), 0.0);
        // Instantaneous frequency f0 + (f1 - f0)·t/T: a quarter period after t = T the phase
        // has advanced by π/2 at f1 = 10 Hz.
        let t = 10.0;
        let phase = |t: f64| 2.0 * PI * (1.0 * t + 9.0 * t * t / 20.0);
        assert!((Disturbance::CHIRP_B.at(t) - 5.0 * phase(t).sin()).abs() < 1e-12);
        let quarter = 1.0 / (4.0 * 10.0);
        assert!(((phase(t + quarter) - phase(t)) - PI / 2.0).abs() < 1e-2);
    }

    #[test]
    fn step_switches_on_exactly_at_onset() {
        assert_eq!(Disturbance::STEP.at(1.999_999), 0.0);
        assert_eq!(Disturbance::STEP.at(2.0), 10.0);
    }

    #[test]
    fn invalid_parameters_are_named() {
        let bad = Disturbance::Chirp { amplitude: 1.0, f0: 0.1, f1: f64::INFINITY, sweep_time: 10.0 };
        assert_eq!(bad.invalid_field(), Some("f1"));
        let bad = Disturbance::Chirp { amplitude: 1.0, f0: 0.1, f1: 1.0, sweep_time: 0.0 };
        assert_eq!(bad.invalid_field(), Some("sweep_time"));
        assert_eq!(Disturbance::CHIRP_A.invalid_field(), None);
    }
}
