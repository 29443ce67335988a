//! ns per step: the 3-axis control step of each controller, the plant's period (10 RK4
//! sub-steps; whole, and split into the disturbance and the integration after the torque), and
//! one whole closed-loop step with its metrics, all in one process.

use attitude_closed_loop::sim_config::SimConfig;
use attitude_closed_loop::{Answer, ControllerSide, Delivery, PaperWorld, PlantSide};
use attitude_controller::{AttitudeController, ControlInput, ControllerConfig, Law};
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

criterion_group!(benches, control_step, plant_step, closed_loop_step);
criterion_main!(benches);
