//! The full 6-DOF quadrotor of `docs/quadrotor-model.md` (Luukkonen's airframe, the source of the
//! paper's Table 1): four rotors with first-order lag, rotor inertia, linear drag, the rotors'
//! gyroscopic and spin-up torques, and an IMU. Pure: `Copy` state, no I/O, no allocation in a
//! step.
//!
//! [`QuadrotorConfig`] is the scenario file's `[quadrotor]` table, its keys the model's symbols
//! in lower case. [`Quadrotor`] is the truth stepped one control interval at a time under a
//! zero-order-hold rotor-speed command; [`Quadrotor::row`] is what a log shows of a sample.

mod dynamics;
mod frames;
mod imu;

pub use dynamics::{derivative, forces, rk4_step, External, POS, QUAT, RATE, ROTOR, STATE_LEN, VEL};
pub use frames::{euler_of_quaternion, quaternion_of_euler, rotation, Quaternion};
pub use imu::{splitmix64, Imu, ImuSample, Xoshiro256};

pub use attitude_model::Layout;
use attitude_model::Rotors;
use serde::{Deserialize, Serialize};

/// The `[quadrotor]` table: airframe, rotors, switches, IMU and initial state; every key
/// defaults to quadrotor-model.md §2 and §6.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QuadrotorConfig {
    /// Rotor layout.
    pub layout: Layout,
    /// Spin direction s_i of each rotor, +1 counter-clockwise seen from above.
    pub spin: [f64; 4],
    /// Mass m [kg].
    pub m: f64,
    /// Gravity g [m/s²].
    pub g: f64,
    /// Centre of mass to each rotor hub l [m].
    pub l: f64,
    /// Thrust coefficient k [N/(rad/s)²].
    pub k: f64,
    /// Reaction-torque coefficient b [N·m/(rad/s)²].
    pub b: f64,
    /// Rotor inertia I_M about its axis [kg·m²].
    pub i_m: f64,
    /// Moments of inertia Ixx, Iyy, Izz [kg·m²].
    pub ixx: f64,
    /// Iyy [kg·m²].
    pub iyy: f64,
    /// Izz [kg·m²].
    pub izz: f64,
    /// Linear drag Ax, Ay, Az [kg/s].
    pub ax: f64,
    /// Ay [kg/s].
    pub ay: f64,
    /// Az [kg/s].
    pub az: f64,
    /// Motor lag τ_m [s]; 0: instantaneous motors.
    pub tau_m: f64,
    /// Lowest rotor speed command [rad/s].
    pub omega_min: f64,
    /// Highest rotor speed command [rad/s].
    pub omega_max: f64,
    /// Linear drag on.
    pub drag: bool,
    /// Rotor gyroscopic term h_r on.
    pub gyro: bool,
    /// Spin-up reaction torque −s_i I_M ω̇_i on.
    pub spinup: bool,
    /// RK4 sub-steps per control interval.
    pub substeps: u32,
    /// IMU columns in the log.
    pub imu: bool,
    /// The IMU generator's seed.
    pub imu_seed: u64,
    /// Gyro white-noise density N_g [rad/s/√Hz].
    pub n_g: f64,
    /// Gyro bias random walk K_g [rad/s²/√Hz].
    pub k_g: f64,
    /// Accelerometer white-noise density N_a [m/s²/√Hz].
    pub n_a: f64,
    /// Accelerometer bias random walk K_a [m/s³/√Hz].
    pub k_a: f64,
    /// Initial gyro bias b_g,0 [rad/s].
    pub b_g0: [f64; 3],
    /// Initial accelerometer bias b_a,0 [m/s²].
    pub b_a0: [f64; 3],
    /// Initial position ξ0 [m].
    pub position: [f64; 3],
    /// Initial velocity v0 [m/s].
    pub velocity: [f64; 3],
    /// Initial roll, pitch, yaw η0 [rad].
    pub attitude: [f64; 3],
    /// Initial body rates ν0 [rad/s].
    pub rates: [f64; 3],
    /// Initial rotor speeds [rad/s]; unset: hover ω_h for all four.
    pub rotor_speeds: Option<[f64; 4]>,
}

impl Default for QuadrotorConfig {
    /// §2's airframe in the '+' layout with the default spin, every switch on, IMU off.
    fn default() -> QuadrotorConfig {
        QuadrotorConfig {
            layout: Layout::Plus,
            spin: [1.0, -1.0, 1.0, -1.0],
            m: 0.468,
            g: 9.81,
            l: 0.225,
            k: 2.980e-6,
            b: 1.140e-7,
            i_m: 3.357e-5,
            ixx: 4.856e-3,
            iyy: 4.856e-3,
            izz: 8.801e-3,
            ax: 0.25,
            ay: 0.25,
            az: 0.25,
            tau_m: 0.02,
            omega_min: 0.0,
            omega_max: 1000.0,
            drag: true,
            gyro: true,
            spinup: true,
            substeps: 10,
            imu: false,
            imu_seed: 1,
            n_g: 1.7e-4,
            k_g: 2.0e-5,
            n_a: 2.0e-3,
            k_a: 3.0e-3,
            b_g0: [0.0; 3],
            b_a0: [0.0; 3],
            position: [0.0; 3],
            velocity: [0.0; 3],
            attitude: [0.0; 3],
            rates: [0.0; 3],
            rotor_speeds: None,
        }
    }
}

/// Why a `[quadrotor]` table cannot be flown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QuadrotorConfigError {
    /// The offending key.
    pub field: &'static str,
    /// What is required of it.
    pub requirement: &'static str,
}

impl core::fmt::Display for QuadrotorConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "quadrotor.{} {}", self.field, self.requirement)
    }
}

impl std::error::Error for QuadrotorConfigError {}

/// The numbers the right-hand side uses, derived once from a configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Airframe {
    /// m, g, k, b, I_M, τ_m.
    pub m: f64,
    /// Gravity [m/s²].
    pub g: f64,
    /// Thrust coefficient.
    pub k: f64,
    /// Reaction-torque coefficient.
    pub b: f64,
    /// Rotor inertia.
    pub i_m: f64,
    /// Motor lag [s].
    pub tau_m: f64,
    /// Ixx, Iyy, Izz.
    pub inertia: [f64; 3],
    /// Ax, Ay, Az, or zeros with drag off.
    pub drag: [f64; 3],
    /// Where each rotor sits in B and which way it spins.
    pub rotors: Rotors,
    /// The gyroscopic term on.
    pub gyro: bool,
    /// The spin-up torque on.
    pub spinup: bool,
}

impl QuadrotorConfig {
    /// Checks every key.
    pub fn validate(&self) -> Result<(), QuadrotorConfigError> {
        let bad = |field, requirement| Err(QuadrotorConfigError { field, requirement });
        let positive = [("m", self.m), ("l", self.l), ("ixx", self.ixx), ("iyy", self.iyy), ("izz", self.izz)];
        if let Some((field, _)) = positive.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
            return bad(field, "must be a finite number > 0");
        }
        let at_least_zero = [("g", self.g), ("k", self.k), ("b", self.b), ("i_m", self.i_m), ("ax", self.ax), ("ay", self.ay), ("az", self.az)];
        let more = [("tau_m", self.tau_m), ("omega_min", self.omega_min), ("n_g", self.n_g), ("k_g", self.k_g)];
        let rest = [("n_a", self.n_a), ("k_a", self.k_a)];
        if let Some((field, _)) = at_least_zero.iter().chain(&more).chain(&rest).find(|(_, v)| !(v.is_finite() && *v >= 0.0)) {
            return bad(field, "must be a finite number ≥ 0");
        }
        if !(self.omega_max.is_finite() && self.omega_max >= self.omega_min) {
            return bad("omega_max", "must be a finite number ≥ omega_min");
        }
        if self.spin.iter().any(|s| s.abs() != 1.0) {
            return bad("spin", "must hold +1 or -1 for each rotor");
        }
        if self.substeps == 0 {
            return bad("substeps", "must be at least 1");
        }
        let initial = self.position.iter().chain(&self.velocity).chain(&self.attitude).chain(&self.rates).chain(&self.b_g0).chain(&self.b_a0);
        if initial.copied().any(|v| !v.is_finite()) {
            return bad("position", "velocity, attitude, rates and the initial biases must be finite");
        }
        if self.rotor_speeds.is_none() && !(self.k > 0.0 && self.g > 0.0) {
            return bad("rotor_speeds", "must be given when k or g is 0 (there is no hover speed)");
        }
        if self.rotor_speeds.is_some_and(|w| w.iter().any(|v| !(v.is_finite() && *v >= 0.0))) {
            return bad("rotor_speeds", "must be finite numbers ≥ 0");
        }
        Ok(())
    }

    /// Hover rotor speed ω_h = sqrt((m·g)/(4·k)) [rad/s].
    pub fn hover_speed(&self) -> f64 {
        (self.m * self.g / (4.0 * self.k)).sqrt()
    }

    /// The numbers of the right-hand side.
    pub fn airframe(&self) -> Airframe {
        Airframe {
            m: self.m,
            g: self.g,
            k: self.k,
            b: self.b,
            i_m: self.i_m,
            tau_m: self.tau_m,
            inertia: [self.ixx, self.iyy, self.izz],
            drag: if self.drag { [self.ax, self.ay, self.az] } else { [0.0; 3] },
            rotors: Rotors::new(self.layout, self.l, self.spin),
            gyro: self.gyro,
            spinup: self.spinup,
        }
    }
}

/// What a log shows of one sample k (quadrotor-model.md §5): the truth X(t_k), its Euler angles,
/// the clipped command of interval k (none at the last sample) and, with the IMU on, its sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Sample index k.
    pub k: u64,
    /// t_k = k·dt [s].
    pub t: f64,
    /// X(t_k) in the order of [`STATE_LEN`]'s parts.
    pub state: [f64; STATE_LEN],
    /// Roll, pitch, yaw of the quaternion [rad].
    pub euler: [f64; 3],
    /// The clipped command of interval k [rad/s]; NaN at k = N.
    pub command: [f64; 4],
    /// The IMU sample k, with the IMU on.
    pub imu: Option<ImuSample>,
}

/// The quadrotor's truth, stepped one control interval at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quadrotor {
    airframe: Airframe,
    x: [f64; STATE_LEN],
    /// The control period dt = 1/f_c [s].
    dt: f64,
    /// h, h/2 and h/6 of the RK4 sub-steps.
    h: [f64; 3],
    substeps: u32,
    omega_limits: [f64; 2],
    imu: Option<Imu>,
    k: u64,
}

impl Quadrotor {
    /// The quadrotor at sample 0 of a run at `rate_hz`.
    pub fn new(config: &QuadrotorConfig, rate_hz: f64) -> Result<Quadrotor, QuadrotorConfigError> {
        config.validate()?;
        if !(rate_hz.is_finite() && rate_hz > 0.0) {
            return Err(QuadrotorConfigError { field: "rate_hz", requirement: "must be a finite number > 0" });
        }
        let dt = 1.0 / rate_hz;
        let h = dt / f64::from(config.substeps);
        let mut x = [0.0; STATE_LEN];
        x[POS..POS + 3].copy_from_slice(&config.position);
        x[VEL..VEL + 3].copy_from_slice(&config.velocity);
        x[QUAT..QUAT + 4].copy_from_slice(&quaternion_of_euler(&config.attitude));
        x[RATE..RATE + 3].copy_from_slice(&config.rates);
        x[ROTOR..ROTOR + 4].copy_from_slice(&config.rotor_speeds.unwrap_or([config.hover_speed(); 4]));
        Ok(Quadrotor {
            airframe: config.airframe(),
            x,
            dt,
            h: [h, 0.5 * h, h / 6.0],
            substeps: config.substeps,
            omega_limits: [config.omega_min, config.omega_max],
            imu: config.imu.then(|| Imu::new(config, rate_hz, dt)),
            k: 0,
        })
    }

    /// The truth X(t_k) now.
    pub fn state(&self) -> &[f64; STATE_LEN] {
        &self.x
    }

    /// The sample index k now.
    pub fn index(&self) -> u64 {
        self.k
    }

    /// The airframe's numbers.
    pub fn airframe(&self) -> &Airframe {
        &self.airframe
    }

    /// A rotor-speed command clipped to [ω_min, ω_max].
    pub fn clip(&self, command: &[f64; 4]) -> [f64; 4] {
        command.map(|u| u.max(self.omega_limits[0]).min(self.omega_limits[1]))
    }

    /// The log row of sample k with `command` (clipped) held over its interval, or none at the
    /// last sample; draws the IMU sample k.
    pub fn row(&mut self, command: Option<&[f64; 4]>) -> Row {
        let q = [self.x[QUAT], self.x[QUAT + 1], self.x[QUAT + 2], self.x[QUAT + 3]];
        Row {
            k: self.k,
            t: self.k as f64 * self.dt,
            state: self.x,
            euler: euler_of_quaternion(&q),
            command: command.map_or([f64::NAN; 4], |c| self.clip(c)),
            imu: self.draw_imu(),
        }
    }

    /// The IMU sample k drawn from X(t_k), with the IMU on; each call draws the next one.
    pub fn draw_imu(&mut self) -> Option<ImuSample> {
        self.imu.as_mut().map(|imu| imu.sample(&self.airframe, &self.x))
    }

    /// The rotor-speed limits [ω_min, ω_max] [rad/s].
    pub fn omega_limits(&self) -> [f64; 2] {
        self.omega_limits
    }

    /// Integrates interval k under `command`, clipped and held (instantaneous motors take it at
    /// once), and moves to sample k + 1.
    pub fn step(&mut self, command: &[f64; 4]) {
        self.step_under(command, None);
    }

    /// [`Quadrotor::step`] with an `external` wrench held over the interval too.
    pub fn step_under(&mut self, command: &[f64; 4], external: Option<&External>) {
        self.step_driven(&self.clip(command), external);
    }

    /// [`Quadrotor::step_under`] with the rotors driven to `speeds` as they are, not clipped (a
    /// rotor fault may drive one below ω_min, to a stop) [rad/s].
    pub fn step_driven(&mut self, speeds: &[f64; 4], external: Option<&External>) {
        let command = *speeds;
        let instant = self.airframe.tau_m == 0.0;
        if instant {
            self.x[ROTOR..ROTOR + 4].copy_from_slice(&command);
        }
        for _ in 0..self.substeps {
            self.x = rk4_step(&self.airframe, &self.x, &command, instant, self.h, external);
        }
        self.k += 1;
    }
}

#[cfg(test)]
mod tests;
