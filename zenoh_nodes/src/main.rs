//! `spinal-zenoh-node node|launch …`: the same commands as `spinal node` and `spinal launch`, so this crate's
//! integration tests run real processes without the whole CLI.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

use spinal_zenoh::cli::{LaunchArgs, NodeArgs, launch, node};

#[derive(Parser)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    Node(NodeArgs),
    Launch(LaunchArgs),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Cmd::Node(a) => node(a),
        Cmd::Launch(a) => std::env::current_exe()
            .map_err(|e| e.to_string())
            .and_then(|exe| launch(a, &exe)),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("spinal-zenoh-node: {e}");
            ExitCode::from(2)
        }
    }
}
