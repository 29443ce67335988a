//! Embeds the attitude controller in a loop of your own, with no IPC: read the attitude, call
//! `step` with the period and the sample index, apply the torque. The "airframe" here is a
//! minimal rigid-body model written inline (semi-implicit Euler on the paper's Eq. 2); on a
//! flight controller it is your sensors and motors.
//!
//! Every 500th sample is dropped on purpose, as a real loop sometimes does: the controller sees
//! the gap in the sample index and catches up (the missed-sample protocol of the crate docs).
//!
//! Run: `cargo run --release -p attitude-controller --example own_loop`

use attitude_controller::{AttitudeController, ControlInput, ControllerConfig, Law};
use attitude_model::{Airframe, AttitudeState};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Gains and options: the formulation's defaults, here with the PBNTSMC surface.
    let mut controller = AttitudeController::new(ControllerConfig { law: Law::Pbntsmc, ..ControllerConfig::default() })?;
    let model = Airframe::default().coefficients();
    let setpoint = [0.3, 0.25, 0.2];
    let mut attitude = AttitudeState::default();
    let mut torque = [0.0; 3];

    let rate_hz = 1000.0;
    let dt = 1.0 / rate_hz;
    for k in 0..5000u64 {
        if k % 500 != 499 {
            // 1. Read the measured attitude (angles [rad], rates [rad/s]).
            let input = ControlInput { applied_torque: Some(torque), ..ControlInput::new(k, attitude, setpoint) };
            // 2. One control step: pure, allocation-free, no clock inside.
            let output = controller.step(dt, &input)?;
            torque = output.torque;
            if k % 1000 == 0 || output.missed > 0 {
                let roll = output.axes[0];
                println!(
                    "k = {k:4}  roll {:.4} rad  tracking error {:+.2e} rad  U = {:+.4} N·m  missed {}",
                    attitude.angle[0], roll.lambda1, torque[0], output.missed
                );
            }
        }
        // 3. Apply the torque [N·m] and hold it for one period.
        let drift = model.drift(&attitude.rate, 0.0);
        let gain = model.input_gain();
        for i in 0..3 {
            attitude.rate[i] += dt * (drift[i] + gain[i] * torque[i]);
            attitude.angle[i] += dt * attitude.rate[i];
        }
    }
    println!("final attitude {:?} rad (set-points {setpoint:?})", attitude.angle);
    Ok(())
}
