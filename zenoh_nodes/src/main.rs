//! `spinal-zenoh-node node|launch|router …`: the same commands as `spinal node`, `spinal launch` and `spinal
//! router`, so this crate's integration tests run real processes without the whole CLI.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

use spinal_zenoh::cli::{LaunchArgs, NodeArgs, RouterArgs, launch, node, router};

#[derive(Parser)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    Node(NodeArgs),
    Launch(LaunchArgs),
    Router(RouterArgs),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Cmd::Node(a) => node(a),
        Cmd::Router(a) => router(a),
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
