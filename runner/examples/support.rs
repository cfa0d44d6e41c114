//! Which feet carry the body, from `--from` (default 1 s) to the end of a scenario: the share of time on 0–4 feet,
//! the two-foot supports by pair, and per leg the stance load (mean, std, peak, step-to-step rms) and how much of
//! the CPG's swing the foot spends on the ground. Also the two loads the load feedback has to tell apart: on three
//! feet, the load on the lifted foot's diagonal partner (the leg the feedback must hold down), and on four feet,
//! the least loaded foot's (the leg it must let go); each as N and as a share of the feet's total. And at each
//! oscillator's swing onset, which other foot is off the ground then (a walk lifts a leg from four feet). And where
//! the centre of mass lies on three feet: its distance from the line through the two feet beside the lifted one
//! (positive toward the diagonal partner, i.e. inside the triangle that loads the partner) against the partner
//! foot's own distance from that line (their ratio is the partner's static share of the weight), and its lateral
//! offset from the four feet's centroid (heading frame), signed away from the lifted foot's side. And the swing by
//! sixths of φ, fore and hind legs apart (on the ground, toe clearance, hip roll, the trunk roll and hip height under
//! the swing leg), and the gait of the oscillators' own stances (sin φ < 0) beside the feet's. And per leg the oscillator's phase at each
//! of the foot's touchdowns and lift-offs (the stances the summary counts, bounces under `MIN_SWING` merged), in
//! cycles (φ / 2π): App. B lowers the foot to the ground at φ = π (0.5) and lifts it at φ = 0 (0.0). Written
//! for issue 7's Owaki walk (seed 004: the load feedback is meant to keep the robot out of two-legged support).
//!
//! `cargo run --release -p spinal-runner --example support -- SCENARIO [--from T] [--set KEY=VALUE]...`

use spinal_msgs::Leg;
use spinal_plant::robot::ContactRole;
use spinal_runner::{metrics, metrics::cpg_stance, run};

mod probe_args;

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
    let args = probe_args::ProbeArgs::from_env();
    let scenario = args.scenario();
    let from: f64 = args.number("--from", 1.0);
    // App. B's swing: Y = A sin φ at the leg's reach, for the commanded hip roll beside the achieved one.
    let phase = probe_args::phase_oscillators(&scenario);
    let swing_roll = |phi: f64| (phase.swing_amplitude * phi.sin() / phase.leg_length).asin();
    let mut legs: [LegStats; 4] = Default::default();
    let mut feet_down = [0usize; 5];
    let mut pairs = std::collections::BTreeMap::<String, usize>::new();
    // (sum of N, sum of the share of the total load, steps)
    let mut partner = (0.0, 0.0, 0usize);
    let mut least = (0.0, 0.0, 0usize);
    // on three feet: (sum of the centre of mass's distance from the line, sum of the partner's, steps inside)
    let mut margin = (0.0, 0.0, 0usize);
    // lateral offset of the centre of mass from the feet's centroid: all steps (sum, sum of squares, min, max),
    // and on three feet signed away from the lifted foot's side (sum)
    let mut lateral = (0.0, 0.0, f64::INFINITY, f64::NEG_INFINITY, 0usize);
    let mut lateral_away = 0.0;
    let mut was_stance = [true; 4];
    // the swing by sixths of φ ∈ [0, π), fore legs and hind legs: (steps, on the ground, toe height above the
    // ground, outward hip roll, the trunk's (front segment's) roll toward the swing leg's side, hip height: the
    // toe's plus the leg's reach on a level trunk)
    let mut swing_bins = [[(0usize, 0usize, 0.0, 0.0, 0.0, 0.0); 6]; 2];
    // the oscillators' own stance (sin φ < 0), from the start: their gait, beside the feet's
    let mut cpg_samples: [Vec<(f64, bool)>; 4] = Default::default();
    // each leg's foot switch and oscillator phase, from the start: where in the cycle the feet land and lift
    let mut foot_samples: [Vec<(f64, bool)>; 4] = Default::default();
    let mut phase_samples: [Vec<f64>; 4] = Default::default();
    // swing onsets with all other feet down, or with the diagonal / contralateral / ipsilateral foot up
    let mut onsets = [0usize; 4];
    let summary = run(&scenario, |p, plant| {
        // Each leg's toe sphere: its radius (the toe centre's height less it is the clearance) and its distance
        // from the leg link's origin, the hip axes of Owaki's rigid leg.
        let toe = |leg: Leg| {
            let c = plant
                .robot()
                .contacts
                .iter()
                .find(|c| c.role == ContactRole::Foot && c.leg == Some(leg))
                .expect("a foot contact on every leg");
            (c.radius, c.position.norm())
        };
        let stance: [bool; 4] = std::array::from_fn(|i| cpg_stance(&p.cpg.legs[i], p.cpg.phase[i]));
        let onset = std::array::from_fn::<bool, 4, _>(|i| was_stance[i] && !stance[i]);
        was_stance = stance;
        for (samples, s) in cpg_samples.iter_mut().zip(stance) {
            samples.push((p.sensors.time, s));
        }
        for leg in Leg::ALL {
            let i = leg.index();
            foot_samples[i].push((p.sensors.time, p.sensors.leg(leg).foot_contact));
            phase_samples[i].push(p.cpg.phase[i]);
        }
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
        let lifted =
            (down.len() == 3).then(|| Leg::ALL.into_iter().find(|l| !down.contains(l)).unwrap());
        let q = p.truth.orientation;
        let yaw =
            (2.0 * (q[3] * q[2] + q[0] * q[1])).atan2(1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]));
        // about x, left side up +
        let trunk_roll =
            (2.0 * (q[3] * q[0] + q[1] * q[2])).atan2(1.0 - 2.0 * (q[0] * q[0] + q[1] * q[1]));
        if let Some(lifted) = lifted.filter(|_| total > 0.0) {
            let n = load(lifted.diagonal());
            partner = (partner.0 + n, partner.1 + n / total, partner.2 + 1);
            let xy = |l: Leg| {
                let f = p.truth.feet[l.index()];
                [f[0], f[1]]
            };
            let (a, b) = (xy(lifted.ipsilateral()), xy(lifted.contralateral()));
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len = dx.hypot(dy);
            let side = |q: [f64; 2]| (dx * (q[1] - a[1]) - dy * (q[0] - a[0])) / len;
            let h = side(xy(lifted.diagonal()));
            let c = p.truth.center_of_mass;
            let m = side([c[0], c[1]]) * h.signum();
            margin = (
                margin.0 + m,
                margin.1 + h.abs(),
                margin.2 + usize::from(m > 0.0),
            );
        }
        {
            let feet = p.truth.feet;
            let cx = feet.iter().map(|f| f[0]).sum::<f64>() / 4.0;
            let cy = feet.iter().map(|f| f[1]).sum::<f64>() / 4.0;
            let c = p.truth.center_of_mass;
            // left of the heading +
            let y = -(c[0] - cx) * yaw.sin() + (c[1] - cy) * yaw.cos();
            lateral = (
                lateral.0 + y,
                lateral.1 + y * y,
                lateral.2.min(y),
                lateral.3.max(y),
                lateral.4 + 1,
            );
            if let Some(lifted) = lifted {
                lateral_away += if lifted.is_right() { y } else { -y };
            }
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
        for leg in Leg::ALL {
            let phi = p.cpg.phase[leg.index()];
            if phi < std::f64::consts::PI {
                let b = &mut swing_bins[usize::from(!leg.is_fore())]
                    [((phi / std::f64::consts::PI * 6.0) as usize).min(5)];
                let l = p.sensors.leg(leg);
                let side = if leg.is_right() { -1.0 } else { 1.0 };
                b.0 += 1;
                b.1 += usize::from(l.foot_contact);
                let (radius, reach) = toe(leg);
                b.2 += p.truth.feet[leg.index()][2] - radius;
                b.3 += side * l.hip_roll.angle;
                // the trunk roll that drops this leg's hip
                b.4 += -side * trunk_roll;
                b.5 += p.truth.feet[leg.index()][2]
                    + reach * l.hip_roll.angle.cos() * l.hip_pitch.angle.cos();
            }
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
    let m = &summary.metrics;
    println!(
        "feet: stride variation {:.2}, gait {}, LH, RF, RH {:.2?} cycle after LF, duty {:.2?}, diagonality {:.0?} %, \
         settled at {:.1?} cycles, {:.2} m, fell {}",
        m.stride_variation.unwrap_or(f64::NAN),
        m.gait.name(),
        m.phases.unwrap_or_default(),
        m.mean_duty,
        m.diagonality,
        m.settle_cycles,
        m.distance,
        m.fell
    );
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
    let k = partner.2.max(1) as f64;
    let n = lateral.4.max(1) as f64;
    let lm = lateral.0 / n;
    println!(
        "on three feet, the centre of mass lies {:.1} mm inside the partner's triangle (partner foot {:.1} mm from \
         the line: static share {:.0} %; inside {:.0} % of the time); lateral offset from the feet's centroid \
         {:.1} ± {:.1} mm ({:.1} to {:.1}), on three feet {:.1} mm away from the lifted foot's side",
        1e3 * margin.0 / k,
        1e3 * margin.1 / k,
        100.0 * margin.0 / margin.1.max(1e-9),
        pct(margin.2, partner.2),
        1e3 * lm,
        1e3 * (lateral.1 / n - lm * lm).max(0.0).sqrt(),
        1e3 * lateral.2,
        1e3 * lateral.3,
        1e3 * lateral_away / k
    );
    println!(
        "swing onsets: {} with the other feet down, {} with the diagonal foot up, {} the contralateral, {} the ipsilateral",
        onsets[0], onsets[1], onsets[2], onsets[3]
    );
    println!(
        "swing by sixths of φ, fore legs | hind legs: on the ground %, toe height mm, hip roll outward rad (App. B's \
         target), trunk roll dropping the hip rad, hip height mm"
    );
    for (k, (fore, hind)) in swing_bins[0].iter().zip(&swing_bins[1]).enumerate() {
        let phi = (k as f64 + 0.5) / 6.0 * std::f64::consts::PI;
        let row = |b: &(usize, usize, f64, f64, f64, f64)| {
            let n = b.0.max(1) as f64;
            format!(
                "{:3.0} %, {:5.1} mm, {:.3} ({:.3}), {:6.3}, {:.1}",
                pct(b.1, b.0),
                1e3 * b.2 / n,
                b.3 / n,
                swing_roll(phi),
                b.4 / n,
                1e3 * b.5 / n
            )
        };
        println!("  φ {phi:.2}: {} | {}", row(fore), row(hind));
    }
    // The oscillators' gait, by the metrics the summary applies to the feet.
    let cpg = cpg_samples.each_ref().map(|s| metrics::stances(s));
    let periods: Vec<f64> = cpg
        .iter()
        .filter_map(|s| metrics::stride_period(s))
        .collect();
    if periods.len() == 4 {
        let t = periods.iter().sum::<f64>() / 4.0;
        let phases: Option<Vec<f64>> = (1..4)
            .map(|l| metrics::relative_phase(&cpg[0], &cpg[l]))
            .collect();
        let duty: Option<Vec<f64>> = cpg.iter().map(|s| metrics::duty_factor(s)).collect();
        let settle = metrics::settle_time(&metrics::phase_history(&cpg));
        println!(
            "oscillators: period {t:.2} s, stride variation {:.2}, LH, RF, RH {:.2?} cycle after LF, duty {:.2?}, \
             settled at {:?} cycles",
            metrics::stride_variation(&cpg).unwrap_or(f64::NAN),
            phases.unwrap_or_default(),
            duty.unwrap_or_default(),
            settle.map(|s| (s / t * 10.0).round() / 10.0)
        );
    }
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
    // φ at the foot's touchdowns and lift-offs, from `--from`. The samples are one per control period, so a time
    // is found by its index.
    let cycle = |phi: f64| phi / std::f64::consts::TAU;
    let at = |leg: usize, t: f64| {
        let k = foot_samples[leg].partition_point(|(s, _)| *s < t);
        phase_samples[leg][k.min(phase_samples[leg].len() - 1)]
    };
    // Circular mean, in cycles, and the share of the events in each twelfth of the cycle.
    let summarize = |phis: &[f64]| {
        let (s, c) = phis
            .iter()
            .fold((0.0, 0.0), |(s, c), p| (s + p.sin(), c + p.cos()));
        let n = phis.len().max(1) as f64;
        let resultant = (s * s + c * c).sqrt() / n;
        let mut bins = [0usize; 12];
        for p in phis {
            bins[((cycle(*p) * 12.0) as usize).min(11)] += 1;
        }
        (
            cycle(s.atan2(c).rem_euclid(std::f64::consts::TAU)),
            resultant,
            bins,
        )
    };
    println!(
        "oscillator phase (cycles) at the feet's touchdowns and lift-offs (App. B: down at 0.5, up at 0.0): circular mean, \
         resultant length, count by twelfths of the cycle from 0"
    );
    for leg in Leg::ALL {
        let i = leg.index();
        let feet: Vec<_> = metrics::stances(&foot_samples[i])
            .into_iter()
            .filter(|s| s.touchdown >= from)
            .collect();
        let down: Vec<f64> = feet.iter().map(|s| at(i, s.touchdown)).collect();
        let up: Vec<f64> = feet.iter().map(|s| at(i, s.liftoff)).collect();
        let cycles = cpg[i].iter().filter(|s| s.touchdown >= from).count();
        let (dm, dr, db) = summarize(&down);
        let (um, ur, ub) = summarize(&up);
        // The touchdowns inside the oscillator's swing (φ < π): which other feet carry the body then.
        // With the diagonal foot up the body stands on the other diagonal pair alone; how long it had stood there
        // before this foot caught it (since the later of this foot's and its diagonal's lift-offs).
        let mut early = [0usize; 4];
        let mut on_diagonal = (0.0, 0usize);
        for s in &feet {
            let k = foot_samples[i].partition_point(|(t, _)| *t < s.touchdown);
            if at(i, s.touchdown) < std::f64::consts::PI {
                let up =
                    |l: Leg| !foot_samples[l.index()][k.min(foot_samples[l.index()].len() - 1)].1;
                let kind = [leg.diagonal(), leg.contralateral(), leg.ipsilateral()]
                    .into_iter()
                    .position(up);
                early[kind.map_or(0, |k| k + 1)] += 1;
                if kind == Some(0) {
                    let last_up = |l: Leg| {
                        let f = &foot_samples[l.index()][..k.min(foot_samples[l.index()].len())];
                        f.iter().rposition(|(_, c)| *c).map_or(0.0, |j| f[j].0)
                    };
                    let since = s.touchdown - last_up(leg).max(last_up(leg.diagonal()));
                    on_diagonal = (on_diagonal.0 + since, on_diagonal.1 + 1);
                }
            }
        }
        println!(
            "  {leg:?}: {} stances of the foot in {cycles} of the oscillator; touchdown {dm:.2} (R {dr:.2}) {db:?}; \
             lift-off {um:.2} (R {ur:.2}) {ub:?}; touchdowns in the swing: {} on the other three feet, {} with the \
             diagonal foot up (on the other diagonal for {:.3} s, mean), {} the contralateral, {} the ipsilateral",
            feet.len(),
            early[0],
            early[1],
            on_diagonal.0 / on_diagonal.1.max(1) as f64,
            early[2],
            early[3]
        );
    }
}
