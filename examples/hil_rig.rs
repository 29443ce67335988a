//! A minimal HIL rig skeleton: takes the plant process's place, publishing the attitude that
//! a user function measures and applying the torque that the controller process answers, in
//! real time. Replace `Rig::measure` and `Rig::apply` with your hardware; docs/hil.md is the
//! contract.
//!
//! Every answer passes the same checks as in the plant process before it reaches the
//! actuators (version, seq, echo, time stamps, status, finite, torque limit); a missing or
//! rejected one holds the previous torque, and after three in a row the rig applies zero.
//!
//! Run (two terminals):
//!   cargo run --release -- controller --prefix rig
//!   cargo run --release --example hil_rig -- rig 1000 5

use attitude_bridge::clock::{monotonic_ns, PeriodicClock};
use attitude_bridge::transport::{PlantEndpoint, WakeUps};
use attitude_bridge::wait::{Received, Wait};
use attitude_closed_loop::actuation::Actuation;
use attitude_model::{Airframe, AttitudeState, Reference, ReferenceModel};
use attitude_plant::{Plant, PlantConfig};
use attitude_wire::samples::{StateSample, STATE_FLAG_APPLIED, STATE_FLAG_LAST, STATE_FLAG_PACED, WIRE_VERSION};
use attitude_wire::validate::{check_torque, PeerClock, TorqueRejection, TorqueRejections};
use iceoryx2::prelude::ipc;

/// Largest torque the rig's actuators accept [N·m].
const TORQUE_LIMIT: f64 = 5.0;
/// Consecutive missing or rejected answers after which the rig applies zero torque.
const MISS_LIMIT: u32 = 3;
/// The attitude the rig is commanded to [rad] (the default scenario's set-points).
const SETPOINT: [f64; 3] = [0.3, 0.25, 0.2];
/// What the rig holds the controller to, published in every state: |angle − ψ1| below the
/// barrier and |angle| below the angle limit [rad] (the default scenario's).
const BARRIER: [f64; 3] = [0.05, 0.035, 0.01];
/// See [`BARRIER`].
const ANGLE_LIMIT: [f64; 3] = [0.5, 0.4, 0.3];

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

    let mut rig = Rig { airframe: Plant::new(PlantConfig::default())? };
    let mut endpoint = PlantEndpoint::<ipc::Service>::open(prefix, WakeUps::Ignore)?;
    while !endpoint.peer_connected() {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    println!("controller connected on prefix '{prefix}', running {samples} samples at {rate_hz} Hz");

    let mut clock = PeriodicClock::new(monotonic_ns() + period_ns, period_ns, 0);
    let mut torque = [0.0; 3];
    let (mut late, mut misses_in_a_row) = (0u64, 0u32);
    let mut rejected = TorqueRejections::default();
    let actuation = Actuation { torque_limit: TORQUE_LIMIT, ..Actuation::default() };
    // The trajectory the rig judges against, from the default reference model.
    let mut reference = Reference::new(&ReferenceModel::default());
    let airframe = Airframe::default();
    for k in 0..=samples {
        clock.tick(|| {});
        let x = rig.measure();
        let psi = reference.psi();
        let state = StateSample {
            flags: STATE_FLAG_PACED | if k == samples { STATE_FLAG_LAST } else { 0 } | if k > 0 { STATE_FLAG_APPLIED } else { 0 },
            seq: k,
            t_sim_ns: k * period_ns,
            t_pub_ns: monotonic_ns(),
            period_ns,
            angle: x.angle,
            rate: x.rate,
            applied_torque: torque,
            setpoint: SETPOINT,
            reference_angle: psi.map(|p| p[0]),
            reference_rate: psi.map(|p| p[1]),
            barrier: BARRIER,
            angle_limit: ANGLE_LIMIT,
            torque_limit: [TORQUE_LIMIT; 3],
            inertia: [airframe.ix, airframe.iy, airframe.iz],
            arm_length: airframe.arm_length,
            ..StateSample::blank()
        };
        endpoint.send(&state)?;
        // Wait at most half a period for the answer to this state (older answers are skipped).
        let deadline = state.t_pub_ns + period_ns / 2;
        let fresh = loop {
            match Wait::Poll.receive(0, &mut endpoint, state.t_pub_ns, deadline, |_| {})? {
                // As the plant does: a sample of another version cannot be read, its seq
                // included; an answer to an earlier state is late: skip it.
                Received::Sample { sample: answer, .. } if answer.version != WIRE_VERSION => rejected.record(TorqueRejection::WrongVersion),
                Received::Sample { sample: answer, .. } if answer.seq < k => continue,
                Received::Sample { sample: answer, .. } if answer.seq > k => rejected.record(TorqueRejection::SeqFuture),
                Received::Sample { sample: answer, .. } => {
                    match check_torque(&answer, state.t_pub_ns, monotonic_ns(), PeerClock::Same).and_then(|t| actuation.check(&t).map_err(Into::into))
                    {
                        Ok(answered) => break Some(answered),
                        Err(why) => {
                            rejected.record(why);
                            break None;
                        }
                    }
                }
                Received::TimedOut | Received::Stopped => {
                    late += 1;
                    break None;
                }
            }
        };
        match fresh {
            Some(answered) => {
                torque = answered;
                misses_in_a_row = 0;
            }
            None => {
                misses_in_a_row += 1;
                if misses_in_a_row >= MISS_LIMIT {
                    torque = [0.0; 3];
                }
            }
        }
        rig.apply(state.t_sim_ns as f64 * 1e-9, period_ns as f64 * 1e-9, &torque);
        reference.advance(&SETPOINT, period_ns as f64 * 1e-9);
    }
    println!("done: {late} late answers, {} rejected {rejected:?}; final attitude {:?} rad", rejected.total(), rig.measure().angle);
    Ok(())
}
