//! Helpers of the tests that record a run: `replay` and its counts, the controller's stepped
//! states, and a Python interpreter with the pinned MCAP packages.

use super::{attitude_rt, stderr, stdout};
use std::path::PathBuf;
use std::sync::OnceLock;

/// The PyPI packages the read-back uses, pinned.
const MCAP_PACKAGES: [&str; 2] = ["mcap==1.6.0", "mcap-ros2-support==0.6.0"];

/// `replay` on `files`: it must exit 0; returns the "N of N identical" counts it printed, by
/// file and side.
pub fn replay_identical(files: &[&str]) -> Vec<(String, u64)> {
    let mut args = vec!["replay"];
    args.extend(files);
    let out = attitude_rt(&args);
    assert!(out.status.success(), "replay: {}{}", stdout(&out), stderr(&out));
    stdout(&out)
        .lines()
        .filter_map(|line| {
            let (head, counts) = line.rsplit_once(": ")?;
            let (n, rest) = counts.split_once(" of ")?;
            let (m, _) = rest.split_once(' ')?;
            assert_eq!(n, m, "{line}");
            Some((head.to_string(), n.parse().unwrap()))
        })
        .collect()
}

/// A report's counter `key`.
fn count(report: &serde_json::Value, key: &str) -> u64 {
    report[key].as_u64().unwrap_or_else(|| panic!("{key} in {report}"))
}

/// The states the controller stepped on, from its report's counters: every torque it sent
/// but the re-answers and the zero answers to rejected states (out-of-order ones get none).
pub fn stepped_on(controller: &serde_json::Value) -> u64 {
    let rejected: u64 =
        controller["rejected"].as_object().unwrap().iter().filter(|(k, _)| *k != "out_of_order").map(|(_, v)| v.as_u64().unwrap()).sum();
    count(controller, "published") - count(controller, "reanswered") - rejected
}

/// A Python interpreter with the pinned mcap packages, installing them on first use.
pub fn python() -> &'static PathBuf {
    static PYTHON: OnceLock<PathBuf> = OnceLock::new();
    PYTHON.get_or_init(|| {
        if let Ok(python) = std::env::var("ATTITUDE_RT_MCAP_PYTHON") {
            return PathBuf::from(python);
        }
        let venv = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("python-{}", MCAP_PACKAGES.join("-")));
        let python = venv.join("bin/python");
        let has_packages =
            |python: &PathBuf| std::process::Command::new(python).args(["-c", "import mcap, mcap_ros2.decoder"]).status().is_ok_and(|s| s.success());
        if !has_packages(&python) {
            let made = std::process::Command::new("python3").args(["-m", "venv"]).arg(&venv).status();
            assert!(made.is_ok_and(|s| s.success()), "python3 -m venv failed: install python3 with venv");
            let installed = std::process::Command::new(venv.join("bin/pip")).args(["install", "--quiet"]).args(MCAP_PACKAGES).status();
            assert!(installed.is_ok_and(|s| s.success()), "pip install {MCAP_PACKAGES:?} failed");
            assert!(has_packages(&python), "{MCAP_PACKAGES:?} not importable after installing them");
        }
        python
    })
}

/// `examples/python/read_recording.py` on `file`, with the pinned packages: what it decoded.
pub fn read_with_python(file: &str) -> serde_json::Value {
    let read = std::process::Command::new(python())
        .arg(PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/python/read_recording.py"))
        .arg(file)
        .output()
        .unwrap();
    assert!(read.status.success(), "read_recording.py: {}", stderr(&read));
    serde_json::from_slice(&read.stdout).unwrap()
}
