//! A counting allocator shows what the loops allocate per cycle, on both sides and in both
//! worlds (the paper's and the quadrotor's), transport calls, the hand-over to the live statistics (`P/stats`) and to the recording included:
//! nothing but the one small block iceoryx2 0.10 allocates for every loaned sample (its shared
//! state, freed again when the sample is sent).

use attitude_bridge::stats::StatsSubscriber;
use attitude_bridge::wait::Wait;
use attitude_closed_loop::sim_config::{parse_fault, SimConfig};
use attitude_rt::exit::ExitCause;
use attitude_rt::processes::{ControllerLoop, Flow, Outputs, PlantLoop};
use attitude_rt::recording::{Compression, RecordTarget};
use attitude_rt::settings::{BusyStep, ControllerProcessSettings, Mode, PlantProcessSettings, RtChoice, Settings, TransportSettings};
use attitude_wire::fault_control::{FaultRequest, FaultResponse, FaultSpecWire, FAULT_CONTROL_VERSION, FAULT_OP_ADD, FAULT_STATUS_OK};
use attitude_wire::statistics::ROLE_PLANT;
use iceoryx2::prelude::ipc;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::time::Duration;

struct CountingAllocator;

thread_local! {
    /// Allocations of this thread while counting is on.
    static COUNTED: Cell<u64> = const { Cell::new(0) };
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if COUNTING.with(|c| c.get()) {
        COUNTED.with(|c| c.set(c.get() + 1));
    }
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

/// Cycles left to run before counting starts: the first sends set up connections.
const WARM_UP: u64 = 200;

/// Runs `cycle` (which reports the samples published so far) to the end; returns the
/// allocations of this thread and the samples published in the cycles after the warm-up.
fn counted(mut cycle: impl FnMut() -> (Flow, u64)) -> (u64, u64) {
    COUNTED.with(|c| c.set(0));
    let mut cycles = 0;
    let mut at_start = 0;
    let mut published;
    loop {
        if cycles == WARM_UP {
            COUNTING.with(|c| c.set(true));
        }
        let flow;
        (flow, published) = cycle();
        cycles += 1;
        if cycles == WARM_UP {
            at_start = published;
        }
        if flow == Flow::Done {
            break;
        }
    }
    COUNTING.with(|c| c.set(false));
    (COUNTED.with(|c| c.get()), published - at_start)
}

/// Each side's counted allocations, given with its publishes, are its loans of chunks.
///
/// Each publish uses one chunk loaned ahead. The controller loans it at the start of its
/// cycle, before the wait for the state, and publishes into it in the same cycle; the lockstep
/// plant loans the next one after publishing, once it has taken the reports; the real-time
/// plant loans it after its step, in the slack before the next deadline, and the cycle that
/// ends the run loans none: its counted cycles used the one loaned before counting began.
fn assert_only_loans(name: &str, mode: Mode, (plant_allocations, plant_sends): (u64, u64), (controller_allocations, controller_sends): (u64, u64)) {
    let plant_loans = plant_sends - u64::from(mode == Mode::Realtime);
    for (side, allocations, sends, loans) in
        [("plant", plant_allocations, plant_sends, plant_loans), ("controller", controller_allocations, controller_sends, controller_sends)]
    {
        assert!(sends > 500, "{name}: {side} counted only {sends} cycles");
        assert_eq!(
            allocations, loans,
            "{name}: {side} made {allocations} allocations in cycles that published {sends} samples; {loans} loans expected"
        );
    }
}

/// Fault types of every target at once, in the counted cycles (after the warm-up), and a free
/// slot for the live one.
const FAULTS: [&str; 10] = [
    "target=angle,type=bias,value=0.02,axes=roll,start=0.3,duration=0.3",
    "target=rate,type=noise,value=0.001,start=0.35,duration=0.3,seed=7",
    "target=angle,type=stuck,axes=yaw,start=0.4,duration=0.02",
    "target=rate,type=delay,value=3,axes=roll,start=0.5,duration=0.2",
    "target=angle,type=garbage,axes=pitch,start=0.7,duration=0.005",
    "target=rate,type=off,start=0.8,duration=0.01",
    "target=actuator,type=effectiveness,value=0.5,axes=roll,start=0.3,duration=0.5",
    "target=torque_link,type=drop,value=0.2,start=0.9,duration=0.2,seed=4",
    "target=torque_link,type=delay,value=2,start=0.6,duration=0.1",
    "target=state_link,type=delay,value=2,start=0.65,duration=0.1",
];

/// The settings every counted run shares: its own prefix, no real-time setup, and budgets and
/// silences that no noise of this machine reaches.
fn loop_settings(mode: Mode, wait: Wait, duration: f64, name: &str) -> Settings {
    let second = Duration::from_secs(1);
    Settings {
        config: SimConfig { duration, ..SimConfig::default() },
        transport: TransportSettings {
            prefix: Some(format!("attitude-rt-test/{}/{name}", std::process::id())),
            wait,
            // Given, so that the controller does not calibrate it.
            hybrid_margin: Some(Duration::from_micros(100)),
            // The warm-up of the spins (the plant's margin, the controller's busy receive) is in
            // every cycle counted.
            warm_path: true,
            rt: RtChoice::Off,
            // Budgets no noise can miss: a miss runs the (allocating) peer check, which is not a
            // steady-state cycle.
            budget: Some(second),
            compute_budget: Some(second),
            wake_budget: Some(second),
            // This machine stalls for milliseconds now and then; the peer check that a silence
            // triggers reads iceoryx2's node list (allocating) and is not a steady-state cycle.
            silence_periods: 1000,
            lockstep_silence: second,
            ..TransportSettings::default()
        },
        plant_process: PlantProcessSettings { mode, spin_margin: Some(Duration::from_micros(100)), ..PlantProcessSettings::default() },
        ..Settings::default()
    }
}

fn check(mode: Mode, wait: Wait, duration: f64, name: &str, faulted: bool) {
    let mut settings = loop_settings(mode, wait, duration, name);
    for spec in FAULTS.iter().filter(|_| faulted) {
        settings.config.faults.push(parse_fault(spec).unwrap()).unwrap();
    }
    // The compute fault too: 20 µs more in every 100th step, far inside the budget.
    settings.controller_process =
        ControllerProcessSettings { busy_step: faulted.then_some(BusyStep { busy: Duration::from_micros(20), every: 100 }), ..Default::default() };
    let settings = settings;
    // The faulted runs are recorded too, on both sides: the cycles hand their records to the
    // writer's ring, which was reserved before them.
    let record = |side: &str| {
        faulted.then(|| {
            RecordTarget::new(std::env::temp_dir().join(format!("attitude-rt-test-{}-{name}-{side}.mcap", std::process::id())), Compression::Zstd)
        })
    };
    let outputs = Outputs {
        csv: Some(std::env::temp_dir().join(format!("attitude-rt-test-{}-{name}.csv", std::process::id()))),
        record: record("plant"),
        ..Outputs::default()
    };
    let controller_settings = settings.clone();
    let controller_outputs = Outputs { record: record("controller"), ..Outputs::default() };
    let controller = std::thread::spawn(move || {
        let mut controller = ControllerLoop::<attitude_closed_loop::ControllerSide>::new(&controller_settings, &controller_outputs).unwrap();
        let counts = counted(|| (controller.cycle().unwrap(), controller.published()));
        let report = controller.finish(None);
        assert_eq!(report.exit_cause, ExitCause::Completed);
        if let Some(target) = &controller_outputs.record {
            let recording = report.recording.expect("the controller's recording");
            assert_eq!((recording.dropped, recording.error), (0, None));
            assert_eq!(recording.written["/controller/torque"], report.counts.published);
            std::fs::remove_file(&target.path).unwrap();
        }
        counts
    });
    // A monitor beside the loops: their statistics threads ran while the cycles were counted.
    let stop_monitor = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let monitor = {
        let (prefix, stop) = (settings.prefix().to_string(), stop_monitor.clone());
        std::thread::spawn(move || {
            let subscriber = StatsSubscriber::<ipc::Service>::open("", &prefix).unwrap();
            let mut most = 0;
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                while let Some(s) = subscriber.try_receive().unwrap() {
                    if s.role == ROLE_PLANT {
                        most = most.max(s.cycles);
                    }
                }
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
            most
        })
    };
    let mut plant = PlantLoop::<attitude_closed_loop::PaperWorld>::new(&settings, &outputs).unwrap();
    // With faults in real time, one live fault is taken while the cycles are counted: half a
    // second into a run of 1.5 s of wall time, well after the 200 cycles of warm-up. (A lockstep
    // run is over before a request could land.)
    let live = (faulted && mode == Mode::Realtime).then(|| {
        let name = attitude_bridge::transport::fault_service_name(settings.prefix());
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(500));
            let spec = FaultSpecWire { target: 2, kind: 7, axes: 0b100, present: 1, value: 0.8, seed: 1, start: 0.0, duration: 0.1 };
            let asked = FaultRequest { version: FAULT_CONTROL_VERSION, op: FAULT_OP_ADD, spec };
            attitude_bridge::control::request::<ipc::Service, FaultRequest, FaultResponse>("", &name, asked, Duration::from_secs(2)).unwrap()
        })
    });
    let (plant_allocations, plant_sends) = counted(|| (plant.cycle().unwrap(), plant.published()));
    let live_taken = live.map(|l| l.join().unwrap().expect("the plant answered the live fault"));
    let report = plant.finish(None);
    assert_eq!(report.run.exit_cause, ExitCause::Completed);
    if let Some(target) = &outputs.record {
        let recording = report.recording.as_ref().expect("the plant's recording");
        assert_eq!((recording.dropped, &recording.error), (0, &None), "{name}");
        assert_eq!(recording.written["/plant/state"], report.transport.published, "{name}");
        // Every request, and every window's start and end: each window lies inside the run.
        assert_eq!(recording.written["/plant/fault"], report.transport.fault_requests + 2 * report.run.faults.len() as u64, "{name}");
        std::fs::remove_file(&target.path).unwrap();
    }
    if faulted {
        // The faults did act: 10 samples of `off`, the dropped torques, the refused garbage,
        // and the live fault was taken.
        let t = &report.transport;
        assert_eq!(t.states_withheld, 10, "{name}");
        assert!(t.torques_dropped > 0 && t.rejected.total() >= 1, "{name}: {t:?}");
        let live = u64::from(mode == Mode::Realtime);
        assert_eq!((t.fault_requests, t.fault_requests_refused), (live, 0), "{name}");
        assert_eq!(live_taken.map(|r| r.status), (live == 1).then_some(FAULT_STATUS_OK), "{name}");
        assert_eq!(report.run.faults.len() as u64, FAULTS.len() as u64 + live, "{name}");
    }
    stop_monitor.store(true, std::sync::atomic::Ordering::Relaxed);
    let seen = monitor.join().unwrap();
    assert!(seen > 500, "{name}: the plant's statistics reached the monitor only up to cycle {seen}");
    let _ = std::fs::remove_file(outputs.csv.as_ref().unwrap());
    let (controller_allocations, controller_sends) = controller.join().unwrap();
    assert_only_loans(name, mode, (plant_allocations, plant_sends), (controller_allocations, controller_sends));
}

/// The quadrotor's loops: its world, its wire and the flight stack, its CSV kept (real time)
/// or streamed (lockstep).
fn check_quadrotor(mode: Mode, wait: Wait, duration: f64, name: &str) {
    use attitude_closed_loop::quadrotor::{FlightControl, FlightSettings, Maneuver, QuadrotorWorld};
    let mut settings = loop_settings(mode, wait, duration, name);
    // The gusts and their integral, in the counted cycles.
    settings.flight = Some(FlightSettings { scenario: Maneuver::Gust, ..FlightSettings::default() });
    let csv = std::env::temp_dir().join(format!("attitude-rt-test-{}-{name}.csv", std::process::id()));
    let outputs = Outputs { csv: Some(csv.clone()), ..Outputs::default() };
    let controller_settings = settings.clone();
    let controller = std::thread::spawn(move || {
        let controller_outputs = Outputs::default();
        let mut controller = ControllerLoop::<FlightControl>::new(&controller_settings, &controller_outputs).unwrap();
        let counts = counted(|| (controller.cycle().unwrap(), controller.published()));
        assert_eq!(controller.finish(None).exit_cause, ExitCause::Completed);
        counts
    });
    let mut plant = PlantLoop::<QuadrotorWorld>::new(&settings, &outputs).unwrap();
    let (plant_allocations, plant_sends) = counted(|| (plant.cycle().unwrap(), plant.published()));
    let report = plant.finish(None);
    assert_eq!(report.run.exit_cause, ExitCause::Completed, "{name}");
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count() as u64;
    assert_eq!(rows, report.transport.published + 1, "{name}: one row per sample and the header");
    std::fs::remove_file(&csv).unwrap();
    let (controller_allocations, controller_sends) = controller.join().unwrap();
    assert_only_loans(name, mode, (plant_allocations, plant_sends), (controller_allocations, controller_sends));
}

#[test]
fn each_cycle_allocates_only_the_transport_loan() {
    // One test in this binary: the thread-local counters see only these loops.
    check(Mode::Lockstep, Wait::Poll, 2.0, "alloc-lockstep-poll", false);
    check(Mode::Lockstep, Wait::Event, 1.0, "alloc-lockstep-event", false);
    check(Mode::Realtime, Wait::Hybrid, 1.0, "alloc-realtime-hybrid", false);
    // With every fault type scheduled in the counted cycles and the run recorded, in both
    // pacings.
    check(Mode::Lockstep, Wait::Poll, 1.5, "alloc-lockstep-faults", true);
    check(Mode::Realtime, Wait::Hybrid, 1.5, "alloc-realtime-faults", true);
    // The quadrotor's loops, in both pacings.
    check_quadrotor(Mode::Lockstep, Wait::Poll, 2.0, "alloc-quadrotor-lockstep");
    check_quadrotor(Mode::Realtime, Wait::Hybrid, 1.0, "alloc-quadrotor-realtime");
}
