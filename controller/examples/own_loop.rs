//! Embeds the attitude controller in a loop of your own, with no IPC: read the attitude,
//! call `step` with the period, apply the torque. Here the "airframe" is the simulated plant
//! of the `attitude-plant` crate; on a flight controller it is your sensors and motors.
//!
//! Run: `cargo run --release -p attitude-controller --example own_loop`

use attitude_controller::{AttitudeController, ControllerConfig, Law};
use attitude_plant::{Disturbance, Plant, PlantConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Gains and options: the formulation's defaults, here with the PBNTSMC surface.
    let mut controller = AttitudeController::new(ControllerConfig {
        law: Law::Pbntsmc,
        ..ControllerConfig::default()
    })?;
    let mut airframe = Plant::new(PlantConfig {
        disturbance: Disturbance::CHIRP_A,
        ..PlantConfig::default()
    })?;

    let rate_hz = 1000.0;
    let dt = 1.0 / rate_hz;
    for k in 0..5000u32 {
        let t = f64::from(k) * dt;
        // 1. Read the measured attitude (angles [rad], rates [rad/s]).
        let measured = airframe.state();
        // 2. One control step: pure, allocation-free, no clock inside.
        let output = controller.step(dt, &measured)?;
        // 3. Apply the torque [N·m] and hold it for one period.
        airframe.advance(t, dt, &output.torque);
        if k % 1000 == 0 {
            let roll = output.axes[0];
            println!(
                "t = {t:.1} s  roll {:.4} rad  tracking error {:+.2e} rad  disturbance estimate {:+.3} rad/s²  U = {:+.4} N·m",
                measured.angle[0], roll.lambda1, roll.disturbance_estimate, output.torque[0]
            );
        }
    }
    println!("final attitude {:?} rad (set-points {:?})", airframe.state().angle, controller.config().setpoint);
    Ok(())
}
