//! Deadline misses: the miss policies, driven by a controller that withholds chosen answers,
//! the budget verdict, and the histogram log.

mod common;

use attitude_bridge::clock::monotonic_ns;
use attitude_bridge::transport::{ControllerEndpoint, WakeUps};
use attitude_controller::{AttitudeController, ControllerConfig};
use attitude_rt::codec::control_input;
use attitude_wire::header::{CommandWire, StateWire};
use attitude_wire::samples::{TorqueSample, TORQUE_STATUS_OK};
use common::{
    assert_controller_counters, assert_plant_counters, attitude_rt, command, csv_column, miss_count, miss_journal, one_pair_at_a_time, read_json,
    stderr, unique_prefix, Scratch,
};
use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};
use iceoryx2::prelude::*;
use std::time::{Duration, Instant};

/// States whose answer the fake controller withholds.
const WITHHELD: std::ops::RangeInclusive<u64> = 100..=104;

/// A controller in this process that answers every state with the real control law except the
/// withheld ones, until the plant's last state or two seconds of silence.
fn withholding_controller(prefix: String) -> std::thread::JoinHandle<u64> {
    std::thread::spawn(move || {
        let mut endpoint = ControllerEndpoint::<ipc::Service>::open(&prefix, WakeUps::Ignore).unwrap();
        let mut controller = AttitudeController::new(ControllerConfig::default()).unwrap();
        let mut answered = 0;
        let mut last_heard = Instant::now();
        while last_heard.elapsed() < Duration::from_secs(2) {
            let Some(state) = endpoint.try_receive().unwrap() else {
                std::hint::spin_loop();
                continue;
            };
            last_heard = Instant::now();
            let output = controller.step(1e-3, &control_input(&state)).unwrap();
            if !WITHHELD.contains(&state.seq) {
                endpoint.send(&TorqueSample::answer(&state, monotonic_ns(), TORQUE_STATUS_OK, output.torque)).unwrap();
                answered += 1;
            }
            if state.is_last() {
                break;
            }
        }
        answered
    })
}

/// Runs the plant process in real-time mode against the withholding controller. The budget is
/// so long (300 ms) that only the withheld answers can miss it on any machine.
fn plant_against_withholding(policy: &str, scratch: &Scratch) -> std::process::Output {
    let prefix = unique_prefix(&format!("miss-{policy}"));
    let controller = withholding_controller(prefix.clone());
    let out = attitude_rt(&[
        "plant",
        "--mode",
        "realtime",
        "--rt",
        "off",
        "--prefix",
        &prefix,
        "--duration",
        "0.3",
        "--budget-us",
        "300000",
        "--on-miss",
        policy,
        "--miss-limit",
        "3",
        "--csv",
        &scratch.arg("plant.csv"),
        "--json",
        &scratch.arg("plant.json"),
        "--quiet",
    ]);
    controller.join().unwrap();
    out
}

/// The roll torque column of the plant's CSV, one value per sample.
fn roll_torque(scratch: &Scratch) -> Vec<f64> {
    csv_column(&scratch.file("plant.csv"), "roll_U").into_iter().map(|(_, u)| u).collect()
}

#[test]
fn hold_holds_the_last_torque_up_to_the_limit_then_applies_zero() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("miss_hold");
    let out = plant_against_withholding("hold", &scratch);
    assert!(out.status.success(), "{}", stderr(&out));
    let u = roll_torque(&scratch);
    assert_eq!(u.len(), 301);
    assert!(u[99] != 0.0);
    assert_eq!(&u[100..103], &[u[99]; 3], "held for 3 misses");
    assert_eq!(&u[103..105], &[0.0; 2], "zero after the limit");
    assert!(u[105] != 0.0 && u[105] != u[99], "fresh torque again");
    let report = read_json(&scratch.file("plant.json"));
    assert_plant_counters(&report);
    let t = &report["transport"];
    assert_eq!((t["late"].as_u64(), t["held"].as_u64(), t["zeroed"].as_u64()), (Some(5), Some(3), Some(2)));
    assert_eq!(t["worst_consecutive_misses"], 5);
    assert_eq!(miss_count(&report, "torque_late"), 5);
    assert_eq!(report["verdict"]["pass"], false);
}

#[test]
fn safe_applies_zero_torque_at_once() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("miss_safe");
    let out = plant_against_withholding("safe", &scratch);
    assert!(out.status.success(), "{}", stderr(&out));
    let u = roll_torque(&scratch);
    assert_eq!(&u[100..105], &[0.0; 5]);
    assert!(u[99] != 0.0 && u[105] != 0.0);
    let report = read_json(&scratch.file("plant.json"));
    assert_plant_counters(&report);
    let t = &report["transport"];
    assert_eq!((t["late"].as_u64(), t["held"].as_u64(), t["zeroed"].as_u64()), (Some(5), Some(0), Some(5)));
}

#[test]
fn abort_stops_the_run_at_the_limit_with_a_clear_error() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("miss_abort");
    let out = plant_against_withholding("abort", &scratch);
    assert_eq!(out.status.code(), Some(7), "the code of an abort");
    let message = stderr(&out);
    let reason = "aborted by the miss policy: 3 consecutive torques missing or rejected at seq 102";
    assert!(message.contains(reason), "{message}");
    // Nothing of the cycles that ran is lost: report, CSV and reason are written.
    let report = read_json(&scratch.file("plant.json"));
    assert_plant_counters(&report);
    assert_eq!(report["exit_cause"], "aborted");
    assert_eq!(report["exit_reason"], reason);
    assert_eq!(report["samples"], 102);
    assert_eq!(roll_torque(&scratch).len(), 102);
}

#[test]
fn a_missed_compute_budget_fails_the_verdict_and_the_exit_code() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("verdict");
    // No control step fits in a budget of 0 µs.
    let out = attitude_rt(&[
        "run",
        "--duration",
        "0.2",
        "--rt",
        "off",
        "--prefix",
        &unique_prefix("verdict"),
        "--compute-budget-us",
        "0",
        "--fail-on-miss",
        "--controller-json",
        &scratch.arg("controller.json"),
    ]);
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    let report = String::from_utf8(out.stdout).unwrap();
    let last = report.lines().last().unwrap();
    // A step over a budget of 0 on the CPU is the software's own miss.
    assert!(last.starts_with("budget no round-trip deadline (lockstep), compute 0 µs: software FAIL (201 own overruns)"), "{last}");
    let controller = read_json(&scratch.file("controller.json"));
    assert_controller_counters(&controller);
    assert_eq!(controller["verdict"]["pass"], false);
    assert_eq!(miss_count(&controller, "compute_overrun"), 201);
    assert!(controller["verdict"]["misses"].as_u64().unwrap() >= 201);

    // Lockstep has no wall-clock deadline: however long a round trip takes, the plant judges
    // nothing (the default round-trip budget is not applied).
    let out = attitude_rt(&[
        "run",
        "--duration",
        "0.2",
        "--rt",
        "off",
        "--prefix",
        &unique_prefix("verdict-ok"),
        "--fail-on-miss",
        "--compute-budget-us",
        "1000000",
        "--json",
        &scratch.arg("plant.json"),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    let last = text.lines().last().unwrap().to_string();
    assert!(last.contains(": software PASS (0 own overruns); platform: 0 misses"), "{last}");
    assert!(text.contains("plant budget: no deadline in lockstep"), "{text}");
    let plant = read_json(&scratch.file("plant.json"));
    assert_eq!((plant["verdict"]["deadline"].as_bool(), plant["verdict"]["misses"].as_u64()), (Some(false), Some(0)));
    assert_eq!(miss_count(&plant, "torque_late"), 0);
}

#[test]
fn histograms_reach_the_json_and_an_interval_log_the_hdr_tools_read() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("hdr");
    let mut run = command(&[
        "run",
        "--mode",
        "realtime",
        "--wait",
        "hybrid",
        "--duration",
        "0.3",
        "--rt",
        "off",
        "--prefix",
        &unique_prefix("hdr"),
        "--hdr-log",
        &scratch.arg("plant.hlog"),
        "--controller-hdr-log",
        &scratch.arg("controller.hlog"),
        "--json",
        &scratch.arg("plant.json"),
        "--controller-json",
        &scratch.arg("controller.json"),
    ]);
    let out = run.output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    for (file, tags) in [
        ("plant.hlog", vec!["round_trip", "torque_one_way", "wake_up_error", "period_jitter"]),
        ("controller.hlog", vec!["compute", "state_one_way", "before_step", "after_step"]),
    ] {
        let log = std::fs::read(scratch.file(file)).unwrap();
        let found: Vec<String> = IntervalLogIterator::new(&log)
            .filter_map(|e| match e.unwrap() {
                LogEntry::Interval(h) => {
                    assert!(h.max() > 0.0, "{file}: empty interval");
                    h.tag().map(|t| t.as_str().to_string())
                }
                _ => None,
            })
            .collect();
        assert_eq!(found, tags, "{file}");
    }
    let plant = read_json(&scratch.file("plant.json"));
    assert_plant_counters(&plant);
    let round_trip = &plant["latency"][0];
    assert_eq!(round_trip["name"], "round_trip");
    for key in ["p50_ns", "p90_ns", "p99_ns", "p99_9_ns", "p99_99_ns", "max_ns"] {
        assert!(round_trip[key].as_u64().unwrap() > 0, "{key}");
    }
    assert!(round_trip["p50_ns"].as_u64() <= round_trip["max_ns"].as_u64());
    let controller = read_json(&scratch.file("controller.json"));
    assert_controller_counters(&controller);
    assert_eq!(controller["latency"][0]["name"], "compute");
    assert!(controller["cpu_percent"].as_f64().unwrap() > 0.0);
}

#[test]
fn a_plant_that_blocks_for_answers_keeps_its_schedule_while_the_controller_is_silent() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("silent_event");
    let prefix = unique_prefix("silent-event");
    // A controller that is there but never answers (its process alive, its loop stalled).
    let silent = {
        let prefix = prefix.clone();
        std::thread::spawn(move || {
            let endpoint = ControllerEndpoint::<ipc::Service>::open(&prefix, WakeUps::Ignore).unwrap();
            let started = Instant::now();
            while started.elapsed() < Duration::from_secs(4) {
                match endpoint.try_receive().unwrap() {
                    Some(state) if state.is_last() => break,
                    _ => std::thread::sleep(Duration::from_millis(1)),
                }
            }
        })
    };
    // Blocking on the listener for each answer, at 1 kHz with a 500 µs budget: every cycle's
    // wait must end at its budget. A socket timeout (in scheduler ticks) made each one last
    // 4-8 ms, and the plant fell behind by several periods per cycle.
    let out = attitude_rt(&[
        "plant",
        "--mode",
        "realtime",
        "--prefix",
        &prefix,
        "--wait",
        "event",
        "--duration",
        "1",
        "--json",
        &scratch.arg("plant.json"),
        "--miss-log",
        &scratch.arg("misses.csv"),
        "--quiet",
    ]);
    silent.join().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let report = read_json(&scratch.file("plant.json"));
    assert_plant_counters(&report);
    assert_eq!(report["transport"]["late"], 1001, "no answer came: {}", report["transport"]);
    // The journal has one line per cycle that woke past a deadline, with how many it skipped.
    let skips: Vec<u64> =
        miss_journal(&scratch.file("misses.csv")).into_iter().filter(|f| f[3] == "deadline_skipped").map(|f| f[5].parse().unwrap()).collect();
    assert_eq!(skips.iter().sum::<u64>(), miss_count(&report, "deadline_skipped"), "the journal and the count disagree");
    // Waits that last scheduler ticks (4-8 ms) skip deadlines in every cycle (6 999 in 1001
    // cycles, measured). Waits that end at their budget skip none of their own: a cycle skips
    // only when the machine stalls the plant past its deadline, and one stall is one cycle's
    // skip however long it lasts (a CI run here skipped 1257 periods in 1001 cycles, so the
    // periods are no measure). So what decides is how many cycles skipped, as the plant journaled them: every one for
    // the tick-bound wait, far fewer than half for the budget-bound one.
    assert!(skips.len() < 1001 / 2, "{} of 1001 cycles skipped deadlines ({} periods)", skips.len(), skips.iter().sum::<u64>());
}
