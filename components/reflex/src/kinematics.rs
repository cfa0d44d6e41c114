//! Planar two-link leg kinematics in the body's sagittal plane, and the one mapping between the robot's hip
//! encoder and the papers' hip angle.
//!
//! Encoder (the conventions of `spinal-msgs`): hip pitch from the downward vertical, toe forward +; knee φ,
//! positive when the shank turns forward of the thigh (knee pointing backward). The shank length runs from the
//! knee to the toe (foot included).
//!
//! The papers' hip angle θ has another zero: θ_paper = θ_encoder + `hip_offset`. The controller converts the
//! sensors once (`Controller::step`, [`LegGeometry::paper_frame`]) and then works in the papers' θ throughout (the
//! tonic stretch response's θ0, Table 1's targets, θ_{C→A}, θ̂_csr); the kinematics below take the papers' θ and
//! undo the offset. Torques are frame-free; the hip pitch servo law's target is converted back to the encoder
//! ([`LegGeometry::encoder_frame`]), where whoever evaluates the law later reads the hip. The knee needs no offset
//! (the papers' stance knee 0.61 rad gives the robot's standing leg length). See components/README.md for the
//! evidence for the offset of each robot.

use serde::{Deserialize, Serialize};
use spinal_msgs::{Attitude, Commands, Leg, LegJoint, Sensors};
use spinal_params::{Key, KeyError};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegGeometry {
    pub thigh: f64,
    pub shank: f64,
    /// θ_paper − θ_encoder, rad: the papers' hip angle of a thigh pointing straight down.
    #[serde(default)]
    pub hip_offset: f64,
}

impl LegGeometry {
    pub fn validate(&self, key: &Key) -> Result<(), KeyError> {
        key.positive("thigh", self.thigh)?;
        key.positive("shank", self.shank)?;
        key.in_range("hip_offset", self.hip_offset, -1.6, 1.6)
    }

    /// The papers' hip angle θ for an encoder reading.
    pub fn paper_hip(&self, encoder: f64) -> f64 {
        encoder + self.hip_offset
    }

    /// The encoder's hip angle for the papers' θ.
    pub fn encoder_hip(&self, paper: f64) -> f64 {
        paper - self.hip_offset
    }

    /// Commands built on [`LegGeometry::paper_frame`] sensors, with every hip pitch servo law's target back in the
    /// encoder's frame: a plant that evaluates the laws on its own sensors (a late period's) reads the encoder.
    /// The torques stay as they were computed (in the papers' frame, equal to the encoder frame's to rounding). A
    /// law with no spring (Patrush's open-loop oscillator torque) has no target to move.
    pub fn encoder_frame(&self, commands: &Commands) -> Commands {
        let mut c = *commands;
        for leg in &mut c.legs {
            let law = &mut leg.laws[LegJoint::HipPitch.index()];
            if law.stiffness != 0.0 {
                law.target = self.encoder_hip(law.target);
            }
        }
        c
    }

    /// The sensors with every hip pitch angle in the papers' θ (rates are unchanged).
    pub fn paper_frame(&self, sensors: &Sensors) -> Sensors {
        let mut s = *sensors;
        for l in &mut s.legs {
            l.hip_pitch.angle = self.paper_hip(l.hip_pitch.angle);
        }
        s
    }

    /// Toe position relative to the hip for the papers' hip angle θ: (forward, down), m.
    pub fn toe(&self, theta: f64, phi: f64) -> (f64, f64) {
        let theta = theta - self.hip_offset;
        (
            self.thigh * theta.sin() + self.shank * (theta + phi).sin(),
            self.thigh * theta.cos() + self.shank * (theta + phi).cos(),
        )
    }

    /// Height of the hip above the toe along the body's vertical, m.
    pub fn hip_toe_height(&self, theta: f64, phi: f64) -> f64 {
        self.toe(theta, phi).1
    }

    /// The knee angle (≥ 0) that puts the toe `height` below the hip for the papers' hip angle `theta`: the
    /// inverse kinematics of seed 003 Table 1 (*). Out of reach, the nearest reachable posture.
    pub fn knee_for_height(&self, theta: f64, height: f64) -> f64 {
        let theta = theta - self.hip_offset;
        let c = ((height - self.thigh * theta.cos()) / self.shank).clamp(-1.0, 1.0);
        (c.acos() - theta).max(0.0)
    }
}

/// The rest of the controller's body schema (the legs are [`LegGeometry`]): where the legs join the trunk and where
/// the centre of mass sits, in the trunk frame (x forward, y left, z up; m). With the joint angles and the
/// vestibular attitude it places the feet and the centre of mass under gravity, for the controller's own wide
/// stability margin (seed 001 §2.2: "WSM is calculated using measured joint angles").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySchema {
    /// The hip pitch axes, legs LF, LH, RF, RH. The hip yaw axis is taken to pass through them (vertical in the
    /// trunk), as on Tekken and Tekken2.
    pub hips: [[f64; 3]; 4],
    /// The whole robot's centre of mass in the trunk frame at the standing pose (its shift as the legs swing is
    /// left out, as the paper leaves out inertia).
    pub center_of_mass: [f64; 3],
    /// The width that normalizes the WSM, m, where the robot's paper names one (Tekken2: "the body width of
    /// Tekken2 (135 mm)", seed 001 eq. 3, its trunk's); without it, the fore hips' lateral distance.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width: Option<f64>,
}

impl BodySchema {
    pub fn validate(&self, key: &Key) -> Result<(), KeyError> {
        for (leg, hip) in Leg::ALL.iter().zip(&self.hips) {
            let name = format!("hips[{}]", leg.index());
            let k = key.child(&name);
            for (axis, v) in ["x", "y", "z"].iter().zip(hip) {
                k.in_range(axis, *v, -2.0, 2.0)?;
            }
            let side_ok = if leg.is_right() {
                hip[1] < 0.0
            } else {
                hip[1] > 0.0
            };
            key.require(
                &name,
                side_ok,
                "a left hip has y > 0 and a right hip y < 0 (y points left)",
            )?;
        }
        let k = key.child("center_of_mass");
        for (axis, v) in ["x", "y", "z"].iter().zip(&self.center_of_mass) {
            k.in_range(axis, *v, -2.0, 2.0)?;
        }
        if let Some(w) = self.width {
            key.positive("width", w)?;
        }
        Ok(())
    }

    /// The width that normalizes the WSM, m (seed 001: "normalized using the body width of Tekken2 (135 mm)"):
    /// `width`, else the lateral distance between the fore hips.
    pub fn body_width(&self) -> f64 {
        self.width
            .unwrap_or((self.hips[Leg::LF.index()][1] - self.hips[Leg::RF.index()][1]).abs())
    }

    /// The toes in the trunk frame from the joint angles of `sensors` (hip pitch in the papers' θ, as the
    /// controller holds them after [`LegGeometry::paper_frame`]; knee; hip yaw).
    pub fn feet(&self, leg: &LegGeometry, sensors: &Sensors) -> [[f64; 3]; 4] {
        Leg::ALL.map(|l| {
            let s = sensors.leg(l);
            let (forward, down) = leg.toe(s.hip_pitch.angle, s.knee.angle);
            let (sy, cy) = s.hip_yaw.angle.sin_cos();
            let hip = self.hips[l.index()];
            [hip[0] + forward * cy, hip[1] + forward * sy, hip[2] - down]
        })
    }

    /// The controller's estimate of the wide stability margin, in body widths: the polygon of the four feet and
    /// the centre of mass from the joint angles, projected along gravity as the vestibular attitude has it.
    pub fn wide_stability_margin(
        &self,
        leg: &LegGeometry,
        sensors: &Sensors,
        attitude: &Attitude,
    ) -> f64 {
        spinal_wsm::wide_stability_margin_in_trunk(
            self.center_of_mass,
            self.feet(leg, sensors),
            attitude.pitch,
            attitude.roll,
            self.body_width(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_kinematics_keeps_the_height() {
        for hip_offset in [0.0, -0.7] {
            let g = LegGeometry {
                thigh: 0.12,
                shank: 0.14,
                hip_offset,
            };
            for theta in [-1.0, -0.6, -0.17, 0.0, 0.3] {
                let theta = theta + hip_offset;
                let phi = g.knee_for_height(theta, 0.155);
                assert!(phi > 0.0);
                assert!(
                    (g.hip_toe_height(theta, phi) - 0.155).abs() < 1e-9,
                    "θ={theta}"
                );
            }
            // Straight leg straight down (encoder 0): full length.
            assert!((g.hip_toe_height(hip_offset, 0.0) - 0.26).abs() < 1e-12);
            assert_eq!(g.knee_for_height(hip_offset, 0.3), 0.0);
        }
    }

    #[test]
    fn the_paper_frame_shifts_only_the_hip_pitch_angles() {
        let g = LegGeometry {
            thigh: 0.12,
            shank: 0.14,
            hip_offset: -0.7,
        };
        let mut s = Sensors::default();
        s.legs[2].hip_pitch.angle = -0.3;
        s.legs[2].hip_pitch.rate = 1.5;
        s.legs[2].knee.angle = 0.61;
        let p = g.paper_frame(&s);
        assert!((p.legs[2].hip_pitch.angle - -1.0).abs() < 1e-15);
        assert_eq!(p.legs[2].hip_pitch.rate, 1.5);
        assert_eq!(p.legs[2].knee, s.legs[2].knee);
        assert_eq!(p.legs[0].hip_pitch.angle, -0.7);
    }

    fn tekken2() -> (LegGeometry, BodySchema) {
        let leg = LegGeometry {
            thigh: 0.111,
            shank: 0.141,
            hip_offset: 0.0,
        };
        let hips = [
            [0.12, 0.0675, -0.055],
            [-0.12, 0.0675, -0.055],
            [0.12, -0.0675, -0.055],
            [-0.12, -0.0675, -0.055],
        ];
        let schema = BodySchema {
            hips,
            center_of_mass: [0.0, 0.0, -0.05],
            width: None,
        };
        (leg, schema)
    }

    #[test]
    fn the_schema_places_the_toes_from_the_joint_angles() {
        let (leg, schema) = tekken2();
        assert!((schema.body_width() - 0.135).abs() < 1e-12);
        let mut s = Sensors::default();
        // Straight legs straight down: the toes under the hips, a leg length below.
        let feet = schema.feet(&leg, &s);
        assert!((feet[Leg::RH.index()][2] - (-0.055 - 0.252)).abs() < 1e-12);
        assert!((feet[Leg::RH.index()][0] + 0.12).abs() < 1e-12);
        // A fore leg swung forward and yawed left: its toe ahead of the hip and to its left.
        let lf = &mut s.legs[Leg::LF.index()];
        lf.hip_pitch.angle = 0.3;
        lf.hip_yaw.angle = 0.2;
        let feet = schema.feet(&leg, &s);
        let reach = 0.252 * 0.3f64.sin();
        assert!((feet[0][0] - (0.12 + reach * 0.2f64.cos())).abs() < 1e-12);
        assert!((feet[0][1] - (0.0675 + reach * 0.2f64.sin())).abs() < 1e-12);
    }

    #[test]
    fn the_estimated_margin_is_the_polygon_under_gravity() {
        let (leg, schema) = tekken2();
        let s = Sensors::default();
        // Level, legs straight down: the centre of mass in the middle of a 0.24 × 0.135 rectangle.
        let level = schema.wide_stability_margin(&leg, &s, &Attitude::default());
        assert!((level - 0.5).abs() < 1e-12, "{level}");
        // Rolled right side down: the centre of mass, above the feet, leans toward the right edge; the margin
        // falls by the lean over the body width.
        let roll = 0.1;
        let rolled = schema.wide_stability_margin(
            &leg,
            &s,
            &Attitude {
                roll,
                ..Default::default()
            },
        );
        let to_right = 0.0675 * roll.cos() - (0.307 - 0.05) * roll.sin();
        assert!((rolled - to_right / 0.135).abs() < 1e-12, "{rolled}");
    }

    #[test]
    fn a_named_width_normalizes_the_margin_instead_of_the_hips_distance() {
        let (leg, mut schema) = tekken2();
        // Hips 25 mm outside a 135 mm trunk: level, legs straight down, the centre of mass 0.0925 m from either side.
        for (l, hip) in schema.hips.iter_mut().enumerate() {
            hip[1] = if Leg::ALL[l].is_right() {
                -0.0925
            } else {
                0.0925
            };
        }
        let level = |schema: &BodySchema| {
            schema.wide_stability_margin(&leg, &Sensors::default(), &Attitude::default())
        };
        assert!((schema.body_width() - 0.185).abs() < 1e-12);
        assert!((level(&schema) - 0.5).abs() < 1e-12);
        schema.width = Some(0.135);
        assert_eq!(schema.body_width(), 0.135);
        assert!((level(&schema) - 0.0925 / 0.135).abs() < 1e-12);
        assert!(schema.validate(&Key::root("body_schema")).is_ok());
        schema.width = Some(0.0);
        assert!(schema.validate(&Key::root("body_schema")).is_err());
    }
}
