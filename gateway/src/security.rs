//! Who may join a loop's Zenoh session: mutual TLS with the loop's keys, the key expressions
//! each side's peer may use, and the refusal of a plain link off loopback.

use crate::keys::{common_name, CA_FILE, CERT_FILE, KEY_FILE};
use crate::{key, Side};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// What protects a gateway's Zenoh links.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Security {
    /// Mutual TLS with the keys of this side's directory (`attitude-gateway keys`).
    MutualTls(PathBuf),
    /// Plain TCP on loopback only: nothing off this host can reach it.
    Loopback,
    /// Plain TCP wherever asked (`--insecure`): anyone who reaches an endpoint joins the loop.
    Insecure,
}

/// What the report says was in force.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkSecurity {
    /// Mutual TLS and access control by certificate.
    MutualTls,
    /// Plain TCP, on loopback only.
    PlainLoopback,
    /// Plain TCP off loopback, asked for with `--insecure`.
    Insecure,
}

impl Security {
    /// What the report names.
    pub fn in_force(&self) -> LinkSecurity {
        match self {
            Security::MutualTls(_) => LinkSecurity::MutualTls,
            Security::Loopback => LinkSecurity::PlainLoopback,
            Security::Insecure => LinkSecurity::Insecure,
        }
    }
}

/// Why a gateway will not start with these endpoints: a usage error, named with its fix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Refused(pub String);

/// Checks the endpoints a gateway would listen on and connect to against `security`: with keys
/// only `tls/` endpoints; without, only `tcp/` ones, and off loopback only if insecure.
pub fn check_endpoints(security: &Security, listen: &[String], connect: &[String]) -> Result<(), Refused> {
    for (verb, endpoint) in listen.iter().map(|e| ("listen on", e)).chain(connect.iter().map(|e| ("connect to", e))) {
        let (protocol, address) = endpoint.split_once('/').unwrap_or(("", endpoint));
        match (security, protocol) {
            (Security::MutualTls(_), "tls") | (Security::Insecure, "tcp") => {}
            (Security::Loopback, "tcp") if is_loopback(address) => {}
            (Security::MutualTls(_), _) => {
                return Err(Refused(format!("with --keys a gateway would {verb} {endpoint} only as tls/{address}: write the endpoint tls/…")));
            }
            (_, "tls") => {
                return Err(Refused(format!("cannot {verb} {endpoint} without certificates: give --keys DIR (attitude-gateway keys --out DIR)")))
            }
            (Security::Loopback, "tcp") => {
                return Err(Refused(format!(
                    "refusing to {verb} {endpoint} in plain TCP: anyone who reaches it could read every state and move the airframe; \
                     give --keys DIR for mutual TLS (attitude-gateway keys --out DIR, docs/cross-host.md), or --insecure to accept that"
                )));
            }
            _ => return Err(Refused(format!("cannot {verb} {endpoint}: the gateway speaks tcp/ and tls/ endpoints only"))),
        }
    }
    Ok(())
}

/// Whether an endpoint's address (`HOST:PORT`, maybe with Zenoh's `#…` or `?…` tail) is on
/// loopback: `localhost`, 127.0.0.0/8 or ::1.
pub fn is_loopback(address: &str) -> bool {
    let address = address.split(['#', '?']).next().unwrap_or_default();
    let host = address.rsplit_once(':').map_or(address, |(host, _)| host);
    let host = host.trim_start_matches('[').trim_end_matches(']');
    host == "localhost" || host.parse::<std::net::IpAddr>().is_ok_and(|ip| ip.is_loopback())
}

/// The Zenoh settings of mutual TLS with `dir`'s keys: this side presents its certificate on
/// every link, whether it listens or connects, and takes only peers whose certificate the
/// loop's CA signed. The peer's name is not checked against the address connected to: the CA
/// signs two certificates, and which side a peer is comes from its certificate's common name
/// in the access control, whatever address it has.
pub fn tls_settings(dir: &Path) -> Result<Vec<(&'static str, String)>, String> {
    let file = |name: &str| {
        let path = dir.join(name);
        std::fs::metadata(&path).map_err(|e| format!("--keys {}: {name}: {e} (attitude-gateway keys --out DIR writes it)", dir.display()))?;
        Ok::<_, String>(serde_json::to_string(&path).expect("paths of keys serialize"))
    };
    let (ca, cert, key) = (file(CA_FILE)?, file(CERT_FILE)?, file(KEY_FILE)?);
    Ok(vec![
        ("transport/link/tls/root_ca_certificate", ca),
        ("transport/link/tls/listen_certificate", cert.clone()),
        ("transport/link/tls/listen_private_key", key.clone()),
        ("transport/link/tls/connect_certificate", cert),
        ("transport/link/tls/connect_private_key", key),
        ("transport/link/tls/enable_mtls", "true".into()),
        ("transport/link/tls/verify_name_on_connect", "false".into()),
    ])
}

/// Zenoh's access control for a gateway on `side` of loop `prefix`: everything is denied but
/// what the other side's certificate may do. The plant's gateway sends that peer states and
/// takes its torques, diagnostics and identity; the controller's gateway the reverse. A peer
/// with this side's certificate, or the other side's used the wrong way round, gets nothing.
pub fn access_control(side: Side, prefix: &str) -> serde_json::Value {
    let keys = |services: &[&str]| services.iter().map(|s| key(prefix, s)).collect::<Vec<_>>();
    let (to_peer, from_peer) = match side {
        Side::Plant => (keys(&["state"]), keys(&["torque", "diagnostics", "identity"])),
        Side::Controller => (keys(&["torque", "diagnostics", "identity"]), keys(&["state"])),
    };
    let peer = common_name(match side {
        Side::Plant => Side::Controller,
        Side::Controller => Side::Plant,
    });
    let rule = |id: &str, message: &str, flow: &str, key_exprs: &[String]| serde_json::json!({ "id": id, "messages": [message], "flows": [flow], "permission": "allow", "key_exprs": key_exprs });
    serde_json::json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": [
            rule("puts_to_peer", "put", "egress", &to_peer),
            rule("peer_subscribes", "declare_subscriber", "ingress", &to_peer),
            rule("puts_from_peer", "put", "ingress", &from_peer),
            rule("subscribes_at_peer", "declare_subscriber", "egress", &from_peer),
        ],
        "subjects": [{ "id": "peer", "cert_common_names": [peer] }],
        "policies": [{ "rules": ["puts_to_peer", "peer_subscribes", "puts_from_peer", "subscribes_at_peer"], "subjects": ["peer"] }],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tls() -> Security {
        Security::MutualTls(PathBuf::from("k"))
    }

    #[test]
    fn plain_tcp_off_loopback_is_refused_unless_insecure_and_keys_take_tls_endpoints_only() {
        let v = |e: &[&str]| e.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        let loopback = v(&["tcp/127.0.0.1:7447", "tcp/[::1]:7447", "tcp/localhost:7447#iface=lo", "tcp/127.3.4.5:1"]);
        assert_eq!(check_endpoints(&Security::Loopback, &loopback, &loopback), Ok(()));
        for away in ["tcp/10.0.0.1:7447", "tcp/0.0.0.0:7447", "tcp/[::]:7447", "tcp/plant.lab:7447"] {
            let refused = check_endpoints(&Security::Loopback, &v(&[away]), &[]).unwrap_err().0;
            assert!(refused.contains("--keys") && refused.contains("--insecure"), "{refused}");
            assert!(check_endpoints(&Security::Loopback, &[], &v(&[away])).is_err(), "{away}");
            assert_eq!(check_endpoints(&Security::Insecure, &v(&[away]), &v(&[away])), Ok(()));
        }
        assert_eq!(check_endpoints(&tls(), &v(&["tls/10.0.0.1:7447"]), &v(&["tls/10.0.0.2:7447"])), Ok(()));
        assert!(check_endpoints(&tls(), &v(&["tcp/127.0.0.1:7447"]), &[]).unwrap_err().0.contains("tls/127.0.0.1:7447"));
        assert!(check_endpoints(&Security::Insecure, &[], &v(&["tls/10.0.0.1:7447"])).unwrap_err().0.contains("--keys"));
        assert!(check_endpoints(&Security::Insecure, &v(&["udp/10.0.0.1:7447"]), &[]).is_err());
    }

    #[test]
    fn each_gateway_lets_the_other_sides_certificate_do_only_its_part() {
        let plant = access_control(Side::Plant, "p");
        assert_eq!(plant["default_permission"], "deny");
        assert_eq!(plant["subjects"][0]["cert_common_names"], serde_json::json!(["attitude-rt controller"]));
        let rule = |acl: &serde_json::Value, id: &str| acl["rules"].as_array().unwrap().iter().find(|r| r["id"] == id).unwrap()["key_exprs"].clone();
        assert_eq!(rule(&plant, "puts_to_peer"), serde_json::json!(["attitude-rt/p/state"]));
        assert_eq!(
            rule(&plant, "puts_from_peer"),
            serde_json::json!(["attitude-rt/p/torque", "attitude-rt/p/diagnostics", "attitude-rt/p/identity"])
        );
        let controller = access_control(Side::Controller, "p");
        assert_eq!(controller["subjects"][0]["cert_common_names"], serde_json::json!(["attitude-rt plant"]));
        assert_eq!(rule(&controller, "puts_from_peer"), serde_json::json!(["attitude-rt/p/state"]));
        // What Zenoh reads: the configuration takes it.
        let mut config = zenoh::Config::default();
        config.insert_json5("access_control", &controller.to_string()).unwrap();
    }
}
