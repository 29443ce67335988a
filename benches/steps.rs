//! ns per step: the 3-axis control step of each controller, the plant's period (10 RK4
//! sub-steps), and one whole closed-loop step with its metrics, all in one process.

use attitude_controller::{AttitudeController, ControllerConfig, Law};
use attitude_plant::{AttitudeState, Disturbance, Plant, PlantConfig};
use attitude_rt::closed_loop::PlantSide;
use attitude_rt::config::SimConfig;
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use std::hint::black_box;

/// A state in the middle of a chirp_b run, so that no branch is trivially taken.
fn warmed_up(law: Law) -> (AttitudeController, AttitudeState) {
    let mut controller = AttitudeController::new(ControllerConfig { law, ..ControllerConfig::default() }).unwrap();
    let mut plant = Plant::new(PlantConfig { disturbance: Disturbance::CHIRP_B, ..PlantConfig::default() }).unwrap();
    for k in 0..2000 {
        let out = controller.step(1e-3, &plant.state()).unwrap();
        plant.advance(f64::from(k) * 1e-3, 1e-3, &out.torque);
    }
    (controller, plant.state())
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
    c.bench_function("plant period, 10 RK4 sub-steps", |b| {
        b.iter(|| {
            plant.advance(black_box(1.0), 1e-3, black_box(&torque));
            black_box(plant.state())
        })
    });
}

fn closed_loop_step(c: &mut Criterion) {
    let config = SimConfig { duration: 1e6, ..SimConfig::default() };
    let mut plant = PlantSide::new(&config).unwrap();
    let mut controller = AttitudeController::new(config.controller).unwrap();
    c.bench_function("closed-loop step (control + plant + metrics)", |b| {
        b.iter(|| {
            let out = controller.step(plant.period(), &plant.measurement()).unwrap();
            black_box(plant.apply(&out))
        })
    });
}

criterion_group!(benches, control_step, plant_step, closed_loop_step);
criterion_main!(benches);
