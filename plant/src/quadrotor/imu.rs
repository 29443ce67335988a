//! The IMU (quadrotor-model.md §6): gyro and accelerometer samples of the truth with white noise
//! and random-walk biases, from xoshiro256** seeded by SplitMix64. Measurement only: nothing here
//! feeds back into the plant.

use super::dynamics::{forces, QUAT, RATE, ROTOR, STATE_LEN, VEL};
use super::frames::rotation;
use super::{Airframe, QuadrotorConfig};

/// One SplitMix64 output, advancing `state`.
pub fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// xoshiro256**, the IMU's generator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Xoshiro256 {
    s: [u64; 4],
}

impl Xoshiro256 {
    /// The generator with these four words.
    pub fn from_words(s: [u64; 4]) -> Xoshiro256 {
        Xoshiro256 { s }
    }

    /// The generator whose words are four successive SplitMix64 outputs from `seed`.
    pub fn seeded(seed: u64) -> Xoshiro256 {
        let mut state = seed;
        Xoshiro256 { s: [(); 4].map(|()| splitmix64(&mut state)) }
    }

    /// The next 64-bit output.
    pub fn next_u64(&mut self) -> u64 {
        let s = &mut self.s;
        let result = s[1].wrapping_mul(5).rotate_left(7).wrapping_mul(9);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        result
    }

    /// A uniform in [0, 1): the top 53 bits.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A standard normal from two draws: √(−2 ln(1 − u₁))·cos(2π u₂), the sine branch discarded.
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        // TAU is the spec's 6.283185307179586.
        (-2.0 * u1.ln()).sqrt() * (core::f64::consts::TAU * u2).cos()
    }
}

/// One IMU sample: body rates and specific force in B.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSample {
    /// Gyro (p, q, r) [rad/s].
    pub gyro: [f64; 3],
    /// Accelerometer [m/s²]: level hover reads (0, 0, +g).
    pub accel: [f64; 3],
}

/// The IMU's generator and biases between samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Imu {
    rng: Xoshiro256,
    gyro_bias: [f64; 3],
    accel_bias: [f64; 3],
    /// σ_g, σ_a and K·√dt of the gyro and the accelerometer.
    sigma: [f64; 2],
    walk: [f64; 2],
}

impl Imu {
    /// The IMU of `config` at sample 0 of a run at `rate_hz`.
    pub fn new(config: &QuadrotorConfig, rate_hz: f64, dt: f64) -> Imu {
        let root_rate = rate_hz.sqrt();
        let root_dt = dt.sqrt();
        Imu {
            rng: Xoshiro256::seeded(config.imu_seed),
            gyro_bias: config.b_g0,
            accel_bias: config.b_a0,
            sigma: [config.n_g * root_rate, config.n_a * root_rate],
            walk: [config.k_g * root_dt, config.k_a * root_dt],
        }
    }

    /// Sample k of the truth `x`: 12 normals in §6's order, the biases walking after use.
    pub fn sample(&mut self, a: &Airframe, x: &[f64; STATE_LEN]) -> ImuSample {
        let normals: [f64; 12] = core::array::from_fn(|_| self.rng.normal());
        let (thrust, _, _) = forces(a, &x[ROTOR..ROTOR + 4], &[0.0; 4]);
        let q = [x[QUAT], x[QUAT + 1], x[QUAT + 2], x[QUAT + 3]];
        let r = rotation(&q);
        let f_w: [f64; 3] = core::array::from_fn(|i| (thrust * r[i][2] - a.drag[i] * x[VEL + i]) / a.m);
        let f_b: [f64; 3] = core::array::from_fn(|j| r[0][j] * f_w[0] + r[1][j] * f_w[1] + r[2][j] * f_w[2]);
        let sample = ImuSample {
            gyro: core::array::from_fn(|i| x[RATE + i] + self.gyro_bias[i] + self.sigma[0] * normals[i]),
            accel: core::array::from_fn(|i| f_b[i] + self.accel_bias[i] + self.sigma[1] * normals[3 + i]),
        };
        for i in 0..3 {
            self.gyro_bias[i] += self.walk[0] * normals[6 + i];
            self.accel_bias[i] += self.walk[1] * normals[9 + i];
        }
        sample
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_generator_gives_the_specs_test_vectors() {
        let mut s = 0;
        assert_eq!(splitmix64(&mut s), 0xE220_A839_7B1D_CDAF);
        let mut x = Xoshiro256::from_words([1, 2, 3, 4]);
        assert_eq!([(); 4].map(|()| x.next_u64()), [11520, 0, 1509978240, 1215971899390074240]);
        let mut x = Xoshiro256::seeded(1);
        assert_eq!([x.next_u64(), x.next_u64()], [12966619160104079557, 9600361134598540522]);
        let mut x = Xoshiro256::seeded(1);
        assert_eq!([(); 3].map(|()| x.normal()), [-1.5452228371402943, -1.0136476397283942, 0.9582971460957354]);
    }
}
