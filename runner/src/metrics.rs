//! Locomotion metrics (DESIGN.md §7), one home for all of them: gait events from the foot switches, duty factors,
//! stride period, phases relative to LF, Hildebrand's diagonality and a gait label; speed and heading drift; the
//! wide stability margin; stance slip; cost of transport; falls; and the figures the paper experiments compare
//! (`runner/src/experiments.rs`): body heave, the lag between CPG stance and foot contact, the CPG's own period,
//! flight time, stride-to-stride variation and the time a gait takes to settle.
//!
//! [`FIGURES`] names every figure of [`RunMetrics`] once, for criteria written in files.
//!
//! The gait functions work on plain contact sequences, so they are tested on synthetic patterns with known
//! answers; [`MetricsAccumulator`] feeds them from a run.

use serde::Serialize;
use spinal_msgs::{Leg, LegJoint};
use spinal_plant::{Plant, terrain::Terrain};

use crate::Period;

/// One foot's stance: touchdown and lift-off times, s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Stance {
    pub touchdown: f64,
    pub liftoff: f64,
}

/// A foot that leaves the ground for less than this has bounced, not stepped: a light foot landing on stiff
/// ground, or rolling over its toe, opens its switch for a while. On the default course Tekken2's fore feet open
/// for 9–40 ms inside their stances, while the shortest real swing of any gait here lasts over 0.1 s (a 0.27 s
/// bound stride or a 0.25 s Patrush trot cycle at duty ≤ 0.6); 50 ms lies in that gap.
pub const MIN_SWING: f64 = 0.05;

/// All four feet off the ground for less than this is not a flight phase but the same bounce seen on every foot
/// at once; a real flight (a pronk's 0.24 s, a bound's ≈ 0.06 s) is longer.
pub const MIN_FLIGHT: f64 = 0.02;

/// Complete stances (touchdown and lift-off both seen) of one foot, from (time, contact) samples; openings
/// shorter than [`MIN_SWING`] are bounces inside one stance.
pub fn stances(samples: &[(f64, bool)]) -> Vec<Stance> {
    let mut out: Vec<Stance> = Vec::new();
    let mut down: Option<f64> = None;
    for w in samples.windows(2) {
        let ((_, was), (t, is)) = (w[0], w[1]);
        match (was, is) {
            (false, true) => {
                down = match out.last() {
                    // A bounce: the previous stance goes on.
                    Some(last) if t - last.liftoff < MIN_SWING => out.pop().map(|s| s.touchdown),
                    _ => Some(t),
                }
            }
            (true, false) => {
                if let Some(td) = down.take() {
                    out.push(Stance {
                        touchdown: td,
                        liftoff: t,
                    });
                }
            }
            _ => {}
        }
    }
    out
}

/// Mean touchdown-to-touchdown interval, s.
pub fn stride_period(stances: &[Stance]) -> Option<f64> {
    (stances.len() >= 2).then(|| {
        (stances[stances.len() - 1].touchdown - stances[0].touchdown) / (stances.len() - 1) as f64
    })
}

/// Share of each stride spent in stance, over the complete strides.
pub fn duty_factor(stances: &[Stance]) -> Option<f64> {
    if stances.len() < 2 {
        return None;
    }
    let strides = &stances[..stances.len() - 1];
    let stance: f64 = strides.iter().map(|s| s.liftoff - s.touchdown).sum();
    Some(stance / (stances[stances.len() - 1].touchdown - stances[0].touchdown))
}

/// When, as a share of `reference`'s stride, `other` touches down after `reference` (in [0, 1)): the CPG analysis's
/// relative phase over the touchdowns, a circular mean over every stride of `reference`, each by its own length.
pub fn relative_phase(reference: &[Stance], other: &[Stance]) -> Option<f64> {
    footfall_lock(reference, other).map(|lock| lock.phase)
}

/// The relative phase of [`relative_phase`] with its coherence (the mean resultant length over the strides).
pub fn footfall_lock(reference: &[Stance], other: &[Stance]) -> Option<CircularMean> {
    analysis::phase_lock(&touchdowns(reference), &touchdowns(other))
}

fn touchdowns(stances: &[Stance]) -> Vec<f64> {
    stances.iter().map(|s| s.touchdown).collect()
}

/// Per stride of LF (its touchdown time), when LH, RF and RH land in it, shares of that stride: the gait as it
/// goes. Strides in which a leg does not land are left out, and so is LF's last touchdown, which ends no stride.
pub fn phase_history(stances: &[Vec<Stance>; 4]) -> Vec<(f64, [f64; 3])> {
    let touchdowns = stances.each_ref().map(|s| touchdowns(s));
    touchdowns[0]
        .windows(2)
        .filter_map(|stride| {
            let p = |l: usize| analysis::phase_in_cycle(stride[0], stride[1], &touchdowns[l]);
            Some((stride[0], [p(1)?, p(2)?, p(3)?]))
        })
        .collect()
}

/// The tilt from upright past which a trunk has fallen, degrees: beyond it no gait here recovers, and a robot on its
/// side (90°) reads as fallen whatever its height.
pub const FALL_TILT_DEG: f64 = 60.0;

/// The trunk touches the ground, or tips past [`FALL_TILT_DEG`] in roll or pitch.
pub fn fallen(truth: &spinal_plant::GroundTruth) -> bool {
    let [x, y, _, _] = truth.orientation;
    // The vertical component of the trunk's z axis: the cosine of its tilt from upright.
    let up = 1.0 - 2.0 * (x * x + y * y);
    truth.body_touches_ground || up < FALL_TILT_DEG.to_radians().cos()
}

/// How far a leg's phase may stray from a pattern and still be in it, cycles: a stride's from the settled gait's,
/// and the feet's from a named gait's (`gait_label`), so a gait settles and has its name by one measure.
pub const PHASE_TOLERANCE: f64 = 0.1;

/// When the gait settled: the LF touchdown from which every later stride's phases stay within
/// [`PHASE_TOLERANCE`] of the final gait's (the circular mean of the last three strides). `None` with
/// fewer than four strides, or when even the last strides disagree (no steady gait).
pub fn settle_time(history: &[(f64, [f64; 3])]) -> Option<f64> {
    if history.len() < 4 {
        return None;
    }
    let last = &history[history.len() - 3..];
    let fin: Vec<f64> = (0..3)
        .map(|l| circular_mean(last.iter().map(|(_, p)| p[l])))
        .collect::<Option<_>>()?;
    let in_gait = |p: &[f64; 3]| (0..3).all(|l| phase_distance(p[l], fin[l]) <= PHASE_TOLERANCE);
    // The settled stretch is the longest tail of strides all in the final gait.
    let first = history
        .iter()
        .rposition(|(_, p)| !in_gait(p))
        .map_or(0, |i| i + 1);
    (first < history.len() - 2).then(|| history[first].0)
}

/// The stride-to-stride variation: the coefficient of variation of every leg's touchdown-to-touchdown intervals,
/// pooled (0 for a perfectly regular gait). `None` with fewer than two intervals.
pub fn stride_variation(stances: &[Vec<Stance>; 4]) -> Option<f64> {
    let intervals: Vec<f64> = stances
        .iter()
        .flat_map(|s| s.windows(2).map(|w| w[1].touchdown - w[0].touchdown))
        .collect();
    if intervals.len() < 2 {
        return None;
    }
    let n = intervals.len() as f64;
    let mean = intervals.iter().sum::<f64>() / n;
    let var = intervals.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / n;
    Some(var.sqrt() / mean)
}

/// The lag between the CPG's stance and the foot's (seed 002 §4.3.2): for each stance onset of the CPG, the
/// distance in time to the nearest foot touchdown within half a `period` of it, averaged, s. `None` when no
/// onset has a touchdown near it.
pub fn stance_lag(cpg: &[Stance], foot: &[Stance], period: f64) -> Option<f64> {
    let lags: Vec<f64> = cpg
        .iter()
        .filter_map(|c| {
            foot.iter()
                .map(|f| (f.touchdown - c.touchdown).abs())
                .filter(|d| *d <= period / 2.0)
                .min_by(f64::total_cmp)
        })
        .collect();
    (!lags.is_empty()).then(|| lags.iter().sum::<f64>() / lags.len() as f64)
}

/// The mean length of the flights (all four feet off the ground for at least [`MIN_FLIGHT`]) in contact samples
/// taken at the same instants for every leg, s; `None` without a flight.
pub fn flight_time(contacts: &[Vec<(f64, bool)>; 4]) -> Option<f64> {
    let n = contacts.iter().map(Vec::len).min().unwrap_or(0);
    let mut flights = Vec::new();
    let mut took_off: Option<f64> = None;
    for k in 0..n {
        let t = contacts[0][k].0;
        let airborne = contacts.iter().all(|c| !c[k].1);
        match (airborne, took_off) {
            (true, None) => took_off = Some(t),
            (false, Some(t0)) => {
                if t - t0 >= MIN_FLIGHT {
                    flights.push(t - t0);
                }
                took_off = None;
            }
            _ => {}
        }
    }
    (!flights.is_empty()).then(|| flights.iter().sum::<f64>() / flights.len() as f64)
}

/// The CPG's stance of one leg: the extensor active (y < 0) in a Matsuoka network, sin φ < 0 in Owaki's phase
/// oscillators (seed 004 B1–B3). Each model leaves the other's signal at zero, so one test serves both.
pub fn cpg_stance(oscillator: &spinal_msgs::OscillatorState, phase: f64) -> bool {
    oscillator.y < 0.0 || phase.sin() < 0.0
}

/// The CPG's flexor phase of one leg, where seed 001 §3.4.1 reads a stumble: the flexor active (y > 0), or sin φ > 0
/// in Owaki's oscillators. Narrower than "not [`cpg_stance`]": a Matsuoka oscillator with both neurons silent
/// (y = 0) is in neither.
pub fn cpg_flexor_phase(oscillator: &spinal_msgs::OscillatorState, phase: f64) -> bool {
    oscillator.y > 0.0 || phase.sin() > 0.0
}

/// Hildebrand's diagonality, %, from the phase of LH after LF (cycles): how far into the stride the left fore foot
/// lands after the left hind foot. 0 pace, 25 lateral-sequence walk, 50 trot, 75 diagonal-sequence walk.
pub fn diagonality(lh_after_lf: f64) -> f64 {
    100.0 * (1.0 - lh_after_lf).rem_euclid(1.0)
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Gait {
    /// Lateral-sequence walk.
    WalkLs,
    /// Diagonal-sequence walk.
    WalkDs,
    Trot,
    Pace,
    Bound,
    Pronk,
    Gallop,
    /// No regular pattern.
    Free,
    /// Not enough strides to tell.
    #[default]
    Unknown,
}

impl Gait {
    pub const ALL: [Gait; 9] = [
        Gait::WalkLs,
        Gait::WalkDs,
        Gait::Trot,
        Gait::Pace,
        Gait::Bound,
        Gait::Pronk,
        Gait::Gallop,
        Gait::Free,
        Gait::Unknown,
    ];

    /// The label as summaries and criteria write it (`walk_ls`, `trot`, …).
    pub fn name(self) -> &'static str {
        match self {
            Gait::WalkLs => "walk_ls",
            Gait::WalkDs => "walk_ds",
            Gait::Trot => "trot",
            Gait::Pace => "pace",
            Gait::Bound => "bound",
            Gait::Pronk => "pronk",
            Gait::Gallop => "gallop",
            Gait::Free => "free",
            Gait::Unknown => "unknown",
        }
    }
}

/// The least coherence of the footfall phases that a named gait needs: that of phases scattered normally by
/// [`PHASE_TOLERANCE`] from stride to stride, exp(−2π²·0.1²) ≈ 0.82. Below it a leg strays from its mean phase by
/// more than the tolerance in a third of the strides, and the mean phase names no gait.
pub fn min_phase_coherence() -> f64 {
    (-2.0 * std::f64::consts::PI.powi(2) * PHASE_TOLERANCE.powi(2)).exp()
}

/// The gait of phases (LH, RF, RH relative to LF, cycles), how coherently the strides keep them (the least of the
/// three legs' mean resultant lengths) and the mean duty factor. Phases kept less coherently than
/// [`min_phase_coherence`] are a free gait, whatever their means.
pub fn gait_label(phases: Option<[f64; 3]>, coherence: Option<f64>, duty: Option<f64>) -> Gait {
    let (Some([lh, rf, rh]), Some(coherence), Some(duty)) = (phases, coherence, duty) else {
        return Gait::Unknown;
    };
    if coherence < min_phase_coherence() {
        return Gait::Free;
    }
    let near = |a: f64, b: f64| phase_distance(a, b) < PHASE_TOLERANCE;
    if near(lh, 0.0) && near(rf, 0.0) && near(rh, 0.0) {
        Gait::Pronk
    } else if near(rf, 0.0) && near(lh, 0.5) && near(rh, 0.5) {
        Gait::Bound
    } else if near(rf, 0.5) && near(rh, 0.0) && near(lh, 0.5) {
        Gait::Trot
    } else if near(rf, 0.5) && near(lh, 0.0) && near(rh, 0.5) {
        Gait::Pace
    } else if duty > 0.5 && near(rf, 0.5) && near(rh, (lh + 0.5).rem_euclid(1.0)) {
        // A symmetric four-beat gait: left and right half a cycle apart.
        if diagonality(lh) < 50.0 {
            Gait::WalkLs
        } else {
            Gait::WalkDs
        }
    } else if !near(rf, 0.5) && !near(rf, 0.0) && phase_distance(rf, 0.0) < 0.3 {
        Gait::Gallop
    } else {
        Gait::Free
    }
}

use spinal_cpg::analysis;
/// Distance between two phases on the unit circle, cycles (0..0.5): one definition for the CPG's phases and the
/// feet's.
pub use spinal_cpg::analysis::{CircularMean, circular_mean, phase_distance};

/// Kimura's wide stability margin (seed 001 §2.2), here of the ground truth: its one home is `spinal-wsm`, which
/// the controller's own estimate shares.
pub use spinal_wsm::wide_stability_margin;

/// The wide stability margin of the ground truth: its centre of mass and feet projected on the ground, in body
/// widths. The one reading the figures (`min_wsm`, `mean_wsm`) and the plots share.
pub fn truth_wsm(truth: &spinal_plant::GroundTruth, body_width: f64) -> f64 {
    let feet = truth.feet.map(|f| [f[0], f[1]]);
    let com = [truth.center_of_mass[0], truth.center_of_mass[1]];
    wide_stability_margin(com, feet, body_width)
}

/// The body width that normalizes the WSM, m: the robot description's `wsm_width` where its paper names one
/// (Tekken2's trunk, 135 mm, seed 001 eq. 3), else the lateral distance between the left and right hips.
pub fn body_width(plant: &Plant) -> f64 {
    plant
        .robot()
        .wsm_width
        .unwrap_or_else(|| hip_distance(plant))
}

/// Why [`body_width`] cannot be read from this robot, if it cannot: no `wsm_width` and a fore leg without a hip
/// joint to measure from. Asked when a closed loop is built, so a robot file without either is refused by name.
pub fn body_width_unreadable(robot: &spinal_plant::robot::Robot) -> Option<String> {
    if robot.wsm_width.is_some() {
        return None;
    }
    [Leg::LF, Leg::RF]
        .into_iter()
        .find(|&leg| hip_joint(robot, leg).is_none())
        .map(|leg| {
            let p = leg.prefix();
            format!(
                "no wsm_width, so the stability margin is normalized by the fore hips' distance, but leg {p} has no \
                 hip joint ({p}_{}, {p}_{})",
                LegJoint::HipYaw.suffix(),
                LegJoint::HipPitch.suffix()
            )
        })
}

fn hip_joint(robot: &spinal_plant::robot::Robot, leg: Leg) -> Option<usize> {
    robot
        .leg_joint(leg, LegJoint::HipYaw)
        .or_else(|| robot.leg_joint(leg, LegJoint::HipPitch))
}

/// Lateral distance between the left and right fore hips, m.
pub fn hip_distance(plant: &Plant) -> f64 {
    let robot = plant.robot();
    let hip_y = |leg: Leg| {
        let j = hip_joint(robot, leg)
            .expect("a closed loop's robot has fore hips (checked by body_width_unreadable)");
        let model = &robot.model;
        // The first joint of the leg sits on the trunk: its tree offset is the hip's position in the trunk frame.
        model.bodies[model.joint_body[j]].tree.trans.y
    };
    (hip_y(Leg::LF) - hip_y(Leg::RF)).abs()
}

/// The figures of a run.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RunMetrics {
    pub duty_factors: [Option<f64>; 4],
    /// Mean of the four duty factors.
    pub mean_duty: Option<f64>,
    /// Mean stride period over the legs, s.
    pub stride_period: Option<f64>,
    pub stride_frequency: Option<f64>,
    /// Coefficient of variation of the stride periods, all legs pooled ([`stride_variation`]).
    pub stride_variation: Option<f64>,
    /// LH, RF, RH touchdown after LF, cycles.
    pub phases: Option<[f64; 3]>,
    /// How consistently the strides keep those phases: the least of the three legs' mean resultant lengths (1: every
    /// stride the same; [`min_phase_coherence`] is the least a named gait needs).
    pub phase_coherence: Option<f64>,
    pub diagonality: Option<f64>,
    pub gait: Gait,
    /// When the footfall phases settled into the final gait, s, and that time in strides ([`settle_time`]).
    pub settle_time: Option<f64>,
    pub settle_cycles: Option<f64>,
    /// Trunk travel along x over the run, m, and its mean speed, m/s.
    pub distance: f64,
    pub mean_speed: f64,
    /// Lateral drift, m, and change of heading, rad.
    pub lateral_drift: f64,
    pub heading_drift: f64,
    /// Smallest and mean wide stability margin while not fallen.
    pub min_wsm: f64,
    pub mean_wsm: Option<f64>,
    /// Largest |pitch| and |roll| of the trunk while not fallen, rad.
    pub max_pitch: f64,
    pub max_roll: f64,
    /// Body heave: standard deviation of the trunk's height above its stance feet while not fallen, m (the
    /// "up-and-down motion of a body" of seed 002 §4.2; above the feet, so that a slope or a step does not count).
    pub heave: Option<f64>,
    /// Stumbles while not fallen: the stumble sensor (`LegSensors::toe_contact`: a toe switch, or Tekken2's ankle)
    /// closing while the leg's CPG is in its flexor phase ([`cpg_flexor_phase`]), as seed 001 §3.4.1 detects them.
    pub stumbles: usize,
    /// The stumbles of the fore legs alone: seed 001 §3.4.4 speaks of the contralateral swinging foreleg of a fore
    /// leg that lands low down a step, and a hind leg's scuff is not that leg's.
    pub fore_stumbles: usize,
    /// Share of the periods before a fall with a knee contact sphere on the ground: a robot resting on its knees
    /// still shows toe contacts, strides and flights, so the gait figures alone cannot tell it from one that runs.
    pub knee_ground_share: f64,
    /// Mean horizontal speed of feet while their switch is closed, m/s.
    pub stance_slip: f64,
    /// Mean lag between the CPG's stance onset and the foot's touchdown, over the legs, s ([`stance_lag`]).
    pub stance_lag: Option<f64>,
    /// The CPG's own stride period in the run (its stance onset to the next, mean over the legs), s.
    pub cpg_period: Option<f64>,
    /// Mean duration of the flights (all four feet off the ground), s ([`flight_time`]).
    pub flight_time: Option<f64>,
    /// Σ|τ q̇| dt / (m g distance), m the robot's mass at the start (a load added by an event is carried, not
    /// counted); `None` without forward progress.
    pub cost_of_transport: Option<f64>,
    pub fell_at: Option<f64>,
    /// The run fell (`fell_at` is set).
    pub fell: bool,
    /// When and which terrain feature a contact sphere first rested on: `None` for a run that only ever touched
    /// the plain ground, so that its obstacle showed nothing.
    pub feature_met: Option<FeatureMet>,
}

/// The first touch of a terrain feature (a step, a box, a slope…; `Terrain::feature_at`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FeatureMet {
    /// s.
    pub at: f64,
    /// Its index in the scenario's `terrain.feature`.
    pub feature: usize,
}

/// What kind of value a figure is, for checking a criterion before any run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Number,
    Flag,
    Gait,
}

/// One figure of a run by name: a number (`None` when the run did not give it, e.g. a stride period without
/// strides), a flag or a gait label.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Figure {
    Number(Option<f64>),
    Flag(bool),
    Gait(Gait),
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Number => "number",
            Kind::Flag => "flag",
            Kind::Gait => "gait label",
        }
    }
}

impl Figure {
    pub fn kind(&self) -> Kind {
        match self {
            Figure::Number(_) => Kind::Number,
            Figure::Flag(_) => Kind::Flag,
            Figure::Gait(_) => Kind::Gait,
        }
    }
}

impl std::fmt::Display for Figure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Figure::Number(Some(x)) => write!(f, "{}", significant(*x, SHOWN_DIGITS)),
            Figure::Number(None) => write!(f, "-"),
            Figure::Flag(b) => write!(f, "{b}"),
            Figure::Gait(g) => write!(f, "{}", g.name()),
        }
    }
}

/// Significant digits a figure is shown with.
pub const SHOWN_DIGITS: usize = 3;

/// `x` with `digits` significant digits (no more decimals than the digits beyond the third, plus four).
pub fn significant(x: f64, digits: usize) -> String {
    let decimals = if x == 0.0 || !x.is_finite() {
        0
    } else {
        let whole = x.abs().log10().floor() as i32;
        (digits as i32 - 1 - whole).clamp(0, digits as i32 + 1) as usize
    };
    format!("{x:.decimals$}")
}

/// The significant digits that show two different numbers differently (from [`SHOWN_DIGITS`] up to 12), so that a
/// comparison decided in the fourth digit does not read `0.0100 < 0.0100`.
pub fn digits_apart(x: f64, y: f64) -> usize {
    (SHOWN_DIGITS..12)
        .find(|&d| x == y || significant(x, d) != significant(y, d))
        .unwrap_or(12)
}

/// How a figure is read from a run's metrics.
pub type ReadFigure = fn(&RunMetrics) -> Figure;

/// Every figure of [`RunMetrics`] by the name criteria use, once: name and how to read it.
pub const FIGURES: &[(&str, ReadFigure)] = &[
    ("fell", |m| Figure::Flag(m.fell)),
    ("fell_at", |m| Figure::Number(m.fell_at)),
    ("distance", |m| Figure::Number(Some(m.distance))),
    ("mean_speed", |m| Figure::Number(Some(m.mean_speed))),
    ("lateral_drift", |m| Figure::Number(Some(m.lateral_drift))),
    ("heading_drift", |m| Figure::Number(Some(m.heading_drift))),
    ("gait", |m| Figure::Gait(m.gait)),
    ("settle_time", |m| Figure::Number(m.settle_time)),
    ("settle_cycles", |m| Figure::Number(m.settle_cycles)),
    ("stride_period", |m| Figure::Number(m.stride_period)),
    ("stride_frequency", |m| Figure::Number(m.stride_frequency)),
    ("stride_variation", |m| Figure::Number(m.stride_variation)),
    ("mean_duty", |m| Figure::Number(m.mean_duty)),
    ("duty_lf", |m| Figure::Number(m.duty_factors[0])),
    ("duty_lh", |m| Figure::Number(m.duty_factors[1])),
    ("duty_rf", |m| Figure::Number(m.duty_factors[2])),
    ("duty_rh", |m| Figure::Number(m.duty_factors[3])),
    ("phase_lh", |m| Figure::Number(m.phases.map(|p| p[0]))),
    ("phase_rf", |m| Figure::Number(m.phases.map(|p| p[1]))),
    ("phase_rh", |m| Figure::Number(m.phases.map(|p| p[2]))),
    ("phase_coherence", |m| Figure::Number(m.phase_coherence)),
    ("diagonality", |m| Figure::Number(m.diagonality)),
    ("min_wsm", |m| Figure::Number(Some(m.min_wsm))),
    ("mean_wsm", |m| Figure::Number(m.mean_wsm)),
    ("max_pitch", |m| Figure::Number(Some(m.max_pitch))),
    ("max_roll", |m| Figure::Number(Some(m.max_roll))),
    ("heave", |m| Figure::Number(m.heave)),
    ("stumbles", |m| Figure::Number(Some(m.stumbles as f64))),
    ("fore_stumbles", |m| {
        Figure::Number(Some(m.fore_stumbles as f64))
    }),
    ("knee_ground_share", |m| {
        Figure::Number(Some(m.knee_ground_share))
    }),
    ("stance_slip", |m| Figure::Number(Some(m.stance_slip))),
    ("stance_lag", |m| Figure::Number(m.stance_lag)),
    ("cpg_period", |m| Figure::Number(m.cpg_period)),
    ("flight_time", |m| Figure::Number(m.flight_time)),
    ("cost_of_transport", |m| Figure::Number(m.cost_of_transport)),
    ("feature_met_at", |m| {
        Figure::Number(m.feature_met.map(|f| f.at))
    }),
];

impl RunMetrics {
    /// The figure of this name, `None` for a name not in [`FIGURES`].
    pub fn figure(&self, name: &str) -> Option<Figure> {
        FIGURES
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, read)| read(self))
    }
}

/// The kind of the figure of this name, `None` for a name not in [`FIGURES`].
pub fn figure_kind(name: &str) -> Option<Kind> {
    RunMetrics::default().figure(name).map(|f| f.kind())
}

/// Collects what the metrics need from each period of a run.
pub struct MetricsAccumulator {
    contacts: [Vec<(f64, bool)>; 4],
    /// The CPG's stance per leg ([`cpg_stance`]), sampled with `contacts`.
    cpg_stances: [Vec<(f64, bool)>; 4],
    /// Σ and Σ² of the trunk's height above its stance feet, and their count.
    heave: (f64, f64, usize),
    /// The first sample's trunk position and time: a window's accumulator starts mid-run.
    start: Option<([f64; 3], f64)>,
    /// The latest sample's trunk position, yaw and time.
    last: Option<([f64; 3], f64, f64)>,
    /// The trunk's yaw change summed period by period: the net yaw between the first and last samples alone would
    /// read a turn through 370° as 10°.
    turned: f64,
    min_wsm: f64,
    wsm_sum: f64,
    wsm_count: usize,
    max_pitch: f64,
    max_roll: f64,
    /// Stumbles per leg (LF, LH, RF, RH).
    stumbles: [usize; 4],
    /// Periods before a fall with a knee on the ground, and all periods before a fall.
    kneeling: (usize, usize),
    /// Each leg's stumble reading in swing at the last period.
    toes: [bool; 4],
    slip_distance: f64,
    slip_time: f64,
    previous_feet: Option<([[f64; 3]; 4], [bool; 4])>,
    work: f64,
    fell_at: Option<f64>,
    /// The course, for which feature a contact rests on (flat ground without a plant).
    terrain: Terrain,
    feature_met: Option<FeatureMet>,
    body_width: f64,
    weight: f64,
    period: f64,
}

/// An angle in (−π, π].
pub(crate) fn wrapped(angle: f64) -> f64 {
    std::f64::consts::PI - (std::f64::consts::PI - angle).rem_euclid(std::f64::consts::TAU)
}

/// The heading of an orientation quaternion (x, y, z, w): its yaw from +x, left positive, in (−π, π].
pub(crate) fn yaw_of(q: [f64; 4]) -> f64 {
    let [x, y, z, w] = q;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// Trunk pitch (nose up +) and roll (right side down +) of an orientation quaternion (x, y, z, w), rad.
pub fn pitch_roll(q: [f64; 4]) -> (f64, f64) {
    let [x, y, z, w] = q;
    // The world z axis seen in the trunk frame: the third row of the rotation matrix.
    let r20 = 2.0 * (x * z - w * y);
    let r21 = 2.0 * (y * z + w * x);
    let r22 = 1.0 - 2.0 * (x * x + y * y);
    (r20.clamp(-1.0, 1.0).asin(), r21.atan2(r22))
}

/// The trunk's height above the mean height of its feet in contact, m (what [`RunMetrics::heave`] spreads); `None`
/// with no foot down.
pub fn height_above_stance_feet(p: &Period) -> Option<f64> {
    let stance_z: Vec<f64> = (0..4)
        .filter(|&l| p.sensors.legs[l].foot_contact)
        .map(|l| p.truth.feet[l][2])
        .collect();
    (!stance_z.is_empty())
        .then(|| p.truth.position[2] - stance_z.iter().sum::<f64>() / stance_z.len() as f64)
}

impl MetricsAccumulator {
    pub fn new(plant: &Plant, period: f64) -> MetricsAccumulator {
        MetricsAccumulator {
            terrain: plant.terrain().clone(),
            ..MetricsAccumulator::for_body(
                body_width(plant),
                plant.robot().model.total_mass()
                    * nalgebra::Vector3::from(plant.config().gravity).norm(),
                period,
            )
        }
    }

    /// For a body of this width (m) and weight (N), without a plant at hand.
    pub fn for_body(body_width: f64, weight: f64, period: f64) -> MetricsAccumulator {
        MetricsAccumulator {
            contacts: Default::default(),
            cpg_stances: Default::default(),
            heave: (0.0, 0.0, 0),
            start: None,
            last: None,
            turned: 0.0,
            min_wsm: f64::INFINITY,
            wsm_sum: 0.0,
            wsm_count: 0,
            max_pitch: 0.0,
            max_roll: 0.0,
            stumbles: [0; 4],
            kneeling: (0, 0),
            toes: [false; 4],
            slip_distance: 0.0,
            slip_time: 0.0,
            previous_feet: None,
            work: 0.0,
            fell_at: None,
            terrain: Terrain::default(),
            feature_met: None,
            body_width,
            weight,
            period,
        }
    }

    pub fn add(&mut self, p: &Period) {
        let t = p.truth.time;
        let contact = p.sensors.legs.map(|l| l.foot_contact);
        // Gait figures describe locomotion: they stop at a fall.
        if self.fell_at.is_none() {
            for (leg, c) in contact.iter().enumerate() {
                self.contacts[leg].push((t, *c));
                let cpg = cpg_stance(&p.cpg.legs[leg], p.cpg.phase[leg]);
                self.cpg_stances[leg].push((t, cpg));
            }
        }
        let yaw = yaw_of(p.truth.orientation);
        self.start.get_or_insert((p.truth.position, t));
        if let Some((_, last_yaw, _)) = self.last {
            self.turned += wrapped(yaw - last_yaw);
        }
        self.last = Some((p.truth.position, yaw, t));
        if self.fell_at.is_none() && fallen(&p.truth) {
            self.fell_at = Some(t);
        }
        if self.fell_at.is_none() {
            let wsm = truth_wsm(&p.truth, self.body_width);
            self.min_wsm = self.min_wsm.min(wsm);
            if wsm.is_finite() {
                self.wsm_sum += wsm;
                self.wsm_count += 1;
            }
            let (pitch, roll) = pitch_roll(p.truth.orientation);
            self.max_pitch = self.max_pitch.max(pitch.abs());
            self.max_roll = self.max_roll.max(roll.abs());
            if let Some(above) = height_above_stance_feet(p) {
                self.heave.0 += above;
                self.heave.1 += above * above;
                self.heave.2 += 1;
            }
            let toes: [bool; 4] = std::array::from_fn(|l| {
                p.sensors.legs[l].toe_contact && cpg_flexor_phase(&p.cpg.legs[l], p.cpg.phase[l])
            });
            for leg in (0..4).filter(|&l| toes[l] && !self.toes[l]) {
                self.stumbles[leg] += 1;
            }
            self.kneeling.0 += usize::from(p.truth.knee_touches_ground);
            self.kneeling.1 += 1;
            self.toes = toes;
        }
        if let Some((before, was)) = self.previous_feet {
            for leg in 0..4 {
                if was[leg] && contact[leg] {
                    let (a, b) = (before[leg], p.truth.feet[leg]);
                    self.slip_distance += ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
                    self.slip_time += self.period;
                }
            }
        }
        self.previous_feet = Some((p.truth.feet, contact));
        if self.feature_met.is_none() {
            self.feature_met = p
                .truth
                .contacts
                .iter()
                .filter(|c| c.active)
                .find_map(|c| self.terrain.feature_at(&c.point.into()))
                .map(|feature| FeatureMet { at: t, feature });
        }
        for (leg, s) in p.sensors.legs.iter().enumerate() {
            let c = &p.commands.legs[leg];
            let power = LegJoint::ALL
                .iter()
                .map(|j| (c.torque(*j) * s.joint(*j).rate).abs())
                .sum::<f64>();
            self.work += power * self.period;
        }
    }

    /// Each leg's complete stances so far (until a fall).
    pub fn stances(&self) -> [Vec<Stance>; 4] {
        [0, 1, 2, 3].map(|l| stances(&self.contacts[l]))
    }

    pub fn finish(&self) -> RunMetrics {
        let stances = self.stances();
        let periods: Vec<f64> = stances.iter().filter_map(|s| stride_period(s)).collect();
        let stride = (periods.len() == 4).then(|| periods.iter().sum::<f64>() / 4.0);
        let duty_factors = [0, 1, 2, 3].map(|l| duty_factor(&stances[l]));
        let cpg = [0, 1, 2, 3].map(|l| self::stances(&self.cpg_stances[l]));
        let cpg_periods: Vec<f64> = cpg.iter().filter_map(|s| stride_period(s)).collect();
        let cpg_period = (!cpg_periods.is_empty())
            .then(|| cpg_periods.iter().sum::<f64>() / cpg_periods.len() as f64);
        // The lag is measured against the CPG's own rhythm: a foot that lands half a CPG cycle off is not matched.
        let lags: Vec<f64> = cpg_period
            .map(|t| {
                (0..4)
                    .filter_map(|l| stance_lag(&cpg[l], &stances[l], t))
                    .collect()
            })
            .unwrap_or_default();
        let settle = settle_time(&phase_history(&stances));
        let (sum, sum2, n) = self.heave;
        let heave = (n > 1).then(|| {
            let mean = sum / n as f64;
            (sum2 / n as f64 - mean * mean).max(0.0).sqrt()
        });
        let mean_duty = duty_factors
            .iter()
            .copied()
            .collect::<Option<Vec<f64>>>()
            .map(|d| d.iter().sum::<f64>() / 4.0);
        let lock = |l: usize| footfall_lock(&stances[0], &stances[l]);
        let locks = lock(1)
            .zip(lock(2))
            .zip(lock(3))
            .map(|((lh, rf), rh)| [lh, rf, rh]);
        let phases = locks.map(|l| l.map(|lock| lock.phase));
        let phase_coherence =
            locks.map(|l| l.iter().map(|lock| lock.coherence).fold(1.0, f64::min));
        let diag = phases.map(|p| diagonality(p[0]));
        let ((x0, t0), (x1, _, t1)) = match (self.start, self.last) {
            (Some(s), Some(l)) => (s, l),
            _ => (([0.0; 3], 0.0), ([0.0; 3], 0.0, 0.0)),
        };
        let distance = x1[0] - x0[0];
        let duration = t1 - t0 + self.period;
        RunMetrics {
            duty_factors,
            mean_duty,
            stride_period: stride,
            stride_frequency: stride.map(|t| 1.0 / t),
            stride_variation: stride_variation(&stances),
            settle_time: settle,
            settle_cycles: settle.zip(stride).map(|(s, t)| s / t),
            heave,
            stance_lag: (!lags.is_empty()).then(|| lags.iter().sum::<f64>() / lags.len() as f64),
            cpg_period,
            flight_time: flight_time(&self.contacts),
            fell: self.fell_at.is_some(),
            phases,
            phase_coherence,
            diagonality: diag,
            gait: gait_label(phases, phase_coherence, mean_duty),
            distance,
            mean_speed: distance / duration,
            lateral_drift: x1[1] - x0[1],
            heading_drift: self.turned,
            min_wsm: self.min_wsm,
            mean_wsm: (self.wsm_count > 0).then(|| self.wsm_sum / self.wsm_count as f64),
            max_pitch: self.max_pitch,
            max_roll: self.max_roll,
            stumbles: self.stumbles.iter().sum(),
            fore_stumbles: Leg::ALL
                .iter()
                .filter(|leg| leg.is_fore())
                .map(|leg| self.stumbles[leg.index()])
                .sum(),
            knee_ground_share: self.kneeling.0 as f64 / self.kneeling.1.max(1) as f64,
            stance_slip: if self.slip_time > 0.0 {
                self.slip_distance / self.slip_time
            } else {
                0.0
            },
            cost_of_transport: (distance > 0.01).then(|| self.work / (self.weight * distance)),
            fell_at: self.fell_at,
            feature_met: self.feature_met,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Contact samples of a foot with stance [offset, offset + duty) of every `period`, at 1 ms.
    fn pattern(period: f64, duty: f64, offset: f64, duration: f64) -> Vec<(f64, bool)> {
        (0..(duration * 1000.0) as usize)
            .map(|k| {
                let t = k as f64 * 1e-3;
                (t, ((t - offset) / period).rem_euclid(1.0) < duty)
            })
            .collect()
    }

    fn gait_of(offsets: [f64; 4], duty: f64) -> (Gait, [f64; 3], f64, f64) {
        let period = 0.5;
        let s: Vec<Vec<Stance>> = offsets
            .iter()
            .map(|o| stances(&pattern(period, duty, o * period, 5.0)))
            .collect();
        let locks = [1, 2, 3].map(|l| footfall_lock(&s[0], &s[l]).unwrap());
        let phases = locks.map(|lock| lock.phase);
        let coherence = locks.iter().map(|lock| lock.coherence).fold(1.0, f64::min);
        (
            gait_label(Some(phases), Some(coherence), duty_factor(&s[0])),
            phases,
            duty_factor(&s[0]).unwrap(),
            diagonality(phases[0]),
        )
    }

    #[test]
    fn synthetic_gaits_get_their_labels_phases_duty_and_diagonality() {
        // Offsets of LF, LH, RF, RH in cycles.
        let (g, p, duty, d) = gait_of([0.0, 0.5, 0.5, 0.0], 0.6);
        assert_eq!(g, Gait::Trot);
        assert!(
            (p[0] - 0.5).abs() < 0.01
                && (p[1] - 0.5).abs() < 0.01
                && phase_distance(p[2], 0.0) < 0.01
        );
        assert!((duty - 0.6).abs() < 0.01 && (d - 50.0).abs() < 1.0);
        assert_eq!(gait_of([0.0, 0.0, 0.5, 0.5], 0.6).0, Gait::Pace);
        assert_eq!(gait_of([0.0, 0.5, 0.0, 0.5], 0.4).0, Gait::Bound);
        assert_eq!(gait_of([0.0, 0.0, 0.0, 0.0], 0.4).0, Gait::Pronk);
        // Lateral sequence: LF, RH, RF, LH at quarter cycles; LF lands a quarter cycle after LH.
        let (g, _, _, d) = gait_of([0.0, 0.75, 0.5, 0.25], 0.7);
        assert_eq!(g, Gait::WalkLs);
        assert!((d - 25.0).abs() < 1.0, "diagonality {d}");
        let (g, _, _, d) = gait_of([0.0, 0.25, 0.5, 0.75], 0.7);
        assert_eq!(g, Gait::WalkDs);
        assert!((d - 75.0).abs() < 1.0, "diagonality {d}");
        assert_eq!(gait_label(None, Some(1.0), Some(0.5)), Gait::Unknown);
    }

    #[test]
    fn phases_kept_incoherently_are_a_free_gait_whatever_their_means() {
        // RF lands 0.5 after LF on average, as in a trot, but alternately 0.3 and 0.7: its phase never is 0.5.
        let stride = |k: usize, offset: f64| Stance {
            touchdown: k as f64 * 0.5 + offset * 0.5,
            liftoff: k as f64 * 0.5 + offset * 0.5 + 0.3,
        };
        // Twelve strides of LF (thirteen touchdowns), six of each phase of RF.
        let lf: Vec<Stance> = (0..13).map(|k| stride(k, 0.0)).collect();
        let rf: Vec<Stance> = (0..12)
            .map(|k| stride(k, if k % 2 == 0 { 0.3 } else { 0.7 }))
            .collect();
        let lock = footfall_lock(&lf, &rf).unwrap();
        assert!(phase_distance(lock.phase, 0.5) < 1e-9, "{lock:?}");
        assert!(lock.coherence < min_phase_coherence(), "{lock:?}");
        let trot = [0.5, lock.phase, 0.0];
        assert_eq!(gait_label(Some(trot), Some(1.0), Some(0.6)), Gait::Trot);
        assert_eq!(
            gait_label(Some(trot), Some(lock.coherence), Some(0.6)),
            Gait::Free
        );
        assert!((min_phase_coherence() - 0.821).abs() < 1e-3);
    }

    #[test]
    fn bounces_shorter_than_the_minimum_swing_stay_inside_one_stance() {
        // Stance 0.100–0.300 s with a 3 ms and a 35 ms bounce, then a real 80 ms swing and a second stance.
        let contact = |t: f64| {
            (0.100..0.300).contains(&t)
                && !(0.110..0.113).contains(&t)
                && !(0.200..0.235).contains(&t)
                || (0.380..0.500).contains(&t)
        };
        let samples: Vec<(f64, bool)> = (0..600)
            .map(|k| (k as f64 * 1e-3, contact(k as f64 * 1e-3)))
            .collect();
        let s = stances(&samples);
        assert_eq!(s.len(), 2, "{s:?}");
        assert!((s[0].touchdown - 0.100).abs() < 1.5e-3 && (s[0].liftoff - 0.300).abs() < 1.5e-3);
        assert!((s[1].touchdown - 0.380).abs() < 1.5e-3);
    }

    #[test]
    fn relative_phase_is_the_circular_mean_over_the_strides() {
        // RH lands 0.02 of a cycle after or before LF (the mean wraps around 0), and once 0.4 late.
        let period = 0.3;
        let lf: Vec<Stance> = (0..10)
            .map(|k| Stance {
                touchdown: k as f64 * period,
                liftoff: k as f64 * period + 0.15,
            })
            .collect();
        let rh: Vec<Stance> = (0..10)
            .map(|k| {
                let after = match k {
                    5 => 0.4,
                    k if k % 2 == 0 => 0.02,
                    _ => 0.98,
                };
                let td = (k as f64 + after) * period;
                Stance {
                    touchdown: td,
                    liftoff: td + 0.15,
                }
            })
            .collect();
        let phase = relative_phase(&lf, &rh).unwrap();
        assert!(phase_distance(phase, 0.0) < 0.06, "{phase}");
    }

    #[test]
    fn stances_need_both_ends() {
        let samples = [
            (0.0, true),
            (0.1, true),
            (0.2, false),
            (0.3, true),
            (0.4, false),
            (0.5, true),
        ];
        assert_eq!(
            stances(&samples),
            vec![Stance {
                touchdown: 0.3,
                liftoff: 0.4
            }]
        );
    }

    #[test]
    fn wsm_is_the_distance_to_the_nearest_edge_over_the_body_width() {
        // Feet at the corners of a 0.4 × 0.2 rectangle (LF, LH, RF, RH), body width 0.2.
        let feet = [[0.2, 0.1], [-0.2, 0.1], [0.2, -0.1], [-0.2, -0.1]];
        assert!((wide_stability_margin([0.0, 0.0], feet, 0.2) - 0.5).abs() < 1e-12);
        assert!((wide_stability_margin([0.15, 0.0], feet, 0.2) - 0.25).abs() < 1e-12);
        assert!(
            (wide_stability_margin([0.0, 0.15], feet, 0.2) + 0.25).abs() < 1e-12,
            "outside is negative"
        );
    }

    #[test]
    fn the_wsm_width_is_the_papers_where_it_names_one_and_the_hips_elsewhere() {
        use spinal_plant::{PlantConfig, robot::Robot, terrain::Terrain};
        let plant = |name| {
            Plant::new(
                Robot::builtin(name).unwrap(),
                Terrain::default(),
                PlantConfig::default(),
            )
        };
        // Tekken2: seed 001 eq. 3's "body width of Tekken2 (135 mm)", the trunk's, whatever the hips' distance.
        let tekken2 = plant("tekken2").unwrap();
        assert_eq!(tekken2.robot().wsm_width, Some(0.135));
        assert_eq!(body_width(&tekken2), 0.135);
        assert!(
            (hip_distance(&tekken2) - 0.175).abs() < 1e-12,
            "the hips on brackets outside the trunk"
        );
        // The other robots' papers name no width: their hips' distance, as before.
        for name in ["tekken", "patrush", "owaki"] {
            let p = plant(name).unwrap();
            assert_eq!(p.robot().wsm_width, None, "{name}");
            assert!(hip_distance(&p) > 0.1, "{name}: {}", hip_distance(&p));
            assert_eq!(body_width(&p), hip_distance(&p), "{name}");
            assert_eq!(body_width_unreadable(p.robot()), None, "{name}");
        }
        // A robot file with neither a width nor fore hips is refused by name, where it would have panicked.
        let urdf = r#"<robot name="block"><link name="body"><inertial><mass value="2.0"/>
  <inertia ixx="0.007" iyy="0.007" izz="0.013" ixy="0" ixz="0" iyz="0"/></inertial></link></robot>"#;
        let extras = "name = \"block\"\nurdf = \"block.urdf\"\nbase = \"floating\"\nstanding_height = 0.03\n\
                      [imu]\nlink = \"body\"\n";
        let block =
            Robot::from_description(urdf, "block.urdf", extras, "block.toml", None).unwrap();
        let why = body_width_unreadable(&block).expect("no width to read");
        assert!(why.contains("leg lf has no hip joint"), "{why}");
        let with_width = format!("wsm_width = 0.1\n{extras}");
        let block =
            Robot::from_description(urdf, "block.urdf", &with_width, "block.toml", None).unwrap();
        assert_eq!(body_width_unreadable(&block), None);
    }

    fn period_at(t: f64, x: f64, yaw: f64, feet: [[f64; 3]; 4], contact: [bool; 4]) -> Period {
        let mut sensors = spinal_msgs::Sensors {
            time: t,
            ..Default::default()
        };
        for (leg, s) in sensors.legs.iter_mut().enumerate() {
            s.foot_contact = contact[leg];
            s.hip_pitch.rate = 2.0;
        }
        let mut commands = spinal_msgs::Commands::default();
        for c in &mut commands.legs {
            c.set_torque(spinal_msgs::LegJoint::HipPitch, -1.5);
        }
        let (s, c) = ((yaw / 2.0).sin(), (yaw / 2.0).cos());
        Period {
            sensors,
            attitude: Default::default(),
            cpg: Default::default(),
            commands,
            truth: spinal_plant::GroundTruth {
                time: t,
                position: [x, 0.0, 0.2],
                orientation: [0.0, 0.0, s, c],
                linear_velocity: [0.0; 3],
                angular_velocity: [0.0; 3],
                center_of_mass: [x, 0.0, 0.2],
                kinetic_energy: 0.0,
                potential_energy: 0.0,
                contacts: vec![],
                feet,
                body_touches_ground: false,
                knee_touches_ground: false,
            },
        }
    }

    #[test]
    fn the_heading_drift_follows_a_turn_past_half_a_circle() {
        // One and a bit turns to the left in 2 s: 370° read as the net yaw between the ends would be 10°.
        let (h, n) = (1e-3, 2000);
        let turn = 370f64.to_radians();
        let mut m = MetricsAccumulator::for_body(0.2, 40.0, h);
        for k in 0..n {
            let t = k as f64 * h;
            let feet = [
                [0.2, 0.1, 0.0],
                [-0.2, 0.1, 0.0],
                [0.2, -0.1, 0.0],
                [-0.2, -0.1, 0.0],
            ];
            m.add(&period_at(
                t,
                0.0,
                turn * k as f64 / (n - 1) as f64,
                feet,
                [true; 4],
            ));
        }
        let r = m.finish();
        assert!((r.heading_drift - turn).abs() < 1e-9, "{}", r.heading_drift);
        assert!((wrapped(3.5) - (3.5 - std::f64::consts::TAU)).abs() < 1e-12);
        assert_eq!(wrapped(std::f64::consts::PI), std::f64::consts::PI);
    }

    #[test]
    fn a_synthetic_run_gives_its_speed_heading_slip_wsm_and_cost_of_transport() {
        // 2 s at 1 kHz: the trunk moves 0.5 m/s along x and turns to 0.1 rad; the feet stay at the corners of a
        // 0.4 × 0.2 rectangle around it, all on the ground, LF slipping 0.02 m/s sideways.
        let (h, n) = (1e-3, 2000);
        let mut m = MetricsAccumulator::for_body(0.2, 40.0, h);
        for k in 0..n {
            let t = k as f64 * h;
            let x = 0.5 * t;
            let feet = [
                [x + 0.2, 0.1 + 0.02 * t, 0.0],
                [x - 0.2, 0.1, 0.0],
                [x + 0.2, -0.1, 0.0],
                [x - 0.2, -0.1, 0.0],
            ];
            m.add(&period_at(t, x, 0.1 * t / 1.999, feet, [true; 4]));
        }
        let r = m.finish();
        // The last sample is at 1.999 s; the run lasts 2 s.
        assert!((r.distance - 0.9995).abs() < 1e-9, "{}", r.distance);
        assert!((r.mean_speed - 0.9995 / 2.0).abs() < 1e-9);
        assert!((r.heading_drift - 0.1).abs() < 1e-9, "{}", r.heading_drift);
        // Each foot moves 0.5 m/s with the trunk; LF's sideways 0.02 adds to its own.
        let lf = (0.5f64.powi(2) + 0.02f64.powi(2)).sqrt();
        assert!(
            (r.stance_slip - (3.0 * 0.5 + lf) / 4.0).abs() < 1e-6,
            "{}",
            r.stance_slip
        );
        // The CoM sits in the middle of the polygon, 0.1 m from the long edges at t = 0: WSM 0.5 at first.
        assert!(r.min_wsm > 0.49 && r.min_wsm <= 0.5, "{}", r.min_wsm);
        // |τ q̇| = 1.5 × 2 W per leg, 12 W for 2 s over 40 N × 0.9995 m.
        let cot = 12.0 * 2.0 / (40.0 * 0.9995);
        assert!((r.cost_of_transport.unwrap() - cot).abs() < 1e-9);
        assert_eq!((r.fell_at, r.stumbles), (None, 0));
        assert!(r.max_roll < 1e-12 && r.max_pitch < 1e-12);
    }

    #[test]
    fn a_window_that_starts_mid_run_divides_its_distance_by_its_own_length() {
        // Samples from 5 s to 7 s only, as the accumulator of `mean_speed@5..7` gets them, at 0.5 m/s.
        let (h, n) = (1e-3, 2000);
        let mut m = MetricsAccumulator::for_body(0.2, 40.0, h);
        let feet = [[0.0; 3]; 4];
        for k in 0..n {
            let t = 5.0 + k as f64 * h;
            m.add(&period_at(t, 0.5 * t, 0.0, feet, [true; 4]));
        }
        let r = m.finish();
        assert!((r.distance - 0.9995).abs() < 1e-9, "{}", r.distance);
        assert!(
            (r.mean_speed - 0.9995 / 2.0).abs() < 1e-9,
            "{}",
            r.mean_speed
        );
    }

    /// Feet at the corners of a 0.4 × 0.2 rectangle around the origin (LF, LH, RF, RH).
    const RECTANGLE: [[f64; 3]; 4] = [
        [0.2, 0.1, 0.0],
        [-0.2, 0.1, 0.0],
        [0.2, -0.1, 0.0],
        [-0.2, -0.1, 0.0],
    ];

    #[test]
    fn stumbles_count_toe_closings_in_swing_and_the_attitude_peaks_are_kept() {
        let feet = RECTANGLE;
        let mut m = MetricsAccumulator::for_body(0.2, 40.0, 1e-3);
        let toe = [false, true, true, false, true, false, true];
        for (k, closed) in toe.iter().enumerate() {
            let mut p = period_at(k as f64 * 1e-3, 0.0, 0.0, feet, [true; 4]);
            p.sensors.legs[2].toe_contact = *closed;
            // The closings come in the CPG's flexor phase, the last in its stance (extensor active): a loaded foot,
            // not a stumble.
            p.cpg.legs[2].y = if k == 6 { -0.3 } else { 0.2 };
            // A hind leg stumbles once too: a stumble, not a fore leg's.
            p.sensors.legs[1].toe_contact = k == 4;
            p.cpg.legs[1].y = 0.2;
            // Rolled right side down by 0.25 rad at the fourth sample only.
            if k == 3 {
                p.truth.orientation = [(0.125f64).sin(), 0.0, 0.0, (0.125f64).cos()];
            }
            m.add(&p);
        }
        let r = m.finish();
        assert_eq!((r.stumbles, r.fore_stumbles), (3, 2));
        assert!(
            (r.max_roll - 0.25).abs() < 1e-12 && r.max_pitch < 1e-12,
            "{r:?}"
        );
        assert!((r.mean_wsm.unwrap() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn kneeling_counts_the_periods_with_a_knee_down_until_the_fall() {
        let feet = RECTANGLE;
        let mut m = MetricsAccumulator::for_body(0.2, 40.0, 1e-3);
        // Knees down in 2 of the first 4 periods; the trunk is down from the fifth, and what follows is not counted.
        for (k, knee) in [true, false, false, true, true, true]
            .into_iter()
            .enumerate()
        {
            let mut p = period_at(k as f64 * 1e-3, 0.0, 0.0, feet, [true; 4]);
            p.truth.knee_touches_ground = knee;
            p.truth.body_touches_ground = k >= 4;
            m.add(&p);
        }
        let r = m.finish();
        assert_eq!(r.fell_at, Some(4e-3));
        assert!((r.knee_ground_share - 0.5).abs() < 1e-12, "{r:?}");
    }

    #[test]
    fn pitch_and_roll_follow_the_message_conventions() {
        // Nose up by 0.2 rad is a rotation of −0.2 about y (x forward, z up).
        let q = [0.0, (-0.1f64).sin(), 0.0, (-0.1f64).cos()];
        let (pitch, roll) = pitch_roll(q);
        assert!(
            (pitch - 0.2).abs() < 1e-12 && roll.abs() < 1e-12,
            "{pitch} {roll}"
        );
        // Right side down by 0.3: a rotation of +0.3 about x.
        let q = [(0.15f64).sin(), 0.0, 0.0, (0.15f64).cos()];
        let (pitch, roll) = pitch_roll(q);
        assert!(
            pitch.abs() < 1e-12 && (roll - 0.3).abs() < 1e-12,
            "{pitch} {roll}"
        );
    }

    fn stance(td: f64, length: f64) -> Stance {
        Stance {
            touchdown: td,
            liftoff: td + length,
        }
    }

    /// Four legs at period 0.5 s: LF at k·0.5; the others at `offsets(k)` cycles after LF's k-th touchdown.
    fn strides(n: usize, offsets: impl Fn(usize) -> [f64; 3]) -> [Vec<Stance>; 4] {
        let mut legs: [Vec<Stance>; 4] = Default::default();
        for k in 0..n {
            let t = k as f64 * 0.5;
            legs[0].push(stance(t, 0.3));
            for (l, o) in offsets(k).iter().enumerate() {
                legs[l + 1].push(stance(t + o * 0.5, 0.3));
            }
        }
        legs
    }

    #[test]
    fn the_gait_settles_at_the_first_stride_from_which_the_phases_stay_in_the_final_gait() {
        // Four strides of pronk, then a lateral-sequence walk: settled at LF's fifth touchdown, 2.0 s.
        let legs = strides(12, |k| if k < 4 { [0.0; 3] } else { [0.75, 0.5, 0.25] });
        let history = phase_history(&legs);
        // One phase set per stride: LF's last touchdown ends none.
        assert_eq!(history.len(), 11);
        assert_eq!(settle_time(&history), Some(2.0));
        // A gait steady from the start settles at the first stride.
        let steady = strides(8, |_| [0.5, 0.5, 0.0]);
        assert_eq!(settle_time(&phase_history(&steady)), Some(0.0));
        // Phases that keep wandering never settle; too few strides cannot tell.
        let wandering = strides(12, |k| [0.3 * k as f64 % 1.0, 0.5, 0.0]);
        assert_eq!(settle_time(&phase_history(&wandering)), None);
        assert_eq!(settle_time(&phase_history(&strides(3, |_| [0.5; 3]))), None);
    }

    #[test]
    fn stride_variation_is_the_coefficient_of_variation_of_the_strides() {
        assert!(stride_variation(&strides(8, |_| [0.5, 0.5, 0.0])).unwrap() < 1e-12);
        // Intervals alternating 0.4 and 0.6 s: mean 0.5, standard deviation 0.1.
        let mut legs: [Vec<Stance>; 4] = Default::default();
        for leg in &mut legs {
            let mut t = 0.0;
            for k in 0..9 {
                leg.push(stance(t, 0.2));
                t += if k % 2 == 0 { 0.4 } else { 0.6 };
            }
        }
        assert!((stride_variation(&legs).unwrap() - 0.2).abs() < 1e-12);
        assert_eq!(stride_variation(&Default::default()), None);
    }

    #[test]
    fn the_stance_lag_is_the_mean_distance_to_the_nearest_touchdown() {
        let cpg: Vec<Stance> = (0..6).map(|k| stance(k as f64 * 0.5, 0.25)).collect();
        // The foot lands 50 ms late, then once 30 ms early.
        let foot: Vec<Stance> = (0..6)
            .map(|k| stance(k as f64 * 0.5 + if k == 3 { -0.03 } else { 0.05 }, 0.25))
            .collect();
        let lag = stance_lag(&cpg, &foot, 0.5).unwrap();
        assert!((lag - (5.0 * 0.05 + 0.03) / 6.0).abs() < 1e-12, "{lag}");
        // A foot that never lands near a CPG stance onset gives no lag.
        assert_eq!(stance_lag(&cpg, &[stance(9.0, 0.1)], 0.5), None);
    }

    #[test]
    fn flights_are_the_times_all_four_feet_are_off_the_ground() {
        // Pronking at 0.5 s: all feet down for 0.4 s, then 0.1 s of flight; once a 5 ms gap inside a stance
        // (a bounce, not a flight).
        let contact = |t: f64| {
            let c = t.rem_euclid(0.5);
            c < 0.4 && !(1.10..1.105).contains(&t)
        };
        let samples: Vec<(f64, bool)> = (0..3000)
            .map(|k| (k as f64 * 1e-3, contact(k as f64 * 1e-3)))
            .collect();
        let all = [samples.clone(), samples.clone(), samples.clone(), samples];
        let flight = flight_time(&all).unwrap();
        assert!((flight - 0.1).abs() < 1.5e-3, "{flight}");
        let walking = [0.0, 0.25, 0.5, 0.75].map(|o| pattern(1.0, 0.75, o, 3.0));
        assert_eq!(flight_time(&walking), None, "always a foot on the ground");
    }

    #[test]
    fn heave_is_the_spread_of_the_trunk_height_above_the_stance_feet() {
        // The trunk bobs 1 cm (amplitude) at 2 Hz over feet that stand on a 4 cm step-up: std 0.01/√2.
        let mut m = MetricsAccumulator::for_body(0.2, 40.0, 1e-3);
        for k in 0..2000 {
            let t = k as f64 * 1e-3;
            let feet = [
                [0.2, 0.1, 0.04],
                [-0.2, 0.1, 0.0],
                [0.2, -0.1, 0.04],
                [-0.2, -0.1, 0.0],
            ];
            let mut p = period_at(t, 0.0, 0.0, feet, [true; 4]);
            p.truth.position[2] = 0.22 + 0.01 * (std::f64::consts::TAU * 2.0 * t).sin();
            m.add(&p);
        }
        let heave = m.finish().heave.unwrap();
        assert!((heave - 0.01 / 2f64.sqrt()).abs() < 1e-5, "{heave}");
    }

    #[test]
    fn cpg_stance_reads_either_model() {
        let extensor = spinal_msgs::OscillatorState {
            y: -0.3,
            ..Default::default()
        };
        let flexor = spinal_msgs::OscillatorState {
            y: 0.3,
            ..Default::default()
        };
        assert!(cpg_stance(&extensor, 0.0) && !cpg_stance(&flexor, 0.0));
        let silent = spinal_msgs::OscillatorState::default();
        assert!(
            cpg_stance(&silent, 4.0) && !cpg_stance(&silent, 1.0),
            "sin φ < 0 is stance"
        );
    }

    #[test]
    fn every_figure_has_one_name_and_a_kind() {
        let mut names: Vec<&str> = FIGURES.iter().map(|(n, _)| *n).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), FIGURES.len(), "a name given twice");
        assert_eq!(figure_kind("fell"), Some(Kind::Flag));
        assert_eq!(figure_kind("gait"), Some(Kind::Gait));
        assert_eq!(figure_kind("heave"), Some(Kind::Number));
        assert_eq!(figure_kind("heav"), None);
        let m = RunMetrics {
            fell_at: Some(2.5),
            fell: true,
            gait: Gait::Trot,
            heave: Some(0.0123456),
            ..Default::default()
        };
        assert_eq!(m.figure("fell_at"), Some(Figure::Number(Some(2.5))));
        assert_eq!(m.figure("heave").unwrap().to_string(), "0.0123");
        assert_eq!(m.figure("gait").unwrap().to_string(), "trot");
        assert_eq!(m.figure("stride_period").unwrap().to_string(), "-");
        assert_eq!(Figure::Number(Some(1234.4)).to_string(), "1234");
        for g in Gait::ALL {
            assert_eq!(
                serde_json::to_value(g).unwrap(),
                g.name(),
                "the serde name is the name"
            );
        }
    }
}
