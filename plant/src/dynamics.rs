//! The truth plant: coupled three-axis attitude dynamics integrated with classical RK4.

use crate::{Disturbance, DisturbanceAxes};
use attitude_model::{Airframe, AttitudeState, Coefficients};
use serde::{Deserialize, Serialize};

/// Configuration of the simulated airframe, its uncertainty and its disturbance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantConfig {
    /// Nominal rigid-body parameters (paper Table 1).
    pub airframe: Airframe,
    /// Factor applied to the true inertias Ix, Iy, Iz (default 1.0; the controller keeps the
    /// nominal values).
    pub inertia_scale: f64,
    /// Residual rotor speed Ωr [rad/s] (default 0).
    pub omega_r: f64,
    /// Whether the matched uncertainty Ξᵀ·[x1, x2] acts on every axis (default true).
    pub uncertainty: bool,
    /// Uncertainty coefficients Ξ = [Ξ1, Ξ2] [1/s², 1/s] (default [−2.0, 0.5]).
    pub xi: [f64; 2],
    /// External disturbance n(t) (default none).
    pub disturbance: Disturbance,
    /// Axes the disturbance acts on (default roll).
    pub disturbance_axes: DisturbanceAxes,
    /// RK4 sub-steps per control period (default 10).
    pub substeps: u32,
    /// Initial state X(0) (default all zero).
    pub initial: AttitudeState,
}

impl Default for PlantConfig {
    fn default() -> Self {
        PlantConfig {
            airframe: Airframe::default(),
            inertia_scale: 1.0,
            omega_r: 0.0,
            uncertainty: true,
            xi: [-2.0, 0.5],
            disturbance: Disturbance::None,
            disturbance_axes: DisturbanceAxes::Roll,
            substeps: 10,
            initial: AttitudeState::default(),
        }
    }
}

/// A plant configuration value that cannot be simulated.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantConfigError {
    /// Dotted name of the offending field, e.g. `plant.inertia_scale`.
    pub field: String,
    /// What is required of it.
    pub requirement: &'static str,
}

impl core::fmt::Display for PlantConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{}: {}", self.field, self.requirement)
    }
}

impl std::error::Error for PlantConfigError {}

impl PlantConfig {
    /// Checks every field and names the first one that cannot be simulated.
    pub fn validate(&self) -> Result<(), PlantConfigError> {
        let fail = |field: String, requirement| Err(PlantConfigError { field, requirement });
        if let Some((name, _)) = self.airframe.invalid_field() {
            return fail(format!("plant.airframe.{name}"), "must be a finite number > 0");
        }
        if !(self.inertia_scale.is_finite() && self.inertia_scale > 0.0) {
            return fail("plant.inertia_scale".into(), "must be a finite number > 0");
        }
        if !self.omega_r.is_finite() {
            return fail("plant.omega_r".into(), "must be a finite number");
        }
        if !self.xi.iter().all(|v| v.is_finite()) {
            return fail("plant.xi".into(), "must be two finite numbers");
        }
        if let Some(name) = self.disturbance.invalid_field() {
            return fail(format!("plant.disturbance.{name}"), "must be a finite number (sweep_time > 0)");
        }
        if self.substeps == 0 {
            return fail("plant.substeps".into(), "must be at least 1");
        }
        if !self.initial.is_bounded_by(f64::MAX) {
            return fail("plant.initial".into(), "must be finite");
        }
        Ok(())
    }
}

/// The simulated airframe: true parameters and current state.
#[derive(Debug, Clone, Copy)]
pub struct Plant {
    config: PlantConfig,
    truth: Coefficients,
    xi: [f64; 2],
    disturbance_mask: [f64; 3],
    state: AttitudeState,
}

impl Plant {
    /// A plant at the configured initial state; fails on an invalid configuration.
    pub fn new(config: PlantConfig) -> Result<Plant, PlantConfigError> {
        config.validate()?;
        Ok(Plant {
            config,
            truth: config.airframe.with_inertia_scale(config.inertia_scale).coefficients(),
            xi: if config.uncertainty { config.xi } else { [0.0, 0.0] },
            disturbance_mask: config.disturbance_axes.mask(),
            state: config.initial,
        })
    }

    /// The current state X.
    pub fn state(&self) -> AttitudeState {
        self.state
    }

    /// Disturbance accelerations n(t) [rad/s²] on roll, pitch, yaw at time `t`.
    pub fn disturbance_at(&self, t: f64) -> [f64; 3] {
        let n = self.config.disturbance.at(t);
        self.disturbance_mask.map(|m| m * n)
    }

    /// dX/dt of the truth model at time `t`, state `x` and torque `torque` [N·m].
    pub fn derivative(&self, t: f64, x: &AttitudeState, torque: &[f64; 3]) -> AttitudeState {
        self.derivative_with(self.disturbance_at(t), x, torque)
    }

    /// dX/dt with the disturbance `n` already evaluated at the time of `x`.
    fn derivative_with(&self, n: [f64; 3], x: &AttitudeState, torque: &[f64; 3]) -> AttitudeState {
        let drift = self.truth.drift(&x.rate, self.config.omega_r);
        let gain = self.truth.input_gain();
        let mut accel = [0.0; 3];
        for i in 0..3 {
            accel[i] = drift[i] + gain[i] * torque[i] + self.xi[0] * x.angle[i] + self.xi[1] * x.rate[i] + n[i];
        }
        AttitudeState { angle: x.rate, rate: accel }
    }

    /// Integrates one control period `[t, t + dt)` with `torque` held constant (zero-order hold),
    /// using the configured number of classical RK4 sub-steps. The disturbance, the one costly
    /// term (a sine per evaluation), is evaluated once per distinct time: k2 and k3 share theirs.
    pub fn advance(&mut self, t: f64, dt: f64, torque: &[f64; 3]) {
        self.state = self.integrated(t, dt, torque, |_, time| self.disturbance_at(time));
    }

    /// The disturbance at every time [`Plant::advance`] evaluates it over `[t, t + dt)`, in its
    /// order (per sub-step: start, midpoint, end), written into `table`: it depends on time
    /// alone, so it can be evaluated before the period's torque is known. Fails, writing
    /// nothing, when the table is not [`Plant::disturbance_evaluations`] long.
    pub fn period_disturbance(&self, t: f64, dt: f64, table: &mut [[f64; 3]]) -> Result<(), TableLength> {
        self.check_table(table.len())?;
        self.integrate_times(t, dt, |index, time| table[index] = self.disturbance_at(time));
        Ok(())
    }

    /// [`Plant::advance`] with the disturbance taken from `table`, as
    /// [`Plant::period_disturbance`] wrote it for the same `t` and `dt`: the same state, bit for
    /// bit. Fails, changing nothing, when the table does not hold one period's values.
    pub fn advance_with(&mut self, t: f64, dt: f64, torque: &[f64; 3], table: &[[f64; 3]]) -> Result<(), TableLength> {
        self.check_table(table.len())?;
        self.state = self.integrated(t, dt, torque, |index, _| table[index]);
        Ok(())
    }

    /// The number of disturbance evaluations one period needs.
    pub fn disturbance_evaluations(&self) -> usize {
        3 * self.config.substeps as usize
    }

    /// Whether a table of `found` values holds one period's.
    fn check_table(&self, found: usize) -> Result<(), TableLength> {
        let expected = self.disturbance_evaluations();
        if found == expected {
            Ok(())
        } else {
            Err(TableLength { expected, found })
        }
    }

    /// Calls `at(index, time)` for every time one period's integration evaluates the
    /// disturbance at, in order.
    fn integrate_times(&self, t: f64, dt: f64, mut at: impl FnMut(usize, f64)) {
        let h = dt / f64::from(self.config.substeps);
        for i in 0..self.config.substeps {
            let ts = t + f64::from(i) * h;
            let index = 3 * i as usize;
            at(index, ts);
            at(index + 1, ts + h / 2.0);
            at(index + 2, ts + h);
        }
    }

    /// The state after the RK4 sub-steps of one period, the disturbance from `n(index, time)`
    /// at the times [`Plant::integrate_times`] names.
    fn integrated(&self, t: f64, dt: f64, torque: &[f64; 3], n: impl Fn(usize, f64) -> [f64; 3]) -> AttitudeState {
        let h = dt / f64::from(self.config.substeps);
        let mut x = self.state;
        for i in 0..self.config.substeps {
            let ts = t + f64::from(i) * h;
            let index = 3 * i as usize;
            let midpoint = n(index + 1, ts + h / 2.0);
            let k1 = self.derivative_with(n(index, ts), &x, torque);
            let k2 = self.derivative_with(midpoint, &x.add_scaled(h / 2.0, &k1), torque);
            let k3 = self.derivative_with(midpoint, &x.add_scaled(h / 2.0, &k2), torque);
            let k4 = self.derivative_with(n(index + 2, ts + h), &x.add_scaled(h, &k3), torque);
            for j in 0..3 {
                x.angle[j] += h / 6.0 * (k1.angle[j] + 2.0 * k2.angle[j] + 2.0 * k3.angle[j] + k4.angle[j]);
                x.rate[j] += h / 6.0 * (k1.rate[j] + 2.0 * k2.rate[j] + 2.0 * k3.rate[j] + k4.rate[j]);
            }
        }
        x
    }
}

/// A disturbance table of the wrong length for one period.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TableLength {
    /// Values one period needs (three per sub-step).
    pub expected: usize,
    /// Values the table held.
    pub found: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn free_plant() -> Plant {
        Plant::new(PlantConfig { uncertainty: false, ..PlantConfig::default() }).unwrap()
    }

    #[test]
    fn a_disturbance_table_gives_the_same_state_bit_for_bit() {
        let config = PlantConfig { disturbance: Disturbance::CHIRP_B, ..PlantConfig::default() };
        let (mut direct, mut tabled) = (Plant::new(config).unwrap(), Plant::new(config).unwrap());
        let mut table = vec![[0.0; 3]; direct.disturbance_evaluations()];
        for k in 0..500 {
            let (t, torque) = (k as f64 * 1e-3, [0.01 * (k as f64 * 0.01).sin(), -0.02, 0.005]);
            direct.advance(t, 1e-3, &torque);
            tabled.period_disturbance(t, 1e-3, &mut table).unwrap();
            tabled.advance_with(t, 1e-3, &torque, &table).unwrap();
            assert_eq!(direct.state(), tabled.state(), "period {k}");
        }
        let before = tabled.state();
        assert_eq!(tabled.advance_with(0.5, 1e-3, &[0.0; 3], &table[1..]), Err(TableLength { expected: 30, found: 29 }));
        assert_eq!(tabled.state(), before);
        assert_eq!(tabled.period_disturbance(0.5, 1e-3, &mut table[..2]), Err(TableLength { expected: 30, found: 2 }));
    }

    #[test]
    fn constant_torque_gives_the_exact_parabola() {
        // Single-axis roll torque, no coupling (pitch and yaw rates stay 0): α = v6·U·t²/2,
        // which RK4 integrates exactly.
        let mut plant = free_plant();
        let torque = [0.01, 0.0, 0.0];
        let dt = 1e-3;
        for k in 0..1000 {
            plant.advance(k as f64 * dt, dt, &torque);
        }
        let v6 = Airframe::default().coefficients().v6;
        let expected = v6 * 0.01 * 0.5;
        assert!((plant.state().angle[0] - expected).abs() < 1e-12 * expected.abs().max(1.0));
        assert!((plant.state().rate[0] - v6 * 0.01).abs() < 1e-12);
    }

    #[test]
    fn uncertainty_acts_as_a_spring_and_damper() {
        let mut plant =
            Plant::new(PlantConfig { initial: AttitudeState { angle: [0.1, 0.0, 0.0], rate: [0.0; 3] }, ..PlantConfig::default() }).unwrap();
        let d = plant.derivative(0.0, &plant.state(), &[0.0; 3]);
        assert!((d.rate[0] - (-2.0 * 0.1)).abs() < 1e-15);
        // Ξ2 = +0.5 is anti-damping: the free response grows.
        for k in 0..20_000 {
            plant.advance(k as f64 * 1e-3, 1e-3, &[0.0; 3]);
        }
        assert!(plant.state().angle[0].abs() > 0.1);
    }

    #[test]
    fn substeps_converge() {
        let run = |substeps| {
            let mut plant = Plant::new(PlantConfig { substeps, disturbance: Disturbance::CHIRP_B, ..PlantConfig::default() }).unwrap();
            for k in 0..1000 {
                plant.advance(k as f64 * 1e-3, 1e-3, &[0.001, -0.001, 0.0005]);
            }
            plant.state().angle[0]
        };
        let coarse = run(1);
        let fine = run(20);
        assert!(((coarse - fine) / fine).abs() < 1e-6);
    }

    #[test]
    fn invalid_config_names_the_field() {
        let err = Plant::new(PlantConfig { inertia_scale: 0.0, ..PlantConfig::default() }).unwrap_err();
        assert_eq!(err.field, "plant.inertia_scale");
        let err = Plant::new(PlantConfig { substeps: 0, ..PlantConfig::default() }).unwrap_err();
        assert_eq!(err.field, "plant.substeps");
    }
}
