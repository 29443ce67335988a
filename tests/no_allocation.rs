//! A counting global allocator shows that the control step, the plant step and the charging of
//! misses allocate nothing after construction.

use attitude_bridge::attribution::Attributor;
use attitude_bridge::clock::monotonic_ns;
use attitude_bridge::deadline::MissKind;
use attitude_closed_loop::sim_config::SimConfig;
use attitude_closed_loop::{Answer, ControllerSide, Delivery, PaperWorld, PlantSide};
use attitude_controller::{AttitudeController, ControlInput, ControllerConfig, Law};
use attitude_plant::{Disturbance, Plant, PlantConfig};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct CountingAllocator;

thread_local! {
    /// Allocations made by this thread. Only the test's own thread is counted: the test
    /// harness's thread may allocate while it waits for the test (it did once on a slow run).
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    // During thread teardown the counter may be gone: nothing to count then.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn control_and_plant_steps_do_not_allocate() {
    for law in Law::ALL {
        let mut controller = AttitudeController::new(ControllerConfig { law, ..ControllerConfig::default() }).unwrap();
        let mut plant = Plant::new(PlantConfig { disturbance: Disturbance::CHIRP_B, ..PlantConfig::default() }).unwrap();
        let dt = 1e-3;
        let before = allocations();
        let mut bad_state = plant.state();
        bad_state.angle[0] = f64::NAN;
        for k in 0..5000u64 {
            let input = ControlInput::new(k, plant.state(), [0.3, 0.25, 0.2]);
            let out = controller.step(dt, &input).unwrap();
            plant.advance(k as f64 * dt, dt, &out.torque);
            assert!(controller.step(dt, &ControlInput { state: bad_state, ..input }).is_err());
        }
        let after = allocations();
        assert_eq!(after - before, 0, "{law:?}: {} allocations in 5000 steps", after - before);
    }
    // The two halves of the closed loop, with the plant's judge and its diagnostics window.
    let config = SimConfig { duration: 20.0, ..SimConfig::default() };
    let mut plant_side = PlantSide::<PaperWorld>::new(&config).unwrap();
    let mut controller_side = ControllerSide::new(&config.controller_config(), plant_side.period()).unwrap();
    let before = allocations();
    let mut logged = 0;
    for _ in 0..5000 {
        let m = plant_side.measurement();
        let Answer::Command(out) = controller_side.answer(&m.input()) else { panic!("no torque") };
        plant_side.step(Delivery::Command(out.torque), &[(m.k, out.axes)], |_| logged += 1).unwrap();
    }
    let after = allocations();
    assert_eq!((after - before, logged), (0, 5000), "closed-loop halves allocated");
    // A cycle's misses are charged (getrusage, schedstat and /proc/stat read into fixed
    // buffers) and journaled into room reserved before the loop.
    let mut attributor = Attributor::new(1000, monotonic_ns());
    let before = allocations();
    for seq in 0..500 {
        attributor.note(MissKind::LateWakeup, 1, 150_000, None);
        attributor.note(MissKind::ComputeOverrun, 1, 20_000, Some((120_000, 110_000)));
        attributor.end_cycle(seq, monotonic_ns(), true);
    }
    assert_eq!(allocations() - before, 0, "charging misses allocated");
    assert_eq!(attributor.classes().total(), 1000);
    assert_eq!(attributor.journal().0.len(), 1000);
    // The counter works: a Vec allocation is seen.
    let before = allocations();
    let v: Vec<u64> = Vec::with_capacity(16);
    assert!(allocations() > before);
    drop(v);
}
