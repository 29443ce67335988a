//! `attitude-rt report` writes every file, and its table carries the numbers `sim` reports.

mod common;

use common::{attitude_rt, one_pair_at_a_time, read_json, stderr, Scratch};

#[test]
fn report_writes_every_file_and_its_table_matches_sim() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("report");
    let out = scratch.file("report");
    let run = attitude_rt(&["report", "--out", out.to_str().unwrap(), "--duration", "1", "--rt-duration", "0.5"]);
    assert!(run.status.success(), "{}", stderr(&run));
    for file in [
        "table3.md",
        "fig3_roll_tracking.png",
        "fig4_pitch_tracking.png",
        "fig5_yaw_tracking.png",
        "fig6_disturbance_estimate.png",
        "fig7_roll_input.png",
        "fig8_adaptive_gains.png",
        "realtime_latency.png",
        "realtime_misses.md",
        "realtime_misses.csv",
        "realtime_misses.png",
    ] {
        let bytes = std::fs::read(out.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        if file.ends_with(".png") {
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{file} is not a PNG");
            assert!(bytes.len() > 10_000, "{file} looks empty");
        }
    }
    let table = std::fs::read_to_string(out.join("table3.md")).unwrap();
    assert!(table.contains("The paper's Table 3") && table.contains("Reading:"));
    for (law, scenario) in [("pbntsmc", "chirp_b"), ("bsmc", "nominal")] {
        let sim = attitude_rt(&["sim", "--controller", law, "--scenario", scenario, "--duration", "1", "--json", &scratch.arg("sim.json")]);
        assert!(sim.status.success());
        let axes = read_json(&scratch.file("sim.json"))["axes"].clone();
        let row: Vec<&str> = table
            .lines()
            .find(|l| l.starts_with(&format!("| {law} | {scenario} |")))
            .unwrap_or_else(|| panic!("no row for {law} {scenario}"))
            .split('|')
            .map(str::trim)
            .collect();
        let f = |v: &serde_json::Value| format!("{:.4e}", v.as_f64().unwrap());
        assert_eq!(row[3], f(&axes["roll"]["rmse_lambda1"]), "{law} {scenario} roll RMSE");
        assert_eq!(row[4], f(&axes["pitch"]["rmse_lambda1"]));
        assert_eq!(row[5], f(&axes["yaw"]["rmse_lambda1"]));
        assert_eq!(row[6], f(&axes["roll"]["effort"]));
        assert_eq!(row[7], f(&axes["roll"]["tv"]));
        assert_eq!(row[11], f(&axes["roll"]["do_rmse"]));
    }
}

#[test]
fn the_fault_report_runs_every_law_through_every_fault_and_its_table_matches_sim() {
    let scratch = Scratch::new("fault_report");
    let out = scratch.file("faults");
    let run = attitude_rt(&["report", "--faults", "--out", out.to_str().unwrap(), "--duration", "6"]);
    assert!(run.status.success(), "{}", stderr(&run));
    let faults = ["none", "roll_rate_bias", "rate_noise", "stuck_roll_angle", "roll_effectiveness", "state_drop", "torque_delay", "state_delay"];
    // A figure per fault; the baseline is in each, beside the fault, not a figure of its own.
    for name in &faults[1..] {
        let bytes = std::fs::read(out.join(format!("fault_{name}.png"))).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{name}");
    }
    assert!(!out.join("fault_none.png").exists());
    let cases = read_json(&out.join("faults.json"));
    assert_eq!(cases.as_array().unwrap().len(), faults.len() * 3, "every law under every fault");
    let table = std::fs::read_to_string(out.join("faults.md")).unwrap();
    assert_eq!(table.lines().filter(|l| l.contains("| pbntsmc |") || l.contains("| bntsmc |") || l.contains("| bsmc |")).count(), faults.len() * 3);
    // A row is what `sim` judges of the same fault.
    let spec = "target=rate,type=bias,value=0.05,axes=roll,start=3,duration=2";
    let sim = attitude_rt(&["sim", "--controller", "bsmc", "--duration", "6", "--fault", spec, "--json", &scratch.arg("sim.json")]);
    assert!(sim.status.success(), "{}", stderr(&sim));
    let judged = &read_json(&scratch.file("sim.json"))["faults"][0];
    let row: Vec<&str> =
        table.lines().find(|l| l.starts_with("| roll-rate bias") && l.contains("| bsmc |")).unwrap().split('|').map(str::trim).collect();
    assert_eq!(row[3], format!("{:.3e}", judged["during"]["max_abs_lambda1"][0].as_f64().unwrap()));
    assert_eq!(row[4], format!("{:.3e}", judged["after"]["max_abs_lambda1"][0].as_f64().unwrap()));
    let case = cases.as_array().unwrap().iter().find(|c| c["fault"] == "roll_rate_bias" && c["law"] == "bsmc").unwrap();
    assert_eq!(&case["judgement"], judged);
}
