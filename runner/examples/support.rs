//! Which feet carry the body, from `--from` (default 1 s) to the end of a scenario: the share of time on 0–4 feet,
//! the two-foot supports by pair, and per leg the stance load (mean, std, peak, step-to-step rms) and how much of
//! the CPG's swing the foot spends on the ground. Written for issue 7's Owaki walk (seed 004: the load feedback is
//! meant to keep the robot out of two-legged support).
//!
//! `cargo run --release -p spinal-runner --example support -- SCENARIO [--from T]`

use spinal_msgs::Leg;
use spinal_runner::{Scenario, metrics::cpg_stance, run};

#[derive(Default)]
struct LegStats {
    stance_steps: usize,
    load_sum: f64,
    load_sum2: f64,
    load_peak: f64,
    jump_sum2: f64,
    previous_load: f64,
    swing_steps: usize,
    swing_on_ground: usize,
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).expect("a scenario file");
    let from: f64 = args
        .iter()
        .position(|a| a == "--from")
        .and_then(|i| args.get(i + 1))
        .map_or(1.0, |s| s.parse().expect("--from seconds"));
    let scenario = Scenario::load(std::path::Path::new(path)).expect("scenario");
    let mut legs: [LegStats; 4] = Default::default();
    let mut feet_down = [0usize; 5];
    let mut pairs = std::collections::BTreeMap::<String, usize>::new();
    run(&scenario, |p, _| {
        if p.sensors.time < from {
            return;
        }
        let down: Vec<Leg> = Leg::ALL
            .into_iter()
            .filter(|l| p.sensors.leg(*l).foot_contact)
            .collect();
        feet_down[down.len()] += 1;
        if down.len() == 2 {
            *pairs
                .entry(format!("{:?}+{:?}", down[0], down[1]))
                .or_default() += 1;
        }
        for (i, s) in legs.iter_mut().enumerate() {
            let l = &p.sensors.legs[i];
            if l.foot_contact {
                s.stance_steps += 1;
                s.load_sum += l.foot_load;
                s.load_sum2 += l.foot_load * l.foot_load;
                s.load_peak = s.load_peak.max(l.foot_load);
                s.jump_sum2 += (l.foot_load - s.previous_load).powi(2);
            }
            s.previous_load = l.foot_load;
            if !cpg_stance(&p.cpg.legs[i], p.cpg.phase[i]) {
                s.swing_steps += 1;
                s.swing_on_ground += usize::from(l.foot_contact);
            }
        }
    })
    .expect("run");
    let total: usize = feet_down.iter().sum();
    let pct = |n: usize, of: usize| 100.0 * n as f64 / of.max(1) as f64;
    println!(
        "feet down 0..4: {:?} % of {total} steps",
        feet_down.map(|n| pct(n, total).round())
    );
    println!("two-foot supports by pair, steps: {pairs:?}");
    for (leg, s) in Leg::ALL.iter().zip(&legs) {
        let n = s.stance_steps.max(1) as f64;
        let mean = s.load_sum / n;
        println!(
            "{leg:?}: stance load {mean:.2} N mean, {:.2} std, {:.1} peak, {:.2} step-to-step rms; on the ground {:.0} % of the CPG swing",
            (s.load_sum2 / n - mean * mean).max(0.0).sqrt(),
            s.load_peak,
            (s.jump_sum2 / n).sqrt(),
            pct(s.swing_on_ground, s.swing_steps)
        );
    }
}
