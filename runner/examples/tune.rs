//! Search over controller parameters on scenarios: each sample sets every `--vary KEY=LO:HI` to a value in its
//! range (both girdles when the key names `reflex.spring_damper.girdle`), runs the closed loop, and scores it
//! (survived time, then forward distance less half the lateral drift). Prints the best samples as `--set`
//! arguments (girdle keys written out per girdle) for `spinal run` or the `diagnose` example.
//!
//! `cargo run --release -p spinal-runner --example tune -- [--scenario FILE[@GAIT[@SPEED[@SECONDS[@SLIP[@FROM[@STUMBLE]]]]]]]...
//!  [--seconds S] [--samples N] [--seed N] [--threads N] [--generations G] [--elite K] [--gait GAIT]
//!  [--gait-weight W] [--speed-weight W] [--wsm-weight W] [--slip-weight W] [--coherence-weight W]
//!  [--regularity-weight W] [--from T] [--noise-draws N] [--rows E10,E11 [--dir D]]
//!  [--set KEY=VALUE]... --vary KEY=LO:HI...`
//!
//! `KEY` may be `A|B|…`: several keys sharing one value (the four diagonal weights of a symmetric network).
//!
//! `--scenario FILE@GAIT@SPEED` gives that scenario its own footfall target (`trot`, `pace`, `bound`, `pronk`,
//! `walk_ls`, `walk_ds`, `walk` for either walk) and a target speed, m/s, scored in place of the distance
//! (`--speed-weight` points per m/s off); either may be `-`. `--from T` measures the pattern, the speed and the
//! margin from T s on (past the start). A fourth part, `FILE@GAIT@SPEED@SECONDS`, runs that scenario for its own time
//! instead of `--seconds` (an experiment over its own window beside a long course); a survivor of any length scores
//! above every fall.
//! `--wsm-weight W` adds W × the run's minimum WSM to a survivor's score (the narrowest margin, not just the fall).
//! `--slip-weight W` takes W × the run's stance slip (m/s, measured from `--from`) from it: a stance that grips. A
//! fifth part, `…@SECONDS@SLIP`, gives that scenario its own weight (the one run whose grip a row compares), and a
//! sixth, `…@SLIP@FROM`, its own `--from` (the window its experiment reads, past an obstacle), and a seventh,
//! `…@FROM@STUMBLE`, takes STUMBLE × its stumbles (`metrics::RunMetrics::stumbles`) from that scenario's score: a
//! run whose experiment asks for none.
//! `--coherence-weight W` adds W × the phase coherence of its footfalls (0–1, from `--from`): a gait kept stride by
//! stride, which the gait label asks for beside the mean phases (`spinal_runner::metrics::min_phase_coherence`).
//! `--regularity-weight W` takes W × the stride variation (the strides' relative spread, from `--from`) from it.
//! A scenario's `late_commands` (runner/README.md) is searched under as it is run.
//!
//! `--rows E14,E15,E16 [--dir D]` scores each sample on paper-experiment rows instead (the files of `spinal
//! experiments`, by default scenarios/experiments): 10 points per row for the share of its runs that reproduce (the
//! exact run and `--noise-draws N` draws), plus the share of its criteria that hold in the exact run, so that a
//! sample nearer a row's outcome ranks above one further off. Each row's own switch still turns its mechanism off.
//! A `--dir` of one's own (copies of the rows, plus rows written as constraints: a flat-ground trot, a course to
//! finish; ids `E<n>`, each file with its `why`) scores a search on what the rows alone would let it give up.
//!
//! With several `--scenario`s, a sample scores its worst outcome over them; `--noise-draws N` adds each scenario
//! under N draws of sensor noise (those of `spinal experiments --noise-draws`) to them. `--generations G
//! [--elite K]` makes it a cross-entropy search: each generation of `--samples` is drawn around the best K so far.
//!
//! This is how the presets' gains that differ from the papers were found; components/NOTEBOOK.md lists them.

use spinal_runner::experiments::{self, Experiment};
use spinal_runner::metrics::fallen;
use spinal_runner::{Override, Scenario};

mod probe_args;

struct Outcome {
    score: f64,
    min_wsm: f64,
    fell: Option<f64>,
    distance: f64,
    drift: f64,
    /// LH, RF, RH after LF over the measured window (cycles), and the window's speed.
    phases: Option<[f64; 3]>,
    speed: f64,
    values: Vec<f64>,
    /// `--rows`: how many runs of each row reproduce, `E14 3/3 E15 2/3`.
    rows: Option<String>,
}

/// What one `--scenario FILE@GAIT@SPEED@SECONDS@SLIP@FROM` asks of its run beyond the common flags (`-` or absent:
/// theirs).
#[derive(Clone, Copy, Default)]
struct Wanted<'a> {
    gait: Option<&'a str>,
    speed: Option<f64>,
    seconds: Option<f64>,
    slip_weight: Option<f64>,
    from: Option<f64>,
    stumble_weight: Option<f64>,
}

/// The keys one `--vary`/`--set` entry stands for: `A|B|…` is several keys sharing the value (say, the four
/// diagonal weights of a symmetric network), and a `.girdle.` key is the same key for the fore and the hind girdle.
fn expand(key: &str) -> Vec<String> {
    key.split('|')
        .flat_map(|k| {
            if k.contains(".girdle.") {
                ["fore", "hind"]
                    .iter()
                    .map(|g| k.replace(".girdle.", &format!(".{g}.")))
                    .collect()
            } else {
                vec![k.to_string()]
            }
        })
        .collect()
}

fn set_key(value: &mut serde_json::Value, key: &str, v: serde_json::Value) {
    for key in expand(key) {
        spinal_runner::overrides::set_path(value, &key, v.clone())
            .unwrap_or_else(|e| panic!("{e}"));
    }
}

/// What a survivor's score weighs besides its distance, per unit of each figure (the `--…-weight` flags).
#[derive(Clone, Copy)]
struct Weights {
    /// Points per cycle of distance from the wanted footfall pattern (its largest leg error).
    gait: f64,
    /// Points per m/s off the wanted speed.
    speed: f64,
    wsm: f64,
    slip: f64,
    coherence: f64,
    regularity: f64,
    /// Points per stumble (a scenario's own `@STUMBLE`; none by default).
    stumble: f64,
}

/// What a sample is scored on besides survival: a footfall pattern (LH, RF, RH after LF, cycles) and a speed,
/// both measured from `from` on.
#[derive(Clone, Copy)]
struct Target {
    gait: Option<&'static [[f64; 3]]>,
    speed: Option<f64>,
    from: f64,
    weights: Weights,
    /// This scenario's own run time, s, if not `--seconds`.
    seconds: Option<f64>,
}

/// The footfall patterns a gait name accepts (a sample is scored against the nearest).
fn patterns(name: &str) -> Vec<[f64; 3]> {
    // The four-beat walks: left and right half a cycle apart, the hind foot a quarter cycle before (lateral
    // sequence) or after (diagonal sequence) its fore foot.
    let (ls, ds) = ([0.75, 0.5, 0.25], [0.25, 0.5, 0.75]);
    match name {
        "trot" => vec![[0.5, 0.5, 0.0]],
        "pace" => vec![[0.0, 0.5, 0.5]],
        "bound" => vec![[0.5, 0.0, 0.5]],
        "pronk" => vec![[0.0, 0.0, 0.0]],
        "walk_ls" => vec![ls],
        "walk_ds" => vec![ds],
        "walk" => vec![ls, ds],
        other => panic!("gait {other}: one of trot, pace, bound, pronk, walk_ls, walk_ds, walk"),
    }
}

fn evaluate(
    scenario: &Scenario,
    seconds: f64,
    sets: &[(String, serde_json::Value)],
    vary: &[(String, f64, f64)],
    values: Vec<f64>,
    target: Target,
) -> Outcome {
    let mut lp = scenario.build().expect("scenario");
    let mut params = serde_json::to_value(lp.controller.params()).expect("params to JSON");
    for (k, v) in sets {
        set_key(&mut params, k, v.clone());
    }
    for ((k, _, _), v) in vary.iter().zip(&values) {
        set_key(&mut params, k, serde_json::json!(v));
    }
    let params = match serde_json::from_value(params) {
        Ok(p) => p,
        Err(_) => return failed(values),
    };
    lp.controller = match spinal_controller::Controller::new(params) {
        Ok(c) => c,
        Err(_) => return failed(values),
    };
    let start = lp.plant.ground_truth().position;
    let steps = (target.seconds.unwrap_or(seconds) / lp.period).round() as usize;
    let mut metrics = spinal_runner::metrics::MetricsAccumulator::new(&lp.plant, lp.period);
    let mut fell = None;
    let mut window_start = None;
    for _ in 0..steps {
        match lp.step() {
            Ok(p) if fallen(&p.truth) => {
                fell = Some(p.truth.time);
                break;
            }
            Ok(p) if p.truth.time >= target.from => {
                window_start.get_or_insert((p.truth.time, p.truth.position[0]));
                metrics.add(&p)
            }
            Ok(_) => {}
            Err(_) => {
                fell = Some(lp.plant.time());
                break;
            }
        }
    }
    let end = lp.plant.ground_truth().position;
    let distance = end[0] - start[0];
    let drift = end[1] - start[1];
    // A survivor also pays for its distance from the wanted footfall pattern (LH, RF, RH after LF, cycles).
    let finished = metrics.finish();
    let phases = finished.phases;
    let speed = window_start.map_or(0.0, |(t0, x0)| {
        (end[0] - x0) / (lp.plant.time() - t0).max(1e-9)
    });
    let pattern_error = match (target.gait, phases) {
        (Some(wanted), Some(have)) => wanted
            .iter()
            .map(|want| {
                want.iter()
                    .zip(&have)
                    .map(|(w, h)| spinal_runner::metrics::phase_distance(*w, *h))
                    .fold(0.0, f64::max)
            })
            .fold(f64::INFINITY, f64::min),
        (Some(_), None) => 0.5,
        (None, _) => 0.0,
    };
    let travel = match (target.speed, window_start) {
        (Some(want), Some(_)) => -target.weights.speed * (speed - want).abs(),
        (Some(_), None) => -target.weights.speed,
        (None, _) => distance,
    };
    // Survival first: a fall scores below every survivor however far the survivor is from its targets.
    let score = match fell {
        Some(t) => t - 1e3,
        None => {
            let w = target.weights;
            seconds + travel - 0.5 * drift.abs() - w.gait * pattern_error + w.wsm * finished.min_wsm
                - w.slip * finished.stance_slip
                + w.coherence * finished.phase_coherence.unwrap_or(0.0)
                - w.regularity * finished.stride_variation.unwrap_or(1.0)
                - w.stumble * finished.stumbles as f64
        }
    };
    Outcome {
        score,
        min_wsm: finished.min_wsm,
        fell,
        distance,
        drift,
        phases,
        speed,
        values,
        rows: None,
    }
}

/// The `--set`s and one sample's `--vary` values as the overrides `spinal experiments --set` gives its rows.
fn row_overrides(
    sets: &[(String, serde_json::Value)],
    vary: &[(String, f64, f64)],
    values: &[f64],
) -> Vec<Override> {
    sets.iter()
        .cloned()
        .chain(
            vary.iter()
                .zip(values)
                .map(|((k, _, _), v)| (k.clone(), serde_json::json!(v))),
        )
        .flat_map(|(key, value)| {
            expand(&key).into_iter().map(move |key| Override {
                key,
                value: value.clone(),
            })
        })
        .collect()
}

/// A sample scored on the `--rows` (with `draws` noise draws each): 10 points per row times the share of its runs
/// that reproduce, plus the share of the exact run's criteria that hold.
fn evaluate_rows(
    rows: &[Experiment],
    draws: u64,
    sets: &[(String, serde_json::Value)],
    vary: &[(String, f64, f64)],
    values: Vec<f64>,
) -> Outcome {
    let overrides = row_overrides(sets, vary, &values);
    let Ok(selected) = rows
        .iter()
        .map(|e| e.with_sets(&overrides))
        .collect::<Result<Vec<_>, _>>()
    else {
        return failed(values);
    };
    let mut results = experiments::run_all(&selected, || {});
    if draws > 0 {
        experiments::noise_draws(&selected, &mut results, draws, || {});
    }
    let mut score = 0.0;
    let mut summary = Vec::new();
    for row in &results {
        let held =
            usize::from(row.reproduced) + row.noise_draws.as_ref().map_or(0, |d| d.reproduced());
        let runs = 1 + draws as usize;
        let criteria = row.verdicts.iter().filter(|v| v.holds).count() as f64
            / row.verdicts.len().max(1) as f64;
        score += 10.0 * held as f64 / runs as f64 + criteria;
        summary.push(format!("{} {held}/{runs}", row.id));
    }
    Outcome {
        score,
        min_wsm: f64::NAN,
        fell: None,
        distance: 0.0,
        drift: 0.0,
        phases: None,
        speed: 0.0,
        values,
        rows: Some(summary.join(" ")),
    }
}

fn failed(values: Vec<f64>) -> Outcome {
    Outcome {
        score: f64::NEG_INFINITY,
        min_wsm: f64::NAN,
        fell: Some(0.0),
        distance: 0.0,
        drift: 0.0,
        phases: None,
        speed: 0.0,
        values,
        rows: None,
    }
}

fn main() {
    let args = probe_args::ProbeArgs::from_env();
    // `--scenario` may repeat: a sample's outcome is its worst over the scenarios (robustness, not luck).
    let scenario_args = args.all("--scenario");
    let mut scenarios: Vec<(Scenario, Wanted)> = scenario_args
        .iter()
        .map(|arg| {
            let mut parts = arg.split('@');
            let path = parts.next().expect("a path");
            let scenario = Scenario::load(std::path::Path::new(path)).expect("scenario");
            let mut part = || parts.next().filter(|v| *v != "-");
            let number = |v: &str, what: &str| -> f64 {
                v.parse()
                    .unwrap_or_else(|_| panic!("{arg}: @{what} {v:?} is not a number"))
            };
            let wanted = Wanted {
                gait: part(),
                speed: part().map(|v| number(v, "SPEED")),
                seconds: part().map(|v| number(v, "SECONDS")),
                slip_weight: part().map(|v| number(v, "SLIP")),
                from: part().map(|v| number(v, "FROM")),
                stumble_weight: part().map(|v| number(v, "STUMBLE")),
            };
            (scenario, wanted)
        })
        .collect();
    if scenarios.is_empty() {
        scenarios.push((Scenario::default_scenario(), Wanted::default()));
    }
    // `--noise-draws N`: each scenario is also run under noise draws 1..=N (`Scenario::noise_draw`, the draws of
    // `spinal experiments --noise-draws`), so a sample's worst outcome is over the draws too.
    let draws: u64 = args.number("--noise-draws", 0);
    let drawn: Vec<_> = scenarios
        .iter()
        .flat_map(|(sc, wanted)| (1..=draws).map(move |seed| (sc.noise_draw(seed), *wanted)))
        .collect();
    scenarios.extend(drawn);
    let seconds: f64 = args.number("--seconds", 6.0);
    let samples: usize = args.number("--samples", 200);
    let threads: usize = args.number("--threads", 2);
    let mut seed: u64 = args.number("--seed", 1);
    let sets: Vec<(String, serde_json::Value)> = args
        .all("--set")
        .iter()
        .map(|s| {
            let (k, v) = s.split_once('=').expect("--set KEY=VALUE");
            (k.to_string(), serde_json::from_str(v).expect("--set value"))
        })
        .collect();
    let vary: Vec<(String, f64, f64)> = args
        .all("--vary")
        .iter()
        .map(|s| {
            let (k, r) = s.split_once('=').expect("--vary KEY=LO:HI");
            let (lo, hi) = r.split_once(':').expect("--vary KEY=LO:HI");
            (k.to_string(), lo.parse().unwrap(), hi.parse().unwrap())
        })
        .collect();
    // `--gait trot|pace|bound|pronk|walk_ls|walk_ds`: score the footfall pattern too (a scenario's own `@GAIT`
    // overrides it).
    let gait = args.value("--gait");
    let weights = Weights {
        gait: args.number("--gait-weight", 10.0),
        speed: args.number("--speed-weight", 10.0),
        wsm: args.number("--wsm-weight", 0.0),
        slip: args.number("--slip-weight", 0.0),
        coherence: args.number("--coherence-weight", 0.0),
        regularity: args.number("--regularity-weight", 0.0),
        stumble: 0.0,
    };
    let from: f64 = args.number("--from", 0.0);
    let targets: Vec<Target> = scenarios
        .iter()
        .map(|(_, wanted)| Target {
            gait: wanted.gait.or(gait).map(|name| &*Vec::leak(patterns(name))),
            speed: wanted.speed,
            from: wanted.from.unwrap_or(from),
            weights: Weights {
                slip: wanted.slip_weight.unwrap_or(weights.slip),
                stumble: wanted.stumble_weight.unwrap_or(weights.stumble),
                ..weights
            },
            seconds: wanted.seconds,
        })
        .collect();
    let rows: Vec<Experiment> = match args.value("--rows") {
        None => Vec::new(),
        Some(only) => {
            let dir = args.value("--dir").unwrap_or("scenarios/experiments");
            let all = experiments::load_dir(std::path::Path::new(dir))
                .unwrap_or_else(|e| probe_args::fail(&e.to_string()));
            let only: Vec<String> = only.split(',').map(str::to_string).collect();
            experiments::select(all, &only)
                .unwrap_or_else(|e| probe_args::fail(&format!("--rows {e}")))
        }
    };
    // A key the rows' robots lack would fail every sample alike: say so once, before the search.
    if let Some(row) = rows.first() {
        let mid: Vec<f64> = vary.iter().map(|(_, lo, hi)| 0.5 * (lo + hi)).collect();
        if let Err(e) = row.with_sets(&row_overrides(&sets, &vary, &mid)) {
            probe_args::fail(&format!("--rows: {e}"));
        }
    }
    let generations: usize = args.number("--generations", 1);
    let elite: usize = args
        .value("--elite")
        .map_or(samples / 8, |s| s.parse().unwrap())
        .max(2);
    // xorshift64*: reproducible draws without a dependency.
    let mut uniform = move || {
        seed ^= seed >> 12;
        seed ^= seed << 25;
        seed ^= seed >> 27;
        (seed.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    };
    let gaussian = |u: &mut dyn FnMut() -> f64| {
        let (a, b) = (1.0 - u(), u());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    };
    // Cross-entropy search: the first generation is uniform over the ranges, each next one is drawn around the
    // elite of all samples so far (per-key mean and spread, the spread kept above 2 % of the range).
    let mut results: Vec<Outcome> = Vec::new();
    for generation in 0..generations {
        let fit: Option<Vec<(f64, f64)>> = (generation > 0).then(|| {
            let best = &results[..elite.min(results.len())];
            (0..vary.len())
                .map(|k| {
                    let n = best.len() as f64;
                    let mean = best.iter().map(|o| o.values[k]).sum::<f64>() / n;
                    let var = best
                        .iter()
                        .map(|o| (o.values[k] - mean).powi(2))
                        .sum::<f64>()
                        / n;
                    let floor = 0.02 * (vary[k].2 - vary[k].1);
                    (mean, var.sqrt().max(floor))
                })
                .collect()
        });
        let candidates: Vec<Vec<f64>> = (0..samples)
            .map(|_| {
                vary.iter()
                    .enumerate()
                    .map(|(k, (_, lo, hi))| {
                        let v = match &fit {
                            None => lo + (hi - lo) * uniform(),
                            Some(f) => (f[k].0 + f[k].1 * gaussian(&mut uniform)).clamp(*lo, *hi),
                        };
                        (v * 1e4).round() / 1e4
                    })
                    .collect()
            })
            .collect();
        let next = std::sync::atomic::AtomicUsize::new(0);
        let outcomes = std::sync::Mutex::new(Vec::new());
        std::thread::scope(|s| {
            for _ in 0..threads {
                s.spawn(|| {
                    loop {
                        let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                        let Some(values) = candidates.get(i) else {
                            break;
                        };
                        let o = if rows.is_empty() {
                            scenarios
                                .iter()
                                .zip(&targets)
                                .map(|((sc, _), target)| {
                                    evaluate(sc, seconds, &sets, &vary, values.clone(), *target)
                                })
                                .min_by(|a, b| a.score.total_cmp(&b.score))
                                .expect("one scenario at least")
                        } else {
                            evaluate_rows(&rows, draws, &sets, &vary, values.clone())
                        };
                        outcomes.lock().unwrap().push(o);
                    }
                });
            }
        });
        results.extend(outcomes.into_inner().unwrap());
        results.sort_by(|a, b| b.score.total_cmp(&a.score));
        let survivors = results.iter().filter(|o| o.fell.is_none()).count();
        // A `--rows` sample does not fall or survive: it ran, unless its values were refused.
        let survivors_are = if rows.is_empty() {
            "survivors"
        } else {
            "samples run"
        };
        eprintln!(
            "generation {generation}: best score {:.3}, elite mean {:.3}, {survivors} {survivors_are} so far",
            results[0].score,
            results[..elite.min(results.len())]
                .iter()
                .map(|o| o.score)
                .sum::<f64>()
                / elite.min(results.len()) as f64
        );
    }
    if rows.is_empty() {
        let survived = results.iter().filter(|o| o.fell.is_none()).count();
        println!("{survived} of {} survived {seconds} s", results.len());
    } else {
        println!("{} samples scored on the rows", results.len());
    }
    for o in results.iter().take(8) {
        let sets: Vec<String> = vary
            .iter()
            .zip(&o.values)
            .map(|((k, _, _), v)| {
                expand(k)
                    .iter()
                    .map(|k| format!("--set {k}={v}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            })
            .collect();
        if let Some(rows) = &o.rows {
            println!("score {:.3} {rows}\n  {}", o.score, sets.join(" "));
            continue;
        }
        println!(
            "score {:.3} fell {} distance {:+.3} drift {:+.3} speed {:.3} min WSM {:.3} phases {}\n  {}",
            o.score,
            o.fell.map_or("never".into(), |t| format!("{t:.2} s")),
            o.distance,
            o.drift,
            o.speed,
            o.min_wsm,
            o.phases.map_or("-".into(), |p| format!(
                "{:.2} {:.2} {:.2}",
                p[0], p[1], p[2]
            )),
            sets.join(" ")
        );
    }
}
