//! Random search over controller parameters on a scenario: each sample sets every `--vary KEY=LO:HI` to a value
//! drawn uniformly in its range (both girdles when the key names `reflex.spring_damper.girdle`), runs the closed
//! loop, and scores it (survived time, then forward distance). Prints the best samples as `--set` arguments for
//! the `diagnose` example, so a candidate can be inspected at once.
//!
//! `cargo run --release -p spinal-runner --example tune -- [--scenario FILE] [--seconds S] [--samples N]
//!  [--seed N] [--threads N] [--set KEY=VALUE]... --vary KEY=LO:HI...`
//!
//! This is how the gains in the presets that differ from the papers were found; the provenance table says which.

use spinal_runner::{Scenario, fallen};

struct Outcome {
    score: f64,
    fell: Option<f64>,
    distance: f64,
    drift: f64,
    values: Vec<f64>,
}

fn set_key(value: &mut serde_json::Value, key: &str, v: serde_json::Value) {
    let keys: Vec<String> = if key.contains(".girdle.") {
        ["fore", "hind"]
            .iter()
            .map(|g| key.replace(".girdle.", &format!(".{g}.")))
            .collect()
    } else {
        vec![key.to_string()]
    };
    for key in keys {
        spinal_runner::overrides::set_path(value, &key, v.clone())
            .unwrap_or_else(|e| panic!("{e}"));
    }
}

fn evaluate(
    scenario: &Scenario,
    seconds: f64,
    sets: &[(String, serde_json::Value)],
    vary: &[(String, f64, f64)],
    values: Vec<f64>,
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
    let steps = (seconds / lp.period).round() as usize;
    let mut fell = None;
    for _ in 0..steps {
        match lp.step() {
            Ok(p) if fallen(&p.truth) => {
                fell = Some(p.truth.time);
                break;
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
    let score = match fell {
        Some(t) => t,
        None => seconds + distance - 0.5 * drift.abs(),
    };
    Outcome {
        score,
        fell,
        distance,
        drift,
        values,
    }
}

fn failed(values: Vec<f64>) -> Outcome {
    Outcome {
        score: f64::NEG_INFINITY,
        fell: Some(0.0),
        distance: 0.0,
        drift: 0.0,
        values,
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let get = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let all = |name: &str| -> Vec<String> {
        args.iter()
            .enumerate()
            .filter(|(_, a)| *a == name)
            .filter_map(|(i, _)| args.get(i + 1).cloned())
            .collect()
    };
    let scenario = match get("--scenario") {
        Some(path) => Scenario::load(std::path::Path::new(&path)).expect("scenario"),
        None => Scenario::default_scenario(),
    };
    let seconds: f64 = get("--seconds").map_or(6.0, |s| s.parse().unwrap());
    let samples: usize = get("--samples").map_or(200, |s| s.parse().unwrap());
    let threads: usize = get("--threads").map_or(2, |s| s.parse().unwrap());
    let mut seed: u64 = get("--seed").map_or(1, |s| s.parse().unwrap());
    let sets: Vec<(String, serde_json::Value)> = all("--set")
        .iter()
        .map(|s| {
            let (k, v) = s.split_once('=').expect("--set KEY=VALUE");
            (k.to_string(), serde_json::from_str(v).expect("--set value"))
        })
        .collect();
    let vary: Vec<(String, f64, f64)> = all("--vary")
        .iter()
        .map(|s| {
            let (k, r) = s.split_once('=').expect("--vary KEY=LO:HI");
            let (lo, hi) = r.split_once(':').expect("--vary KEY=LO:HI");
            (k.to_string(), lo.parse().unwrap(), hi.parse().unwrap())
        })
        .collect();
    // xorshift64*: reproducible draws without a dependency.
    let mut draw = move || {
        seed ^= seed >> 12;
        seed ^= seed << 25;
        seed ^= seed >> 27;
        (seed.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    };
    let candidates: Vec<Vec<f64>> = (0..samples)
        .map(|_| {
            vary.iter()
                .map(|(_, lo, hi)| {
                    let v = lo + (hi - lo) * draw();
                    (v * 1e4).round() / 1e4
                })
                .collect()
        })
        .collect();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(values) = candidates.get(i) else {
                        break;
                    };
                    let o = evaluate(&scenario, seconds, &sets, &vary, values.clone());
                    if o.fell.is_none() {
                        eprintln!(
                            "#{i}: survived, distance {:+.3} m, drift {:+.3} m",
                            o.distance, o.drift
                        );
                    }
                    results.lock().unwrap().push(o);
                }
            });
        }
    });
    let mut results = results.into_inner().unwrap();
    results.sort_by(|a, b| b.score.total_cmp(&a.score));
    let survived = results.iter().filter(|o| o.fell.is_none()).count();
    println!("{survived} of {samples} survived {seconds} s");
    for o in results.iter().take(8) {
        let sets: Vec<String> = vary
            .iter()
            .zip(&o.values)
            .map(|((k, _, _), v)| format!("--set {k}={v}"))
            .collect();
        println!(
            "score {:.3} fell {} distance {:+.3} drift {:+.3}\n  {}",
            o.score,
            o.fell.map_or("never".into(), |t| format!("{t:.2} s")),
            o.distance,
            o.drift,
            sets.join(" ")
        );
    }
}
