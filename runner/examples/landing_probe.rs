//! When each swing ends against when its foot lands: per leg and swing, the toe's height as the CPG enters stance
//! (y ≤ 0), how long the foot then takes to touch down, the hip (papers' frame) at touchdown, the trunk's roll
//! on that leg's side, and whether the corrective stepping reflex held the leg (seed 001 §3.4.3: it answers a
//! landing posture reached without contact). Measured what E15's `why` says about tekken2-trot's late landings.
//!
//! `cargo run --release -p spinal-runner --example landing_probe -- SCENARIO [--seconds S] [--set KEY=VALUE]...
//!  [--list] [--trace LEG,T0,T1]`
//!
//! Prints the fall time (the run stops there), the roll from 1 s on (rms, peak, zero crossings per second), the swings,
//! the reflex's onsets and the stances it held, and the late landings grouped by their delay (under 50 ms,
//! 50–100 ms, over 100 ms) with the mean side-up roll at stance entry (+: the leg's side of the trunk raised) and
//! the mean hip at touchdown. `--list` adds one line per late landing and per reflex onset; `--trace LEG,T0,T1`
//! one line per control period of leg LEG (0–3: LF LH RF RH) between T0 and T1 s.

use spinal_msgs::{Leg, Reflex};
use spinal_runner::metrics::fallen;
use spinal_runner::metrics::pitch_roll;

mod probe_args;

/// A swing that ended with its foot in the air: when, the toe's height and the side-up roll then.
#[derive(Clone, Copy)]
struct StanceEntry {
    t: f64,
    toe_z: f64,
    hip: f64,
    knee: f64,
    side_up_roll: f64,
}

struct Late {
    delay: f64,
    toe_z: f64,
    side_up_roll: f64,
    touchdown_hip: f64,
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn main() {
    let args = probe_args::ProbeArgs::from_env();
    let scenario = args.scenario();
    let seconds: f64 = args.number("--seconds", scenario.duration);
    let list = args.flag("--list");
    let trace: Option<(usize, f64, f64)> = args.value("--trace").map(|v| {
        let f: Vec<f64> = v
            .split(',')
            .map(|x| {
                x.parse()
                    .unwrap_or_else(|_| probe_args::fail("--trace LEG,T0,T1"))
            })
            .collect();
        if f.len() != 3 {
            probe_args::fail("--trace LEG,T0,T1");
        }
        (f[0] as usize, f[1], f[2])
    });
    let mut lp = scenario.build().expect("build");
    let hip_offset = probe_args::hip_offset(&lp.controller);
    let steps = (seconds / lp.period).round() as usize;

    let mut was_swing = [false; 4];
    let mut was_contact = [true; 4];
    let mut was_held = [false; 4];
    let mut entry: [Option<StanceEntry>; 4] = [None; 4];
    let mut held_this_stance = [false; 4];
    let (mut swings, mut at_contact, mut onsets, mut held) =
        ([0usize; 4], [0usize; 4], [0usize; 4], [0usize; 4]);
    let mut lates: Vec<Late> = Vec::new();
    let mut fell = None;
    // Roll from 1 s until a fall: sum of squares, samples, peak, sign changes, span.
    let (mut roll_sq, mut roll_n, mut roll_peak, mut roll_crossings, mut roll_prev, mut roll_span) =
        (0.0, 0usize, 0.0f64, 0usize, 0.0f64, 0.0);
    for _ in 0..steps {
        let Some(p) = probe_args::step(&mut lp) else {
            break;
        };
        let t = p.truth.time;
        if fallen(&p.truth) {
            // What follows a fall is no gait: every figure stops here.
            fell = Some(t);
            break;
        }
        let (pitch, roll) = pitch_roll(p.truth.orientation);
        if t >= 1.0 {
            roll_sq += roll * roll;
            roll_n += 1;
            roll_peak = roll_peak.max(roll.abs());
            roll_crossings += (roll.signum() != roll_prev.signum()) as usize;
            roll_span = t - 1.0;
        }
        roll_prev = roll;
        if let Some((i, t0, t1)) = trace
            && (t0..=t1).contains(&t)
        {
            let l = &p.sensors.legs[i];
            let c = &p.commands.legs[i];
            println!(
                "{t:.3} y {:+.2} {:?} hip {:+.3} ({:+.2}) knee {:+.3} ({:+.2}) τ {:+.2} {:+.2} toe z {:.4} contact {} | trunk z {:.3} pitch {:+.3} roll {:+.3} | contacts {:?}",
                p.cpg.legs[i].y,
                c.state,
                l.hip_pitch.angle + hip_offset,
                l.hip_pitch.rate,
                l.knee.angle,
                l.knee.rate,
                c.hip_pitch,
                c.knee,
                p.truth.feet[i][2],
                l.foot_contact as u8,
                p.truth.position[2],
                pitch,
                roll,
                p.sensors
                    .legs
                    .iter()
                    .map(|l| l.foot_contact as u8)
                    .collect::<Vec<_>>()
            );
        }
        for leg in Leg::ALL {
            let i = leg.index();
            let l = &p.sensors.legs[i];
            let swing = p.cpg.legs[i].y > 0.0;
            let hip = l.hip_pitch.angle + hip_offset;
            let toe_z = p.truth.feet[i][2];
            if was_swing[i] && !swing {
                swings[i] += 1;
                held_this_stance[i] = false;
                if l.foot_contact {
                    at_contact[i] += 1;
                    entry[i] = None;
                } else {
                    // Roll is right side down +: the right legs' side is raised by −roll, the left legs' by +roll.
                    let side_up_roll = if leg.is_right() { -roll } else { roll };
                    entry[i] = Some(StanceEntry {
                        t,
                        toe_z,
                        hip,
                        knee: l.knee.angle,
                        side_up_roll,
                    });
                }
            }
            let holding = p.commands.events.legs[i].contains(Reflex::CorrectiveStepping);
            if holding && !was_held[i] {
                onsets[i] += 1;
                if !held_this_stance[i] {
                    held[i] += 1;
                    held_this_stance[i] = true;
                }
                if list {
                    println!(
                        "{t:.3} {leg:?} corrective stepping: hip {hip:+.3} knee {:+.3} toe z {toe_z:.4} pitch {pitch:+.3}",
                        l.knee.angle
                    );
                }
            }
            was_held[i] = holding;
            if l.foot_contact
                && !was_contact[i]
                && let Some(e) = entry[i].take()
            {
                if list {
                    println!(
                        "{:.3} {leg:?} late: stance entry toe z {:.4} hip {:+.3} knee {:+.3} side-up roll {:+.3}; touchdown after {:.3} s, hip {hip:+.3} knee {:+.3}",
                        e.t,
                        e.toe_z,
                        e.hip,
                        e.knee,
                        e.side_up_roll,
                        t - e.t,
                        l.knee.angle
                    );
                }
                lates.push(Late {
                    delay: t - e.t,
                    toe_z: e.toe_z,
                    side_up_roll: e.side_up_roll,
                    touchdown_hip: hip,
                });
            }
            was_swing[i] = swing;
            was_contact[i] = l.foot_contact;
        }
    }
    println!(
        "fell {}, x {:.3} m",
        fell.map_or("never".to_string(), |f| format!("at {f:.3} s")),
        lp.plant.ground_truth().position[0]
    );
    println!(
        "roll from 1 s: rms {:.3} rad, peak {:.3} rad, {:.2} zero crossings/s",
        (roll_sq / roll_n.max(1) as f64).sqrt(),
        roll_peak,
        roll_crossings as f64 / roll_span.max(1e-9)
    );
    println!(
        "swings {swings:?}, stance entered at contact {at_contact:?}; corrective stepping onsets {onsets:?}, stances held {} of {}",
        held.iter().sum::<usize>(),
        swings.iter().sum::<usize>()
    );
    let delays: Vec<f64> = lates.iter().map(|l| l.delay).collect();
    let heights: Vec<f64> = lates.iter().map(|l| l.toe_z).collect();
    println!(
        "late landings {}: delay mean {:.3} s (max {:.3}), toe height at stance entry mean {:.4} m (max {:.4})",
        lates.len(),
        mean(&delays),
        delays.iter().copied().fold(0.0, f64::max),
        mean(&heights),
        heights.iter().copied().fold(0.0, f64::max)
    );
    for (lo, hi) in [(0.0, 0.05), (0.05, 0.1), (0.1, f64::INFINITY)] {
        let group: Vec<&Late> = lates
            .iter()
            .filter(|l| l.delay >= lo && l.delay < hi)
            .collect();
        let roll: Vec<f64> = group.iter().map(|l| l.side_up_roll).collect();
        let hip: Vec<f64> = group.iter().map(|l| l.touchdown_hip).collect();
        println!(
            "  delay {lo}–{hi} s: {} landings, side-up roll at stance entry mean {:+.3} rad, hip at touchdown mean {:+.3}",
            group.len(),
            mean(&roll),
            mean(&hip)
        );
    }
}
