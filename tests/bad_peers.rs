//! Peers that misbehave on the wire: a controller that falls silent, answers with a wrong seq or
//! with arbitrary bytes, and a plant that publishes arbitrary bytes. Every sample is accepted or
//! rejected under a named cause, the counters' identities hold, and every exit writes its report.

mod common;

use attitude_bridge::transport::{ControllerEndpoint, WakeUps};
use attitude_rt::recording::msgs::IdentityMsg;
use attitude_rt::recording::read::Recorded;
use attitude_rt::recording::Channel;
use attitude_wire::header::{CommandWire, StateWire};
use attitude_wire::samples::{
    AxisDiagnosticsWire, DiagnosticsSample, IdentitySample, StateSample, TorqueSample, STATE_FLAG_LAST, STATE_FLAG_PACED, TORQUE_STATUS_OK,
    TORQUE_STATUS_STATE_REJECTED, WIRE_VERSION,
};
use common::{
    assert_controller_counters, assert_plant_counters, command, controller_and_hand_plant, csv_column, miss_journal, one_pair_at_a_time, read_json,
    signal, stderr, unique_prefix, Scratch,
};
use iceoryx2::prelude::*;
use std::path::Path;
use std::process::Child;
use std::time::{Duration, Instant};

/// A lockstep plant child on `prefix`, writing its report and CSV into `scratch`.
fn plant(prefix: &str, duration: &str, scratch: &Scratch) -> Child {
    plant_with(prefix, duration, scratch, &[])
}

/// [`plant`] with the further arguments `extra`.
fn plant_with(prefix: &str, duration: &str, scratch: &Scratch, extra: &[&str]) -> Child {
    let json = scratch.arg("plant.json");
    let csv = scratch.arg("plant.csv");
    let mut args = vec![
        "plant",
        "--mode",
        "lockstep",
        "--prefix",
        prefix,
        "--rt",
        "off",
        "--wait",
        "event",
        "--scenario",
        "nominal",
        "--duration",
        duration,
        "--connect-timeout",
        "5",
        "--json",
        &json,
        "--csv",
        &csv,
        "--quiet",
    ];
    args.extend(extra);
    command(&args).stderr(std::process::Stdio::piped()).spawn().unwrap()
}

/// A hand-made controller: answers each state through `answer` (`None`: no answer) until the
/// last state or `give_up` without one.
fn fake_controller(prefix: &str, give_up: Duration, mut answer: impl FnMut(&StateSample) -> Option<TorqueSample>) -> u64 {
    let mut endpoint = ControllerEndpoint::<ipc::Service>::open(prefix, WakeUps::Ignore).unwrap();
    let mut answered = 0;
    let mut last = Instant::now();
    while last.elapsed() < give_up {
        let Some(state) = endpoint.try_receive().unwrap() else {
            std::thread::sleep(Duration::from_micros(50));
            continue;
        };
        last = Instant::now();
        if let Some(torque) = answer(&state) {
            endpoint.send(&torque).unwrap();
            answered += 1;
        }
        if state.is_last() {
            break;
        }
    }
    answered
}

/// The torque of the answers sent while the plant is stopped: no other answer commands it.
const LATE_TORQUE: [f64; 3] = [0.01, 0.0, 0.0];

fn ok(state: &StateSample) -> TorqueSample {
    TorqueSample::answer(state, attitude_bridge::clock::monotonic_ns(), TORQUE_STATUS_OK, [0.0; 3])
}

#[test]
fn a_controller_that_falls_silent_ends_the_run_with_its_report() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("silent_controller");
    let prefix = unique_prefix("silent");
    let child = plant(&prefix, "1", &scratch);
    // Answers five states (each once, however often the plant republishes it), then stays
    // connected and says nothing.
    let mut seen = std::collections::HashSet::new();
    let answered = fake_controller(&prefix, Duration::from_secs(4), |s| (s.seq < 5 && seen.insert(s.seq)).then(|| ok(s)));
    let out = child.wait_with_output().unwrap();
    assert_eq!(answered, 5);
    assert_eq!(out.status.code(), Some(6), "the code of a silent peer: {}", stderr(&out));
    assert!(stderr(&out).contains("the controller stopped answering after seq 5"), "{}", stderr(&out));
    let report = read_json(&scratch.file("plant.json"));
    assert_plant_counters(&report);
    assert_eq!(report["exit_cause"], "peer_silent");
    assert_eq!(report["samples"], 5, "the cycles that ran");
    // The pending state went out again after each silence.
    assert!(report["transport"]["republished"].as_u64().unwrap() >= 10, "{}", report["transport"]);
    let rows = std::fs::read_to_string(scratch.file("plant.csv")).unwrap().lines().count();
    assert_eq!(rows, 6, "header and the five samples");
}

#[test]
fn a_lockstep_plant_takes_every_report_and_an_identity_that_comes_mid_run() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("mid_run_identity");
    let prefix = unique_prefix("mid-run-identity");
    let recording = scratch.arg("plant.mcap");
    let child = plant_with(&prefix, "0.3", &scratch, &["--record", &recording]);
    // Answers every state it takes, then reports on it; says who it is at seq 0 and, as a
    // controller that changed its settings would, again at seq 100. The plant takes the
    // diagnostics up to the last sample stepped on each cycle and, once it has an identity,
    // looks for a new one only every 64 samples: both must arrive, the second within 64.
    let mut endpoint = ControllerEndpoint::<ipc::Service>::open(&prefix, WakeUps::Ignore).unwrap();
    let give_up = Instant::now() + Duration::from_secs(20);
    let (mut reports, mut seen_seqs) = (0, std::collections::HashSet::new());
    loop {
        assert!(Instant::now() < give_up, "no last state within 20 s");
        let Some(state) = endpoint.try_receive().unwrap() else {
            std::thread::sleep(Duration::from_micros(50));
            continue;
        };
        endpoint.send(&ok(&state)).unwrap();
        let now = attitude_bridge::clock::monotonic_ns();
        endpoint.publish_diagnostics(&DiagnosticsSample::new(state.seq, now, [AxisDiagnosticsWire::default(); 3])).unwrap();
        reports += 1;
        // A state republished after a hiccup is answered again, but says nothing new.
        let name = match state.seq {
            0 => "first",
            100 => "second",
            _ => "",
        };
        if seen_seqs.insert(state.seq) && !name.is_empty() {
            endpoint.publish_identity(&IdentitySample::new(name, "none", "test", "")).unwrap();
        }
        if state.is_last() {
            break;
        }
    }
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let report = read_json(&scratch.file("plant.json"));
    assert_plant_counters(&report);
    let t = &report["transport"];
    assert_eq!((t["diagnostics_received"].as_u64(), t["identities_received"].as_u64()), (Some(reports), Some(2)), "{t}");
    assert_eq!(report["controller_identity"]["name"], "second", "{report}");
    let identities: Vec<IdentityMsg> = Recorded::open(Path::new(&recording)).unwrap().decode(Channel::PlantIdentity).unwrap();
    let seen: Vec<(&str, u64)> = identities.iter().map(|i| (i.name.as_str(), i.seq)).collect();
    // Each went out after the answer and report of its state and before the next answer, so
    // the plant can first see it in the take after it published the next state or the one
    // after. The first is looked for every cycle until it comes (seq 1 or 2); the second at
    // the first seq of a multiple of 64 from 101 on.
    assert!(matches!(seen[..], [("first", 1..=2), ("second", 128)]), "{seen:?}");
}

#[test]
fn answers_with_a_wrong_seq_are_rejected_counted_and_do_not_end_the_run() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("wrong_seq");
    let prefix = unique_prefix("wrong-seq");
    let child = plant(&prefix, "0.05", &scratch);
    // Only the first copy of a state gets the wrong answer: a state republished after a
    // silence (or a hiccup of this machine) is answered right.
    let mut answered_once = std::collections::HashSet::new();
    fake_controller(&prefix, Duration::from_secs(4), |s| {
        let mut torque = ok(s);
        if answered_once.insert(s.seq) {
            match s.seq {
                10 => torque.seq = 9,
                20 => torque.seq = u64::MAX,
                30 => torque.version = 7,
                _ => {}
            }
        }
        Some(torque)
    });
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let report = read_json(&scratch.file("plant.json"));
    assert_plant_counters(&report);
    let t = &report["transport"];
    let r = &t["rejected"];
    // A republished state may be answered twice: the second answer is counted, not applied.
    assert!(r["seq_past"].as_u64().unwrap() >= 1, "{r}");
    assert_eq!((r["seq_future"].as_u64(), r["wrong_version"].as_u64()), (Some(1), Some(1)));
    assert_eq!((t["answered"].as_u64(), t["held"].as_u64(), t["late"].as_u64()), (Some(49), Some(2), Some(0)));
    assert!(t["republished"].as_u64().unwrap() >= 1, "{t}");
    assert!(t["outages"].as_array().unwrap().is_empty(), "a controller that answers is not silent: {t}");
    assert_eq!(report["exit_cause"], "completed");
    // It never said who it is: the plant does not name it after its own configuration.
    assert_eq!((report["controller"].as_str(), report["controller_identity"].is_null()), (Some("unknown"), true));
    assert_eq!(t["identities_received"], 0);
}

/// xorshift64*: reproducible arbitrary bits without a dependency.
struct Bits(u64);

impl Bits {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    fn fill<T: bytemuck::Pod>(&mut self, value: &mut T) {
        for chunk in bytemuck::bytes_of_mut(value).chunks_mut(8) {
            let bits = self.next().to_le_bytes();
            chunk.copy_from_slice(&bits[..chunk.len()]);
        }
    }
}

#[test]
fn arbitrary_torque_samples_are_each_rejected_under_a_named_cause() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("fuzz_torque");
    let prefix = unique_prefix("fuzz-torque");
    let child = plant(&prefix, "3", &scratch);
    let mut bits = Bits(0x9e37_79b9_7f4a_7c15);
    let answered = fake_controller(&prefix, Duration::from_secs(4), |s| {
        let valid = ok(s);
        let mut torque = valid;
        bits.fill(&mut torque);
        // Each of the checked fields keeps its valid value in half the samples, so that every
        // later check is reached too.
        let keep = bits.next();
        if keep & 1 != 0 {
            torque.version = valid.version;
        }
        if keep & 2 != 0 {
            torque.seq = valid.seq;
        }
        if keep & 4 != 0 {
            torque.status = valid.status;
        }
        if keep & 8 != 0 {
            torque.state_t_pub_ns = valid.state_t_pub_ns;
        }
        Some(torque)
    });
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let report = read_json(&scratch.file("plant.json"));
    assert_plant_counters(&report);
    let t = &report["transport"];
    // Every state got an answer; a state republished after a silence may have been answered
    // again (or its copy overwritten in the fake's buffer before it read it).
    let republished = t["republished"].as_u64().unwrap();
    assert!((3001..=3001 + republished).contains(&answered), "{answered} answers, {republished} republished");
    assert_eq!(t["received"].as_u64(), Some(answered));
    assert_eq!(t["answered"].as_u64(), Some(0), "no arbitrary sample passes: {t}");
    let r = &t["rejected"];
    for cause in ["wrong_version", "seq_future", "unknown_status", "echo_mismatch", "bad_timestamp"] {
        assert!(r[cause].as_u64().unwrap() > 0, "{cause}: {r}");
    }
}

#[test]
fn arbitrary_state_samples_are_each_rejected_or_ignored_under_a_named_cause() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("fuzz_state");
    let prefix = unique_prefix("fuzz-state");
    let (controller, mut plant) = controller_and_hand_plant(&prefix, &scratch.arg("controller.json"));
    let mut bits = Bits(0x2545_f491_4f6c_dd1d);
    let mut answers = 0;
    let sent = 3000;
    for i in 0..sent {
        let mut state = StateSample::blank();
        bits.fill(&mut state);
        if i % 2 == 0 {
            state.version = WIRE_VERSION;
        }
        // The flag that ends the run is kept for the last state.
        state.flags &= !STATE_FLAG_LAST;
        plant.send(&state).unwrap();
        // One at a time: its answer, or a second for a state the controller ignores (out of
        // order), so that no state is overwritten in its buffer before it reads it.
        let waited = Instant::now();
        while waited.elapsed() < Duration::from_secs(1) {
            if plant.try_receive().unwrap().is_some() {
                answers += 1;
                break;
            }
            std::thread::sleep(Duration::from_micros(20));
        }
    }
    let last = StateSample {
        seq: u64::MAX,
        flags: STATE_FLAG_LAST,
        period_ns: 1_000_000,
        t_pub_ns: attitude_bridge::clock::monotonic_ns(),
        ..StateSample::blank()
    };
    plant.send(&last).unwrap();
    let out = controller.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let report = read_json(&scratch.file("controller.json"));
    assert_controller_counters(&report);
    assert_eq!(report["received"].as_u64(), Some(sent + 1), "{report}");
    let r = &report["rejected"];
    assert!(r["wrong_version"].as_u64().unwrap() > 1000, "{r}");
    assert!(r["non_finite"].as_u64().unwrap() + r["angle_out_of_range"].as_u64().unwrap() > 0, "{r}");
    assert_eq!(answers + 1, report["published"].as_u64().unwrap(), "every answer was read but the last");
}

/// The hand plant's next torque sample, if one comes within half a second (a controller that
/// answers does so within microseconds; one that does not never will).
fn answer(plant: &attitude_bridge::transport::PlantEndpoint<iceoryx2::prelude::ipc::Service>) -> Option<TorqueSample> {
    let waited = Instant::now();
    loop {
        if let Some(torque) = plant.try_receive().unwrap() {
            return Some(torque);
        }
        if waited.elapsed() > Duration::from_millis(500) {
            return None;
        }
        std::thread::sleep(Duration::from_micros(50));
    }
}

/// A hand plant's state `seq` at 1 kHz with `flags`, stamped now.
fn state(seq: u64, flags: u32) -> StateSample {
    StateSample {
        seq,
        flags,
        period_ns: 1_000_000,
        t_sim_ns: seq * 1_000_000,
        t_pub_ns: attitude_bridge::clock::monotonic_ns(),
        ..StateSample::blank()
    }
}

#[test]
fn a_new_plant_whose_first_states_were_buffered_at_once_starts_the_law_over() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("buffered_start");
    let prefix = unique_prefix("buffered-start");
    let (controller, mut plant) = controller_and_hand_plant(&prefix, &scratch.arg("controller.json"));
    for seq in 0..=5 {
        plant.send(&state(seq, 0)).unwrap();
        answer(&plant).unwrap_or_else(|| panic!("no answer to state {seq}"));
    }
    // A new plant's first three states come while the controller cannot look: its next read
    // finds them buffered at once, supersedes seq 0 and 1, and takes seq 2, which is not above
    // the last seq stepped on (5). Only the superseded seq 0 says that a new plant began.
    signal(&controller, "STOP");
    let stopped = Instant::now();
    while !std::fs::read_to_string(format!("/proc/{}/stat", controller.id())).unwrap().split(") ").nth(1).unwrap().starts_with('T') {
        assert!(stopped.elapsed() < Duration::from_secs(5), "the controller did not stop");
        std::thread::sleep(Duration::from_millis(1));
    }
    for seq in 0..=2 {
        plant.send(&StateSample { angle: [0.1, 0.0, 0.0], ..state(seq, 0) }).unwrap();
    }
    signal(&controller, "CONT");
    let started_over = answer(&plant).expect("the new plant's newest buffered state is answered");
    assert_eq!((started_over.seq, started_over.status), (2, TORQUE_STATUS_OK), "{started_over:?}");
    plant.send(&state(3, STATE_FLAG_LAST)).unwrap();
    answer(&plant).expect("an answer to the last state");
    let out = controller.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let report = read_json(&scratch.file("controller.json"));
    assert_controller_counters(&report);
    assert_eq!((report["restarts"].as_u64(), report["superseded"].as_u64()), (Some(1), Some(2)), "{report}");
    assert_eq!(report["rejected"]["out_of_order"], 0, "{report}");
}

#[test]
fn a_lockstep_state_republished_after_a_lost_answer_gets_the_same_answer_again() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("reanswer");
    let prefix = unique_prefix("reanswer");
    let (controller, mut plant) = controller_and_hand_plant(&prefix, &scratch.arg("controller.json"));
    plant.send(&state(0, 0)).unwrap();
    let first = answer(&plant).expect("an answer to state 0");
    // The answer was "lost": the plant republishes state 0 (the same measurement) with a new
    // publish time. The re-answer is the same torque, echoing the new publish, stamped anew.
    let republished = state(0, 0);
    plant.send(&republished).unwrap();
    let again = answer(&plant).expect("state 0 answered again");
    assert_eq!((again.seq, again.status, again.torque), (first.seq, first.status, first.torque), "the same torque, not a second step");
    assert_eq!(again.state_t_pub_ns, republished.t_pub_ns, "the echo is of the publish it answers");
    assert!(again.t_pub_ns >= republished.t_pub_ns && again.t_pub_ns > first.t_pub_ns, "{again:?}");
    // A real-time (paced) duplicate is no republish: it is ignored.
    plant.send(&state(1, STATE_FLAG_PACED)).unwrap();
    answer(&plant).expect("an answer to state 1");
    plant.send(&state(1, STATE_FLAG_PACED)).unwrap();
    assert_eq!(answer(&plant), None, "a paced duplicate is out of order");
    // Seq 0 after others is a new plant: the law starts over. Republished, that state 0 is
    // answered again; seq 0 with another measurement is one more new plant, even right after
    // a seq 0, and the law starts over again and steps on it.
    let new_plant = state(0, 0);
    plant.send(&new_plant).unwrap();
    let restarted = answer(&plant).expect("a new plant's state 0 is answered");
    assert_eq!(restarted.torque, first.torque, "a fresh law on the same first state");
    plant.send(&StateSample { t_pub_ns: attitude_bridge::clock::monotonic_ns(), ..new_plant }).unwrap();
    assert_eq!(answer(&plant).expect("answered again").torque, first.torque);
    let other_start = StateSample { angle: [0.1, 0.0, 0.0], ..state(0, 0) };
    plant.send(&other_start).unwrap();
    let fresh = answer(&plant).expect("a new plant's state 0 is answered");
    assert_eq!(fresh.state_t_pub_ns, other_start.t_pub_ns);
    assert_ne!(fresh.torque, first.torque, "stepped on the new measurement");
    plant.send(&state(1, 0)).unwrap();
    answer(&plant).expect("an answer to the new plant's state 1");
    // It said who it is with its first answer, and again to each new plant (read while it
    // is there: a publisher's samples go with it).
    let mut identities = Vec::new();
    while let Some(identity) = plant.try_receive_identity().unwrap() {
        identities.push(identity.texts());
    }
    plant.send(&state(2, STATE_FLAG_LAST)).unwrap();
    let out = controller.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let report = read_json(&scratch.file("controller.json"));
    assert_controller_counters(&report);
    assert_eq!(report["reanswered"], 2, "{report}");
    assert_eq!(report["restarts"], 2, "{report}");
    assert_eq!(report["rejected"]["out_of_order"], 1, "{report}");
    assert_eq!(report["diagnostics_published"], 6, "six steps: 0, 1, the new 0, the other 0, 1, 2: {report}");
    assert_eq!(identities.len(), 3, "{identities:?}");
    for [name, law, software, summary] in &identities {
        assert_eq!((name.as_str(), law.as_str(), software.as_str()), ("attitude-rt", "pbntsmc", env!("CARGO_PKG_VERSION")));
        assert!(summary.contains("adapt Lyapunov") && summary.contains("j9 [0.05, 0.035, 0.01]"), "{summary}");
    }
}

#[test]
fn in_real_time_refusals_are_not_late_late_answers_are_not_applied_and_lost_is_exact() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("realtime_answers");
    let prefix = unique_prefix("rt-answers");
    // 100 Hz: a 5 ms round-trip budget, far above this machine's usual answer time.
    let child = command(&[
        "plant",
        "--mode",
        "realtime",
        "--rate",
        "100",
        "--prefix",
        &prefix,
        "--rt",
        "off",
        "--wait",
        "event",
        "--scenario",
        "nominal",
        "--duration",
        "0.8",
        "--connect-timeout",
        "5",
        "--json",
        &scratch.arg("plant.json"),
        "--csv",
        &scratch.arg("plant.csv"),
        "--miss-log",
        &scratch.arg("misses.csv"),
        "--quiet",
    ])
    .stderr(std::process::Stdio::piped())
    .spawn()
    .unwrap();
    let mut endpoint = ControllerEndpoint::<ipc::Service>::open(&prefix, WakeUps::Ignore).unwrap();
    let start = Instant::now();
    let last_seq = loop {
        assert!(start.elapsed() < Duration::from_secs(10), "the plant's last state never came");
        let Some(state) = endpoint.try_receive().unwrap() else {
            std::thread::sleep(Duration::from_micros(50));
            continue;
        };
        match state.seq {
            // Answered twice: the second is a duplicate.
            10..=12 => {
                endpoint.send(&ok(&state)).unwrap();
                endpoint.send(&ok(&state)).unwrap();
            }
            // Only a sample for a state not yet published: refused, three in a row (the miss
            // limit), which is not a silence.
            20..=22 => endpoint.send(&TorqueSample { seq: u64::MAX, ..ok(&state) }).unwrap(),
            // Not answered in time: answered when the next state comes, before that one.
            30 => {}
            31 => {
                let previous = StateSample { seq: 30, ..state };
                endpoint.send(&ok(&previous)).unwrap();
                endpoint.send(&ok(&state)).unwrap();
            }
            // Never answered.
            40 => {}
            // Answered with the right seq and echo but a forged, ancient stamp: refused
            // (`bad_timestamp`), so neither timed nor late.
            50..=52 => endpoint.send(&TorqueSample { t_pub_ns: 1, ..ok(&state) }).unwrap(),
            // Answered while the plant is stopped for 20 ms in its wait, four budgets: it
            // finds the answer when it resumes, past its deadline, and applies it as
            // `answered_past_budget`; or, if its wait had timed out first, the state is late
            // and the answer an earlier state's. A torque_late miss either way.
            60 | 65 | 70 => {
                signal(&child, "STOP");
                endpoint.send(&TorqueSample::answer(&state, attitude_bridge::clock::monotonic_ns(), TORQUE_STATUS_OK, LATE_TORQUE)).unwrap();
                std::thread::sleep(Duration::from_millis(20));
                signal(&child, "CONT");
            }
            // Refused by the controller (status 1) while the plant is stopped in its wait: found
            // past the deadline, it is refused, not late; or, if the wait had timed out first,
            // late, its answer then an earlier state's. Never both.
            75 | 78 => {
                signal(&child, "STOP");
                let refused = TorqueSample::answer(&state, attitude_bridge::clock::monotonic_ns(), TORQUE_STATUS_STATE_REJECTED, [0.0; 3]);
                endpoint.send(&refused).unwrap();
                std::thread::sleep(Duration::from_millis(20));
                signal(&child, "CONT");
            }
            // The last state is never answered either: the plant ends on it.
            _ if state.is_last() => break state.seq,
            _ => endpoint.send(&ok(&state)).unwrap(),
        }
    };
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let report = read_json(&scratch.file("plant.json"));
    assert_plant_counters(&report);
    let t = &report["transport"];
    let n = |key: &str| t[key].as_u64().unwrap();
    // Whatever this machine did to the other answers' timing, each of these is counted once.
    assert_eq!(n("duplicate_answers"), 3, "{t}");
    assert_eq!(t["rejected"]["seq_future"], 3, "{t}");
    // States 30 and 40 had no answer in time; 30's came later, 40's never.
    assert!(n("late") >= 2 && n("late_answers_discarded") >= 1, "{t}");
    // The refused states 20–22 are neither late nor an outage: the controller answered.
    let refused_then = |o: &serde_json::Value| (0.195..0.235).contains(&o["from_t"].as_f64().unwrap());
    assert!(!t["outages"].as_array().unwrap().iter().any(refused_then), "refusals opened an outage: {t}");
    // The miss journal names each miss's state: 30 and 40 are torque_late, 20–22 are not.
    let journal = miss_journal(&scratch.file("misses.csv"));
    let late_seqs: Vec<u64> = journal.iter().filter(|f| f[3] == "torque_late").map(|f| f[1].parse().unwrap()).collect();
    assert!([30, 40, 60, 65, 70].iter().all(|seq| late_seqs.contains(seq)), "{journal:?}");
    // Each applied one was found past its deadline and counted so.
    let roll_torque = csv_column(&scratch.file("plant.csv"), "roll_U");
    let applied = [60, 65, 70].iter().filter(|&&seq| roll_torque[seq].1 == LATE_TORQUE[0]).count() as u64;
    assert!(applied <= n("answered_past_budget"), "{applied} answers past the deadline applied: {t}");
    // Lost is exact: this controller answered every state but 40 and the last, and the plant
    // takes the answers to earlier states in order before the next state's, so each late
    // state's answer reaches it but those two.
    assert!(late_seqs.contains(&last_seq), "the unanswered last state {last_seq} is late: {journal:?}");
    assert_eq!(n("lost"), 2, "late states {late_seqs:?}, last {last_seq}: {t}");
    assert!(!late_seqs.iter().any(|seq| (20..=22).contains(seq) || (50..=52).contains(seq)), "a refused state is no torque_late miss: {journal:?}");
    assert_eq!(t["rejected"]["bad_timestamp"], 3, "{t}");
    // Each of 75 and 78 is either refused in its wait or late, not both.
    let late_refused = [75, 78].iter().filter(|seq| late_seqs.contains(seq)).count() as u64;
    assert_eq!(t["rejected"]["controller_refused"].as_u64().unwrap() + late_refused, 2, "refused and late at once: {journal:?} {t}");
    // The forged stamps are as old as this machine's uptime (CLOCK_MONOTONIC 1 ns): had one
    // been timed, the one-way maximum would be that. A timed answer was taken in its state's
    // wait (a 5 ms budget), its one way shorter than that wait but for a stall of its thread.
    let latency = report["latency"].as_array().unwrap();
    let one_way = latency.iter().find(|h| h["name"] == "torque_one_way").unwrap();
    assert!(one_way["max_ns"].as_u64().unwrap() < 1_000_000_000, "a refused sample's stamp was timed: {one_way}");
}
