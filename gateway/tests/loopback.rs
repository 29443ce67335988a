//! Two "hosts" on one machine: plant and gateway in one iceoryx2 domain, controller and
//! gateway in another, the gateways joined by Zenoh over TCP on loopback. Lockstep through the
//! gateways equals `sim` bit for bit.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use zenoh::Wait;

static LOOPS: Mutex<()> = Mutex::new(());

/// One loop (four processes) at a time: two at once on two vCPUs starve each other.
fn one_loop_at_a_time() -> MutexGuard<'static, ()> {
    LOOPS.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The attitude-rt program, built beside the gateway by `cargo test --workspace`.
fn attitude_rt() -> PathBuf {
    let path = Path::new(env!("CARGO_BIN_EXE_attitude-gateway")).with_file_name("attitude-rt");
    assert!(path.exists(), "{} missing: run the workspace's tests (cargo test --workspace)", path.display());
    path
}

fn gateway(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_attitude-gateway")).args(args).stdout(Stdio::piped()).spawn().unwrap()
}

/// Stops a gateway as a user would (SIGTERM) and returns what it printed.
fn stop(child: Child) -> Output {
    let status = Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap();
    assert!(status.success());
    child.wait_with_output().unwrap()
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

/// What a lockstep run through two gateways wrote: the plant's, the controller's and both
/// gateways' reports, and `sim`'s of the same loop.
struct Reports {
    plant: serde_json::Value,
    controller: serde_json::Value,
    plant_gateway: serde_json::Value,
    controller_gateway: serde_json::Value,
    sim: serde_json::Value,
}

/// A 2 s lockstep run through two gateways in two iceoryx2 domains over TCP on loopback;
/// `meddle` gets the Zenoh endpoint while the run goes on and is stopped (its flag set) at
/// its end.
fn lockstep_through_gateways(test: &str, meddle: impl FnOnce(String, Arc<AtomicBool>) -> std::thread::JoinHandle<()>) -> Reports {
    let pid = std::process::id();
    let dir = std::env::temp_dir().join(format!("attitude-gateway-test-{test}-{pid}"));
    std::fs::create_dir_all(&dir).unwrap();
    let file = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let (prefix, plant_domain, controller_domain) = (format!("{test}{pid}"), format!("plant{test}{pid}"), format!("ctrl{test}{pid}"));
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let plant_gateway = gateway(&["--prefix", &prefix, "--side", "plant", "--domain", &plant_domain, "--listen", &endpoint, "--json", &file("gw-plant.json")]);
    let controller_gateway = gateway(&["--prefix", &prefix, "--side", "controller", "--domain", &controller_domain, "--connect", &endpoint, "--json", &file("gw-controller.json")]);
    let stop_meddling = Arc::new(AtomicBool::new(false));
    let meddler = meddle(endpoint.clone(), stop_meddling.clone());
    let side = |role: &str, domain: &str, json: &str| {
        Command::new(attitude_rt())
            .args([role, "--prefix", &prefix, "--domain", domain, "--wait", "event", "--rt", "off", "--duration", "2", "--quiet", "--json", json])
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let controller = side("controller", &controller_domain, &file("controller.json"));
    let plant = side("plant", &plant_domain, &file("plant.json")).wait_with_output().unwrap();
    let controller = controller.wait_with_output().unwrap();
    stop_meddling.store(true, Ordering::Relaxed);
    meddler.join().unwrap();
    let (plant_gateway, controller_gateway) = (stop(plant_gateway), stop(controller_gateway));
    assert!(plant.status.success(), "{}", String::from_utf8_lossy(&plant.stderr));
    assert!(controller.status.success(), "{}", String::from_utf8_lossy(&controller.stderr));
    assert!(plant_gateway.status.success() && controller_gateway.status.success());
    // What iceoryx2 keeps of a domain after its last process (its global management segment).
    for domain in [&plant_domain, &controller_domain] {
        let prefix = format!("attrt_{domain}_");
        for entry in std::fs::read_dir("/dev/shm").into_iter().flatten().flatten() {
            if entry.file_name().to_string_lossy().starts_with(&prefix) {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
    let sim = Command::new(attitude_rt()).args(["sim", "--duration", "2", "--json", &file("sim.json")]).output().unwrap();
    assert!(sim.status.success());
    let reports = Reports {
        plant: json(&dir.join("plant.json")),
        controller: json(&dir.join("controller.json")),
        plant_gateway: json(&dir.join("gw-plant.json")),
        controller_gateway: json(&dir.join("gw-controller.json")),
        sim: json(&dir.join("sim.json")),
    };
    let _ = std::fs::remove_dir_all(&dir);
    reports
}

#[test]
fn lockstep_through_two_gateways_equals_sim_bit_for_bit() {
    let _loop = one_loop_at_a_time();
    let r = lockstep_through_gateways("gw", |_, _| std::thread::spawn(|| {}));
    assert_eq!(r.plant["axes"], r.sim["axes"], "through the gateways the loop is the same loop");
    assert_eq!(r.plant["samples"], 2001);

    // Every state crossed one way and every answer and its diagnostics the other; what the
    // plant republished after a silence crosses too, and what the network lost (congestion
    // control drops) was answered again.
    let (gp, gc) = (&r.plant_gateway, &r.controller_gateway);
    let published = r.plant["transport"]["published"].as_u64().unwrap() + r.plant["transport"]["republished"].as_u64().unwrap();
    assert!(gp["state"]["forwarded"].as_u64().unwrap() <= published);
    assert!(gc["state"]["forwarded"].as_u64().unwrap() >= 2001, "{gc}");
    assert!(gp["torque"]["forwarded"].as_u64().unwrap() <= gc["torque"]["forwarded"].as_u64().unwrap(), "{gc} {gp}");
    assert!(gp["torque"]["forwarded"].as_u64().unwrap() >= 2001, "{gp}");
    let lost = gc["torque"]["forwarded"].as_u64().unwrap() - gp["torque"]["forwarded"].as_u64().unwrap();
    assert!(r.controller["reanswered"].as_u64().unwrap() >= lost.min(1), "{}", r.controller);
    assert_eq!(gp["diagnostics"]["forwarded"], r.plant["transport"]["diagnostics_received"], "{gp}");
    for flow in ["state", "torque", "diagnostics"] {
        assert_eq!((gp[flow]["malformed"].as_u64(), gc[flow]["malformed"].as_u64()), (Some(0), Some(0)));
    }
}

#[test]
fn a_torque_the_network_duplicates_is_rejected_by_the_plant_and_changes_nothing() {
    let _loop = one_loop_at_a_time();
    let key = format!("attitude-rt/dup{}/torque", std::process::id());
    // A third Zenoh peer on the plant gateway's endpoint puts every torque it sees once more.
    let r = lockstep_through_gateways("dup", move |endpoint, stop| {
        std::thread::spawn(move || {
            let mut config = zenoh::Config::default();
            config.insert_json5("mode", "\"peer\"").unwrap();
            config.insert_json5("scouting/multicast/enabled", "false").unwrap();
            config.insert_json5("connect/endpoints", &format!("[\"{endpoint}\"]")).unwrap();
            let session = zenoh::open(config).wait().unwrap();
            let subscriber = session.declare_subscriber(&key).wait().unwrap();
            let mut seen = std::collections::HashSet::new();
            while !stop.load(Ordering::Relaxed) {
                if let Ok(Some(sample)) = subscriber.recv_timeout(std::time::Duration::from_millis(10)) {
                    let bytes = sample.payload().to_bytes().into_owned();
                    // The seq sits at offset 8 (docs/wire-format.md); each torque once more.
                    if seen.insert(bytes[8..16].to_vec()) {
                        session.put(&key, bytes).wait().unwrap();
                    }
                }
            }
        })
    });
    assert_eq!(r.plant["axes"], r.sim["axes"], "duplicates change nothing");
    let rejected = &r.plant["transport"]["rejected"];
    // A duplicate arrives after its original was taken: an answer to a state already answered.
    assert!(rejected["seq_past"].as_u64().unwrap() > 100, "{rejected}");
    assert_eq!(r.plant["transport"]["answered"], 2001);
}
