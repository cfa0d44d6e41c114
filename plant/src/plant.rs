//! The plant: a robot on terrain, stepped under held joint commands.
//!
//! One internal step is the whole pipeline, readable in [`Plant::substep`], each stage in the file named for it:
//! `forward`, which is actuation (`actuation.rs`: held commands, passive springs and dampers, joint limits) and
//! articulated-body dynamics (`acceleration.rs`), each result checked finite (`divergence.rs`) → implicit damping
//! (`damping.rs`) → integration (`integration.rs`) → kinematics and contact springs of the new state
//! (`contacts.rs`) → divergence check (`divergence.rs`). Kinematics and contacts always describe the current state,
//! so sensors and ground truth (`truth.rs`) read them directly.

mod acceleration;
mod actuation;
mod contacts;
mod damping;
mod divergence;
mod integration;
mod truth;

pub use crate::config::{Integrator, PlantConfig, STANDARD_GRAVITY, SensorNoise};
pub use truth::{ContactTruth, GroundTruth};

use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::contact::ContactForce;
use crate::dynamics::{Acceleration, ArticulatedBodies, ImplicitDamping, Kinematics, State};
use crate::error::{Divergence, KeyError};
use crate::model::Base;
use crate::robot::Robot;
use crate::spatial::{Force, Motion, RigidInertia};
use crate::terrain::{Entry, Terrain, surface_normal};
use contacts::Slip;
use spinal_msgs::{Commands, Leg, LegJoint};

/// Everything that evolves: what a save/restore must carry to resume bit-identically.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantSnapshot {
    pub time: f64,
    pub state: State,
    /// Elastic slip of each touching contact sphere's tangential spring, world, as the current contact forces were
    /// computed from it (so a restore recomputes those same forces and moves the slips on exactly as the unbroken
    /// run did). Empty in a snapshot saved before it existed (which kept stick points, `anchors`, instead): restored
    /// as unstretched springs.
    #[serde(default)]
    pub slips: Vec<Option<Vector3<f64>>>,
    /// The box face each contact sphere's centre entered by (or faces while outside), kept and handed over like the
    /// slips (`Terrain::touch_from`). Empty in a snapshot saved before it existed: restored as no faces, so a
    /// centre already inside a box leaves through the nearest face, as it did then.
    #[serde(default)]
    pub entries: Vec<Option<Entry>>,
    /// Joint forces held until the next command, model joint order.
    pub command: Vec<f64>,
    /// How many sensor readings have been drawn (the noise stream position).
    pub readings: u64,
    /// The external force on the trunk's centre of mass, world frame, N: held like the commands (a push).
    #[serde(default)]
    pub trunk_force: [f64; 3],
    /// The masses fixed to the robot's bodies so far, in the order they were added (they change the bodies'
    /// inertias).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub loads: Vec<Load>,
}

/// A point mass fixed to one link of the robot (a carried load).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Load {
    /// The URDF link it rides on; `None` is the trunk (the root link). A load over the hind hips of a robot with a
    /// jointed spine rides on the hind segment, not across the spine joints.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<String>,
    /// kg.
    pub mass: f64,
    /// In the link's frame, m.
    pub position: [f64; 3],
}

impl Load {
    /// A load on the trunk.
    pub fn on_trunk(mass: f64, position: [f64; 3]) -> Load {
        Load {
            link: None,
            mass,
            position,
        }
    }

    /// Why no robot can carry this load, if none can: a mass or a position it cannot mean (`load.mass`, …).
    pub fn check(&self) -> Result<(), KeyError> {
        if !(self.mass.is_finite() && self.mass > 0.0) {
            return Err(KeyError {
                key: "load.mass".into(),
                reason: format!("must be > 0 kg, got {}", self.mass),
            });
        }
        if self.position.iter().any(|p| !p.is_finite()) {
            return Err(KeyError {
                key: "load.position".into(),
                reason: format!("must be finite, got {:?}", self.position),
            });
        }
        Ok(())
    }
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
    /// The elastic slips kept by the latest contact evaluation (within the cone): what the next internal step
    /// moves on. `now.slips` holds that evaluation's inputs.
    slips: Vec<Option<Vector3<f64>>>,
    /// The entry faces after the latest contact evaluation, likewise.
    entries: Vec<Option<Entry>>,
    /// The material velocity at each contact sphere's deepest point in the latest evaluation, world: what RK4
    /// steps the slips with.
    contact_velocity: Vec<Vector3<f64>>,
    /// Each body's own inertia, before any load was fixed to it.
    bare_inertias: Vec<RigidInertia>,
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
            slips: vec![None; n_contacts],
            entries: vec![None; n_contacts],
            contact_velocity: vec![Vector3::zeros(); n_contacts],
            bare_inertias: model.bodies.iter().map(|b| b.inertia).collect(),
            pushed: vec![Force::zeros(); n_bodies],
            diverged: None,
            gravity: Vector3::from(config.gravity),
            now: PlantSnapshot {
                time: 0.0,
                state,
                slips: vec![None; n_contacts],
                entries: vec![None; n_contacts],
                command: vec![0.0; n_joints],
                readings: 0,
                trunk_force: [0.0; 3],
                loads: Vec::new(),
            },
            robot,
            terrain,
            config,
        };
        plant.sense_contacts(Slip::Given);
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
            || !(snapshot.slips.is_empty() || snapshot.slips.len() == self.contacts.len())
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
            .slips
            .iter()
            .position(|a| a.is_some_and(|a| a.iter().any(|v| !v.is_finite())))
        {
            return Err(in_snapshot(KeyError::new(
                format!("slips[{k}]"),
                "not finite",
            )));
        }
        check_trunk_force(snapshot.trunk_force).map_err(in_snapshot)?;
        for load in &snapshot.loads {
            self.check_load(load).map_err(in_snapshot)?;
        }
        let reload = snapshot.loads != self.now.loads;
        snapshot.entries.resize(self.contacts.len(), None);
        snapshot.slips.resize(self.contacts.len(), None);
        self.entries.clone_from(&snapshot.entries);
        self.now = snapshot;
        // A hand-made snapshot's commands get the limits held commands always have (a no-op for a saved one).
        self.limit_command();
        if reload {
            self.fit_loads();
        }
        self.diverged = None;
        self.sense_contacts(Slip::Given);
        Ok(())
    }

    /// Sets the joint state directly (for tests and initial conditions); contacts restart.
    pub fn set_state(&mut self, state: State) -> Result<(), KeyError> {
        state
            .check(&self.robot.model)
            .map_err(|e| e.under("state"))?;
        self.now.state = state;
        self.diverged = None;
        self.now.slips.iter_mut().for_each(|a| *a = None);
        self.entries.iter_mut().for_each(|e| *e = None);
        self.sense_contacts(Slip::Given);
        Ok(())
    }

    /// Holds the controller's commands: leg joint torques, mapped to the robot's joints and limited to each motor's
    /// effort. Passive joints ignore theirs. Refused whole if any torque is not finite: the commands held before
    /// stay as they were.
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
            }
        }
        for leg in Leg::ALL {
            for slot in LegJoint::ALL {
                if let Some(j) = self.robot.leg_joint(leg, slot) {
                    self.now.command[j] = commands.leg(leg).torque(slot);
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

    /// Fixes a point mass (a carried load) to a link, from now on. The body's inertia changes, not the state: the
    /// motion goes on continuously with the new mass. A link the robot does not have is refused by name.
    pub fn add_load(&mut self, load: Load) -> Result<(), KeyError> {
        self.check_load(&load)?;
        self.now.loads.push(load);
        self.fit_loads();
        Ok(())
    }

    /// Why this plant cannot carry `load`, if it cannot: a mass or position it cannot mean, or a link it lacks.
    pub fn check_load(&self, load: &Load) -> Result<(), KeyError> {
        load.check()?;
        self.carrier(load).map(|_| ())
    }

    pub fn loads(&self) -> &[Load] {
        &self.now.loads
    }

    /// The body that carries a load and the load's position in that body's frame.
    fn carrier(&self, load: &Load) -> Result<(usize, Vector3<f64>), KeyError> {
        let model = &self.robot.model;
        let position = Vector3::from(load.position);
        let Some(link) = &load.link else {
            return Ok((model.root_body(), position));
        };
        let (body, pose) = model.link(link).ok_or_else(|| KeyError {
            key: "load.link".into(),
            reason: format!("the robot {} has no link {link:?}", self.robot.name),
        })?;
        Ok((body, pose.point_to_parent(&position)))
    }

    /// Every body's inertia: its own with every load fixed to it.
    fn fit_loads(&mut self) {
        let mut inertias = self.bare_inertias.clone();
        for load in &self.now.loads {
            let (body, com) = self.carrier(load).expect("loads are checked when added");
            inertias[body] = inertias[body].combined(&RigidInertia {
                mass: load.mass,
                com,
                inertia_com: nalgebra::Matrix3::zeros(),
            });
        }
        for (body, inertia) in self.robot.model.bodies.iter_mut().zip(inertias) {
            body.inertia = inertia;
        }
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
            // Time from the count, not a running sum, so long runs stay on the grid.
            let end = start + duration * (k + 1) as f64 / n as f64;
            if let Err(d) = self.substep(h, end) {
                self.diverged = Some(d.clone());
                return Err(d.into());
            }
        }
        Ok(())
    }

    /// One internal step: the plant pipeline, a stage per call. The kinematics and contacts of the current state
    /// are known already (the previous step's last stages, or `new`, `restore`, `set_state`); RK4 runs them and
    /// `forward` itself at each of its four trial states, then the step ends as the others do.
    ///
    /// The state integrated is the one at `end`, and so is its time from then on: a divergence found in it is
    /// stamped with the time of the state it names. One found before, in the forces or the dynamics, keeps the
    /// step's start, whose state is kept.
    fn substep(&mut self, h: f64, end: f64) -> Result<(), Divergence> {
        let slip = match self.config.integrator {
            Integrator::Rk4 => {
                self.integrate_rk4(h)?;
                Slip::Given
            }
            euler => {
                self.forward()?;
                if euler == Integrator::ImplicitDamping {
                    self.damp_implicitly(h);
                }
                self.integrate_semi_implicit(h);
                Slip::Stepped(h)
            }
        };
        self.now.time = end;
        self.sense_contacts(slip);
        self.check_divergence()
    }

    /// Forces and acceleration of the current state, from its kinematics and contacts: actuation, then the
    /// articulated-body dynamics. The first force or acceleration that is not finite stops the step here, named,
    /// before it reaches the state.
    fn forward(&mut self) -> Result<(), Divergence> {
        self.actuate();
        self.check_forces()?;
        self.accelerate()?;
        self.check_acceleration()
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
}
