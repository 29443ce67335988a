//! The `attitude-rt` command-line program.

mod cli;

use attitude_bridge::transport::quiet_iceoryx2_logs;
use clap::{Parser, Subcommand};
use cli::args::{ControllerArgs, PlantArgs, RunArgs, SimArgs};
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
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    quiet_iceoryx2_logs();
    attitude_bridge::signal::install_stop_handlers();
    let result = match &cli.command {
        Command::Sim(args) => commands::sim(args),
        Command::Run(args) => commands::run(args),
        Command::Plant(args) => commands::plant(args),
        Command::Controller(args) => commands::controller(args),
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
        Err(Failure::BudgetMissed) => {
            eprintln!("error: a cycle missed its budget (--fail-on-miss)");
            ExitCode::from(3)
        }
    }
}
