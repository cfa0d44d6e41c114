//! `spinal launch`: the plant, vestibular, cpg, reflex and recorder nodes (or plant, controller, recorder) as child processes on loopback, their logs forwarded
//! behind their names, all stopped when the run ends or one fails.

pub use spinal_zenoh::cli::LaunchArgs;

pub fn execute(args: LaunchArgs) -> Result<(), String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find the spinal binary: {e}"))?;
    spinal_zenoh::cli::launch(args, &exe)
}
