//! The recording (`--record FILE.mcap`) and its replay: a real-time run, a stalled controller
//! and a killed and restarted one replay identical on both sides (and the stall re-simulates
//! as it ran, and deterministically with another law), a lockstep run's plant
//! states are `sim`'s, and the file decodes with the Python `mcap` and `mcap-ros2-support`
//! packages from PyPI alone (installed into a virtual environment under the build directory
//! on first use, or taken from ATTITUDE_RT_MCAP_PYTHON), matching the report and the CSV.

mod common;

use attitude_bridge::clock::monotonic_ns;
use attitude_rt::recording::msgs::{state_event, torque_event, StateMsg, StepMsg, TorqueMsg};
use attitude_rt::recording::read::Recorded;
use attitude_rt::recording::Channel;
use attitude_wire::samples::StateSample;
use common::recording::{read_with_python, replay_identical, stepped_on};
use common::{
    attitude_rt, await_controller, await_plant, command, csv_column, one_pair_at_a_time, read_json, signal, spawn, stderr, stdout, unique_prefix,
    Scratch,
};
use std::path::Path;
use std::time::Duration;

fn count(report: &serde_json::Value, key: &str) -> u64 {
    report[key].as_u64().unwrap_or_else(|| panic!("{key} in {report}"))
}

/// `replay --resim` with the recorded law on `files`: the count of its "trajectory: N of N
/// identical" line (it must be identical).
fn resim_trajectory(files: &[&str]) -> u64 {
    let mut args = vec!["replay", "--resim"];
    args.extend(files);
    let out = attitude_rt(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    let line = text.lines().find(|l| l.starts_with("trajectory: ")).unwrap_or_else(|| panic!("no trajectory line: {text}"));
    let (n, rest) = line.trim_start_matches("trajectory: ").split_once(" of ").unwrap();
    assert!(rest.starts_with(&format!("{n} identical")), "{line}");
    n.parse().unwrap()
}

#[test]
fn a_realtime_run_replays_identical_on_both_sides_and_its_report_counts_every_record() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("record_realtime");
    let file = scratch.arg("run.mcap");
    let out = command(&[
        "run",
        "--mode",
        "realtime",
        "--rate",
        "1000",
        "--duration",
        "10",
        "--prefix",
        &unique_prefix("record-realtime"),
        "--record",
        &file,
        "--json",
        &scratch.arg("plant.json"),
        "--controller-json",
        &scratch.arg("controller.json"),
        "--quiet",
    ])
    .output()
    .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let (plant, controller) = (read_json(&scratch.file("plant.json")), read_json(&scratch.file("controller.json")));
    // The ring holds 2 s of records and the writer sleeps 1 ms when it is empty: only a writer
    // kept off the CPU for 2 s drops one, and a recording with drops refuses to replay.
    for report in [&plant, &controller] {
        assert_eq!(report["recording"]["dropped"], 0, "{}", report["recording"]);
        assert_eq!(report["recording"]["path"], file.as_str());
    }
    assert_eq!(plant["recording"]["written"]["/plant/state"], plant["transport"]["published"]);
    assert_eq!(controller["recording"]["written"]["/controller/torque"], controller["published"]);
    let sides = replay_identical(&[&file]);
    assert_eq!(
        sides,
        vec![(format!("{file}: plant"), count(&plant["transport"], "published")), (format!("{file}: controller"), stepped_on(&controller))]
    );
    // The recorded pattern is the whole story of this run: re-simulated with the recorded law,
    // the plant's trajectory is the recorded one, state for state.
    assert_eq!(resim_trajectory(&[&file]), count(&plant["transport"], "published"));
    // The report's latency and miss figures from the recording alone; its misses are the
    // plant's report's, kind by kind (the journal kept them all).
    let figures = scratch.file("figures");
    let out = attitude_rt(&["report", "--recording", &file, "--out", figures.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    for name in ["recording_latency.png", "recording_misses.png", "recording_misses.md"] {
        assert!(figures.join(name).exists(), "report --recording wrote no {name}");
    }
    assert_eq!(plant["misses_not_journaled"], 0);
    let md = std::fs::read_to_string(figures.join("recording_misses.md")).unwrap();
    for (kind, counted) in plant["misses"]["kinds"].as_object().unwrap() {
        let drawn: u64 = md
            .lines()
            .filter(|l| l.starts_with(&format!("| plant | {kind} |")))
            .map(|l| l.trim_end_matches(" |").rsplit("| ").next().unwrap().parse::<u64>().unwrap())
            .sum();
        assert_eq!(drawn, counted["count"].as_u64().unwrap(), "{kind}: {md}");
    }
    let inspected = attitude_rt(&["inspect", &file]);
    assert!(inspected.status.success(), "{}", stderr(&inspected));
    let text = stdout(&inspected);
    for expected in ["plant: attitude-rt", "controller: attitude-rt", "/plant/step", "/controller/diagnostics", "mode = \"realtime\""] {
        assert!(text.contains(expected), "inspect lacks {expected}: {text}");
    }
}

#[test]
fn a_stalled_controller_replays_identical_with_its_superseded_states_marked() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("record_stall");
    let prefix = unique_prefix("record-stall");
    let (plant_file, controller_file) = (scratch.arg("plant.mcap"), scratch.arg("controller.mcap"));
    let controller = spawn(&["controller", "--prefix", &prefix, "--rt", "off", "--wait", "hybrid", "--record", &controller_file, "--quiet"]);
    let plant = spawn(&[
        "plant",
        "--mode",
        "realtime",
        "--prefix",
        &prefix,
        "--rt",
        "off",
        "--wait",
        "hybrid",
        "--duration",
        "3",
        "--scenario",
        "nominal",
        "--record",
        &plant_file,
        "--json",
        &scratch.arg("plant.json"),
        "--quiet",
    ]);
    // Stopped once the controller has taken 1000 states (its own live statistics), a third of
    // the way into the run. Not after 1000 answers in the plant's budget: beside a CPU hog a
    // controller that shares its core answers most states after the budget, and the plant's
    // count of timed answers may not reach 1000 before the run ends.
    await_controller(&prefix, "1000 states taken", |s| s.cycles >= 1000);
    signal(&controller, "STOP");
    std::thread::sleep(Duration::from_millis(300));
    signal(&controller, "CONT");
    let plant_out = plant.wait_with_output().unwrap();
    assert!(plant_out.status.success(), "{}", stderr(&plant_out));
    let controller_out = controller.wait_with_output().unwrap();
    assert!(controller_out.status.success(), "{}", stderr(&controller_out));
    let sides = replay_identical(&[&plant_file, &controller_file]);
    assert_eq!(sides.len(), 2, "{sides:?}");
    // The states buffered during the stop were taken at once on resume, all but the newest
    // superseded; and the plant held its torque over the samples the stop left unanswered.
    let recorded = Recorded::open(Path::new(&controller_file)).unwrap();
    let states: Vec<StateMsg> = recorded.decode(Channel::ControllerState).unwrap();
    assert!(states.iter().any(|s| s.event == state_event::SUPERSEDED), "no superseded state recorded");
    let steps: Vec<StepMsg> = Recorded::open(Path::new(&plant_file)).unwrap().decode(Channel::PlantStep).unwrap();
    assert!(steps.iter().filter(|s| !s.has_fresh).count() >= 100, "a 300 ms stop leaves at least 100 samples without a fresh torque");

    // Re-simulated under the stall's pattern, the recorded law is the recorded run: the same
    // states stepped on give the same torques, applied at the same samples. Another law rides
    // the same stall differently, and the same file and options give the same numbers.
    let resim = |law: Option<&str>| {
        let mut args = vec!["replay", "--resim", &plant_file, &controller_file];
        args.extend(law.map(|l| ["--controller", l]).into_iter().flatten());
        let out = attitude_rt(&args);
        assert!(out.status.success(), "{}", stderr(&out));
        let text = stdout(&out);
        let (recorded, resimulated) = text.split_once("re-simulated under the recorded pattern:").expect("both reports");
        let recorded = recorded.split_once("judged again from its recorded torques:").expect("the recorded run's report").1.trim().to_string();
        (text.lines().next().unwrap().to_string(), recorded, resimulated.trim().to_string())
    };
    let (pattern, recorded, same_law) = resim(None);
    assert!(pattern.starts_with("recorded pattern: 3001 samples:"), "{pattern}");
    assert_eq!(resim_trajectory(&[&plant_file, &controller_file]), 3001);
    assert_eq!(recorded, same_law, "the recorded law under its own pattern");
    let (_, _, bsmc) = resim(Some("bsmc"));
    assert!(bsmc.starts_with("controller bsmc") && bsmc != recorded, "{bsmc}");
    assert_eq!(resim(Some("bsmc")).2, bsmc, "re-simulation is deterministic");
}

#[test]
fn a_killed_and_restarted_controller_replays_identical_in_each_of_its_files() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("record_kill");
    let prefix = unique_prefix("record-kill");
    let (plant_file, first_file, second_file) = (scratch.arg("plant.mcap"), scratch.arg("first.mcap"), scratch.arg("second.mcap"));
    let scenario = ["--scenario", "nominal", "--rate", "200", "--epsilon", "0.75", "--budget-us", "3000"];
    let controller = |file: &str| {
        let mut args = vec!["controller", "--prefix", &prefix, "--rt", "off", "--wait", "hybrid", "--quiet", "--record", file];
        args.extend(scenario);
        spawn(&args)
    };
    let mut plant_args =
        vec!["plant", "--mode", "realtime", "--rt", "off", "--prefix", &prefix, "--duration", "6", "--record", &plant_file, "--quiet"];
    plant_args.extend(scenario);
    let spawned_ns = monotonic_ns();
    let plant = spawn(&plant_args);
    let mut first = controller(&first_file);
    // 2.5 s of states at 200 Hz taken by the controller (its own live statistics, which a
    // CPU hog does not hold back as it may the answers within the plant's budget), past the
    // writer's first flushes (once a second): the killed file holds what ran by its last flush.
    await_controller(&prefix, "500 states taken", |s| s.cycles >= 500);
    first.kill().unwrap();
    first.wait().unwrap();
    await_plant(&prefix, "the killed controller's outage", |s| s.outages >= 1 && s.silent_cycles >= 6);
    let second = controller(&second_file);
    let plant_out = plant.wait_with_output().unwrap();
    let exited_ns = monotonic_ns();
    assert!(plant_out.status.success(), "{}", stderr(&plant_out));
    assert_logged_within(&plant_file, spawned_ns..=exited_ns, "/plant/outage");
    let second_out = second.wait_with_output().unwrap();
    assert!(second_out.status.success(), "{}", stderr(&second_out));
    let killed = Recorded::open(Path::new(&first_file)).unwrap();
    assert!(killed.truncated, "a killed controller's file has no summary");
    assert!(killed.ended(attitude_rt::recording::Role::Controller).is_none());
    // Flushed at least once a second for 2.5 s at 200 Hz: at least 200 answers are on disk.
    assert!(killed.count(Channel::ControllerTorque) >= 200, "{}", killed.count(Channel::ControllerTorque));
    let sides = replay_identical(&[&plant_file, &first_file, &second_file]);
    assert_eq!(sides.len(), 3, "{sides:?}");
    let plant_recorded = Recorded::open(Path::new(&plant_file)).unwrap();
    let steps: Vec<StepMsg> = plant_recorded.decode(Channel::PlantStep).unwrap();
    assert!(steps.iter().any(|s| s.action == 2), "the safe policy zeroed the torque while no controller ran");
}

#[test]
fn a_lockstep_recording_has_the_plant_states_of_sim_record() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("record_lockstep");
    let (run_file, sim_file) = (scratch.arg("run.mcap"), scratch.arg("sim.mcap"));
    let out = command(&["run", "--prefix", &unique_prefix("record-lockstep"), "--record", &run_file, "--quiet"]).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let out = attitude_rt(&["sim", "--record", &sim_file, "--quiet"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let published = |file: &str| -> Vec<StateMsg> {
        let states: Vec<StateMsg> = Recorded::open(Path::new(file)).unwrap().decode(Channel::PlantState).unwrap();
        // Stamps are the run's own (sim has none); a republished state is a publish again.
        states
            .into_iter()
            .filter(|s| s.event == state_event::PUBLISHED)
            .map(|s| StateMsg { seen_ns: 0, sample: StateSample { t_pub_ns: 0, ..s.sample }, ..s })
            .collect()
    };
    let (run, sim) = (published(&run_file), published(&sim_file));
    assert_eq!(run.len(), 10_001);
    assert!(run == sim, "the lockstep plant published other states than sim");
    let torques = |file: &str| -> Vec<[u64; 3]> {
        let sent: Vec<TorqueMsg> = Recorded::open(Path::new(file)).unwrap().decode(Channel::ControllerTorque).unwrap();
        sent.into_iter().filter(|t| t.event == torque_event::SENT).map(|t| t.sample.torque.map(f64::to_bits)).collect()
    };
    assert_eq!(torques(&run_file), torques(&sim_file));
    assert_eq!(replay_identical(&[&run_file, &sim_file]).len(), 4);
    assert_eq!(resim_trajectory(&[&run_file]), 10_001);
}

#[test]
fn a_ring_too_small_drops_and_counts_records_per_channel_and_the_run_goes_on() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("record_small_ring");
    let file = scratch.arg("run.mcap");
    let out = command(&[
        "run",
        "--mode",
        "realtime",
        "--duration",
        "2",
        "--prefix",
        &unique_prefix("record-small-ring"),
        "--record",
        &file,
        "--record-ring",
        "1",
        "--json",
        &scratch.arg("plant.json"),
        "--controller-json",
        &scratch.arg("controller.json"),
        "--quiet",
    ])
    .output()
    .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let (plant, controller) = (read_json(&scratch.file("plant.json")), read_json(&scratch.file("controller.json")));
    assert_eq!(plant["transport"]["published"], 2001, "the run went on to its end");
    // A ring of one record: each cycle hands over at least three (state, torque, step) within
    // microseconds, and the writer, asleep 1 ms whenever it finds the ring empty, takes at most
    // one per wake-up. Whatever was not written was counted against its channel.
    let r = &plant["recording"];
    assert!(r["dropped"].as_u64().unwrap() >= 2001, "{r}");
    let on = |report: &serde_json::Value, topic: &str| {
        count(&report["recording"]["written"], topic) + count(&report["recording"]["dropped_by_channel"], topic)
    };
    assert_eq!(on(&plant, "/plant/state"), 2001);
    assert_eq!(on(&plant, "/plant/step"), 2001);
    assert_eq!(on(&plant, "/plant/torque"), count(&plant["transport"], "received"));
    assert_eq!(on(&controller, "/controller/torque"), count(&controller, "published"));
    let dropped: u64 = r["dropped_by_channel"].as_object().unwrap().values().map(|v| v.as_u64().unwrap()).sum();
    assert_eq!(dropped, r["dropped"].as_u64().unwrap());
    // The file says so too, and a file with drops is not replayed as if it were whole.
    let inspected = stdout(&attitude_rt(&["inspect", &file]));
    assert!(inspected.contains(&format!("{} records dropped", r["dropped"])), "{inspected}");
    let replay = attitude_rt(&["replay", &file]);
    assert!(!replay.status.success() && stderr(&replay).contains("cannot be replayed bit for bit"), "{}", stderr(&replay));
}

/// Reads `file` with the Python `mcap` packages and checks that every channel's messages are
/// logged within `span` (CLOCK_MONOTONIC, the recording process's lifetime), `topic` included.
fn assert_logged_within(file: &str, span: std::ops::RangeInclusive<u64>, topic: &str) {
    let decoded = read_with_python(file);
    let spans = decoded["log_time_span"].as_object().unwrap();
    assert!(spans.contains_key(topic), "no {topic} in {file}: {spans:?}");
    for (channel, logged) in spans {
        let (first, last) = (logged[0].as_u64().unwrap(), logged[1].as_u64().unwrap());
        assert!(span.contains(&first) && span.contains(&last), "{channel} logged {first}..={last} ns, outside the run's {span:?}");
    }
}

/// A float the Python reader printed as its repr, exactly.
fn exact(value: &serde_json::Value) -> u64 {
    value.as_str().expect("a float as text").parse::<f64>().unwrap().to_bits()
}

#[test]
fn the_python_mcap_packages_decode_every_message_as_the_report_and_the_csv_have_them() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("record_python");
    let file = scratch.arg("run.mcap");
    let out = command(&[
        "run",
        "--mode",
        "realtime",
        "--duration",
        "2",
        "--prefix",
        &unique_prefix("record-python"),
        "--record",
        &file,
        "--record-compression",
        "zstd",
        "--json",
        &scratch.arg("plant.json"),
        "--controller-json",
        &scratch.arg("controller.json"),
        "--csv",
        &scratch.arg("plant.csv"),
        "--quiet",
    ])
    .output()
    .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let decoded = read_with_python(&file);
    let (plant, controller) = (read_json(&scratch.file("plant.json")), read_json(&scratch.file("controller.json")));
    // Every message decoded; the counts are the report's.
    for (report, prefix) in [(&plant, "/plant/"), (&controller, "/controller/")] {
        for (topic, written) in report["recording"]["written"].as_object().unwrap() {
            assert!(topic.starts_with(prefix));
            assert_eq!(decoded["counts"][topic].as_u64().unwrap_or(0), written.as_u64().unwrap(), "{topic}");
        }
    }
    assert_eq!(decoded["counts"]["/plant/state"], plant["transport"]["published"]);
    assert_eq!(decoded["counts"]["/controller/torque"], controller["published"]);
    assert_eq!(
        decoded["metadata"],
        serde_json::json!(["attitude_rt.controller", "attitude_rt.controller.end", "attitude_rt.plant", "attitude_rt.plant.end"])
    );
    // Each process's last live snapshot is its ended one, with the final report's counts: the
    // statistics thread drained every cycle's record before it (the ring holds ten seconds).
    for (topic, report, cycles, first) in [
        ("/plant/stats", &plant, plant["transport"]["published"].clone(), "round_trip"),
        ("/controller/stats", &controller, controller["received"].clone(), "compute"),
    ] {
        let last = &decoded["last_stats"][topic];
        assert_eq!(last["flags"].as_u64().unwrap() & 1, 1, "{topic}: the last snapshot is not marked ended: {last}");
        assert_eq!(last["seq"].as_u64().unwrap() + 1, decoded["counts"][topic].as_u64().unwrap(), "{topic}: a snapshot missing");
        assert_eq!(last["cycles"], cycles, "{topic}");
        assert_eq!(last["histogram"][0], first, "{topic}");
        let summary = report["latency"].as_array().unwrap().iter().find(|h| h["name"] == first).unwrap();
        assert_eq!(last["total_count"][0], summary["count"], "{topic}");
        let classes = &report["verdict"]["classes"];
        let misses: Vec<_> = ["own_overrun", "preempted", "machine_stall", "peer_late"].iter().map(|c| classes[c].clone()).collect();
        assert_eq!(last["misses"], serde_json::Value::Array(misses), "{topic}");
    }
    // The values are the CSV's, exact f64: no sensor fault, so the published angle is the truth.
    let csv = scratch.file("plant.csv");
    let states = decoded["states"].as_array().unwrap();
    let steps = decoded["steps"].as_array().unwrap();
    assert_eq!(states.len(), 2001);
    for (axis, name) in ["roll", "pitch", "yaw"].into_iter().enumerate() {
        let (x1, psi1, torque) =
            (csv_column(&csv, &format!("{name}_x1")), csv_column(&csv, &format!("{name}_psi1")), csv_column(&csv, &format!("{name}_U")));
        for state in states {
            let k = state["seq"].as_u64().unwrap() as usize;
            assert_eq!(exact(&state["angle"][axis]), x1[k].1.to_bits(), "{name} angle at {k}");
            assert_eq!(exact(&state["reference_angle"][axis]), psi1[k].1.to_bits(), "{name} ψ1 at {k}");
        }
        for step in steps {
            let k = step["k"].as_u64().unwrap() as usize;
            assert_eq!(exact(&step["torque"][axis]), torque[k].1.to_bits(), "{name} torque at {k}");
        }
    }
}

#[test]
fn a_file_that_is_not_a_recording_is_refused_with_a_message() {
    let scratch = Scratch::new("record_bad");
    let junk = scratch.file("junk.mcap");
    std::fs::write(&junk, b"not an mcap file at all").unwrap();
    for verb in ["replay", "inspect"] {
        let out = attitude_rt(&[verb, junk.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{verb}: {}", stderr(&out));
        assert!(stderr(&out).contains("is not a readable MCAP file"), "{verb}: {}", stderr(&out));
    }
    let missing = attitude_rt(&["replay", scratch.arg("missing.mcap").as_str()]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(stderr(&missing).contains("cannot read"), "{}", stderr(&missing));
}
