//! Linearly implicit damping for the semi-implicit Euler step.
//!
//! The light passive feet make the contact dampers the stiffest terms in the system: Hunt–Crossley damping through
//! the toe lever acts on the foot's 1e-5 kg m² about the ankle with a rate c/I that an explicit velocity update at
//! the 2e-4 s step cannot follow (it overshoots once h·c/I passes 2). Taking the damping forces at the *end* of the
//! step, linearized, removes that limit without changing the equations being solved:
//!
//! M (v₁ − v₀) = h f(v₀) − h D (v₁ − v₀)  ⇒  (M + h D) Δv = h M a₀,
//!
//! where a₀ is the explicit acceleration from the articulated-body pass and D = −∂f/∂q̇ collects the contact
//! dampers (Jᵀ C J per touching sphere) and the joint dampers (diagonal). Like MuJoCo's `implicitfast`, only the
//! damping is implicit, and D is kept symmetric so M + h D stays positive definite for a Cholesky solve. The scheme
//! stays first order and converges to the same trajectories as the explicit step when h → 0.

use nalgebra::{DMatrix, Matrix3, Vector3};

use super::crba::{columns, mass_matrix_into, subspace};
use super::{Acceleration, Kinematics, velocity_dimension};
use crate::model::Model;
use crate::spatial::{RigidInertia, angular, linear};

/// The damping matrix D of one step, assembled term by term, and the solve that uses it. Every term couples a
/// coordinate only with its ancestors in the tree, so M + h D keeps the mass matrix's branch-induced sparsity and
/// factors as Lᵀ L in O(n·depth²) (Featherstone, RBDA §6.5) instead of a dense Cholesky.
#[derive(Clone, Debug)]
pub struct ImplicitDamping {
    damping: DMatrix<f64>,
    /// M + h D, then its factor L in place.
    system: DMatrix<f64>,
    /// Scratch of the composite-rigid-body pass.
    composite: Vec<RigidInertia>,
    /// The parent of each velocity coordinate in the tree (the free base's six chained in order).
    parent: Vec<Option<usize>>,
    /// Scratch: the non-zero columns of one point Jacobian (velocity column, world velocity per unit rate).
    jacobian: Vec<(usize, Vector3<f64>)>,
    explicit: Vec<f64>,
    correction: Vec<f64>,
}

impl ImplicitDamping {
    pub fn new(model: &Model) -> ImplicitDamping {
        let n = velocity_dimension(model);
        let mut parent = vec![None; n];
        for (i, body) in model.bodies.iter().enumerate() {
            let cols = columns(model, i);
            let mut above = body.parent.map(|p| columns(model, p).end - 1);
            for c in cols {
                parent[c] = above;
                above = Some(c);
            }
        }
        ImplicitDamping {
            damping: DMatrix::zeros(n, n),
            system: DMatrix::zeros(n, n),
            composite: Vec::with_capacity(model.bodies.len()),
            parent,
            jacobian: Vec::new(),
            explicit: vec![0.0; n],
            correction: vec![0.0; n],
        }
    }

    pub fn clear(&mut self) {
        self.damping.fill(0.0);
    }

    /// A viscous damper `c` (N m s/rad or N s/m) on joint `j` (model joint order).
    pub fn add_joint(&mut self, model: &Model, j: usize, c: f64) {
        let column = j + if model.is_floating() { 6 } else { 0 };
        self.damping[(column, column)] += c;
    }

    /// A damper on a point of body `body` at `world_point`: `c` is −∂force/∂velocity of the point, world
    /// coordinates (symmetric). Adds Jᵀ c J, J the point's velocity Jacobian.
    pub fn add_point(
        &mut self,
        model: &Model,
        kin: &Kinematics,
        body: usize,
        world_point: &Vector3<f64>,
        c: &Matrix3<f64>,
    ) {
        self.jacobian.clear();
        let mut i = Some(body);
        while let Some(b) = i {
            let pose = &kin.pose[b];
            let lever = world_point - pose.origin;
            let start = columns(model, b).start;
            for (k, s) in subspace(model, kin, b).enumerate() {
                let w = pose.rotation * angular(&s);
                let v = pose.rotation * linear(&s);
                self.jacobian.push((start + k, v + w.cross(&lever)));
            }
            i = model.bodies[b].parent;
        }
        for &(a, ja) in &self.jacobian {
            let cja = c * ja;
            for &(b, jb) in &self.jacobian {
                self.damping[(b, a)] += jb.dot(&cja);
            }
        }
    }

    /// Replaces the explicit acceleration `acc` by the implicit one, a = (M + h D)⁻¹ M a₀ = a₀ − (M + h D)⁻¹ h D a₀,
    /// so that `v + h a` is the linearly implicit velocity update.
    pub fn apply(&mut self, model: &Model, kin: &Kinematics, h: f64, acc: &mut Acceleration) {
        let n = self.parent.len();
        let base = n - acc.qdd.len();
        for (k, a) in self.explicit.iter_mut().enumerate() {
            *a = if k < base {
                acc.base[k]
            } else {
                acc.qdd[k - base]
            };
        }
        mass_matrix_into(model, kin, &mut self.composite, &mut self.system);
        // D has the tree's pattern: each coordinate couples only with itself and its ancestors (and symmetrically).
        self.correction.fill(0.0);
        for k in 0..n {
            let d = self.damping[(k, k)];
            self.system[(k, k)] += h * d;
            self.correction[k] += h * d * self.explicit[k];
            let mut i = self.parent[k];
            while let Some(a) = i {
                let d = self.damping[(k, a)];
                self.system[(k, a)] += h * d;
                self.system[(a, k)] += h * d;
                self.correction[k] += h * d * self.explicit[a];
                self.correction[a] += h * d * self.explicit[k];
                i = self.parent[a];
            }
        }
        self.factor();
        self.solve_correction();
        for k in 0..base {
            acc.base[k] = self.explicit[k] - self.correction[k];
        }
        for (j, q) in acc.qdd.iter_mut().enumerate() {
            *q = self.explicit[base + j] - self.correction[base + j];
        }
    }

    /// M + h D = Lᵀ L in place (the lower triangle holds L), visiting only each coordinate's ancestors.
    fn factor(&mut self) {
        let (a, parent) = (&mut self.system, &self.parent);
        for k in (0..parent.len()).rev() {
            let pivot = a[(k, k)].sqrt();
            a[(k, k)] = pivot;
            let mut i = parent[k];
            while let Some(ii) = i {
                a[(k, ii)] /= pivot;
                i = parent[ii];
            }
            let mut i = parent[k];
            while let Some(ii) = i {
                let mut j = Some(ii);
                while let Some(jj) = j {
                    a[(ii, jj)] -= a[(k, ii)] * a[(k, jj)];
                    j = parent[jj];
                }
                i = parent[ii];
            }
        }
    }

    /// `correction` ← (Lᵀ L)⁻¹ `correction`.
    fn solve_correction(&mut self) {
        let (l, parent, x) = (&self.system, &self.parent, &mut self.correction);
        for k in (0..parent.len()).rev() {
            x[k] /= l[(k, k)];
            let mut i = parent[k];
            while let Some(ii) = i {
                x[ii] -= l[(k, ii)] * x[k];
                i = parent[ii];
            }
        }
        for k in 0..parent.len() {
            let mut i = parent[k];
            while let Some(ii) = i {
                x[k] -= l[(k, ii)] * x[ii];
                i = parent[ii];
            }
            x[k] /= l[(k, k)];
        }
    }
}
