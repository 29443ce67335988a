//! Command-line options of every subcommand and their conversion to the library's options.

pub use super::scenario_args::ScenarioArgs;
pub use super::scenario_name::ScenarioName;
use attitude_bridge::wait::Wait;
use attitude_controller::Law;
use attitude_rt::recording::{Compression, RecordTarget};
use attitude_rt::settings::{BusyStep, Mode, PlantLoss, RtChoice, Settings};
use attitude_wire::validate::PeerClock;
use clap::{Args, ValueEnum};
use std::path::PathBuf;
use std::time::Duration;

/// Where a command writes what it measured, shared by `sim`, `run`, `plant` and `controller`.
/// Under `run` the files are the plant's (the judge's); see `--controller-json`.
#[derive(Args)]
pub struct OutputArgs {
    /// Write the report (metrics, counts, latency, misses) as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Write the time series (one row per control sample) to this CSV file (not `controller`).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Write the latency histograms as an HdrHistogram interval log to this file (not `sim`).
    #[arg(long, value_name = "FILE")]
    pub hdr_log: Option<PathBuf>,
    /// Write every deadline miss with its class and evidence as CSV to this file (not `sim`;
    /// under `run` both processes' misses, ordered by time).
    #[arg(long, value_name = "FILE")]
    pub miss_log: Option<PathBuf>,
    /// Record the run to this MCAP file: every state, torque and step with when each was
    /// seen, the misses, outages and settings in force (docs/recording.md); under `run` both
    /// processes' channels in one file.
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// The recording's chunk compression.
    #[arg(long, value_enum, value_name = "C", default_value = "lz4")]
    pub record_compression: Compression,
    /// The recording's ring in records instead of 2 s of them (a test setting).
    #[arg(long, value_name = "N", hide = true)]
    pub record_ring: Option<usize>,
    /// Print nothing on success.
    #[arg(long)]
    pub quiet: bool,
}

impl OutputArgs {
    /// Where and how to record, if asked.
    pub fn record_target(&self) -> Option<RecordTarget> {
        self.record.clone().map(|path| RecordTarget { path, compression: self.record_compression, ring: self.record_ring })
    }
}

/// `replay`: a recording reproduced and compared bit for bit.
#[derive(Args)]
pub struct ReplayArgs {
    /// The recordings (`--record`): a run's one file, or each process's own; every side each
    /// holds is replayed.
    #[arg(required = true, value_name = "FILE.mcap")]
    pub files: Vec<PathBuf>,
    /// Instead: re-simulate the run in this process with its recorded pattern of misses,
    /// unseen states, restarts and live faults, and print the judge's metrics beside the
    /// recorded run's.
    #[arg(long)]
    pub resim: bool,
    /// With --resim: this law instead of the recorded one.
    #[arg(long, value_enum, requires = "resim")]
    pub controller: Option<Law>,
    /// With --resim: the [controller] table (law and gains) of this TOML file instead of the
    /// recorded one.
    #[arg(long, value_name = "FILE.toml", requires = "resim")]
    pub config: Option<PathBuf>,
}

/// `inspect`: what a recording holds.
#[derive(Args)]
pub struct InspectArgs {
    /// The recording.
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
}

/// `sim`: the closed loop in this process.
#[derive(Args)]
pub struct SimArgs {
    /// The quadrotor's rotor speed commands, open loop: CSV with the header `t,w1,w2,w3,w4`,
    /// one row per control interval [s, rad/s].
    #[arg(long, value_name = "CMDS.csv")]
    pub motors: Option<PathBuf>,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub output: OutputArgs,
}

/// A world `sim` flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum WorldChoice {
    /// The paper's 3-axis attitude airframe under one of our laws.
    Paper,
    /// The full 6-DOF quadrotor with rotors, motor lag and an IMU.
    Quadrotor,
}

/// Options of the transport, the real-time setup and the budgets, shared by `run`, `plant` and
/// `controller`; each overrides `[transport]` of the config file.
#[derive(Args)]
pub struct LoopArgs {
    /// Service prefix: services are <prefix>/state, <prefix>/torque and <prefix>/diagnostics
    /// [default: attitude-rt; for `run`: attitude-rt/run-<pid>].
    #[arg(long)]
    pub prefix: Option<String>,
    /// iceoryx2 domain: loops in different domains never meet in shared memory, whatever their
    /// prefix [default: iceoryx2's own].
    #[arg(long, value_name = "D")]
    pub domain: Option<String>,
    /// How the waiting side waits for the peer's sample [default: poll].
    #[arg(long, value_enum)]
    pub wait: Option<Wait>,
    /// With --wait hybrid: start polling this long before the sample is expected [µs]
    /// [default: measured by the controller at start-up and reported].
    #[arg(long, value_name = "US")]
    pub hybrid_margin_us: Option<u64>,
    /// Keep the cycle's working set in the cache while busy-waiting [default: true].
    #[arg(long, value_name = "BOOL")]
    pub warm_path: Option<bool>,
    /// How long to wait for the peer process to connect [s] [default: 10].
    #[arg(long, value_name = "S", value_parser = seconds)]
    pub connect_timeout: Option<Duration>,
    /// How long the peer may stay silent before the run fails [s] [default: 2].
    #[arg(long, value_name = "S", value_parser = seconds)]
    pub peer_timeout: Option<Duration>,
    /// Real-time settings: `auto` pins plant and controller to different CPUs, locks memory,
    /// sets a 1 ns timer slack and uses SCHED_FIFO on a side that does not busy-poll without
    /// end; `off` changes nothing [default: auto].
    #[arg(long, value_enum)]
    pub rt: Option<RtChoice>,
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
    /// Periods without a state after which the controller checks whether the plant's process
    /// is gone [default: 3].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub silence_periods: Option<u64>,
    /// Lockstep: how long the plant waits for an answer before it checks whether the
    /// controller is gone and publishes the awaited state again [ms] [default: 100, whatever
    /// the rate, so that a slower peer does not trip it].
    #[arg(long, value_name = "MS", value_parser = clap::value_parser!(u64).range(1..))]
    pub lockstep_silence_ms: Option<u64>,
    /// `other` when the peer runs on another host (behind a Zenoh gateway): its time stamps are
    /// on its own clock and are not compared with ours; only echoes of our own are
    /// [default: same].
    #[arg(long, value_enum)]
    pub peer_clock: Option<PeerClock>,
}

/// A number of seconds (fractions allowed) as a duration.
fn seconds(text: &str) -> Result<Duration, String> {
    let secs: f64 = text.parse().map_err(|_| format!("`{text}` is not a number of seconds"))?;
    Duration::try_from_secs_f64(secs).map_err(|_| format!("`{text}` is not a number of seconds ≥ 0"))
}

/// Sets `target` to `value` when one was given.
pub fn set<T>(target: &mut T, value: Option<T>) {
    if let Some(v) = value {
        *target = v;
    }
}

impl LoopArgs {
    /// Applies every given option to `settings`.
    pub fn apply(&self, settings: &mut Settings) {
        let t = &mut settings.transport;
        if self.prefix.is_some() {
            t.prefix = self.prefix.clone();
        }
        if self.domain.is_some() {
            t.domain = self.domain.clone();
        }
        set(&mut t.wait, self.wait);
        if self.hybrid_margin_us.is_some() {
            t.hybrid_margin = self.hybrid_margin_us.map(Duration::from_micros);
        }
        set(&mut t.warm_path, self.warm_path);
        set(&mut t.connect_timeout, self.connect_timeout);
        set(&mut t.peer_timeout, self.peer_timeout);
        set(&mut t.rt, self.rt);
        if self.fifo_priority.is_some() {
            t.fifo_priority = self.fifo_priority;
        }
        for (target, value) in
            [(&mut t.budget, self.budget_us), (&mut t.compute_budget, self.compute_budget_us), (&mut t.wake_budget, self.wake_budget_us)]
        {
            if value.is_some() {
                *target = value.map(Duration::from_micros);
            }
        }
        t.fail_on_miss |= self.fail_on_miss;
        set(&mut t.silence_periods, self.silence_periods);
        set(&mut t.lockstep_silence, self.lockstep_silence_ms.map(Duration::from_millis));
        set(&mut t.peer_clock, self.peer_clock);
    }
}

/// Options of the plant's pacing, shared by `run` and `plant`; each overrides `[plant_process]`.
#[derive(Args)]
pub struct PacingArgs {
    /// lockstep: as fast as the controller answers; realtime: one sample per period of wall time
    /// [default: lockstep].
    #[arg(long, value_enum)]
    pub mode: Option<Mode>,
    /// Real-time mode: sleep to each deadline minus this margin, then spin [µs] [default: measured
    /// at start-up: the 99th percentile of this machine's sleep lateness plus a quarter, at most a
    /// quarter period].
    #[arg(long, value_name = "US")]
    pub spin_margin_us: Option<u64>,
}

impl PacingArgs {
    /// Applies every given option to `settings`.
    pub fn apply(&self, settings: &mut Settings) {
        let p = &mut settings.plant_process;
        set(&mut p.mode, self.mode);
        if self.spin_margin_us.is_some() {
            p.spin_margin = self.spin_margin_us.map(Duration::from_micros);
        }
    }
}

/// The CPUs of the two processes of `run`.
#[derive(Clone, Copy, Debug)]
pub struct CpuPair {
    /// The plant's CPU.
    pub plant: usize,
    /// The controller's CPU.
    pub controller: usize,
}

fn cpu_pair(text: &str) -> Result<CpuPair, String> {
    let cpu = |s: &str| s.trim().parse::<usize>().map_err(|e| format!("`{s}`: {e}"));
    match text.split_once(',') {
        Some((plant, controller)) => Ok(CpuPair { plant: cpu(plant)?, controller: cpu(controller)? }),
        None => Err("two CPUs are needed, the plant's and the controller's: P,C".into()),
    }
}

/// `run`: both processes.
#[derive(Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub transport: LoopArgs,
    #[command(flatten)]
    pub pacing: PacingArgs,
    #[command(flatten)]
    pub output: OutputArgs,
    /// Pin the plant's loop thread to CPU P and the controller's to CPU C (`--cpu 1,0`) instead
    /// of the automatic choice.
    #[arg(long, value_name = "P,C", value_parser = cpu_pair)]
    pub cpu: Option<CpuPair>,
    /// Write the controller's report as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub controller_json: Option<PathBuf>,
    /// Write the controller's latency histograms as an HdrHistogram interval log to this file.
    #[arg(long, value_name = "FILE")]
    pub controller_hdr_log: Option<PathBuf>,
    /// A compute fault: US µs of busy work added to every EVERY-th control step, inside the
    /// step's measured window (`300/50`; docs/faults.md).
    #[arg(long, value_name = "US/EVERY")]
    pub busy_step: Option<BusyStep>,
}

/// `plant`: the plant process.
#[derive(Args)]
pub struct PlantArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub transport: LoopArgs,
    #[command(flatten)]
    pub pacing: PacingArgs,
    #[command(flatten)]
    pub output: OutputArgs,
    /// Pin the loop thread to this CPU instead of the automatic choice.
    #[arg(long, value_name = "N")]
    pub cpu: Option<usize>,
}

/// `controller`: the controller process.
#[derive(Args)]
pub struct ControllerArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub transport: LoopArgs,
    #[command(flatten)]
    pub output: OutputArgs,
    /// Pin the loop thread to this CPU instead of the automatic choice.
    #[arg(long, value_name = "N")]
    pub cpu: Option<usize>,
    /// When no state comes for --silence-periods and the plant's process is gone: exit, or wait
    /// for a new plant [default: exit].
    #[arg(long, value_enum)]
    pub on_plant_loss: Option<PlantLoss>,
    /// Reject states published longer ago than this [µs] (real-time use; none by default).
    #[arg(long, value_name = "US")]
    pub max_state_age_us: Option<u64>,
    /// A compute fault: US µs of busy work added to every EVERY-th control step, inside the
    /// step's measured window (`300/50`; docs/faults.md).
    #[arg(long, value_name = "US/EVERY")]
    pub busy_step: Option<BusyStep>,
}

impl ControllerArgs {
    /// Applies the controller's own options to `settings`.
    pub fn apply(&self, settings: &mut Settings) {
        let c = &mut settings.controller_process;
        if self.cpu.is_some() {
            c.cpu = self.cpu;
        }
        set(&mut c.on_plant_loss, self.on_plant_loss);
        if self.max_state_age_us.is_some() {
            c.max_state_age = self.max_state_age_us.map(Duration::from_micros);
        }
        if self.busy_step.is_some() {
            c.busy_step = self.busy_step;
        }
    }
}

#[derive(Args)]
pub struct ReportArgs {
    /// The world: the paper's 3-axis scenarios (Table 3), or the quadrotor's five scenarios
    /// through the flight stack (quadrotor.md and its figures).
    #[arg(long, value_enum, default_value = "paper")]
    pub world: WorldChoice,
    /// Directory for table3.md, the figures and the real-time results.
    #[arg(long, value_name = "DIR", default_value = "report")]
    pub out: PathBuf,
    /// Simulated seconds of each scenario.
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    pub duration: f64,
    /// Seconds of the real-time two-process run (0 skips it).
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    pub rt_duration: f64,
    /// Instead of the paper's scenarios: the three laws through the fault matrix on chirp (b),
    /// faults.md, faults.json and one figure per fault (docs/faults.md); with --world
    /// quadrotor, through the quadrotor's matrix on the IMU, fault-robustness-quadrotor.md and
    /// its JSON.
    #[arg(long)]
    pub faults: bool,
    /// Instead of the paper's scenarios: the latency and miss figures of a recorded real-time
    /// run (`--record`), drawn from the recording alone.
    #[arg(long, value_name = "FILE.mcap", conflicts_with = "faults")]
    pub recording: Option<PathBuf>,
    /// With --faults --world quadrotor: this Python interpreter (with iceoryx2 0.10.0) flies
    /// examples/python/flight_controller.py through the matrix too, in lockstep (run from the
    /// repository's root).
    #[arg(long, value_name = "PYTHON", requires = "faults")]
    pub python: Option<PathBuf>,
}

/// `check`: the platform's real-time set-up and a wake-up histogram against a rate and budget.
#[derive(Args)]
pub struct CheckArgs {
    /// Loop rate to check [Hz].
    #[arg(long, value_name = "HZ", default_value_t = 1000.0)]
    pub rate: f64,
    /// Round-trip budget to check [µs] [default: half the period].
    #[arg(long, value_name = "US")]
    pub budget_us: Option<f64>,
    /// Seconds of the wake-up histogram.
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    pub seconds: f64,
    /// CPUs to measure, comma-separated [default: the plant's and the controller's automatic
    /// choice].
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub cpu: Vec<usize>,
    /// Write the check as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
}

/// Options of `monitor`.
#[derive(Args)]
pub struct MonitorArgs {
    /// Show only the loop of this service prefix [default: every loop on this host].
    #[arg(long)]
    pub prefix: Option<String>,
    /// iceoryx2 domain of the loops [default: iceoryx2's own].
    #[arg(long, value_name = "D", default_value = "")]
    pub domain: String,
    /// Print one line per loop and second instead of the terminal UI (for logs and CI).
    #[arg(long)]
    pub plain: bool,
    /// Stop after this many seconds [default: until q, SIGINT or SIGTERM].
    #[arg(long, value_name = "S")]
    pub seconds: Option<f64>,
}

/// `fault`: a running plant's live faults.
#[derive(Args)]
pub struct FaultArgs {
    /// The fault to take, in `--fault`'s form; `start` (default: the plant's next sample) and
    /// `duration` (default: until `--clear`) may be left out, e.g. `target=rate,type=stuck,axes=roll`.
    pub spec: Option<String>,
    /// End every fault taken live, from the plant's next sample on.
    #[arg(long)]
    pub clear: bool,
    /// List the faults the plant holds now.
    #[arg(long)]
    pub list: bool,
    /// Service prefix of the plant [default: attitude-rt].
    #[arg(long)]
    pub prefix: Option<String>,
    /// iceoryx2 domain of the plant [default: the default one].
    #[arg(long, value_name = "D")]
    pub domain: Option<String>,
}
