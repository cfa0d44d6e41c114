//! Pinocchio's conventions for a free-flyer model, at the boundary with external checks.
//!
//! Pinocchio (`pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())`) orders q as base position, base
//! quaternion (x, y, z, w), joints; v as base linear then angular velocity, both in the base frame, then joint
//! rates; and its forward dynamics returns the time derivative of v. Internally this crate keeps the base twist as
//! (ω, v), so only the halves swap here.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::dynamics::{Acceleration, ArticulatedBodies, Kinematics, State};
use crate::error::KeyError;
use crate::model::Model;
use crate::spatial::{Motion, spatial};

/// A state in Pinocchio's coordinates; `tau` holds one force per joint (the base is unactuated).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PinocchioState {
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub tau: Vec<f64>,
}

impl PinocchioState {
    /// Converts to the internal state, checking lengths and finiteness (`which` names the state in errors).
    pub fn to_state(&self, model: &Model, which: &str) -> Result<State, KeyError> {
        let nj = model.joint_count();
        let bad = |reason: String| KeyError {
            key: which.to_string(),
            reason,
        };
        if !model.is_floating() {
            return Err(bad(
                "Pinocchio's free-flyer convention needs a model with a free base".into(),
            ));
        }
        for (name, v, n) in [
            ("q", &self.q, nj + 7),
            ("qd", &self.qd, nj + 6),
            ("tau", &self.tau, nj),
        ] {
            if v.len() != n {
                return Err(bad(format!(
                    "{name} needs {n} values for this robot, got {}",
                    v.len()
                )));
            }
            if let Some(k) = v.iter().position(|x| !x.is_finite()) {
                return Err(bad(format!("{name}[{k}] is {}", v[k])));
            }
        }
        let quat = Quaternion::new(self.q[6], self.q[3], self.q[4], self.q[5]);
        let norm = quat.norm();
        if (norm - 1.0).abs() > 1e-6 {
            return Err(bad(format!(
                "the base quaternion q[3..7] must have unit norm, got {norm}"
            )));
        }
        Ok(State {
            position: Vector3::new(self.q[0], self.q[1], self.q[2]),
            orientation: UnitQuaternion::from_quaternion(quat),
            twist: spatial(
                Vector3::new(self.qd[3], self.qd[4], self.qd[5]),
                Vector3::new(self.qd[0], self.qd[1], self.qd[2]),
            ),
            q: self.q[7..].to_vec(),
            qd: self.qd[6..].to_vec(),
        })
    }
}

/// The rigid-body forward dynamics alone (no contact, springs, damping or limits), in Pinocchio's coordinates.
pub fn forward_dynamics(
    model: &Model,
    state: &PinocchioState,
    gravity: &Vector3<f64>,
    which: &str,
) -> Result<Vec<f64>, KeyError> {
    let s = state.to_state(model, which)?;
    let mut kin = Kinematics::new(model);
    kin.update(model, &s);
    let mut out = Acceleration {
        base: Motion::zeros(),
        qdd: Vec::new(),
    };
    ArticulatedBodies::new(model).forward(model, &kin, &state.tau, &[], gravity, &mut out);
    let mut qdd = Vec::with_capacity(model.joint_count() + 6);
    qdd.extend_from_slice(&out.base.as_slice()[3..6]);
    qdd.extend_from_slice(&out.base.as_slice()[0..3]);
    qdd.extend_from_slice(&out.qdd);
    Ok(qdd)
}
