//! Attitude from the IMU (`docs/quadrotor.md`, "Attitude from the IMU"): a Mahony complementary
//! filter on the gyro and the accelerometer at the loop rate, with its gyro-bias integral, and
//! yaw and position from a slower pose fix.
//!
//! Each sample, with the estimate q̂ (body to world) and the bias b̂:
//! - the accelerometer's direction a/|a| is compared with the specific force the estimate
//!   expects, R(q̂)ᵀ (a_W + g ẑ)/|a_W + g ẑ|, where a_W is the fix's acceleration (the change of
//!   the fix's velocity between its last two fixes; zero before). A quadrotor's accelerometer
//!   reads thrust, not gravity (quadrotor-model.md §6), so without a_W the filter would pull a
//!   tilted, accelerating airframe's estimate to level;
//! - the yaw error e_ψ = wrap(ψ_fix − ψ̂) against the latest fix acts about the world z axis;
//! - e = a/|a| × v̂ + R(q̂)ᵀ (0, 0, (k_ψ/k_p) e_ψ), ω = gyro − b̂ + k_p e, b̂ ← b̂ − k_i e dt
//!   (each axis within ±`max_bias`), and q̂ ← q̂ ⊗ exp(ω dt/2), normalised.
//!
//! The law gets roll, pitch, yaw of q̂ and the rates gyro − b̂. The outer loop gets the fix's
//! position carried forward by its velocity over its age, ξ̂ = ξ_fix + v_fix (k − k_fix) dt, and
//! the fix's velocity; before the first fix, the reference's (so that it asks for no more than
//! the reference does). The first sample starts q̂ at the accelerometer's tilt (roll
//! atan2(a_y, a_z), pitch atan2(−a_x, √(a_y² + a_z²))) and the fix's yaw (0 without one).

use super::stack::FlightInput;
use crate::StepError;
use serde::{Deserialize, Serialize};

/// Where the flight stack takes its attitude from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum), value(rename_all = "snake_case"))]
#[serde(rename_all = "snake_case")]
pub enum AttitudeSource {
    /// The measured pose of every sample (motion capture at the loop rate).
    #[default]
    Pose,
    /// The [`Estimator`] on the IMU, with yaw and position from the pose fix.
    Imu,
}

impl AttitudeSource {
    /// The command-line and config name (`pose`, `imu`).
    pub const fn name(self) -> &'static str {
        match self {
            AttitudeSource::Pose => "pose",
            AttitudeSource::Imu => "imu",
        }
    }
}

/// One pose fix: what a motion-capture system or a GPS receiver gives of the airframe at one
/// sample, arriving later and less often than the IMU.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseFix {
    /// The sample index whose airframe it measured.
    pub sample: u64,
    /// Position ξ [m], world frame.
    pub position: [f64; 3],
    /// Velocity v [m/s], world frame.
    pub velocity: [f64; 3],
    /// Yaw ψ [rad].
    pub yaw: f64,
}

/// One IMU sample, body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuReading {
    /// Gyro [rad/s].
    pub gyro: [f64; 3],
    /// Accelerometer: the specific force [m/s²]; level hover reads (0, 0, +g).
    pub accel: [f64; 3],
}

/// What the flight stack is given at one sample: the pose and the reference as measured, and
/// the IMU and the latest pose fix when the plant sends them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensed {
    /// The measured pose, the reference and the sample index.
    pub pose: FlightInput,
    /// The IMU sample.
    pub imu: Option<ImuReading>,
    /// The latest pose fix.
    pub fix: Option<PoseFix>,
}

/// The filter's gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorGains {
    /// Proportional gain k_p on the accelerometer's direction error [rad/s].
    pub kp: f64,
    /// Integral gain k_i of the gyro bias [rad/s²].
    pub ki: f64,
    /// Gain k_ψ on the yaw error against the fix [1/s].
    pub k_yaw: f64,
    /// Largest |b̂| per axis [rad/s].
    pub max_bias: f64,
}

/// The flight stack's gains: the tilt error decays at about 1 rad/s (k_p = 2, k_i = 1: the
/// error's poles are the double root of s² + k_p s + k_i), slow enough to average the
/// accelerometer's noise over a second, fast enough to learn a gyro bias in a few.
pub const ESTIMATOR_GAINS: EstimatorGains = EstimatorGains { kp: 2.0, ki: 1.0, k_yaw: 2.0, max_bias: 0.5 };

/// The complementary filter's state between samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimator {
    gains: EstimatorGains,
    g: f64,
    /// q̂ (w, x, y, z), body to world; `None` before the first sample.
    q: Option<[f64; 4]>,
    bias: [f64; 3],
    fix: Option<PoseFix>,
    /// a_W from the last two fixes [m/s²].
    fix_acceleration: [f64; 3],
}

impl Estimator {
    /// A filter with `gains` for gravity `g` [m/s²], before its first sample.
    pub fn new(gains: EstimatorGains, g: f64) -> Estimator {
        Estimator { gains, g, q: None, bias: [0.0; 3], fix: None, fix_acceleration: [0.0; 3] }
    }

    /// The gyro bias b̂ it has learnt [rad/s].
    pub fn bias(&self) -> [f64; 3] {
        self.bias
    }

    /// Takes sample `sensed`, `dt` [s] after the last, and gives the flight stack's input: the
    /// estimated attitude and rates, the fix's position and velocity, the measured reference.
    /// Without an IMU sample, or with a non-finite one, it refuses and keeps its state.
    pub fn estimate(&mut self, dt: f64, sensed: &Sensed) -> Result<FlightInput, StepError> {
        let imu = sensed.imu.ok_or(StepError::MissingSensor)?;
        if !imu.gyro.iter().chain(&imu.accel).all(|v| v.is_finite()) {
            return Err(StepError::NonFiniteState);
        }
        let k = sensed.pose.sample;
        self.take_fix(k, dt, sensed.fix);
        let q = *self.q.get_or_insert_with(|| first_attitude(&imu.accel, sensed.fix.map_or(0.0, |f| f.yaw)));
        let e = self.error(&q, &imu.accel);
        let g = self.gains;
        for (b, e) in self.bias.iter_mut().zip(&e) {
            *b = (*b - g.ki * e * dt).clamp(-g.max_bias, g.max_bias);
        }
        let omega: [f64; 3] = core::array::from_fn(|i| imu.gyro[i] - self.bias[i] + g.kp * e[i]);
        let q = integrate(&q, &omega, dt);
        self.q = Some(q);
        let (position, velocity) = match self.fix {
            Some(f) => {
                let age = k.saturating_sub(f.sample) as f64 * dt;
                (core::array::from_fn(|i| f.position[i] + f.velocity[i] * age), f.velocity)
            }
            None => (sensed.pose.setpoint.position, sensed.pose.setpoint.velocity),
        };
        let rates = core::array::from_fn(|i| imu.gyro[i] - self.bias[i]);
        Ok(FlightInput { position, velocity, euler: euler_of(&q), rates, ..sensed.pose })
    }

    /// Takes `fix` if it is finite, not from after sample `k` and newer than the last taken;
    /// the change of velocity between the two is the fix's acceleration.
    fn take_fix(&mut self, k: u64, dt: f64, fix: Option<PoseFix>) {
        let Some(fix) = fix else { return };
        let finite = fix.position.iter().chain(&fix.velocity).chain([&fix.yaw]).all(|v| v.is_finite());
        if !finite || fix.sample > k || self.fix.is_some_and(|last| fix.sample <= last.sample) {
            return;
        }
        if let Some(last) = self.fix {
            let span = (fix.sample - last.sample) as f64 * dt;
            self.fix_acceleration = core::array::from_fn(|i| (fix.velocity[i] - last.velocity[i]) / span);
        }
        self.fix = Some(fix);
    }

    /// e: the accelerometer's direction error and the yaw error against the fix, body frame.
    fn error(&self, q: &[f64; 4], accel: &[f64; 3]) -> [f64; 3] {
        let a = self.fix_acceleration;
        let expected = rotate_inverse(q, &normalized(&[a[0], a[1], a[2] + self.g]));
        let mut e = match norm(accel) > 1e-6 {
            true => cross(&normalized(accel), &expected),
            false => [0.0; 3],
        };
        if let Some(fix) = self.fix {
            let d = fix.yaw - euler_of(q)[2];
            let yaw_error = d.sin().atan2(d.cos()) * self.gains.k_yaw / self.gains.kp;
            let about_z = rotate_inverse(q, &[0.0, 0.0, yaw_error]);
            e = core::array::from_fn(|i| e[i] + about_z[i]);
        }
        e
    }
}

fn first_attitude(accel: &[f64; 3], yaw: f64) -> [f64; 4] {
    let roll = accel[1].atan2(accel[2]);
    let pitch = (-accel[0]).atan2(accel[1].hypot(accel[2]));
    quaternion_of(roll, pitch, yaw)
}

/// The quaternion of roll, pitch, yaw (intrinsic ZYX).
fn quaternion_of(roll: f64, pitch: f64, yaw: f64) -> [f64; 4] {
    let (sr, cr) = (roll / 2.0).sin_cos();
    let (sp, cp) = (pitch / 2.0).sin_cos();
    let (sy, cy) = (yaw / 2.0).sin_cos();
    [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy]
}

/// Roll, pitch, yaw (intrinsic ZYX) of a unit quaternion.
fn euler_of(q: &[f64; 4]) -> [f64; 3] {
    let [w, x, y, z] = *q;
    let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
    let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
    let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
    [roll, pitch, yaw]
}

/// q ⊗ exp(ω dt / 2), normalised.
fn integrate(q: &[f64; 4], omega: &[f64; 3], dt: f64) -> [f64; 4] {
    let rate = norm(omega);
    let half = 0.5 * rate * dt;
    let (s, c) = half.sin_cos();
    let axis = if rate > 0.0 { omega.map(|w| w / rate) } else { [0.0; 3] };
    let dq = [c, s * axis[0], s * axis[1], s * axis[2]];
    let [w1, x1, y1, z1] = *q;
    let [w2, x2, y2, z2] = dq;
    let p = [
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ];
    let n = p.iter().map(|v| v * v).sum::<f64>().sqrt();
    p.map(|v| v / n)
}

/// R(q)ᵀ v: a world vector in the body frame.
fn rotate_inverse(q: &[f64; 4], v: &[f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = *q;
    let u = [-x, -y, -z];
    let t = cross(&u, v).map(|c| 2.0 * c);
    let ut = cross(&u, &t);
    core::array::from_fn(|i| v[i] + w * t[i] + ut[i])
}

fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn norm(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn normalized(v: &[f64; 3]) -> [f64; 3] {
    let n = norm(v);
    v.map(|c| c / n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flight::outer::Setpoint;

    const DT: f64 = 1e-3;
    const G: f64 = 9.81;

    fn pose(k: u64) -> FlightInput {
        FlightInput {
            sample: k,
            position: [9.0; 3],
            velocity: [9.0; 3],
            euler: [0.0; 3],
            rates: [0.0; 3],
            setpoint: Setpoint { position: [0.0, 0.0, 1.0], ..Setpoint::default() },
            attitude: None,
        }
    }

    /// The IMU of an airframe held still at attitude `q`: no rate, gravity's reaction.
    fn still(q: &[f64; 4], gyro_bias: [f64; 3]) -> ImuReading {
        ImuReading { gyro: gyro_bias, accel: rotate_inverse(q, &[0.0, 0.0, G]) }
    }

    fn fix(k: u64, yaw: f64) -> PoseFix {
        PoseFix { sample: k, position: [1.0, 2.0, 3.0], velocity: [0.5, 0.0, -0.1], yaw }
    }

    #[test]
    fn the_first_sample_takes_the_accelerometers_tilt_and_the_fixs_yaw() {
        let q = quaternion_of(0.2, -0.1, 0.4);
        let mut est = Estimator::new(ESTIMATOR_GAINS, G);
        let input = est.estimate(DT, &Sensed { pose: pose(0), imu: Some(still(&q, [0.0; 3])), fix: Some(fix(0, 0.4)) }).unwrap();
        for (got, want) in input.euler.iter().zip([0.2, -0.1, 0.4]) {
            assert!((got - want).abs() < 1e-12, "{:?}", input.euler);
        }
        assert_eq!((input.position, input.velocity), ([1.0, 2.0, 3.0], [0.5, 0.0, -0.1]));
    }

    #[test]
    fn a_gyro_bias_is_learnt_and_the_tilt_held() {
        // Level and still, with a constant bias on every gyro axis: the integral learns it
        // (k_i e dt accumulates until e = 0), and the attitude error it caused decays.
        let bias = [0.05, -0.03, 0.02];
        let q = quaternion_of(0.0, 0.0, 0.0);
        let mut est = Estimator::new(ESTIMATOR_GAINS, G);
        let mut last = None;
        for k in 0..20_000 {
            let sensed = Sensed { pose: pose(k), imu: Some(still(&q, bias)), fix: Some(fix(k - k % 20, 0.0)) };
            last = Some(est.estimate(DT, &sensed).unwrap());
        }
        let input = last.unwrap();
        for (axis, b) in bias.iter().enumerate() {
            assert!((est.bias()[axis] - b).abs() < 1e-4, "bias {:?}", est.bias());
            assert!(input.euler[axis].abs() < 1e-4 && input.rates[axis].abs() < 1e-4, "{input:?}");
        }
    }

    #[test]
    fn yaw_follows_the_fix_and_position_is_carried_forward_by_the_fixs_velocity() {
        let q = quaternion_of(0.0, 0.0, 0.0);
        let mut est = Estimator::new(ESTIMATOR_GAINS, G);
        // The first sample has no fix: yaw starts at 0, position is the reference's.
        let first = est.estimate(DT, &Sensed { pose: pose(0), imu: Some(still(&q, [0.0; 3])), fix: None }).unwrap();
        assert_eq!((first.euler[2], first.position, first.velocity), (0.0, [0.0, 0.0, 1.0], [0.0; 3]));
        // The yaw error's poles are the double root −1 of s² + k_ψ s + k_i k_ψ/k_p: after 20 s
        // what is left of the 0.3 rad is (1 + 20) e^−20 of it, 1.3e-8 rad.
        let mut last = first;
        for k in 1..20_000 {
            last = est.estimate(DT, &Sensed { pose: pose(k), imu: Some(still(&q, [0.0; 3])), fix: Some(fix(1, 0.3)) }).unwrap();
        }
        assert!((last.euler[2] - 0.3).abs() < 1e-6, "{:?}", last.euler);
        // The fix of sample 1, 19 998 samples old, carried forward by its velocity.
        let age = 19_998.0 * DT;
        assert_eq!(last.position, [1.0 + 0.5 * age, 2.0, 3.0 - 0.1 * age]);
    }

    #[test]
    fn without_an_imu_sample_or_with_a_non_finite_one_it_refuses_and_keeps_its_state() {
        let q = quaternion_of(0.1, 0.0, 0.0);
        let mut est = Estimator::new(ESTIMATOR_GAINS, G);
        est.estimate(DT, &Sensed { pose: pose(0), imu: Some(still(&q, [0.0; 3])), fix: None }).unwrap();
        let before = est;
        assert_eq!(est.estimate(DT, &Sensed { pose: pose(1), imu: None, fix: None }), Err(StepError::MissingSensor));
        let nan = ImuReading { gyro: [f64::NAN, 0.0, 0.0], ..still(&q, [0.0; 3]) };
        assert_eq!(est.estimate(DT, &Sensed { pose: pose(1), imu: Some(nan), fix: None }), Err(StepError::NonFiniteState));
        assert_eq!(est, before);
    }

    #[test]
    fn an_older_or_future_fix_is_not_taken() {
        let q = quaternion_of(0.0, 0.0, 0.0);
        let mut est = Estimator::new(ESTIMATOR_GAINS, G);
        let imu = Some(still(&q, [0.0; 3]));
        est.estimate(DT, &Sensed { pose: pose(10), imu, fix: Some(fix(10, 0.0)) }).unwrap();
        let future = PoseFix { sample: 12, position: [0.0; 3], ..fix(12, 0.0) };
        let older = PoseFix { sample: 5, position: [0.0; 3], ..fix(5, 0.0) };
        for stale in [future, older] {
            let input = est.estimate(DT, &Sensed { pose: pose(11), imu, fix: Some(stale) }).unwrap();
            assert_eq!(input.position[1], 2.0, "{stale:?}");
        }
    }
}
