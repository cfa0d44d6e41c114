//! How the body couples Owaki's decoupled oscillators (seed 004: dφ_i/dt = ω − σ N_i cos φ_i): the only path from
//! one leg to another is through the loads N the feet read. From `--from` (default 1 s) to the end of a scenario:
//! - the load transfer: each leg's mean N on four feet, and its change when a neighbour's foot is up on three feet
//!   (the neighbour ipsilateral, contralateral or diagonal), fore and hind legs apart;
//! - the same by the lifted leg's phase: the mean N of each other leg by twelfths of LF's cycle (φ_LF / 2π);
//! - the phase-difference dynamics: for each pair, ψ = φ_j − φ_i and its rate dψ/dt = −σ (N_j cos φ_j − N_i cos φ_i)
//!   (ω cancels), averaged by twelfths of ψ, with the share of the time spent there. A zero of the mean rate with
//!   a falling slope is where the pair locks; the time shares show where it does.
//!
//! `cargo run --release -p spinal-runner --example phase_coupling -- SCENARIO [--from T] [--set KEY=VALUE]...`

use spinal_msgs::Leg;
use spinal_runner::run;
use std::f64::consts::TAU;

mod probe_args;

const BINS: usize = 12;

fn main() {
    let args = probe_args::ProbeArgs::from_env();
    let scenario = args.scenario();
    let from: f64 = args.number("--from", 1.0);
    let phase = probe_args::phase_oscillators(&scenario);
    let sigma = if phase.load_feedback {
        phase.sigma
    } else {
        0.0
    };
    // on four feet: per leg (sum of N, steps)
    let mut four = [(0.0, 0usize); 4];
    // on three feet with leg `l` up: per other leg j, (sum of N_j, steps)
    let mut three = [[(0.0, 0usize); 4]; 4];
    // by twelfths of φ_LF: per leg, (sum of N, steps)
    let mut by_lf = [[(0.0, 0usize); 4]; BINS];
    // per pair (i < j), by twelfths of ψ = φ_j − φ_i: (sum of dψ/dt, steps)
    let mut rate = [[[(0.0, 0usize); BINS]; 4]; 4];
    // per leg: the feedback term −σ N cos φ by twelfths of its own φ (sum, steps)
    let mut own = [[(0.0, 0usize); BINS]; 4];
    // at each of LF's swing onsets (φ_LF wrapping past 2π): the time and the other legs' phase lead over LF, cycles
    let mut strobe: Vec<(f64, [f64; 3])> = Vec::new();
    let mut last_lf = f64::NAN;
    let bin = |x: f64| ((x.rem_euclid(TAU) / TAU * BINS as f64) as usize).min(BINS - 1);
    let summary = run(&scenario, |p, _| {
        let phi = p.cpg.phase;
        if last_lf > 1.5 * std::f64::consts::PI && phi[0] < 0.5 * std::f64::consts::PI {
            // the others' lag behind LF, in cycles: the summary's "cycle after LF" for the oscillators
            let lag = |j: usize| ((phi[0] - phi[j]) / TAU).rem_euclid(1.0);
            strobe.push((p.sensors.time, [lag(1), lag(2), lag(3)]));
        }
        last_lf = phi[0];
        if p.sensors.time < from {
            return;
        }
        let n: [f64; 4] = std::array::from_fn(|i| p.sensors.legs[i].foot_load.max(0.0));
        let down: [bool; 4] = std::array::from_fn(|i| p.sensors.legs[i].foot_contact);
        let count = down.iter().filter(|d| **d).count();
        if count == 4 {
            for i in 0..4 {
                four[i].0 += n[i];
                four[i].1 += 1;
            }
        } else if count == 3 {
            let up = down.iter().position(|d| !d).unwrap();
            for j in 0..4 {
                three[up][j].0 += n[j];
                three[up][j].1 += 1;
            }
        }
        let b = bin(phi[0]);
        for j in 0..4 {
            by_lf[b][j].0 += n[j];
            by_lf[b][j].1 += 1;
        }
        let fb: [f64; 4] = std::array::from_fn(|i| -sigma * n[i] * phi[i].cos());
        for i in 0..4 {
            let o = &mut own[i][bin(phi[i])];
            o.0 += fb[i];
            o.1 += 1;
            for j in i + 1..4 {
                let r = &mut rate[i][j][bin(phi[j] - phi[i])];
                r.0 += fb[j] - fb[i];
                r.1 += 1;
            }
        }
    })
    .expect("the run");
    let name = |i: usize| format!("{:?}", Leg::ALL[i]);
    let mean = |s: (f64, usize)| if s.1 > 0 { s.0 / s.1 as f64 } else { f64::NAN };
    let m = &summary.metrics;
    println!(
        "{}: {:.1} s, fell {}, distance {:.2} m, feet's gait {:?}",
        scenario.name, summary.duration, m.fell, m.distance, m.gait
    );
    println!(
        "load transfer (N): on four feet, and with one foot up (the others' N, change from four feet)"
    );
    print!("  four feet   ");
    for f in four {
        print!(" {:>6.2}", mean(f));
    }
    println!("   (LF LH RF RH)");
    for (up, others) in three.iter().enumerate() {
        print!("  {} up ({:>5} steps)", name(up), others[0].1);
        for (j, &other) in others.iter().enumerate() {
            if j == up {
                print!("      –       ");
            } else {
                let v = mean(other);
                print!(" {:>5.2} ({:+5.2})", v, v - mean(four[j]));
            }
        }
        println!();
    }
    println!("mean N of each leg by twelfths of LF's cycle (φ_LF / 2π; LF swings in 0–0.5)");
    for (b, row) in by_lf.iter().enumerate() {
        print!("  {:.3}", (b as f64 + 0.5) / BINS as f64);
        for s in row {
            print!(" {:>6.2}", mean(*s));
        }
        println!("   ({:>5} steps)", row[0].1);
    }
    println!(
        "each leg's feedback −σ N cos φ (rad/s) by twelfths of its own cycle (ω = {:.2})",
        phase.omega
    );
    for (i, row) in own.iter().enumerate() {
        print!("  {}", name(i));
        for s in row {
            print!(" {:>6.2}", mean(*s));
        }
        println!();
    }
    println!(
        "phase-difference dynamics: mean dψ/dt (rad/s) and share of time by twelfths of ψ = φ_j − φ_i (cycles)"
    );
    print!("  pair     ");
    for b in 0..BINS {
        print!(" {:>6.3}", (b as f64 + 0.5) / BINS as f64);
    }
    println!();
    for (i, row) in rate.iter().enumerate() {
        for (j, pair) in row.iter().enumerate().skip(i + 1) {
            let total: usize = pair.iter().map(|s| s.1).sum();
            print!("  {}→{} rate", name(i), name(j));
            for &s in pair {
                print!(" {:>6.2}", mean(s));
            }
            println!();
            print!("  {}→{} time", name(i), name(j));
            for s in pair {
                print!(" {:>5.1}%", 100.0 * s.1 as f64 / total.max(1) as f64);
            }
            println!();
        }
    }
    println!(
        "at each LF swing onset: t, and LH, RF, RH's phase lag behind LF (cycles; L-S walk 0.75 0.50 0.25, walking trot 0.5 0.5 0)"
    );
    for (t, lag) in &strobe {
        println!("  {:>6.2} s  {:.2} {:.2} {:.2}", t, lag[0], lag[1], lag[2]);
    }
}
