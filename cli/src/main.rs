//! The `spinal` command line.

mod compare_cmd;
mod cpg_cmd;
mod experiments_cmd;
mod fmu_cmd;
mod launch_cmd;
mod node_cmd;
mod plant_cmd;
mod progress;
mod run_cmd;
mod sweep_cmd;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "spinal",
    version,
    about = "A quadruped walking on a biologically inspired neural controller"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Runs a scenario closed loop (controller + plant in the one schedule), records it and prints a summary.
    Run(run_cmd::RunArgs),
    /// Runs a scenario at every point of a grid of values (`--vary KEY=A:B:N`), on all cores: CSV, JSON, success map.
    Sweep(sweep_cmd::SweepArgs),
    /// The paper-experiment table (E1–E22): each run with and without its mechanism, on all cores; exit 1 when a
    /// row is not reproduced.
    Experiments(experiments_cmd::ExperimentsArgs),
    /// Runs a preset's CPG network open loop (no plant, Feed = 0) and records every neuron.
    Cpg(cpg_cmd::CpgArgs),
    /// Compares two MCAP traces signal by signal; exit 0 pass, 1 fail, 2 unreadable.
    Compare(compare_cmd::CompareArgs),
    /// Tools on the multibody plant alone: dynamics, robot descriptions, benchmarks.
    Plant {
        #[command(subcommand)]
        command: plant_cmd::PlantCommand,
    },
    /// FMI 2.0 co-simulation: build NeuralController.fmu, QuadrupedPlant.fmu and Quadruped.ssp.
    Fmu {
        #[command(subcommand)]
        command: fmu_cmd::FmuCommand,
    },
    /// One Zenoh node of a distributed deployment: plant, vestibular, cpg, reflex, controller (the three in one) or
    /// recorder.
    Node(node_cmd::NodeArgs),
    /// Starts the plant, vestibular, cpg, reflex and recorder nodes (`--combined`: one controller node) on loopback
    /// and records the run (`--out`, launch.mcap).
    Launch(launch_cmd::LaunchArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Compare(args) => return compare_cmd::execute(args),
        Command::Experiments(args) => match experiments_cmd::execute(args) {
            Ok(code) => return code,
            Err(e) => Err(e),
        },
        Command::Run(args) => run_cmd::execute(args),
        Command::Sweep(args) => sweep_cmd::execute(args),
        Command::Cpg(args) => cpg_cmd::execute(args),
        Command::Plant { command } => plant_cmd::run(command),
        Command::Fmu { command } => fmu_cmd::run(command),
        Command::Node(args) => node_cmd::execute(args),
        Command::Launch(args) => launch_cmd::execute(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("spinal: {e}");
            ExitCode::from(2)
        }
    }
}
