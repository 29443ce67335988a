//! `attitude-rt bench`: the bare iceoryx2 row beside our endpoint's, in one table and JSON.

mod common;

use common::{attitude_rt, one_pair_at_a_time, read_json, stderr, stdout, Scratch};

#[test]
fn bench_measures_bare_iceoryx2_beside_our_endpoint() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("bench_bare");
    let out = attitude_rt(&[
        "bench", "--transports", "iceoryx2-bare,iceoryx2-poll", "--round-trips", "500", "--warm-up", "10",
        "--placement", "unpinned", "--lockstep-duration", "0", "--json", &scratch.arg("bench.json"),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let report = read_json(&scratch.file("bench.json"));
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
