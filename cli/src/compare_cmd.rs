//! `spinal compare A.mcap B.mcap`: signal-by-signal comparison. Exit 0 pass, 1 fail, 2 unreadable input.
//!
//! A pass needs the comparison complete: a trace that covers less time than the other on a topic (a killed
//! recorder, a run stopped early), or a channel or signal in one trace only, fails unless `--allow-partial`.

use std::path::PathBuf;
use std::process::ExitCode;

use spinal_trace::compare::{Tolerance, compare};
use spinal_trace::read_trace;

#[derive(clap::Args)]
pub struct CompareArgs {
    first: PathBuf,
    second: PathBuf,
    /// Absolute tolerance of the tube |a − b| ≤ abs + rel·|a| (default: exact).
    #[arg(long, default_value_t = 0.0)]
    abs_tol: f64,
    #[arg(long, default_value_t = 0.0)]
    rel_tol: f64,
    /// Compare only these topics (repeatable), e.g. --topic /commands.
    #[arg(long = "topic")]
    topics: Vec<String>,
    /// Write the full report as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Signals listed in the text report (the worst first).
    #[arg(long, default_value_t = 10)]
    show: usize,
    /// Judge only what both traces share: pass although they cover different times on a topic (e.g. real-time
    /// runs whose ends differ, a trace cut short) or a channel or signal is in one trace only. What was left out
    /// is still printed. Without it, anything left out fails the comparison.
    #[arg(long)]
    allow_partial: bool,
}

pub fn execute(args: CompareArgs) -> ExitCode {
    if !(args.abs_tol >= 0.0 && args.rel_tol >= 0.0) {
        eprintln!("spinal compare: tolerances must be ≥ 0");
        return ExitCode::from(2);
    }
    let read = |p: &PathBuf| match read_trace(p) {
        Ok((trace, truncated)) => {
            if truncated {
                eprintln!(
                    "spinal compare: {}: cut short (a killed writer?); read up to its last complete chunk",
                    p.display()
                );
            }
            for w in &trace.warnings {
                eprintln!("spinal compare: {}: {w}", p.display());
            }
            Ok(trace)
        }
        Err(e) => Err(e.to_string()),
    };
    let (a, b) = match (read(&args.first), read(&args.second)) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => {
            eprintln!("spinal compare: {e}");
            return ExitCode::from(2);
        }
    };
    let only = (!args.topics.is_empty()).then_some(args.topics.as_slice());
    let mut report = compare(
        &a,
        &b,
        Tolerance {
            abs: args.abs_tol,
            rel: args.rel_tol,
        },
        only,
    );
    if args.allow_partial {
        report = report.allow_partial();
    }
    if report.signals.is_empty() {
        eprintln!("spinal compare: the traces share no signal to compare");
        for line in report.left_out(
            &args.first.display().to_string(),
            &args.second.display().to_string(),
        ) {
            eprintln!("left out: {line}");
        }
        return ExitCode::from(2);
    }
    let mut worst: Vec<_> = report.signals.iter().collect();
    worst.sort_by(|x, y| y.max_abs_error.total_cmp(&x.max_abs_error));
    println!(
        "{:<48} {:>12} {:>10} {:>12} {:>9} {:>10}",
        "signal", "max |err|", "at (s)", "rms", "outside", "diverges"
    );
    for s in worst.iter().take(args.show) {
        let first = s
            .first_divergence
            .map_or("-".to_string(), |t| format!("{t:.4}"));
        println!(
            "{:<48} {:>12.3e} {:>10.4} {:>12.3e} {:>8.2}% {:>10}",
            s.signal,
            s.max_abs_error,
            s.time_of_max,
            s.rms_error,
            100.0 * s.share_outside,
            first
        );
    }
    let (first, second) = (
        args.first.display().to_string(),
        args.second.display().to_string(),
    );
    let left_out = report.left_out(&first, &second);
    for line in &left_out {
        println!("left out: {line}");
    }
    println!(
        "compared {:.1}% of {first}'s messages",
        100.0 * report.compared_share
    );
    let partial = if left_out.is_empty() {
        String::new()
    } else {
        format!(
            " ({} item(s) left out, allowed by --allow-partial)",
            left_out.len()
        )
    };
    match report.first_divergence() {
        Some((signal, t)) => println!(
            "FAIL: first divergence at {t:.6} s on {signal} ({} signals compared)",
            report.signals.len()
        ),
        None if report.pass => println!(
            "PASS: {} signals within |a − b| ≤ {} + {}·|a|{partial}",
            report.signals.len(),
            args.abs_tol,
            args.rel_tol
        ),
        None => println!(
            "FAIL: the comparison is incomplete ({} item(s) left out, listed above; --allow-partial judges the \
             common part alone): {}",
            left_out.len(),
            left_out.first().map_or("", String::as_str)
        ),
    }
    if let Some(path) = &args.json
        && let Err(e) = std::fs::write(
            path,
            serde_json::to_string_pretty(&report).expect("reports serialize"),
        )
    {
        eprintln!("spinal compare: {}: {e}", path.display());
        return ExitCode::from(2);
    }
    if report.pass {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}
