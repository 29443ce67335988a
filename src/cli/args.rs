//! Command-line options of every subcommand and their conversion to the library's options.

use attitude_bridge::clock::NANOS_PER_SEC;
use attitude_bridge::deadline::MissPolicy;
use attitude_bridge::rt::RtRequest;
use attitude_bridge::transport::Role;
use attitude_bridge::wait::WaitStrategy;
use attitude_controller::{Adaptation, BarrierForm, Law};
use attitude_plant::DisturbanceAxes;
use attitude_rt::config::{Scenario, SimConfig};
use attitude_rt::processes::{Budgets, ControllerOptions, LoopOptions, Mode, PlantLoss, PlantOptions};
use clap::{Args, ValueEnum};
use std::path::PathBuf;

use super::Failure;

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
pub struct ScenarioArgs {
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
    pub fn resolve(&self) -> Result<SimConfig, String> {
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
pub struct SimArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Write the time series (one row per control sample) to this CSV file.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Write the metrics as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
}

/// How the waiting side waits for the peer's next sample.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum WaitArg {
    /// Busy receive (lowest latency, a whole core).
    Poll,
    /// Block on the iceoryx2 listener.
    Event,
    /// Sleep until the sample is expected minus --hybrid-margin-us, then poll.
    Hybrid,
}

/// Whether to try real-time settings.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RtArg {
    /// Try the settings that suit the role (see --rt).
    Auto,
    /// Try none.
    Off,
}

/// Options of the transport, the real-time setup and the budgets, shared by `run`, `plant` and
/// `controller`.
#[derive(Args, Clone)]
pub struct LoopArgs {
    /// Service prefix: services are <prefix>/state and <prefix>/torque [default: attitude-rt;
    /// for `run`: attitude-rt/run-<pid>].
    #[arg(long)]
    pub prefix: Option<String>,
    /// How the waiting side waits for the peer's sample.
    #[arg(long, value_enum, default_value = "poll")]
    pub wait: WaitArg,
    /// With --wait hybrid: start polling this long before the sample is expected [µs].
    #[arg(long, value_name = "US", default_value_t = 100)]
    pub hybrid_margin_us: u64,
    /// How long to wait for the peer process to connect [s].
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    pub connect_timeout: f64,
    /// How long the peer may stay silent before the run fails [s].
    #[arg(long, value_name = "S", default_value_t = 2.0)]
    pub peer_timeout: f64,
    /// Real-time settings: `auto` pins plant and controller to different CPUs, locks memory,
    /// sets a 1 ns timer slack and uses SCHED_FIFO on a side that does not busy-poll without
    /// end; `off` changes nothing.
    #[arg(long, value_enum, default_value = "auto")]
    pub rt: RtArg,
    /// Pin the loop thread to this CPU instead of the automatic choice.
    #[arg(long, value_name = "N")]
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority (1–99) instead of the automatic choice; 0 keeps SCHED_OTHER.
    #[arg(long, value_name = "P", value_parser = clap::value_parser!(u8).range(0..=99))]
    pub fifo_priority: Option<u8>,
    /// Round-trip budget, state publish → torque receive [µs] [default: half the period].
    #[arg(long, value_name = "US")]
    pub budget_us: Option<u64>,
    /// Budget of one control step [µs] [default: a tenth of the period].
    #[arg(long, value_name = "US")]
    pub compute_budget_us: Option<u64>,
    /// Budget of the plant's wake-up, deadline → publish [µs] [default: a tenth of the period].
    #[arg(long, value_name = "US")]
    pub wake_budget_us: Option<u64>,
    /// Exit with code 3 when any cycle missed a budget.
    #[arg(long)]
    pub fail_on_miss: bool,
    /// Periods without the peer's sample after which the waiting side checks whether the
    /// peer's process is gone.
    #[arg(long, value_name = "N", default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..))]
    pub silence_periods: u64,
}

fn nanos(seconds: f64, option: &str) -> Result<u64, Failure> {
    if seconds.is_finite() && seconds > 0.0 {
        Ok((seconds * NANOS_PER_SEC as f64).round() as u64)
    } else {
        Err(Failure::Usage(format!("--{option} must be a number of seconds > 0 (got {seconds})")))
    }
}

impl LoopArgs {
    /// The loop options of one side; `busy_polls` tells whether that side spins without end.
    pub fn loop_options(
        &self,
        config: &SimConfig,
        default_prefix: &str,
        role: Role,
        busy_polls: bool,
        hdr_log: Option<PathBuf>,
    ) -> Result<LoopOptions, Failure> {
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
        let defaults = Budgets::for_period((config.period() * NANOS_PER_SEC as f64).round() as u64);
        Ok(LoopOptions {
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
            rt,
            budgets: Budgets {
                round_trip_ns: self.budget_us.map_or(defaults.round_trip_ns, |us| us * 1000),
                compute_ns: self.compute_budget_us.map_or(defaults.compute_ns, |us| us * 1000),
                wake_ns: self.wake_budget_us.map_or(defaults.wake_ns, |us| us * 1000),
            },
            hdr_log,
            silence_periods: self.silence_periods,
        })
    }

    /// The same options as command-line arguments for a child process on `prefix`.
    pub fn to_args(&self, prefix: &str) -> Vec<String> {
        let wait = match self.wait {
            WaitArg::Poll => "poll",
            WaitArg::Event => "event",
            WaitArg::Hybrid => "hybrid",
        };
        let rt = match self.rt {
            RtArg::Auto => "auto",
            RtArg::Off => "off",
        };
        let mut args: Vec<String> = [
            ("--rt", rt.to_string()),
            ("--prefix", prefix.to_string()),
            ("--wait", wait.to_string()),
            ("--hybrid-margin-us", self.hybrid_margin_us.to_string()),
            ("--connect-timeout", self.connect_timeout.to_string()),
            ("--peer-timeout", self.peer_timeout.to_string()),
            ("--silence-periods", self.silence_periods.to_string()),
        ]
        .into_iter()
        .flat_map(|(k, v)| [k.to_string(), v])
        .collect();
        for (flag, value) in [
            ("--fifo-priority", self.fifo_priority.map(u64::from)),
            ("--budget-us", self.budget_us),
            ("--compute-budget-us", self.compute_budget_us),
            ("--wake-budget-us", self.wake_budget_us),
        ] {
            if let Some(v) = value {
                args.extend([flag.to_string(), v.to_string()]);
            }
        }
        args
    }
}

/// What the plant applies when a torque misses its budget.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum MissArg {
    /// Hold the last torque for up to --miss-limit consecutive misses, then zero torque.
    Hold,
    /// Zero torque at once.
    Safe,
    /// Hold the last torque; stop the run at --miss-limit consecutive misses.
    Abort,
}

/// Options of the plant's pacing.
#[derive(Args, Clone)]
pub struct PacingArgs {
    /// lockstep: as fast as the controller answers; realtime: one sample per period of wall time.
    #[arg(long, value_parser = name_of::<Mode>, default_value = "lockstep")]
    pub mode: Mode,
    /// Real-time mode: sleep to each deadline minus this margin, then spin [µs].
    #[arg(long, value_name = "US", default_value_t = 0)]
    pub spin_margin_us: u64,
    /// Real-time mode: what to apply when the torque misses the round-trip budget.
    #[arg(long, value_enum, default_value = "hold")]
    pub on_miss: MissArg,
    /// Consecutive misses that `hold` tolerates before zero torque, and `abort` before it
    /// stops; also when a silent controller is reported as an outage.
    #[arg(long, value_name = "N", default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..))]
    pub miss_limit: u32,
    /// Largest torque accepted from the controller [N·m]; a larger one is rejected and counts
    /// as a miss.
    #[arg(long, value_name = "NM", default_value_t = 5.0)]
    pub torque_limit: f64,
}

impl PacingArgs {
    /// The plant's options, writing the time series to `csv` if given.
    pub fn plant_options(&self, csv: Option<PathBuf>) -> PlantOptions {
        PlantOptions {
            mode: self.mode,
            spin_margin_ns: self.spin_margin_us * 1000,
            miss_policy: match self.on_miss {
                MissArg::Hold => MissPolicy::Hold,
                MissArg::Safe => MissPolicy::Safe,
                MissArg::Abort => MissPolicy::Abort,
            },
            miss_limit: self.miss_limit,
            csv,
            torque_limit: self.torque_limit,
        }
    }

    /// The same options as command-line arguments for the plant child.
    pub fn to_args(&self) -> Vec<String> {
        let mode = match self.mode {
            Mode::Lockstep => "lockstep",
            Mode::Realtime => "realtime",
        };
        let on_miss = match self.on_miss {
            MissArg::Hold => "hold",
            MissArg::Safe => "safe",
            MissArg::Abort => "abort",
        };
        [
            ("--mode", mode.to_string()),
            ("--spin-margin-us", self.spin_margin_us.to_string()),
            ("--on-miss", on_miss.to_string()),
            ("--miss-limit", self.miss_limit.to_string()),
            ("--torque-limit", self.torque_limit.to_string()),
        ]
        .into_iter()
        .flat_map(|(k, v)| [k.to_string(), v])
        .collect()
    }
}

#[derive(Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub transport: LoopArgs,
    #[command(flatten)]
    pub pacing: PacingArgs,
    /// Write the time series (one row per control sample) to this CSV file.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Write the plant's report (metrics, counts, latency, misses) as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Write the controller's report as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub controller_json: Option<PathBuf>,
    /// Write plant.hlog and controller.hlog (HdrHistogram interval logs) into this directory.
    #[arg(long, value_name = "DIR")]
    pub hdr_dir: Option<PathBuf>,
}

#[derive(Args)]
pub struct PlantArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub transport: LoopArgs,
    #[command(flatten)]
    pub pacing: PacingArgs,
    /// Write the time series (one row per control sample) to this CSV file.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Write the report (metrics, counts, latency, misses) as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Write the latency histograms as an HdrHistogram interval log to this file.
    #[arg(long, value_name = "FILE")]
    pub hdr_log: Option<PathBuf>,
    /// Print nothing on success.
    #[arg(long)]
    pub quiet: bool,
}

/// What the controller does when the plant process is gone.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PlantLossArg {
    /// Exit with an error.
    Exit,
    /// Wait for a plant to connect again.
    Wait,
}

#[derive(Args)]
pub struct ControllerArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub transport: LoopArgs,
    /// When no state comes for 3 periods and the plant's process is gone: exit, or wait for a
    /// new plant.
    #[arg(long, value_enum, default_value = "exit")]
    pub on_plant_loss: PlantLossArg,
    /// Reject states published longer ago than this [µs] (real-time use; none by default).
    #[arg(long, value_name = "US")]
    pub max_state_age_us: Option<u64>,
    /// Write the report (counts, latency, misses) as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Write the latency histograms as an HdrHistogram interval log to this file.
    #[arg(long, value_name = "FILE")]
    pub hdr_log: Option<PathBuf>,
    /// Print nothing on success.
    #[arg(long)]
    pub quiet: bool,
}

impl ControllerArgs {
    /// The controller's own options.
    pub fn controller_options(&self) -> ControllerOptions {
        ControllerOptions {
            max_state_age_ns: self.max_state_age_us.map(|us| us * 1000),
            on_plant_loss: match self.on_plant_loss {
                PlantLossArg::Exit => PlantLoss::Exit,
                PlantLossArg::Wait => PlantLoss::Wait,
            },
        }
    }
}

/// Where the two benchmark processes run.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PlacementArg {
    /// Each process pinned to its own CPU.
    Pinned,
    /// Left to the scheduler.
    Unpinned,
    /// Both, unpinned first.
    Both,
}

#[derive(Args)]
pub struct BenchArgs {
    /// Timed round trips per transport and placement.
    #[arg(long, value_name = "N", default_value_t = 100_000)]
    pub round_trips: u64,
    /// Untimed round trips before the timed ones.
    #[arg(long, value_name = "N", default_value_t = 1000)]
    pub warm_up: u64,
    /// Transports to measure, comma-separated [default: all: iceoryx2-poll, iceoryx2-event,
    /// iceoryx2-hybrid, udp-poll, udp-blocking, unix-poll, unix-blocking].
    #[arg(long, value_delimiter = ',')]
    pub transports: Vec<String>,
    /// Pinned, unpinned or both.
    #[arg(long, value_enum, default_value = "both")]
    pub placement: PlacementArg,
    /// Simulated seconds of the lockstep throughput comparison (0 skips it).
    #[arg(long, value_name = "S", default_value_t = 20.0)]
    pub lockstep_duration: f64,
    /// Write the results as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Write the Markdown table to this file too.
    #[arg(long, value_name = "FILE")]
    pub markdown: Option<PathBuf>,
}

/// The echoing side of `bench`, started by it.
#[derive(Args)]
pub struct BenchEchoArgs {
    /// Transport name.
    #[arg(long)]
    pub transport: String,
    /// iceoryx2 prefix or socket directory.
    #[arg(long)]
    pub endpoint: String,
    /// Round trips to answer.
    #[arg(long)]
    pub round_trips: u64,
    /// Pin to this CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
}

#[derive(Args)]
pub struct ReportArgs {
    /// Directory for table3.md, the figures and the real-time results.
    #[arg(long, value_name = "DIR", default_value = "report")]
    pub out: PathBuf,
    /// Simulated seconds of each scenario.
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    pub duration: f64,
    /// Seconds of the real-time two-process run (0 skips it).
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    pub rt_duration: f64,
}
