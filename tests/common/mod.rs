//! Helpers shared by the integration tests that run the `attitude-rt` program.

#![allow(dead_code)]

pub mod python;
pub mod recording;

use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::{Mutex, MutexGuard};

/// Runs `attitude-rt` with `args` to completion.
pub fn attitude_rt(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_attitude-rt")).args(args).output().expect("attitude-rt starts")
}

/// A command for `attitude-rt` with `args`, not yet started.
pub fn command(args: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_attitude-rt"));
    cmd.args(args);
    cmd
}

/// Starts `attitude-rt` with `args`, its output discarded and its errors kept.
pub fn spawn(args: &[&str]) -> std::process::Child {
    command(args).stdout(std::process::Stdio::null()).stderr(std::process::Stdio::piped()).spawn().unwrap()
}

/// Sends signal `name` (`STOP`, `CONT`, `TERM`, …) to `child`.
pub fn signal(child: &std::process::Child, name: &str) {
    let status = Command::new("kill").args([&format!("-{name}"), &child.id().to_string()]).status().unwrap();
    assert!(status.success());
}

/// Waits until the live statistics of the plant on `prefix` (default domain) show what the test
/// waits for, `until`: a test acts on a loop once the loop is where the test needs it, never
/// after a guessed time. Panics after 30 s, naming `what`.
pub fn await_plant(
    prefix: &str,
    what: &str,
    until: impl Fn(&attitude_wire::statistics::StatsSample) -> bool,
) -> attitude_wire::statistics::StatsSample {
    await_stats(prefix, attitude_wire::statistics::ROLE_PLANT, what, until)
}

/// Waits as [`await_plant`] does for the controller on `prefix`.
pub fn await_controller(
    prefix: &str,
    what: &str,
    until: impl Fn(&attitude_wire::statistics::StatsSample) -> bool,
) -> attitude_wire::statistics::StatsSample {
    await_stats(prefix, attitude_wire::statistics::ROLE_CONTROLLER, what, until)
}

/// Waits until the live statistics of the process of `role` on `prefix` show `until`.
fn await_stats(
    prefix: &str,
    role: u32,
    what: &str,
    until: impl Fn(&attitude_wire::statistics::StatsSample) -> bool,
) -> attitude_wire::statistics::StatsSample {
    use attitude_bridge::stats::StatsSubscriber;
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    // The service keeps the last snapshot for a late subscriber: one of an earlier plant on
    // the prefix (killed, or ended) is not the one waited for.
    let started_ns = attitude_bridge::clock::monotonic_ns();
    let mut subscriber = None;
    while std::time::Instant::now() < deadline {
        subscriber = subscriber.or_else(|| StatsSubscriber::<iceoryx2::prelude::ipc::Service>::open("", prefix).ok());
        if let Some(s) = &subscriber {
            while let Ok(Some(snapshot)) = s.try_receive() {
                if snapshot.role == role && snapshot.t_pub_ns >= started_ns && until(&snapshot) {
                    return snapshot;
                }
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    panic!("the process of role {role} on {prefix} never showed {what} within 30 s");
}

/// Waits until the plant on `prefix` has published `cycles` states.
pub fn await_plant_cycles(prefix: &str, cycles: u64) {
    await_plant(prefix, &format!("{cycles} cycles"), |s| s.cycles >= cycles);
}

/// Waits until the plant on `prefix` has taken `answers` answers of its controller (its round
/// trips): a real-time plant publishes whether or not a controller this machine holds back
/// keeps up, so its cycles alone say nothing of what the controller saw.
pub fn await_plant_answers(prefix: &str, answers: u64) {
    await_plant(prefix, &format!("{answers} answers"), |s| s.histogram("round_trip").is_some_and(|h| h.total.count >= answers));
}

/// The standard error of a finished process, as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The standard output of a finished process, as text.
pub fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A per-test scratch directory, removed when the test ends.
pub struct Scratch(PathBuf);

impl Scratch {
    /// A fresh directory named after the test and this process.
    pub fn new(test: &str) -> Scratch {
        let dir = std::env::temp_dir().join(format!("attitude-rt-test-{}-{test}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }

    /// A path inside the directory.
    pub fn file(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// A path inside the directory, as a string argument.
    pub fn arg(&self, name: &str) -> String {
        self.file(name).to_str().unwrap().to_string()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A service prefix no other test or run uses.
pub fn unique_prefix(test: &str) -> String {
    format!("attitude-rt-test/{}/{test}", std::process::id())
}

static PROCESS_PAIRS: Mutex<()> = Mutex::new(());

/// Serializes the tests of one binary that start process pairs: two busy-polling pairs on two
/// cores would wait out each other's time slices.
pub fn one_pair_at_a_time() -> MutexGuard<'static, ()> {
    PROCESS_PAIRS.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Reads a JSON file.
pub fn read_json(path: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The plant report's per-axis numbers as `sim` writes them: `axes` (judged) with
/// `reported_by_controller` merged back in.
#[allow(dead_code)]
pub fn all_axes(plant: &serde_json::Value) -> serde_json::Value {
    let mut axes = plant["axes"].clone();
    for (name, reported) in plant["reported_by_controller"].as_object().expect("a plant report groups the reported numbers") {
        let axis = axes[name.as_str()].as_object_mut().expect("an axis object");
        axis.extend(reported.as_object().unwrap().clone());
    }
    axes
}

/// Asserts that the plant's CSV holds the samples of `sim`'s bit for bit: the same rows, and
/// the same header but for the columns from the diagnostics, named as reported in the plant's.
#[allow(dead_code)]
pub fn assert_same_samples(plant_csv: &std::path::Path, sim_csv: &std::path::Path) {
    let (plant, sim) = (std::fs::read_to_string(plant_csv).unwrap(), std::fs::read_to_string(sim_csv).unwrap());
    let (plant_header, plant_rows) = plant.split_once('\n').unwrap();
    let (sim_header, sim_rows) = sim.split_once('\n').unwrap();
    assert!(plant_rows == sim_rows, "{} and {}: the samples differ", plant_csv.display(), sim_csv.display());
    let renamed: Vec<String> = sim_header
        .split(',')
        .map(|column| match column.split_once('_') {
            Some((axis, "d")) => format!("{axis}_d_from_reported"),
            Some((axis, name)) if ["u_bar", "d_hat", "H1", "H2", "h1", "h2", "xi_hat1", "xi_hat2"].contains(&name) => {
                format!("{axis}_reported_{name}")
            }
            _ => column.to_string(),
        })
        .collect();
    assert_eq!(plant_header, renamed.join(","));
}

/// Column `name` of a CSV written by `sim` or the plant, with the time column: (t, value).
pub fn csv_column(path: &std::path::Path, name: &str) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let index = lines.next().unwrap().split(',').position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    lines
        .map(|l| {
            // A column the controller did not report is empty: NaN here.
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap_or(f64::NAN)).collect();
            (v[0], v[index])
        })
        .collect()
}

/// The lines of a miss journal (`--miss-log`), split into their fields, after checking its
/// header and each line's field count.
pub fn miss_journal(path: &std::path::Path) -> Vec<Vec<String>> {
    let header = attitude_rt::processes::JOURNAL_HEADER;
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(header));
    lines
        .map(|line| {
            let fields: Vec<String> = line.split(',').map(str::to_string).collect();
            assert_eq!(fields.len(), header.split(',').count(), "{line}");
            fields
        })
        .collect()
}

/// The count of one miss kind (`torque_late`, …) in a process report.
pub fn miss_count(report: &serde_json::Value, kind: &str) -> u64 {
    report["misses"]["kinds"][kind]["count"].as_u64().unwrap_or_else(|| panic!("no miss kind {kind}: {}", report["misses"]))
}

fn count(v: &serde_json::Value) -> u64 {
    v.as_u64().unwrap_or_else(|| panic!("not a count: {v}"))
}

fn sum(v: &serde_json::Value) -> u64 {
    v.as_object().unwrap().values().map(count).sum()
}

/// Checks that a run's JSON gives the tracking verdict its printed report ends on, and our
/// law's settings only where this process ran our law (`sim`, not the plant process).
pub fn assert_tracking_verdict(report: &serde_json::Value, printed: &str, ran_our_law: bool) {
    let verdict = &report["tracking_verdict"];
    let pass = verdict["pass"].as_bool().unwrap_or_else(|| panic!("no tracking_verdict: {report}"));
    let line = printed.lines().rev().find(|l| l.starts_with("tracking verdict")).unwrap_or_else(|| panic!("no verdict line: {printed}"));
    assert_eq!(line.starts_with("tracking verdict PASS"), pass, "{line} against {verdict}");
    for axis in verdict["failed_axes"].as_array().unwrap() {
        assert!(line.contains(axis.as_str().unwrap()), "{line} against {verdict}");
    }
    assert_eq!(verdict["failed_axes"].as_array().unwrap().is_empty(), pass, "{verdict}");
    assert!(report.get("adapt").is_none() && report.get("epsilon").is_none(), "law settings at the top level: {report}");
    assert_eq!(report["law_settings"]["adapt"].is_string(), ran_our_law, "{}", report["law_settings"]);
}

/// Checks the identities of the plant's counters (docs/wire-format.md, "Counters").
pub fn assert_plant_counters(report: &serde_json::Value) {
    let t = &report["transport"];
    let rejected = sum(&t["rejected"]);
    assert_eq!(
        count(&t["received"]),
        count(&t["answered"]) + rejected + count(&t["late_answers_discarded"]) + count(&t["duplicate_answers"]) + count(&t["torques_dropped"]),
        "received = answered + rejected + late_answers_discarded + duplicate_answers + torques_dropped: {t}"
    );
    assert_eq!(count(&t["answered"]) + count(&t["held"]) + count(&t["zeroed"]), count(&report["samples"]), "answered + held + zeroed = samples: {t}");
    assert_eq!(count(&t["held"]) + count(&t["zeroed"]), count(&report["torques_replaced"]), "held + zeroed = torques_replaced");
    assert_eq!(count(&t["lost"]), count(&t["late"]) - count(&t["late_answers_discarded"]), "lost = late - late_answers_discarded: {t}");
    if t["mode"] == "lockstep" {
        assert_eq!(count(&t["late"]), 0, "lockstep has no late torques: {t}");
    }
    assert_eq!(
        miss_count(report, "torque_late"),
        count(&t["late"]) + count(&t["answered_past_budget"]),
        "every state whose answer was not in the budget is one torque_late miss, and nothing else is: {t}"
    );
    assert!(count(&t["answered_past_budget"]) <= count(&t["answered"]), "{t}");
    assert_timed_answers(report);
    assert_classes_add_up(report);
}

/// Only valid answers to the awaited state are timed: every torque received but those refused
/// (on the wire, or for their values) and those to an earlier state. So lockstep times
/// `received − Σ rejected`; real time also leaves out `duplicate_answers` and
/// `late_answers_discarded`. A torque a link fault then drops or delays was received
/// valid: it is timed. A refused sample feeds no latency figure.
fn assert_timed_answers(report: &serde_json::Value) {
    let t = &report["transport"];
    let valid = count(&t["received"]) - sum(&t["rejected"]);
    let latency = report["latency"].as_array().unwrap();
    let round_trip = latency.iter().find(|h| h["name"] == "round_trip").unwrap_or_else(|| panic!("no round_trip: {latency:?}"));
    let n = count(&round_trip["count"]);
    if t["mode"] == "lockstep" {
        assert_eq!(n, valid, "lockstep times every valid answer and nothing else: {t} {round_trip}");
    } else {
        let timed = valid - count(&t["duplicate_answers"]) - count(&t["late_answers_discarded"]);
        assert_eq!(n, timed, "real time times every valid answer to its awaited state: {t}");
    }
}

/// Every miss is charged to exactly one class (docs/wire-format.md, "Misses").
fn assert_classes_add_up(report: &serde_json::Value) {
    let verdict = &report["verdict"];
    assert_eq!(sum(&verdict["classes"]), count(&verdict["misses"]), "classes add up to the misses: {verdict}");
    assert_eq!(count(&verdict["misses"]), count(&report["misses"]["total"]), "the verdict counts every miss: {verdict}");
}

/// Checks the identities of the controller's counters (docs/wire-format.md, "Counters").
pub fn assert_controller_counters(report: &serde_json::Value) {
    let out_of_order = count(&report["rejected"]["out_of_order"]);
    let rejected = sum(&report["rejected"]);
    assert_eq!(
        count(&report["received"]),
        count(&report["published"]) + count(&report["superseded"]) + out_of_order,
        "received = published + superseded + out_of_order: {report}"
    );
    assert_eq!(
        count(&report["published"]),
        count(&report["diagnostics_published"]) + count(&report["step_refused"]) + rejected - out_of_order + count(&report["reanswered"]),
        "published = diagnostics_published + step_refused + rejected states + reanswered: {report}"
    );
    assert_classes_add_up(report);
}

/// A controller process on `prefix` writing its report to `json`, and a plant endpoint of this
/// test connected to it: for tests that play the plant by hand.
pub fn controller_and_hand_plant(
    prefix: &str,
    json: &str,
) -> (std::process::Child, attitude_bridge::transport::PlantEndpoint<iceoryx2::prelude::ipc::Service>) {
    let controller = command(&["controller", "--prefix", prefix, "--wait", "event", "--rt", "off", "--quiet", "--json", json])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let plant =
        attitude_bridge::transport::PlantEndpoint::<iceoryx2::prelude::ipc::Service>::open(prefix, attitude_bridge::transport::WakeUps::Ignore)
            .unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
    while !plant.peer_connected() {
        assert!(std::time::Instant::now() < deadline, "controller never connected");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    (controller, plant)
}
