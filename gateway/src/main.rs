//! `attitude-gateway`: one loop's services between this host's iceoryx2 and Zenoh.

use attitude_gateway::keys::{side_dir, write_keys};
use attitude_gateway::security::{Refused, Security};
use attitude_gateway::{json_name, run, zenoh_config, Options, Report, Side};
use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// Bridges the attitude-rt services of prefix P between this host and another over Zenoh.
#[derive(Parser)]
#[command(version, about, args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
struct Args {
    /// Another job than forwarding.
    #[command(subcommand)]
    command: Option<Job>,
    /// Service prefix of the loop.
    #[arg(long, default_value = "attitude-rt")]
    prefix: String,
    /// Which host this is: the plant's (the gateway plays the controller here) or the
    /// controller's (it plays the plant).
    #[arg(long, value_enum, required = true)]
    side: Option<Side>,
    /// iceoryx2 domain of the local services [default: iceoryx2's own].
    #[arg(long, value_name = "D", default_value = "")]
    domain: String,
    /// Zenoh endpoint to listen on, e.g. tcp/10.0.0.1:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    listen: Vec<String>,
    /// Zenoh endpoint to connect to (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    connect: Vec<String>,
    /// A Zenoh configuration file to start from (json5); --listen and --connect override it.
    #[arg(long, value_name = "FILE")]
    zenoh_config: Option<PathBuf>,
    /// This side's keys (a directory `attitude-gateway keys` wrote): mutual TLS on tls/
    /// endpoints only, and only the other side's certificate may take part.
    #[arg(long, value_name = "DIR", conflicts_with = "insecure")]
    keys: Option<PathBuf>,
    /// Without --keys, listen and connect in plain TCP off loopback too: anyone who reaches an
    /// endpoint reads every state and can answer in the controller's place.
    #[arg(long)]
    insecure: bool,
    /// Write the report as JSON to this file when stopped.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

/// The jobs besides forwarding.
#[derive(Subcommand)]
enum Job {
    /// Writes a new CA of one loop and a certificate and key for each side, readable by their
    /// owner only: DIR/plant goes to the plant's host, DIR/controller to the controller's.
    Keys {
        /// Directory to write them to (made if missing; keys in it are never overwritten).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
    },
}

/// Writes the keys and says which directory goes to which host.
fn keys(out: &std::path::Path) -> ExitCode {
    if let Err(e) = write_keys(out) {
        eprintln!("error: {e}");
        return ExitCode::from(1);
    }
    let (plant, controller) = (side_dir(out, Side::Plant), side_dir(out, Side::Controller));
    println!("wrote a new CA and one certificate and key per side (files 0600, directories 0700):");
    println!("  {}  -> the plant's host:      attitude-gateway --side plant --keys DIR --listen tls/ADDRESS:7447", plant.display());
    println!("  {}  -> the controller's host: attitude-gateway --side controller --keys DIR --connect tls/ADDRESS:7447", controller.display());
    println!("Copy each directory to its host only (e.g. scp -rp); the CA's own key is not kept: to add or replace a host, make new keys for both.");
    ExitCode::SUCCESS
}

fn main() -> ExitCode {
    let args = Args::parse();
    if let Some(Job::Keys { out }) = &args.command {
        return keys(out);
    }
    attitude_bridge::transport::quiet_iceoryx2_logs();
    if let Err(e) = attitude_bridge::signal::install_stop_handlers() {
        eprintln!("error: cannot handle SIGINT and SIGTERM, the report would be lost: {e}");
        return ExitCode::from(1);
    }
    let security = match (args.keys, args.insecure) {
        (Some(dir), _) => Security::MutualTls(dir),
        (None, true) => Security::Insecure,
        (None, false) => Security::Loopback,
    };
    let options = Options {
        prefix: args.prefix,
        side: args.side.expect("clap requires --side"),
        domain: args.domain,
        listen: args.listen,
        connect: args.connect,
        zenoh_config: args.zenoh_config,
        security,
    };
    let config = match zenoh_config(&options) {
        Ok(config) => config,
        Err(Refused(why)) => {
            eprintln!("error: {why}");
            return ExitCode::from(2);
        }
    };
    if options.security == Security::Insecure {
        eprintln!(
            "warning: --insecure: these links are plain TCP; anyone who reaches them reads every state and can answer in the controller's place"
        );
    }
    attitude_gateway::log::install(&options.listen);
    let ran = run(&options, config);
    attitude_bridge::transport::release_domain(&options.domain);
    let report = match ran {
        Ok(report) => report,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    finish(&report, args.json.as_deref())
}

/// Prints the report, writes it as JSON to `json` if asked, and says how the gateway ended.
fn finish(report: &Report, json: Option<&std::path::Path>) -> ExitCode {
    let flow = |name: &str, f: &attitude_gateway::Flow| format!("{name} {} forwarded, {} dropped, {} malformed", f.forwarded, f.dropped, f.malformed);
    println!(
        "gateway ({:?} side, prefix {}, links {}): {}; {}; {}; {}; {:.3} s, {}",
        report.side,
        report.prefix,
        json_name(report.link_security),
        flow("state", &report.state),
        flow("torque", &report.torque),
        flow("diagnostics", &report.diagnostics),
        flow("identity", &report.identity),
        report.wall_time_s,
        report.exit_reason
    );
    if let Some(path) = json {
        let json = serde_json::to_string_pretty(report).expect("the report serializes");
        if let Err(e) = std::fs::write(path, json + "\n") {
            eprintln!("error: writing {}: {e}", path.display());
            return ExitCode::from(1);
        }
    }
    if report.exit_reason == "stopped by signal" {
        ExitCode::SUCCESS
    } else {
        eprintln!("error: {}", report.exit_reason);
        ExitCode::from(1)
    }
}
