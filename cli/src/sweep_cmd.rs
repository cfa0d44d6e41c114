//! `spinal sweep SCENARIO --vary key=a:b:n [--vary …] [--set key=value]… [--out DIR]`: the scenario at every
//! point of the grid, on all cores, with the outcomes as CSV and JSON and a success map.

use std::path::PathBuf;
use std::time::Instant;

use crate::progress::JobProgress;
use crate::run_cmd::scenario_with_sets;
use spinal_runner::plot;
use spinal_runner::sweep::{self, Vary};

#[derive(clap::Args)]
pub struct SweepArgs {
    /// A scenario TOML file; without one, the embedded default.
    scenario: Option<PathBuf>,
    /// A key to vary and its values: N evenly from A to B (repeatable; the grid is their product). Keys as for
    /// `spinal run --set`: controller parameters or the scenario's own (`terrain.ground.pitch_deg`, `seed`).
    #[arg(long, value_name = "KEY=A:B:N", required = true)]
    vary: Vec<String>,
    /// Fixed changes over the scenario, applied before the varied ones (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Where to write sweep.csv, sweep.json, success.svg/png and hildebrand.svg/png.
    #[arg(long, default_value = "sweep")]
    out: PathBuf,
}

pub fn execute(args: SweepArgs) -> Result<(), String> {
    let scenario = scenario_with_sets(args.scenario.as_ref(), &args.sets)?;
    let varies: Vec<Vary> = args
        .vary
        .iter()
        .map(|v| Vary::parse(v).map_err(|e| format!("--vary {e}")))
        .collect::<Result<_, _>>()?;
    let total = varies.iter().map(|v| v.values.len()).product::<usize>();
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let start = Instant::now();
    let progress = JobProgress::new(total, "points", " points/s");
    let points = sweep::sweep(&scenario, &varies, || progress.done())?;
    progress.finish();
    let wall = start.elapsed().as_secs_f64();
    let write = |name: &str, text: String| {
        let path = args.out.join(name);
        std::fs::write(&path, text).map_err(|e| format!("{}: {e}", path.display()))
    };
    write("sweep.csv", sweep::csv(&varies, &points))?;
    write("sweep.json", sweep::json(&varies, &points))?;
    let title = format!("{}: {}", scenario.name, scenario.preset);
    sweep::success_figure(&title, &varies, &points, scenario.duration)
        .save(&args.out, "success")?;
    let hildebrand: Vec<(f64, f64)> = points
        .iter()
        .filter_map(|p| {
            let m = &p.summary.as_ref()?.metrics;
            Some((m.mean_duty?, m.diagonality?))
        })
        .collect();
    plot::hildebrand(&format!("{title}: Hildebrand"), &hildebrand).save(&args.out, "hildebrand")?;
    let survived = points
        .iter()
        .filter(|p| p.survived(scenario.duration) == Some(1.0))
        .count();
    let failed = points.iter().filter(|p| p.error.is_some()).count();
    println!(
        "points     {} ({} without a fall, {} could not run)",
        points.len(),
        survived,
        failed
    );
    println!(
        "time       {wall:.2} s on {} threads: {:.2} points/s, {:.1} simulated s per s",
        rayon::current_num_threads(),
        points.len() as f64 / wall,
        points.len() as f64 * scenario.duration / wall
    );
    println!("outcomes   {}", args.out.join("sweep.csv").display());
    Ok(())
}
