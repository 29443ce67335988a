//! The outer loop: from the position and velocity error to a desired acceleration, and from it
//! to the attitude the inner loop tracks and the collective thrust.
//!
//! In the world frame (z up): a_d = a_ref + K_p (ξ_ref − ξ) + K_d (v_ref − v) + K_i ∫(ξ_ref − ξ) dt,
//! each axis clipped to `max_accel`. The integral's share K_i ∫ is held within ±`max_integral`
//! (anti-windup), it grows only within `integral_zone` of the reference (a far target winds
//! it up otherwise), and it is updated after the command, so that the first sample has none. Seen in the yaw frame, a forward acceleration a_f needs pitch and a leftward one
//! a_l needs negative roll (quadrotor-model.md §1): with |a| = ‖(a_f, a_l, g + a_z)‖,
//! θ_d = atan2(a_f, g + a_z) and φ_d = asin(−a_l / |a|), each clipped to `max_tilt`. The
//! collective thrust T = m (g + a_z) / (cos φ cos θ) keeps the vertical acceleration at a_z
//! whatever the measured tilt, within [0, `max_thrust`].

/// Gains and limits of the outer loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OuterConfig {
    /// Position gain K_p per world axis [1/s²].
    pub kp: [f64; 3],
    /// Velocity gain K_d per world axis [1/s].
    pub kd: [f64; 3],
    /// Integral gain K_i per world axis [1/s³].
    pub ki: [f64; 3],
    /// Largest |K_i ∫(ξ_ref − ξ) dt| per axis [m/s²].
    pub max_integral: f64,
    /// The integral grows on an axis only while |ξ_ref − ξ| on it is below this [m].
    pub integral_zone: f64,
    /// Largest |a_d| per axis [m/s²].
    pub max_accel: f64,
    /// Largest commanded roll or pitch [rad].
    pub max_tilt: f64,
    /// Mass m [kg] and gravity g [m/s²] of the design model.
    pub m: f64,
    /// Gravity [m/s²].
    pub g: f64,
    /// Largest collective thrust [N] (4 k ω_max²).
    pub max_thrust: f64,
}

impl Default for OuterConfig {
    /// A critically damped loop at 2 rad/s horizontally and 3 rad/s vertically, with a slow
    /// integral (K_i = 2 and 4 1/s³, an eighth and a fourteenth of the Routh bound K_p·K_d),
    /// tilts up to 0.5 rad, for Table 1's airframe.
    fn default() -> OuterConfig {
        OuterConfig {
            kp: [4.0, 4.0, 9.0],
            kd: [4.0, 4.0, 6.0],
            ki: [2.0, 2.0, 4.0],
            max_integral: 2.0,
            integral_zone: 0.25,
            max_accel: 5.0,
            max_tilt: 0.5,
            m: 0.468,
            g: 9.81,
            max_thrust: 4.0 * 2.980e-6 * 1000.0 * 1000.0,
        }
    }
}

/// Where the airframe should be: position, velocity and acceleration feed-forward, yaw.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Setpoint {
    /// ξ_ref [m].
    pub position: [f64; 3],
    /// v_ref [m/s].
    pub velocity: [f64; 3],
    /// a_ref [m/s²].
    pub acceleration: [f64; 3],
    /// ψ_ref [rad].
    pub yaw: f64,
}

/// What the outer loop asks of the inner loop and the mixer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OuterCommand {
    /// Roll, pitch, yaw to track [rad].
    pub attitude: [f64; 3],
    /// Collective thrust [N].
    pub thrust: f64,
    /// The desired acceleration a_d [m/s²], after its clip.
    pub acceleration: [f64; 3],
    /// Whether an acceleration, tilt or thrust limit clipped the command.
    pub limited: bool,
}

/// The outer loop with its integral.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OuterLoop {
    config: OuterConfig,
    /// K_i ∫(ξ_ref − ξ) dt per axis [m/s²].
    integral: [f64; 3],
}

impl OuterLoop {
    /// The loop of `config`, its integral empty.
    pub fn new(config: OuterConfig) -> OuterLoop {
        OuterLoop { config, integral: [0.0; 3] }
    }

    /// One step at measured position `p`, velocity `v` and attitude (φ, θ, ψ); the integral then
    /// takes the period `dt` [s].
    pub fn step(&mut self, dt: f64, sp: &Setpoint, p: &[f64; 3], v: &[f64; 3], attitude: &[f64; 3]) -> OuterCommand {
        let command = outer_step(&self.config, sp, p, v, attitude, &self.integral);
        let c = &self.config;
        for (i, integral) in self.integral.iter_mut().enumerate() {
            let error = sp.position[i] - p[i];
            if error.abs() < c.integral_zone {
                *integral = (*integral + c.ki[i] * error * dt).clamp(-c.max_integral, c.max_integral);
            }
        }
        command
    }
}

/// One step of the outer loop at measured position `p`, velocity `v` and attitude (φ, θ, ψ),
/// with the integral's share `integral` [m/s²].
pub fn outer_step(c: &OuterConfig, sp: &Setpoint, p: &[f64; 3], v: &[f64; 3], attitude: &[f64; 3], integral: &[f64; 3]) -> OuterCommand {
    let mut limited = false;
    let a: [f64; 3] = core::array::from_fn(|i| {
        let wanted = sp.acceleration[i] + c.kp[i] * (sp.position[i] - p[i]) + c.kd[i] * (sp.velocity[i] - v[i]) + integral[i];
        let clipped = wanted.clamp(-c.max_accel, c.max_accel);
        limited |= clipped != wanted;
        clipped
    });
    let (s, co) = attitude[2].sin_cos();
    let forward = co * a[0] + s * a[1];
    let left = -s * a[0] + co * a[1];
    let up = c.g + a[2];
    let norm = (forward * forward + left * left + up * up).sqrt();
    let tilt = |angle: f64, limited: &mut bool| {
        let clipped = angle.clamp(-c.max_tilt, c.max_tilt);
        *limited |= clipped != angle;
        clipped
    };
    let pitch = tilt(forward.atan2(up), &mut limited);
    let roll = tilt(if norm > 0.0 { (-left / norm).asin() } else { 0.0 }, &mut limited);
    let lean = attitude[0].cos() * attitude[1].cos();
    let wanted = if lean > 0.0 { c.m * up / lean } else { 0.0 };
    let thrust = wanted.clamp(0.0, c.max_thrust);
    limited |= thrust != wanted;
    OuterCommand { attitude: [roll, pitch, sp.yaw], thrust, acceleration: a, limited }
}
