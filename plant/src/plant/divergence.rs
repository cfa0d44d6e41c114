//! The divergence check, the pipeline's last stage: a non-finite state, joint motion or a trunk twist beyond any
//! physical one, or a penetration deeper than the contact model holds stops the run, named.

use super::Plant;
use crate::error::Divergence;

impl Plant {
    /// The first quantity of the new state that no physical motion reaches, named with its body and time.
    pub(super) fn check_divergence(&self) -> Result<(), Divergence> {
        let s = &self.now.state;
        let model = &self.robot.model;
        let trunk = &model.bodies[model.root_body()].name;
        let diverged = |body: &str, quantity: &str, value: f64, reason: &str| Divergence {
            time: self.now.time,
            body: body.to_string(),
            quantity: quantity.to_string(),
            value,
            reason: reason.to_string(),
        };
        let base = [
            ("trunk position", s.position.norm()),
            ("trunk orientation", s.orientation.coords.norm()),
            ("trunk twist", s.twist.norm()),
        ];
        for (quantity, v) in base {
            if !v.is_finite() {
                return Err(diverged(trunk, quantity, v, "not finite"));
            }
        }
        for (j, joint) in model.joints().enumerate() {
            for (quantity, v, limit) in [("position", s.q[j], 1e3), ("rate", s.qd[j], 1e3)] {
                if !v.is_finite() || v.abs() > limit {
                    return Err(diverged(
                        &joint.name,
                        &format!("joint {quantity}"),
                        v,
                        "not finite or beyond any physical motion",
                    ));
                }
            }
        }
        let speed = s.twist.norm();
        if speed > 1e3 {
            return Err(diverged(
                trunk,
                "trunk twist",
                speed,
                "beyond any physical motion: the contact springs are too stiff for the step",
            ));
        }
        for (c, f) in self.robot.contacts.iter().zip(&self.contacts) {
            if f.depth > self.terrain.spec.material.max_penetration {
                return Err(diverged(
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
