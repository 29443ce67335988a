//! Command-line options of `bench` and of its echoing side, `bench-echo`.

use attitude_rt::recording::Compression;
use attitude_rt::transport_bench::Transport;
use clap::{Args, ValueEnum};
use std::path::PathBuf;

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
    /// Transports to measure, comma-separated [default: all].
    #[arg(long, value_enum, value_delimiter = ',')]
    pub transports: Vec<Transport>,
    /// Pinned, unpinned or both.
    #[arg(long, value_enum, default_value = "both")]
    pub placement: PlacementArg,
    /// Simulated seconds of the lockstep throughput comparison (0 skips it).
    #[arg(long, value_name = "S", default_value_t = 20.0)]
    pub lockstep_duration: f64,
    /// Rounds of the lockstep comparison, each the in-process loop and then the two processes;
    /// the table gives their medians and the range of their ratios.
    #[arg(long, value_name = "N", default_value_t = 5)]
    pub lockstep_rounds: usize,
    /// Seconds of the full real-time loop (`run --mode realtime` at 1 kHz, its defaults) and
    /// of the control step timed in-process beside it (0 skips both).
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    pub realtime_duration: f64,
    /// Write the results as JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Write the Markdown table to this file too.
    #[arg(long, value_name = "FILE")]
    pub markdown: Option<PathBuf>,
    /// Instead of the transports: N plant/controller pairs at once for each N listed
    /// (comma-separated, e.g. 1,2,4,8,16), each a real-time run at 1 kHz with event waits.
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub pairs: Vec<usize>,
    /// Seconds each count of pairs runs.
    #[arg(long, value_name = "S", default_value_t = 10.0)]
    pub pairs_seconds: f64,
    /// Instead of the transports: recording's cost, N pairs of the README's real-time run
    /// (`--realtime-duration` each) with recording off and on back to back, the order
    /// alternating pair by pair, the round trips pooled per side.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub recording_cost: usize,
    /// The chunk compressions `--recording-cost` measures, comma-separated, each with its N pairs.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "lz4")]
    pub cost_compressions: Vec<Compression>,
}

/// The echoing side of `bench`, started by it.
#[derive(Args)]
pub struct BenchEchoArgs {
    /// Transport.
    #[arg(long, value_enum)]
    pub transport: Transport,
    /// iceoryx2 prefix or socket directory.
    #[arg(long)]
    pub endpoint: String,
    /// iceoryx2 domain of the endpoint's services [default: iceoryx2's own].
    #[arg(long, value_name = "D", default_value = "")]
    pub domain: String,
    /// Round trips to answer.
    #[arg(long)]
    pub round_trips: u64,
    /// Pin to this CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
}
