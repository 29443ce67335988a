//! Every miss is charged to whoever caused it: an injected overrun of the control step to the
//! software, a competing real-time thread on the controller's CPU to preemption; the classes
//! add up to the misses, and the miss journal lists each with its evidence.

mod common;

use attitude_bridge::rt::{apply, RtRequest};
use common::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A real-time run at 1 kHz with both sides pinned (plant on CPU 0, controller on CPU 1),
/// writing both reports and the merged miss journal into `scratch`.
fn realtime_run(scratch: &Scratch, test: &str, seconds: &str) -> std::process::Command {
    command(&[
        "run",
        "--mode",
        "realtime",
        "--rate",
        "1000",
        "--duration",
        seconds,
        "--wait",
        "hybrid",
        "--cpu",
        "0,1",
        "--prefix",
        &unique_prefix(test),
        "--json",
        &scratch.arg("plant.json"),
        "--controller-json",
        &scratch.arg("controller.json"),
        "--miss-log",
        &scratch.arg("misses.csv"),
    ])
}

/// The journal's lines as (process, kind, class, cpu µs).
fn journal(scratch: &Scratch) -> Vec<(String, String, String, f64)> {
    miss_journal(&scratch.file("misses.csv")).into_iter().map(|f| (f[2].clone(), f[3].clone(), f[4].clone(), f[8].parse().unwrap())).collect()
}

fn class(report: &serde_json::Value, name: &str) -> u64 {
    report["verdict"]["classes"][name].as_u64().unwrap()
}

#[test]
fn an_injected_overrun_of_the_step_is_the_softwares_own() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("own_overrun");
    // 300 µs of busy work in every 50th step against a compute budget of 100 µs.
    let out = realtime_run(&scratch, "own_overrun", "2").args(["--busy-step", "300/50"]).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let controller = read_json(&scratch.file("controller.json"));
    assert_controller_counters(&controller);
    assert_plant_counters(&read_json(&scratch.file("plant.json")));
    let own = class(&controller, "own_overrun");
    // Counted where the controller injected it: superseded and rejected states are received
    // without a step, so the number of injected steps is the controller's to say.
    // Every step ends in diagnostics or a refusal (the counters' identity), and every 50th
    // step is injected.
    let injected = controller["injected_busy_steps"].as_u64().unwrap();
    let steps = controller["diagnostics_published"].as_u64().unwrap() + controller["step_refused"].as_u64().unwrap();
    assert!(injected == steps / 50 && injected > 0, "{injected} injected steps in {steps} steps, one in 50");
    // Each injected step is a compute miss: its 300 µs of wall time exceed the 100 µs budget
    // whatever the machine does. Whether it is the software's own is decided by its replay's
    // on-CPU time, which the journal gives: over the budget it is `compute_overrun` and own,
    // else `compute_preempted` (the machine took the CPU during the step or its replay).
    let missing: Vec<_> = controller["realtime"]["settings"].as_array().unwrap().iter().filter(|s| s["in_force"] == false).collect();
    assert!(missing.is_empty(), "precondition missing: the controller's real-time settings (the tests run as root): {missing:?}");
    let compute: Vec<_> = journal(&scratch).into_iter().filter(|(p, k, _, _)| p == "controller" && k.starts_with("compute_")).collect();
    assert!(compute.len() as u64 >= injected, "{} compute misses, {injected} steps injected", compute.len());
    for (_, kind, class, cpu) in &compute {
        let over = *cpu > 100.0;
        assert_eq!((kind == "compute_overrun", class == "own_overrun"), (over, over), "{kind} charged {class} with {cpu} µs on the CPU");
    }
    // Under SCHED_FIFO on its own CPU nothing of normal priority takes that CPU from the
    // replay's 300 µs of busy work: at least one of the injected steps is charged as own.
    assert!(own > 0, "none of {injected} injected steps was charged as own: {}", controller["verdict"]);
    assert_eq!(controller["verdict"]["software_pass"], false);
    let last = stdout(&out).lines().last().unwrap().to_string();
    assert!(last.contains(&format!("software FAIL ({own} own overruns)")), "{last}");
    // Each is in the journal with the on-CPU time that proves it.
    let overruns: Vec<_> = journal(&scratch).into_iter().filter(|(_, _, c, _)| c == "own_overrun").collect();
    assert_eq!(overruns.len() as u64, own);
    assert!(overruns.iter().all(|(p, k, _, cpu)| p == "controller" && k == "compute_overrun" && *cpu > 100.0), "{overruns:?}");
}

#[test]
fn a_higher_priority_fifo_thread_on_the_controllers_cpu_is_a_preemption() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("preempted");
    let run = realtime_run(&scratch, "preempted", "3").stdout(std::process::Stdio::piped()).spawn().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    // A SCHED_FIFO 90 thread (above the loops' 80) pinned on the controller's CPU takes it for
    // 3 ms every 100 ms.
    let hog = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            let rt = apply(&RtRequest { cpu: Some(1), fifo_priority: Some(90), ..RtRequest::default() });
            if rt.settings.iter().any(|s| !s.in_force) {
                return Some(rt.summary());
            }
            std::thread::sleep(Duration::from_millis(500));
            while !stop.load(Ordering::Relaxed) {
                let until = Instant::now() + Duration::from_millis(3);
                while Instant::now() < until {}
                std::thread::sleep(Duration::from_millis(100));
            }
            None
        })
    };
    let out = run.wait_with_output().unwrap();
    stop.store(true, Ordering::Relaxed);
    if let Some(why) = hog.join().unwrap() {
        panic!("precondition missing: a SCHED_FIFO 90 thread pinned to CPU 1 (the tests run as root on two CPUs): {why}");
    }
    assert!(out.status.success(), "{}", stderr(&out));
    let controller = read_json(&scratch.file("controller.json"));
    let plant = read_json(&scratch.file("plant.json"));
    assert_controller_counters(&controller);
    assert_plant_counters(&plant);
    let missing: Vec<_> = controller["realtime"]["settings"].as_array().unwrap().iter().filter(|s| s["in_force"] == false).collect();
    assert!(missing.is_empty(), "precondition missing: the controller's real-time settings (the tests run as root): {missing:?}");
    // About 25 bursts: each takes the CPU from the controller for 3 ms, several periods.
    let preempted = class(&controller, "preempted");
    assert!(preempted >= 10, "controller preempted {preempted} times: {}", controller["verdict"]);
    // The hog takes the CPU, not CPU time of the controller's thread: a step it interrupts
    // replays under the budget and is no own overrun. Time the host steals counts as the
    // thread's own CPU time, so an own overrun can still come of a stolen stretch: each one
    // must carry the on-CPU evidence, and the software verdict follows the count.
    let own = class(&controller, "own_overrun");
    let overruns: Vec<_> = journal(&scratch).into_iter().filter(|(p, _, c, _)| p == "controller" && c == "own_overrun").collect();
    assert_eq!(overruns.len() as u64, own);
    assert!(overruns.iter().all(|(_, k, _, cpu)| k == "compute_overrun" && *cpu > 100.0), "{overruns:?}");
    assert_eq!(controller["verdict"]["software_pass"], own == 0);
    // The plant, on another CPU, was not preempted: what it missed was the controller's.
    assert!(class(&plant, "peer_late") > 0, "{}", plant["verdict"]);
    println!("controller: {}\nplant: {}", controller["verdict"]["line"], plant["verdict"]["line"]);
    let preemptions = journal(&scratch).into_iter().filter(|(p, _, c, _)| p == "controller" && c == "preempted").count();
    assert!(preemptions > 0);
}
