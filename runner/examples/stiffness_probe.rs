//! Seed 002 §4.2's muscle stiffness model at work: per CPG stance (spring–damper state C), the knee at the foot's
//! touchdown and its peak in stance, the stance knee stiffness the controller commanded (its lowest against the
//! nominal), and the trunk's height above its stance feet, grouped by where the trunk is (flat, bump, slope) and
//! by fore/hind leg.
//!
//! `cargo run --release -p spinal-runner --example stiffness_probe -- SCENARIO [--seconds S] [--set KEY=VALUE]...
//!  [--bump A..B] [--slope X]`

use spinal_msgs::{Leg, LegJoint, SpringDamperState};

mod probe_args;

#[derive(Default, Clone, Copy)]
struct Stance {
    x: f64,
    knee_td: Option<f64>,
    knee_max: f64,
    k_min: f64,
    softened: usize,
    n: usize,
}

fn main() {
    let args = probe_args::ProbeArgs::from_env();
    let scenario = args.scenario();
    let seconds: f64 = args.number("--seconds", scenario.duration);
    let bump = args
        .windows("--bump")
        .first()
        .copied()
        .unwrap_or((0.3, 0.9));
    let slope: f64 = args.number("--slope", 1.0);
    let mut lp = scenario.build().expect("build");
    // The nominal stance knee gain (the oscillator-torque presets'), against which a softened stance is counted.
    let nominal = lp
        .controller
        .params()
        .reflex
        .as_ref()
        .and_then(|r| r.oscillator_torque.as_ref())
        .map_or(f64::INFINITY, |o| o.knee_stance_gain);
    let region = |x: f64| {
        if x < bump.0 {
            0
        } else if x < bump.1 {
            1
        } else if x < slope {
            2
        } else {
            3
        }
    };
    let names = ["flat", "bump", "between", "slope"];
    let mut open: [Option<Stance>; 4] = [None; 4];
    // Per region and fore/hind: stances, softened stances, Σ touchdown knee, Σ peak knee, Σ (1 − lowest k / nominal),
    // softened samples, stance samples.
    let mut acc = [[(0usize, 0usize, 0.0f64, 0.0f64, 0.0f64, 0usize, 0usize); 2]; 4];
    let mut knee_tds: [[Vec<f64>; 2]; 4] = Default::default();
    // The trunk's height above its stance feet per region after the first second: Σ, Σ², samples.
    let mut heave = [(0.0f64, 0.0f64, 0usize); 4];
    let steps = (seconds / lp.period).round() as usize;
    let x0 = lp.plant.ground_truth().position[0];
    for _ in 0..steps {
        let Some(p) = probe_args::step(&mut lp) else {
            break;
        };
        if spinal_runner::metrics::fallen(&p.truth) {
            println!("fell at {:.2}", p.truth.time);
            break;
        }
        let x = p.truth.position[0];
        let r = region(x);
        if let Some(a) = spinal_runner::metrics::height_above_stance_feet(&p)
            && p.truth.time > 1.0
        {
            heave[r].0 += a;
            heave[r].1 += a * a;
            heave[r].2 += 1;
        }
        for leg in Leg::ALL {
            let i = leg.index();
            let c = &p.commands.legs[i];
            let s = &p.sensors.legs[i];
            let k = c.laws[LegJoint::Knee.index()].stiffness;
            if c.state == SpringDamperState::C {
                let st = open[i].get_or_insert(Stance {
                    x,
                    knee_max: f64::NEG_INFINITY,
                    k_min: f64::INFINITY,
                    ..Default::default()
                });
                if s.foot_contact && st.knee_td.is_none() {
                    st.knee_td = Some(s.knee.angle);
                }
                if s.foot_contact {
                    st.knee_max = st.knee_max.max(s.knee.angle);
                    st.k_min = st.k_min.min(k);
                    st.n += 1;
                    st.softened += (k < nominal - 1e-9) as usize;
                }
            } else if let Some(st) = open[i].take().filter(|st| p.truth.time > 1.0 && st.n > 0) {
                let r = region(st.x);
                let f = (!leg.is_fore()) as usize;
                let a = &mut acc[r][f];
                a.0 += 1;
                a.1 += (st.softened > 0) as usize;
                a.2 += st.knee_td.unwrap_or(f64::NAN);
                a.3 += st.knee_max;
                a.4 += 1.0 - st.k_min / nominal;
                a.5 += st.softened;
                a.6 += st.n;
                knee_tds[r][f].push(st.knee_td.unwrap_or(f64::NAN));
            }
        }
    }
    println!("distance {:.3}", lp.plant.ground_truth().position[0] - x0);
    for r in 0..4 {
        let (s, s2, n) = heave[r];
        let m = s / n.max(1) as f64;
        println!(
            "{:8} heave-in-region std {:.4} mean {:.4} ({} samples)",
            names[r],
            (s2 / n.max(1) as f64 - m * m).max(0.0).sqrt(),
            m,
            n
        );
        for f in 0..2 {
            let a = acc[r][f];
            if a.0 == 0 {
                continue;
            }
            let n = a.0 as f64;
            let mut v = knee_tds[r][f].clone();
            v.sort_by(|a, b| a.partial_cmp(b).unwrap());
            println!(
                "   {}: {} stances, {} softened ({:.0}% of stance samples); knee TD {:.3} [{:.2}..{:.2}, median {:.2}, 3rd quartile {:.2}], knee max {:.3}, mean fall of k {:.1}%",
                ["fore", "hind"][f],
                a.0,
                a.1,
                100.0 * a.5 as f64 / a.6.max(1) as f64,
                a.2 / n,
                v.first().unwrap(),
                v.last().unwrap(),
                v[v.len() / 2],
                v[v.len() * 3 / 4],
                a.3 / n,
                100.0 * a.4 / n
            );
        }
    }
}
