//! The `attitude-rt` command-line program.

use attitude_controller::{Adaptation, BarrierForm, Law};
use attitude_plant::DisturbanceAxes;
use attitude_bridge::clock::NANOS_PER_SEC;
use attitude_bridge::rt::RtRequest;
use attitude_bridge::transport::{quiet_iceoryx2_logs, Role, DEFAULT_PREFIX};
use attitude_bridge::wait::WaitStrategy;
use attitude_rt::closed_loop::{simulate, CsvWriter};
use attitude_rt::config::{Scenario, SimConfig};
use attitude_rt::processes::{run_controller, run_plant, LoopOptions, Mode, PlantOptions};
use attitude_rt::table::{format_controller_counts, format_plant_counts, format_report};
use clap::{Args, Parser, Subcommand, ValueEnum};
use serde::Serialize;
use std::fs::File;
use std::io::{self, BufWriter, Write};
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
    /// Run plant and controller as two processes over iceoryx2 and print one report.
    #[command(allow_negative_numbers = true)]
    Run(RunArgs),
    /// The plant process: simulates the airframe and owns the simulation clock.
    #[command(allow_negative_numbers = true)]
    Plant(PlantArgs),
    /// The controller process: answers every state sample with one control step.
    #[command(allow_negative_numbers = true)]
    Controller(ControllerArgs),
}

/// How the waiting side waits for the peer's next sample.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum WaitArg {
    /// Busy receive (lowest latency, a whole core).
    Poll,
    /// Block on the iceoryx2 listener.
    Event,
    /// Sleep until the sample is expected minus --hybrid-margin-us, then poll.
    Hybrid,
}

/// Options of the transport shared by `run`, `plant` and `controller`.
#[derive(Args, Clone)]
struct TransportArgs {
    /// Service prefix: services are <prefix>/state and <prefix>/torque [default: attitude-rt;
    /// for `run`: attitude-rt/run-<pid>].
    #[arg(long)]
    prefix: Option<String>,
    /// How the waiting side waits for the peer's sample.
    #[arg(long, value_enum, default_value = "poll")]
    wait: WaitArg,
    /// With --wait hybrid: start polling this long before the sample is expected [µs].
    #[arg(long, value_name = "US", default_value_t = 100)]
    hybrid_margin_us: u64,
    /// How long to wait for the peer process to connect [s].
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    connect_timeout: f64,
    /// How long the peer may stay silent before the run fails [s].
    #[arg(long, value_name = "S", default_value_t = 2.0)]
    peer_timeout: f64,
    /// Real-time settings: `auto` pins plant and controller to different CPUs, locks memory,
    /// sets a 1 ns timer slack and uses SCHED_FIFO on a side that does not busy-poll without
    /// end; `off` changes nothing.
    #[arg(long, value_enum, default_value = "auto")]
    rt: RtArg,
    /// Pin the loop thread to this CPU instead of the automatic choice.
    #[arg(long, value_name = "N")]
    cpu: Option<usize>,
    /// SCHED_FIFO priority (1–99) instead of the automatic choice; 0 keeps SCHED_OTHER.
    #[arg(long, value_name = "P", value_parser = clap::value_parser!(u8).range(0..=99))]
    fifo_priority: Option<u8>,
}

/// Whether to try real-time settings.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum RtArg {
    /// Try the settings that suit the role (see --rt).
    Auto,
    /// Try none.
    Off,
}

fn nanos(seconds: f64, option: &str) -> Result<u64, Failure> {
    if seconds.is_finite() && seconds > 0.0 {
        Ok((seconds * NANOS_PER_SEC as f64).round() as u64)
    } else {
        Err(Failure::Usage(format!("--{option} must be a number of seconds > 0 (got {seconds})")))
    }
}

impl TransportArgs {
    /// The loop options of one side; `busy_polls` tells whether that side spins without end.
    fn loop_options(&self, default_prefix: &str, role: Role, busy_polls: bool) -> Result<LoopOptions, Failure> {
        let mut rt = match self.rt {
            RtArg::Auto => RtRequest::automatic(role, busy_polls),
            RtArg::Off => RtRequest::default(),
        };
        if let Some(cpu) = self.cpu {
            rt.cpu = Some(cpu);
        }
        if let Some(priority) = self.fifo_priority {
            rt.fifo_priority = (priority > 0).then_some(priority);
        }
        Ok(LoopOptions {
            rt,
            prefix: self.prefix.clone().unwrap_or_else(|| default_prefix.to_string()),
            wait: match self.wait {
                WaitArg::Poll => WaitStrategy::Poll,
                WaitArg::Event => WaitStrategy::Event,
                WaitArg::Hybrid => WaitStrategy::Hybrid {
                    margin_ns: self.hybrid_margin_us * 1000,
                },
            },
            connect_timeout_ns: nanos(self.connect_timeout, "connect-timeout")?,
            peer_timeout_ns: nanos(self.peer_timeout, "peer-timeout")?,
        })
    }

    /// The same options as command-line arguments for a child process.
    fn to_args(&self, prefix: &str) -> Vec<String> {
        let wait = match self.wait {
            WaitArg::Poll => "poll",
            WaitArg::Event => "event",
            WaitArg::Hybrid => "hybrid",
        };
        let mut args: Vec<String> = vec![
            "--rt".into(),
            match self.rt {
                RtArg::Auto => "auto".into(),
                RtArg::Off => "off".into(),
            },
            "--prefix".into(),
            prefix.into(),
            "--wait".into(),
            wait.into(),
            "--hybrid-margin-us".into(),
            self.hybrid_margin_us.to_string(),
            "--connect-timeout".into(),
            self.connect_timeout.to_string(),
            "--peer-timeout".into(),
            self.peer_timeout.to_string(),
        ];
        if let Some(p) = self.fifo_priority {
            args.extend(["--fifo-priority".into(), p.to_string()]);
        }
        args
    }
}

/// Options of the plant's pacing.
#[derive(Args, Clone)]
struct PacingArgs {
    /// lockstep: as fast as the controller answers; realtime: one sample per period of wall time.
    #[arg(long, value_parser = name_of::<Mode>, default_value = "lockstep")]
    mode: Mode,
    /// Real-time mode: the torque must arrive this long after the state's deadline [µs]
    /// [default: half the period].
    #[arg(long, value_name = "US")]
    budget_us: Option<u64>,
    /// Real-time mode: sleep to each deadline minus this margin, then spin [µs].
    #[arg(long, value_name = "US", default_value_t = 0)]
    spin_margin_us: u64,
}

impl PacingArgs {
    fn plant_options(&self, config: &SimConfig) -> PlantOptions {
        let half_period_ns = (config.period() * NANOS_PER_SEC as f64 / 2.0).round() as u64;
        PlantOptions {
            mode: self.mode,
            budget_ns: self.budget_us.map_or(half_period_ns, |us| us * 1000),
            spin_margin_ns: self.spin_margin_us * 1000,
        }
    }

    fn to_args(&self) -> Vec<String> {
        let mut args = vec![
            "--mode".into(),
            match self.mode {
                Mode::Lockstep => "lockstep".into(),
                Mode::Realtime => "realtime".into(),
            },
            "--spin-margin-us".into(),
            self.spin_margin_us.to_string(),
        ];
        if let Some(us) = self.budget_us {
            args.extend(["--budget-us".into(), us.to_string()]);
        }
        args
    }
}

#[derive(Args)]
struct RunArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    #[command(flatten)]
    transport: TransportArgs,
    #[command(flatten)]
    pacing: PacingArgs,
    /// Write the time series (one row per control sample) to this CSV file.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Write the plant's report (metrics and sample counts) as JSON to this file.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

#[derive(Args)]
struct PlantArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    #[command(flatten)]
    transport: TransportArgs,
    #[command(flatten)]
    pacing: PacingArgs,
    /// Write the time series (one row per control sample) to this CSV file.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Write the report (metrics and sample counts) as JSON to this file.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Print nothing on success.
    #[arg(long)]
    quiet: bool,
}

#[derive(Args)]
struct ControllerArgs {
    #[command(flatten)]
    scenario: ScenarioArgs,
    #[command(flatten)]
    transport: TransportArgs,
    /// Write the sample counts as JSON to this file.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Print nothing on success.
    #[arg(long)]
    quiet: bool,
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

fn open_csv(path: Option<&PathBuf>) -> Result<Option<CsvWriter<BufWriter<File>>>, Failure> {
    path.map(|p| CsvWriter::new(create(p)?).map_err(|e| Failure::Run(format!("writing {}: {e}", p.display()))))
        .transpose()
}

fn finish_csv(csv: Option<CsvWriter<BufWriter<File>>>) -> Result<(), Failure> {
    csv.map_or(Ok(()), |w| w.finish().map(drop).map_err(|e| Failure::Run(format!("writing CSV: {e}"))))
}

fn write_json(path: Option<&PathBuf>, value: &impl Serialize) -> Result<(), Failure> {
    let Some(path) = path else { return Ok(()) };
    let mut w = create(path)?;
    serde_json::to_writer_pretty(&mut w, value)
        .map_err(io::Error::from)
        .and_then(|_| writeln!(w))
        .and_then(|_| w.flush())
        .map_err(|e| Failure::Run(format!("writing {}: {e}", path.display())))
}

fn run_sim(args: &SimArgs) -> Result<(), Failure> {
    let config = args.scenario.resolve().map_err(Failure::Usage)?;
    let mut csv = open_csv(args.csv.as_ref())?;
    let report = simulate(&config, |sample| csv.as_mut().map_or(Ok(()), |w| w.write(sample)))
        .map_err(|e| Failure::Run(e.to_string()))?;
    finish_csv(csv)?;
    write_json(args.json.as_ref(), &report)?;
    print!("{}", format_report(&report));
    Ok(())
}

fn run_plant_process(args: &PlantArgs) -> Result<(), Failure> {
    let config = args.scenario.resolve().map_err(Failure::Usage)?;
    // In real-time mode the plant polls only within each cycle's budget, then sleeps.
    let busy = args.transport.wait == WaitArg::Poll && args.pacing.mode == Mode::Lockstep;
    let options = args.transport.loop_options(DEFAULT_PREFIX, Role::Plant, busy)?;
    let mut csv = open_csv(args.csv.as_ref())?;
    let report = run_plant(&config, &options, &args.pacing.plant_options(&config), |sample| {
        csv.as_mut().map_or(Ok(()), |w| w.write(sample))
    })
    .map_err(|e| Failure::Run(format!("plant: {e}")))?;
    finish_csv(csv)?;
    write_json(args.json.as_ref(), &report)?;
    if !args.quiet {
        print!(
            "{}{}plant {}\n",
            format_report(&report.run),
            format_plant_counts(&report.transport),
            report.realtime.summary()
        );
    }
    Ok(())
}

fn run_controller_process(args: &ControllerArgs) -> Result<(), Failure> {
    let config = args.scenario.resolve().map_err(Failure::Usage)?;
    let busy = args.transport.wait == WaitArg::Poll;
    let options = args.transport.loop_options(DEFAULT_PREFIX, Role::Controller, busy)?;
    let report = run_controller(&config, &options).map_err(|e| Failure::Run(format!("controller: {e}")))?;
    write_json(args.json.as_ref(), &report)?;
    if !args.quiet {
        print!("{}controller {}\n", format_controller_counts(&report), report.realtime.summary());
    }
    Ok(())
}

/// A scratch directory for the files `run` exchanges with its children, removed on drop.
struct RunDir(PathBuf);

impl RunDir {
    fn new() -> Result<RunDir, Failure> {
        let dir = std::env::temp_dir().join(format!("attitude-rt-run-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| Failure::Run(format!("cannot create {}: {e}", dir.display())))?;
        Ok(RunDir(dir))
    }
}

impl Drop for RunDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn run_two_processes(args: &RunArgs) -> Result<(), Failure> {
    let config = args.scenario.resolve().map_err(Failure::Usage)?;
    let prefix = args
        .transport
        .prefix
        .clone()
        .unwrap_or_else(|| format!("{DEFAULT_PREFIX}/run-{}", std::process::id()));
    args.transport.loop_options(&prefix, Role::Plant, false)?;
    let dir = RunDir::new()?;
    let config_path = dir.0.join("config.toml");
    std::fs::write(&config_path, config.to_toml()).map_err(|e| Failure::Run(format!("writing the run config: {e}")))?;
    let exe = std::env::current_exe().map_err(|e| Failure::Run(format!("cannot find own executable: {e}")))?;
    let child = |role: &str| {
        let mut cmd = std::process::Command::new(&exe);
        cmd.arg(role)
            .arg("--config")
            .arg(&config_path)
            .args(args.transport.to_args(&prefix))
            .stdout(std::process::Stdio::piped());
        cmd
    };
    let controller = child("controller")
        .spawn()
        .map_err(|e| Failure::Run(format!("cannot start the controller process: {e}")))?;
    let mut plant_cmd = child("plant");
    plant_cmd.args(args.pacing.to_args());
    if let Some(csv) = &args.csv {
        plant_cmd.arg("--csv").arg(csv);
    }
    if let Some(json) = &args.json {
        plant_cmd.arg("--json").arg(json);
    }
    let plant = plant_cmd.output();
    let controller = controller.wait_with_output();
    for output in [&plant, &controller].into_iter().flatten() {
        print!("{}", String::from_utf8_lossy(&output.stdout));
    }
    let status = |o: &io::Result<std::process::Output>| o.as_ref().map(|o| o.status).map_err(|e| e.to_string());
    match (status(&plant), status(&controller)) {
        (Ok(p), Ok(c)) if p.success() && c.success() => Ok(()),
        (p, c) => Err(Failure::Run(format!(
            "plant process {}, controller process {}",
            describe(&p),
            describe(&c)
        ))),
    }
}

fn describe(status: &Result<std::process::ExitStatus, String>) -> String {
    match status {
        Ok(s) if s.success() => "succeeded".into(),
        Ok(s) => format!("failed ({s})"),
        Err(e) => format!("could not run ({e})"),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    quiet_iceoryx2_logs();
    attitude_bridge::signal::install_stop_handlers();
    let result = match &cli.command {
        Command::Sim(args) => run_sim(args),
        Command::Run(args) => run_two_processes(args),
        Command::Plant(args) => run_plant_process(args),
        Command::Controller(args) => run_controller_process(args),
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
