//! `attitude-rt check`: every checklist item is printed with how it stands, the wake-up
//! histogram is measured, and the verdict and exit code agree.

mod common;

use common::*;

/// The items every check prints, in order.
const ITEMS: [&str; 11] = [
    "kernel preemption",
    "isolcpus",
    "nohz_full",
    "rcu_nocbs",
    "RT throttling",
    "CPU governor",
    "SMT siblings",
    "memlock limit",
    "rtprio limit",
    "clock source",
    "virtualisation",
];

#[test]
fn the_check_prints_every_item_a_histogram_and_a_verdict_its_exit_code_agrees_with() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("check");
    let out = attitude_rt(&["check", "--rate", "1000", "--budget-us", "500", "--seconds", "1", "--json", &scratch.arg("check.json")]);
    let text = stdout(&out);
    for name in ITEMS {
        assert!(text.lines().any(|l| l.contains(&format!("] {name}"))), "no item {name}: {text}");
    }
    let json = read_json(&scratch.file("check.json"));
    let items = json["items"].as_array().unwrap();
    assert_eq!(items.iter().map(|i| i["name"].as_str().unwrap()).collect::<Vec<_>>(), ITEMS);
    // Every item that is not good says what to change.
    assert!(items.iter().all(|i| (i["standing"] == "good") == i["advice"].as_str().unwrap().is_empty()), "{json}");
    for w in json["wake_ups"].as_array().unwrap() {
        assert_eq!(w["lateness"]["count"], 1000, "one wake-up per period for 1 s: {w}");
    }
    let verdict = text.lines().last().unwrap();
    let feasible = json["feasibility"]["feasible"].as_bool().unwrap();
    if feasible {
        assert!(verdict.starts_with("verdict: feasible"), "{verdict}");
        assert_eq!(out.status.code(), Some(0));
    } else {
        assert!(verdict.contains("a 500 µs budget cannot be met here"), "{verdict}");
        assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    }
}

#[test]
fn a_budget_no_machine_meets_is_not_feasible() {
    let _pair = one_pair_at_a_time();
    // No sleep wakes within a nanosecond of its deadline.
    let out = attitude_rt(&["check", "--rate", "1000", "--budget-us", "0.001", "--seconds", "0.2"]);
    assert_eq!(out.status.code(), Some(3));
    assert!(stdout(&out).contains("budget cannot be met here"), "{}", stdout(&out));
    let out = attitude_rt(&["check", "--rate", "1000", "--budget-us", "2000", "--seconds", "0.2"]);
    assert_eq!(out.status.code(), Some(3));
    assert!(stdout(&out).contains("longer than the 1000.0 µs period"), "{}", stdout(&out));
    assert!(stderr(&out).contains("not feasible"), "{}", stderr(&out));
}
