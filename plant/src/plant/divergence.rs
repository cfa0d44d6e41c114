//! The divergence checks. The pipeline's last stage: a non-finite state, joint motion or a trunk twist beyond any
//! physical one, or a penetration deeper than the contact model holds stops the run, named. And before anything is
//! integrated, the first joint force, contact force or acceleration that is not finite, named where it arose: one
//! NaN anywhere reaches every body through the dynamics' coupling, so the state alone would blame the trunk.

use super::Plant;
use crate::error::Divergence;

impl Plant {
    fn diverged(&self, body: &str, quantity: &str, value: f64, reason: &str) -> Divergence {
        Divergence {
            time: self.now.time,
            body: body.to_string(),
            quantity: quantity.to_string(),
            value,
            reason: reason.to_string(),
        }
    }

    /// The first joint force or contact force of the current state that is not finite.
    pub(super) fn check_forces(&self) -> Result<(), Divergence> {
        let model = &self.robot.model;
        if let Some(j) = self.tau.iter().position(|t| !t.is_finite()) {
            let reason = "not finite: the held command, the joint's spring, damper or friction, or its limit";
            return Err(self.diverged(&model.joint(j).name, "joint force", self.tau[j], reason));
        }
        for (c, f) in self.robot.contacts.iter().zip(&self.contacts) {
            if f.force.iter().any(|v| !v.is_finite()) {
                let reason =
                    "not finite: the contact spring met a terrain or state it cannot measure";
                return Err(self.diverged(&c.name, "contact force", f.force.norm(), reason));
            }
        }
        Ok(())
    }

    /// The first acceleration of the dynamics that is not finite, the trunk's first.
    pub(super) fn check_acceleration(&self) -> Result<(), Divergence> {
        let model = &self.robot.model;
        let reason = "not finite: the dynamics of finite forces gave no acceleration";
        if self.acc.base.iter().any(|v| !v.is_finite()) {
            let trunk = &model.bodies[model.root_body()].name;
            return Err(self.diverged(trunk, "trunk acceleration", self.acc.base.norm(), reason));
        }
        if let Some(j) = self.acc.qdd.iter().position(|a| !a.is_finite()) {
            return Err(self.diverged(
                &model.joint(j).name,
                "joint acceleration",
                self.acc.qdd[j],
                reason,
            ));
        }
        Ok(())
    }

    /// The first quantity of the new state that no physical motion reaches, named with its body and time: rates
    /// before positions, since a position runs away only after its rate has.
    pub(super) fn check_divergence(&self) -> Result<(), Divergence> {
        let s = &self.now.state;
        let model = &self.robot.model;
        let trunk = &model.bodies[model.root_body()].name;
        let speed = s.twist.norm();
        if !speed.is_finite() {
            return Err(self.diverged(trunk, "trunk twist", speed, "not finite"));
        }
        let physical = "not finite or beyond any physical motion";
        for (j, joint) in model.joints().enumerate() {
            if !s.qd[j].is_finite() || s.qd[j].abs() > 1e3 {
                return Err(self.diverged(&joint.name, "joint rate", s.qd[j], physical));
            }
        }
        if speed > 1e3 {
            let reason =
                "beyond any physical motion: the contact springs are too stiff for the step";
            return Err(self.diverged(trunk, "trunk twist", speed, reason));
        }
        for (quantity, v) in [
            ("trunk position", s.position.norm()),
            ("trunk orientation", s.orientation.coords.norm()),
        ] {
            if !v.is_finite() {
                return Err(self.diverged(trunk, quantity, v, "not finite"));
            }
        }
        for (j, joint) in model.joints().enumerate() {
            // A continuous joint may turn without bound; a joint with a range cannot go 1000 units past it.
            let bounded = joint.lower.is_finite() || joint.upper.is_finite();
            if !s.q[j].is_finite() || (bounded && s.q[j].abs() > 1e3) {
                return Err(self.diverged(&joint.name, "joint position", s.q[j], physical));
            }
        }
        for (c, f) in self.robot.contacts.iter().zip(&self.contacts) {
            if f.depth > self.terrain.spec.material.max_penetration {
                return Err(self.diverged(
                    &c.name,
                    "penetration",
                    f.depth,
                    "deeper than the contact model holds (material.max_penetration)",
                ));
            }
        }
        Ok(())
    }
}
