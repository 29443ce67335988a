//! Across hosts only the peers given keys take part: between two network namespaces of our own,
//! a lockstep loop runs through two gateways with mutual TLS while strangers on the controller's
//! host (Python `eclipse-zenoh` peers, tests/stranger.py) try to read its states and move its
//! airframe, each told every state the plant publishes so that its torques carry the awaited
//! seq and echo. None of them receives a state or moves anything: the loop's judged numbers
//! equal `sim`'s bit for bit, and the plant's gateway names the connections it refused.

mod hosts;
mod lockstep;
mod zenoh_python;

use attitude_bridge::transport::{iceoryx2_config, state_service_name};
use attitude_wire::samples::StateSample;
use hosts::{command_on, make_keys, TwoHosts};
use iceoryx2::prelude::*;
use lockstep::{all_axes, await_open_gateway, lockstep_through_gateways, names, one_loop_at_a_time};
use std::io::{BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// One stranger: who it is, the host it runs on (the other side's: it crosses the link),
/// where it connects, what it holds and what it puts.
struct Stranger {
    who: &'static str,
    on: Option<String>,
    connect: Vec<String>,
    /// `--ca`, `--cert`, `--key` as it has them.
    holds: Vec<String>,
    puts: &'static str,
}

/// A started stranger: the process, and its standard output past its `ready` line.
struct Started {
    child: Child,
    output: BufReader<ChildStdout>,
}

/// Starts a stranger on its host and waits until it says its session is open and its
/// subscriber and publisher are declared.
fn start(prefix: &str, stranger: &Stranger) -> Started {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/stranger.py");
    let mut command = command_on(&stranger.on, &zenoh_python::python());
    command.arg(script).args(["--prefix", prefix, "--put", stranger.puts]);
    for endpoint in &stranger.connect {
        command.args(["--connect", endpoint]);
    }
    let mut child = command.args(&stranger.holds).stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
    let mut output = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    output.read_line(&mut line).unwrap();
    assert_eq!(line.trim(), "ready", "{}: did not start", stranger.who);
    Started { child, output }
}

/// Hands every state the plant of loop `prefix` publishes in `domain` to `strangers`, as hex
/// lines on their standard input, until `stop`; then ends their input and returns what each
/// printed.
fn relay(domain: &str, prefix: &str, mut strangers: Vec<Started>, stop: &AtomicBool) -> Vec<serde_json::Value> {
    let node = NodeBuilder::new().config(&iceoryx2_config(domain).unwrap()).create::<ipc::Service>().unwrap();
    let name: ServiceName = state_service_name(prefix).as_str().try_into().unwrap();
    // The plant makes the service when it starts, after the strangers.
    let service = loop {
        match node.service_builder(&name).publish_subscribe::<StateSample>().open() {
            Ok(service) => break service,
            Err(_) if !stop.load(Ordering::Relaxed) => std::thread::sleep(std::time::Duration::from_millis(1)),
            Err(e) => panic!("the plant's state service never came: {e:?}"),
        }
    };
    let subscriber = service.subscriber_builder().create().unwrap();
    let mut inputs: Vec<_> = strangers.iter_mut().map(|s| s.child.stdin.take().unwrap()).collect();
    while !stop.load(Ordering::Relaxed) {
        let Some(sample) = subscriber.receive().unwrap() else {
            std::thread::sleep(std::time::Duration::from_micros(200));
            continue;
        };
        let line: String = bytemuck::bytes_of(&*sample).iter().map(|b| format!("{b:02x}")).collect::<String>() + "\n";
        for input in &mut inputs {
            // A stranger that gave up (its output says why) takes no more.
            let _ = input.write_all(line.as_bytes());
        }
    }
    drop(inputs);
    strangers
        .into_iter()
        .map(|mut s| {
            let mut printed = String::new();
            s.output.read_to_string(&mut printed).unwrap();
            let out = s.child.wait_with_output().unwrap();
            assert!(out.status.success(), "a stranger failed: {printed} {}", String::from_utf8_lossy(&out.stderr));
            serde_json::from_str(printed.trim()).unwrap_or_else(|e| panic!("{e}: {printed}"))
        })
        .collect()
}

/// A directory of this test's under the temporary directory.
fn scratch(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("attitude-gateway-{name}-{}", std::process::id()))
}

#[test]
fn strangers_without_our_keys_or_in_the_wrong_role_see_no_state_and_move_nothing() {
    let _loop = one_loop_at_a_time();
    let two = TwoHosts::create().unwrap_or_else(|why| panic!("{why}"));
    let (keys, other) = (scratch("keys-strangers"), scratch("keys-other-ca"));
    // The controller's gateway listens too, so that a peer can try it with the controller's
    // own certificate.
    let mut hosts = two.hosts();
    hosts.controller_listen = Some(format!("tcp/{}:7448", two.controller_address()));
    let hosts = hosts.with_keys(&keys);
    make_keys(&other);
    let (plant_endpoint, controller_endpoint) = (hosts.endpoint.clone(), hosts.controller_listen.clone().unwrap());
    let file = |dir: &Path, side: &str, name: &str| dir.join(side).join(name).to_string_lossy().into_owned();
    let holding = |dir: &Path, side: &str| {
        ["--ca".into(), file(&keys, side, "ca.pem"), "--cert".into(), file(dir, side, "cert.pem"), "--key".into(), file(dir, side, "key.pem")]
            .to_vec()
    };
    let (plant_host, controller_host) = (hosts.plant.clone(), hosts.controller.clone());
    let strangers = [
        Stranger {
            who: "no certificate (our CA trusted; plain TCP tried too)",
            on: controller_host.clone(),
            connect: vec![plant_endpoint.clone(), plant_endpoint.replacen("tls/", "tcp/", 1)],
            holds: vec!["--ca".into(), file(&keys, "plant", "ca.pem")],
            puts: "torque",
        },
        Stranger {
            who: "another CA's controller certificate",
            on: controller_host.clone(),
            connect: vec![plant_endpoint.clone()],
            holds: holding(&other, "controller"),
            puts: "torque",
        },
        Stranger {
            who: "the plant's certificate, at the plant's gateway",
            on: controller_host,
            connect: vec![plant_endpoint.clone()],
            holds: holding(&keys, "plant"),
            puts: "torque",
        },
        Stranger {
            who: "the controller's certificate, at the controller's gateway",
            on: plant_host,
            connect: vec![controller_endpoint],
            holds: holding(&keys, "controller"),
            puts: "state",
        },
    ];
    let printed = Arc::new(Mutex::new(Vec::new()));
    let (prefix, plant_domain, _) = names("strangers");
    let into = printed.clone();
    let r = lockstep_through_gateways("strangers", &hosts, "10", move |_, stop: Arc<AtomicBool>| {
        // The strangers are there before the plant and the controller start: once both
        // gateways listen, so that each stranger's first try reaches them, and the whole run
        // long, each told every state.
        for side in ["plant", "controller"] {
            await_open_gateway("strangers", side);
        }
        let started = strangers.iter().map(|s| start(&prefix, s)).collect();
        std::thread::spawn(move || {
            let outputs = relay(&plant_domain, &prefix, started, &stop);
            *into.lock().unwrap() = strangers.iter().map(|s| s.who).zip(outputs).collect();
        })
    });
    std::fs::remove_dir_all(&keys).unwrap();
    std::fs::remove_dir_all(&other).unwrap();
    let printed = printed.lock().unwrap();
    assert_eq!(printed.len(), 4);
    for (who, out) in printed.iter() {
        // It was told states to answer (or forge) while the loop ran, and received none.
        assert!(out["puts"].as_u64().unwrap() > 0, "{who}: {out}");
        assert_eq!(out["received"], 0, "{who} received samples of the loop: {out}");
    }
    // Those without our keys never got a link; those with one in the wrong role did, to the
    // gateway they asked for only (the gateways gossip no peer), and got nothing through it.
    let peers: Vec<_> = printed.iter().map(|(_, out)| out["peers"].as_u64().unwrap()).collect();
    assert_eq!(peers, [0, 0, 1, 1], "{printed:?}");
    // None of their torques reached the plant, nor their states the controller: every answer
    // the plant refused is the controller's own answer again to a republished state, and the
    // loop is `sim`'s, bit for bit.
    let t = &r.plant["transport"];
    assert_eq!(all_axes(&r.plant), r.sim["axes"], "the loop through TLS with strangers about is the same loop");
    assert_eq!(t["answered"], 10001, "{t}");
    let again = r.controller["reanswered"].as_u64().unwrap();
    let refused = t["rejected"].as_object().unwrap();
    assert!(refused.iter().all(|(why, n)| why == "seq_past" || n == 0), "{t}");
    assert!(refused["seq_past"].as_u64().unwrap() + t["duplicate_answers"].as_u64().unwrap() <= again, "{t} {}", r.controller);
    // The plant's gateway named the refused connections: no certificate, and one it could not
    // verify.
    let log = &r.plant_gateway_log;
    let refusal = format!("gateway: refused a connection on {plant_endpoint}: ");
    assert!(log.contains(&format!("{refusal}peer sent no certificates")), "{log}");
    assert!(log.contains(&format!("{refusal}invalid peer certificate")), "{log}");
    assert_eq!(r.plant_gateway["link_security"], "mutual_tls");
    println!("strangers: {printed:?}\nthe plant gateway's log:\n{log}\nthe controller gateway's:\n{}", r.controller_gateway_log);
}
