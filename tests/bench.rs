//! `attitude-rt bench`: the bare iceoryx2 rows beside our endpoint's and our full real-time loop,
//! in one table and JSON.

mod common;

use common::{attitude_rt, one_pair_at_a_time, read_json, stderr, stdout, Scratch};
use serde_json::Value;
use std::process::Output;

/// `bench` with `args`, 500 timed round trips after 10 untimed, its JSON in `scratch`: the
/// run's output and its JSON, once it succeeded.
fn bench(scratch: &Scratch, args: &[&str]) -> (Output, Value) {
    let json = scratch.arg("bench.json");
    let mut all = vec!["bench", "--round-trips", "500", "--warm-up", "10", "--json", &json];
    all.extend(args);
    let out = attitude_rt(&all);
    assert!(out.status.success(), "{}", stderr(&out));
    let report = read_json(&scratch.file("bench.json"));
    (out, report)
}

#[test]
fn bench_measures_bare_iceoryx2_beside_our_endpoint() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("bench_bare");
    let (out, report) = bench(
        &scratch,
        &["--transports", "iceoryx2-bare,iceoryx2-poll", "--placement", "unpinned", "--lockstep-duration", "0", "--realtime-duration", "0"],
    );
    let rows = report["rows"].as_array().unwrap();
    let names: Vec<&str> = rows.iter().map(|r| r["transport"].as_str().unwrap()).collect();
    assert_eq!(names, ["iceoryx2_bare", "iceoryx2_poll"]);
    for row in rows {
        let rt = &row["measured"]["round_trip"];
        assert_eq!(rt["count"], 500, "{row}");
        assert!(rt["p50_ns"].as_u64().unwrap() > 0 && rt["p50_ns"].as_u64() <= rt["p99_99_ns"].as_u64(), "{row}");
    }
    let table = stdout(&out);
    assert!(table.contains("| iceoryx2-bare | unpinned |"), "{table}");
    assert!(table.contains("Our endpoint (iceoryx2-poll) over bare iceoryx2, unpinned: p50 "), "{table}");
}

#[test]
fn bench_puts_the_full_real_time_loop_beside_the_paced_floor_of_the_same_run() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("bench_full_loop");
    let (out, report) = bench(
        &scratch,
        &["--transports", "iceoryx2-bare-paced,iceoryx2-poll", "--placement", "unpinned", "--lockstep-duration", "0", "--realtime-duration", "1"],
    );
    let paced = &report["rows"][0];
    assert_eq!((paced["transport"].as_str(), paced["paced"].as_bool()), (Some("iceoryx2_bare_paced"), Some(true)), "{paced}");
    // Paced rows time a tenth of the round trips.
    assert_eq!(paced["measured"]["round_trip"]["count"], 50, "{paced}");
    let full = &report["full_loop"];
    // The in-process loop answers each of the 1001 samples of one second at 1 kHz once.
    assert_eq!(full["in_process_step"]["count"], 1001, "{full}");
    let answered = full["round_trip"]["count"].as_u64().unwrap();
    assert!(answered > 0 && answered <= 1001, "{full}");
    // The breakdown is of the same run: its round trip is the full loop's median and its step
    // the controller's compute median. Each stretch is an interval between two stamps on one
    // clock taken in every cycle, and every cycle takes time between them (a send, a wake-up,
    // a step): a median of 0 means a stamp was not taken, or taken twice.
    let b = &full["breakdown"];
    assert_eq!(b["round_trip_ns"], full["round_trip"]["p50_ns"], "{b}");
    assert_eq!(b["step_ns"], full["compute"]["p50_ns"], "{b}");
    for stretch in ["state_one_way_ns", "before_step_ns", "step_ns", "after_step_ns", "torque_one_way_ns"] {
        assert!(b[stretch].as_u64().unwrap() > 0, "{stretch}: {b}");
    }
    let table = stdout(&out);
    assert!(table.contains("| iceoryx2-bare-paced round trip |") && table.contains("(loop / this)"), "{table}");
    assert!(table.contains("| control step in-process |") && table.contains("(loop / in-process)"), "{table}");
    assert!(table.contains("Where the loop's median round trip goes: state one way "), "{table}");
    // The same run again, recorded: its round trip beside the unrecorded one's, and the file.
    let recorded = &full["recorded"];
    let answered = recorded["round_trip"]["count"].as_u64().unwrap();
    assert!(answered > 0 && answered <= 1001, "{recorded}");
    assert!(recorded["file_bytes"].as_u64().unwrap() > 0, "{recorded}");
    assert!(table.contains("| full loop round trip, recorded (`--record`) |") && table.contains("(recorded / not)"), "{table}");
    // The quadrotor's loop with the same pacing: its round trips and flight-stack steps.
    let quadrotor = &full["quadrotor"];
    for key in ["round_trip", "compute"] {
        let n = quadrotor[key]["count"].as_u64().unwrap();
        assert!(n > 0 && n <= 1001, "{key}: {quadrotor}");
    }
    assert!(
        table.contains("| quadrotor loop round trip (`--world quadrotor --scenario hover`) |") && table.contains("(quadrotor / paper loop)"),
        "{table}"
    );
}

#[test]
fn bench_pairs_runs_n_loops_at_once_and_charges_every_miss() {
    let _pair = one_pair_at_a_time();
    let out = attitude_rt(&["bench", "--pairs", "1,2", "--pairs-seconds", "1"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let table = stdout(&out);
    let rows: Vec<Vec<String>> = table
        .lines()
        .filter(|l| l.starts_with("| 1 |") || l.starts_with("| 2 |"))
        .map(|l| l.trim_matches('|').split('|').map(|c| c.trim().to_string()).collect())
        .collect();
    assert_eq!(rows.len(), 2, "{table}");
    for (n, row) in [1u64, 2].iter().zip(&rows) {
        // Every pair published each of its 1001 states.
        assert_eq!(row[1].parse::<u64>().unwrap(), n * 1001, "{table}");
        let classes: u64 = row[7].split('/').map(|c| c.trim().parse::<u64>().unwrap()).sum();
        assert_eq!(classes, row[6].parse::<u64>().unwrap(), "the classes add up to the misses: {table}");
        assert!(row[3].parse::<f64>().unwrap() > 0.0, "{table}");
    }
}

#[test]
fn bench_recording_cost_pools_each_side_of_alternating_pairs() {
    let _pair = one_pair_at_a_time();
    let out = attitude_rt(&["bench", "--recording-cost", "2", "--realtime-duration", "1", "--cost-compressions", "none,lz4"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let table = stdout(&out);
    let cells = |prefix: &str| -> Vec<Vec<String>> {
        table.lines().filter(|l| l.starts_with(prefix)).map(|l| l.trim_matches('|').split('|').map(|c| c.trim().to_string()).collect()).collect()
    };
    // Each side pools the round trips of two runs of 1001 states: at most one per state.
    let (off, on) = (cells("| off | "), cells("| on | "));
    let pooled: Vec<&Vec<String>> = off.iter().chain(&on).filter(|row| row.len() == 8).collect();
    assert_eq!(pooled.len(), 4, "an off and an on row per compression: {table}");
    for row in pooled {
        let values: u64 = row[1].parse().unwrap();
        assert!(values > 0 && values <= 2 * 1001, "{table}");
    }
    assert_eq!(cells("| on / off |").len(), 2, "{table}");
    // The same records, chunked with lz4 or not: the compressed file is the smaller.
    let bytes = |name: &str| -> f64 { cells(&format!("| {name} |"))[0][2].parse().unwrap() };
    assert!(bytes("lz4") < bytes("none"), "{table}");
    assert_eq!(cells("| lz4 |")[0][4], "0", "a 2 s ring dropped records in a 1 s run: {table}");
}

#[test]
fn bench_gives_the_lockstep_medians_of_its_rounds_and_the_bare_round_trips_cap() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("bench_lockstep");
    let (out, report) = bench(
        &scratch,
        &["--transports", "iceoryx2-bare", "--placement", "pinned", "--lockstep-duration", "1", "--lockstep-rounds", "3", "--realtime-duration", "0"],
    );
    let lockstep = &report["lockstep"];
    let rounds = lockstep["rounds"].as_array().unwrap();
    assert_eq!(rounds.len(), 3, "{lockstep}");
    // The medians are of the rounds, each figure on its own: the middle one of three.
    let middle = |f: &dyn Fn(&Value) -> f64| {
        let mut v: Vec<f64> = rounds.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v[1]
    };
    let two = |r: &Value| r["iceoryx2_steps_per_s"].as_f64().unwrap();
    let one = |r: &Value| r["in_process_steps_per_s"].as_f64().unwrap();
    assert_eq!(lockstep["iceoryx2_steps_per_s"].as_f64().unwrap(), middle(&two), "{lockstep}");
    assert_eq!(lockstep["in_process_steps_per_s"].as_f64().unwrap(), middle(&one), "{lockstep}");
    assert_eq!(lockstep["ratio"].as_f64().unwrap(), middle(&|r| two(r) / one(r)), "{lockstep}");
    let table = stdout(&out);
    assert!(table.contains("medians of 3 rounds"), "{table}");
    // The cap is one bare pinned round trip per step, against the in-process median.
    let p50_ns = report["rows"][0]["measured"]["round_trip"]["p50_ns"].as_f64().unwrap();
    let cap = format!("alone caps two processes at {:.2}× in-process", 1e9 / p50_ns / middle(&one));
    assert!(table.contains(&cap), "{cap}\n{table}");
}
