//! The cross-check path: mass matrix by the composite-rigid-body algorithm, bias forces by recursive Newton–Euler,
//! and a dense Cholesky solve. Slower than [`super::ArticulatedBodies`], but built from different equations, so an
//! agreement between the two tests both.

use nalgebra::{DMatrix, DVector, Vector3};

use super::{Acceleration, Kinematics, velocity_dimension};
use crate::model::Model;
use crate::spatial::{Force, Motion, RigidInertia, cross_force, spatial};

/// The velocity columns of body `i`: six for the free base, one for a joint.
pub(super) fn columns(model: &Model, i: usize) -> std::ops::Range<usize> {
    if model.is_floating() {
        if i == 0 { 0..6 } else { 5 + i..6 + i }
    } else {
        i..i + 1
    }
}

/// The velocity column of model joint `j` (after the free base's six, if there is one).
pub fn column_of_joint(model: &Model, j: usize) -> usize {
    columns(model, model.joint_body[j]).start
}

/// Motion subspace of body `i`: six unit twists for the free base, the joint's axis otherwise.
pub(super) fn subspace(model: &Model, kin: &Kinematics, i: usize) -> impl Iterator<Item = Motion> {
    let free = model.bodies[i].joint.is_none();
    let joint_axis = kin.subspace[i];
    (0..if free { 6 } else { 1 }).map(move |k| {
        if free {
            let mut e = Motion::zeros();
            e[k] = 1.0;
            e
        } else {
            joint_axis
        }
    })
}

/// The joint-space mass matrix H(q).
pub fn mass_matrix(model: &Model, kin: &Kinematics) -> DMatrix<f64> {
    let dim = velocity_dimension(model);
    let mut h = DMatrix::zeros(dim, dim);
    mass_matrix_into(model, kin, &mut Vec::new(), &mut h);
    h
}

/// [`mass_matrix`] into a caller's buffers (`composite` is scratch), so a per-step caller allocates nothing.
pub(super) fn mass_matrix_into(
    model: &Model,
    kin: &Kinematics,
    composite: &mut Vec<RigidInertia>,
    h: &mut DMatrix<f64>,
) {
    let n = model.bodies.len();
    composite.clear();
    composite.extend(model.bodies.iter().map(|b| b.inertia));
    // Composites in the mass/centre/inertia form: far cheaper to move up the tree than 6×6 products.
    for i in (0..n).rev() {
        if let Some(p) = model.bodies[i].parent {
            let c = composite[i].expressed_in_parent(&kin.x_up[i]);
            composite[p] = composite[p].combined(&c);
        }
    }
    h.fill(0.0);
    let mut forces = [Force::zeros(); 6];
    for (i, composite) in composite.iter().enumerate() {
        let cols_i = columns(model, i);
        let k_i = cols_i.len();
        let inertia = composite.matrix();
        for (a, s) in subspace(model, kin, i).enumerate() {
            forces[a] = inertia * s;
        }
        for (a, f) in forces[..k_i].iter().enumerate() {
            for (b, s) in subspace(model, kin, i).enumerate() {
                h[(cols_i.start + b, cols_i.start + a)] = s.dot(f);
            }
        }
        if let Some(j) = &model.bodies[i].joint {
            h[(cols_i.start, cols_i.start)] += j.armature;
        }
        let mut j = i;
        while let Some(p) = model.bodies[j].parent {
            for f in forces[..k_i].iter_mut() {
                *f = kin.x_up[j].inv_apply_force(f);
            }
            j = p;
            let cols_j = columns(model, j);
            for (a, f) in forces[..k_i].iter().enumerate() {
                for (b, s) in subspace(model, kin, j).enumerate() {
                    let v = s.dot(f);
                    h[(cols_j.start + b, cols_i.start + a)] = v;
                    h[(cols_i.start + a, cols_j.start + b)] = v;
                }
            }
        }
    }
}

/// Generalized bias forces C(q, q̇) (Coriolis, centrifugal, gravity, external) by Newton–Euler with zero
/// acceleration.
pub fn bias_forces(
    model: &Model,
    kin: &Kinematics,
    external: &[Force],
    gravity: &Vector3<f64>,
) -> DVector<f64> {
    let n = model.bodies.len();
    let mut acc = vec![Motion::zeros(); n];
    let mut force = vec![Force::zeros(); n];
    for i in 0..n {
        let body = &model.bodies[i];
        let a = match body.parent {
            Some(p) => kin.x_up[i].apply_motion(&acc[p]) + kin.bias[i],
            None => kin.bias[i],
        };
        acc[i] = a;
        let inertia = body.inertia.matrix();
        let v = &kin.velocity[i];
        let g_body = kin.pose[i].rotation.transpose() * gravity;
        let weight = spatial(
            body.inertia.com.cross(&(g_body * body.inertia.mass)),
            g_body * body.inertia.mass,
        );
        let mut f = inertia * a + cross_force(v, &(inertia * v)) - weight;
        if let Some(e) = external.get(i) {
            f -= e;
        }
        force[i] = f;
    }
    let mut c = DVector::zeros(velocity_dimension(model));
    for i in (0..n).rev() {
        for (k, s) in subspace(model, kin, i).enumerate() {
            c[columns(model, i).start + k] = s.dot(&force[i]);
        }
        if let Some(p) = model.bodies[i].parent {
            let f = kin.x_up[i].inv_apply_force(&force[i]);
            force[p] += f;
        }
    }
    c
}

/// Forward dynamics through H q̈ = τ − C. The free base gets no generalized force.
pub fn forward_dynamics_crba(
    model: &Model,
    kin: &Kinematics,
    tau: &[f64],
    external: &[Force],
    gravity: &Vector3<f64>,
) -> Acceleration {
    let h = mass_matrix(model, kin);
    let c = bias_forces(model, kin, external, gravity);
    let base = if model.is_floating() { 6 } else { 0 };
    let mut rhs = -c;
    for (j, t) in tau.iter().enumerate() {
        rhs[base + j] += t;
    }
    let qdd = h
        .cholesky()
        .expect("the mass matrix of bodies with mass is positive definite")
        .solve(&rhs);
    Acceleration {
        base: if base == 6 {
            Motion::from_iterator(qdd.rows(0, 6).iter().copied())
        } else {
            Motion::zeros()
        },
        qdd: qdd
            .rows(base, model.joint_count())
            .iter()
            .copied()
            .collect(),
    }
}
