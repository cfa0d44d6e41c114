//! # QuadrupedPlant.fmu
//!
//! The spinal multibody quadruped ([`spinal_plant::Plant`]) as an FMI 2.0 co-simulation slave. No locomotion or
//! physics logic lives here: the plant is built exactly as `spinal_runner::Scenario::build` builds it, and a step
//! is `Plant::hold_commands` + `Plant::advance` as in `ClosedLoop::step`.
//!
//! **Timing (DESIGN.md §3).** After `fmi2ExitInitializationMode` the outputs are `Sensors_0` (and the ground
//! truth at t_0); `fmi2DoStep(t_k, H)` holds the torque inputs set before it over [t_k, t_k + H] (the plant splits
//! H into equal internal steps no longer than `internal_step`, so any H works) and then outputs `Sensors_{k+1}`.
//! The sensors are read once per communication point, as the runner reads them, so sensor noise streams agree.
//!
//! **Events.** The plant's half of the scenario's `[[event]]`s (loads, pushes) applies at the communication point
//! they are due at, before its outputs are read, as `spinal run` applies them (periods of the scenario's control
//! period). Scenario time starts at the experiment's startTime: an event `at = 0.01` applies at master time
//! startTime + 0.01 (the controller FMU stamps its sensors with the master's time and has no events). The controller's half (u0, speed, turn, switched parameters) is the importer's to give the controller
//! FMU as inputs and parameters; instantiating a scenario that has such events logs a warning naming them.
//!
//! **Variables.** Inputs: `lf.hip_pitch.torque`, … (every leg joint slot; passive joints ignore theirs).
//! Outputs: the sensor signals under the same names as the controller's inputs (`lf.hip_pitch.angle`, …) and the
//! ground truth `truth.position.x`, `truth.orientation.w`, …, `truth.body_touches_ground`.
//! Parameters: `robot` (built-in name or extras `.toml` path; empty = the scenario's robot), `scenario`
//! (`default` = the runner's embedded default scenario, `flat` = flat ground, or a scenario `.toml` path, looked up
//! as given and then in the FMU's `resources/`), `internal_step` (s; follows the scenario until set).

#![allow(non_snake_case)]

use serde::{Deserialize, Serialize};
use spinal_fmi2::{
    Category, Causality, Context, FmuModel, Log, ModelInfo, StepError, Value, VarType, Variability,
    Variable,
};
use spinal_fmu_signals::{SensorSlot, read_sensor, sensor_variables, torque_variables};
use spinal_msgs::{Commands, Leg, LegJoint, Sensors};
use spinal_plant::{Plant, PlantError, PlantSnapshot};
use spinal_runner::schedule::period_index;
use spinal_runner::{Scenario, Schedule};
use std::path::PathBuf;

const IDENTIFIER: &str = "QuadrupedPlant";

#[derive(Clone, Copy, Debug, PartialEq)]
enum TruthSlot {
    Position(usize),
    Orientation(usize),
    LinearVelocity(usize),
    AngularVelocity(usize),
    CenterOfMass(usize),
    KineticEnergy,
    PotentialEnergy,
    BodyTouchesGround,
}

#[derive(Clone, Debug, PartialEq)]
enum Slot {
    Robot,
    Scenario,
    InternalStep,
    Torque(Leg, LegJoint),
    Sensor(SensorSlot),
    Truth(TruthSlot),
}

/// The ground truth the outputs carry, serializable.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
struct Truth {
    position: [f64; 3],
    orientation: [f64; 4],
    linear_velocity: [f64; 3],
    angular_velocity: [f64; 3],
    center_of_mass: [f64; 3],
    kinetic_energy: f64,
    potential_energy: f64,
    body_touches_ground: bool,
}

/// The variable table with the model's slot for each row (value reference = index), in the order of the
/// description.
fn table() -> Vec<(Variable, Slot)> {
    [
        setup_parameters(),
        torque_inputs(),
        sensor_outputs(),
        truth_outputs(),
    ]
    .into_iter()
    .flatten()
    .collect()
}

/// What the plant is built from: robot, scenario and integration step. All Fixed: the plant is built once, at
/// fmi2ExitInitializationMode (or at the first read of an output), from these; `internal_step`'s start is the
/// plant's default, and the scenario's own step holds until it is set.
fn setup_parameters() -> Vec<(Variable, Slot)> {
    let fixed = |name: &str, d: &str, ty, start| {
        Variable::parameter(name, d, Variability::Fixed, ty, start)
    };
    let robots = spinal_plant::robot::Robot::builtin_names()
        .collect::<Vec<_>>()
        .join(", ");
    vec![
        (
            fixed(
                "robot",
                &format!(
                    "built-in robot ({robots}) or a robot extras .toml path; empty = the scenario's robot"
                ),
                VarType::String,
                Value::String(String::new()),
            ),
            Slot::Robot,
        ),
        (
            fixed(
                "scenario",
                "terrain and plant settings: 'default' (the embedded default scenario), 'flat', or a scenario .toml path",
                VarType::String,
                Value::String("default".into()),
            ),
            Slot::Scenario,
        ),
        (
            fixed(
                "internal_step",
                "longest internal integration step; follows the scenario until set",
                VarType::Real {
                    unit: Some("s"),
                    min: Some(1e-6),
                    max: Some(1e-2),
                },
                Value::Real(spinal_plant::PlantConfig::default().internal_step),
            ),
            Slot::InternalStep,
        ),
    ]
}

/// The joint torques, under the names the controller FMU outputs them by (`spinal-fmu-signals`), so an SSP
/// connects them by name; every leg joint slot of every robot, passive joints ignore theirs.
fn torque_inputs() -> Vec<(Variable, Slot)> {
    torque_variables(Causality::Input)
        .into_iter()
        .map(|(v, (leg, joint))| (v, Slot::Torque(leg, joint)))
        .collect()
}

/// The sensor signals, under the names the controller FMU takes them by (`spinal-fmu-signals`).
fn sensor_outputs() -> Vec<(Variable, Slot)> {
    sensor_variables(Causality::Output)
        .into_iter()
        .map(|(v, s)| (v, Slot::Sensor(s)))
        .collect()
}

/// The ground truth no sensor gives (what `spinal run` records beside the sensors): trunk pose and velocities,
/// centre of mass, energies, trunk contact. Calculated: the plant holds them once it is built.
fn truth_outputs() -> Vec<(Variable, Slot)> {
    let out = |name: String, d: String, ty| Variable::calculated_output(name, d, ty);
    let mut t = Vec::new();
    let vectors = [
        (
            "position",
            "trunk origin, world",
            "m",
            TruthSlot::Position as fn(usize) -> TruthSlot,
        ),
        (
            "linear_velocity",
            "trunk origin velocity, world",
            "m/s",
            TruthSlot::LinearVelocity,
        ),
        (
            "angular_velocity",
            "trunk angular velocity, world",
            "rad/s",
            TruthSlot::AngularVelocity,
        ),
        (
            "center_of_mass",
            "whole-robot centre of mass, world",
            "m",
            TruthSlot::CenterOfMass,
        ),
    ];
    for (group, d, unit, slot) in vectors {
        for (k, a) in ["x", "y", "z"].iter().enumerate() {
            t.push((
                out(
                    format!("truth.{group}.{a}"),
                    format!("ground truth: {d}, {a}"),
                    VarType::real(unit),
                ),
                Slot::Truth(slot(k)),
            ));
        }
    }
    for (k, a) in ["x", "y", "z", "w"].iter().enumerate() {
        t.push((
            out(
                format!("truth.orientation.{a}"),
                format!("ground truth: trunk orientation quaternion, {a}"),
                VarType::real(""),
            ),
            Slot::Truth(TruthSlot::Orientation(k)),
        ));
    }
    for (name, d, ty, slot) in [
        (
            "kinetic_energy",
            "kinetic energy",
            VarType::real("J"),
            TruthSlot::KineticEnergy,
        ),
        (
            "potential_energy",
            "gravitational + spring potential energy",
            VarType::real("J"),
            TruthSlot::PotentialEnergy,
        ),
        (
            "body_touches_ground",
            "a trunk contact sphere touches the ground",
            VarType::Boolean,
            TruthSlot::BodyTouchesGround,
        ),
    ] {
        t.push((
            out(format!("truth.{name}"), format!("ground truth: {d}"), ty),
            Slot::Truth(slot),
        ));
    }
    t
}

/// The parameters a plant is built from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Setup {
    robot: String,
    scenario: String,
    internal_step: Option<f64>,
}

#[derive(Serialize, Deserialize)]
struct Saved {
    setup: Setup,
    torques: [[f64; LegJoint::ALL.len()]; 4],
    plant: Option<PlantSnapshot>,
    /// Which of the scenario's events are applied (with the plant snapshot).
    #[serde(default)]
    schedule: Schedule,
    /// The experiment's startTime, scenario time 0.
    #[serde(default)]
    start_time: f64,
    sensors: Sensors,
    truth: Truth,
}

pub struct QuadrupedPlant {
    slots: Vec<Slot>,
    resources: Option<PathBuf>,
    setup: Setup,
    torques: [[f64; LegJoint::ALL.len()]; 4],
    plant: Option<Plant>,
    /// The plant's half of the scenario's events, and the control period they are counted in.
    schedule: Schedule,
    control_period: f64,
    /// The plant was built with the current setup.
    built_for: Option<Setup>,
    /// The experiment's startTime (fmi2SetupExperiment), where scenario time 0 is.
    start_time: f64,
    sensors: Sensors,
    truth: Truth,
}

const FLAT: &str =
    "name = \"flat\"\nrobot = \"tekken2\"\npreset = \"tekken2-trot\"\nduration = 10.0\n";

impl QuadrupedPlant {
    fn scenario(&self) -> Result<Scenario, String> {
        self.scenario_for(&self.setup)
    }

    /// The scenario `setup` names, with its robot and internal step applied.
    fn scenario_for(&self, setup: &Setup) -> Result<Scenario, String> {
        let mut s = match setup.scenario.as_str() {
            "default" | "" => Scenario::default_scenario(),
            "flat" => Scenario::parse(FLAT, "builtin:flat").map_err(|e| e.to_string())?,
            path => {
                let direct = PathBuf::from(path);
                let p = if direct.is_file() {
                    direct
                } else if let Some(r) = self
                    .resources
                    .as_ref()
                    .map(|r| r.join(path))
                    .filter(|p| p.is_file())
                {
                    r
                } else {
                    return Err(format!(
                        "'scenario': '{path}' is neither 'default', 'flat' nor a readable scenario file"
                    ));
                };
                Scenario::load(&p).map_err(|e| format!("'scenario': {e}"))?
            }
        };
        if !setup.robot.is_empty() {
            s.robot = setup.robot.clone();
        }
        if let Some(h) = setup.internal_step {
            s.plant.internal_step = h;
        }
        Ok(s)
    }

    /// Builds the plant for the current parameters (if not built for them yet) and reads `Sensors_0`.
    fn ensure_built(&mut self) -> Result<(), String> {
        if self.built_for.as_ref() == Some(&self.setup) && self.plant.is_some() {
            return Ok(());
        }
        let s = self.scenario()?;
        let lp = s.build().map_err(|e| e.to_string())?;
        self.plant = Some(lp.plant);
        self.schedule = lp.schedule;
        self.control_period = s.control_period;
        self.built_for = Some(self.setup.clone());
        self.apply_events_due(0.0)?;
        self.sense();
        Ok(())
    }

    /// The plant's half of the events due at scenario time `t` (master time − startTime), before its outputs are
    /// read.
    fn apply_events_due(&mut self, t: f64) -> Result<(), String> {
        let p = self.plant.as_mut().expect("built");
        let k = period_index(t, self.control_period);
        self.schedule
            .apply_to_plant(k, self.control_period, p)
            .map_err(|e| format!("scenario '{}': {e}", self.setup.scenario))
    }

    fn sense(&mut self) {
        let p = self.plant.as_mut().expect("built");
        self.sensors = p.sensors();
        let g = p.ground_truth();
        self.truth = Truth {
            position: g.position,
            orientation: g.orientation,
            linear_velocity: g.linear_velocity,
            angular_velocity: g.angular_velocity,
            center_of_mass: g.center_of_mass,
            kinetic_energy: g.kinetic_energy,
            potential_energy: g.potential_energy,
            body_touches_ground: g.body_touches_ground,
        };
    }

    fn commands(&self, t: f64) -> Commands {
        let mut c = Commands {
            time: t,
            ..Commands::default()
        };
        for leg in Leg::ALL {
            for joint in LegJoint::ALL {
                c.legs[leg.index()].set_torque(joint, self.torques[leg.index()][joint.index()]);
            }
        }
        c
    }
}

impl FmuModel for QuadrupedPlant {
    fn info() -> ModelInfo {
        ModelInfo {
            identifier: IDENTIFIER,
            description: "spinal quadruped plant: floating-base multibody robot (ABA) with contact springs on configurable terrain; joint torques in, sensors and ground truth out",
            version: env!("CARGO_PKG_VERSION"),
            author: "spinal",
            default_step: 1e-3,
            default_stop: 5.0,
            // 60 s of control periods (or plant sub-steps) is tens of seconds of CPU at most in one call.
            max_step: 60.0,
            enumerations: vec![],
            units: spinal_fmu_signals::units(),
        }
    }

    fn variables() -> Vec<Variable> {
        table().into_iter().map(|(v, _)| v).collect()
    }

    fn new(ctx: &Context) -> Result<Self, String> {
        Ok(QuadrupedPlant {
            slots: table().into_iter().map(|(_, s)| s).collect(),
            resources: ctx.resources.clone(),
            setup: Setup {
                robot: String::new(),
                scenario: "default".into(),
                internal_step: None,
            },
            torques: [[0.0; LegJoint::ALL.len()]; 4],
            plant: None,
            schedule: Schedule::default(),
            control_period: 1e-3,
            built_for: None,
            start_time: 0.0,
            sensors: Sensors::default(),
            truth: Truth::default(),
        })
    }

    fn get(&mut self, vr: u32) -> Result<Value, String> {
        let slot = self.slots[vr as usize].clone();
        if matches!(slot, Slot::Sensor(_) | Slot::Truth(_)) {
            // Initialization mode may ask for the initial outputs before fmi2ExitInitializationMode.
            self.ensure_built()?;
        }
        Ok(match slot {
            Slot::Robot => Value::String(self.setup.robot.clone()),
            Slot::Scenario => Value::String(self.setup.scenario.clone()),
            Slot::InternalStep => Value::Real(match self.setup.internal_step {
                Some(h) => h,
                None => self.scenario()?.plant.internal_step,
            }),
            Slot::Torque(leg, joint) => Value::Real(self.torques[leg.index()][joint.index()]),
            Slot::Sensor(s) => read_sensor(&self.sensors, s),
            Slot::Truth(t) => {
                let g = &self.truth;
                match t {
                    TruthSlot::Position(k) => Value::Real(g.position[k]),
                    TruthSlot::Orientation(k) => Value::Real(g.orientation[k]),
                    TruthSlot::LinearVelocity(k) => Value::Real(g.linear_velocity[k]),
                    TruthSlot::AngularVelocity(k) => Value::Real(g.angular_velocity[k]),
                    TruthSlot::CenterOfMass(k) => Value::Real(g.center_of_mass[k]),
                    TruthSlot::KineticEnergy => Value::Real(g.kinetic_energy),
                    TruthSlot::PotentialEnergy => Value::Real(g.potential_energy),
                    TruthSlot::BodyTouchesGround => Value::Boolean(g.body_touches_ground),
                }
            }
        })
    }

    fn set(&mut self, vr: u32, value: Value, _initialized: bool) -> Result<(), String> {
        match (self.slots[vr as usize].clone(), value) {
            (Slot::Robot, Value::String(s)) => {
                let old = std::mem::replace(&mut self.setup.robot, s);
                if let Err(e) = self.scenario().and_then(|s| {
                    spinal_plant::robot::Robot::load(&s.robot, None)
                        .map_err(|e| format!("'robot': {e}"))
                }) {
                    self.setup.robot = old;
                    return Err(e);
                }
            }
            (Slot::Scenario, Value::String(s)) => {
                let old = std::mem::replace(&mut self.setup.scenario, s);
                if let Err(e) = self.scenario() {
                    self.setup.scenario = old;
                    return Err(e);
                }
            }
            (Slot::InternalStep, v) => self.setup.internal_step = Some(v.real()?),
            (Slot::Torque(leg, joint), v) => self.torques[leg.index()][joint.index()] = v.real()?,
            _ => return Err("not settable".into()),
        }
        Ok(())
    }

    fn initialize(&mut self, start_time: f64, log: Log) -> Result<(), String> {
        self.start_time = start_time;
        self.ensure_built()?;
        let p = self.plant.as_ref().expect("built");
        log(
            Category::Events,
            &format!(
                "plant built: robot {}, scenario {}, internal step {} s",
                p.robot().name,
                self.setup.scenario,
                p.config().internal_step
            ),
        );
        let ignored: Vec<String> = self
            .schedule
            .controller_events()
            .map(|e| format!("{} s", e.at))
            .collect();
        if !ignored.is_empty() {
            log(
                Category::Warning,
                &format!(
                    "scenario {}: the events at {} change the controller's inputs or parameters; this plant \
                     applies only loads and pushes, so give those to the controller FMU",
                    self.setup.scenario,
                    ignored.join(", ")
                ),
            );
        }
        if self.scenario()?.operator.is_some() {
            log(
                Category::Warning,
                &format!(
                    "scenario {}: its operator steers the turn command along the course by the trunk's pose; this \
                     plant does not, so give the controller FMU's upper.turn input from the trunk's pose",
                    self.setup.scenario
                ),
            );
        }
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64, _log: Log) -> Result<(), StepError> {
        self.ensure_built()?;
        let commands = self.commands(t);
        let p = self.plant.as_mut().expect("built");
        p.hold_commands(&commands).map_err(|e| e.to_string())?;
        p.advance(h).map_err(|e| match e {
            // The diverged state is kept for inspection: the master may read it, restore an earlier one or stop.
            PlantError::Diverged(_) | PlantError::Stopped(_) => StepError::Discard(e.to_string()),
            PlantError::Input(_) => StepError::Error(e.to_string()),
        })?;
        self.apply_events_due(t + h - self.start_time)?;
        self.sense();
        Ok(())
    }

    fn save(&self) -> Result<Vec<u8>, String> {
        let s = Saved {
            setup: self.setup.clone(),
            torques: self.torques,
            plant: if self.built_for.as_ref() == Some(&self.setup) {
                self.plant.as_ref().map(|p| p.snapshot())
            } else {
                None
            },
            schedule: self.schedule.clone(),
            start_time: self.start_time,
            sensors: self.sensors,
            truth: self.truth,
        };
        serde_json::to_vec(&s).map_err(|e| e.to_string())
    }

    fn restore(&mut self, bytes: &[u8]) -> Result<(), String> {
        let s: Saved = serde_json::from_slice(bytes).map_err(|e| format!("plant state: {e}"))?;
        let refused = |e: spinal_plant::KeyError| format!("plant state: {e}");
        match s.plant {
            // Built for the same setup: in place (Plant::restore checks the snapshot before it changes anything).
            Some(snap) if self.plant.is_some() && self.built_for.as_ref() == Some(&s.setup) => {
                self.plant
                    .as_mut()
                    .expect("built")
                    .restore(snap)
                    .map_err(refused)?;
                self.schedule = s.schedule;
            }
            // Built aside, so that a setup or snapshot refused leaves the current plant as it was.
            Some(snap) => {
                let scenario = self.scenario_for(&s.setup)?;
                let mut lp = scenario.build().map_err(|e| e.to_string())?;
                lp.plant.restore(snap).map_err(refused)?;
                self.plant = Some(lp.plant);
                self.control_period = scenario.control_period;
                self.built_for = Some(s.setup.clone());
                self.schedule = s.schedule;
            }
            // Saved before the plant was built: nothing built, as then, so the next initialization builds it
            // afresh at scenario time 0 instead of running on from where this instance is.
            None => {
                self.plant = None;
                self.built_for = None;
                self.schedule = Schedule::default();
            }
        }
        self.setup = s.setup;
        self.start_time = s.start_time;
        self.torques = s.torques;
        self.sensors = s.sensors;
        self.truth = s.truth;
        Ok(())
    }
}

spinal_fmi2::export_fmu!(QuadrupedPlant);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_equal_the_runner_schedule_with_zero_torque() {
        let mut m = fresh_plant();
        m.initialize(0.0, &mut |_, _| {}).unwrap();
        let mut lp = Scenario::default_scenario().build().unwrap();
        let mut t = 0.0;
        for _ in 0..20 {
            assert_eq!(m.sensors, lp.plant.sensors());
            m.do_step(t, 1e-3, &mut |_, _| {}).unwrap();
            lp.plant.hold_commands(&Commands::default()).unwrap();
            lp.plant.advance(1e-3).unwrap();
            t += 1e-3;
        }
    }
}

/// A plant FMU model as fmi2Instantiate makes one (no resources folder).
#[cfg(test)]
fn fresh_plant() -> QuadrupedPlant {
    let ctx = Context {
        instance_name: "p".into(),
        resources: None,
    };
    QuadrupedPlant::new(&ctx).unwrap()
}

/// A scenario file for a test, removed when dropped (also when the test fails).
#[cfg(test)]
struct ScenarioFile(PathBuf);

#[cfg(test)]
impl ScenarioFile {
    fn new(name: &str, text: &str) -> ScenarioFile {
        let path = std::env::temp_dir().join(format!(
            "spinal-plant-fmu-{name}-{}.toml",
            std::process::id()
        ));
        std::fs::write(&path, text).unwrap();
        ScenarioFile(path)
    }
}

#[cfg(test)]
impl Drop for ScenarioFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

#[cfg(test)]
mod event_tests {
    use super::*;

    /// The plant's half of a scenario's events, as the runner applies them: same sensors and ground truth at every
    /// communication point, through a save and restore in the middle of the push.
    #[test]
    fn scenario_loads_and_pushes_act_as_in_the_runner() {
        let text = spinal_runner::DEFAULT_SCENARIO.to_string()
            + "\n[[event]]\nat = 0.01\npush = { force = [0.0, 20.0, 0.0], duration = 0.02 }\n\
               [[event]]\nat = 0.015\nload = { mass = 0.5, position = [0.05, 0.0, 0.03] }\n\
               [[event]]\nat = 0.02\nspeed = 2.5\n";
        let scenario = ScenarioFile::new("events", &text);
        let path = scenario.0.clone();
        let mut m = fresh_plant();
        m.set(
            table()
                .iter()
                .position(|(_, s)| matches!(s, Slot::Scenario))
                .unwrap() as u32,
            Value::String(path.display().to_string()),
            false,
        )
        .unwrap();
        let mut warnings = Vec::new();
        m.initialize(0.0, &mut |c, text| {
            if c == Category::Warning {
                warnings.push(text.to_string())
            }
        })
        .unwrap();
        assert!(
            warnings.len() == 1 && warnings[0].contains("0.02 s"),
            "the speed event is the importer's: {warnings:?}"
        );
        let mut lp = Scenario::load(&path).unwrap().build().unwrap();
        let mut saved = None;
        let mut t = 0.0;
        for k in 0..40u64 {
            lp.schedule.apply_to_plant(k, 1e-3, &mut lp.plant).unwrap();
            assert_eq!(m.sensors, lp.plant.sensors(), "sensors at period {k}");
            assert_eq!(
                m.truth.center_of_mass,
                lp.plant.ground_truth().center_of_mass
            );
            if k == 20 {
                assert_ne!(lp.plant.trunk_force(), [0.0; 3], "mid-push");
                saved = Some(m.save().unwrap());
            }
            m.do_step(t, 1e-3, &mut |_, _| {}).unwrap();
            lp.plant.hold_commands(&Commands::default()).unwrap();
            lp.plant.advance(1e-3).unwrap();
            t += 1e-3;
        }
        assert_eq!(lp.plant.loads().len(), 1);
        assert_eq!(lp.plant.trunk_force(), [0.0; 3], "the push is over");
        let end = m.sensors;
        m.restore(&saved.unwrap()).unwrap();
        let mut t = 0.02;
        for k in 20..40u64 {
            m.do_step(t, 1e-3, &mut |_, _| {}).unwrap();
            t += 1e-3;
            if k == 39 {
                assert_eq!(
                    m.sensors, end,
                    "restored mid-push, the run ends where the unbroken one did"
                );
            }
        }
    }
}

#[cfg(test)]
mod restore_tests {
    use super::*;

    fn steps(m: &mut QuadrupedPlant, t0: f64, n: usize) -> Vec<Sensors> {
        let mut t = t0;
        (0..n)
            .map(|k| {
                m.torques[0][1] = 0.3 * (k as f64).sin();
                m.do_step(t, 1e-3, &mut |_, _| {}).unwrap();
                t += 1e-3;
                m.sensors
            })
            .collect()
    }

    #[test]
    fn save_step_restore_step_is_exact() {
        let mut m = fresh_plant();
        m.initialize(0.0, &mut |_, _| {}).unwrap();
        steps(&mut m, 0.0, 300);
        let snap = m.plant.as_ref().unwrap().snapshot();
        let json = serde_json::to_vec(&snap).unwrap();
        let back: PlantSnapshot = serde_json::from_slice(&json).unwrap();
        assert_eq!(back, snap, "JSON round trip of the snapshot");
        let saved = m.save().unwrap();
        let a = steps(&mut m, 0.3, 5);
        m.plant.as_mut().unwrap().restore(snap.clone()).unwrap();
        let b = steps(&mut m, 0.3, 5);
        assert_eq!(a, b, "in-memory restore");
        m.restore(&saved).unwrap();
        let c = steps(&mut m, 0.3, 5);
        assert_eq!(a, c, "restore from bytes");
    }
}

#[cfg(test)]
mod start_time_tests {
    use super::*;

    fn plant_of(scenario: &ScenarioFile) -> QuadrupedPlant {
        let mut m = fresh_plant();
        let vr = table()
            .iter()
            .position(|(_, s)| matches!(s, Slot::Scenario))
            .unwrap() as u32;
        m.set(vr, Value::String(scenario.0.display().to_string()), false)
            .unwrap();
        m
    }

    /// Scenario time starts at startTime: a push at 0.01 s acts at startTime + 0.01 s, so a run started at
    /// 10 s sees the same sensors as one started at 0 (and the push does act, at its period).
    #[test]
    fn events_are_due_in_scenario_time_from_start_time() {
        let text = spinal_runner::DEFAULT_SCENARIO.to_string()
            + "\n[[event]]\nat = 0.01\npush = { force = [0.0, 20.0, 0.0], duration = 0.02 }\n";
        let scenario = ScenarioFile::new("start-time", &text);
        let (mut a, mut b) = (plant_of(&scenario), plant_of(&scenario));
        a.initialize(0.0, &mut |_, _| {}).unwrap();
        b.initialize(10.0, &mut |_, _| {}).unwrap();
        for k in 0..30u32 {
            let f = |m: &QuadrupedPlant| m.plant.as_ref().unwrap().trunk_force();
            assert_eq!(f(&a), f(&b), "trunk force at period {k}");
            if k == 15 {
                assert_ne!(f(&a), [0.0; 3], "mid-push");
            }
            assert_eq!(a.sensors, b.sensors, "sensors at period {k}");
            a.do_step(k as f64 * 1e-3, 1e-3, &mut |_, _| {}).unwrap();
            b.do_step(10.0 + k as f64 * 1e-3, 1e-3, &mut |_, _| {})
                .unwrap();
        }
    }

    /// A state saved before the plant was built, restored after a run, brings back the unbuilt instance: the
    /// next initialization starts afresh, not from where the run had got to.
    #[test]
    fn a_state_saved_before_the_build_restores_an_unbuilt_plant() {
        let mut m = fresh_plant();
        let unbuilt = m.save().unwrap();
        m.initialize(0.0, &mut |_, _| {}).unwrap();
        let initial = m.sensors;
        for k in 0..50 {
            m.torques[0][1] = 0.5;
            m.do_step(k as f64 * 1e-3, 1e-3, &mut |_, _| {}).unwrap();
        }
        assert_ne!(m.sensors, initial);
        m.restore(&unbuilt).unwrap();
        assert!(m.plant.is_none() && m.built_for.is_none());
        m.initialize(0.0, &mut |_, _| {}).unwrap();
        assert_eq!(m.sensors, initial, "built afresh at scenario time 0");
        assert_eq!(m.plant.as_ref().unwrap().snapshot().time, 0.0);
    }

    /// A snapshot the plant refuses leaves the instance as it was: setup, plant and run progress.
    #[test]
    fn a_refused_snapshot_loses_nothing() {
        let mut m = fresh_plant();
        m.initialize(0.0, &mut |_, _| {}).unwrap();
        m.do_step(0.0, 1e-3, &mut |_, _| {}).unwrap();
        let mut bad: serde_json::Value = serde_json::from_slice(&m.save().unwrap()).unwrap();
        // Another scenario's setup (so the plant is built aside) with a snapshot for another robot (one joint).
        bad["setup"]["scenario"] = "flat".into();
        bad["plant"]["command"] = serde_json::json!([0.0]);
        let before = m.save().unwrap();
        let e = m.restore(&serde_json::to_vec(&bad).unwrap()).unwrap_err();
        assert!(e.contains("different robot"), "{e}");
        assert_eq!(m.save().unwrap(), before, "nothing changed");
        m.do_step(1e-3, 1e-3, &mut |_, _| {}).unwrap();
    }
}
