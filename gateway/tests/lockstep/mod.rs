//! What the gateways' tests share: one loop at a time, the programs, and a lockstep run
//! through two gateways between two hosts, judged against `sim`.

#![allow(dead_code)]

use crate::hosts::{command_on, Hosts};
use attitude_bridge::stats::StatsSubscriber;
use attitude_wire::statistics::ROLE_PLANT;
use iceoryx2::prelude::ipc;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};

static LOOPS: Mutex<()> = Mutex::new(());

/// One loop (four processes) at a time: two at once on two vCPUs starve each other.
pub fn one_loop_at_a_time() -> MutexGuard<'static, ()> {
    LOOPS.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The attitude-rt program, built beside the gateway by `cargo test --workspace`.
pub fn attitude_rt() -> PathBuf {
    let path = Path::new(env!("CARGO_BIN_EXE_attitude-gateway")).with_file_name("attitude-rt");
    assert!(path.exists(), "{} missing: run the workspace's tests (cargo test --workspace)", path.display());
    path
}

pub fn gateway<S: AsRef<std::ffi::OsStr>>(ns: &Option<String>, args: &[S]) -> Child {
    command_on(ns, Path::new(env!("CARGO_BIN_EXE_attitude-gateway"))).args(args).stdout(Stdio::piped()).spawn().unwrap()
}

/// Stops a gateway as a user would (SIGTERM) and returns what it printed.
pub fn stop(child: Child) -> Output {
    let status = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    child.wait_with_output().unwrap()
}

/// The plant report's per-axis numbers as `sim` writes them: `axes` (judged) with
/// `reported_by_controller` merged back in.
pub fn all_axes(plant: &serde_json::Value) -> serde_json::Value {
    let mut axes = plant["axes"].clone();
    for (name, reported) in plant["reported_by_controller"].as_object().expect("a plant report groups the reported numbers") {
        axes[name.as_str()].as_object_mut().expect("an axis object").extend(reported.as_object().unwrap().clone());
    }
    axes
}

pub fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

/// What a lockstep run through two gateways wrote: the plant's, the controller's and both
/// gateways' reports, and `sim`'s of the same loop.
pub struct Reports {
    pub plant: serde_json::Value,
    pub controller: serde_json::Value,
    pub plant_gateway: serde_json::Value,
    pub controller_gateway: serde_json::Value,
    /// What each gateway wrote to its standard error.
    pub plant_gateway_log: String,
    pub controller_gateway_log: String,
    pub sim: serde_json::Value,
}

/// The service prefix and the plant's and the controller's iceoryx2 domains of `test`'s loop.
pub fn names(test: &str) -> (String, String, String) {
    let pid = std::process::id();
    (format!("{test}{pid}"), format!("plant{test}{pid}"), format!("ctrl{test}{pid}"))
}

/// Waits until the plant of `test`'s loop has taken ten answers of the controller through both
/// gateways, so the loop runs (a real-time plant publishes whether answers come or not, so its
/// states alone do not say it). Its live statistics say so, about ten times a second.
pub fn await_running_loop(test: &str) {
    let (prefix, plant_domain, _) = names(test);
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    let mut subscriber = None;
    while std::time::Instant::now() < deadline {
        subscriber = subscriber.or_else(|| StatsSubscriber::<ipc::Service>::open(&plant_domain, &prefix).ok());
        if let Some(s) = &subscriber {
            while let Ok(Some(snapshot)) = s.try_receive() {
                if snapshot.role == ROLE_PLANT && snapshot.histogram("round_trip").is_some_and(|h| h.total.count >= 10) {
                    return;
                }
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    panic!("{test}: the loop did not start within 30 s");
}

/// Where the lockstep run of `test` writes its reports and the gateways' logs
/// (`gw-plant.log`, `gw-controller.log`) while it runs.
pub fn run_dir(test: &str) -> PathBuf {
    std::env::temp_dir().join(format!("attitude-gateway-test-{test}-{}", std::process::id()))
}

/// Waits until the gateway of `side` ("plant" or "controller") of the lockstep run of `test`
/// says its Zenoh session is open: its listeners are bound.
pub fn await_open_gateway(test: &str, side: &str) {
    let log = run_dir(test).join(format!("gw-{side}.log"));
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while !std::fs::read_to_string(&log).unwrap_or_default().contains(&format!("gateway: {side} side of ")) {
        assert!(std::time::Instant::now() < deadline, "{test}: the {side} gateway did not open its session within 30 s");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// A lockstep run of `duration` simulated seconds through two gateways in two iceoryx2
/// domains over TCP between `hosts`; `meddle` gets the Zenoh endpoint while the run goes on
/// and is stopped (its flag set) at its end.
pub fn lockstep_through_gateways(
    test: &str,
    hosts: &Hosts,
    duration: &str,
    meddle: impl FnOnce(String, Arc<AtomicBool>) -> std::thread::JoinHandle<()>,
) -> Reports {
    let dir = run_dir(test);
    std::fs::create_dir_all(&dir).unwrap();
    let file = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let (prefix, plant_domain, controller_domain) = names(test);
    let endpoint = hosts.endpoint.clone();
    let started = |side: &str, domain: &str| {
        let mut args = hosts.gateway_args(side, &prefix, domain);
        args.extend(["--json".to_string(), file(&format!("gw-{side}.json"))]);
        let log = std::fs::File::create(dir.join(format!("gw-{side}.log"))).unwrap();
        let ns = if side == "plant" { &hosts.plant } else { &hosts.controller };
        command_on(ns, Path::new(env!("CARGO_BIN_EXE_attitude-gateway"))).args(args).stdout(Stdio::piped()).stderr(log).spawn().unwrap()
    };
    let (plant_gateway, controller_gateway) = (started("plant", &plant_domain), started("controller", &controller_domain));
    let stop_meddling = Arc::new(AtomicBool::new(false));
    let meddler = meddle(endpoint.clone(), stop_meddling.clone());
    // A cut link resumes at TCP's next retransmission: with RTOs doubling from at least 200 ms
    // (more under load) after a 1 s cut, at 1.4 s to 2.1 s of silence or later, past the default
    // 2 s peer timeout; the sides wait 5 s before they give the peer up, as in real time.
    let side = |ns: &Option<String>, role: &str, domain: &str, json: &str| {
        command_on(ns, &attitude_rt())
            .args([
                role,
                "--peer-timeout",
                "5",
                "--prefix",
                &prefix,
                "--domain",
                domain,
                "--wait",
                "event",
                "--rt",
                "off",
                "--duration",
                duration,
                "--quiet",
                "--json",
                json,
            ])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let controller = side(&hosts.controller, "controller", &controller_domain, &file("controller.json"));
    let plant = side(&hosts.plant, "plant", &plant_domain, &file("plant.json")).wait_with_output().unwrap();
    let controller = controller.wait_with_output().unwrap();
    stop_meddling.store(true, Ordering::Relaxed);
    meddler.join().unwrap();
    let (plant_gateway, controller_gateway) = (stop(plant_gateway), stop(controller_gateway));
    assert!(plant.status.success(), "{}", String::from_utf8_lossy(&plant.stderr));
    assert!(controller.status.success(), "{}", String::from_utf8_lossy(&controller.stderr));
    assert!(plant_gateway.status.success() && controller_gateway.status.success());
    // What iceoryx2 keeps of a domain after its last process (its global management segment).
    for domain in [&plant_domain, &controller_domain] {
        attitude_bridge::transport::remove_domain_leftovers(domain);
    }
    let sim = Command::new(attitude_rt()).args(["sim", "--duration", duration, "--json", &file("sim.json")]).output().unwrap();
    assert!(sim.status.success());
    let reports = Reports {
        plant: json(&dir.join("plant.json")),
        controller: json(&dir.join("controller.json")),
        plant_gateway: json(&dir.join("gw-plant.json")),
        controller_gateway: json(&dir.join("gw-controller.json")),
        plant_gateway_log: std::fs::read_to_string(dir.join("gw-plant.log")).unwrap(),
        controller_gateway_log: std::fs::read_to_string(dir.join("gw-controller.log")).unwrap(),
        sim: json(&dir.join("sim.json")),
    };
    let _ = std::fs::remove_dir_all(&dir);
    reports
}
