//! ns per step: the 3-axis control step of each controller, the plant's period (10 RK4
//! sub-steps; whole, and split into the disturbance and the integration after the torque), and
//! one whole closed-loop step with its metrics, all in one process; and the full quadrotor's
//! plant period and flight-stack step.

use attitude_closed_loop::quadrotor::{Maneuver, QuadrotorRun};
use attitude_closed_loop::sim_config::SimConfig;
use attitude_closed_loop::{Answer, ControllerSide, Delivery, PaperWorld, PlantSide};
use attitude_controller::flight::stack::{FlightInput, FlightStack};
use attitude_controller::{AttitudeController, ControlInput, ControllerConfig, Law};
use attitude_plant::quadrotor::{euler_of_quaternion, Quadrotor, POS, QUAT, RATE, VEL};
use attitude_plant::{Disturbance, Plant, PlantConfig};
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use std::hint::black_box;

/// A state in the middle of a chirp_b run, so that no branch is trivially taken.
fn warmed_up(law: Law) -> (AttitudeController, ControlInput) {
    let mut controller = AttitudeController::new(ControllerConfig { law, ..ControllerConfig::default() }).unwrap();
    let mut plant = Plant::new(PlantConfig { disturbance: Disturbance::CHIRP_B, ..PlantConfig::default() }).unwrap();
    let setpoint = [0.3, 0.25, 0.2];
    for k in 0..2000u32 {
        let out = controller.step(1e-3, &ControlInput::new(u64::from(k), plant.state(), setpoint)).unwrap();
        plant.advance(f64::from(k) * 1e-3, 1e-3, &out.torque);
    }
    (controller, ControlInput::new(2000, plant.state(), setpoint))
}

fn control_step(c: &mut Criterion) {
    for law in Law::ALL {
        let (controller, x) = warmed_up(law);
        // A fresh copy per step: stepping one state forever would wind the integrators up.
        c.bench_function(&format!("control step, 3 axes, {}", law.name()), |b| {
            b.iter_batched_ref(
                || controller.clone(),
                |controller| black_box(controller.step(black_box(1e-3), black_box(&x)).unwrap()),
                BatchSize::SmallInput,
            )
        });
    }
}

fn plant_step(c: &mut Criterion) {
    let mut plant = Plant::new(PlantConfig { disturbance: Disturbance::CHIRP_B, ..PlantConfig::default() }).unwrap();
    let torque = [0.01, -0.02, 0.005];
    for k in 0..2000u32 {
        plant.advance(f64::from(k) * 1e-3, 1e-3, &torque);
    }
    // A fresh copy per period from the same mid-chirp state, as for the law: one period
    // stepped forever would carry the airframe off under the constant torque.
    c.bench_function("plant period, 10 RK4 sub-steps", |b| {
        b.iter_batched_ref(
            || plant,
            |plant| {
                plant.advance(black_box(2.0), 1e-3, black_box(&torque));
                black_box(plant.state())
            },
            BatchSize::SmallInput,
        )
    });
    // The part left after the torque arrives when the loop evaluated the disturbance while it
    // waited (`PlantSide::prepare`), and that evaluation alone.
    let mut table = vec![[0.0; 3]; plant.disturbance_evaluations()];
    plant.period_disturbance(2.0, 1e-3, &mut table).unwrap();
    c.bench_function("plant period, disturbance evaluated ahead", |b| {
        b.iter_batched_ref(
            || plant,
            |plant| {
                plant.advance_with(black_box(2.0), 1e-3, black_box(&torque), black_box(&table)).unwrap();
                black_box(plant.state())
            },
            BatchSize::SmallInput,
        )
    });
    c.bench_function("plant disturbance of one period (30 sines)", |b| {
        b.iter(|| {
            plant.period_disturbance(black_box(2.0), 1e-3, &mut table).unwrap();
            black_box(&table);
        })
    });
}

fn closed_loop_step(c: &mut Criterion) {
    let config = SimConfig { duration: 1e6, ..SimConfig::default() };
    let mut plant = PlantSide::<PaperWorld>::new(&config).unwrap();
    let mut controller = ControllerSide::new(&config.controller_config(), plant.period()).unwrap();
    c.bench_function("closed-loop step (control + plant + metrics)", |b| {
        b.iter(|| {
            let m = plant.measurement();
            let Answer::Command(out) = controller.answer(&m.input()) else { panic!("the loop stopped") };
            let stepped = plant.step(Delivery::Command(out.torque), &[(m.k, out.axes)], |s| {
                black_box(s);
            });
            black_box(stepped)
        })
    });
}

/// The quadrotor and its flight stack 2 s into `gust` (the wind on, the integral working), in
/// the paper plant's period's conditions: 1 kHz, 10 RK4 sub-steps.
fn quadrotor_warmed_up(law: Law) -> (Quadrotor, FlightStack, FlightInput) {
    let run = QuadrotorRun { maneuver: Maneuver::Gust, law, ..QuadrotorRun::default() };
    let mut quad = Quadrotor::new(&run.airframe, run.rate_hz).unwrap();
    let mut stack = FlightStack::new(&run.flight()).unwrap();
    let input = |k: u64, quad: &Quadrotor| {
        let x = quad.state();
        let part = |at: usize| [x[at], x[at + 1], x[at + 2]];
        let euler = euler_of_quaternion(&[x[QUAT], x[QUAT + 1], x[QUAT + 2], x[QUAT + 3]]);
        let reference = run.maneuver.reference(k as f64 * 1e-3, &run.airframe.position);
        FlightInput {
            sample: k,
            position: part(POS),
            velocity: part(VEL),
            euler,
            rates: part(RATE),
            setpoint: reference.setpoint,
            attitude: reference.attitude,
        }
    };
    for k in 0..2000 {
        let now = input(k, &quad);
        let out = stack.step(1e-3, &now).unwrap();
        let external = run.maneuver.disturbance(k as f64 * 1e-3, &now.euler, &now.rates, &quad.airframe().inertia);
        quad.step_under(&out.rotors, external.as_ref());
    }
    let next = input(2000, &quad);
    (quad, stack, next)
}

fn quadrotor_steps(c: &mut Criterion) {
    let (quad, _, _) = quadrotor_warmed_up(Law::Pbntsmc);
    let command = [630.0, 610.0, 615.0, 625.0];
    // A fresh copy per period from the same mid-flight state, as for the paper's plant.
    c.bench_function("quadrotor plant period, 10 RK4 sub-steps", |b| {
        b.iter_batched_ref(
            || quad,
            |quad| {
                quad.step(black_box(&command));
                black_box(quad.state()[0])
            },
            BatchSize::SmallInput,
        )
    });
    for law in Law::ALL {
        let (_, stack, input) = quadrotor_warmed_up(law);
        c.bench_function(&format!("flight stack step (outer, {}, mixer)", law.name()), |b| {
            b.iter_batched_ref(|| stack.clone(), |stack| black_box(stack.step(black_box(1e-3), black_box(&input)).unwrap()), BatchSize::SmallInput)
        });
    }
}

criterion_group!(benches, control_step, plant_step, closed_loop_step, quadrotor_steps);
criterion_main!(benches);
