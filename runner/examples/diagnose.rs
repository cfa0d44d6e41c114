//! Prints the first second of the default scenario (or `--scenario FILE`), every `--every` periods: trunk height,
//! pitch/roll, per-leg hip/knee angles, commanded torques, spring–damper state, CPG y and foot contact.
//!
//! `cargo run --release -p spinal-runner --example diagnose -- [--scenario FILE] [--seconds S] [--every N]
//!  [--params CONTROLLER.toml] [--set KEY=VALUE]... [--dump-params] [--quiet] [--forces] [--steps] [--kick VX]
//!  [--strides START..END]...`
//!
//! `--params` replaces the preset's controller by one loaded from a TOML table (start from `--dump-params`);
//! `--quiet` prints only the closing summary (fall time, distance, duty factors) and posture line (per leg, the
//! share of the time the hip torque is at its limit and the hip's range).
//!
//! `--strides START..END` (repeatable) adds, per window, what the speed is made of (speed = stride × frequency):
//! per leg the cycle, stance and duty, the hip (in the papers' frame) at touchdown and at lift-off and the stance
//! sweep between them, the swing's time in A, B and in C before touchdown with its forward-most hip, and how far
//! the toe slid per stance. Stances are the footfall figures' (`metrics::stances`: bounces under 50 ms merged).

use spinal_msgs::{Leg, SpringDamperState};
use spinal_runner::Scenario;
use spinal_runner::metrics::fallen;
use spinal_runner::metrics::pitch_roll;

mod probe_args;

fn main() {
    let args = probe_args::ProbeArgs::from_env();
    let scenario = match args.value("--scenario") {
        Some(path) => Scenario::load(std::path::Path::new(&path)).expect("scenario"),
        None => Scenario::default_scenario(),
    };
    let seconds: f64 = args.number("--seconds", 1.0);
    let every: usize = args.number("--every", 20);
    let mut lp = scenario.build().expect("build");
    if args.flag("--dump-params") {
        print!("{}", lp.controller.params().to_toml());
        return;
    }
    if let Some(path) = args.value("--params") {
        let text = std::fs::read_to_string(path).expect("params file");
        lp.controller = spinal_controller::Controller::from_toml(&text).expect("params");
    }
    // `--set KEY=VALUE` (repeatable): one controller parameter by its dotted key, as `--dump-params` names it
    // (`spinal_runner::overrides`, the same as `spinal run --set`). Applied after `--params`.
    let sets = args.sets();
    if !sets.is_empty() {
        let params = spinal_runner::overrides::apply(lp.controller.params(), &sets)
            .unwrap_or_else(|e| panic!("--set {e}"));
        lp.controller = spinal_controller::Controller::new(params).expect("--set: parameters");
    }
    let quiet = args.flag("--quiet");
    // `--forces`: a second line per print with the toe ground forces, slip and the trunk's velocity.
    let forces = args.flag("--forces");
    // `--steps`: one line per touchdown and lift-off (with --quiet, nothing else but the summary).
    let steps_log = args.flag("--steps");
    let mut last_contact = [true; 4];
    // `--settle S`: hold the standing pose with a stiff PD (10 N m/rad) for S seconds before the controller
    // starts, to separate the start from the gait.
    let settle: f64 = args.number("--settle", 0.0);
    let stand = [-0.342461421765, 0.61];
    while lp.plant.time() < settle - 1e-9 {
        let s = lp.plant.sensors();
        let mut c = spinal_msgs::Commands::default();
        let pd = |target, stiffness, damping| spinal_msgs::ServoLaw {
            target,
            stiffness,
            damping,
            ..spinal_msgs::ServoLaw::open_loop(0.0)
        };
        for (i, l) in s.legs.iter().enumerate() {
            use spinal_msgs::LegJoint::{HipPitch, HipYaw, Knee};
            c.legs[i].set(HipPitch, pd(stand[0], 10.0, 0.1), &l.hip_pitch);
            c.legs[i].set(Knee, pd(stand[1], 10.0, 0.1), &l.knee);
            c.legs[i].set(HipYaw, pd(0.0, 5.0, 0.05), &l.hip_yaw);
        }
        lp.plant.hold_commands(&c).unwrap();
        lp.plant.advance(lp.period).unwrap();
    }
    // `--kick VX`: start with the trunk moving forward at VX m/s (a test of whether a gait exists once moving).
    if let Some(vx) = args.value("--kick") {
        let mut snap = lp.plant.snapshot();
        snap.state.twist[3] = vx.parse().unwrap();
        lp.plant.restore(snap).unwrap();
    }
    let start = lp.plant.ground_truth().position;
    let mut contact = [0usize; 4];
    let mut done = 0usize;
    // Per leg: control periods with the hip command at its torque limit, and the hip's encoder range (posture checks).
    let hip_limit = lp
        .controller
        .params()
        .reflex
        .as_ref()
        .map_or(f64::INFINITY, |r| r.torque_limits.hip_pitch);
    let mut saturated = [0usize; 4];
    let mut hip_range = [(f64::INFINITY, f64::NEG_INFINITY); 4];
    // The standing pose puts every toe straight under its hip axis (plant/robots/generate.py), so the toes' first
    // positions in the trunk frame are the hip axes' fore-aft offsets, for any robot.
    let mut hip_ahead: [Option<f64>; 4] = [None; 4];
    let steps = (seconds / lp.period).round() as usize;
    println!(
        "t      z      pitch  roll  | per leg (LF LH RF RH): st y   hip   knee  τhip  τknee  c (Owaki: y = φ, knee = hip roll)"
    );
    let st = |s: SpringDamperState| match s {
        SpringDamperState::A => 'A',
        SpringDamperState::B => 'B',
        SpringDamperState::C => 'C',
    };
    let windows = args.windows("--strides");
    let hip_offset = probe_args::hip_offset(&lp.controller);
    let mut log = StrideLog {
        samples: Vec::new(),
        d_gain: lp
            .controller
            .params()
            .reflex
            .as_ref()
            .and_then(|r| r.spring_damper.as_ref())
            .map_or(0.0, |sd| sd.d_gain),
    };
    let mut fell = None;
    for k in 0..steps {
        let Some(p) = probe_args::step(&mut lp) else {
            break;
        };
        if fell.is_none() && fallen(&p.truth) {
            fell = Some(p.truth.time);
            if !quiet {
                println!("--- fallen at {:.3} s", p.truth.time);
            }
        }
        done += 1;
        if !windows.is_empty() {
            log.record(&p, hip_offset);
        }
        if k == 0 {
            hip_ahead = std::array::from_fn(|i| toe_ahead_of_trunk(&p.truth, i));
        }
        for (i, l) in p.sensors.legs.iter().enumerate() {
            contact[i] += l.foot_contact as usize;
            saturated[i] += (p.commands.legs[i].hip_pitch.abs() >= hip_limit - 1e-9) as usize;
            hip_range[i].0 = hip_range[i].0.min(l.hip_pitch.angle);
            hip_range[i].1 = hip_range[i].1.max(l.hip_pitch.angle);
            if steps_log && l.foot_contact != last_contact[i] {
                // Touchdown (TD) or lift-off (LO): encoder hip and knee, toe ahead of the hip axis (trunk frame,
                // m), trunk height and forward speed.
                let leg = Leg::ALL[i];
                let (pitch, _) = pitch_roll(p.truth.orientation);
                let ahead = toe_ahead_of_trunk(&p.truth, i)
                    .zip(hip_ahead[i])
                    .map_or(f64::NAN, |(toe, hip)| toe - hip);
                println!(
                    "{:.3} {:?} {} hip {:+.2} knee {:+.2} toe-ahead {:+.3} z {:.3} vx {:+.2} pitch {:+.2}",
                    p.truth.time,
                    leg,
                    if l.foot_contact { "TD" } else { "LO" },
                    l.hip_pitch.angle,
                    l.knee.angle,
                    ahead,
                    p.truth.position[2],
                    p.truth.linear_velocity[0],
                    pitch
                );
            }
            last_contact[i] = l.foot_contact;
        }
        if quiet || k % every != 0 {
            continue;
        }
        let (pitch, roll) = pitch_roll(p.truth.orientation);
        let cpg = lp.controller.cpg_state();
        let mut line = format!(
            "{:.3} {:.3} {:+.3} {:+.3} |",
            p.truth.time, p.truth.position[2], pitch, roll
        );
        // Owaki's legs have no knee and no y: its columns show the phase φ, the hip roll and its torque instead.
        let owaki = lp.controller.params().phase.is_some();
        for leg in Leg::ALL {
            let s = p.sensors.leg(leg);
            let c = p.commands.leg(leg);
            let (y, knee, tau_knee) = if owaki {
                (cpg.phase[leg.index()], s.hip_roll.angle, c.hip_roll)
            } else {
                (cpg.legs[leg.index()].y, s.knee.angle, c.knee)
            };
            line += &format!(
                " {} {:+.2} {:+.2} {:+.2} {:+.2} {:+.2} {}|",
                st(c.state),
                y,
                s.hip_pitch.angle,
                knee,
                c.hip_pitch,
                tau_knee,
                if s.foot_contact { '*' } else { ' ' },
            );
        }
        line += &format!(" x {:+.3}", p.truth.position[0]);
        // The cerebellar factor on τ and τ' (seed 002 §4.3.2), and each leg's last stance–contact lag (s).
        if lp
            .controller
            .params()
            .cpg
            .as_ref()
            .is_some_and(|c| c.responses.cerebellar_tau.enabled)
        {
            let cb = &lp.controller.state().cerebellum;
            line += &format!(
                " cb {:.3} lag {}",
                cb.factor,
                cb.last_lag
                    .map(|l| l.map_or("-".into(), |l| format!("{l:+.3}")))
                    .join(" ")
            );
        }
        // The controller's own WSM and the margin that sets τ = 0.12·WSM (its filter's output), with a body schema.
        if let Some(wsm) = lp.controller.wsm() {
            let margin = lp.controller.state().wsm_tau.margin.unwrap_or(f64::NAN);
            line += &format!(" wsm {wsm:.3} τ-margin {margin:.3}");
        }
        println!("{line}");
        if forces {
            // Per toe: ground force (x, z) in N and S if slipping; trunk forward velocity and pitch rate.
            let mut f = format!(
                "      vx {:+.2} wy {:+.2} |",
                p.truth.linear_velocity[0], p.truth.angular_velocity[1]
            );
            for leg in Leg::ALL.map(Leg::prefix) {
                let name = format!("{leg}_toe");
                if let Some(c) = p.truth.contacts.iter().find(|c| c.name == name) {
                    f += &format!(
                        " {leg} {:+5.1} {:5.1}{} x{:+.3}|",
                        c.force[0],
                        c.force[2],
                        if c.slipping { 'S' } else { ' ' },
                        c.point[0] - p.truth.position[0]
                    );
                }
            }
            println!("{f}");
        }
    }
    let end = lp.plant.ground_truth().position;
    let t = lp.plant.time();
    println!(
        "summary: {:.2} s, distance {:+.3} m, speed {:+.3} m/s, drift {:+.3} m, fell at {}, duty {:?}",
        t,
        end[0] - start[0],
        (end[0] - start[0]) / t,
        end[1] - start[1],
        fell.map_or("never".to_string(), |f| format!("{f:.3} s")),
        contact.map(|c| (c as f64 / done.max(1) as f64 * 100.0).round() / 100.0)
    );
    println!(
        "posture: hip torque at its limit {:?} of the time, hip range {:?} rad",
        saturated.map(|c| (c as f64 / done.max(1) as f64 * 100.0).round() / 100.0),
        hip_range.map(|(lo, hi)| ((lo * 100.0).round() / 100.0, (hi * 100.0).round() / 100.0))
    );
    for &(a, b) in &windows {
        log.print(a, b);
    }
}

/// One control period of what `--strides` reads: the trunk's forward position, and per leg the foot switch, the
/// spring–damper state, the hip in the papers' frame and the toe's world x.
struct StrideSample {
    t: f64,
    x: f64,
    contact: [bool; 4],
    state: [SpringDamperState; 4],
    hip: [f64; 4],
    hip_rate: [f64; 4],
    hip_torque: [f64; 4],
    toe_x: [f64; 4],
}

struct StrideLog {
    samples: Vec<StrideSample>,
    /// The spring–damper's D-gain, to show how much of the stance hip torque is its damping.
    d_gain: f64,
}

impl StrideLog {
    fn record(&mut self, p: &spinal_runner::Period, hip_offset: f64) {
        let toe_x = |i: usize| {
            let name = format!("{}_toe", Leg::ALL[i].prefix());
            p.truth
                .contacts
                .iter()
                .find(|c| c.name == name)
                .map_or(f64::NAN, |c| c.point[0])
        };
        self.samples.push(StrideSample {
            t: p.truth.time,
            x: p.truth.position[0],
            contact: std::array::from_fn(|i| p.sensors.legs[i].foot_contact),
            state: std::array::from_fn(|i| p.commands.legs[i].state),
            hip: std::array::from_fn(|i| p.sensors.legs[i].hip_pitch.angle + hip_offset),
            hip_rate: std::array::from_fn(|i| p.sensors.legs[i].hip_pitch.rate),
            hip_torque: std::array::from_fn(|i| p.commands.legs[i].hip_pitch),
            toe_x: std::array::from_fn(toe_x),
        });
    }

    /// The sample at time t (the log holds one per control period).
    fn at(&self, t: f64) -> &StrideSample {
        let i = self.samples.partition_point(|s| s.t < t - 1e-9);
        &self.samples[i.min(self.samples.len() - 1)]
    }

    fn print(&self, a: f64, b: f64) {
        let inside: Vec<&StrideSample> = self
            .samples
            .iter()
            .filter(|s| s.t >= a && s.t <= b)
            .collect();
        let (Some(first), Some(last)) = (inside.first(), inside.last()) else {
            println!("strides {a}..{b} s: no samples");
            return;
        };
        let speed = (last.x - first.x) / (last.t - first.t);
        let period = self.samples.get(1).map_or(0.0, |s| s.t) - self.samples[0].t;
        println!("strides {a}..{b} s: speed {speed:.3} m/s; hip in the papers' frame, rad");
        let mean = |v: &[f64]| {
            if v.is_empty() {
                f64::NAN
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        };
        for leg in Leg::ALL {
            let i = leg.index();
            let samples: Vec<(f64, bool)> =
                self.samples.iter().map(|s| (s.t, s.contact[i])).collect();
            let stances: Vec<_> = spinal_runner::metrics::stances(&samples)
                .into_iter()
                .filter(|s| s.touchdown >= a && s.liftoff <= b)
                .collect();
            let cycle: Vec<f64> = stances
                .windows(2)
                .map(|w| w[1].touchdown - w[0].touchdown)
                .collect();
            let stance: Vec<f64> = stances.iter().map(|s| s.liftoff - s.touchdown).collect();
            let hip_td: Vec<f64> = stances
                .iter()
                .map(|s| self.at(s.touchdown).hip[i])
                .collect();
            let hip_lo: Vec<f64> = stances.iter().map(|s| self.at(s.liftoff).hip[i]).collect();
            // The toe's world x while it is down: a planted toe keeps it (the last sample before lift-off).
            let slip: Vec<f64> = stances
                .iter()
                .map(|s| self.at(s.liftoff - period).toe_x[i] - self.at(s.touchdown).toe_x[i])
                .collect();
            // The swings between consecutive stances: time per state and the forward-most hip.
            let (mut in_a, mut in_b, mut in_c, mut reach) = (vec![], vec![], vec![], vec![]);
            for w in stances.windows(2) {
                let swing: Vec<&StrideSample> = self
                    .samples
                    .iter()
                    .filter(|s| s.t >= w[0].liftoff && s.t < w[1].touchdown)
                    .collect();
                let dt = |st: SpringDamperState| {
                    swing.iter().filter(|s| s.state[i] == st).count() as f64 * period
                };
                in_a.push(dt(SpringDamperState::A));
                in_b.push(dt(SpringDamperState::B));
                in_c.push(dt(SpringDamperState::C));
                reach.push(
                    swing
                        .iter()
                        .map(|s| s.hip[i])
                        .fold(f64::NEG_INFINITY, f64::max),
                );
            }
            let sweep: Vec<f64> = hip_td.iter().zip(&hip_lo).map(|(d, o)| d - o).collect();
            // The stance hip torque (state C, foot down) and its damping part −D·θ̇: a planted leg's hip turns
            // backward as the trunk moves on, so the damping brakes the push.
            let pushing: Vec<&&StrideSample> = inside
                .iter()
                .filter(|s| s.contact[i] && s.state[i] == SpringDamperState::C)
                .collect();
            let torque: Vec<f64> = pushing.iter().map(|s| s.hip_torque[i]).collect();
            let damping: Vec<f64> = pushing
                .iter()
                .map(|s| -self.d_gain * s.hip_rate[i])
                .collect();
            println!(
                "  {leg:?}: {} stances, cycle {:.3} s, stance {:.3} s, duty {:.2}; hip at touchdown {:+.3}, at lift-off \
                 {:+.3}, stance sweep {:.3}; swing A {:.3} B {:.3} C before touchdown {:.3} s, forward-most hip \
                 {:+.3}; toe slid {:+.4} m per stance; stance hip torque {:+.3} N m, of it damping {:+.3}; stride \
                 (speed × cycle) {:.3} m",
                stances.len(),
                mean(&cycle),
                mean(&stance),
                mean(&stance) / mean(&cycle),
                mean(&hip_td),
                mean(&hip_lo),
                mean(&sweep),
                mean(&in_a),
                mean(&in_b),
                mean(&in_c),
                mean(&reach),
                mean(&slip),
                mean(&torque),
                mean(&damping),
                speed * mean(&cycle),
            );
        }
    }
}

/// How far leg `i`'s toe is ahead of the trunk origin along the trunk's axis, m.
fn toe_ahead_of_trunk(truth: &spinal_plant::GroundTruth, i: usize) -> Option<f64> {
    let name = format!("{}_toe", Leg::ALL[i].prefix());
    let toe = truth.contacts.iter().find(|c| c.name == name)?;
    let (pitch, _) = pitch_roll(truth.orientation);
    let dx = toe.point[0] - truth.position[0];
    let dz = toe.point[2] - truth.position[2];
    Some(dx * pitch.cos() + dz * pitch.sin())
}
