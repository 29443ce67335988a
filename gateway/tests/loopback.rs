//! Two "hosts" on one machine: plant and gateway in one iceoryx2 domain, controller and
//! gateway in another, the gateways joined by Zenoh over TCP, on loopback or between two
//! network namespaces of the test's own joined by a veth pair. Lockstep through the gateways
//! equals `sim` bit for bit, whatever the network does to it.

use std::path::PathBuf;
use std::process::{Child, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use zenoh::Wait;

mod hosts;
mod lockstep;

use hosts::{command_on, Hosts, TwoHosts};
use lockstep::{all_axes, attitude_rt, await_running_loop, gateway, json, lockstep_through_gateways, names, one_loop_at_a_time, stop};

#[test]
fn lockstep_through_two_gateways_equals_sim_bit_for_bit() {
    let _loop = one_loop_at_a_time();
    let r = lockstep_through_gateways("gw", &Hosts::loopback(), "2", |_, _| std::thread::spawn(|| {}));
    assert_eq!(all_axes(&r.plant), r.sim["axes"], "through the gateways the loop is the same loop");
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
    let puts = Arc::new(AtomicU64::new(0));
    let put = puts.clone();
    // A third Zenoh peer on both gateways' endpoints (the gateways gossip no peer to each other,
    // so it connects to each) puts every torque it sees once more.
    let mut hosts = Hosts::loopback();
    let controller_endpoint = format!("tcp/127.0.0.1:{}", hosts::free_port());
    hosts.controller_listen = Some(controller_endpoint.clone());
    let r = lockstep_through_gateways("dup", &hosts, "2", move |endpoint, stop| {
        let mut config = zenoh::Config::default();
        config.insert_json5("mode", "\"peer\"").unwrap();
        config.insert_json5("scouting/multicast/enabled", "false").unwrap();
        config.insert_json5("connect/endpoints", &format!("[\"{endpoint}\", \"{controller_endpoint}\"]")).unwrap();
        let session = zenoh::open(config).wait().unwrap();
        let subscriber = session.declare_subscriber(&key).wait().unwrap();
        // Waited for, not guessed: its puts reach the plant once the plant gateway's torque
        // subscriber is known here, and the controller gateway's torques reach it once that
        // gateway is joined to it, which its state subscriber being known here shows (its own
        // subscriber counts for neither).
        let remote = |key: String| session.declare_publisher(key).allowed_destination(zenoh::sample::Locality::Remote).wait().unwrap();
        let publisher = remote(key.clone());
        let probe = remote(key.replace("/torque", "/state"));
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
        for (who, publisher) in [("the plant gateway's torque", &publisher), ("the controller gateway's state", &probe)] {
            while !publisher.matching_status().wait().unwrap().matching() {
                assert!(std::time::Instant::now() < deadline, "{who} subscriber never reached the third peer");
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        }
        drop(probe);
        std::thread::spawn(move || {
            // The session lives as long as its publisher and subscriber are used.
            let _session = session;
            let mut seen = std::collections::HashSet::new();
            while !stop.load(Ordering::Relaxed) {
                if let Ok(Some(sample)) = subscriber.recv_timeout(std::time::Duration::from_millis(10)) {
                    let bytes = sample.payload().to_bytes().into_owned();
                    // The seq sits at offset 8 (docs/wire-format.md); each torque once more.
                    if seen.insert(bytes[8..16].to_vec()) {
                        publisher.put(bytes).wait().unwrap();
                        put.fetch_add(1, Ordering::Relaxed);
                    }
                }
            }
        })
    });
    assert_eq!(all_axes(&r.plant), r.sim["axes"], "duplicates change nothing");
    assert_eq!(r.plant["transport"]["answered"], 2001);
    // A duplicate arrives after its original was taken: an answer to a state already answered.
    // How many of the loop's torques the third peer saw, and how many of its copies reached the
    // plant before the run ended, is the network's to say; each one that did was refused. The
    // only other answers to a state already answered are the controller's answers again to a
    // republished state, at most one each.
    let rejected = &r.plant["transport"]["rejected"];
    let (put, seq_past) = (puts.load(Ordering::Relaxed), rejected["seq_past"].as_u64().unwrap());
    let again = r.controller["reanswered"].as_u64().unwrap();
    assert!(put > 0, "the third peer saw no torque in the whole run");
    assert!(seq_past > 0 && seq_past <= put + again, "{seq_past} refused of {put} duplicates put and {again} answers again: {rejected}");
}

#[test]
fn two_hosts_joined_by_a_veth_pair_close_the_loop_through_a_link_cut() {
    let _loop = one_loop_at_a_time();
    let two = Arc::new(TwoHosts::create().unwrap_or_else(|why| panic!("{why}")));
    let cut = two.clone();
    // Between the hosts the gateways speak mutual TLS, as by default off loopback.
    let keys = std::env::temp_dir().join(format!("attitude-gateway-keys-veth-{}", std::process::id()));
    let hosts = two.hosts().with_keys(&keys);
    // Once the loop runs (not at a time guessed from the start: the gateways' Zenoh session
    // may take longer to open than a whole run) the plant's host loses its link for a second,
    // then gets it back. 10 s of simulation, 10001 lockstep steps through Zenoh, outlast the
    // tenth of a second the loop's statistics take to show that it started.
    let r = lockstep_through_gateways("veth", &hosts, "10", move |_, _| {
        std::thread::spawn(move || {
            await_running_loop("veth");
            cut.link("down");
            std::thread::sleep(std::time::Duration::from_secs(1));
            cut.link("up");
        })
    });
    std::fs::remove_dir_all(&keys).unwrap();
    assert_eq!(all_axes(&r.plant), r.sim["axes"], "the same loop across the two hosts, through TLS and the cut");
    assert_eq!((&r.plant_gateway["link_security"], &r.controller_gateway["link_security"]), (&"mutual_tls".into(), &"mutual_tls".into()));
    assert_eq!(r.plant["transport"]["answered"], 10001);
    // The cut was a silence the run waited through: the link was down for 1 s while the loop
    // ran; the plant republished what it awaited meanwhile.
    assert!(r.plant["transport"]["wall_time_s"].as_f64().unwrap() > 1.0, "{}", r.plant["transport"]);
    assert!(r.plant["transport"]["republished"].as_u64().unwrap() > 0, "{}", r.plant["transport"]);
    println!("through the veth pair and a 1 s cut: {}", r.plant["transport"]);
}

/// A real-time loop at 1 kHz through two gateways between `hosts`: event waits (spinning FIFO
/// loops starve the gateways on two vCPUs, docs/cross-host.md) and a 900 µs budget. The
/// controller waits for its plant when its local one (the gateway) goes away.
struct RealtimeLoop {
    dir: PathBuf,
    prefix: String,
    domains: [String; 2],
    hosts: Hosts,
    plant_gateway: Child,
    controller_gateway: Option<Child>,
    controller: Child,
    plant: Child,
}

impl RealtimeLoop {
    /// Starts the gateways, then both sides for `seconds`.
    fn start(test: &str, hosts: &Hosts, seconds: &str) -> RealtimeLoop {
        let pid = std::process::id();
        let dir = std::env::temp_dir().join(format!("attitude-gateway-test-{test}-{pid}"));
        std::fs::create_dir_all(&dir).unwrap();
        let (prefix, plant_domain, controller_domain) = names(test);
        let file = |name: &str| dir.join(name).to_str().unwrap().to_string();
        let plant_gateway = gateway(&hosts.plant, &hosts.gateway_args("plant", &prefix, &plant_domain));
        let controller_gateway = controller_gateway(hosts, &prefix, &controller_domain);
        // Not waited for: states that go out before the gateways have joined are unanswered,
        // and the plant counts them as it counts any silence; every assertion of a real-time
        // run below holds for that start too (they are made of what the plant counted).
        let side = |ns: &Option<String>, args: &[&str]| command_on(ns, &attitude_rt()).args(args).stderr(Stdio::piped()).spawn().unwrap();
        // A cut link resumes at TCP's next retransmission: with RTOs doubling from at least
        // 200 ms (more under load) after a 1 s cut, at 1.4 s to 2.1 s of silence or later, past
        // the default 2 s peer timeout; the sides wait 5 s before they give the peer up.
        let common = ["--prefix", &prefix, "--wait", "event", "--rt", "off", "--quiet", "--peer-timeout", "5"];
        let controller = side(
            &hosts.controller,
            &[&["controller", "--domain", &controller_domain, "--on-plant-loss", "wait", "--json", &file("controller.json")][..], &common].concat(),
        );
        let plant = side(
            &hosts.plant,
            &[
                &["plant", "--domain", &plant_domain, "--mode", "realtime", "--budget-us", "900", "--duration", seconds][..],
                &["--json", &file("plant.json"), "--csv", &file("plant.csv")],
                &common,
            ]
            .concat(),
        );
        RealtimeLoop {
            hosts: hosts.clone(),
            prefix,
            domains: [plant_domain, controller_domain],
            plant_gateway,
            controller_gateway: Some(controller_gateway),
            controller,
            plant,
            dir,
        }
    }

    /// Starts a controller-side gateway again.
    fn restart_controller_gateway(&mut self) {
        self.controller_gateway = Some(controller_gateway(&self.hosts, &self.prefix, &self.domains[1]));
    }

    /// Kills the controller host's gateway (SIGKILL: nothing of it is cleaned up).
    fn kill_controller_gateway(&mut self) {
        let mut gateway = self.controller_gateway.take().expect("a controller-side gateway runs");
        gateway.kill().unwrap();
        gateway.wait().unwrap();
    }

    /// Waits for both sides, stops the gateways; the plant's and the controller's reports, and
    /// the largest error |x1 − θd| per axis over the run's last second [rad].
    fn finish(mut self) -> (serde_json::Value, serde_json::Value, [f64; 3]) {
        let plant = self.plant.wait_with_output().unwrap();
        let controller = self.controller.wait_with_output().unwrap();
        stop(self.plant_gateway);
        if let Some(gateway) = self.controller_gateway.take() {
            stop(gateway);
        }
        for domain in &self.domains {
            attitude_bridge::transport::remove_domain_leftovers(domain);
        }
        assert!(plant.status.success(), "{}", String::from_utf8_lossy(&plant.stderr));
        assert!(controller.status.success(), "{}", String::from_utf8_lossy(&controller.stderr));
        let text = std::fs::read_to_string(self.dir.join("plant.csv")).unwrap();
        let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
        let rows: Vec<Vec<f64>> = text.lines().skip(1).map(|l| l.split(',').map(|v| v.parse().unwrap_or(f64::NAN)).collect()).collect();
        let end = rows.last().unwrap()[0];
        // The tracking error λ1 = x1 − ψ1 the plant judges, against the reference it publishes.
        let mut final_error = [0.0f64; 3];
        for (i, axis) in ["roll", "pitch", "yaw"].into_iter().enumerate() {
            let column = header.iter().position(|c| *c == format!("{axis}_lambda1")).unwrap();
            for row in rows.iter().filter(|r| r[0] > end - 1.0) {
                final_error[i] = final_error[i].max(row[column].abs());
            }
        }
        let reports = (json(&self.dir.join("plant.json")), json(&self.dir.join("controller.json")), final_error);
        let _ = std::fs::remove_dir_all(&self.dir);
        reports
    }
}

/// The controller host's gateway of a loop through `hosts`.
fn controller_gateway(hosts: &Hosts, prefix: &str, domain: &str) -> Child {
    gateway(&hosts.controller, &hosts.gateway_args("controller", prefix, domain))
}

/// The largest outage of a plant's report.
fn longest_outage(plant: &serde_json::Value) -> serde_json::Value {
    plant["transport"]["outages"].as_array().unwrap().iter().max_by_key(|o| o["cycles"].as_u64()).cloned().expect("an outage")
}

/// What every real-time run through gateways reports: the whole run published, a round-trip
/// histogram to p99.99, and control back on the set-points by the end.
fn assert_realtime_run(plant: &serde_json::Value, final_error: [f64; 3], seconds: u64) {
    assert_eq!(plant["transport"]["published"], seconds * 1000 + 1, "{}", plant["transport"]);
    assert_eq!(plant["diverged"], false);
    let round_trip = plant["latency"].as_array().unwrap().iter().find(|h| h["name"] == "round_trip").unwrap();
    // Every valid answer to the awaited state is timed, however many this machine let arrive
    // in time (beside a CPU hog, fewer than half did): received less the refused, the
    // duplicates and the late ones discarded.
    let t = &plant["transport"];
    let n = |v: &serde_json::Value| v.as_u64().unwrap();
    let refused: u64 = t["rejected"].as_object().unwrap().values().map(n).sum();
    let timed = n(&t["received"]) - refused - n(&t["duplicate_answers"]) - n(&t["late_answers_discarded"]);
    assert!(n(&round_trip["count"]) == timed && timed > 0 && round_trip["p99_99_ns"].as_u64().is_some(), "{round_trip} {t}");
    // Control is back: over the last second the loop tracks the reference within the barrier
    // j9 on every axis. Not the set-point: after a gap the law joins again at the measured
    // state, and its reference model (ζr = 0.25, w = 4 rad/s, settling in about 4 s) still rings
    // from wherever that was, which depends on when this machine let control resume.
    let barrier = [0.05, 0.035, 0.01];
    assert!(final_error.iter().zip(barrier).all(|(&e, j9)| e < j9), "max |λ1| over the last second {final_error:?}, barrier {barrier:?}");
}

#[test]
fn a_killed_gateway_is_an_outage_and_a_restarted_one_brings_control_back() {
    let _loop = one_loop_at_a_time();
    let mut r = RealtimeLoop::start("kill", &Hosts::loopback(), "8");
    // Killed once the plant's live statistics show the loop running.
    await_running_loop("kill");
    r.kill_controller_gateway();
    let down = std::time::Duration::from_millis(1500);
    std::thread::sleep(down);
    // No cleanup by hand: the new gateway removes what the dead one left in its domain.
    r.restart_controller_gateway();
    let (plant, controller, final_error) = r.finish();
    assert_realtime_run(&plant, final_error, 8);
    // To the plant its controller went silent (its local peer, the gateway, lives on) for at
    // least the 1.5 s the gateway was down: no answer crosses without one, whatever number of
    // deadlines a loaded machine skipped meanwhile (985 cycles in a CI run, 1 300 here).
    let outage = longest_outage(&plant);
    assert!(outage["wall_s"].as_f64().unwrap() >= down.as_secs_f64() - 1e-3 && outage["peer_dead"] == false, "{outage}");
    assert!(outage["resumed_t"].as_f64().is_some(), "{outage}");
    // ... and to the controller its plant was lost, then found again after 1.5 s, beyond the
    // barrier: it joined again at the measured state.
    assert!(controller["plant_losses"].as_u64().unwrap() >= 1, "{controller}");
    assert!(controller["rejoined"].as_u64().unwrap() >= 1, "{controller}");
}

#[test]
fn real_time_across_two_hosts_rides_through_a_link_cut() {
    let _loop = one_loop_at_a_time();
    let two = TwoHosts::create().unwrap_or_else(|why| panic!("{why}"));
    // Plain TCP between the two hosts, asked for with --insecure: the real-time path without TLS.
    let r = RealtimeLoop::start("rtcut", &two.hosts(), "8");
    // Cut once the plant's live statistics show the loop running, not after a guessed time.
    await_running_loop("rtcut");
    two.link("down");
    std::thread::sleep(std::time::Duration::from_secs(1));
    two.link("up");
    let (plant, _, final_error) = r.finish();
    assert_realtime_run(&plant, final_error, 8);
    // No answer crosses a link that is down for at least 1 s: the outage runs from the first
    // state left unanswered (published at most a period before the cut) to the first answer
    // after it, however many deadlines a loaded machine skipped meanwhile (those are no
    // cycles, so the wall time is what the cut decides, not the cycle count).
    let outage = longest_outage(&plant);
    assert!(outage["wall_s"].as_f64().unwrap() >= 1.0 - 1e-3 && outage["peer_dead"] == false, "{outage}");
    assert!(outage["cycles"].as_u64().unwrap() > 0, "{outage}");
    assert!(outage["resumed_t"].as_f64().is_some(), "{outage}");
    let round_trip = plant["latency"].as_array().unwrap().iter().find(|h| h["name"] == "round_trip").unwrap();
    println!("real time across the hosts through a 1 s cut: outage {outage}, round trip {round_trip}");
}

#[test]
fn without_keys_a_gateway_refuses_a_plain_link_off_loopback_unless_insecure() {
    let run = |args: &[&str]| std::process::Command::new(env!("CARGO_BIN_EXE_attitude-gateway")).args(args).output().unwrap();
    let prefix = format!("refuse{}", std::process::id());
    // Every interface, and an address of another host: refused before anything listens or
    // connects, naming both ways out.
    for (verb, endpoint) in [("--listen", "tcp/0.0.0.0:7447"), ("--connect", "tcp/10.77.0.1:7447")] {
        let out = run(&["--prefix", &prefix, "--side", "plant", verb, endpoint]);
        let said = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{said}");
        assert!(said.contains(endpoint) && said.contains("--keys DIR") && said.contains("--insecure"), "{said}");
    }
    // With keys only tls/ endpoints; without, no tls/ endpoint.
    let keys = std::env::temp_dir().join(format!("attitude-gateway-keys-refuse-{}", std::process::id()));
    hosts::make_keys(&keys);
    let plant_keys = keys.join("plant");
    let out = run(&["--prefix", &prefix, "--side", "plant", "--keys", plant_keys.to_str().unwrap(), "--listen", "tcp/127.0.0.1:7447"]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("tls/127.0.0.1:7447"));
    let out = run(&["--prefix", &prefix, "--side", "plant", "--listen", "tls/127.0.0.1:7447"]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    std::fs::remove_dir_all(&keys).unwrap();
    // --insecure starts it, with one warning, and its report says so.
    let json = std::env::temp_dir().join(format!("attitude-gateway-insecure-{}.json", std::process::id()));
    let port = hosts::free_port();
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_attitude-gateway"))
        .args(["--prefix", &prefix, "--side", "plant", "--insecure", "--listen", &format!("tcp/0.0.0.0:{port}"), "--json", json.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Listening: its port takes a connection (the session is open).
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(std::time::Instant::now() < deadline, "the insecure gateway never listened");
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let out = stop(child);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(String::from_utf8_lossy(&out.stderr).matches("warning: --insecure").count(), 1);
    assert_eq!(lockstep::json(&json)["link_security"], "insecure");
    std::fs::remove_file(json).unwrap();
}
