//! Kinematics and contact springs of the new state: poses and twists, then each contact sphere against the terrain
//! through the force law of [`crate::contact`] (writes `kin`, `contacts`, `external`; the elastic slips and entry
//! faces move on).

use super::Plant;
use crate::contact::{contact_force, stretched};
use crate::spatial::{Force, spatial};

/// Where a contact evaluation takes each sphere's elastic slip from.
#[derive(Clone, Copy, Debug)]
pub(super) enum Slip {
    /// The snapshot's, as given: a new, set or restored state recomputes the forces a saved run had, and RK4's step
    /// ends on the slips it integrated. The slips kept and the entry faces move on.
    Given,
    /// The slip kept by the latest evaluation, moved on by the material velocity over the internal step just
    /// integrated (semi-implicit Euler); it becomes the snapshot's, and the slip kept moves on.
    Stepped(f64),
    /// The snapshot's, as given, for one of RK4's trial states: nothing moves on.
    Trial,
}

impl Plant {
    /// Kinematics and contact springs of the current state; the elastic slips and entry faces move on.
    pub(super) fn sense_contacts(&mut self, slip: Slip) {
        self.kin.update(&self.robot.model, &self.now.state);
        self.now.entries.clone_from(&self.entries);
        self.contact_forces(slip);
    }

    /// Each contact sphere's force at the current kinematics, into `contacts` and, as body wrenches, `external`.
    /// Except for a trial state, the slips kept and the entry faces move on.
    pub(super) fn contact_forces(&mut self, slip: Slip) {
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
            self.contact_velocity[k] = velocity;
            let stretch = match slip {
                Slip::Given | Slip::Trial => self.now.slips[k].filter(|_| touch.is_some()),
                Slip::Stepped(h) => touch.map(|_| stretched(self.slips[k], &velocity, h)),
            };
            let (force, kept) = contact_force(
                material,
                touch,
                &center,
                c.radius,
                &velocity,
                stretch.unwrap_or_default(),
            );
            if !matches!(slip, Slip::Trial) {
                self.now.slips[k] = stretch;
                self.slips[k] = kept;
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
