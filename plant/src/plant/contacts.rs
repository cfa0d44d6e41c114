//! Kinematics and contact springs of the new state: poses and twists, then each contact sphere against the terrain
//! through the force law of [`crate::contact`] (writes `kin`, `contacts`, `external`; the stick anchors and entry
//! faces move on).

use super::Plant;
use crate::contact::contact_force;
use crate::spatial::{Force, spatial};

impl Plant {
    /// Kinematics and contact springs of the current state; the contact anchors move on.
    pub(super) fn sense_contacts(&mut self) {
        self.kin.update(&self.robot.model, &self.now.state);
        self.now.anchors.clone_from(&self.anchors);
        self.now.entries.clone_from(&self.entries);
        self.contact_forces(true);
    }

    /// Each contact sphere's force at the current kinematics, into `contacts` and, as body wrenches, `external`.
    /// With `commit` the anchors and entry faces move on; RK4's trial states hold them (`commit` false).
    pub(super) fn contact_forces(&mut self, commit: bool) {
        self.external.iter_mut().for_each(|f| *f = Force::zeros());
        if !self.config.contacts {
            return;
        }
        let material = &self.terrain.spec.material;
        for (k, c) in self.robot.contacts.iter().enumerate() {
            let pose = &self.kin.pose[c.body];
            let center = pose.point_to_world(&c.position);
            let (touch, entry) = self.terrain.touch_from(&center, c.radius, self.entries[k]);
            let point = touch.map_or(center, |t| center - t.normal * c.radius);
            let velocity = self.kin.point_velocity(c.body, &point);
            let (force, anchor) = contact_force(
                material,
                touch,
                &center,
                c.radius,
                &velocity,
                self.anchors[k],
            );
            if commit {
                self.anchors[k] = anchor;
                self.entries[k] = entry;
            }
            if force.active {
                let f_body = pose.rotation.transpose() * force.force;
                let r_body = pose.rotation.transpose() * (force.point - pose.origin);
                self.external[c.body] += spatial(r_body.cross(&f_body), f_body);
            }
            self.contacts[k] = force;
        }
    }
}
