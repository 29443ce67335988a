//! A first cascade on the full quadrotor, as an experiment towards its flight stack
//! (`docs/quadrotor.md`): the outer position loop and the mixer of `attitude_controller::flight`
//! around two inner attitude loops, flying a step of 1 m in x and y and 0.5 m up for 10 s at
//! 1 kHz on the truth (no sensor, no disturbance).
//!
//! - `pd`: τ = I (K_p (η_cmd − η) − K_d ν), K_p = 100 1/s², K_d = 20 1/s.
//! - `pbntsmc`: the paper's law on η and η̇ = W⁻¹(η) ν, its reference model and gains as in
//!   `sim`, its output U limited to ±1 N (τ = l U, the rotors' authority is about ±0.6 N·m in
//!   roll and pitch and ±0.18 N·m in yaw at hover).
//!
//! Run: `cargo run --release --example quadrotor_cascade`

use attitude_controller::flight::mixer::{Mixer, MixerConfig, Saturation};
use attitude_controller::flight::outer::{outer_step, OuterConfig, Setpoint};
use attitude_controller::{AttitudeController, ControlInput, ControllerConfig};
use attitude_model::AttitudeState;
use attitude_plant::quadrotor::{euler_of_quaternion, Quadrotor, QuadrotorConfig, POS, QUAT, RATE, VEL};

/// The target of the step [m].
const TARGET: [f64; 3] = [1.0, 1.0, 0.5];

/// An inner attitude loop: body torques for the commanded attitude.
enum Inner {
    /// A PD loop on the Euler angles and body rates.
    Pd,
    /// The paper's law (and the largest |λ1| it saw per axis).
    Paper(Box<AttitudeController>, [f64; 3]),
}

impl Inner {
    fn torque(&mut self, k: u64, command: &[f64; 3], euler: &[f64; 3], nu: &[f64; 3], config: &QuadrotorConfig) -> [f64; 3] {
        let inertia = [config.ixx, config.iyy, config.izz];
        match self {
            Inner::Pd => core::array::from_fn(|i| inertia[i] * (100.0 * (command[i] - euler[i]) - 20.0 * nu[i])),
            Inner::Paper(law, max_lambda) => {
                let (sf, cf) = euler[0].sin_cos();
                let (tt, ct) = (euler[1].tan(), euler[1].cos());
                let rate = [nu[0] + sf * tt * nu[1] + cf * tt * nu[2], cf * nu[1] - sf * nu[2], (sf * nu[1] + cf * nu[2]) / ct];
                let Ok(out) = law.step(1e-3, &ControlInput::new(k, AttitudeState { angle: *euler, rate }, *command)) else { return [0.0; 3] };
                for (m, axis) in max_lambda.iter_mut().zip(&out.axes) {
                    *m = m.max(axis.lambda1.abs());
                }
                out.torque.map(|u| u * config.l)
            }
        }
    }
}

/// What one flight ended with.
#[derive(Default)]
struct Flight {
    max_tilt: f64,
    /// Samples in which roll and pitch, yaw, the collective gave way in the mixer.
    gave_way: [u64; 3],
    final_position: [f64; 3],
}

fn fly(inner: &mut Inner) -> Flight {
    let config = QuadrotorConfig::default();
    let mut quad = Quadrotor::new(&config, 1000.0).expect("the spec's airframe");
    let mixer = Mixer::new(&MixerConfig::default()).expect("the spec's airframe");
    let (outer, setpoint) = (OuterConfig::default(), Setpoint { position: TARGET, ..Setpoint::default() });
    let mut flight = Flight::default();
    for k in 0..10_000 {
        let x = *quad.state();
        let euler = euler_of_quaternion(&[x[QUAT], x[QUAT + 1], x[QUAT + 2], x[QUAT + 3]]);
        let nu = [x[RATE], x[RATE + 1], x[RATE + 2]];
        let command = outer_step(&outer, &setpoint, &[x[POS], x[POS + 1], x[POS + 2]], &[x[VEL], x[VEL + 1], x[VEL + 2]], &euler);
        let tau = inner.torque(k, &command.attitude, &euler, &nu, &config);
        let (omega, Saturation { roll_pitch, yaw, collective, .. }) = mixer.mix(&[command.thrust, tau[0], tau[1], tau[2]]);
        for (count, gave) in flight.gave_way.iter_mut().zip([roll_pitch, yaw, collective]) {
            *count += u64::from(gave);
        }
        flight.max_tilt = flight.max_tilt.max(euler[0].abs()).max(euler[1].abs());
        quad.step(&omega);
    }
    flight.final_position = core::array::from_fn(|i| quad.state()[POS + i]);
    flight
}

fn main() {
    let law = ControllerConfig { torque_limit: Some(1.0), ..ControllerConfig::default() };
    let inners = [("pd", Inner::Pd), ("pbntsmc", Inner::Paper(Box::new(AttitudeController::new(law).expect("default gains")), [0.0; 3]))];
    println!("position step to {TARGET:?} m, 10 s at 1 kHz; mixer gave way in how many of 10000 samples (roll/pitch, yaw, collective)");
    for (name, mut inner) in inners {
        let f = fly(&mut inner);
        let p = f.final_position;
        let error = ((p[0] - TARGET[0]).powi(2) + (p[1] - TARGET[1]).powi(2) + (p[2] - TARGET[2]).powi(2)).sqrt();
        print!(
            "{name:8} final ({:.4}, {:.4}, {:.4}) m, error {error:.4} m, max tilt {:.3} rad, gave way {:?}",
            p[0], p[1], p[2], f.max_tilt, f.gave_way
        );
        if let Inner::Paper(_, lambda) = inner {
            print!(", max |λ1| ({:.4}, {:.4}, {:.4}) rad (j9 0.05, 0.035, 0.01)", lambda[0], lambda[1], lambda[2]);
        }
        println!();
    }
}
