//! Implicit damping: the stage that assembles the joint and contact dampers of the current state and hands them to
//! [`crate::dynamics::ImplicitDamping`], whose solve is the math (reads `kin`, `contacts`; rewrites `acc`).

use super::Plant;

impl Plant {
    /// The explicit acceleration becomes the one that takes every damper at the end of the step.
    pub(super) fn damp_implicitly(&mut self, h: f64) {
        let model = &self.robot.model;
        let s = &self.now.state;
        self.implicit.clear();
        if self.config.joint_damping {
            for (j, joint) in model.joints().enumerate() {
                // The friction enters linearized about the step's start rate, like the contact dampers.
                let mut c = joint.damping + joint.friction_slope(s.qd[j]);
                // The limit damper only while moving further in, as in `actuate`.
                let over = joint.beyond_limits(s.q[j]);
                if over != 0.0 && over * s.qd[j] > 0.0 {
                    c += self.config.joint_limit_damping;
                }
                self.implicit.add_joint(model, j, c);
            }
        }
        for (contact, sphere) in self.contacts.iter().zip(&self.robot.contacts) {
            if contact.active {
                self.implicit.add_point(
                    model,
                    &self.kin,
                    sphere.body,
                    &contact.point,
                    &contact.damping,
                );
            }
        }
        self.implicit.apply(model, &self.kin, h, &mut self.acc);
    }
}
