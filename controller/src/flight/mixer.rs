//! The mixer: the inverse of quadrotor-model.md §3's allocation, from a wrench (collective
//! thrust and body torques) to rotor-speed commands, with a desaturation that keeps roll and
//! pitch over yaw and yaw over the collective thrust.
//!
//! In squared rotor speeds the allocation is linear, w² = A⁻¹ (T, τx, τy, τz), and the collective
//! thrust moves all four rotors alike. When the exact answer leaves [ω_min², ω_max²]:
//! 1. roll and pitch alone spread wider than the range: they are scaled down until they fit, and
//!    yaw is dropped;
//! 2. otherwise yaw is scaled by the largest factor in [0, 1] with which roll, pitch and yaw
//!    still fit the range;
//! 3. the collective is the requested one, moved the least that keeps every rotor in range.

use attitude_model::{Layout, Rotors};
use nalgebra::{Matrix4, Vector4};

/// What the mixer knows of the airframe: its rotors, coefficients and speed limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MixerConfig {
    /// Rotor layout.
    pub layout: Layout,
    /// Spin directions s_i.
    pub spin: [f64; 4],
    /// Centre of mass to each hub [m].
    pub l: f64,
    /// Thrust coefficient k [N/(rad/s)²].
    pub k: f64,
    /// Reaction-torque coefficient b [N·m/(rad/s)²].
    pub b: f64,
    /// Lowest and highest rotor speed [rad/s].
    pub omega_min: f64,
    /// Highest rotor speed [rad/s].
    pub omega_max: f64,
}

impl Default for MixerConfig {
    /// Table 1's airframe (quadrotor-model.md §2) in the '+' layout.
    fn default() -> MixerConfig {
        MixerConfig { layout: Layout::Plus, spin: [1.0, -1.0, 1.0, -1.0], l: 0.225, k: 2.980e-6, b: 1.140e-7, omega_min: 0.0, omega_max: 1000.0 }
    }
}

/// Why an airframe cannot be mixed for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MixerError {
    /// A coefficient, the arm or the limits are not finite and positive (ω_min may be 0).
    Parameters,
    /// The allocation is singular, or its collective does not move the four rotors alike.
    Allocation,
}

/// Which priorities gave way in one mix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Saturation {
    /// Roll and pitch were scaled down (and yaw dropped).
    pub roll_pitch: bool,
    /// Yaw was scaled down.
    pub yaw: bool,
    /// The collective thrust was moved.
    pub collective: bool,
    /// Rotors commanded at a limit.
    pub rotors: [bool; 4],
}

impl Saturation {
    /// Whether anything gave way.
    pub fn any(&self) -> bool {
        self.roll_pitch || self.yaw || self.collective
    }
}

/// The mixer of one airframe, its inverse allocation computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mixer {
    /// Columns of A⁻¹: the squared speeds per unit of T, τx, τy, τz.
    inverse: Matrix4<f64>,
    /// ω_min², ω_max².
    range: [f64; 2],
}

impl Mixer {
    /// The mixer of `config`.
    pub fn new(config: &MixerConfig) -> Result<Mixer, MixerError> {
        let positive = [config.l, config.k, config.b, config.omega_max];
        if positive.iter().any(|v| !(v.is_finite() && *v > 0.0)) || !(config.omega_min >= 0.0 && config.omega_min < config.omega_max) {
            return Err(MixerError::Parameters);
        }
        let rotors = Rotors::new(config.layout, config.l, config.spin);
        let unit = |i: usize| rotors.wrench(config.k, config.b, &core::array::from_fn(|j| if i == j { 1.0 } else { 0.0 }));
        let allocation = Matrix4::from_fn(|row, col| unit(col)[row]);
        let inverse = allocation.try_inverse().ok_or(MixerError::Allocation)?;
        let collective = inverse.column(0);
        if collective.iter().any(|c| (c - collective[0]).abs() > 1e-9 * collective[0].abs()) {
            return Err(MixerError::Allocation);
        }
        Ok(Mixer { inverse, range: [config.omega_min * config.omega_min, config.omega_max * config.omega_max] })
    }

    /// Squared speeds per unit of each wrench component.
    fn part(&self, column: usize, amount: f64) -> Vector4<f64> {
        self.inverse.column(column) * amount
    }

    /// Rotor-speed commands for the wrench (T [N], τx, τy, τz [N·m]), desaturated by priority.
    pub fn mix(&self, wrench: &[f64; 4]) -> ([f64; 4], Saturation) {
        let [lo, hi] = self.range;
        let span = |v: &Vector4<f64>| v.max() - v.min();
        let mut saturation = Saturation::default();
        let mut attitude = self.part(1, wrench[1]) + self.part(2, wrench[2]);
        let yaw = self.part(3, wrench[3]);
        let mixed = if span(&attitude) > hi - lo {
            attitude *= (hi - lo) / span(&attitude);
            saturation.roll_pitch = true;
            attitude
        } else {
            let scale = yaw_scale(&attitude, &yaw, hi - lo);
            saturation.yaw = scale < 1.0;
            attitude + yaw * scale
        };
        let wanted = self.inverse[(0, 0)] * wrench[0];
        let shift = wanted.min(hi - mixed.max()).max(lo - mixed.min());
        saturation.collective = shift != wanted;
        let w2 = mixed.add_scalar(shift);
        saturation.rotors = core::array::from_fn(|i| w2[i] <= lo || w2[i] >= hi);
        (core::array::from_fn(|i| w2[i].clamp(lo, hi).sqrt()), saturation)
    }
}

/// The largest λ in [0, 1] with which `base + λ·yaw` spreads no wider than `range`: each pair
/// of rotors bounds λ linearly.
fn yaw_scale(base: &Vector4<f64>, yaw: &Vector4<f64>, range: f64) -> f64 {
    let mut scale: f64 = 1.0;
    for i in 0..4 {
        for j in 0..4 {
            let grows = yaw[i] - yaw[j];
            if grows > 0.0 {
                scale = scale.min((range - (base[i] - base[j])) / grows);
            }
        }
    }
    scale.max(0.0)
}
