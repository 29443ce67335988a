//! The attitude-rt gateway: forwards one loop's iceoryx2 services between this host and a Zenoh
//! session, sample bytes unchanged, so that plant and controller can run on different hosts.
//!
//! On the plant's host (`Side::Plant`) it stands in for the controller: local `P/state` goes
//! out to `attitude-rt/P/state`, and `attitude-rt/P/torque`, `attitude-rt/P/diagnostics` and
//! `attitude-rt/P/identity` come in to local `P/torque`, `P/diagnostics` and `P/identity`. On the controller's host (`Side::Controller`)
//! it stands in for the plant, the other way round. Validation stays at the endpoints: the
//! gateway checks only that a sample has its type's size.
//!
//! Between hosts the links are mutual TLS with the loop's keys (`attitude-gateway keys`), and
//! each gateway's access control lets the other side's certificate do only its part
//! ([`security`]); a plain link is refused off loopback unless asked for.

pub mod forward;
pub mod keys;
pub mod log;
pub mod security;

use attitude_bridge::clock::monotonic_ns;
use bytemuck::Pod;
use security::{check_endpoints, LinkSecurity, Refused, Security};
use serde::Serialize;
use std::path::PathBuf;
use zenoh::pubsub::Publisher;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

/// Which host this gateway is on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// The plant's host: the gateway plays the controller locally.
    Plant,
    /// The controller's host: the gateway plays the plant locally.
    Controller,
}

/// How a gateway is set up.
#[derive(Debug, Clone)]
pub struct Options {
    /// Service prefix of the loop.
    pub prefix: String,
    /// Which host this is.
    pub side: Side,
    /// iceoryx2 domain of the local services (`""`: the default).
    pub domain: String,
    /// Zenoh endpoints to listen on, e.g. `tcp/10.0.0.1:7447`.
    pub listen: Vec<String>,
    /// Zenoh endpoints to connect to.
    pub connect: Vec<String>,
    /// A Zenoh configuration file to start from.
    pub zenoh_config: Option<PathBuf>,
    /// What protects the links.
    pub security: Security,
}

/// Samples of one service that crossed, in one direction.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Flow {
    /// Forwarded.
    pub forwarded: u64,
    /// Not forwarded: the other side refused it (a Zenoh put or a local send failed).
    pub dropped: u64,
    /// From the network with the wrong size for its type: not forwarded.
    pub malformed: u64,
}

/// What a gateway did, written when it stops.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Service prefix.
    pub prefix: String,
    /// Which host.
    pub side: Side,
    /// iceoryx2 domain.
    pub domain: String,
    /// What protected the links.
    pub link_security: LinkSecurity,
    /// `P/state`.
    pub state: Flow,
    /// `P/torque`.
    pub torque: Flow,
    /// `P/diagnostics`.
    pub diagnostics: Flow,
    /// `P/identity`.
    pub identity: Flow,
    /// Wall time from start to stop [s].
    pub wall_time_s: f64,
    /// Why it stopped.
    pub exit_reason: String,
}

/// The Zenoh key expression of one of a loop's services: `attitude-rt/<prefix>/<service>`.
pub fn key(prefix: &str, service: &str) -> String {
    format!("attitude-rt/{prefix}/{service}")
}

/// The name a value of one of the report's enums has in its JSON (`plant`, `mutual_tls`).
pub fn json_name(value: impl Serialize) -> String {
    serde_json::to_value(value).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default()
}

/// A wire sample from network bytes, if they have its size.
pub fn decode<T: Pod>(bytes: &[u8]) -> Option<T> {
    (bytes.len() == core::mem::size_of::<T>()).then(|| bytemuck::pod_read_unaligned(bytes))
}

/// The Zenoh configuration: the file if given, else the defaults, as a peer that finds its
/// peers only through `listen` and `connect` (multicast scouting off: nothing is sent to an
/// address nobody named; gossip off: no peer learns of another through it, nor is told to
/// connect where nobody named; no listening where none was asked for, where Zenoh's default
/// would listen on every interface), with mutual TLS and access control when keys are given. Refused
/// (a usage error) when the endpoints it would use do not fit `options.security`.
pub fn zenoh_config(options: &Options) -> Result<zenoh::Config, Refused> {
    let mut config = match &options.zenoh_config {
        Some(path) => zenoh::Config::from_file(path).map_err(|e| Refused(format!("{}: {e}", path.display())))?,
        None => zenoh::Config::default(),
    };
    let set = |config: &mut zenoh::Config, key: &str, value: String| {
        config.insert_json5(key, &value).map_err(|e| Refused(format!("zenoh config {key}: {e}")))
    };
    if options.zenoh_config.is_none() {
        set(&mut config, "mode", "\"peer\"".into())?;
        set(&mut config, "scouting/multicast/enabled", "false".into())?;
        set(&mut config, "scouting/gossip/enabled", "false".into())?;
        set(&mut config, "listen/endpoints", "[]".into())?;
    }
    let list = |endpoints: &[String]| serde_json::to_string(endpoints).expect("strings serialize");
    if !options.listen.is_empty() {
        set(&mut config, "listen/endpoints", list(&options.listen))?;
    }
    if !options.connect.is_empty() {
        set(&mut config, "connect/endpoints", list(&options.connect))?;
    }
    check_endpoints(&options.security, &endpoints(&config, "listen/endpoints"), &endpoints(&config, "connect/endpoints"))?;
    if let Security::MutualTls(dir) = &options.security {
        for (key, value) in security::tls_settings(dir).map_err(Refused)? {
            set(&mut config, key, value)?;
        }
        set(&mut config, "access_control", security::access_control(options.side, &options.prefix).to_string())?;
    }
    Ok(config)
}

/// Every endpoint of the list at `key` of a Zenoh configuration, for any mode.
fn endpoints(config: &zenoh::Config, key: &str) -> Vec<String> {
    let value: serde_json::Value = config.get_json(key).ok().and_then(|json| serde_json::from_str(&json).ok()).unwrap_or_default();
    let lists = match value {
        serde_json::Value::Object(by_mode) => by_mode.into_iter().map(|(_, list)| list).collect(),
        list => vec![list],
    };
    lists.iter().filter_map(serde_json::Value::as_array).flatten().filter_map(|e| e.as_str().map(str::to_string)).collect()
}

/// A publisher of `service` on `key` with the gateways' options: express (no batching) and
/// real-time priority. A state or a torque is dropped rather than blocked on a congested link
/// (one that waits is late, the endpoints count what never arrives, and a lockstep plant sends
/// its state again); diagnostics and identities block instead: nothing sends them again, and
/// what the plant judges from them must be whole.
pub fn publisher<'s>(session: &'s zenoh::Session, service: &str, key: String) -> zenoh::Result<Publisher<'s>> {
    let congestion = match service {
        "state" | "torque" => CongestionControl::Drop,
        _ => CongestionControl::Block,
    };
    session.declare_publisher(key).congestion_control(congestion).priority(Priority::RealTime).express(true).wait()
}

/// Forwards the loop's services over a Zenoh session of `config` (from [`zenoh_config`]) until
/// SIGINT or SIGTERM; fails only when it cannot start.
pub fn run(options: &Options, config: zenoh::Config) -> Result<Report, String> {
    let started = monotonic_ns();
    let session = zenoh::open(config).wait().map_err(|e| format!("cannot open the Zenoh session: {e}"))?;
    // The session is open: its listeners are bound.
    let none = |list: &[String]| if list.is_empty() { "nothing".to_string() } else { list.join(", ") };
    eprintln!(
        "gateway: {} side of {} open, links {}: listening on {}, connecting to {}",
        json_name(options.side),
        options.prefix,
        json_name(options.security.in_force()),
        none(&options.listen),
        none(&options.connect)
    );
    let bridge = forward::Bridge { session: &session, prefix: &options.prefix, domain: &options.domain };
    let flows = forward::Flows::default();
    let ended = match options.side {
        Side::Plant => bridge.plant_side(&flows),
        Side::Controller => bridge.controller_side(&flows),
    };
    Ok(Report {
        prefix: options.prefix.clone(),
        side: options.side,
        domain: options.domain.clone(),
        link_security: options.security.in_force(),
        state: flows.state.flow(),
        torque: flows.torque.flow(),
        diagnostics: flows.diagnostics.flow(),
        identity: flows.identity.flow(),
        wall_time_s: (monotonic_ns() - started) as f64 / 1e9,
        exit_reason: ended.err().unwrap_or_else(|| "stopped by signal".into()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use attitude_wire::samples::{StateSample, TorqueSample};

    #[test]
    fn samples_cross_as_their_own_bytes_and_nothing_of_another_size_does() {
        let state = StateSample { seq: 7, ..StateSample::blank() };
        let bytes = bytemuck::bytes_of(&state).to_vec();
        assert_eq!(decode::<StateSample>(&bytes), Some(state));
        assert_eq!(decode::<StateSample>(&bytes[1..]), None);
        assert_eq!(decode::<TorqueSample>(&bytes), None);
        assert_eq!(key("x", "torque"), "attitude-rt/x/torque");
    }

    #[test]
    fn the_default_zenoh_config_scouts_nothing_and_takes_the_endpoints() {
        let options = Options {
            prefix: "p".into(),
            side: Side::Plant,
            domain: String::new(),
            listen: vec!["tcp/127.0.0.1:7447".into()],
            connect: vec![],
            zenoh_config: None,
            security: Security::Loopback,
        };
        let config = zenoh_config(&options).unwrap();
        assert_eq!(config.get_json("scouting/multicast/enabled").unwrap(), "false");
        assert_eq!(config.get_json("scouting/gossip/enabled").unwrap(), "false");
        assert_eq!(endpoints(&config, "listen/endpoints"), ["tcp/127.0.0.1:7447"]);
        // Connecting only, it listens nowhere: Zenoh's default would be every interface.
        let connecting = Options { listen: vec![], connect: vec!["tcp/127.0.0.1:7447".into()], ..options.clone() };
        assert_eq!(endpoints(&zenoh_config(&connecting).unwrap(), "listen/endpoints"), Vec::<String>::new());
        // A configuration file's endpoints are held to the same rule as the command line's.
        let file = std::env::temp_dir().join(format!("attitude-gateway-config-{}.json5", std::process::id()));
        std::fs::write(&file, r#"{ mode: "peer", listen: { endpoints: ["tcp/0.0.0.0:7447"] } }"#).unwrap();
        let from_file = Options { listen: vec![], zenoh_config: Some(file.clone()), ..options };
        assert!(zenoh_config(&from_file).unwrap_err().0.contains("tcp/0.0.0.0:7447"));
        std::fs::remove_file(file).unwrap();
    }
}
