//! Implicit damping: the stage that assembles the joint and contact dampers of the current state and hands them to
//! [`crate::dynamics::ImplicitDamping`], whose solve is the math (reads `kin`, `contacts`; rewrites `acc`).

use nalgebra::Vector3;

use super::Plant;
use crate::spatial::{Motion, angular, linear, spatial};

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
        // The dampers resist the change of velocity the step makes, and the base's is its origin's own
        // acceleration (`integrate_semi_implicit` steps it in the world): the twist's derivative plus the turning
        // of its frame. Solved on the twist's derivative alone, the turning would be damped as if it were a change,
        // and a ball rolling at 10 rad/s sank 1 % deeper than its weight presses it.
        let turning = if model.is_floating() {
            spatial(Vector3::zeros(), angular(&s.twist).cross(&linear(&s.twist)))
        } else {
            Motion::zeros()
        };
        self.acc.base += turning;
        self.implicit.apply(model, &self.kin, h, &mut self.acc);
        self.acc.base -= turning;
    }
}
