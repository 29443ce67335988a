//! The README's timing table is one dated `attitude-rt bench --json` run kept in `docs/bench/`:
//! every row is computed here from that file and must stand in the README as written, so that
//! the README quotes no number its run does not hold. A new run is kept as a new file, and the
//! README's table is replaced by what this test prints when the two disagree.

use serde_json::Value;
use std::path::PathBuf;

/// The run the README quotes.
const RUN: &str = "docs/bench/2026-12-21.json";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The row of `transport` in `placement` (pinned or not).
fn row<'a>(run: &'a Value, transport: &str, pinned: bool) -> &'a Value {
    run["rows"]
        .as_array()
        .expect("rows")
        .iter()
        .find(|r| r["transport"] == transport && r["pinned"] == pinned)
        .unwrap_or_else(|| panic!("{RUN} has no {transport} row, pinned {pinned}"))
}

/// A percentile of a latency summary in µs, two decimals.
fn us(summary: &Value, percentile: &str) -> String {
    let ns = summary[format!("{percentile}_ns")].as_f64().unwrap_or_else(|| panic!("no {percentile} in {summary}"));
    format!("{:.2}", ns / 1000.0)
}

/// `a / b` with two decimals and a ×.
fn ratio(a: &str, b: &str) -> String {
    format!("{:.2}×", a.parse::<f64>().unwrap() / b.parse::<f64>().unwrap())
}

/// The README's timing rows for `run`, in order.
fn table(run: &Value) -> Vec<String> {
    let rt = |transport: &str, pinned: bool| &row(run, transport, pinned)["measured"]["round_trip"];
    let ours = rt("iceoryx2_poll", false);
    let (ours_p50, bare_p50) = (us(ours, "p50"), us(rt("iceoryx2_bare", false), "p50"));
    let (udp, unix) = (us(rt("udp_poll", false), "p50"), us(rt("unix_poll", false), "p50"));
    let lockstep = &run["lockstep"];
    let (two, one) = (lockstep["iceoryx2_steps_per_s"].as_f64().unwrap(), lockstep["in_process_steps_per_s"].as_f64().unwrap());
    let full = &run["full_loop"];
    let (loop_p50, paced_p50) = (us(&full["round_trip"], "p50"), us(rt("iceoryx2_bare_paced", false), "p50"));
    let (step, alone) = (us(&full["compute"], "p50"), us(&full["in_process_step"], "p50"));
    let b = &full["breakdown"];
    let leg = |key: &str| format!("{:.2}", b[key].as_f64().unwrap() / 1000.0);
    vec![
        format!(
            "| round trip state→torque, our endpoint over iceoryx2 busy-poll, unpinned, p50 / p99.9 / p99.99 | {ours_p50} / {} / {} µs |",
            us(ours, "p99_9"),
            us(ours, "p99_99")
        ),
        format!("| bare iceoryx2 ping-pong in the same run, p50 (ours / bare) | {bare_p50} µs ({}) |", ratio(&ours_p50, &bare_p50)),
        format!("| UDP loopback busy-poll, p50 (UDP / ours) | {udp} µs ({}) |", ratio(&udp, &ours_p50)),
        format!("| Unix datagram socket busy-poll, p50 (Unix / ours) | {unix} µs ({}) |", ratio(&unix, &ours_p50)),
        format!("| iceoryx2 blocking on its listener, p50 | {} µs |", us(rt("iceoryx2_event", false), "p50")),
        format!("| lockstep closed loop, two processes / in-process | {:.0} / {:.0} steps/s ({:.2}×) |", two, one, two / one),
        format!(
            "| full real-time loop, `run --mode realtime` at 1 kHz (its defaults), round trip p50 / p99.99 | {loop_p50} / {} µs |",
            us(&full["round_trip"], "p99_99")
        ),
        format!("| bare iceoryx2 paced the same way, p50 (loop / bare paced) | {paced_p50} µs ({}) |", ratio(&loop_p50, &paced_p50)),
        format!(
            "| the loop's round trip taken apart (medians): state one way / step / torque one way | {} / {} / {} µs |",
            leg("state_one_way_ns"),
            leg("step_ns"),
            leg("torque_one_way_ns")
        ),
        format!("| control step in the loop / in-process, p50 | {step} / {alone} µs ({}) |", ratio(&step, &alone)),
    ]
}

#[test]
fn the_readmes_timing_table_is_the_dated_bench_run() {
    let run: Value = serde_json::from_str(&std::fs::read_to_string(root().join(RUN)).expect("the dated run is kept")).expect("JSON");
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    assert!(readme.contains(&format!("`{RUN}`")), "the README names the run it quotes, {RUN}");
    let missing: Vec<String> = table(&run).into_iter().filter(|line| !readme.contains(line.as_str())).collect();
    assert!(missing.is_empty(), "the README's timing rows differ from {RUN}; they are:\n{}", table(&run).join("\n"));
}
