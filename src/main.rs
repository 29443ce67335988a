//! The `attitude-rt` command-line program.

mod cli;

use attitude_bridge::transport::quiet_iceoryx2_logs;
use attitude_rt::exit::ExitCause;
use clap::{Parser, Subcommand};
use cli::args::{CheckArgs, ControllerArgs, FaultArgs, InspectArgs, MonitorArgs, PlantArgs, ReplayArgs, ReportArgs, RunArgs, SimArgs};
use cli::bench_args::{BenchArgs, BenchEchoArgs};
use cli::{commands, Failure};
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
    /// Measure the state/torque round trip over iceoryx2, UDP and Unix sockets, and the lockstep
    /// throughput; print a Markdown table.
    Bench(BenchArgs),
    /// Run the paper's scenarios and write Table 3, the paper's figures and a real-time run's
    /// latency into a directory.
    Report(ReportArgs),
    /// Check this machine's real-time set-up and whether it can meet a rate and a budget:
    /// the checklist, a wake-up histogram on the loop CPUs, a verdict (exit code 3: cannot).
    Check(CheckArgs),
    /// Watch the loops running on this host as they run: latencies, misses by class, outages,
    /// settings and tracking, from their live statistics (`P/stats`).
    Monitor(MonitorArgs),
    /// Take, clear or list faults of a running plant (`--fault`'s form; docs/faults.md).
    #[command(allow_negative_numbers = true)]
    Fault(FaultArgs),
    /// Reproduce a recorded run (`--record`) from its file and compare every state and torque
    /// with the recording, bit for bit.
    Replay(ReplayArgs),
    /// What a recording holds: channels, counts, time span, dropped records, misses by class,
    /// the settings in force.
    Inspect(InspectArgs),
    /// The echoing process of `bench` (started by it).
    #[command(hide = true)]
    BenchEcho(BenchEchoArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    quiet_iceoryx2_logs();
    if let Err(e) = attitude_bridge::signal::install_stop_handlers() {
        eprintln!("warning: SIGINT and SIGTERM will end the process without its report: {e}");
    }
    let result = match &cli.command {
        Command::Sim(args) => commands::sim(args),
        Command::Run(args) => commands::run(args),
        Command::Plant(args) => commands::plant(args),
        Command::Controller(args) => commands::controller(args),
        Command::Bench(args) => cli::bench::bench(args),
        Command::Report(args) => cli::paper_report::report(args),
        Command::Check(args) => cli::check::check(args),
        Command::Monitor(args) => cli::monitor::monitor(args),
        Command::Fault(args) => cli::live_fault::fault(args),
        Command::Replay(args) => cli::replay_inspect::replay(args),
        Command::Inspect(args) => cli::replay_inspect::inspect(args),
        Command::BenchEcho(args) => cli::bench::echo(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            match &failure {
                // A stop the user asked for is no error: the run ended as asked, its report written.
                Failure::Ended(ExitCause::Stopped, message) => eprintln!("{message}; the report covers the cycles that ran"),
                Failure::Usage(message) | Failure::Run(message) | Failure::Ended(_, message) => eprintln!("error: {message}"),
                Failure::BudgetMissed => eprintln!("error: a cycle missed its budget (--fail-on-miss)"),
            }
            ExitCode::from(failure.cause().code())
        }
    }
}
