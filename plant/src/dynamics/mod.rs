//! Rigid-body dynamics of the tree: kinematics, the articulated-body algorithm (the simulator's path) and the
//! composite-rigid-body algorithm with a Cholesky solve (the cross-check), both O(tree) passes over [`Model::bodies`].
//!
//! Internally the free base's twist is Featherstone's (ω, v) in body coordinates; [`crate::pinocchio`] converts to
//! Pinocchio's (v, ω) at the boundary.

mod aba;
mod crba;
mod damping;
mod kinematics;

pub use aba::{Acceleration, ArticulatedBodies, SingularInertia};
pub use crba::{bias_forces, column_of_joint, forward_dynamics_crba, mass_matrix};
pub use damping::ImplicitDamping;
pub use kinematics::{Kinematics, Pose};

use nalgebra::{UnitQuaternion, Vector3};

use crate::error::KeyError;
use crate::model::{JointKind, Model};
use crate::spatial::{Motion, Transform, axis_angle, spatial};

/// Generalized position and velocity of the tree.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct State {
    /// Free base origin in the world (unused for a planar base).
    pub position: Vector3<f64>,
    /// Free base orientation, body to world.
    pub orientation: UnitQuaternion<f64>,
    /// Free base twist (ω, v) in body coordinates.
    pub twist: Motion,
    /// Joint positions in model joint order (rad or m).
    pub q: Vec<f64>,
    /// Joint rates.
    pub qd: Vec<f64>,
}

impl State {
    pub fn zero(model: &Model) -> State {
        State {
            position: Vector3::zeros(),
            orientation: UnitQuaternion::identity(),
            twist: Motion::zeros(),
            q: vec![0.0; model.joint_count()],
            qd: vec![0.0; model.joint_count()],
        }
    }

    /// Whether the dynamics can step from this state: `model`'s count of joint positions and rates, every value
    /// finite and the orientation a unit quaternion (within [`UNIT_QUATERNION_TOLERANCE`]). A NaN that got in
    /// would only show a step later, as a singular articulated inertia. The key names the field (`q[3]`).
    pub fn check(&self, model: &Model) -> Result<(), KeyError> {
        let n = model.joint_count();
        for (key, values) in [("q", &self.q), ("qd", &self.qd)] {
            if values.len() != n {
                return Err(KeyError::new(
                    key,
                    format!("{} values for a robot with {n} joints", values.len()),
                ));
            }
        }
        let base: [(&str, &[f64]); 3] = [
            ("position", self.position.as_slice()),
            ("orientation", self.orientation.coords.as_slice()),
            ("twist", self.twist.as_slice()),
        ];
        for (key, values) in base
            .into_iter()
            .chain([("q", &self.q[..]), ("qd", &self.qd[..])])
        {
            if let Some(k) = values.iter().position(|v| !v.is_finite()) {
                return Err(KeyError::new(
                    format!("{key}[{k}]"),
                    format!("not finite ({})", values[k]),
                ));
            }
        }
        let norm = self.orientation.coords.norm();
        if (norm - 1.0).abs() > UNIT_QUATERNION_TOLERANCE {
            return Err(KeyError::new(
                "orientation",
                format!("must be a unit quaternion, its norm is {norm}"),
            ));
        }
        Ok(())
    }
}

/// How far a state's orientation quaternion may be from unit length: far above the rounding a long run's
/// integration accumulates (≈ 1e-16 per step), far below a hand-written or corrupted quaternion.
pub const UNIT_QUATERNION_TOLERANCE: f64 = 1e-6;

/// The motion subspace of a single-DoF joint, in the child's coordinates.
pub fn motion_subspace(kind: JointKind, axis: &Vector3<f64>) -> Motion {
    match kind {
        JointKind::Revolute => spatial(*axis, Vector3::zeros()),
        JointKind::Prismatic => spatial(Vector3::zeros(), *axis),
    }
}

/// The transform across a joint at position `q`: from the joint frame to the child body frame.
pub fn joint_transform(kind: JointKind, axis: &Vector3<f64>, q: f64) -> Transform {
    match kind {
        JointKind::Revolute => Transform {
            rot: axis_angle(axis, q).transpose(),
            trans: Vector3::zeros(),
        },
        JointKind::Prismatic => Transform {
            rot: nalgebra::Matrix3::identity(),
            trans: axis * q,
        },
    }
}

/// Number of velocity coordinates: 6 for a free base, plus one per joint.
pub fn velocity_dimension(model: &Model) -> usize {
    model.joint_count() + if model.is_floating() { 6 } else { 0 }
}

#[cfg(test)]
mod tests;

/// Kinetic energy ½ Σ vᵢᵀ Iᵢ vᵢ of the tree, plus ½ Σ armature_j q̇_j² of the rotors (the armature sits on the
/// mass matrix's diagonal, so it stores energy like any other inertia).
pub fn kinetic_energy(model: &Model, kin: &Kinematics, qd: &[f64]) -> f64 {
    let links: f64 = model
        .bodies
        .iter()
        .zip(&kin.velocity)
        .map(|(b, v)| 0.5 * v.dot(&(b.inertia.matrix() * v)))
        .sum();
    let rotors: f64 = model
        .joints()
        .zip(qd)
        .map(|(j, qd)| 0.5 * j.armature * qd * qd)
        .sum();
    links + rotors
}

/// Gravitational potential energy −Σ mᵢ g·cᵢ, zero at the world origin.
pub fn gravitational_energy(model: &Model, kin: &Kinematics, gravity: &Vector3<f64>) -> f64 {
    model
        .bodies
        .iter()
        .zip(&kin.pose)
        .map(|(b, pose)| -b.inertia.mass * gravity.dot(&pose.point_to_world(&b.inertia.com)))
        .sum()
}
