//! The plant: a robot on terrain, stepped under held joint commands.
//!
//! One internal step is the whole pipeline, readable in [`Plant::substep`]:
//! actuation (held commands, passive springs and dampers, joint limits) → articulated-body dynamics →
//! implicit damping → integration → kinematics and contact springs of the new state → divergence check.
//! Kinematics and contacts always describe the current state, so sensors and ground truth read them directly.

use nalgebra::{Rotation3, UnitQuaternion, Vector3, Vector4};
use serde::{Deserialize, Serialize};

use crate::contact::{ContactForce, contact_force};
use crate::dynamics::{
    Acceleration, ArticulatedBodies, ImplicitDamping, Kinematics, State, gravitational_energy,
    kinetic_energy,
};
use crate::error::{Divergence, KeyError};
use crate::model::Base;
use crate::robot::{ContactRole, Robot};
use crate::spatial::{Force, Motion, RigidInertia, angular, linear, spatial};
use crate::terrain::{Face, Terrain, surface_normal};
use spinal_msgs::{Commands, Leg, LegJoint};

/// How the internal step advances the state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Semi-implicit Euler whose dampers (contacts and joints) act at the end of the step, linearized (see
    /// [`crate::dynamics::ImplicitDamping`]): the default, stable for the light feet's contact damping at any
    /// step the contact springs allow.
    ImplicitDamping,
    /// Velocities first, then positions with the new velocities, every force explicit: one dynamics evaluation per
    /// step; energy error O(h), bounded for conservative motion. Kept to show what the implicit dampers fix: a
    /// damper whose h·c/m exceeds 2 makes it diverge.
    SemiImplicitEuler,
    /// Classical fourth order: four evaluations per step, for accuracy checks (anchors held over the step).
    Rk4,
}

/// Standard deviations of the sensor noise (zero = exact sensors).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorNoise {
    pub joint_angle: f64,
    pub joint_rate: f64,
    pub gyro: f64,
    pub inclinometer: f64,
    pub foot_load: f64,
    pub seed: u64,
}

/// Gravity along −z, m/s²: the plant's default, and the one the MJCF and the Pinocchio dynamics contract use.
pub const STANDARD_GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

/// Simulation settings of the plant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantConfig {
    /// Internal integration step, s. A communication step is split into equal internal steps no longer than this.
    pub internal_step: f64,
    pub integrator: Integrator,
    pub gravity: [f64; 3],
    /// Penalty spring and damper beyond a joint's mechanical limits, N m/rad and N m s/rad.
    pub joint_limit_stiffness: f64,
    pub joint_limit_damping: f64,
    /// Off only for energy checks: contact springs with the terrain.
    pub contacts: bool,
    /// Off only for energy checks: joint viscous damping, the gear trains' Coulomb friction and the joint-limit
    /// damper.
    pub joint_damping: bool,
    /// Normal force above which a foot switch closes, N.
    pub foot_switch_threshold: f64,
    pub noise: SensorNoise,
}

impl Default for PlantConfig {
    fn default() -> Self {
        PlantConfig {
            internal_step: 2.0e-4,
            integrator: Integrator::ImplicitDamping,
            gravity: STANDARD_GRAVITY,
            joint_limit_stiffness: 50.0,
            joint_limit_damping: 0.02,
            contacts: true,
            joint_damping: true,
            foot_switch_threshold: 0.2,
            noise: SensorNoise::default(),
        }
    }
}

impl PlantConfig {
    /// Every setting in its range, checked before anything runs; the key is the scenario file's (`plant.noise.gyro`).
    /// Out of range they do not fail loudly later: a negative σ flips the noise sample's sign, a NaN one makes
    /// every reading NaN, a negative limit stiffness pushes joints out past their limits, a negative foot-switch
    /// threshold closes the switch on any contact.
    pub fn check(&self) -> Result<(), KeyError> {
        let h = self.internal_step;
        if !(h > 0.0 && h <= 1e-2) {
            return Err(KeyError::new(
                "plant.internal_step",
                format!("must be in (0, 0.01] s, got {h}"),
            ));
        }
        if self.gravity.iter().any(|g| !g.is_finite()) {
            return Err(KeyError::new(
                "plant.gravity",
                format!("must be finite, got {:?}", self.gravity),
            ));
        }
        let n = &self.noise;
        for (key, v) in [
            ("plant.joint_limit_stiffness", self.joint_limit_stiffness),
            ("plant.joint_limit_damping", self.joint_limit_damping),
            ("plant.foot_switch_threshold", self.foot_switch_threshold),
            ("plant.noise.joint_angle", n.joint_angle),
            ("plant.noise.joint_rate", n.joint_rate),
            ("plant.noise.gyro", n.gyro),
            ("plant.noise.inclinometer", n.inclinometer),
            ("plant.noise.foot_load", n.foot_load),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(KeyError::new(
                    key,
                    format!("must be finite and ≥ 0, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// Everything that evolves: what a save/restore must carry to resume bit-identically.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantSnapshot {
    pub time: f64,
    pub state: State,
    /// Stick point of each contact sphere, world, as it was when the current contact forces were computed (so a
    /// restore recomputes those same forces and moves the anchors on exactly as the unbroken run did).
    pub anchors: Vec<Option<Vector3<f64>>>,
    /// The box face each contact sphere's centre entered by (or faces while outside), kept and handed over like the
    /// anchors (`Terrain::touch_from`). Empty in a snapshot saved before it existed: restored as no faces, so a
    /// centre already inside a box leaves through the nearest face, as it did then.
    #[serde(default)]
    pub entries: Vec<Option<Face>>,
    /// Joint forces held until the next command, model joint order.
    pub command: Vec<f64>,
    /// How many sensor readings have been drawn (the noise stream position).
    pub readings: u64,
    /// The external force on the trunk's centre of mass, world frame, N: held like the commands (a push).
    #[serde(default)]
    pub trunk_force: [f64; 3],
    /// The masses fixed to the trunk so far, in the order they were added (they change its inertia).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub trunk_loads: Vec<TrunkLoad>,
}

/// A point mass fixed to the trunk (a carried load).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrunkLoad {
    /// kg.
    pub mass: f64,
    /// In the trunk frame, m.
    pub position: [f64; 3],
}

impl TrunkLoad {
    fn check(&self) -> Result<(), KeyError> {
        if !(self.mass.is_finite() && self.mass > 0.0) {
            return Err(KeyError {
                key: "load mass".into(),
                reason: format!("must be > 0 kg, got {}", self.mass),
            });
        }
        if self.position.iter().any(|p| !p.is_finite()) {
            return Err(KeyError {
                key: "load position".into(),
                reason: format!("must be finite, got {:?}", self.position),
            });
        }
        Ok(())
    }
}

/// The ground truth of one instant: not available to the controller, recorded for traces and metrics.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroundTruth {
    pub time: f64,
    pub position: [f64; 3],
    /// Trunk orientation quaternion (x, y, z, w).
    pub orientation: [f64; 4],
    /// Trunk origin velocity, world.
    pub linear_velocity: [f64; 3],
    /// Trunk angular velocity, world.
    pub angular_velocity: [f64; 3],
    pub center_of_mass: [f64; 3],
    pub kinetic_energy: f64,
    pub potential_energy: f64,
    /// Every contact sphere's state (left out of the serialization when emptied: traces carry contacts on their
    /// own channel at a display rate).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub contacts: Vec<ContactTruth>,
    /// Centre of each leg's toe sphere (LF, LH, RF, RH), world, whether touching or not.
    pub feet: [[f64; 3]; 4],
    /// A trunk contact sphere touches the ground.
    pub body_touches_ground: bool,
    /// A knee contact sphere touches the ground: the robot kneels, which toe-contact figures cannot see.
    pub knee_touches_ground: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ContactTruth {
    pub name: String,
    pub active: bool,
    pub point: [f64; 3],
    pub force: [f64; 3],
    pub slipping: bool,
}

/// Why the plant stopped.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum PlantError {
    #[error(transparent)]
    Input(#[from] KeyError),
    #[error(transparent)]
    Diverged(#[from] Divergence),
    /// An `advance` after a divergence: the diverged state is kept for inspection, not stepped on.
    #[error("{0}; the plant stays stopped there until a snapshot is restored or a state is set")]
    Stopped(Divergence),
}

fn check_trunk_force(force: [f64; 3]) -> Result<(), KeyError> {
    if force.iter().any(|f| !f.is_finite()) {
        return Err(KeyError {
            key: "trunk force".into(),
            reason: format!("must be finite, got {force:?}"),
        });
    }
    Ok(())
}

/// A robot on terrain.
#[derive(Clone, Debug)]
pub struct Plant {
    robot: Robot,
    terrain: Terrain,
    config: PlantConfig,
    gravity: Vector3<f64>,
    now: PlantSnapshot,
    kin: Kinematics,
    aba: ArticulatedBodies,
    acc: Acceleration,
    implicit: ImplicitDamping,
    contacts: Vec<ContactForce>,
    external: Vec<Force>,
    tau: Vec<f64>,
    /// The anchors after the latest contact evaluation: the input of the next one.
    anchors: Vec<Option<Vector3<f64>>>,
    /// The entry faces after the latest contact evaluation, likewise.
    entries: Vec<Option<Face>>,
    /// The trunk's own inertia, before any load was fixed to it.
    bare_trunk: RigidInertia,
    /// The contact forces plus the push, rebuilt at each evaluation while a push is held.
    pushed: Vec<Force>,
    /// The divergence that stopped the plant: its state is not stepped on (a NaN would reach the dynamics) until
    /// `restore` or `set_state` gives it a sound one.
    diverged: Option<Divergence>,
}

/// The trunk's attitude on a surface of gradient (∂h/∂x, ∂h/∂y), heading along x, and the surface's unit normal.
/// A level surface gives the identity exactly.
fn set_down_on(gradient: [f64; 2]) -> (UnitQuaternion<f64>, Vector3<f64>) {
    if gradient == [0.0, 0.0] {
        return (UnitQuaternion::identity(), Vector3::z());
    }
    let normal = surface_normal(gradient);
    let forward = Vector3::new(1.0, 0.0, gradient[0]).normalize();
    let left = normal.cross(&forward);
    let axes = Rotation3::from_basis_unchecked(&[forward, left, normal]);
    (UnitQuaternion::from_rotation_matrix(&axes), normal)
}

impl Plant {
    /// The robot in its standing pose, toes just touching the terrain under the origin,
    /// the trunk tilted with the ground there.
    pub fn new(robot: Robot, terrain: Terrain, config: PlantConfig) -> Result<Plant, KeyError> {
        config.check()?;
        let model = &robot.model;
        let mut state = State::zero(model);
        state.q.clone_from(&robot.standing_pose);
        // Set down as a robot is set down on a tilted ground: the trunk along the surface under the origin, its
        // origin the standing height out along the surface's normal. A level trunk would start with its uphill
        // toes inside the ground (on a 4° side slope 6 mm, a kick of 120 N per toe at t = 0). On the level top of
        // a box, tile or pebble under the origin it stands level.
        let ground = terrain.height_at(0.0, 0.0);
        let (surface, mut gradient) = terrain.surface(0.0, 0.0);
        if ground > surface {
            gradient = [0.0, 0.0];
        }
        if model.base == Base::Planar {
            // The sagittal plane: only the slope along x tilts the trunk (base_pitch, nose up +).
            gradient[1] = 0.0;
        }
        let (trunk, normal) = set_down_on(gradient);
        let origin = Vector3::new(0.0, 0.0, ground) + normal * robot.standing_height;
        match model.base {
            Base::Floating => {
                state.position = origin;
                state.orientation = trunk;
            }
            Base::Planar => {
                state.q[model.joint_index("base_x").expect("planar base")] = origin.x;
                state.q[model.joint_index("base_z").expect("planar base")] = origin.z;
                state.q[model.joint_index("base_pitch").expect("planar base")] = gradient[0].atan();
            }
        }
        let n_joints = model.joint_count();
        let n_bodies = model.bodies.len();
        let n_contacts = robot.contacts.len();
        let mut plant = Plant {
            kin: Kinematics::new(model),
            aba: ArticulatedBodies::new(model),
            implicit: ImplicitDamping::new(model),
            acc: Acceleration {
                base: Motion::zeros(),
                qdd: vec![0.0; n_joints],
            },
            contacts: vec![ContactForce::default(); n_contacts],
            external: vec![Force::zeros(); n_bodies],
            tau: vec![0.0; n_joints],
            anchors: vec![None; n_contacts],
            entries: vec![None; n_contacts],
            bare_trunk: model.bodies[model.root_body()].inertia,
            pushed: vec![Force::zeros(); n_bodies],
            diverged: None,
            gravity: Vector3::from(config.gravity),
            now: PlantSnapshot {
                time: 0.0,
                state,
                anchors: vec![None; n_contacts],
                entries: vec![None; n_contacts],
                command: vec![0.0; n_joints],
                readings: 0,
                trunk_force: [0.0; 3],
                trunk_loads: Vec::new(),
            },
            robot,
            terrain,
            config,
        };
        plant.sense_contacts();
        Ok(plant)
    }

    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }

    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    pub fn time(&self) -> f64 {
        self.now.time
    }

    pub fn state(&self) -> &State {
        &self.now.state
    }

    pub fn kinematics(&self) -> &Kinematics {
        &self.kin
    }

    pub fn contacts(&self) -> &[ContactForce] {
        &self.contacts
    }

    /// What a save must keep.
    pub fn snapshot(&self) -> PlantSnapshot {
        self.now.clone()
    }

    /// Resumes from a snapshot of the same robot.
    pub fn restore(&mut self, mut snapshot: PlantSnapshot) -> Result<(), KeyError> {
        let n = self.robot.model.joint_count();
        let in_snapshot = |mut e: KeyError| {
            e.key = format!("plant snapshot: {}", e.key);
            e
        };
        snapshot
            .state
            .check(&self.robot.model)
            .map_err(|e| in_snapshot(e.under("state")))?;
        if snapshot.command.len() != n
            || snapshot.anchors.len() != self.contacts.len()
            || !(snapshot.entries.is_empty() || snapshot.entries.len() == self.contacts.len())
        {
            return Err(KeyError {
                key: "plant snapshot".into(),
                reason: format!("is for a different robot than '{}'", self.robot.name),
            });
        }
        if !snapshot.time.is_finite() {
            return Err(in_snapshot(KeyError::new(
                "time",
                format!("not finite ({})", snapshot.time),
            )));
        }
        if let Some(j) = snapshot.command.iter().position(|c| !c.is_finite()) {
            return Err(in_snapshot(KeyError::new(
                format!("command[{j}]"),
                format!("not finite ({})", snapshot.command[j]),
            )));
        }
        if let Some(k) = snapshot
            .anchors
            .iter()
            .position(|a| a.is_some_and(|a| a.iter().any(|v| !v.is_finite())))
        {
            return Err(in_snapshot(KeyError::new(
                format!("anchors[{k}]"),
                "not finite",
            )));
        }
        check_trunk_force(snapshot.trunk_force).map_err(in_snapshot)?;
        for load in &snapshot.trunk_loads {
            load.check().map_err(in_snapshot)?;
        }
        let reload = snapshot.trunk_loads != self.now.trunk_loads;
        snapshot.entries.resize(self.contacts.len(), None);
        self.anchors.clone_from(&snapshot.anchors);
        self.entries.clone_from(&snapshot.entries);
        self.now = snapshot;
        // A hand-made snapshot's commands get the limits held commands always have (a no-op for a saved one).
        self.limit_command();
        if reload {
            self.fit_trunk_loads();
        }
        self.diverged = None;
        self.sense_contacts();
        Ok(())
    }

    /// Sets the joint state directly (for tests and initial conditions); contacts restart.
    pub fn set_state(&mut self, state: State) -> Result<(), KeyError> {
        state
            .check(&self.robot.model)
            .map_err(|e| e.under("state"))?;
        self.now.state = state;
        self.diverged = None;
        self.anchors.iter_mut().for_each(|a| *a = None);
        self.entries.iter_mut().for_each(|e| *e = None);
        self.sense_contacts();
        Ok(())
    }

    /// Holds the controller's commands: leg joint torques, mapped to the robot's joints and limited to each motor's
    /// effort. Passive joints ignore theirs.
    pub fn hold_commands(&mut self, commands: &Commands) -> Result<(), KeyError> {
        for leg in Leg::ALL {
            for slot in LegJoint::ALL {
                let torque = commands.leg(leg).torque(slot);
                if !torque.is_finite() {
                    return Err(KeyError {
                        key: format!("commands.{}.{}", leg.prefix(), slot.suffix()),
                        reason: format!("torque is {torque}"),
                    });
                }
                if let Some(j) = self.robot.leg_joint(leg, slot) {
                    self.now.command[j] = torque;
                }
            }
        }
        self.limit_command();
        Ok(())
    }

    /// Holds joint forces given in model joint order (a rig that drives the joints directly, as the
    /// plant's physics tests do).
    pub fn hold_joint_forces(&mut self, forces: &[f64]) -> Result<(), KeyError> {
        let n = self.robot.model.joint_count();
        if forces.len() != n {
            return Err(KeyError {
                key: "joint forces".into(),
                reason: format!("need {n} values, got {}", forces.len()),
            });
        }
        if let Some(j) = forces.iter().position(|f| !f.is_finite()) {
            return Err(KeyError {
                key: format!("joint force '{}'", self.robot.model.joint(j).name),
                reason: format!("is {}", forces[j]),
            });
        }
        self.now.command.copy_from_slice(forces);
        self.limit_command();
        Ok(())
    }

    /// Holds an external force on the trunk's centre of mass, world frame, N, until the next call (zero ends a
    /// push).
    pub fn hold_trunk_force(&mut self, force: [f64; 3]) -> Result<(), KeyError> {
        check_trunk_force(force)?;
        self.now.trunk_force = force;
        Ok(())
    }

    pub fn trunk_force(&self) -> [f64; 3] {
        self.now.trunk_force
    }

    /// Fixes a point mass (a carried load) to the trunk at `position` in the trunk frame, from now on. The trunk's
    /// inertia changes, not the state: the motion goes on continuously with the new mass.
    pub fn add_trunk_load(&mut self, mass: f64, position: [f64; 3]) -> Result<(), KeyError> {
        let load = TrunkLoad { mass, position };
        load.check()?;
        self.now.trunk_loads.push(load);
        self.fit_trunk_loads();
        Ok(())
    }

    pub fn trunk_loads(&self) -> &[TrunkLoad] {
        &self.now.trunk_loads
    }

    /// The trunk's inertia: its own with every load fixed to it.
    fn fit_trunk_loads(&mut self) {
        let model = &mut self.robot.model;
        let trunk = model.root_body();
        model.bodies[trunk].inertia =
            self.now
                .trunk_loads
                .iter()
                .fold(self.bare_trunk, |inertia, load| {
                    inertia.combined(&RigidInertia {
                        mass: load.mass,
                        com: Vector3::from(load.position),
                        inertia_com: nalgebra::Matrix3::zeros(),
                    })
                });
        // The articulated-body pass caches each body's spatial inertia.
        self.aba = ArticulatedBodies::new(&self.robot.model);
    }

    fn limit_command(&mut self) {
        for (j, joint) in self.robot.model.joints().enumerate() {
            let c = &mut self.now.command[j];
            *c = if joint.actuated {
                c.clamp(-joint.effort, joint.effort)
            } else {
                0.0
            };
        }
    }

    /// Advances by `duration` under the held commands, in equal internal steps no longer than the configured one.
    pub fn advance(&mut self, duration: f64) -> Result<(), PlantError> {
        if !(duration > 0.0 && duration.is_finite()) {
            return Err(KeyError {
                key: "step duration".into(),
                reason: format!("must be > 0, got {duration}"),
            }
            .into());
        }
        if let Some(d) = &self.diverged {
            return Err(PlantError::Stopped(d.clone()));
        }
        let n = spinal_msgs::elapsed::steps_to_cover(duration, self.config.internal_step).max(1)
            as usize;
        let h = duration / n as f64;
        let start = self.now.time;
        for k in 0..n {
            if let Err(d) = self.substep(h) {
                self.diverged = Some(d.clone());
                return Err(d.into());
            }
            // Time from the count, not a running sum, so long runs stay on the grid.
            self.now.time = start + duration * (k + 1) as f64 / n as f64;
        }
        Ok(())
    }

    /// One internal step: the plant pipeline.
    fn substep(&mut self, h: f64) -> Result<(), Divergence> {
        match self.config.integrator {
            Integrator::ImplicitDamping => {
                self.actuate();
                self.accelerate()?;
                self.damp_implicitly(h);
                self.integrate_semi_implicit(h);
            }
            Integrator::SemiImplicitEuler => {
                self.actuate();
                self.accelerate()?;
                self.integrate_semi_implicit(h);
            }
            Integrator::Rk4 => self.integrate_rk4(h)?,
        }
        self.sense_contacts();
        self.check_divergence()
    }

    /// Joint forces: held command + passive spring–damper + gear-train friction + limit penalty.
    fn actuate(&mut self) {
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

    fn accelerate(&mut self) -> Result<(), Divergence> {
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

    /// The explicit acceleration becomes the one that takes every damper at the end of the step.
    fn damp_implicitly(&mut self, h: f64) {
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

    fn integrate_semi_implicit(&mut self, h: f64) {
        let s = &mut self.now.state;
        s.twist += self.acc.base * h;
        for j in 0..s.q.len() {
            s.qd[j] += self.acc.qdd[j] * h;
            s.q[j] += s.qd[j] * h;
        }
        if self.robot.model.is_floating() {
            s.position += s.orientation * (linear(&s.twist) * h);
            s.orientation *= UnitQuaternion::from_scaled_axis(angular(&s.twist) * h);
        }
    }

    fn integrate_rk4(&mut self, h: f64) -> Result<(), Divergence> {
        let start = self.now.state.clone();
        let floating = self.robot.model.is_floating();
        let rates = |plant: &mut Plant, state: &State| -> Result<Derivative, Divergence> {
            plant.now.state = state.clone();
            plant.kin.update(&plant.robot.model, &plant.now.state);
            plant.contact_forces(false);
            plant.actuate();
            plant.accelerate()?;
            Ok(Derivative::of(state, &plant.acc, floating))
        };
        let k1 = rates(self, &start)?;
        let k2 = rates(self, &k1.apply(&start, h / 2.0))?;
        let k3 = rates(self, &k2.apply(&start, h / 2.0))?;
        let k4 = rates(self, &k3.apply(&start, h))?;
        let sum = Derivative::weighted(&[
            (&k1, 1.0 / 6.0),
            (&k2, 1.0 / 3.0),
            (&k3, 1.0 / 3.0),
            (&k4, 1.0 / 6.0),
        ]);
        self.now.state = sum.apply(&start, h);
        Ok(())
    }

    /// Kinematics and contact springs of the current state; the contact anchors move on.
    fn sense_contacts(&mut self) {
        self.kin.update(&self.robot.model, &self.now.state);
        self.now.anchors.clone_from(&self.anchors);
        self.now.entries.clone_from(&self.entries);
        self.contact_forces(true);
    }

    fn contact_forces(&mut self, commit: bool) {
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

    fn check_divergence(&self) -> Result<(), Divergence> {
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

    /// What the sensors read now (DESIGN.md §3), with noise if configured.
    pub fn sensors(&mut self) -> spinal_msgs::Sensors {
        let noise = self.config.noise;
        let mut draw = crate::sensors::NoiseStream::new(noise.seed, self.now.readings);
        self.now.readings += 1;
        crate::sensors::read(
            &self.robot,
            &self.kin,
            &self.now.state,
            &self.contacts,
            self.now.time,
            self.config.foot_switch_threshold,
            &noise,
            &mut draw,
        )
    }

    /// The truth behind the sensors.
    pub fn ground_truth(&self) -> GroundTruth {
        let model = &self.robot.model;
        let trunk = model.root_body();
        let pose = &self.kin.pose[trunk];
        let q = pose.quaternion();
        let v = self.kin.point_velocity(trunk, &pose.origin);
        let w = self.kin.angular_velocity_world(trunk);
        let mass = model.total_mass();
        let com = model
            .bodies
            .iter()
            .zip(&self.kin.pose)
            .map(|(b, p)| p.point_to_world(&b.inertia.com) * b.inertia.mass)
            .sum::<Vector3<f64>>()
            / mass;
        let k_limit = self.config.joint_limit_stiffness;
        let springs: f64 = model
            .joints()
            .zip(&self.now.state.q)
            .map(|(j, &q)| {
                0.5 * j.stiffness * (q - j.rest).powi(2)
                    + 0.5 * k_limit * j.beyond_limits(q).powi(2)
            })
            .sum();
        let contacts: Vec<ContactTruth> = self
            .robot
            .contacts
            .iter()
            .zip(&self.contacts)
            .map(|(c, f)| ContactTruth {
                name: c.name.clone(),
                active: f.active,
                point: f.point.into(),
                force: f.force.into(),
                slipping: f.slipping,
            })
            .collect();
        let touches = |role: ContactRole| {
            self.robot
                .contacts
                .iter()
                .zip(&self.contacts)
                .any(|(c, f)| c.role == role && f.active)
        };
        let mut feet = [[0.0; 3]; 4];
        for c in self
            .robot
            .contacts
            .iter()
            .filter(|c| c.role == ContactRole::Foot)
        {
            if let Some(leg) = c.leg {
                feet[leg.index()] = self.kin.pose[c.body].point_to_world(&c.position).into();
            }
        }
        GroundTruth {
            time: self.now.time,
            position: pose.origin.into(),
            orientation: [q.i, q.j, q.k, q.w],
            linear_velocity: v.into(),
            angular_velocity: w.into(),
            center_of_mass: com.into(),
            kinetic_energy: kinetic_energy(model, &self.kin, &self.now.state.qd),
            potential_energy: gravitational_energy(model, &self.kin, &self.gravity) + springs,
            contacts,
            feet,
            body_touches_ground: touches(ContactRole::Body),
            knee_touches_ground: touches(ContactRole::Knee),
        }
    }
}

/// The time derivative of a state, for RK4.
struct Derivative {
    position: Vector3<f64>,
    orientation: Vector4<f64>,
    twist: Motion,
    q: Vec<f64>,
    qd: Vec<f64>,
}

impl Derivative {
    fn of(state: &State, acc: &Acceleration, floating: bool) -> Derivative {
        let (position, orientation) = if floating {
            let w = angular(&state.twist);
            let omega = nalgebra::Quaternion::new(0.0, w.x, w.y, w.z);
            (
                state.orientation * linear(&state.twist),
                (state.orientation.into_inner() * omega).coords * 0.5,
            )
        } else {
            (Vector3::zeros(), Vector4::zeros())
        };
        Derivative {
            position,
            orientation,
            twist: acc.base,
            q: state.qd.clone(),
            qd: acc.qdd.clone(),
        }
    }

    fn weighted(parts: &[(&Derivative, f64)]) -> Derivative {
        let first = parts[0].0;
        let mut sum = Derivative {
            position: Vector3::zeros(),
            orientation: Vector4::zeros(),
            twist: Motion::zeros(),
            q: vec![0.0; first.q.len()],
            qd: vec![0.0; first.qd.len()],
        };
        for (d, w) in parts {
            sum.position += d.position * *w;
            sum.orientation += d.orientation * *w;
            sum.twist += d.twist * *w;
            for j in 0..sum.q.len() {
                sum.q[j] += d.q[j] * w;
                sum.qd[j] += d.qd[j] * w;
            }
        }
        sum
    }

    fn apply(&self, state: &State, h: f64) -> State {
        let coords = state.orientation.into_inner().coords + self.orientation * h;
        State {
            position: state.position + self.position * h,
            orientation: UnitQuaternion::from_quaternion(nalgebra::Quaternion::from(coords)),
            twist: state.twist + self.twist * h,
            q: state
                .q
                .iter()
                .zip(&self.q)
                .map(|(q, d)| q + d * h)
                .collect(),
            qd: state
                .qd
                .iter()
                .zip(&self.qd)
                .map(|(q, d)| q + d * h)
                .collect(),
        }
    }
}
