//! The ground truth behind the sensors, read from the current state's kinematics and contacts.

use nalgebra::Vector3;
use serde::Serialize;

use super::Plant;
use crate::dynamics::{gravitational_energy, kinetic_energy};
use crate::robot::ContactRole;

/// The ground truth of one instant: not available to the controller, recorded for traces and metrics.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroundTruth {
    pub time: f64,
    pub position: [f64; 3],
    /// Trunk orientation quaternion (x, y, z, w).
    pub orientation: [f64; 4],
    /// Trunk origin velocity, world.
    pub linear_velocity: [f64; 3],
    /// Trunk angular velocity, world.
    pub angular_velocity: [f64; 3],
    pub center_of_mass: [f64; 3],
    pub kinetic_energy: f64,
    pub potential_energy: f64,
    /// Every contact sphere's state (left out of the serialization when emptied: traces carry contacts on their
    /// own channel at a display rate).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub contacts: Vec<ContactTruth>,
    /// Centre of each leg's toe sphere (LF, LH, RF, RH), world, whether touching or not.
    pub feet: [[f64; 3]; 4],
    /// A trunk contact sphere touches the ground.
    pub body_touches_ground: bool,
    /// A knee contact sphere touches the ground: the robot kneels, which toe-contact figures cannot see.
    pub knee_touches_ground: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ContactTruth {
    pub name: String,
    pub active: bool,
    pub point: [f64; 3],
    pub force: [f64; 3],
    pub slipping: bool,
}

impl Plant {
    /// The truth behind the sensors.
    pub fn ground_truth(&self) -> GroundTruth {
        let model = &self.robot.model;
        let trunk = model.root_body();
        let pose = &self.kin.pose[trunk];
        let q = pose.quaternion();
        let v = self.kin.point_velocity(trunk, &pose.origin);
        let w = self.kin.angular_velocity_world(trunk);
        let mass = model.total_mass();
        let com = model
            .bodies
            .iter()
            .zip(&self.kin.pose)
            .map(|(b, p)| p.point_to_world(&b.inertia.com) * b.inertia.mass)
            .sum::<Vector3<f64>>()
            / mass;
        let k_limit = self.config.joint_limit_stiffness;
        let springs: f64 = model
            .joints()
            .zip(&self.now.state.q)
            .map(|(j, &q)| {
                0.5 * j.stiffness * (q - j.rest).powi(2)
                    + 0.5 * k_limit * j.beyond_limits(q).powi(2)
            })
            .sum();
        let contacts: Vec<ContactTruth> = self
            .robot
            .contacts
            .iter()
            .zip(&self.contacts)
            .map(|(c, f)| ContactTruth {
                name: c.name.clone(),
                active: f.active,
                point: f.point.into(),
                force: f.force.into(),
                slipping: f.slipping,
            })
            .collect();
        let touches = |role: ContactRole| {
            self.robot
                .contacts
                .iter()
                .zip(&self.contacts)
                .any(|(c, f)| c.role == role && f.active)
        };
        let mut feet = [[0.0; 3]; 4];
        for c in self
            .robot
            .contacts
            .iter()
            .filter(|c| c.role == ContactRole::Foot)
        {
            if let Some(leg) = c.leg {
                feet[leg.index()] = self.kin.pose[c.body].point_to_world(&c.position).into();
            }
        }
        GroundTruth {
            time: self.now.time,
            position: pose.origin.into(),
            orientation: [q.i, q.j, q.k, q.w],
            linear_velocity: v.into(),
            angular_velocity: w.into(),
            center_of_mass: com.into(),
            kinetic_energy: kinetic_energy(model, &self.kin, &self.now.state.qd),
            potential_energy: gravitational_energy(model, &self.kin, &self.gravity) + springs,
            contacts,
            feet,
            body_touches_ground: touches(ContactRole::Body),
            knee_touches_ground: touches(ContactRole::Knee),
        }
    }
}
