//! The `attitude-rt` command-line program.

use attitude_controller::{Adaptation, BarrierForm, Law};
use attitude_plant::DisturbanceAxes;
use attitude_rt::closed_loop::{simulate, CsvWriter};
use attitude_rt::config::{Scenario, SimConfig};
use attitude_rt::table::format_report;
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::process::ExitCode;

/// Quadrotor attitude control (MRA-BLF-PBNTSMC and its comparison controllers).
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the closed loop in this process and print the tracking metrics.
    #[command(allow_negative_numbers = true)]
    Sim(SimArgs),
}

/// Parses a config-file name (`chirp_b`, `pbntsmc`, …) of a serde enum, listing the allowed
/// names on error.
fn name_of<T: serde::de::DeserializeOwned>(name: &str) -> Result<T, String> {
    serde_json::from_value(serde_json::Value::String(name.to_string())).map_err(|e| e.to_string())
}

/// `on` or `off`.
#[derive(Clone, Copy, ValueEnum)]
enum Switch {
    On,
    Off,
}

impl From<Switch> for bool {
    fn from(s: Switch) -> bool {
        matches!(s, Switch::On)
    }
}

/// Options shared by every command that runs a scenario; each overrides the config file.
#[derive(Args)]
struct ScenarioArgs {
    /// TOML configuration (sections [controller] and [plant]); options below override it.
    #[arg(long, value_name = "FILE.toml")]
    config: Option<PathBuf>,
    /// Control law [default: pbntsmc].
    #[arg(long, value_parser = name_of::<Law>)]
    controller: Option<Law>,
    /// Disturbance scenario [default: chirp_b].
    #[arg(long, value_parser = name_of::<Scenario>)]
    scenario: Option<Scenario>,
    /// Control rate [Hz] [default: 1000].
    #[arg(long, value_name = "HZ")]
    rate: Option<f64>,
    /// Simulated time [s] [default: 10].
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
    /// Matched uncertainty Ξ in the plant [default: on].
    #[arg(long, value_enum)]
    uncertainty: Option<Switch>,
    /// Factor on the plant's true inertias [default: 1].
    #[arg(long, value_name = "X")]
    inertia_scale: Option<f64>,
    /// Residual rotor speed Ωr [rad/s], known to plant and controller [default: 0].
    #[arg(long, value_name = "W")]
    omega_r: Option<f64>,
    /// Axes the disturbance acts on [default: roll].
    #[arg(long, value_parser = name_of::<DisturbanceAxes>)]
    dist_axes: Option<DisturbanceAxes>,
    /// Adaptive-law signs [default: lyapunov].
    #[arg(long, value_parser = name_of::<Adaptation>)]
    adapt: Option<Adaptation>,
    /// Barrier term form [default: cross].
    #[arg(long, value_parser = name_of::<BarrierForm>)]
    barrier: Option<BarrierForm>,
    /// Projection of ĥ1, ĥ2 onto their bounds [default: on].
    #[arg(long, value_enum)]
    projection: Option<Switch>,
    /// Boundary layer ε of sat(Y/ε) [default: 0.2].
    #[arg(long, value_name = "EPS")]
    epsilon: Option<f64>,
}

impl ScenarioArgs {
    /// The config file (or the defaults) with every given option applied, validated.
    fn resolve(&self) -> Result<SimConfig, String> {
        let mut c = match &self.config {
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
                SimConfig::from_toml(&text).map_err(|e| format!("{}: {e}", path.display()))?
            }
            None => SimConfig::default(),
        };
        if let Some(s) = self.scenario {
            if s == Scenario::Custom {
                return Err("--scenario custom needs a [plant.disturbance] table in --config; set scenario = \"custom\" there".into());
            }
            c.set_scenario(s);
        }
        if let Some(v) = self.controller {
            c.controller.law = v;
        }
        if let Some(v) = self.rate {
            c.rate_hz = v;
        }
        if let Some(v) = self.duration {
            c.duration = v;
        }
        if let Some(v) = self.uncertainty {
            c.plant.uncertainty = v.into();
        }
        if let Some(v) = self.inertia_scale {
            c.plant.inertia_scale = v;
        }
        if let Some(v) = self.omega_r {
            c.plant.omega_r = v;
            c.controller.omega_r = v;
        }
        if let Some(v) = self.dist_axes {
            c.plant.disturbance_axes = v;
        }
        if let Some(v) = self.adapt {
            c.controller.adapt = v;
        }
        if let Some(v) = self.barrier {
            c.controller.barrier = v;
        }
        if let Some(v) = self.projection {
            c.controller.projection = v.into();
        }
        if let Some(v) = self.epsilon {
            c.controller.epsilon = v;
        }
        c.validate().map_err(|e| e.to_string())?;
        Ok(c)
    }
}

#[derive(Args)]
struct SimArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Write the time series (one row per control sample) to this CSV file.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Write the metrics as JSON to this file.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

/// A failure to report: a user error (exit code 2) or a run that failed (exit code 1).
enum Failure {
    Usage(String),
    Run(String),
}

fn create(path: &PathBuf) -> Result<BufWriter<File>, Failure> {
    File::create(path)
        .map(BufWriter::new)
        .map_err(|e| Failure::Usage(format!("cannot create {}: {e}", path.display())))
}

fn run_sim(args: &SimArgs) -> Result<(), Failure> {
    let config = args.scenario.resolve().map_err(Failure::Usage)?;
    let mut csv = match &args.csv {
        Some(path) => Some(CsvWriter::new(create(path)?).map_err(|e| Failure::Run(e.to_string()))?),
        None => None,
    };
    let json = args.json.as_ref().map(create).transpose()?;
    let report = simulate(&config, |sample| match csv.as_mut() {
        Some(w) => w.write(sample),
        None => Ok(()),
    })
    .map_err(|e| Failure::Run(e.to_string()))?;
    if let Some(w) = csv {
        w.finish().map_err(|e| Failure::Run(format!("writing CSV: {e}")))?;
    }
    if let Some(mut w) = json {
        serde_json::to_writer_pretty(&mut w, &report).map_err(|e| Failure::Run(format!("writing JSON: {e}")))?;
        use std::io::Write;
        writeln!(w).and_then(|_| w.flush()).map_err(|e| Failure::Run(format!("writing JSON: {e}")))?;
    }
    print!("{}", format_report(&report));
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Sim(args) => run_sim(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Usage(message)) => {
            eprintln!("error: {message}");
            ExitCode::from(2)
        }
        Err(Failure::Run(message)) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
