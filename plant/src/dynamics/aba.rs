//! The articulated-body algorithm on a free or world-attached root (RBDA §7.3 and §9.3), O(n) in the bodies.
//!
//! Gravity enters as a force on each body rather than as a fictitious base acceleration, so the free base's
//! acceleration comes out as the true spatial acceleration, which is the time derivative of its body-frame twist.

use nalgebra::{Matrix6, Vector3, Vector6};

use super::Kinematics;
use crate::model::Model;
use crate::spatial::{Force, Motion, cross_force, spatial};

/// The output of forward dynamics.
#[derive(Clone, Debug, PartialEq)]
pub struct Acceleration {
    /// Free base spatial acceleration (ω̇, v̇) in body coordinates (zero for a world-attached root).
    pub base: Motion,
    /// Joint accelerations in model joint order.
    pub qdd: Vec<f64>,
}

/// Scratch space for the articulated-body passes, allocated once per model.
#[derive(Clone, Debug)]
pub struct ArticulatedBodies {
    inertia: Vec<Matrix6<f64>>,
    bias_force: Vec<Force>,
    u_vec: Vec<Vector6<f64>>,
    d: Vec<f64>,
    u: Vec<f64>,
    acc: Vec<Motion>,
    /// Each body's own spatial inertia about its origin, precomputed.
    rigid: Vec<Matrix6<f64>>,
}

impl ArticulatedBodies {
    pub fn new(model: &Model) -> ArticulatedBodies {
        let n = model.bodies.len();
        ArticulatedBodies {
            inertia: vec![Matrix6::zeros(); n],
            bias_force: vec![Force::zeros(); n],
            u_vec: vec![Vector6::zeros(); n],
            d: vec![0.0; n],
            u: vec![0.0; n],
            acc: vec![Motion::zeros(); n],
            rigid: model.bodies.iter().map(|b| b.inertia.matrix()).collect(),
        }
    }

    /// Forward dynamics: accelerations from joint forces `tau` (model joint order), external forces on each body
    /// (`external[i]` in body `i` coordinates about its origin; empty slice for none) and world gravity. A
    /// singular articulated inertia (a state or force that is not finite) leaves NaN accelerations, which the
    /// caller's own checks meet; [`ArticulatedBodies::try_forward`] says which body.
    pub fn forward(
        &mut self,
        model: &Model,
        kin: &Kinematics,
        tau: &[f64],
        external: &[Force],
        gravity: &Vector3<f64>,
        out: &mut Acceleration,
    ) {
        if self
            .try_forward(model, kin, tau, external, gravity, out)
            .is_err()
        {
            out.base = Motion::repeat(f64::NAN);
            out.qdd.iter_mut().for_each(|a| *a = f64::NAN);
        }
    }

    /// [`ArticulatedBodies::forward`], or the body whose articulated inertia is not positive definite (then `out`
    /// is not a solution).
    pub fn try_forward(
        &mut self,
        model: &Model,
        kin: &Kinematics,
        tau: &[f64],
        external: &[Force],
        gravity: &Vector3<f64>,
        out: &mut Acceleration,
    ) -> Result<(), SingularInertia> {
        let n = model.bodies.len();
        for i in 0..n {
            let inertia = &self.rigid[i];
            let v = &kin.velocity[i];
            let b = &model.bodies[i].inertia;
            let g_body = kin.pose[i].rotation.transpose() * gravity;
            let weight = spatial(b.com.cross(&(g_body * b.mass)), g_body * b.mass);
            let mut p = cross_force(v, &(inertia * v)) - weight;
            if let Some(f) = external.get(i) {
                p -= f;
            }
            self.inertia[i] = *inertia;
            self.bias_force[i] = p;
        }
        let offset = if model.is_floating() { 1 } else { 0 };
        for i in (0..n).rev() {
            let body = &model.bodies[i];
            if body.joint.is_none() {
                continue;
            }
            let s = &kin.subspace[i];
            let ia = self.inertia[i];
            let u_vec = ia * s;
            let d = s.dot(&u_vec) + body.joint.as_ref().map_or(0.0, |j| j.armature);
            let u = tau[i - offset] - s.dot(&self.bias_force[i]);
            self.u_vec[i] = u_vec;
            self.d[i] = d;
            self.u[i] = u;
            if let Some(p) = body.parent {
                let ia_art = ia - u_vec * u_vec.transpose() / d;
                let pa = self.bias_force[i] + ia_art * kin.bias[i] + u_vec * (u / d);
                let x = &kin.x_up[i];
                self.inertia[p] += x.inertia_to_parent(&ia_art);
                self.bias_force[p] += x.inv_apply_force(&pa);
            }
        }
        out.base = Motion::zeros();
        out.qdd.resize(model.joint_count(), 0.0);
        for i in 0..n {
            let body = &model.bodies[i];
            match body.parent {
                None if body.joint.is_none() => {
                    // A free base with mass has a positive-definite articulated inertia; a NaN or infinite
                    // state does not.
                    let Some(chol) = self.inertia[i].cholesky() else {
                        return Err(SingularInertia {
                            body: i,
                            smallest_diagonal: self.inertia[i].diagonal().min(),
                        });
                    };
                    self.acc[i] = -chol.solve(&self.bias_force[i]);
                    out.base = self.acc[i];
                }
                parent => {
                    // A world-attached root accelerates from rest: the world does not move.
                    let a_parent =
                        parent.map_or(Motion::zeros(), |p| kin.x_up[i].apply_motion(&self.acc[p]));
                    let a = a_parent + kin.bias[i];
                    let qdd = (self.u[i] - self.u_vec[i].dot(&a)) / self.d[i];
                    self.acc[i] = a + kin.subspace[i] * qdd;
                    out.qdd[i - offset] = qdd;
                }
            }
        }
        Ok(())
    }
}

/// The articulated inertia of a free base that is not positive definite, so no acceleration solves the dynamics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SingularInertia {
    /// Index of the body in [`Model::bodies`].
    pub body: usize,
    /// The inertia's smallest diagonal entry (NaN for a state that is not finite).
    pub smallest_diagonal: f64,
}
