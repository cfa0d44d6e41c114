//! `spinal fmu build [--out DIR]`: the packer of `spinal-fmu-package` (builds the two FMU cdylibs and writes
//! `NeuralController.fmu`, `QuadrupedPlant.fmu` and `Quadruped.ssp`).

use clap::{Args, Subcommand};
use spinal_fmu_package::Binaries;
use std::path::{Path, PathBuf};

#[derive(Subcommand)]
pub enum FmuCommand {
    /// Builds the FMU binaries (cargo build --release --workspace) and writes NeuralController.fmu, QuadrupedPlant.fmu and
    /// Quadruped.ssp.
    Build(BuildArgs),
}

#[derive(Args)]
pub struct BuildArgs {
    /// Output directory.
    #[arg(long, default_value = "target/fmu")]
    out: PathBuf,
    /// Do not run cargo: pack the libNeuralController.so and libQuadrupedPlant.so already built (from --lib-dir).
    #[arg(long)]
    no_build: bool,
    /// Where the built cdylibs are (default: the directory of the running `spinal` binary); implies --no-build.
    #[arg(long)]
    lib_dir: Option<PathBuf>,
    /// Build the cdylibs with the dev profile instead of release.
    #[arg(long)]
    debug: bool,
}

pub fn run(command: FmuCommand) -> Result<(), String> {
    match command {
        FmuCommand::Build(args) => build(args),
    }
}

fn build(args: BuildArgs) -> Result<(), String> {
    let binaries = if args.no_build || args.lib_dir.is_some() {
        let dir = match args.lib_dir {
            Some(d) => d,
            None => std::env::current_exe()
                .map_err(|e| e.to_string())?
                .parent()
                .map(Path::to_path_buf)
                .ok_or("cannot locate the running binary")?,
        };
        Binaries::Dir(dir)
    } else {
        Binaries::Cargo { debug: args.debug }
    };
    let packed = spinal_fmu_package::build(&binaries, &args.out)?;
    for f in &packed.fmus {
        println!(
            "{}  ({} variables, GUID {}, {} bytes)",
            f.path.display(),
            f.variables,
            f.guid,
            f.bytes
        );
    }
    println!("{}  ({} bytes)", packed.ssp.display(), packed.ssp_bytes);
    Ok(())
}
