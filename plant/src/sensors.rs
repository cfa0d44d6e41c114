//! The robot's sensors (DESIGN.md §3): joint encoders, foot and toe switches (Tekken2 reads its stumbles from the
//! ankle's encoder instead), foot load cells, rate gyros and inclinometers on the IMU link. Noise is drawn from a
//! counter-based stream, so a restored plant reads the same noise as the unbroken run.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::SensorNoise;
use crate::contact::ContactForce;
use crate::dynamics::{Kinematics, State};
use crate::robot::{ContactRole, Robot};
use crate::spatial::angular;
use spinal_msgs::{Inclination, JointReading, Leg, LegJoint, Sensors};

/// Gaussian samples for one sensor reading, determined by the seed and the reading's index.
pub struct NoiseStream {
    rng: ChaCha8Rng,
}

impl NoiseStream {
    pub fn new(seed: u64, reading: u64) -> NoiseStream {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(reading);
        NoiseStream { rng }
    }

    /// A normal sample with standard deviation `sigma` (Box–Muller); no draw when `sigma` is zero.
    pub fn normal(&mut self, sigma: f64) -> f64 {
        if sigma == 0.0 {
            return 0.0;
        }
        let u1: f64 = 1.0 - self.rng.random::<f64>();
        let u2: f64 = self.rng.random::<f64>();
        sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// A foot contact counts as a toe-switch hit when the terrain pushes it backward more than this (cos 60°).
const TOE_SWITCH_BACKWARD: f64 = 0.5;

/// Whether a contact normal closes the toe switch: the terrain pushes the toe back against the direction of travel,
/// as a face ahead of it does. "Back" is read in the level heading (the trunk's forward axis with its pitch taken
/// out), not along the pitched trunk: a trunk pitched 30° nose down would otherwise read ordinary ground under a
/// fore foot as a face ahead, and the stumble reflexes would answer every landing of a steep descent.
fn toe_switch(normal: &Vector3<f64>, trunk_forward: &Vector3<f64>) -> bool {
    let heading = Vector3::new(trunk_forward.x, trunk_forward.y, 0.0);
    // A trunk standing on its nose or tail has no heading: it has fallen, and nothing is ahead.
    match heading.try_normalize(1e-9) {
        Some(ahead) => normal.dot(&ahead) < -TOE_SWITCH_BACKWARD,
        None => false,
    }
}

/// A foot contact closes the foot switch (`foot_contact`, under the sole) on surfaces flatter than this (normal
/// within 60° of vertical).
const FOOT_SWITCH_UPWARD: f64 = 0.5;

#[allow(clippy::too_many_arguments)]
pub fn read(
    robot: &Robot,
    kin: &Kinematics,
    state: &State,
    contacts: &[ContactForce],
    time: f64,
    foot_switch_threshold: f64,
    noise: &SensorNoise,
    draw: &mut NoiseStream,
) -> Sensors {
    let mut sensors = Sensors {
        time,
        ..Default::default()
    };
    let (imu_body, imu_pose) = robot.imu;
    let imu_rotation = kin.pose[imu_body].rotation * imu_pose.orientation();
    let forward = imu_rotation.column(0).into_owned();
    for leg in Leg::ALL {
        let out = &mut sensors.legs[leg.index()];
        for slot in LegJoint::ALL {
            if let Some(j) = robot.leg_joint(leg, slot) {
                *out.joint_mut(slot) = JointReading {
                    angle: state.q[j] + draw.normal(noise.joint_angle),
                    rate: state.qd[j] + draw.normal(noise.joint_rate),
                };
            }
        }
        for (c, f) in robot.contacts.iter().zip(contacts) {
            if c.role != ContactRole::Foot || c.leg != Some(leg) || !f.active {
                continue;
            }
            if f.normal_force > foot_switch_threshold {
                if f.normal.z > FOOT_SWITCH_UPWARD {
                    out.foot_contact = true;
                }
                if toe_switch(&f.normal, &forward) {
                    out.toe_contact = true;
                }
            }
            out.foot_load += f.normal_force;
        }
        // The ankle's encoder as the stumble sensor, in place of the toe switch: a toe held back (by a face, a pebble
        // or the ground's friction) while the leg moves on bends the passive ankle toe-back, the negative direction.
        if let Some(bend) = robot.stumble_ankle {
            out.toe_contact = out.ankle.angle < -bend;
        }
        if out.foot_load > 0.0 {
            out.foot_load = (out.foot_load + draw.normal(noise.foot_load)).max(0.0);
        }
    }
    let w_body = imu_pose.rot * angular(&kin.velocity[imu_body]);
    sensors.gyro = [
        w_body.x + draw.normal(noise.gyro),
        w_body.y + draw.normal(noise.gyro),
        w_body.z + draw.normal(noise.gyro),
    ];
    let tilt = inclination(&imu_rotation);
    sensors.inclinometer = Inclination {
        pitch: tilt.pitch + draw.normal(noise.inclinometer),
        roll: tilt.roll + draw.normal(noise.inclinometer),
    };
    sensors
}

/// Pitch (nose up +) and roll (right side down +) of a frame whose axes are the columns of `rotation`.
pub fn inclination(rotation: &nalgebra::Matrix3<f64>) -> Inclination {
    let x: Vector3<f64> = rotation.column(0).into_owned();
    let pitch = x.z.clamp(-1.0, 1.0).asin();
    let roll = rotation[(2, 1)].atan2(rotation[(2, 2)]);
    Inclination { pitch, roll }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial::axis_angle;

    #[test]
    fn inclination_signs_follow_the_message_conventions() {
        let nose_up = axis_angle(&-Vector3::y(), 0.2);
        assert!((inclination(&nose_up).pitch - 0.2).abs() < 1e-12);
        let right_down = axis_angle(&Vector3::x(), 0.1);
        let i = inclination(&right_down);
        assert!((i.roll - 0.1).abs() < 1e-12 && i.pitch.abs() < 1e-12);
    }

    #[test]
    fn noise_streams_are_reproducible_per_reading() {
        let a: Vec<f64> = (0..4)
            .map(|_| NoiseStream::new(3, 17).normal(1.0))
            .collect();
        assert!(a.windows(2).all(|w| w[0] == w[1]));
        assert_ne!(
            NoiseStream::new(3, 17).normal(1.0),
            NoiseStream::new(3, 18).normal(1.0)
        );
        let mut s = NoiseStream::new(9, 0);
        let samples: Vec<f64> = (0..20000).map(|_| s.normal(0.5)).collect();
        let mean = samples.iter().sum::<f64>() / samples.len() as f64;
        let var = samples.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / samples.len() as f64;
        assert!(
            mean.abs() < 0.02 && (var.sqrt() - 0.5).abs() < 0.02,
            "mean {mean}, sd {}",
            var.sqrt()
        );
    }

    fn pitched(nose_down: f64) -> Vector3<f64> {
        Vector3::new(nose_down.cos(), 0.0, -nose_down.sin())
    }

    #[test]
    fn the_toe_switch_reads_a_face_ahead_at_any_trunk_pitch() {
        let face_ahead = Vector3::new(-1.0, 0.0, 0.0);
        for pitch in [-0.5, 0.0, 0.3, 0.7] {
            assert!(toe_switch(&face_ahead, &pitched(pitch)), "pitch {pitch}");
        }
    }

    #[test]
    fn the_toe_switch_stays_open_on_ground_under_a_pitched_trunk() {
        let ground = Vector3::z();
        // 35° nose down: along the trunk, the ground's normal points back by sin 35° = 0.57, past the threshold.
        assert!(ground.dot(&pitched(0.61)) < -TOE_SWITCH_BACKWARD);
        assert!(!toe_switch(&ground, &pitched(0.61)));
        // A 14° slope up ahead (E17's): pushed back by sin 14° = 0.24, below the threshold.
        let slope = Vector3::new(-(14f64.to_radians().sin()), 0.0, 14f64.to_radians().cos());
        assert!(!toe_switch(&slope, &pitched(-0.24)));
        // A trunk on its nose has no heading.
        assert!(!toe_switch(
            &Vector3::new(-1.0, 0.0, 0.0),
            &pitched(std::f64::consts::FRAC_PI_2)
        ));
    }
}
