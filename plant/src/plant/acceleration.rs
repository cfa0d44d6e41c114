//! Acceleration: articulated-body forward dynamics of the current state under the joint forces, gravity, the contact
//! wrenches and the held push on the trunk (reads `tau`, `kin`, `external`; writes `acc`).

use nalgebra::Vector3;

use super::Plant;
use crate::error::Divergence;
use crate::spatial::spatial;

impl Plant {
    /// The explicit acceleration of the current state; a singular articulated inertia is a divergence.
    pub(super) fn accelerate(&mut self) -> Result<(), Divergence> {
        // The push joins the contact forces here, where it is used, so it acts from the first internal step after
        // it is held.
        let external = if self.now.trunk_force == [0.0; 3] {
            &self.external
        } else {
            let trunk = self.robot.model.root_body();
            let f_body =
                self.kin.pose[trunk].rotation.transpose() * Vector3::from(self.now.trunk_force);
            let com = self.robot.model.bodies[trunk].inertia.com;
            self.pushed.clone_from(&self.external);
            self.pushed[trunk] += spatial(com.cross(&f_body), f_body);
            &self.pushed
        };
        self.aba
            .try_forward(
                &self.robot.model,
                &self.kin,
                &self.tau,
                external,
                &self.gravity,
                &mut self.acc,
            )
            .map_err(|singular| Divergence {
                time: self.now.time,
                body: self.robot.model.bodies[singular.body].name.clone(),
                quantity: "articulated inertia (smallest diagonal entry)".into(),
                value: singular.smallest_diagonal,
                reason: "not positive definite: no acceleration solves the dynamics".into(),
            })
    }
}
