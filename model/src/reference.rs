//! The reference model ψ'' + 2ζr·w·ψ' + w²·ψ = vr·r (paper Eq. 8–9) and the trajectory it
//! generates from a set-point, discretized with one classical RK4 step per control period
//! (formulation Section 4, step 11).

use serde::{Deserialize, Serialize};

/// Parameters of the second-order reference model (paper Eq. 8–9).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReferenceModel {
    /// Natural frequency w [rad/s]. Default 4.
    pub natural_frequency: f64,
    /// Damping ratio ζr. Default 0.25.
    pub damping: f64,
    /// Input gain vr. Default 2.
    pub input_gain: f64,
}

impl Default for ReferenceModel {
    fn default() -> Self {
        ReferenceModel { natural_frequency: 4.0, damping: 0.25, input_gain: 2.0 }
    }
}

impl ReferenceModel {
    /// Stiffness a0 = w² [1/s²].
    pub fn a0(&self) -> f64 {
        self.natural_frequency * self.natural_frequency
    }

    /// Damping coefficient a1 = 2·ζr·w [1/s].
    pub fn a1(&self) -> f64 {
        2.0 * self.damping * self.natural_frequency
    }

    /// The constant command r = θd·w²/vr that makes ψ1 settle at the set-point θd [rad]
    /// (formulation D9).
    pub fn command(&self, setpoint: f64) -> f64 {
        setpoint * self.a0() / self.input_gain
    }
}

/// One classical RK4 step of ψ1' = ψ2, ψ2' = −a0·ψ1 − a1·ψ2 + forcing over `dt` [s], with the
/// forcing vr·r held constant.
pub fn rk4_step(psi: [f64; 2], a0: f64, a1: f64, forcing: f64, dt: f64) -> [f64; 2] {
    let f = |p: [f64; 2]| [p[1], -a0 * p[0] - a1 * p[1] + forcing];
    let at = |k: [f64; 2], h: f64| [psi[0] + h * k[0], psi[1] + h * k[1]];
    let k1 = f(psi);
    let k2 = f(at(k1, dt / 2.0));
    let k3 = f(at(k2, dt / 2.0));
    let k4 = f(at(k3, dt));
    [psi[0] + dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]), psi[1] + dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])]
}

/// The reference trajectory of the three axes: ψ = [ψ1 (rad), ψ2 (rad/s)] per axis, starting at
/// rest, driven by the commands of the set-points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    a0: f64,
    a1: f64,
    input_gain: f64,
    psi: [[f64; 2]; 3],
}

impl Reference {
    /// The trajectory at rest (ψ = 0) at time 0.
    pub fn new(model: &ReferenceModel) -> Reference {
        Reference { a0: model.a0(), a1: model.a1(), input_gain: model.input_gain, psi: [[0.0; 2]; 3] }
    }

    /// ψ of roll, pitch and yaw now.
    pub fn psi(&self) -> [[f64; 2]; 3] {
        self.psi
    }

    /// ψ of one axis now.
    pub fn axis(&self, i: usize) -> [f64; 2] {
        self.psi[i]
    }

    /// Restarts one axis at `psi` (a controller joining a running loop starts where the
    /// airframe is, so that it commands no jump).
    pub fn start_axis_at(&mut self, i: usize, psi: [f64; 2]) {
        self.psi[i] = psi;
    }

    /// The command r = θd·a0/vr of a set-point θd [rad].
    pub fn command(&self, setpoint: f64) -> f64 {
        setpoint * self.a0 / self.input_gain
    }

    /// Advances one axis by one period `dt` [s] under the command `command`.
    pub fn advance_axis(&mut self, i: usize, command: f64, dt: f64) {
        self.psi[i] = rk4_step(self.psi[i], self.a0, self.a1, self.input_gain * command, dt);
    }

    /// Advances all three axes by one period `dt` [s] towards the set-points [rad].
    pub fn advance(&mut self, setpoint: &[f64; 3], dt: f64) {
        for (i, &theta_d) in setpoint.iter().enumerate() {
            let command = self.command(theta_d);
            self.advance_axis(i, command, dt);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_reference_settles_at_the_setpoint_with_the_designed_overshoot() {
        // ψ'' + 2ψ' + 16ψ = 2·2.4 → ψ → 0.3 with a 44.43 % overshoot.
        let model = ReferenceModel::default();
        assert_eq!((model.a0(), model.a1()), (16.0, 2.0));
        assert_eq!(model.command(0.3), 2.4);
        let mut reference = Reference::new(&model);
        let mut peak: f64 = 0.0;
        for _ in 0..20_000 {
            reference.advance(&[0.3, 0.25, 0.2], 1e-3);
            peak = peak.max(reference.axis(0)[0]);
        }
        assert!((reference.axis(0)[0] - 0.3).abs() < 1e-9);
        assert!((reference.axis(2)[0] - 0.2).abs() < 1e-9);
        assert!((peak - 0.43330).abs() < 1e-4, "peak {peak}");
    }

    #[test]
    fn an_axis_restarted_elsewhere_leaves_the_others() {
        let mut reference = Reference::new(&ReferenceModel::default());
        reference.advance(&[0.3, 0.25, 0.2], 1e-3);
        let before = reference.psi();
        reference.start_axis_at(1, [0.1, -0.2]);
        assert_eq!(reference.axis(1), [0.1, -0.2]);
        assert_eq!((reference.axis(0), reference.axis(2)), (before[0], before[2]));
    }
}
