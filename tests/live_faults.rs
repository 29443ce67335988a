//! `attitude-rt fault` against a running real-time plant at 1 kHz: a live fault takes effect at
//! the sample the plant answers with, shows in the monitor, `--clear` ends it at the sample it
//! answers with, a malformed spec changes nothing, the report judges the window the plant
//! said, and the run's recording holds the requests and the window and replays identical; a
//! quadrotor plant takes one on its pose and refuses one on the actuator it does not have.

mod common;

use attitude_bridge::transport::fault_service_name;
use attitude_rt::recording::msgs::{fault_op, FaultMsg};
use attitude_rt::recording::read::Recorded;
use attitude_rt::recording::Channel;
use attitude_wire::fault_control::{FaultRequest, FaultResponse, FaultSpecWire, FAULT_CONTROL_VERSION, FAULT_OP_ADD, FAULT_STATUS_REFUSED};
use common::{attitude_rt, command, one_pair_at_a_time, read_json, stderr, stdout, unique_prefix, Scratch};
use iceoryx2::prelude::ipc;
use std::time::{Duration, Instant};

/// The sample number of a `fault` reply line (`… sample K …`).
fn sample_of(reply: &str) -> u64 {
    let words: Vec<&str> = reply.split_whitespace().collect();
    let at = words.iter().position(|w| *w == "sample").unwrap_or_else(|| panic!("no sample in {reply}"));
    words[at + 1].trim_end_matches([':', ',']).parse().unwrap()
}

/// Starts `run` in real time on `prefix` with `args`, its report and recording in `scratch`,
/// and waits until its plant serves the fault service (the run starts its children first):
/// until then `fault --list` finds no plant (exit code 4); any other answer, or 20 s of it,
/// stops the run and fails the test.
fn start_live_run(scratch: &Scratch, prefix: &str, args: &[&str]) -> std::process::Child {
    let (json, record) = (scratch.arg("plant.json"), scratch.arg("run.mcap"));
    let common = ["run", "--mode", "realtime", "--wait", "hybrid", "--rt", "off", "--prefix", prefix, "--json", &json, "--record", &record];
    let mut run = command(&[&common[..], args].concat()).spawn().unwrap();
    let started = Instant::now();
    loop {
        let list = attitude_rt(&["fault", "--prefix", prefix, "--list"]);
        if list.status.success() {
            return run;
        }
        let why = match list.status.code() {
            Some(4) if started.elapsed() < Duration::from_secs(20) => continue,
            Some(4) => format!("the plant never served {prefix}/faults"),
            code => format!("fault --list exited {code:?}: {}", stderr(&list)),
        };
        // Stopped, not left running, before the test fails.
        let _ = run.kill();
        let _ = run.wait();
        panic!("{why}");
    }
}

#[test]
fn a_live_fault_takes_effect_at_the_sample_the_plant_says_and_clear_ends_it() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("live_faults");
    let prefix = unique_prefix("live-faults");
    let run = start_live_run(&scratch, &prefix, &["--rate", "1000", "--duration", "8"]);
    let add = attitude_rt(&["fault", "--prefix", &prefix, "target=actuator,type=effectiveness,value=0.5,axes=roll"]);
    assert!(add.status.success(), "{}", stderr(&add));
    let first = sample_of(&stdout(&add));
    // A malformed spec is refused before it is sent: nothing changes in the plant.
    let bad = attitude_rt(&["fault", "--prefix", &prefix, "target=rate,type=bais"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(stderr(&bad).contains("unknown variant `bais`") && stderr(&bad).contains("`target=rate,type=bais`"), "{}", stderr(&bad));
    // One the plant itself refuses (a NaN the command line would not let through).
    let nan = FaultSpecWire { target: 1, kind: 0, axes: 1, present: 1, value: f64::NAN, seed: 1, start: 0.0, duration: 1.0 };
    let asked = FaultRequest { version: FAULT_CONTROL_VERSION, op: FAULT_OP_ADD, spec: nan };
    let refused: FaultResponse =
        attitude_bridge::control::request::<ipc::Service, _, _>("", &fault_service_name(&prefix), asked, Duration::from_secs(2))
            .unwrap()
            .expect("the plant answers");
    assert_eq!((refused.status, refused.message()), (FAULT_STATUS_REFUSED, "value must be finite".to_string()));
    let list = attitude_rt(&["fault", "--prefix", &prefix, "--list"]);
    let listed = stdout(&list);
    assert_eq!(listed.lines().filter(|l| l.starts_with("fault ")).count(), 1, "{listed}");
    assert!(listed.contains("target=actuator,type=effectiveness,value=0.5,axes=roll"), "{listed}");
    // The monitor shows it as active (it asks the plant once a second).
    let monitor = attitude_rt(&["monitor", "--plain", "--prefix", &prefix, "--seconds", "2.5"]);
    let shown = stdout(&monitor);
    assert!(
        shown.lines().any(|l| l.contains("faults_active=1") && l.contains("active_fault=\"target=actuator,type=effectiveness,value=0.5,axes=roll,")),
        "{shown}"
    );
    let clear = attitude_rt(&["fault", "--prefix", &prefix, "--clear"]);
    assert!(clear.status.success(), "{}", stderr(&clear));
    let end = sample_of(&stdout(&clear));
    assert!(end > first, "{first}..{end}");
    let out = run.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let report = read_json(&scratch.file("plant.json"));
    let t = &report["transport"];
    // Five requests were answered (the first list that found the plant, add, the NaN, list,
    // clear; a list that gave up just as the plant appeared may be answered too), one refused.
    assert!(t["fault_requests"].as_u64().unwrap() >= 5, "{t}");
    assert_eq!(t["fault_requests_refused"], 1, "{t}");
    let judged = &report["faults"][0];
    assert_eq!(judged["during"]["samples"].as_u64(), Some(end - first), "{judged}");
    let start = judged["fault"]["start"].as_f64().unwrap();
    let duration = judged["fault"]["duration"].as_f64().unwrap();
    assert!((start - first as f64 * 1e-3).abs() < 1e-9 && (duration - (end - first) as f64 * 1e-3).abs() < 1e-9, "{judged}");
    assert_eq!(report["faults"].as_array().unwrap().len(), 1);
    // The recording holds every request the plant answered and the window's two edges at the
    // samples the plant answered with; taking the requests where the plant took them, the run
    // replays identical.
    let recorded = Recorded::open(&scratch.file("run.mcap")).unwrap();
    let faults: Vec<FaultMsg> = recorded.decode(Channel::PlantFault).unwrap();
    assert_eq!(faults.iter().filter(|f| f.is_request()).count() as u64, t["fault_requests"].as_u64().unwrap());
    let edges: Vec<(u32, u64)> = faults.iter().filter(|f| !f.is_request()).map(|f| (f.op, f.at_sample)).collect();
    assert_eq!(edges, vec![(fault_op::STARTED, first), (fault_op::ENDED, end)]);
    let replay = attitude_rt(&["replay", scratch.arg("run.mcap").as_str()]);
    assert!(replay.status.success(), "{}{}", stdout(&replay), stderr(&replay));
}

#[test]
fn a_quadrotor_plant_takes_a_live_fault_on_its_pose_refuses_one_on_its_actuator_and_the_monitor_shows_it() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("live_faults_quadrotor");
    let prefix = unique_prefix("live-faults-quad");
    let run = start_live_run(&scratch, &prefix, &["--world", "quadrotor", "--scenario", "hover", "--duration", "6"]);
    // Its rotors are not the paper's actuator: the plant refuses, with the reason.
    let actuator = attitude_rt(&["fault", "--prefix", &prefix, "target=actuator,type=effectiveness,value=0.5,axes=roll"]);
    assert!(actuator.status.code() == Some(2) && stderr(&actuator).contains("target actuator is the paper world's"), "{}", stderr(&actuator));
    let add = attitude_rt(&["fault", "--prefix", &prefix, "target=rate,type=bias,value=0.2,axes=roll"]);
    assert!(add.status.success(), "{}", stderr(&add));
    let first = sample_of(&stdout(&add));
    // The monitor shows the quadrotor plant, its truth's attitude and the fault as active.
    let monitor = attitude_rt(&["monitor", "--plain", "--prefix", &prefix, "--seconds", "2.5"]);
    let shown = stdout(&monitor);
    assert!(
        shown.lines().any(|l| l.contains("faults_active=1") && l.contains("active_fault=\"target=rate,type=bias,value=0.2,axes=roll,")),
        "{shown}"
    );
    let clear = attitude_rt(&["fault", "--prefix", &prefix, "--clear"]);
    assert!(clear.status.success(), "{}", stderr(&clear));
    let end = sample_of(&stdout(&clear));
    let out = run.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let report = read_json(&scratch.file("plant.json"));
    assert_eq!(report["transport"]["fault_requests_refused"], 1, "{}", report["transport"]);
    let judged = &report["faults"][0];
    assert_eq!(judged["during"]["samples"].as_u64(), Some(end - first), "{judged}");
    assert!(judged["during"]["max_position_error"].is_array(), "{judged}");
    let replay = attitude_rt(&["replay", scratch.arg("run.mcap").as_str()]);
    assert!(replay.status.success(), "{}{}", stdout(&replay), stderr(&replay));
}

#[test]
fn without_a_plant_the_fault_command_says_so() {
    let out = attitude_rt(&["fault", "--prefix", &unique_prefix("no-plant"), "--list"]);
    assert_eq!(out.status.code(), Some(4), "{}", stderr(&out));
    assert!(stderr(&out).contains("no plant answered"), "{}", stderr(&out));
}
