//! `spinal run [SCENARIO]`: the closed loop in process, recorded as an MCAP trace, with a summary.

use std::path::PathBuf;

use crate::progress::Progress;
use spinal_runner::{RunRecorder, Scenario, Summary, run_built};

#[derive(clap::Args)]
pub struct RunArgs {
    /// A scenario TOML file; without one, the embedded default (Tekken2 trotting over obstacles and a slope).
    scenario: Option<PathBuf>,
    /// The MCAP trace to write.
    #[arg(long, default_value = "run.mcap")]
    out: PathBuf,
    /// Do not record a trace.
    #[arg(long, conflicts_with = "out")]
    no_trace: bool,
    /// Also write the summary as JSON to this file.
    #[arg(long)]
    summary: Option<PathBuf>,
    /// The gait diagram (SVG).
    #[arg(long, default_value = "gait.svg")]
    gait_plot: PathBuf,
    /// Writes every plot of the run into this directory, as SVG and PNG: gait, cpg (y_i), attitude (pitch and
    /// roll), wsm (over time) and hildebrand (diagonality against duty factor).
    #[arg(long, value_name = "DIR")]
    plots: Option<PathBuf>,
    /// Changes one value by its dotted key, over the scenario file (repeatable): a controller parameter
    /// (`reflex.spring_damper.fore.knee_c_gain=20`, the keys of `[controller]`) or the scenario's own
    /// (`duration=5`, `terrain.ground.pitch_deg=4`, `event[0].speed=2.0`). The value is JSON, or a plain string.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

/// Loads the scenario (or the embedded default) and applies the `--set`s in order.
pub fn scenario_with_sets(path: Option<&PathBuf>, sets: &[String]) -> Result<Scenario, String> {
    let mut scenario = match path {
        Some(path) => Scenario::load(path).map_err(|e| e.to_string())?,
        None => Scenario::default_scenario(),
    };
    scenario.set_args(sets)?;
    Ok(scenario)
}

pub fn execute(args: RunArgs) -> Result<(), String> {
    let scenario = scenario_with_sets(args.scenario.as_ref(), &args.sets)?;
    // Built once: the trace and the plots take the plant (and the parameters) from the loop that then runs.
    let lp = scenario.build().map_err(|e| e.to_string())?;
    let mut recorder = None;
    if !args.no_trace {
        let parameters = lp.controller.params().to_toml();
        recorder = Some(
            RunRecorder::create(&args.out, &scenario, &lp.plant, &parameters)
                .map_err(|e| e.to_string())?,
        );
    }
    let mut failure = None;
    // About 4000 points per curve: finer than any screen, a small share of a long run's memory.
    let mut traces = match &args.plots {
        Some(_) => Some(spinal_runner::plot::Traces::new(
            scenario.periods(),
            4000,
            spinal_runner::metrics::body_width(&lp.plant),
        )),
        None => None,
    };
    let mut progress = Progress::new(scenario.duration, "s simulated", "× real time", 1);
    let summary = run_built(&scenario, lp, |period, plant| {
        progress.update(period.sensors.time);
        if let Some(t) = traces.as_mut() {
            t.add(&period);
        }
        if let Some(r) = recorder.as_mut()
            && failure.is_none()
            && let Err(e) = r.record(period, plant)
        {
            failure = Some(e.to_string());
            recorder = None;
        }
    })
    .map_err(|e| e.to_string())?;
    progress.finish();
    if let Some(e) = failure {
        return Err(format!("recording failed: {e}"));
    }
    let loop_cpu = spinal_runner::record::thread_cpu_time();
    let mut writer_cpu = None;
    if let Some(r) = recorder {
        writer_cpu = r.finish().map_err(|e| e.to_string())?;
        println!("trace      {}", args.out.display());
    }
    let title = format!(
        "{}: {} with {}",
        summary.scenario, summary.robot, summary.preset
    );
    let svg = spinal_runner::plot::gait_diagram(&summary.stances, summary.duration, &title).svg();
    std::fs::write(&args.gait_plot, svg)
        .map_err(|e| format!("{}: {e}", args.gait_plot.display()))?;
    println!("gait plot  {}", args.gait_plot.display());
    if let (Some(dir), Some(traces)) = (&args.plots, &traces) {
        let written = spinal_runner::plot::save_run_plots(dir, &title, &summary, traces)?;
        println!(
            "plots      {} in {} (.svg, .png)",
            written.join(", "),
            dir.display()
        );
    }
    print_summary(&summary);
    // The loop's CPU time includes building the scenario and recording's share of the loop; the writer's is
    // serializing and compressing (bench/closed_loop.py reads this line).
    if let Some(t) = loop_cpu {
        match writer_cpu {
            Some(w) => println!("cpu        {t:.3} s loop thread, {w:.3} s trace writer"),
            None => println!("cpu        {t:.3} s loop thread"),
        }
    }
    if let Some(path) = &args.summary {
        let text = serde_json::to_string_pretty(&summary).expect("summaries serialize");
        std::fs::write(path, text).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    match &summary.stopped {
        Some(reason) => Err(format!("the run stopped early: {reason}")),
        None => Ok(()),
    }
}

macro_rules! outln {
    ($out:expr, $($arg:tt)*) => {{
        use std::fmt::Write as _;
        let _ = writeln!($out, $($arg)*);
    }};
}

fn print_summary(s: &Summary) {
    // Written in one piece, and a closed pipe (`spinal run | head`) is not an error.
    let mut out = String::new();
    let m = &s.metrics;
    let opt =
        |v: Option<f64>, digits: usize| v.map_or("-".to_string(), |x| format!("{x:.digits$}"));
    outln!(
        out,
        "scenario   {} ({} with preset {})",
        s.scenario,
        s.robot,
        s.preset
    );
    outln!(out, "simulated  {:.3} s", s.duration);
    outln!(
        out,
        "distance   {:.3} m forward, {:.3} m sideways, heading drift {:.3} rad",
        m.distance,
        m.lateral_drift,
        m.heading_drift
    );
    outln!(out, "speed      {:.3} m/s mean", m.mean_speed);
    outln!(
        out,
        "gait       {}, stride {} s, diagonality {} %",
        m.gait.name(),
        opt(m.stride_period, 3),
        opt(m.diagonality, 1)
    );
    outln!(
        out,
        "rhythm     CPG period {} s, stride variation {}, settled at {} s ({} strides), flights {} s",
        opt(m.cpg_period, 3),
        opt(m.stride_variation, 2),
        opt(m.settle_time, 2),
        opt(m.settle_cycles, 1),
        opt(m.flight_time, 3)
    );
    let duty: Vec<String> = m.duty_factors.iter().map(|d| opt(*d, 2)).collect();
    outln!(
        out,
        "duty       {} (LF LH RF RH), mean {}",
        duty.join(" "),
        opt(m.mean_duty, 2)
    );
    let phases = m.phases.map_or("-".to_string(), |p| {
        format!("{:.2} {:.2} {:.2}", p[0], p[1], p[2])
    });
    outln!(
        out,
        "phases     {phases} (LH RF RH after LF, cycles), coherence {}",
        opt(m.phase_coherence, 2)
    );
    outln!(
        out,
        "WSM        {:.3} min, {} mean",
        m.min_wsm,
        opt(m.mean_wsm, 3)
    );
    outln!(
        out,
        "attitude   {:.3} rad max |pitch|, {:.3} rad max |roll|",
        m.max_pitch,
        m.max_roll
    );
    outln!(
        out,
        "stumbles   {} ({} by the fore legs)",
        m.stumbles,
        m.fore_stumbles
    );
    outln!(
        out,
        "slip       {:.3} m/s mean in stance; CPG stance to touchdown {} s mean lag",
        m.stance_slip,
        opt(m.stance_lag, 3)
    );
    outln!(
        out,
        "heave      {} m (trunk height above the stance feet, std)",
        opt(m.heave, 4)
    );
    outln!(out, "CoT        {}", opt(m.cost_of_transport, 2));
    match m.feature_met {
        Some(met) => outln!(
            out,
            "course     met terrain.feature[{}] at {:.3} s",
            met.feature,
            met.at
        ),
        None => outln!(out, "course     plain ground only"),
    }
    match m.fell_at {
        Some(t) => outln!(out, "fall       at {t:.3} s"),
        None => outln!(out, "fall       none"),
    }
    use std::io::Write;
    let _ = std::io::stdout().write_all(out.as_bytes());
}
