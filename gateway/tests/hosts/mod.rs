//! Two "hosts" on one machine for the gateway's tests and benchmark: network namespaces of
//! our own joined by a veth pair, with addresses of our own test hosts (10.77.N.1 and .2).

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// `program` to run in network namespace `ns` (`None`: this one).
pub fn command_on(ns: &Option<String>, program: &Path) -> Command {
    match ns {
        Some(ns) => {
            let mut command = Command::new("ip");
            command.args(["netns", "exec", ns]).arg(program);
            command
        }
        None => Command::new(program),
    }
}

/// Where the two sides run, and the Zenoh endpoint the plant's gateway listens on.
#[derive(Clone)]
pub struct Hosts {
    /// The plant host's namespace (`None`: this one).
    pub plant: Option<String>,
    /// The controller host's namespace.
    pub controller: Option<String>,
    /// The Zenoh endpoint the plant's gateway listens on.
    pub endpoint: String,
    /// The keys `attitude-gateway keys` wrote (each gateway takes its side's directory), or none:
    /// plain TCP.
    pub keys: Option<PathBuf>,
    /// An endpoint the controller's gateway listens on too, besides connecting.
    pub controller_listen: Option<String>,
}

impl Hosts {
    /// Both sides here, on loopback, in plain TCP.
    pub fn loopback() -> Hosts {
        Hosts { plant: None, controller: None, endpoint: format!("tcp/127.0.0.1:{}", free_port()), keys: None, controller_listen: None }
    }

    /// The same hosts with mutual TLS: keys made by `attitude-gateway keys --out keys`, the
    /// endpoint a tls/ one.
    pub fn with_keys(self, keys: &Path) -> Hosts {
        make_keys(keys);
        let endpoint = self.endpoint.replacen("tcp/", "tls/", 1);
        let controller_listen = self.controller_listen.map(|e| e.replacen("tcp/", "tls/", 1));
        Hosts { endpoint, keys: Some(keys.to_path_buf()), controller_listen, ..self }
    }

    /// The arguments of a gateway on `side` ("plant" or "controller") of loop `prefix` in
    /// iceoryx2 domain `domain`: its keys if there are any (else, off loopback, `--insecure`:
    /// these tests measure or exercise the plain link too), and where it listens (the plant)
    /// or connects.
    pub fn gateway_args(&self, side: &str, prefix: &str, domain: &str) -> Vec<String> {
        let mut args = ["--prefix", prefix, "--domain", domain, "--side", side].map(String::from).to_vec();
        match &self.keys {
            Some(keys) => args.extend(["--keys".to_string(), keys.join(side).to_string_lossy().into_owned()]),
            None if !self.endpoint.starts_with("tcp/127.0.0.1:") => args.push("--insecure".to_string()),
            None => {}
        }
        let verb = if side == "plant" { "--listen" } else { "--connect" };
        args.extend([verb.to_string(), self.endpoint.clone()]);
        if let Some(listen) = self.controller_listen.as_ref().filter(|_| side == "controller") {
            args.extend(["--listen".to_string(), listen.clone()]);
        }
        args
    }
}

/// Writes a loop's keys under `out` with `attitude-gateway keys` (removing what was there).
pub fn make_keys(out: &Path) {
    let _ = std::fs::remove_dir_all(out);
    let made = Command::new(env!("CARGO_BIN_EXE_attitude-gateway")).args(["keys", "--out"]).arg(out).output().expect("attitude-gateway runs");
    assert!(made.status.success(), "attitude-gateway keys: {}", String::from_utf8_lossy(&made.stderr));
}

/// Two network namespaces of this test, `a` (the plant's host, 10.77.N.1) and `b` (the
/// controller's, 10.77.N.2), joined by the veth pair `va<pid>`/`vb<pid>`; removed on drop.
pub struct TwoHosts {
    a: String,
    b: String,
    link: String,
}

impl TwoHosts {
    /// The namespaces; a failure names the `ip` step that failed and what it said, so that a
    /// test without namespaces fails saying what is missing. A partial setup is removed on drop.
    pub fn create() -> Result<TwoHosts, String> {
        let pid = std::process::id();
        let hosts = TwoHosts { a: format!("atrt-a-{pid}"), b: format!("atrt-b-{pid}"), link: format!("va{pid}") };
        let net = pid % 250;
        let (a, b, va, vb) = (&hosts.a, &hosts.b, &hosts.link, &format!("vb{pid}"));
        let (address_a, address_b) = (format!("10.77.{net}.1/24"), format!("10.77.{net}.2/24"));
        let steps: [Vec<&str>; 8] = [
            vec!["netns", "add", a],
            vec!["netns", "add", b],
            vec!["link", "add", va, "netns", a, "type", "veth", "peer", "name", vb, "netns", b],
            vec!["-n", a, "addr", "add", &address_a, "dev", va],
            vec!["-n", b, "addr", "add", &address_b, "dev", vb],
            vec!["-n", a, "link", "set", va, "up"],
            vec!["-n", b, "link", "set", vb, "up"],
            vec!["-n", a, "link", "set", "lo", "up"],
        ];
        for step in steps {
            match Command::new("ip").args(&step).output() {
                Ok(out) if out.status.success() => {}
                Ok(out) => {
                    return Err(format!(
                        "precondition missing: network namespaces and a veth pair (the tests run as root): `ip {}` failed: {}",
                        step.join(" "),
                        String::from_utf8_lossy(&out.stderr).trim()
                    ))
                }
                Err(e) => return Err(format!("precondition missing: the `ip` command (iproute2) cannot run: {e}")),
            }
        }
        Ok(hosts)
    }

    /// The plant's side in `a`, the controller's in `b`, the endpoint on `a`'s address.
    pub fn hosts(&self) -> Hosts {
        Hosts {
            plant: Some(self.a.clone()),
            controller: Some(self.b.clone()),
            endpoint: format!("tcp/10.77.{}.1:7447", std::process::id() % 250),
            keys: None,
            controller_listen: None,
        }
    }

    /// The controller host's address.
    pub fn controller_address(&self) -> String {
        format!("10.77.{}.2", std::process::id() % 250)
    }

    /// Takes the plant host's end of the link down or up.
    pub fn link(&self, state: &str) {
        assert!(Command::new("ip").args(["-n", &self.a, "link", "set", &self.link, state]).status().unwrap().success());
    }
}

impl Drop for TwoHosts {
    fn drop(&mut self) {
        for ns in [&self.a, &self.b] {
            let _ = Command::new("ip").args(["netns", "del", ns]).status();
        }
    }
}

/// A TCP port free on loopback now.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}
