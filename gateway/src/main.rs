//! `attitude-gateway`: one loop's services between this host's iceoryx2 and Zenoh.

use attitude_gateway::{run, Options, Side};
use clap::Parser;
use std::path::PathBuf;
use std::process::ExitCode;

/// Bridges the attitude-rt services of prefix P between this host and another over Zenoh.
#[derive(Parser)]
#[command(version, about)]
struct Args {
    /// Service prefix of the loop.
    #[arg(long, default_value = "attitude-rt")]
    prefix: String,
    /// Which host this is: the plant's (the gateway plays the controller here) or the
    /// controller's (it plays the plant).
    #[arg(long, value_enum)]
    side: Side,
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
    /// Write the report as JSON to this file when stopped.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

fn main() -> ExitCode {
    let args = Args::parse();
    attitude_bridge::transport::quiet_iceoryx2_logs();
    if let Err(e) = attitude_bridge::signal::install_stop_handlers() {
        eprintln!("error: cannot handle SIGINT and SIGTERM, the report would be lost: {e}");
        return ExitCode::from(1);
    }
    let options = Options {
        prefix: args.prefix,
        side: args.side,
        domain: args.domain,
        listen: args.listen,
        connect: args.connect,
        zenoh_config: args.zenoh_config,
    };
    let ran = run(&options);
    attitude_bridge::transport::release_domain(&options.domain);
    let report = match ran {
        Ok(report) => report,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    let flow = |name: &str, f: &attitude_gateway::Flow| format!("{name} {} forwarded, {} dropped, {} malformed", f.forwarded, f.dropped, f.malformed);
    println!(
        "gateway ({:?} side, prefix {}): {}; {}; {}; {}; {:.3} s, {}",
        report.side,
        report.prefix,
        flow("state", &report.state),
        flow("torque", &report.torque),
        flow("diagnostics", &report.diagnostics),
        flow("identity", &report.identity),
        report.wall_time_s,
        report.exit_reason
    );
    if let Some(path) = &args.json {
        let json = serde_json::to_string_pretty(&report).expect("the report serializes");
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
