//! Per hop of a running robot (`patrush_running`), what the legs do in stance and in flight: the stance (any toe
//! on the ground) and the flight (none) that follows, with the largest knee deflection from its target, knee
//! torque command (and whether it reached the torque limit), leg-spring compression (`<leg>_extension`) and ankle
//! angle, and whether a knee sphere touched the ground. Built for seed 000 §4.2's question whether the knee servo
//! is the rigid part of the spring–mass system (E4's why).
//!
//! `--drop` prints instead the legs' vertical spring–mass measured from the standing pose released at rest (run it
//! with `--set upper.u0=0`: the N.O. then drives the hips only through Feed, under 0.5 N m in that drop): the trunk's
//! first bottom (half the eigenperiod), the top after it and the second bottom (a whole period after the first),
//! with the trunk heights.
//!
//! `cargo run --release -p spinal-runner --example hop_phases -- --scenario FILE [--seconds S] [--from T]
//!  [--set KEY=VALUE]... [--drop]`

use spinal_msgs::Leg;

mod probe_args;

#[derive(Default)]
struct Phase {
    start: f64,
    stance: bool,
    knee_dev: f64,
    knee_torque: f64,
    at_limit: bool,
    spring: f64,
    ankle: f64,
    knee_down: bool,
    z_min: f64,
    z_max: f64,
}

fn main() {
    let args = probe_args::ProbeArgs::from_env();
    let scenario = args.scenario();
    let seconds: f64 = args.number("--seconds", 6.0);
    let from: f64 = args.number("--from", 2.0);
    let mut lp = scenario.build().expect("build");
    let params = lp.controller.params().clone();
    let reflex = params.reflex.as_ref().expect("reflex params");
    let knee_limit = reflex.torque_limits.knee;
    let knee_target = reflex
        .oscillator_torque
        .as_ref()
        .map_or(std::f64::consts::FRAC_PI_2, |o| o.knee_stance_target);
    let model = &lp.plant.robot().model;
    let index = |leg: Leg, joint: &str| {
        let name = format!("{}_{joint}", format!("{leg:?}").to_lowercase());
        model.joint_index(&name)
    };
    let spring: Vec<Option<usize>> = Leg::ALL.iter().map(|&l| index(l, "extension")).collect();
    let ankle: Vec<Option<usize>> = Leg::ALL.iter().map(|&l| index(l, "ankle")).collect();
    println!(
        "knee target {knee_target:.3} rad, knee torque limit {knee_limit:.2} N m; per phase (from {from} s): \
         start, kind, duration, max |knee − target| rad, max |τ knee| N m (L: at the limit), max spring \
         compression m, max |ankle| rad, trunk z min..max, K: a knee sphere down"
    );
    let steps = (seconds / lp.period).round() as usize;
    let drop = args.flag("--drop");
    let mut heights: Vec<(f64, f64)> = Vec::new();
    let mut phases: Vec<Phase> = Vec::new();
    let mut cur: Option<Phase> = None;
    for _ in 0..steps {
        let Some(p) = probe_args::step(&mut lp) else {
            break;
        };
        let t = p.truth.time;
        heights.push((t, p.truth.position[2]));
        let stance = p.sensors.legs.iter().any(|l| l.foot_contact);
        if cur.as_ref().is_none_or(|c| c.stance != stance) {
            if let Some(c) = cur.take() {
                phases.push(c);
            }
            cur = Some(Phase {
                start: t,
                stance,
                z_min: f64::INFINITY,
                z_max: f64::NEG_INFINITY,
                ..Default::default()
            });
        }
        let c = cur.as_mut().unwrap();
        let q = &lp.plant.state().q;
        for (i, l) in p.sensors.legs.iter().enumerate() {
            c.knee_dev = c.knee_dev.max((l.knee.angle - knee_target).abs());
            let tk = p.commands.legs[i].knee.abs();
            c.knee_torque = c.knee_torque.max(tk);
            c.at_limit |= tk >= knee_limit - 1e-9;
            if let Some(j) = spring[i] {
                c.spring = c.spring.max(-q[j]);
            }
            if let Some(j) = ankle[i] {
                c.ankle = c.ankle.max(q[j].abs());
            }
        }
        c.knee_down |= p.truth.knee_touches_ground;
        c.z_min = c.z_min.min(p.truth.position[2]);
        c.z_max = c.z_max.max(p.truth.position[2]);
    }
    if drop {
        // Turning points of the trunk height: each a sample lower (higher) than the one before and not above
        // (below) the one after.
        let turns: Vec<(f64, f64, bool)> = heights
            .windows(3)
            .filter_map(|w| {
                let (a, b, c) = (w[0].1, w[1].1, w[2].1);
                if b < a && b <= c {
                    Some((w[1].0, b, false))
                } else if b > a && b >= c {
                    Some((w[1].0, b, true))
                } else {
                    None
                }
            })
            .collect();
        let z0 = heights.first().map_or(f64::NAN, |h| h.1);
        println!("released at rest from z {z0:.4} m; turning points (t s, z m):");
        for (t, z, top) in turns.iter().take(4) {
            println!("  {} {t:.3} {z:.4}", if *top { "top   " } else { "bottom" });
        }
        return;
    }
    let end = lp.plant.time();
    if let Some(c) = cur.take() {
        phases.push(c);
    }
    let mut sums = [[0.0f64; 6]; 2];
    let mut counts = [0usize; 2];
    let mut knee_down = [0usize; 2];
    for (k, c) in phases.iter().enumerate() {
        let next = phases.get(k + 1).map_or(end, |n| n.start);
        if c.start < from {
            continue;
        }
        let d = next - c.start;
        println!(
            "{:.3} {} {:.3} knee {:.3} τ {:.2}{} spring {:.3} ankle {:.3} z {:.3}..{:.3}{}",
            c.start,
            if c.stance { "stance" } else { "flight" },
            d,
            c.knee_dev,
            c.knee_torque,
            if c.at_limit { "L" } else { " " },
            c.spring,
            c.ankle,
            c.z_min,
            c.z_max,
            if c.knee_down { " K" } else { "" }
        );
        let s = usize::from(!c.stance);
        for (acc, v) in
            sums[s]
                .iter_mut()
                .zip([d, c.knee_dev, c.knee_torque, c.spring, c.ankle, c.z_min])
        {
            *acc += v;
        }
        counts[s] += 1;
        knee_down[s] += usize::from(c.knee_down);
    }
    for (s, name) in ["stance", "flight"].iter().enumerate() {
        let n = counts[s].max(1) as f64;
        let m: Vec<String> = sums[s].iter().map(|v| format!("{:.3}", v / n)).collect();
        println!(
            "mean {name} ({} phases, {} with a knee down): duration {} knee {} τ {} spring {} ankle {} z_min {}",
            counts[s], knee_down[s], m[0], m[1], m[2], m[3], m[4], m[5]
        );
    }
}
