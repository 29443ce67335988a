//! The Python interpreter of the gateway's tests: PyPI's `eclipse-zenoh` at the gateway's zenoh
//! version, installed into a virtual environment under the build directory on first use (or
//! taken from ATTITUDE_RT_ZENOH_PYTHON). A test binary calls it from one test at a time.

use std::path::PathBuf;
use std::process::Command;

/// The zenoh version of the gateway, which the Python package matches.
pub const ZENOH_VERSION: &str = "1.10.2";

/// A Python interpreter with `eclipse-zenoh==1.10.2`, installing it on first use.
pub fn python() -> PathBuf {
    if let Ok(python) = std::env::var("ATTITUDE_RT_ZENOH_PYTHON") {
        return PathBuf::from(python);
    }
    let venv = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("python-zenoh-{ZENOH_VERSION}"));
    let python = venv.join("bin/python");
    let has_package = || {
        Command::new(&python)
            .args(["-c", &format!("import importlib.metadata as m; assert m.version('eclipse-zenoh') == '{ZENOH_VERSION}'")])
            .status()
            .is_ok_and(|s| s.success())
    };
    if !has_package() {
        assert!(Command::new("python3").args(["-m", "venv"]).arg(&venv).status().is_ok_and(|s| s.success()), "python3 -m venv failed");
        let installed = Command::new(venv.join("bin/pip")).args(["install", "--quiet", &format!("eclipse-zenoh=={ZENOH_VERSION}")]).status();
        assert!(installed.is_ok_and(|s| s.success()), "pip install eclipse-zenoh=={ZENOH_VERSION} failed");
        assert!(has_package(), "eclipse-zenoh {ZENOH_VERSION} not importable after installing it");
    }
    python
}
