//! `spinal cpg`: the CPG network of a preset run open loop (no plant, Feed = 0), recorded as an MCAP trace, with
//! each leg's period and phase relative to LF.

use std::collections::BTreeMap;
use std::path::PathBuf;

use spinal_controller::overrides::{self, Override};
use spinal_controller::{Controller, PRESETS};
use spinal_cpg::analysis::{mean_period, relative_phase, upward_crossings};
use spinal_msgs::Leg;
use spinal_trace::{TraceMeta, TraceWriter, topics};

#[derive(clap::Args)]
pub struct CpgArgs {
    /// A controller preset (default: the default run's).
    #[arg(long, default_value = spinal_controller::DEFAULT_PRESET)]
    preset: String,
    /// Simulated time, s.
    #[arg(long, default_value_t = 5.0)]
    duration: f64,
    /// Step, s.
    #[arg(long, default_value_t = 1e-3)]
    dt: f64,
    #[arg(long, default_value = "cpg.mcap")]
    out: PathBuf,
    /// Sets one of the preset's parameters by its dotted key (`cpg.oscillator.tau_prime=0.3`), the keys `spinal
    /// run --set` reads for a controller parameter; repeatable, applied in order.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

pub fn execute(args: CpgArgs) -> Result<(), String> {
    if !(args.duration > 0.0 && args.duration <= 3600.0) {
        return Err(format!(
            "--duration: must be in (0, 3600] s, got {}",
            args.duration
        ));
    }
    if !(args.dt > 0.0 && args.dt <= 0.01) {
        return Err(format!("--dt: must be in (0, 0.01] s, got {}", args.dt));
    }
    let preset = spinal_controller::preset(&args.preset)
        .map_err(|e| format!("--preset: {e} (known: {})", PRESETS.join(", ")))?;
    let sets = args
        .sets
        .iter()
        .map(|set| Override::parse(set).map_err(|e| format!("--set {set:?}: {}", e.reason)))
        .collect::<Result<Vec<_>, _>>()?;
    // Applied together, as `spinal run --set` does: the result is validated, not each step on the way to it.
    let params = overrides::apply(&preset, &sets).map_err(|e| format!("--set: {e}"))?;
    let mut controller =
        Controller::new(params).map_err(|e| format!("--preset {}: {e}", args.preset))?;
    let metadata = BTreeMap::from([
        ("preset".to_string(), args.preset.clone()),
        ("mode".to_string(), "open loop, Feed = 0".to_string()),
        ("parameters".to_string(), controller.params().to_toml()),
        ("version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
    ]);
    let mut trace = TraceWriter::create(
        &args.out,
        &TraceMeta {
            metadata,
            attachments: vec![],
        },
    )
    .map_err(|e| e.to_string())?;
    let steps = (args.duration / args.dt).round() as usize;
    // Matsuoka networks swing through y; the phase oscillators through sin φ.
    let phase_model = controller.params().phase.is_some();
    let mut y: [Vec<(f64, f64)>; 4] = Default::default();
    for k in 0..steps {
        let t = k as f64 * args.dt;
        let state = controller.step_open_loop(args.dt);
        // The state after the step belongs to its end time.
        let stamp = t + args.dt;
        trace
            .write(topics::CPG, None, stamp, &state)
            .map_err(|e| e.to_string())?;
        for (leg, samples) in y.iter_mut().enumerate() {
            samples.push((
                stamp,
                if phase_model {
                    state.phase[leg].sin()
                } else {
                    state.legs[leg].y
                },
            ));
        }
    }
    trace.finish().map_err(|e| e.to_string())?;
    println!("trace   {}", args.out.display());
    // Skip the first half: the network settles onto its pattern.
    let settled: Vec<Vec<f64>> = y
        .iter()
        .map(|s| upward_crossings(&s[s.len() / 2..]))
        .collect();
    let cycles = settled[0].len().saturating_sub(1).min(5);
    match mean_period(&settled[0], cycles) {
        Some(period) => {
            println!("period  {period:.4} s (LF, last half of the run)");
            // Leg::ALL begins with LF, the reference.
            for leg in &Leg::ALL[1..] {
                match relative_phase(&settled[0], &settled[leg.index()]) {
                    Some(p) => println!("phase   {leg:?} − LF = {p:.3} cycle"),
                    None => println!("phase   {leg:?}: no oscillation"),
                }
            }
        }
        None => println!(
            "period  none: LF crossed upward fewer than twice in the last half of the run, so the network does not \
             oscillate open loop (Feed = 0) or its period is longer than a quarter of --duration"
        ),
    }
    Ok(())
}
