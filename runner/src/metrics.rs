//! Locomotion metrics (DESIGN.md §7), one home for all of them: gait events from the foot switches, duty factors,
//! stride period, phases relative to LF, Hildebrand's diagonality and a gait label; speed and heading drift; the
//! wide stability margin; stance slip; cost of transport; falls.
//!
//! The gait functions work on plain contact sequences, so they are tested on synthetic patterns with known
//! answers; [`MetricsAccumulator`] feeds them from a run.

use serde::Serialize;
use spinal_msgs::{Leg, LegJoint};
use spinal_plant::Plant;

use crate::Period;

/// One foot's stance: touchdown and lift-off times, s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Stance {
    pub touchdown: f64,
    pub liftoff: f64,
}

/// A foot that leaves the ground for less than this has bounced, not stepped: a light foot landing on stiff
/// ground opens its switch for a few milliseconds while the impact rings out.
pub const MIN_FLIGHT: f64 = 0.02;

/// Complete stances (touchdown and lift-off both seen) of one foot, from (time, contact) samples; openings
/// shorter than [`MIN_FLIGHT`] are bounces inside one stance.
pub fn stances(samples: &[(f64, bool)]) -> Vec<Stance> {
    let mut out: Vec<Stance> = Vec::new();
    let mut down: Option<f64> = None;
    for w in samples.windows(2) {
        let ((_, was), (t, is)) = (w[0], w[1]);
        match (was, is) {
            (false, true) => {
                down = match out.last() {
                    // A bounce: the previous stance goes on.
                    Some(last) if t - last.liftoff < MIN_FLIGHT => out.pop().map(|s| s.touchdown),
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

/// When, as a share of `period`, `other` touches down after `reference` (in [0, 1)): the circular mean over every
/// stride of `reference` of the first touchdown of `other` in the period after it. One stride alone would let a
/// single late or skipped step decide the gait.
pub fn relative_phase(reference: &[Stance], other: &[Stance], period: f64) -> Option<f64> {
    let (mut sin, mut cos, mut n) = (0.0, 0.0, 0usize);
    for r in reference {
        let Some(next) = other
            .iter()
            .find(|s| s.touchdown >= r.touchdown && s.touchdown < r.touchdown + period)
        else {
            continue;
        };
        let angle = std::f64::consts::TAU * (next.touchdown - r.touchdown) / period;
        sin += angle.sin();
        cos += angle.cos();
        n += 1;
    }
    (n > 0).then(|| (sin.atan2(cos) / std::f64::consts::TAU).rem_euclid(1.0))
}

/// Hildebrand's diagonality, %, from the phase of LH after LF (cycles): how far into the stride the left fore foot
/// lands after the left hind foot. 0 pace, 25 lateral-sequence walk, 50 trot, 75 diagonal-sequence walk.
pub fn diagonality(lh_after_lf: f64) -> f64 {
    100.0 * (1.0 - lh_after_lf).rem_euclid(1.0)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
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
    Unknown,
}

/// The gait of phases (LH, RF, RH relative to LF, cycles) and the mean duty factor.
pub fn gait_label(phases: Option<[f64; 3]>, duty: Option<f64>) -> Gait {
    let (Some([lh, rf, rh]), Some(duty)) = (phases, duty) else {
        return Gait::Unknown;
    };
    let near = |a: f64, b: f64| cyclic_distance(a, b) < 0.1;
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
    } else if !near(rf, 0.5) && !near(rf, 0.0) && cyclic_distance(rf, 0.0) < 0.3 {
        Gait::Gallop
    } else {
        Gait::Free
    }
}

/// Distance between two phases on the unit circle, cycles (0..0.5).
pub fn cyclic_distance(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(1.0);
    d.min(1.0 - d)
}

/// Kimura's wide stability margin (seed 001 §2.2): the shortest distance from the ground projection of the centre of
/// mass to the edges of the polygon of all four feet (swing feet included, at their current positions), normalized
/// by the body width; negative when the projection is outside the polygon.
pub fn wide_stability_margin(com: [f64; 2], feet: [[f64; 2]; 4], body_width: f64) -> f64 {
    // LF, LH, RF, RH → around the polygon: LF, LH, RH, RF.
    let ring = [feet[0], feet[1], feet[3], feet[2]];
    let hull = convex_hull(&ring);
    if hull.len() < 3 {
        return f64::NEG_INFINITY;
    }
    let inside = point_in_convex(&hull, com);
    let d = (0..hull.len())
        .map(|i| segment_distance(com, hull[i], hull[(i + 1) % hull.len()]))
        .fold(f64::INFINITY, f64::min);
    (if inside { d } else { -d }) / body_width
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Counter-clockwise convex hull (monotone chain).
fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let mut hull: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], *q) <= 0.0
            {
                hull.pop();
            }
            hull.push(*q);
        }
        hull.pop();
    }
    hull
}

fn point_in_convex(hull: &[[f64; 2]], p: [f64; 2]) -> bool {
    (0..hull.len()).all(|i| cross(hull[i], hull[(i + 1) % hull.len()], p) >= 0.0)
}

fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (ab, ap) = ([b[0] - a[0], b[1] - a[1]], [p[0] - a[0], p[1] - a[1]]);
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if len2 > 0.0 {
        ((ap[0] * ab[0] + ap[1] * ab[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (dx, dy) = (ap[0] - t * ab[0], ap[1] - t * ab[1]);
    (dx * dx + dy * dy).sqrt()
}

/// Lateral distance between the left and right hips, m: the body width that normalizes the WSM.
pub fn body_width(plant: &Plant) -> f64 {
    let robot = plant.robot();
    let hip_y = |leg: Leg| {
        let j = robot
            .leg_joint(leg, LegJoint::HipYaw)
            .or_else(|| robot.leg_joint(leg, LegJoint::HipPitch))
            .expect("every leg has a hip");
        let model = &robot.model;
        // The first joint of the leg sits on the trunk: its tree offset is the hip's position in the trunk frame.
        model.bodies[model.joint_body[j]].tree.trans.y
    };
    (hip_y(Leg::LF) - hip_y(Leg::RF)).abs()
}

/// The figures of a run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunMetrics {
    pub duty_factors: [Option<f64>; 4],
    /// Mean stride period over the legs, s.
    pub stride_period: Option<f64>,
    pub stride_frequency: Option<f64>,
    /// LH, RF, RH touchdown after LF, cycles.
    pub phases: Option<[f64; 3]>,
    pub diagonality: Option<f64>,
    pub gait: Gait,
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
    /// Toe switch closings (a toe meeting an obstacle) while not fallen.
    pub stumbles: usize,
    /// Mean horizontal speed of feet while their switch is closed, m/s.
    pub stance_slip: f64,
    /// Σ|τ q̇| dt / (m g distance), m the robot's mass at the start (a load added by an event is carried, not
    /// counted); `None` without forward progress.
    pub cost_of_transport: Option<f64>,
    pub fell_at: Option<f64>,
}

/// Collects what the metrics need from each period of a run.
pub struct MetricsAccumulator {
    contacts: [Vec<(f64, bool)>; 4],
    start: Option<([f64; 3], f64)>,
    last: Option<([f64; 3], f64, f64)>,
    min_wsm: f64,
    wsm_sum: f64,
    wsm_count: usize,
    max_pitch: f64,
    max_roll: f64,
    stumbles: usize,
    toes: [bool; 4],
    slip_distance: f64,
    slip_time: f64,
    previous_feet: Option<([[f64; 3]; 4], [bool; 4])>,
    work: f64,
    fell_at: Option<f64>,
    body_width: f64,
    weight: f64,
    period: f64,
}

fn yaw_of(q: [f64; 4]) -> f64 {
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

impl MetricsAccumulator {
    pub fn new(plant: &Plant, period: f64) -> MetricsAccumulator {
        MetricsAccumulator::for_body(
            body_width(plant),
            plant.robot().model.total_mass() * 9.81,
            period,
        )
    }

    /// For a body of this width (m) and weight (N), without a plant at hand.
    pub fn for_body(body_width: f64, weight: f64, period: f64) -> MetricsAccumulator {
        MetricsAccumulator {
            contacts: Default::default(),
            start: None,
            last: None,
            min_wsm: f64::INFINITY,
            wsm_sum: 0.0,
            wsm_count: 0,
            max_pitch: 0.0,
            max_roll: 0.0,
            stumbles: 0,
            toes: [false; 4],
            slip_distance: 0.0,
            slip_time: 0.0,
            previous_feet: None,
            work: 0.0,
            fell_at: None,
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
            }
        }
        self.start
            .get_or_insert((p.truth.position, yaw_of(p.truth.orientation)));
        self.last = Some((p.truth.position, yaw_of(p.truth.orientation), t));
        if self.fell_at.is_none() && crate::fallen(&p.truth) {
            self.fell_at = Some(t);
        }
        if self.fell_at.is_none() {
            let feet = p.truth.feet.map(|f| [f[0], f[1]]);
            let com = [p.truth.center_of_mass[0], p.truth.center_of_mass[1]];
            let wsm = wide_stability_margin(com, feet, self.body_width);
            self.min_wsm = self.min_wsm.min(wsm);
            if wsm.is_finite() {
                self.wsm_sum += wsm;
                self.wsm_count += 1;
            }
            let (pitch, roll) = pitch_roll(p.truth.orientation);
            self.max_pitch = self.max_pitch.max(pitch.abs());
            self.max_roll = self.max_roll.max(roll.abs());
            let toes = p.sensors.legs.map(|l| l.toe_contact);
            self.stumbles += (0..4).filter(|&l| toes[l] && !self.toes[l]).count();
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
        for (leg, s) in p.sensors.legs.iter().enumerate() {
            let c = &p.commands.legs[leg];
            let power = [
                (c.hip_yaw, s.hip_yaw.rate),
                (c.hip_pitch, s.hip_pitch.rate),
                (c.knee, s.knee.rate),
                (c.extension, s.extension.rate),
            ]
            .iter()
            .map(|(tau, rate)| (tau * rate).abs())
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
        let mean_duty = duty_factors
            .iter()
            .copied()
            .collect::<Option<Vec<f64>>>()
            .map(|d| d.iter().sum::<f64>() / 4.0);
        let phases = stride.and_then(|t| {
            let p = |l: usize| relative_phase(&stances[0], &stances[l], t);
            Some([p(1)?, p(2)?, p(3)?])
        });
        let diag = phases.map(|p| diagonality(p[0]));
        let ((x0, yaw0), (x1, yaw1, t1)) = match (self.start, self.last) {
            (Some(s), Some(l)) => (s, l),
            _ => (([0.0; 3], 0.0), ([0.0; 3], 0.0, 0.0)),
        };
        let distance = x1[0] - x0[0];
        let duration = t1 + self.period;
        RunMetrics {
            duty_factors,
            stride_period: stride,
            stride_frequency: stride.map(|t| 1.0 / t),
            phases,
            diagonality: diag,
            gait: gait_label(phases, mean_duty),
            distance,
            mean_speed: distance / duration,
            lateral_drift: x1[1] - x0[1],
            heading_drift: (yaw1 - yaw0 + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI,
            min_wsm: self.min_wsm,
            mean_wsm: (self.wsm_count > 0).then(|| self.wsm_sum / self.wsm_count as f64),
            max_pitch: self.max_pitch,
            max_roll: self.max_roll,
            stumbles: self.stumbles,
            stance_slip: if self.slip_time > 0.0 {
                self.slip_distance / self.slip_time
            } else {
                0.0
            },
            cost_of_transport: (distance > 0.01).then(|| self.work / (self.weight * distance)),
            fell_at: self.fell_at,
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
        let t = stride_period(&s[0]).unwrap();
        let phases = [
            relative_phase(&s[0], &s[1], t).unwrap(),
            relative_phase(&s[0], &s[2], t).unwrap(),
            relative_phase(&s[0], &s[3], t).unwrap(),
        ];
        (
            gait_label(Some(phases), duty_factor(&s[0])),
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
                && cyclic_distance(p[2], 0.0) < 0.01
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
        assert_eq!(gait_label(None, Some(0.5)), Gait::Unknown);
    }

    #[test]
    fn bounces_shorter_than_the_minimum_flight_stay_inside_one_stance() {
        // Stance 0.100–0.300 s with a 3 ms bounce at 0.110 s, then a real 50 ms flight and a second stance.
        let contact = |t: f64| {
            (0.100..0.300).contains(&t) && !(0.110..0.113).contains(&t)
                || (0.350..0.500).contains(&t)
        };
        let samples: Vec<(f64, bool)> = (0..600)
            .map(|k| (k as f64 * 1e-3, contact(k as f64 * 1e-3)))
            .collect();
        let s = stances(&samples);
        assert_eq!(s.len(), 2, "{s:?}");
        assert!((s[0].touchdown - 0.100).abs() < 1.5e-3 && (s[0].liftoff - 0.300).abs() < 1.5e-3);
        assert!((s[1].touchdown - 0.350).abs() < 1.5e-3);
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
        let phase = relative_phase(&lf, &rh, period).unwrap();
        assert!(cyclic_distance(phase, 0.0) < 0.06, "{phase}");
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
            c.hip_pitch = -1.5;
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
            },
        }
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
    fn stumbles_count_toe_closings_and_the_attitude_peaks_are_kept() {
        let feet = [
            [0.2, 0.1, 0.0],
            [-0.2, 0.1, 0.0],
            [0.2, -0.1, 0.0],
            [-0.2, -0.1, 0.0],
        ];
        let mut m = MetricsAccumulator::for_body(0.2, 40.0, 1e-3);
        let toe = [false, true, true, false, true, false];
        for (k, closed) in toe.iter().enumerate() {
            let mut p = period_at(k as f64 * 1e-3, 0.0, 0.0, feet, [true; 4]);
            p.sensors.legs[2].toe_contact = *closed;
            // Rolled right side down by 0.25 rad at the fourth sample only.
            if k == 3 {
                p.truth.orientation = [(0.125f64).sin(), 0.0, 0.0, (0.125f64).cos()];
            }
            m.add(&p);
        }
        let r = m.finish();
        assert_eq!(r.stumbles, 2);
        assert!(
            (r.max_roll - 0.25).abs() < 1e-12 && r.max_pitch < 1e-12,
            "{r:?}"
        );
        assert!((r.mean_wsm.unwrap() - 0.5).abs() < 1e-12);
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
}
