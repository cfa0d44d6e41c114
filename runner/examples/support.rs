//! Which feet carry the body, from `--from` (default 1 s) to the end of a scenario: the share of time on 0–4 feet,
//! the two-foot supports by pair, and per leg the stance load (mean, std, peak, step-to-step rms) and how much of
//! the CPG's swing the foot spends on the ground. Also the two loads the load feedback has to tell apart: on three
//! feet, the load on the lifted foot's diagonal partner (the leg the feedback must hold down), and on four feet,
//! the least loaded foot's (the leg it must let go); each as N and as a share of the feet's total. And at each
//! oscillator's swing onset, which other foot is off the ground then (a walk lifts a leg from four feet). Written
//! for issue 7's Owaki walk (seed 004: the load feedback is meant to keep the robot out of two-legged support).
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
    // (sum of N, sum of the share of the total load, steps)
    let mut partner = (0.0, 0.0, 0usize);
    let mut least = (0.0, 0.0, 0usize);
    let mut was_stance = [true; 4];
    // swing onsets with all other feet down, or with the diagonal / contralateral / ipsilateral foot up
    let mut onsets = [0usize; 4];
    run(&scenario, |p, _| {
        let stance: [bool; 4] = std::array::from_fn(|i| cpg_stance(&p.cpg.legs[i], p.cpg.phase[i]));
        let onset = std::array::from_fn::<bool, 4, _>(|i| was_stance[i] && !stance[i]);
        was_stance = stance;
        if p.sensors.time < from {
            return;
        }
        let down: Vec<Leg> = Leg::ALL
            .into_iter()
            .filter(|l| p.sensors.leg(*l).foot_contact)
            .collect();
        feet_down[down.len()] += 1;
        let load = |l: Leg| p.sensors.leg(l).foot_load;
        let total: f64 = down.iter().map(|l| load(*l)).sum();
        if down.len() == 3 && total > 0.0 {
            let lifted = Leg::ALL.into_iter().find(|l| !down.contains(l)).unwrap();
            let n = load(lifted.diagonal());
            partner = (partner.0 + n, partner.1 + n / total, partner.2 + 1);
        }
        if down.len() == 4 && total > 0.0 {
            let n = down.iter().map(|l| load(*l)).fold(f64::INFINITY, f64::min);
            least = (least.0 + n, least.1 + n / total, least.2 + 1);
        }
        if down.len() == 2 {
            *pairs
                .entry(format!("{:?}+{:?}", down[0], down[1]))
                .or_default() += 1;
        }
        for leg in Leg::ALL.into_iter().filter(|l| onset[l.index()]) {
            // The first of the diagonal, contralateral and ipsilateral legs whose foot is up names the onset.
            let up = |l: Leg| !p.sensors.leg(l).foot_contact;
            let kind = [leg.diagonal(), leg.contralateral(), leg.ipsilateral()]
                .into_iter()
                .position(up);
            onsets[kind.map_or(0, |k| k + 1)] += 1;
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
    let mean =
        |(n, share, k): (f64, f64, usize)| (n / k.max(1) as f64, 100.0 * share / k.max(1) as f64);
    let ((pn, ps), (ln, ls)) = (mean(partner), mean(least));
    println!(
        "on three feet, the lifted foot's diagonal partner carries {pn:.2} N ({ps:.0} % of the load); \
         on four feet, the least loaded foot {ln:.2} N ({ls:.0} %)"
    );
    println!(
        "swing onsets: {} with the other feet down, {} with the diagonal foot up, {} the contralateral, {} the ipsilateral",
        onsets[0], onsets[1], onsets[2], onsets[3]
    );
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
