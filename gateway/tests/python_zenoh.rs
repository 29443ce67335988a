//! A controller that is not ours, on another "host", speaking only Zenoh:
//! examples/python/zenoh_controller.py (PyPI `eclipse-zenoh` at the gateway's zenoh version)
//! closes the loop with a plant behind `attitude-gateway --side plant`, over mutual TLS with
//! the controller's keys of `attitude-gateway keys`. Its time stamps are on a
//! clock 5000 s away from ours, as another machine's would be. The package is installed into a
//! virtual environment under the build directory on first use (or taken from
//! ATTITUDE_RT_ZENOH_PYTHON).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;

mod hosts;
mod zenoh_python;

use zenoh_python::python;

/// One loop at a time.
static LOOPS: Mutex<()> = Mutex::new(());

fn attitude_rt() -> PathBuf {
    Path::new(env!("CARGO_BIN_EXE_attitude-gateway")).with_file_name("attitude-rt")
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

/// The last value of `column` in a CSV with a header line.
fn last_value(csv: &Path, column: &str) -> f64 {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let index = lines.next().unwrap().split(',').position(|c| c == column).unwrap();
    lines.last().unwrap().split(',').nth(index).unwrap().parse().unwrap()
}

/// A lockstep run of `seconds` of a plant (with `plant_args`) and its gateway in their own
/// domain, answered by the Python Zenoh controller, over mutual TLS with keys of
/// `attitude-gateway keys` when `tls`; the plant's report, its CSV and what the controller
/// printed.
fn run_with_python(test: &str, seconds: &str, plant_args: &[&str], tls: bool) -> (serde_json::Value, PathBuf, String) {
    let _loop = LOOPS.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let pid = std::process::id();
    let dir = std::env::temp_dir().join(format!("attitude-gateway-python-{test}-{pid}"));
    std::fs::create_dir_all(&dir).unwrap();
    let (prefix, domain) = (format!("py{test}{pid}"), format!("pyd{test}{pid}"));
    let keys = dir.join("keys");
    let (scheme, plant_keys, controller_keys) = if tls {
        hosts::make_keys(&keys);
        (
            "tls",
            vec!["--keys".to_string(), keys.join("plant").to_string_lossy().into_owned()],
            vec!["--keys".to_string(), keys.join("controller").to_string_lossy().into_owned()],
        )
    } else {
        ("tcp", vec![], vec![])
    };
    let endpoint = format!("{scheme}/127.0.0.1:{}", hosts::free_port());
    let python = python();
    let gateway = Command::new(env!("CARGO_BIN_EXE_attitude-gateway"))
        .args(["--prefix", &prefix, "--side", "plant", "--domain", &domain, "--listen", &endpoint])
        .args(plant_keys)
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let examples = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/python");
    let controller = Command::new(python)
        .arg(examples.join("zenoh_controller.py"))
        .args(["--prefix", &prefix, "--connect", &endpoint, "--clock-offset-s", "5000", "--timeout", "5"])
        .args(controller_keys)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (plant_json, csv) = (dir.join("plant.json"), dir.join("plant.csv"));
    let plant = Command::new(attitude_rt())
        .args(["plant", "--prefix", &prefix, "--domain", &domain, "--wait", "event", "--rt", "off", "--duration", seconds])
        .args(["--scenario", "nominal", "--quiet", "--json", plant_json.to_str().unwrap(), "--csv", csv.to_str().unwrap()])
        .args(plant_args)
        .output()
        .unwrap();
    let controller = controller.wait_with_output().unwrap();
    assert!(Command::new("kill").args(["-TERM", &gateway.id().to_string()]).status().unwrap().success());
    assert!(gateway.wait_with_output().unwrap().status.success());
    attitude_bridge::transport::remove_domain_leftovers(&domain);
    assert!(plant.status.success(), "{}", String::from_utf8_lossy(&plant.stderr));
    assert!(controller.status.success(), "{}", String::from_utf8_lossy(&controller.stderr));
    let _ = std::fs::remove_dir_all(&keys);
    (json(&plant_json), csv, String::from_utf8_lossy(&controller.stdout).into_owned())
}

#[test]
fn a_python_zenoh_controller_on_another_clock_closes_the_loop_through_the_gateway_over_mutual_tls() {
    let (report, csv, printed) = run_with_python("pd", "3", &["--peer-clock", "other"], true);
    let t = &report["transport"];
    assert_eq!(t["answered"], 3001, "{t}");
    assert!(printed.contains("answered 3001 states"), "{printed}");
    assert_eq!(report["diverged"], false);
    // Nothing rejected but second answers to republished states whose first answer was only
    // slow, not lost (answered again like ours, docs/wire-format.md).
    let rejected: u64 = t["rejected"].as_object().unwrap().values().map(|v| v.as_u64().unwrap()).sum();
    assert_eq!(rejected, t["rejected"]["seq_past"].as_u64().unwrap(), "{t}");
    assert!(rejected <= t["republished"].as_u64().unwrap(), "{t}");
    // Lockstep: the judged numbers do not depend on timing. The PD law tracks the reference
    // the state carries and holds the barrier; the identity crossed the gateway too.
    for axis in ["roll", "pitch", "yaw"] {
        assert_eq!(report["axes"][axis]["barrier_violated"], false, "{axis}: {}", report["axes"][axis]);
        let (angle, reference) = (last_value(&csv, &format!("{axis}_x1")), last_value(&csv, &format!("{axis}_psi1")));
        assert!((angle - reference).abs() < report["axes"][axis]["barrier"].as_f64().unwrap(), "{axis}: {angle} vs {reference}");
    }
    assert_eq!(report["controller_identity"]["name"], "zenoh_controller.py", "{report}");
    assert_eq!(report["controller"], "pd");
}

#[test]
fn without_peer_clock_other_the_plant_rejects_a_foreign_clock_as_bad_timestamps() {
    let (report, _, _) = run_with_python("clock", "0.2", &[], false);
    let t = &report["transport"];
    assert_eq!(t["rejected"]["bad_timestamp"], 201, "{t}");
    assert_eq!(t["answered"], 0, "{t}");
}
