//! Actuation, the pipeline's first stage: the joint forces of the current state (reads the state, the held command
//! and the settings; writes `tau`).

use super::Plant;

impl Plant {
    /// Joint forces: held command + passive spring–damper + gear-train friction + limit penalty.
    pub(super) fn actuate(&mut self) {
        let s = &self.now.state;
        for (j, joint) in self.robot.model.joints().enumerate() {
            let (q, qd) = (s.q[j], s.qd[j]);
            let mut tau = self.now.command[j] - joint.stiffness * (q - joint.rest);
            if self.config.joint_damping {
                // Written so a joint without friction gets exactly the viscous term it had before.
                tau -= joint.damping * qd - joint.friction_torque(qd);
            }
            let over = joint.beyond_limits(q);
            if over != 0.0 {
                tau -= self.config.joint_limit_stiffness * over;
                // Damp only motion further into the limit, so leaving it is not held back.
                if self.config.joint_damping && over * qd > 0.0 {
                    tau -= self.config.joint_limit_damping * qd;
                }
            }
            self.tau[j] = tau;
        }
    }
}
