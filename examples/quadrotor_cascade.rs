//! Why the flight stack retunes the paper's law (`docs/quadrotor.md`, "Why the inner law is
//! retuned"): the flight stack of `attitude_controller::flight::stack` flies a step of 1 m in x
//! and y and 0.5 m up for 10 s at 1 kHz on the truth, once with the paper's gains for its inner
//! law (w = 4 rad/s, ζr = 0.25, ζ = 70, j13 = 100) and once with the flight stack's own
//! (w = 8 rad/s, ζr = 1, ζ = 20, j13 = 10), both with U limited to ±1 N; then once more with
//! the paper's gains on instantaneous motors (τ_m = 0).
//!
//! Run: `cargo run --release --example quadrotor_cascade`

use attitude_controller::flight::mixer::MixerConfig;
use attitude_controller::flight::outer::Setpoint;
use attitude_controller::flight::stack::{FlightConfig, FlightInput, FlightStack};
use attitude_controller::{ControllerConfig, Law};
use attitude_plant::quadrotor::{euler_of_quaternion, Quadrotor, QuadrotorConfig, POS, QUAT, RATE, VEL};

/// The target of the step [m].
const TARGET: [f64; 3] = [1.0, 1.0, 0.5];

/// What one flight ended with.
#[derive(Default)]
struct Flight {
    max_tilt: f64,
    /// Samples in which roll and pitch, yaw, the collective gave way in the mixer.
    gave_way: [u64; 3],
    max_lambda1: [f64; 3],
    final_position: [f64; 3],
}

fn fly(config: &FlightConfig, airframe: &QuadrotorConfig) -> Flight {
    let mut quad = Quadrotor::new(airframe, 1000.0).expect("the spec's airframe");
    let mut stack = FlightStack::new(config).expect("valid gains");
    let setpoint = Setpoint { position: TARGET, ..Setpoint::default() };
    let mut flight = Flight::default();
    for k in 0..10_000 {
        let x = *quad.state();
        let euler = euler_of_quaternion(&[x[QUAT], x[QUAT + 1], x[QUAT + 2], x[QUAT + 3]]);
        let part = |at: usize| [x[at], x[at + 1], x[at + 2]];
        let input = FlightInput { sample: k, position: part(POS), velocity: part(VEL), euler, rates: part(RATE), setpoint, attitude: None };
        let Ok(out) = stack.step(1e-3, &input) else { break };
        let s = out.saturation;
        for (count, gave) in flight.gave_way.iter_mut().zip([s.roll_pitch, s.yaw, s.collective]) {
            *count += u64::from(gave);
        }
        for (m, axis) in flight.max_lambda1.iter_mut().zip(&out.inner.axes) {
            *m = m.max(axis.lambda1.abs());
        }
        flight.max_tilt = flight.max_tilt.max(euler[0].abs()).max(euler[1].abs());
        quad.step(&out.rotors);
    }
    flight.final_position = core::array::from_fn(|i| quad.state()[POS + i]);
    flight
}

fn main() {
    let ours = FlightConfig::for_airframe(Law::Pbntsmc, MixerConfig::default(), 0.02, 0.468, 9.81);
    let paper = FlightConfig { law: ControllerConfig { torque_limit: Some(1.0), ..ControllerConfig::default() }, ..ours };
    let lagged = QuadrotorConfig::default();
    let instant = QuadrotorConfig { tau_m: 0.0, ..lagged };
    let flights = [("paper's gains", &paper, &lagged), ("flight stack's", &ours, &lagged), ("paper's, τ_m = 0", &paper, &instant)];
    println!("PBNTSMC in the flight stack, position step to {TARGET:?} m, 10 s at 1 kHz");
    println!("mixer gave way in how many of 10000 samples (roll/pitch, yaw, collective); j9 = (0.05, 0.035, 0.01) rad");
    for (name, config, airframe) in flights {
        let f = fly(config, airframe);
        let p = f.final_position;
        let error = ((p[0] - TARGET[0]).powi(2) + (p[1] - TARGET[1]).powi(2) + (p[2] - TARGET[2]).powi(2)).sqrt();
        let l = f.max_lambda1;
        println!(
            "{name:18} final ({:.4}, {:.4}, {:.4}) m, error {error:.4} m, max tilt {:.3} rad, gave way {:?}, max |λ1| ({:.4}, {:.4}, {:.4}) rad",
            p[0], p[1], p[2], f.max_tilt, f.gave_way, l[0], l[1], l[2]
        );
    }
}
