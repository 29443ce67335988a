//! A minimal HIL rig skeleton: takes the plant process's place, publishing the attitude that
//! a user function measures and applying the torque that the controller process answers, in
//! real time. Replace `Rig::measure` and `Rig::apply` with your hardware; docs/hil.md is the
//! contract.
//!
//! Run (two terminals):
//!   cargo run --release -- controller --prefix rig
//!   cargo run --release --example hil_rig -- rig 1000 5

use attitude_bridge::clock::{monotonic_ns, PeriodicClock};
use attitude_bridge::transport::{PlantEndpoint, WakeUps};
use attitude_bridge::wait::{Received, WaitStrategy};
use attitude_bridge::wire::{StateSample, STATE_FLAG_LAST, TORQUE_STATUS_OK};
use attitude_plant::{AttitudeState, Plant, PlantConfig};
use iceoryx2::prelude::ipc;

/// Your rig: a simulated airframe stands in for the sensors and motors here.
struct Rig {
    airframe: Plant,
}

impl Rig {
    /// Reads the attitude: Euler angles [rad] and their rates [rad/s], roll, pitch, yaw.
    fn measure(&self) -> AttitudeState {
        self.airframe.state()
    }

    /// Applies a torque [N·m] and holds it until the next call (here: integrates one period).
    fn apply(&mut self, t: f64, dt: f64, torque: &[f64; 3]) {
        self.airframe.advance(t, dt, torque);
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let prefix = args.get(1).map_or("attitude-rt", String::as_str);
    let rate_hz: f64 = args.get(2).map_or(Ok(1000.0), |s| s.parse())?;
    let seconds: f64 = args.get(3).map_or(Ok(5.0), |s| s.parse())?;
    let period_ns = (1e9 / rate_hz).round() as u64;
    let samples = (seconds * rate_hz).round() as u64;

    let mut rig = Rig {
        airframe: Plant::new(PlantConfig::default())?,
    };
    let mut endpoint = PlantEndpoint::<ipc::Service>::open(prefix, WakeUps::Ignore)?;
    while !endpoint.peer_connected() {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    println!("controller connected on prefix '{prefix}', running {samples} samples at {rate_hz} Hz");

    let mut clock = PeriodicClock::new(monotonic_ns() + period_ns, period_ns, 0);
    let mut torque = [0.0; 3];
    let mut late = 0;
    for k in 0..=samples {
        clock.tick();
        let flags = if k == samples { STATE_FLAG_LAST } else { 0 };
        let applied = (k > 0).then_some(torque);
        let t_sim_ns = k * period_ns;
        let state = StateSample::new(k, t_sim_ns, monotonic_ns(), &rig.measure(), applied, flags);
        endpoint.send(&state)?;
        // Wait at most half a period for the answer to this state (older answers are skipped);
        // hold the previous torque if it is late.
        let deadline = state.t_pub_ns + period_ns / 2;
        loop {
            match WaitStrategy::Poll.receive(&endpoint, state.t_pub_ns, deadline)? {
                Received::Sample(answer) if answer.seq != k => continue,
                Received::Sample(answer) if answer.status == TORQUE_STATUS_OK => torque = answer.output()?.torque,
                _ => late += 1,
            }
            break;
        }
        rig.apply(t_sim_ns as f64 * 1e-9, period_ns as f64 * 1e-9, &torque);
    }
    println!("done: {late} late answers; final attitude {:?} rad", rig.measure().angle);
    Ok(())
}
