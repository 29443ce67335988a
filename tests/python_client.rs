//! The Python client of examples/python, on the `iceoryx2` package from PyPI at the Rust
//! crate's version: an external PD controller closes the loop with the plant process, and the
//! listener observes a run. The package is installed into a virtual environment under the
//! build directory on first use (or taken from ATTITUDE_RT_PYTHON).

mod common;

use attitude_closed_loop::sim_config::SimConfig;
use attitude_model::AXES;
use attitude_wire::samples::{
    StateSample, TorqueSample, STATE_FLAG_LAST, STATE_FLAG_PACED, TORQUE_STATUS_OK, TORQUE_STATUS_STATE_REJECTED, WIRE_VERSION,
};
use common::python::{assert_served, examples, python};
use common::{all_axes, assert_plant_counters, command, csv_column, one_pair_at_a_time, read_json, stderr, stdout, unique_prefix, Scratch};
use std::io::{BufRead, BufReader, Read};
use std::path::PathBuf;
use std::process::Stdio;

/// Runs the plant (`mode`, the default scenario, 5 s at 1 kHz, as docs/outside-controller.md
/// gives it) with the example PD controller; returns the plant's report and its CSV.
fn plant_with_python_pd(test: &str, mode: &str, controller_args: &[&str]) -> (serde_json::Value, String) {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new(test);
    let prefix = unique_prefix(test);
    // The interpreter first: installing it on first use outlasts the plant's wait for a controller.
    let python = python();
    let plant = command(&[
        "plant",
        "--prefix",
        &prefix,
        "--mode",
        mode,
        "--duration",
        "5",
        "--rt",
        "off",
        "--wait",
        "event",
        "--json",
        &scratch.arg("plant.json"),
        "--csv",
        &scratch.arg("plant.csv"),
        "--quiet",
    ])
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let controller = std::process::Command::new(python)
        .arg(examples().join("pd_controller.py"))
        .args(["--prefix", &prefix])
        .args(controller_args)
        .output()
        .unwrap();
    let plant = plant.wait_with_output().unwrap();
    assert_served(&controller, &plant, mode, 5001);
    let report = read_json(&scratch.file("plant.json"));
    // The CSV names the columns that would come from diagnostics as reported; none came.
    assert!(csv_column(&scratch.file("plant.csv"), "roll_reported_d_hat").iter().all(|(_, v)| v.is_nan()));
    (report, std::fs::read_to_string(scratch.file("plant.csv")).unwrap())
}

/// Every row of a plant CSV as its values by column name.
type Rows = Vec<std::collections::HashMap<String, f64>>;

/// The example PD law's torque answering row `k` of a plant CSV when the state it answered
/// before was row `prev` (`None`: none), computed here with the f64 operations of pd_law.py in
/// its order: per axis ψ2' + kp(ψ1 − x1) + kd(ψ2 − x2) times the nominal I/l, within the
/// torque limit, where ψ2' is the two reference rates' difference over dt (0 for the first
/// state). The states carry the truth (no sensor fault) and the reference of the CSV's row.
fn pd_torque(rows: &Rows, k: usize, prev: Option<usize>) -> [f64; 3] {
    let (kp, kd, dt) = (400.0, 40.0, 1_000_000.0 * 1e-9);
    let config = SimConfig::default();
    let airframe = &config.plant.airframe;
    let (inertia, arm, limit) = ([airframe.ix, airframe.iy, airframe.iz], airframe.arm_length, config.actuation.torque_limit);
    let rate = |row: usize| [0, 1, 2].map(|i| rows[row][&format!("{}_psi2", AXES[i].name())]);
    let accel = prev.map_or([0.0; 3], |p| [0, 1, 2].map(|i| (rate(k)[i] - rate(p)[i]) / dt));
    [0, 1, 2].map(|i| {
        let (a, row) = (AXES[i].name(), &rows[k]);
        let wanted = accel[i] + kp * (row[&format!("{a}_psi1")] - row[&format!("{a}_x1")]) + kd * (rate(k)[i] - row[&format!("{a}_x2")]);
        (-limit).max(limit.min(wanted * inertia[i] / arm))
    })
}

/// The torque the plant applied at every sample of its CSV.
fn applied_torques(csv: &str) -> Vec<[f64; 3]> {
    csv_rows(csv).iter().map(|row| [0, 1, 2].map(|i| row[&format!("{}_U", AXES[i].name())])).collect()
}

/// Every row of a CSV as its values by column name.
fn csv_rows(csv: &str) -> Rows {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines.map(|l| header.iter().zip(l.split(',')).map(|(h, v)| (h.to_string(), v.parse().unwrap_or(f64::NAN))).collect()).collect()
}

/// How the plant's applied torques compare with the PD law's answers to the same states:
/// (samples that applied another torque, each the miss policy's: the torque before, held, or
/// zero; samples whose answer equals what the miss policy would have applied, where a
/// replacement cannot be told from the answer). A real-time plant's subscriber keeps the
/// newest states: a controller that fell behind never saw some, and answered the next one
/// after an older state than the row before it, which a replaced row may have been.
fn replaced_samples(csv: &str) -> (u64, u64) {
    let (rows, applied) = (csv_rows(csv), applied_torques(csv));
    let bits = |t: &[f64; 3]| t.map(f64::to_bits);
    let (mut replaced, mut alike, mut answered) = (0, 0, None::<usize>);
    for k in 0..applied.len() {
        let before = if k > 0 { applied[k - 1] } else { [0.0; 3] };
        let pd = pd_torque(&rows, k, k.checked_sub(1));
        alike += u64::from(bits(&pd) == bits(&before) || pd == [0.0; 3]);
        // The law's state before this one: the row before, or one the rows replaced since the
        // last answered row skipped.
        let earliest = answered.unwrap_or(0);
        let skipped = (earliest..k.saturating_sub(1)).map(Some).chain(answered.is_none().then_some(None));
        let fresh = bits(&applied[k]) == bits(&pd) || skipped.into_iter().any(|p| bits(&applied[k]) == bits(&pd_torque(&rows, k, p)));
        if fresh {
            answered = Some(k);
        } else {
            let held = bits(&applied[k]) == bits(&before);
            assert!(held || applied[k] == [0.0; 3], "sample {k}: applied {:?}, the law's answer {:?}", applied[k], pd);
            replaced += 1;
        }
    }
    (replaced, alike)
}

/// What both modes share: every state answered, nothing rejected, the controller named, and
/// the plant's verdict from its own truth passed; nothing reported, so nothing cross-checked.
fn assert_judged_and_passed(report: &serde_json::Value) {
    let t = &report["transport"];
    assert_eq!(t["answered"], 5001, "{t}");
    let rejected: u64 = t["rejected"].as_object().unwrap().values().map(|v| v.as_u64().unwrap()).sum();
    assert_eq!(rejected, 0, "{t}");
    assert_eq!(report["controller"], "pd");
    assert!(["pd_controller.py", "pd_answer.c"].contains(&report["controller_identity"]["name"].as_str().unwrap()), "{report}");
    assert_eq!(t["identities_received"], 1, "{t}");
    assert_eq!(report["diverged"], false);
    assert_eq!(report["reported_samples"], 0);
    for axis in ["roll", "pitch", "yaw"] {
        let (judged, reported) = (&report["axes"][axis], &report["reported_by_controller"][axis]);
        assert_eq!((judged["barrier_violated"].as_bool(), judged["angle_within_limit"].as_bool()), (Some(false), Some(true)), "{axis}: {judged}");
        assert!(
            judged.get("do_rmse").is_none() && reported["do_rmse"].is_null() && reported["reported_lambda1_disagreements"].is_null(),
            "{reported}"
        );
    }
}

#[test]
fn the_python_pd_example_passes_the_plants_verdict_in_lockstep_and_in_real_time() {
    let (lockstep, lockstep_csv) = plant_with_python_pd("python-pd-lockstep", "lockstep", &[]);
    assert_judged_and_passed(&lockstep);
    // Every torque applied is the documented law's answer to its state, bit for bit.
    assert_eq!(replaced_samples(&lockstep_csv).0, 0);
    // A republish needs a silence of the lockstep window (100 ms of wall time): a Python peer
    // takes far less per state, so a republished state is one the plant reported an outage
    // of, at least that long.
    let t = &lockstep["transport"];
    let outages = t["outages"].as_array().unwrap();
    assert!(outages.iter().all(|o| o["wall_s"].as_f64().unwrap() >= 0.1), "{t}");
    if outages.is_empty() {
        assert_eq!(t["republished"], 0, "{t}");
    }

    let (realtime, realtime_csv) = plant_with_python_pd("python-pd-realtime", "realtime", &[]);
    assert_plant_counters(&realtime);
    let t = &realtime["transport"];
    assert_eq!((t["published"].as_u64(), t["duplicate_answers"].as_u64()), (Some(5001), Some(0)), "{t}");
    assert_eq!(realtime["controller_identity"]["name"], "pd_controller.py");
    // Whether an answer is late is this VM's timing; what the plant did with it is not: every
    // late answer's torque was replaced by the miss policy's, and every other sample applied
    // the law's answer to its own state, bit for bit, whatever came late before it.
    // A replacement that equals the law's answer (zero at the first sample, whose state is its
    // reference) cannot be told from it: those are counted apart.
    assert_eq!(realtime["torques_replaced"], t["late"], "{t}");
    let late = t["late"].as_u64().unwrap();
    let (replaced, alike) = replaced_samples(&realtime_csv);
    assert!(replaced <= late && late <= replaced + alike, "{replaced} samples replaced, {alike} alike, {late} late: {t}");
    // With every torque fresh the plant integrated exactly the lockstep run.
    if t["late"] == 0 {
        assert_judged_and_passed(&realtime);
        assert_eq!(all_axes(&realtime), all_axes(&lockstep));
    }
}

/// Builds examples/c/pd_answer.c as a shared library in `scratch`.
fn build_c_pd(scratch: &Scratch) -> PathBuf {
    let library = scratch.file("libpd_answer.so");
    let compiler = std::env::var("CC").unwrap_or_else(|_| "cc".to_string());
    let source = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/c/pd_answer.c");
    let include = concat!(env!("CARGO_MANIFEST_DIR"), "/wire/include");
    let built = std::process::Command::new(&compiler)
        .args(["-std=c11", "-Wall", "-Werror", "-O2", "-shared", "-fPIC", "-I", include, "-o"])
        .arg(&library)
        .arg(&source)
        .arg("-lm")
        .output()
        .unwrap_or_else(|e| panic!("cannot run the C compiler {compiler}: {e}"));
    assert!(built.status.success(), "{}", stderr(&built));
    library
}

#[test]
fn the_c_pd_example_answers_as_the_python_one_bit_for_bit() {
    let scratch = Scratch::new("c_pd");
    let library = build_c_pd(&scratch);
    let (python, _) = plant_with_python_pd("python-pd-law", "lockstep", &[]);
    let (c, _) = plant_with_python_pd("c-pd-law", "lockstep", &["--c-law", library.to_str().unwrap()]);
    assert_judged_and_passed(&c);
    assert_eq!(c["controller_identity"]["name"], "pd_answer.c");
    assert_eq!(all_axes(&c), all_axes(&python), "the C law is the Python law, operation for operation");
}

#[test]
fn the_python_module_has_the_rust_wire_layout() {
    use attitude_wire::samples::{IdentitySample, StateSample, IDENTITY_TYPE_NAME, STATE_TYPE_NAME, WIRE_VERSION};
    use core::mem::{offset_of, size_of};
    let script = "import ctypes, attitude_rt_wire as w\n\
        print(w.WIRE_VERSION, ctypes.sizeof(w.StateSample), w.StateSample.reference_angle.offset, w.StateSample.arm_length.offset, \
        ctypes.sizeof(w.IdentitySample), w.IdentitySample.summary.offset, w.StateSample.type_name(), w.IdentitySample.type_name())";
    let out = std::process::Command::new(python()).current_dir(examples()).args(["-c", script]).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let expected = format!(
        "{WIRE_VERSION} {} {} {} {} {} {STATE_TYPE_NAME} {IDENTITY_TYPE_NAME}",
        size_of::<StateSample>(),
        offset_of!(StateSample, reference_angle),
        offset_of!(StateSample, arm_length),
        size_of::<IdentitySample>(),
        offset_of!(IdentitySample, summary)
    );
    assert_eq!(stdout(&out).trim(), expected);
}

#[test]
fn the_python_module_has_the_rust_quadrotor_layout() {
    use attitude_wire::quadrotor::*;
    use core::mem::{offset_of, size_of};
    let script = "import ctypes, attitude_rt_wire as w\n\
        q, r, d = w.QuadrotorStateSample, w.RotorSample, w.FlightDiagnosticsSample\n\
        print(ctypes.sizeof(q), q.euler.offset, q.applied_rotors.offset, q.reference_attitude.offset, q.spin.offset, q.layout.offset, \
        q.fix_seq.offset, q.fix_yaw.offset, ctypes.sizeof(r), r.omega.offset, ctypes.sizeof(d), d.thrust.offset, d.estimate.offset, \
        q.type_name(), r.type_name(), d.type_name(), w.QUADROTOR_WIRE_VERSION, w.QUAD_FLAG_IMU, w.QUAD_FLAG_ATTITUDE, w.QUAD_FLAG_FIX, \
        w.MIXER_ROTOR1_AT_LIMIT)";
    let out = std::process::Command::new(python()).current_dir(examples()).args(["-c", script]).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let expected = format!(
        "{} {} {} {} {} {} {} {} {} {} {} {} {} {QUADROTOR_STATE_TYPE_NAME} {ROTOR_TYPE_NAME} {FLIGHT_DIAGNOSTICS_TYPE_NAME} \
         {QUADROTOR_WIRE_VERSION} {QUAD_FLAG_IMU} {QUAD_FLAG_ATTITUDE} {QUAD_FLAG_FIX} {MIXER_ROTOR1_AT_LIMIT}",
        size_of::<QuadrotorStateSample>(),
        offset_of!(QuadrotorStateSample, euler),
        offset_of!(QuadrotorStateSample, applied_rotors),
        offset_of!(QuadrotorStateSample, reference_attitude),
        offset_of!(QuadrotorStateSample, spin),
        offset_of!(QuadrotorStateSample, layout),
        offset_of!(QuadrotorStateSample, fix_seq),
        offset_of!(QuadrotorStateSample, fix_yaw),
        size_of::<RotorSample>(),
        offset_of!(RotorSample, omega),
        size_of::<FlightDiagnosticsSample>(),
        offset_of!(FlightDiagnosticsSample, thrust),
        offset_of!(FlightDiagnosticsSample, estimate),
    );
    assert_eq!(stdout(&out).trim(), expected);
}

#[test]
fn the_python_listener_prints_live_samples_of_a_run() {
    let _pair = one_pair_at_a_time();
    let prefix = unique_prefix("python-listener");
    let mut listener = std::process::Command::new(python())
        .arg(examples().join("listener.py"))
        // It stops when both processes' last statistics snapshots arrive; the duration is only
        // there to end it if they never come.
        .args(["--prefix", &prefix, "--duration", "60"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The listener prints its first line once it subscribes; a run started before that would
    // publish its first samples to nobody.
    let mut listener_out = BufReader::new(listener.stdout.take().unwrap());
    let mut first = String::new();
    listener_out.read_line(&mut first).unwrap();
    assert!(first.starts_with("listening on"), "{first}");
    let scratch = Scratch::new("python_listener");
    let run = command(&[
        "run",
        "--prefix",
        &prefix,
        "--mode",
        "realtime",
        "--duration",
        "10",
        "--wait",
        "hybrid",
        "--rt",
        "off",
        "--controller-json",
        &scratch.arg("controller.json"),
    ])
    .output()
    .unwrap();
    let mut printed = String::new();
    listener_out.read_to_string(&mut printed).unwrap();
    let listener = listener.wait_with_output().unwrap();
    assert!(run.status.success(), "{}", stderr(&run));
    assert!(listener.status.success(), "{}", stderr(&listener));
    let lines: Vec<String> = printed.lines().filter(|l| l.starts_with("t+")).map(str::to_string).collect();
    assert!(lines.len() >= 2, "{lines:?}");
    for line in &lines {
        assert!(line.contains("states") && line.contains("angle [") && line.contains("U [") && line.contains("diagnostics"), "{line}");
    }
    // From the second line on it has the processes' own statistics (P/stats), as the monitor.
    for line in &lines[1..] {
        assert!(
            line.contains("round trip p50") && line.contains("plant misses: own_overrun") && line.contains("controller misses: own_overrun"),
            "{line}"
        );
    }
    // Every diagnostics sample the controller published in a 10 s run at 1 kHz reached the
    // observer: none dropped. The listener stayed until the loop ended (it saw both ended
    // snapshots, which each process publishes after its loop, and drained what was left); the
    // subscriber buffers a second, so only a pause of the listener longer than that (it
    // prints its longest) loses samples.
    let total = printed.lines().find(|l| l.starts_with("total:")).map(str::to_string).unwrap_or_default();
    assert!(total.ends_with("stopped: the loop ended"), "the listener did not see both processes end: {total}");
    let seen: u64 = total.split_whitespace().nth(2).and_then(|v| v.trim_end_matches(',').parse().ok()).unwrap_or(0);
    let published = read_json(&scratch.file("controller.json"))["diagnostics_published"].as_u64().unwrap();
    // A stall of this VM can end the real-time run early (a diverged run ends as it should):
    // whatever the controller published, the listener must have seen all of it.
    assert!(published > 0, "published nothing:\n{}", stdout(&run));
    assert_eq!(seen, published, "{total}; the controller published {published}");
}

/// One case of the answering rules (docs/wire-format.md, "Answering rules"): a state and the
/// answer the rules give it, `None` for no answer, else its status (the answer's seq and echo
/// are the state's).
struct RuleCase {
    rule: &'static str,
    state: StateSample,
    status: Option<u32>,
}

/// The states of the rule list in an order that plays each rule once or more, and what each
/// must get.
fn rule_cases() -> Vec<RuleCase> {
    let now = attitude_bridge::clock::monotonic_ns();
    let state = |seq: u64, roll: f64| StateSample {
        seq,
        t_sim_ns: seq * 1_000_000,
        t_pub_ns: now,
        period_ns: 1_000_000,
        angle: [roll, 0.02, 0.03],
        setpoint: [0.3, 0.25, 0.2],
        reference_angle: [0.01, 0.0, 0.0],
        barrier: [0.05, 0.035, 0.01],
        angle_limit: [0.5, 0.4, 0.3],
        torque_limit: [5.0; 3],
        inertia: [0.00469, 0.00476, 0.00882],
        arm_length: 0.225,
        ..StateSample::blank()
    };
    let republished = StateSample { t_pub_ns: now + 1_000, ..state(1, 0.011) };
    vec![
        RuleCase { rule: "R6 first state", state: state(0, 0.01), status: Some(TORQUE_STATUS_OK) },
        RuleCase { rule: "R2 non-finite", state: state(1, f64::NAN), status: Some(TORQUE_STATUS_STATE_REJECTED) },
        RuleCase { rule: "R2 another version", state: StateSample { version: 2, ..state(2, 0.01) }, status: Some(TORQUE_STATUS_STATE_REJECTED) },
        RuleCase { rule: "R6 after refusals: none was stepped on", state: state(1, 0.011), status: Some(TORQUE_STATUS_OK) },
        RuleCase { rule: "R3 republished in lockstep", state: republished, status: Some(TORQUE_STATUS_OK) },
        RuleCase { rule: "R3 republished by a paced plant", state: StateSample { flags: STATE_FLAG_PACED, ..republished }, status: None },
        RuleCase { rule: "R2 angle out of range (no new plant)", state: state(0, 2.0), status: Some(TORQUE_STATUS_STATE_REJECTED) },
        RuleCase { rule: "R5 out of order", state: state(1, 0.012), status: None },
        RuleCase { rule: "R4 a new plant", state: state(0, 0.013), status: Some(TORQUE_STATUS_OK) },
        RuleCase { rule: "R2 no period", state: StateSample { period_ns: 0, ..state(3, 0.01) }, status: Some(TORQUE_STATUS_STATE_REJECTED) },
        RuleCase { rule: "R7 the last state", state: StateSample { flags: STATE_FLAG_LAST, ..state(2, 0.014) }, status: Some(TORQUE_STATUS_OK) },
    ]
}

/// What the example controllers (Python, and C through ctypes) answer to each state, as JSON:
/// per state a list of one answer per controller (`null`: none).
fn example_answers(states: &[StateSample], library: &std::path::Path) -> Vec<serde_json::Value> {
    let script = "import json, sys\n\
        from attitude_rt_wire import StateSample\n\
        from pd_law import PdController, CPdController\n\
        controllers = [PdController(400.0, 40.0), CPdController(sys.argv[1], 400.0, 40.0)]\n\
        for line in sys.stdin:\n\
        \x20   state = StateSample.from_buffer_copy(bytes.fromhex(line.strip()))\n\
        \x20   answers = [c.answer(state, state.t_pub_ns + 5) for c in controllers]\n\
        \x20   print(json.dumps([None if a is None else [a.version, a.status, a.seq, a.state_t_pub_ns, a.t_pub_ns, [repr(u) for u in a.torque]] for a in answers]))\n";
    let mut child = std::process::Command::new(python())
        .current_dir(examples())
        .args(["-c", script])
        .arg(library)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let input: String =
        states.iter().map(|s| format!("{}\n", bytemuck::bytes_of(s).iter().map(|b| format!("{b:02x}")).collect::<String>())).collect();
    std::io::Write::write_all(child.stdin.as_mut().unwrap(), input.as_bytes()).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    stdout(&out).lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

/// What our controller process answers to each state, played by hand on the plant's side: a
/// state that gets no answer is followed only once the controller's live statistics show it
/// received it, so that no state is superseded (R1) and each answer is the one to its state.
fn our_answers(cases: &[RuleCase]) -> (Vec<Option<TorqueSample>>, serde_json::Value) {
    let scratch = Scratch::new("rules_ours");
    let prefix = unique_prefix("rules");
    let (controller, mut plant) = common::controller_and_hand_plant(&prefix, &scratch.arg("controller.json"));
    let mut answers = Vec::new();
    for (i, case) in cases.iter().enumerate() {
        plant.send(&case.state).unwrap();
        if case.status.is_none() {
            common::await_controller(&prefix, case.rule, |s| s.cycles > i as u64);
            answers.push(None);
            continue;
        }
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
        let answer = loop {
            if let Some(answer) = plant.try_receive().unwrap() {
                break answer;
            }
            assert!(std::time::Instant::now() < deadline, "{}: no answer", case.rule);
            std::thread::sleep(std::time::Duration::from_micros(100));
        };
        answers.push(Some(answer));
    }
    let out = controller.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(plant.try_receive().unwrap().is_none(), "an answer to a state the rules leave unanswered");
    (answers, read_json(&scratch.file("controller.json")))
}

#[test]
fn the_answering_rules_are_one_list_kept_by_every_controller() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("rules");
    let cases = rule_cases();
    let states: Vec<StateSample> = cases.iter().map(|c| c.state).collect();
    let examples = example_answers(&states, &build_c_pd(&scratch));
    let (ours, report) = our_answers(&cases);
    assert_eq!(report["superseded"], 0, "{report}");
    for ((case, example), our) in cases.iter().zip(&examples).zip(&ours) {
        let [python, c] = [&example[0], &example[1]];
        assert_eq!(python, c, "{}: the C example answers as the Python one, bit for bit", case.rule);
        match case.status {
            None => {
                assert!(python.is_null() && our.is_none(), "{}: answered, python {python}, ours {our:?}", case.rule);
            }
            Some(status) => {
                let s = &case.state;
                let expected = serde_json::json!([WIRE_VERSION, status, s.seq, s.t_pub_ns, s.t_pub_ns + 5]);
                assert_eq!(python.as_array().unwrap()[..5], expected.as_array().unwrap()[..], "{}: python {python}", case.rule);
                let our = our.unwrap_or_else(|| panic!("{}: ours did not answer", case.rule));
                assert_eq!((our.version, our.status, our.seq, our.state_t_pub_ns), (WIRE_VERSION, status, s.seq, s.t_pub_ns), "{}", case.rule);
                if status == TORQUE_STATUS_STATE_REJECTED {
                    assert_eq!(our.torque, [0.0; 3], "{}", case.rule);
                    assert_eq!(python[5], serde_json::json!(["0.0", "0.0", "0.0"]), "{}", case.rule);
                }
            }
        }
    }
    // R3: the republished state got the torque of the state it repeats, from each controller.
    let (first, again) = (3, 4);
    assert_eq!(examples[first][0][5], examples[again][0][5]);
    assert_eq!(ours[first].unwrap().torque, ours[again].unwrap().torque);
    assert_eq!(report["reanswered"], 1, "{report}");
    assert_eq!(report["restarts"], 1, "{report}");
}

#[test]
fn a_recording_names_the_outside_controller_it_judged_and_resim_will_not_pass_ours_off_as_it() {
    let scratch = Scratch::new("record_outside");
    let prefix = unique_prefix("record-outside");
    let file = scratch.arg("plant.mcap");
    {
        let _pair = one_pair_at_a_time();
        // The interpreter first: installing it on first use outlasts the plant's wait for a controller.
        let python = python();
        let plant = command(&["plant", "--prefix", &prefix, "--duration", "0.5", "--rt", "off", "--wait", "event", "--record", &file, "--quiet"])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let controller = std::process::Command::new(python).arg(examples().join("pd_controller.py")).args(["--prefix", &prefix]).output().unwrap();
        let plant = plant.wait_with_output().unwrap();
        assert!(controller.status.success() && plant.status.success(), "{}{}", stderr(&controller), stderr(&plant));
    }
    let inspect = common::attitude_rt(&["inspect", &file]);
    assert!(inspect.status.success(), "{}", stderr(&inspect));
    assert!(stdout(&inspect).contains("judged controller: pd_controller.py (law pd, version 1)"), "{}", stdout(&inspect));
    assert!(stdout(&inspect).contains("/plant/identity"), "{}", stdout(&inspect));
    // Our law in its place would be a different run: refused, naming who was judged.
    let refused = common::attitude_rt(&["replay", "--resim", &file]);
    assert_eq!(refused.status.code(), Some(2), "{}", stdout(&refused));
    assert!(stderr(&refused).contains("pd_controller.py") && stderr(&refused).contains("--controller"), "{}", stderr(&refused));
    let substitute = common::attitude_rt(&["replay", "--resim", &file, "--controller", "bsmc"]);
    assert!(substitute.status.success(), "{}", stderr(&substitute));
    let out = stdout(&substitute);
    assert!(out.contains("re-simulated with our bsmc as a substitute for it"), "{out}");
    assert!(out.contains("judged in the recorded run: controller pd_controller.py"), "{out}");
    let recorded = out.split("the recorded run, judged again").nth(1).unwrap();
    assert!(recorded.lines().nth(1).is_some_and(|l| l.starts_with("controller pd ")), "{recorded}");
}
