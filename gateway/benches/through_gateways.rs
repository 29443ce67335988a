//! The round trip through two gateways, side by side with iceoryx2 alone and with UDP on
//! loopback, in one run: a state sample out and its torque back, event waits (blocking
//! receives) at both ends, the echo in its own process.
//!
//!     cargo bench -p attitude-gateway --bench through_gateways [-- --round-trips N]
//!
//! Rows: iceoryx2 in one domain; UDP on 127.0.0.1 (blocking and busy receive, `attitude-rt
//! bench`'s rows); bare Zenoh (two peers with the gateways' session and publisher options
//! ping-ponging the same payloads over TCP on loopback, blocking receives); the two ends in two
//! iceoryx2 domains joined by two `attitude-gateway`s over TCP on loopback; and the same with
//! the gateways in two network namespaces of our own joined by a veth pair, where this user
//! may make them; each gateway row again with mutual TLS (`--keys`, keys from `attitude-gateway
//! keys`). Percentiles to p99.99 and the ratios to UDP's and to bare Zenoh's.

#[path = "../tests/hosts/mod.rs"]
mod hosts;

use attitude_bridge::clock::{monotonic_ns, process_cpu_ns};
use attitude_bridge::latency::LatencyHistogram;
use attitude_gateway::security::Security;
use attitude_gateway::{decode, publisher, zenoh_config, Options, Side};
use attitude_rt::transport_bench::{echo, measure, Measured, Transport};
use attitude_wire::header::CommandWire;
use attitude_wire::samples::{StateSample, TorqueSample, TORQUE_STATUS_OK};
use attitude_wire::statistics::LatencyStats;
use hosts::{command_on, Hosts, TwoHosts};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;
use zenoh::Wait;

/// One row: what was measured and where.
struct Row {
    name: String,
    measured: Measured,
}

/// The benchmark's own process, run again as the echoing side.
fn echo_process(transport: Transport, domain: &str, endpoint: &str, round_trips: u64) -> Command {
    let mut command = Command::new(std::env::current_exe().expect("the benchmark's path"));
    command.args(["--echo", transport.name(), domain, endpoint, &round_trips.to_string()]).stdout(Stdio::null());
    command
}

fn gateway(ns: &Option<String>, args: &[String]) -> Child {
    command_on(ns, Path::new(env!("CARGO_BIN_EXE_attitude-gateway"))).args(args).stdout(Stdio::null()).spawn().expect("attitude-gateway starts")
}

/// `round_trips` (after `warm_up`) of `transport` between domains `domains` (the same one: no
/// gateways), with gateways between `hosts` when the domains differ.
fn row(name: &str, transport: Transport, domains: [&str; 2], hosts: Option<&Hosts>, round_trips: u64, warm_up: u64) -> Row {
    let pid = std::process::id();
    let dir = std::env::temp_dir().join(format!("attitude-gateway-bench-{pid}-{name}"));
    std::fs::create_dir_all(&dir).unwrap();
    let prefix = format!("gwbench{pid}/{name}");
    let endpoint = if transport.iceoryx2() { prefix.clone() } else { dir.to_string_lossy().into_owned() };
    let gateways = hosts.map(|h| {
        let plant = gateway(&h.plant, &h.gateway_args("plant", &prefix, domains[0]));
        let controller = gateway(&h.controller, &h.gateway_args("controller", &prefix, domains[1]));
        std::thread::sleep(std::time::Duration::from_millis(500));
        [plant, controller]
    });
    let mut child = None;
    let measured = measure(transport, domains[0], &endpoint, round_trips, warm_up, || {
        child = Some(echo_process(transport, domains[1], &endpoint, round_trips + warm_up).spawn()?);
        // Behind gateways the measuring side's peer is its gateway, there already: the echo
        // must be subscribed before the first state, which nothing would send again.
        if hosts.is_some() {
            std::thread::sleep(std::time::Duration::from_millis(500));
        }
        Ok(())
    });
    let echoed = child.expect("the echo started").wait().unwrap();
    for mut gateway in gateways.into_iter().flatten() {
        Command::new("kill").args(["-TERM", &gateway.id().to_string()]).status().unwrap();
        gateway.wait().unwrap();
    }
    for domain in domains.iter().filter(|d| !d.is_empty()) {
        attitude_bridge::transport::remove_domain_leftovers(domain);
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(echoed.success(), "{name}: the echo failed");
    Row { name: name.to_string(), measured: measured.unwrap_or_else(|e| panic!("{name}: {e}")) }
}

/// The keys of the bare Zenoh row.
fn zenoh_keys() -> (String, String) {
    let pid = std::env::var("ATTITUDE_GATEWAY_BENCH_PID").unwrap_or_else(|_| std::process::id().to_string());
    (format!("attitude-rt-bench/{pid}/state"), format!("attitude-rt-bench/{pid}/torque"))
}

/// A Zenoh peer as a gateway opens it (peer mode, no scouting), listening on or connecting to
/// `endpoint`.
fn zenoh_peer(listen: bool, endpoint: &str) -> zenoh::Session {
    let endpoints = vec![endpoint.to_string()];
    let options = Options {
        prefix: String::new(),
        side: Side::Plant,
        domain: String::new(),
        listen: if listen { endpoints.clone() } else { Vec::new() },
        connect: if listen { Vec::new() } else { endpoints },
        zenoh_config: None,
        security: Security::Loopback,
    };
    zenoh::open(zenoh_config(&options).expect("the gateways' Zenoh configuration")).wait().expect("a Zenoh session")
}

/// Waits until `publisher` has a subscriber.
fn await_matching(publisher: &zenoh::pubsub::Publisher<'_>) {
    while !publisher.matching_status().wait().expect("the matching status").matching() {
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// The echo of the bare Zenoh row: answers `round_trips` states with a torque.
fn zenoh_echo(endpoint: &str, round_trips: u64) {
    let session = zenoh_peer(false, endpoint);
    let (state_key, torque_key) = zenoh_keys();
    let torque_out = publisher(&session, "torque", torque_key).expect("a Zenoh publisher");
    // Subscribed only once the answers have somewhere to go: the first state is never resent.
    await_matching(&torque_out);
    let state_in = session.declare_subscriber(state_key).wait().expect("a Zenoh subscriber");
    for _ in 0..round_trips {
        let sample = state_in.recv().expect("a state");
        let state: StateSample = decode(&sample.payload().to_bytes()).expect("a state sample's bytes");
        let torque = TorqueSample::answer(&state, monotonic_ns(), TORQUE_STATUS_OK, [0.0; 3]);
        torque_out.put(bytemuck::bytes_of(&torque).to_vec()).wait().expect("the torque goes out");
    }
    std::thread::sleep(Duration::from_millis(100));
}

/// Bare Zenoh: the same payloads between two peers over TCP on loopback, no iceoryx2.
fn zenoh_row(round_trips: u64, warm_up: u64) -> Row {
    let endpoint = Hosts::loopback().endpoint;
    let session = zenoh_peer(true, &endpoint);
    let (state_key, torque_key) = zenoh_keys();
    let torque_in = session.declare_subscriber(torque_key).wait().expect("a Zenoh subscriber");
    let state_out = publisher(&session, "state", state_key).expect("a Zenoh publisher");
    let mut echo = Command::new(std::env::current_exe().expect("the benchmark's path"))
        .args(["--zenoh-echo", &endpoint, &(round_trips + warm_up).to_string()])
        .env("ATTITUDE_GATEWAY_BENCH_PID", std::process::id().to_string())
        .stdout(Stdio::null())
        .spawn()
        .expect("the Zenoh echo starts");
    await_matching(&state_out);
    let mut histogram = LatencyHistogram::new("round_trip");
    let (mut wall_start, mut cpu_start) = (monotonic_ns(), process_cpu_ns());
    for seq in 0..round_trips + warm_up {
        if seq == warm_up {
            (wall_start, cpu_start) = (monotonic_ns(), process_cpu_ns());
        }
        let state = StateSample { seq, t_pub_ns: monotonic_ns(), ..StateSample::blank() };
        state_out.put(bytemuck::bytes_of(&state).to_vec()).wait().expect("the state goes out");
        let answer =
            torque_in.recv_timeout(Duration::from_secs(2)).expect("the Zenoh subscriber").unwrap_or_else(|| panic!("bare Zenoh: no answer to {seq}"));
        let torque: TorqueSample = decode(&answer.payload().to_bytes()).expect("a torque sample's bytes");
        assert_eq!(torque.seq, seq, "bare Zenoh: the answer to another state");
        if seq >= warm_up {
            histogram.record(monotonic_ns() - state.t_pub_ns);
        }
    }
    let wall = monotonic_ns() - wall_start;
    assert!(echo.wait().unwrap().success(), "bare Zenoh: the echo failed");
    Row {
        name: "zenoh, bare".into(),
        measured: Measured {
            round_trip: histogram.summary(),
            round_trips_per_s: round_trips as f64 * 1e9 / wall.max(1) as f64,
            cpu_percent: 100.0 * (process_cpu_ns() - cpu_start) as f64 / wall.max(1) as f64,
        },
    }
}

fn table(rows: &[Row], round_trips: u64) -> String {
    let udp = &rows.iter().find(|r| r.name == "udp-blocking").expect("the UDP row").measured.round_trip;
    let zenoh = &rows.iter().find(|r| r.name == "zenoh, bare").expect("the bare Zenoh row").measured.round_trip;
    let mut s = format!("{round_trips} round trips per row, in µs; × = against udp-blocking's or bare Zenoh's same percentile\n\n");
    s.push_str("| path | p50 | p90 | p99 | p99.9 | p99.99 | max | p50 × UDP | p99.99 × UDP | p50 × Zenoh | round trips/s |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        let l: &LatencyStats = &r.measured.round_trip.stats;
        s.push_str(&format!(
            "| {} | {} | {:.1} | {:.1} | {:.2} | {:.0} |\n",
            r.name,
            l.percentiles_us().map(|v| format!("{v:.1}")).join(" | "),
            l.p50_ns as f64 / udp.stats.p50_ns as f64,
            l.p99_99_ns as f64 / udp.stats.p99_99_ns as f64,
            l.p50_ns as f64 / zenoh.stats.p50_ns as f64,
            r.measured.round_trips_per_s,
        ));
    }
    s
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--echo") {
        let transport = [Transport::Iceoryx2Event, Transport::UdpBlocking, Transport::UdpPoll]
            .into_iter()
            .find(|t| t.name() == args[1])
            .expect("a transport of this benchmark");
        echo(transport, &args[2], &args[3], args[4].parse().unwrap()).expect("the echo answers");
        return;
    }
    if args.first().map(String::as_str) == Some("--zenoh-echo") {
        zenoh_echo(&args[1], args[2].parse().unwrap());
        return;
    }
    let round_trips = args.iter().position(|a| a == "--round-trips").map_or(20_000, |i| args[i + 1].parse().expect("--round-trips N"));
    let warm_up = round_trips / 10;
    let pid = std::process::id();
    let (a, b) = (format!("gwba{pid}"), format!("gwbb{pid}"));
    // The TLS rows' keys, made by `attitude-gateway keys` (again for each row).
    let keys = std::env::temp_dir().join(format!("attitude-gateway-bench-keys-{pid}"));
    let mut rows = vec![
        row("iceoryx2-event", Transport::Iceoryx2Event, ["", ""], None, round_trips, warm_up),
        row("udp-blocking", Transport::UdpBlocking, ["", ""], None, round_trips, warm_up),
        row("udp-poll", Transport::UdpPoll, ["", ""], None, round_trips, warm_up),
        zenoh_row(round_trips, warm_up),
        row("gateways, loopback", Transport::Iceoryx2Event, [&a, &b], Some(&Hosts::loopback()), round_trips, warm_up),
        row("gateways, loopback, TLS", Transport::Iceoryx2Event, [&a, &b], Some(&Hosts::loopback().with_keys(&keys)), round_trips, warm_up),
    ];
    match TwoHosts::create() {
        Ok(two) => {
            rows.push(row("gateways, veth", Transport::Iceoryx2Event, [&a, &b], Some(&two.hosts()), round_trips, warm_up));
            rows.push(row("gateways, veth, TLS", Transport::Iceoryx2Event, [&a, &b], Some(&two.hosts().with_keys(&keys)), round_trips, warm_up));
        }
        Err(why) => eprintln!("no veth row: {why}"),
    }
    let _ = std::fs::remove_dir_all(&keys);
    print!("{}", table(&rows, round_trips));
}
