//! `spinal experiments [--only E10,E15] [--set KEY=VALUE]… [--json FILE] [--plots DIR] [--noise-draws N]`: the
//! paper-experiment table (DESIGN.md §6), each experiment run with and without its mechanism, all runs in parallel;
//! exit status 1 when a row is not reproduced (by its exact runs: the noise draws inform, they do not decide).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use crate::progress::JobProgress;
use spinal_runner::{Override, experiments};

/// Where the experiment files live in the source tree, for a `spinal` run outside it.
const SOURCE_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/experiments");

#[derive(clap::Args)]
pub struct ExperimentsArgs {
    /// Only these experiments (comma-separated ids: E10,E15 or 10,15).
    #[arg(long, value_delimiter = ',', value_name = "IDS")]
    only: Vec<String>,
    /// Also write the rows as JSON, each with a boolean `reproduced`.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Writes each experiment's plots into this directory (SVG and PNG): the gait diagram of both runs, and the
    /// Hildebrand diagram where the experiment asks for it (E20).
    #[arg(long, value_name = "DIR")]
    plots: Option<PathBuf>,
    /// The directory of experiment files (E*.toml); by default scenarios/experiments here, or in the source tree.
    #[arg(long, value_name = "DIR")]
    dir: Option<PathBuf>,
    /// Also runs each experiment N more times under a small sensor noise, each draw on its own seed, and prints
    /// in how many it reproduces and which criteria fail in the others (how robust the exact run's outcome is;
    /// `--json` rows get `noise_draws`, with each draw's seed, runs and failures).
    #[arg(long, value_name = "N", default_value_t = 0)]
    noise_draws: u64,
    /// Changes one value of every selected experiment, as `spinal run --set` does (repeatable): a candidate gain
    /// tried on the rows. It applies to the run with; the runs without and the control follow from it, so each
    /// row's own switch still turns its mechanism off.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

pub fn execute(args: ExperimentsArgs) -> Result<ExitCode, String> {
    let dir = args.dir.clone().unwrap_or_else(|| {
        let here = PathBuf::from("scenarios/experiments");
        if here.is_dir() {
            here
        } else {
            PathBuf::from(SOURCE_DIR)
        }
    });
    let all = experiments::load_dir(&dir).map_err(|e| e.to_string())?;
    let sets: Vec<Override> = args
        .sets
        .iter()
        .map(|arg| Override::parse(arg).map_err(|e| format!("--set {e}")))
        .collect::<Result<_, _>>()?;
    let selected = experiments::select(all, &args.only)?
        .iter()
        .map(|e| e.with_sets(&sets))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| e.to_string())?;
    if !sets.is_empty() {
        println!("over the files: {}", args.sets.join(", "));
    }
    let runs =
        selected.iter().map(|e| e.runs().len()).sum::<usize>() * (1 + args.noise_draws as usize);
    let start = Instant::now();
    let progress = JobProgress::new(runs, "runs", " runs/s");
    let mut rows = experiments::run_all(&selected, || progress.done());
    if args.noise_draws > 0 {
        experiments::noise_draws(&selected, &mut rows, args.noise_draws, || progress.done());
    }
    progress.finish();
    let wall = start.elapsed().as_secs_f64();
    print!("{}", experiments::table(&rows));
    if args.noise_draws > 0 {
        print!("\n{}", experiments::noise_table(&rows));
    }
    let reproduced = rows.iter().filter(|r| r.reproduced).count();
    println!(
        "\n{reproduced} of {} reproduced; {runs} runs in {wall:.1} s on {} threads",
        rows.len(),
        rayon::current_num_threads()
    );
    for r in rows.iter().filter(|r| r.reproduced != r.recorded) {
        println!(
            "{}: the file records reproduced = {}, the run gives {}",
            r.id, r.recorded, r.reproduced
        );
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&rows).expect("rows serialize");
        std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if let Some(plots) = &args.plots {
        std::fs::create_dir_all(plots).map_err(|e| format!("{}: {e}", plots.display()))?;
        for row in &rows {
            for (stem, figure) in row.figures() {
                figure.save(plots, &stem)?;
            }
        }
        println!("plots      {} (.svg, .png)", plots.display());
    }
    Ok(if reproduced == rows.len() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
