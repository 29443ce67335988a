//! The Python client of examples/python, on the `iceoryx2` package from PyPI at the Rust
//! crate's version: an external PD controller closes the loop with the plant process, and the
//! listener observes a run. The package is installed into a virtual environment under the
//! build directory on first use (or taken from ATTITUDE_RT_PYTHON).

mod common;

use common::{command, csv_column, one_pair_at_a_time, read_json, stderr, stdout, unique_prefix, Scratch};
use std::io::{BufRead, BufReader, Read};
use std::path::PathBuf;
use std::process::Stdio;
use std::sync::OnceLock;

/// The iceoryx2 version of the Rust crate, which the Python package must match.
const ICEORYX2_VERSION: &str = "0.10.0";

fn examples() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/python")
}

/// A Python interpreter with `iceoryx2==0.10.0`, installing it on first use.
fn python() -> &'static PathBuf {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON.get_or_init(|| {
        if let Ok(python) = std::env::var("ATTITUDE_RT_PYTHON") {
            return PathBuf::from(python);
        }
        let venv = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("python-iceoryx2-{ICEORYX2_VERSION}"));
        let python = venv.join("bin/python");
        let has_package = |python: &PathBuf| {
            std::process::Command::new(python)
                .args(["-c", &format!("import importlib.metadata as m; assert m.version('iceoryx2') == '{ICEORYX2_VERSION}'")])
                .status()
                .is_ok_and(|s| s.success())
        };
        if !has_package(&python) {
            let made = std::process::Command::new("python3").args(["-m", "venv"]).arg(&venv).status();
            assert!(made.is_ok_and(|s| s.success()), "python3 -m venv failed: install python3 with venv");
            let installed = std::process::Command::new(venv.join("bin/pip"))
                .args(["install", "--quiet", &format!("iceoryx2=={ICEORYX2_VERSION}")])
                .status();
            assert!(installed.is_ok_and(|s| s.success()), "pip install iceoryx2=={ICEORYX2_VERSION} failed");
            assert!(has_package(&python), "iceoryx2 {ICEORYX2_VERSION} not importable after installing it");
        }
        python
    })
}

#[test]
fn a_python_pd_controller_closes_the_loop_with_the_plant_in_lockstep() {
    let _pair = one_pair_at_a_time();
    let scratch = Scratch::new("python_pd");
    let prefix = unique_prefix("python-pd");
    let plant = command(&[
        "plant", "--prefix", &prefix, "--scenario", "nominal", "--duration", "5", "--rt", "off",
        "--json", &scratch.arg("plant.json"), "--csv", &scratch.arg("plant.csv"), "--quiet",
    ])
    .stderr(Stdio::piped())
    .spawn()
    .unwrap();
    let controller = std::process::Command::new(python())
        .arg(examples().join("pd_controller.py"))
        .args(["--prefix", &prefix])
        .output()
        .unwrap();
    let plant = plant.wait_with_output().unwrap();
    assert!(controller.status.success(), "{}", stderr(&controller));
    assert!(plant.status.success(), "{}", stderr(&plant));
    assert!(stdout(&controller).contains("answered 5001 states"), "{}", stdout(&controller));

    let report = read_json(&scratch.file("plant.json"));
    assert_eq!(report["transport"]["answered"], 5001);
    assert_eq!(report["diverged"], false);
    // It reports no diagnostics: the plant judges it from its own state and says what is missing.
    assert_eq!(report["reported_samples"], 0);
    let roll = &report["axes"]["roll"];
    assert!(roll["do_rmse"].is_null() && roll["reported_lambda1_max_difference"].is_null(), "{roll}");
    assert!(roll["max_abs_lambda1"].as_f64().unwrap() > 0.0 && roll["barrier_violated"].is_boolean(), "{roll}");
    for (axis, setpoint) in [("roll", 0.3), ("pitch", 0.25), ("yaw", 0.2)] {
        let angle = csv_column(&scratch.file("plant.csv"), &format!("{axis}_x1"));
        let error = |&(_, x): &(f64, f64)| (x - setpoint).abs();
        let final_error = error(angle.last().unwrap());
        // From rest (error = set-point) towards the set-point; the PD law keeps the small
        // offset that the plant's uncertainty spring Ξ1 = −2 leaves (2/27 of the set-point).
        assert!(final_error < 0.1 * setpoint, "{axis}: final error {final_error}");
        let late_max = angle[angle.len() * 3 / 4..].iter().map(error).fold(0.0, f64::max);
        assert!(late_max < 0.15 * setpoint, "{axis}: error {late_max} in the last quarter");
    }
}

#[test]
fn the_python_listener_prints_live_samples_of_a_run() {
    let _pair = one_pair_at_a_time();
    let prefix = unique_prefix("python-listener");
    let mut listener = std::process::Command::new(python())
        .arg(examples().join("listener.py"))
        .args(["--prefix", &prefix, "--duration", "12"])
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
        "run", "--prefix", &prefix, "--mode", "realtime", "--duration", "10", "--wait", "hybrid", "--rt", "off",
        "--controller-json", &scratch.arg("controller.json"),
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
        assert!(line.contains("round trip p50") && line.contains("plant misses: own_overrun") && line.contains("controller misses: own_overrun"), "{line}");
    }
    // Every diagnostics sample the controller published in a 10 s run at 1 kHz reached the
    // observer: none dropped.
    let total = printed.lines().find(|l| l.starts_with("total:")).map(str::to_string).unwrap_or_default();
    let seen: u64 = total.split_whitespace().nth(2).and_then(|v| v.trim_end_matches(',').parse().ok()).unwrap_or(0);
    let published = read_json(&scratch.file("controller.json"))["diagnostics_published"].as_u64().unwrap();
    // A stall of this VM can end the real-time run early (a diverged run ends as it should):
    // whatever the controller published, the listener must have seen all of it.
    assert!(published > 0, "published nothing:\n{}", stdout(&run));
    assert_eq!(seen, published, "{total}; the controller published {published}");
}
