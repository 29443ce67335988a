//! The Python cascaded PID flight controller of examples/python (flight_controller.py), written
//! from docs/wire-format.md and docs/outside-controller.md alone, closes the loop with the
//! quadrotor plant process as docs/outside-controller.md gives the commands: it is named in the
//! report and passes `hover` and `position_step` in lockstep, and in real time at 1 kHz the
//! plant accounts for every late answer; and `report --faults --world quadrotor --python` flies
//! it through the 6-DOF fault matrix beside the laws.

mod common;

use common::python::{assert_served, examples, python};
use common::{assert_plant_counters, command, one_pair_at_a_time, read_json, unique_prefix, Scratch};
use std::process::Stdio;

/// The plant (`mode`, `scenario`, 10 s at 1 kHz) with the example flight controller; the
/// plant's report.
fn plant_with_python_flight(test: &str, mode: &str, scenario: &str) -> serde_json::Value {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new(test);
    let prefix = unique_prefix(test);
    let json = scratch.arg("plant.json");
    // The interpreter first: installing it on first use outlasts the plant's wait for a controller.
    let python = python();
    let plant = command(&[
        "plant",
        "--world",
        "quadrotor",
        "--scenario",
        scenario,
        "--prefix",
        &prefix,
        "--mode",
        mode,
        "--rt",
        "off",
        "--wait",
        "event",
        "--json",
        &json,
        "--quiet",
    ])
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let controller = std::process::Command::new(python).arg(examples().join("flight_controller.py")).args(["--prefix", &prefix]).output().unwrap();
    let plant = plant.wait_with_output().unwrap();
    assert_served(&controller, &plant, mode, 10_001);
    let report = read_json(&scratch.file("plant.json"));
    assert_plant_counters(&report);
    assert_eq!(
        (report["world"].as_str(), report["controller_identity"]["name"].as_str()),
        (Some("quadrotor"), Some("flight_controller.py")),
        "{report}"
    );
    assert_eq!(report["judged_law"], "cascaded_pid");
    report
}

#[test]
fn the_python_flight_controller_passes_hover_and_position_step_in_lockstep_and_in_real_time() {
    for scenario in ["hover", "position_step"] {
        let lockstep = plant_with_python_flight(&format!("python-flight-lockstep-{scenario}"), "lockstep", scenario);
        assert!(lockstep["tracking_pass"] == true, "{scenario}: {}", lockstep["tracking_verdict"]);
        // Every command applied was the controller's answer to its own state.
        assert_eq!((lockstep["torques_replaced"].as_u64(), lockstep["rejected"].as_u64()), (Some(0), Some(0)), "{scenario}");

        let realtime = plant_with_python_flight(&format!("python-flight-realtime-{scenario}"), "realtime", scenario);
        let t = &realtime["transport"];
        assert_eq!((t["published"].as_u64(), t["duplicate_answers"].as_u64()), (Some(10_001), Some(0)), "{t}");
        // Whether an answer is late is this VM's timing; what the plant did with it is not:
        // every late answer's command was replaced by the miss policy's, and none was refused.
        assert_eq!(realtime["torques_replaced"], t["late"], "{t}");
        assert_eq!(realtime["rejected"], 0, "{t}");
        // With every command fresh, the plant integrated exactly the lockstep run.
        if t["late"] == 0 {
            assert_eq!(realtime["position"], lockstep["position"], "{scenario}");
        }
        // A late answer makes the plant hold the last command for that period, at most
        // --miss-limit (3) in a row before an outage is declared; the same PID rides out every
        // command two periods late for 2 s (docs/fault-robustness-quadrotor.md). So without an
        // outage the verdict is the controller's, not this VM's timing.
        if t["outages"].as_array().unwrap().is_empty() {
            assert!(realtime["tracking_pass"] == true, "{scenario} in real time: {}", realtime["tracking_verdict"]);
        }
        eprintln!("{scenario} in real time: {} late; {}", t["late"], realtime["tracking_verdict"]);
    }
}

#[test]
fn the_python_flight_controller_flies_the_6_dof_fault_matrix_beside_the_laws() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("python_flight_faults");
    let python = python().to_str().unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_attitude-rt"))
        .current_dir(root)
        .args(["report", "--faults", "--world", "quadrotor", "--duration", "4", "--python", python, "--out", &scratch.arg("out")])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json = read_json(&scratch.file("out/fault-robustness-quadrotor.json"));
    let cases = json.as_array().unwrap();
    let python_rows: Vec<&serde_json::Value> = cases.iter().filter(|c| c["law"] == "python_pid").collect();
    // One row per fault of the matrix, beside the three laws' nine each.
    assert_eq!((cases.len(), python_rows.len()), (36, 9));
    // Judged by the same plant: the clean hover passes; a rotor off turns it over, named.
    assert!(python_rows[0]["fault"] == "none" && python_rows[0]["run"]["tracking_pass"] == true, "{}", python_rows[0]);
    let off = python_rows.iter().find(|c| c["fault"] == "rotor_off").unwrap();
    assert!(off["run"]["crashed"]["cause"].as_str().is_some_and(|s| s.starts_with("turned over")), "{off}");
    // It sends no diagnostics: the table says so instead of an estimate error of 0.
    let table = std::fs::read_to_string(scratch.file("out/fault-robustness-quadrotor.md")).unwrap();
    assert!(table.lines().filter(|l| l.contains("| python_pid |")).all(|l| l.contains("— (no diagnostics)")), "{table}");
}
