//! Two "hosts" on one machine: plant and gateway in one iceoryx2 domain, controller and
//! gateway in another, the gateways joined by Zenoh over TCP on loopback. Lockstep through the
//! gateways equals `sim` bit for bit.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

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

#[test]
fn lockstep_through_two_gateways_equals_sim_bit_for_bit() {
    let pid = std::process::id();
    let dir = std::env::temp_dir().join(format!("attitude-gateway-test-{pid}"));
    std::fs::create_dir_all(&dir).unwrap();
    let file = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let (prefix, plant_domain, controller_domain) = (format!("gw{pid}"), format!("plant{pid}"), format!("ctrl{pid}"));
    let port = free_port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let plant_gateway = gateway(&["--prefix", &prefix, "--side", "plant", "--domain", &plant_domain, "--listen", &endpoint, "--json", &file("gw-plant.json")]);
    let controller_gateway = gateway(&["--prefix", &prefix, "--side", "controller", "--domain", &controller_domain, "--connect", &endpoint, "--json", &file("gw-controller.json")]);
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
    let (plant_gateway, controller_gateway) = (stop(plant_gateway), stop(controller_gateway));
    assert!(plant.status.success(), "{}", String::from_utf8_lossy(&plant.stderr));
    assert!(controller.status.success(), "{}", String::from_utf8_lossy(&controller.stderr));
    assert!(plant_gateway.status.success() && controller_gateway.status.success());

    let sim = Command::new(attitude_rt()).args(["sim", "--duration", "2", "--json", &file("sim.json")]).output().unwrap();
    assert!(sim.status.success());
    let (plant_report, sim_report) = (json(&dir.join("plant.json")), json(&dir.join("sim.json")));
    assert_eq!(plant_report["axes"], sim_report["axes"], "through the gateways the loop is the same loop");
    assert_eq!(plant_report["samples"], 2001);

    // Every state crossed one way and every answer and its diagnostics the other; what the
    // plant republished after a silence crosses too, and what the network lost (congestion
    // control drops) was answered again.
    let (gp, gc) = (json(&dir.join("gw-plant.json")), json(&dir.join("gw-controller.json")));
    let published = plant_report["transport"]["published"].as_u64().unwrap() + plant_report["transport"]["republished"].as_u64().unwrap();
    assert!(gp["state"]["forwarded"].as_u64().unwrap() <= published);
    assert!(gc["state"]["forwarded"].as_u64().unwrap() >= 2001, "{gc}");
    assert!(gp["torque"]["forwarded"].as_u64().unwrap() <= gc["torque"]["forwarded"].as_u64().unwrap(), "{gc} {gp}");
    assert!(gp["torque"]["forwarded"].as_u64().unwrap() >= 2001, "{gp}");
    let controller_report = json(&dir.join("controller.json"));
    let lost = gc["torque"]["forwarded"].as_u64().unwrap() - gp["torque"]["forwarded"].as_u64().unwrap();
    assert!(controller_report["reanswered"].as_u64().unwrap() >= lost.min(1), "{controller_report}");
    assert_eq!(gp["diagnostics"]["forwarded"], plant_report["transport"]["diagnostics_received"], "{gp}");
    for flow in ["state", "torque", "diagnostics"] {
        assert_eq!((gp[flow]["malformed"].as_u64(), gc[flow]["malformed"].as_u64()), (Some(0), Some(0)));
    }
    let _ = std::fs::remove_dir_all(&dir);
}
