//! The Python interpreter of the examples' tests: `iceoryx2` from PyPI at the Rust crate's
//! version, installed into a virtual environment under the build directory on first use (or
//! taken from ATTITUDE_RT_PYTHON).

use std::path::PathBuf;
use std::sync::OnceLock;

/// The iceoryx2 version of the Rust crate, which the Python package must match.
pub const ICEORYX2_VERSION: &str = "0.10.0";

/// The directory of the Python examples.
pub fn examples() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/python")
}

/// A Python interpreter with `iceoryx2==0.10.0`, installing it on first use.
pub fn python() -> &'static PathBuf {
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
            let installed =
                std::process::Command::new(venv.join("bin/pip")).args(["install", "--quiet", &format!("iceoryx2=={ICEORYX2_VERSION}")]).status();
            assert!(installed.is_ok_and(|s| s.success()), "pip install iceoryx2=={ICEORYX2_VERSION} failed");
            assert!(has_package(&python), "iceoryx2 {ICEORYX2_VERSION} not importable after installing it");
        }
        python
    })
}

/// Checks that the example controller of `controller` and the plant of `plant` both succeeded,
/// and that the controller answered every one of `published` states in lockstep, or (a
/// real-time plant's subscriber keeps the newest states, so a controller this machine held back
/// answers fewer) at most that many in real time.
pub fn assert_served(controller: &std::process::Output, plant: &std::process::Output, mode: &str, published: u64) {
    let text = |bytes: &[u8]| String::from_utf8_lossy(bytes).into_owned();
    assert!(controller.status.success(), "{}", text(&controller.stderr));
    assert!(plant.status.success(), "{}", text(&plant.stderr));
    let answered: u64 = text(&controller.stdout)
        .split("answered ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count of answers: {}", text(&controller.stdout)));
    assert!(answered == published || (mode == "realtime" && answered < published), "answered {answered} of {published} states");
}
