//! Scenario files: robot, controller preset and its overrides, terrain, plant settings, seed, duration, and the
//! upper level's timed events.
//!
//! ```toml
//! name = "e13-step"
//! robot = "tekken2"
//! preset = "tekken2-trot"
//! duration = 10.0
//! seed = 7                   # re-draws all randomness: sensor noise, pebble and HC fields, late periods
//! late_commands = { fraction = 0.45, periods = 1, seed = 7 }  # optional: see `schedule::LateCommands`
//! operator = { heading_gain = 0.1, lookahead = 1.0 }  # optional: a person steering (`operator`)
//!
//! [controller]               # over the preset, by dotted key (`spinal run --set` takes the same keys)
//! reflex.spring_damper.fore.knee_c_gain = 20
//! "reflex.stretch_reflex.enabled" = false
//!
//! [[event]]                  # see `schedule`
//! at = 3.5
//! speed = 2.5                # the speed command: G5 for tekken2-trot
//! ```
//!
//! An `[experiment]` table (`experiments`) may stand beside these; the scenario keeps it as it is.
//!
//! Every fault is reported with the file, the dotted key and the reason, before anything runs.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use std::path::Path;

use crate::overrides::{self, Override};
use crate::schedule::{CommandDelay, Event, LateCommands, Schedule};
use crate::{ClosedLoop, Operator, RunError};
use spinal_controller::{Controller, ControllerParams};
use spinal_plant::robot::Robot;
use spinal_plant::scenario::{build_terrain, parse_toml};
use spinal_plant::terrain::{Feature, TerrainSpec};
use spinal_plant::{KeyError, Plant, PlantConfig, ScenarioError};

/// The embedded default scenario (`scenarios/default.toml`).
pub const DEFAULT_SCENARIO: &str = include_str!("../../scenarios/default.toml");

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    /// A built-in robot or the path of a robot extras file.
    pub robot: String,
    /// A controller preset (`spinal_controller::PRESETS`).
    pub preset: String,
    /// Simulated time, s.
    pub duration: f64,
    /// Control period h, s.
    #[serde(default = "default_period")]
    pub control_period: f64,
    /// Periods whose commands miss their deadline, as in the real-time deployment (`schedule::LateCommands`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub late_commands: Option<LateCommands>,
    /// A person steering the turn command to keep the robot on its course (`operator`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub operator: Option<Operator>,
    #[serde(default)]
    pub terrain: TerrainSpec,
    #[serde(default)]
    pub plant: PlantConfig,
    /// The seed of every random draw of the run: when given, it is the sensor noise seed and re-draws each pebble
    /// and HC field and the late periods (mixed with the feature's or the model's own seed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Controller parameters over the preset's, by dotted key (flattened on parsing).
    #[serde(default, skip_serializing_if = "Map::is_empty")]
    pub controller: Map<String, Value>,
    /// The upper level's command schedule.
    #[serde(default, rename = "event", skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<Event>,
    /// An experiment file's `[experiment]` table, read by `experiments::Experiment::parse`; a run of the file alone
    /// (`spinal run scenarios/experiments/E13.toml`) is the run with the mechanism and leaves the table aside.
    #[serde(default, skip_serializing)]
    pub experiment: Option<Value>,
    /// Where the scenario came from, for errors.
    #[serde(skip)]
    pub source: String,
    /// The file's text, for the trace's metadata and attachment.
    #[serde(skip)]
    pub text: String,
}

fn default_period() -> f64 {
    1e-3
}

impl Scenario {
    /// The control periods the run has: as many as cover its duration (the schedule's one rule, `steps_to_cover`).
    pub fn periods(&self) -> usize {
        spinal_msgs::elapsed::steps_to_cover(self.duration, self.control_period) as usize
    }

    pub fn parse(text: &str, source: &str) -> Result<Scenario, ScenarioError> {
        let mut s: Scenario = parse_toml(text, source)?;
        s.source = source.to_string();
        s.text = text.to_string();
        let mut flat = Map::new();
        for o in overrides::flatten(&s.controller) {
            if flat.insert(o.key.clone(), o.value).is_some() {
                return Err(ScenarioError::new(
                    source,
                    format!("controller.{}", o.key),
                    "given twice (as a dotted and as a quoted key)",
                ));
            }
        }
        s.controller = flat;
        let doc: Value = parse_toml(text, source)?;
        if s.seed.is_some() && doc.pointer("/plant/noise/seed").is_some() {
            return Err(s.bad(
                "seed",
                "plant.noise.seed is given too: the scenario's seed sets it, give one of them"
                    .into(),
            ));
        }
        s.validate()?;
        Ok(s)
    }

    fn bad(&self, key: &str, reason: String) -> ScenarioError {
        ScenarioError::new(&self.source, key, reason)
    }

    /// A fault its check names by key, in this scenario's file.
    fn here(&self, fault: KeyError) -> ScenarioError {
        ScenarioError::in_file(&self.source, fault)
    }

    /// Everything that can be checked without running.
    fn validate(&self) -> Result<(), ScenarioError> {
        if !(self.duration > 0.0 && self.duration <= 3600.0) {
            return Err(self.bad(
                "duration",
                format!("must be in (0, 3600] s, got {}", self.duration),
            ));
        }
        if !(self.control_period > 0.0 && self.control_period <= 0.05) {
            return Err(self.bad(
                "control_period",
                format!("must be in (0, 0.05] s, got {}", self.control_period),
            ));
        }
        if !spinal_controller::PRESETS.contains(&self.preset.as_str()) {
            return Err(self.bad(
                "preset",
                format!(
                    "unknown preset '{}' (known: {})",
                    self.preset,
                    spinal_controller::PRESETS.join(", ")
                ),
            ));
        }
        if let Some(late) = &self.late_commands {
            late.check()
                .map_err(|e| self.here(e.under("late_commands")))?;
        }
        if let Some(operator) = &self.operator {
            operator
                .check()
                .map_err(|e| self.here(e.under("operator")))?;
            if self.controller.contains_key("upper.turn") {
                return Err(self.bad(
                    "controller.upper.turn",
                    "the scenario's operator sets the turn command: give the turn to one of them"
                        .into(),
                ));
            }
            if let Some(i) = self.events.iter().position(|e| e.turn.is_some()) {
                return Err(self.bad(
                    &format!("event[{i}].turn"),
                    "the scenario's operator sets the turn command: give the turn to one of them"
                        .into(),
                ));
            }
        }
        self.plant_config().check().map_err(|e| self.here(e))?;
        build_terrain(&self.terrain(), &self.source)?;
        let mut params = self.controller_params()?;
        for (i, event) in self.events.iter().enumerate() {
            event.check(self.duration, &mut params).map_err(|e| {
                let event = format!("event[{i}]");
                if e.key == "-" {
                    self.bad(&event, e.reason)
                } else {
                    self.here(e.under(&event))
                }
            })?;
        }
        Ok(())
    }

    /// The preset with the `[controller]` overrides applied.
    pub fn controller_params(&self) -> Result<ControllerParams, ScenarioError> {
        let preset = spinal_controller::preset(&self.preset)
            .map_err(|e| self.bad("preset", e.to_string()))?;
        let list: Vec<Override> = self
            .controller
            .iter()
            .map(|(key, value)| Override {
                key: key.clone(),
                value: value.clone(),
            })
            .collect();
        overrides::apply(&preset, &list).map_err(|e| self.here(e.under("controller")))
    }

    /// Applies `KEY=VALUE` arguments in order ([`Scenario::set`] each), as `spinal run --set` takes them; the
    /// error names the argument, the key at fault and the reason.
    pub fn set_args<S: AsRef<str>>(&mut self, args: &[S]) -> Result<(), String> {
        for arg in args {
            let arg = arg.as_ref();
            let o = Override::parse(arg).map_err(|e| format!("--set {e}"))?;
            self.set(&o)
                .map_err(|e| format!("--set {arg}: {}", e.fault))?;
        }
        Ok(())
    }

    /// Changes one value by its dotted key (`spinal run --set`, `spinal sweep --vary`): a key under one of the
    /// scenario's own tables or fields (`duration`, `seed`, `terrain.ground.pitch_deg`, `event[0].speed`) changes
    /// the scenario, any other key (or one under `controller.`) a controller parameter. The result is checked as
    /// the file would be.
    pub fn set(&mut self, o: &Override) -> Result<(), ScenarioError> {
        let first = o.key.split(['.', '[']).next().unwrap_or_default();
        let scenario_field = [
            "name",
            "robot",
            "preset",
            "duration",
            "control_period",
            "late_commands",
            "operator",
            "terrain",
            "plant",
            "seed",
            "event",
        ]
        .contains(&first);
        let mut next = self.clone();
        if first == "controller" || !scenario_field {
            let key = o.key.strip_prefix("controller.").unwrap_or(&o.key);
            next.controller.insert(key.to_string(), o.value.clone());
        } else {
            let mut tree = serde_json::to_value(&*self).expect("scenarios serialize");
            if first == "seed" && self.seed.is_none() {
                tree["seed"] = Value::from(0);
            }
            if first == "late_commands" && self.late_commands.is_none() {
                tree["late_commands"] =
                    serde_json::json!({ "fraction": 0.0, "periods": 1, "seed": 0 });
            }
            if first == "operator" && self.operator.is_none() {
                tree["operator"] = serde_json::json!({ "heading_gain": 0.0 });
            }
            overrides::set_path(&mut tree, &o.key, o.value.clone()).map_err(|e| self.here(e))?;
            let mut read: Scenario = serde_path_to_error::deserialize(tree)
                .map_err(|e| self.bad(&e.path().to_string(), e.into_inner().to_string()))?;
            read.source.clone_from(&self.source);
            read.text.clone_from(&self.text);
            next = read;
        }
        next.validate()?;
        // The trace keeps the file as written and what was changed on top of it.
        next.text += &format!("\n# set: {} = {}\n", o.key, o.value);
        *self = next;
        Ok(())
    }

    /// The terrain as built: the seeded fields re-drawn by the scenario's seed, if it has one.
    pub fn terrain(&self) -> TerrainSpec {
        let mut spec = self.terrain.clone();
        if let Some(seed) = self.seed {
            for f in &mut spec.features {
                if let Feature::Pebbles { seed: s, .. } | Feature::Hc { seed: s, .. } = f {
                    *s = mix(seed, *s);
                }
            }
        }
        spec
    }

    /// The late-command model as built: its periods re-drawn by the scenario's seed, if it has one.
    pub fn late_commands(&self) -> Option<LateCommands> {
        self.late_commands.map(|mut late| {
            if let Some(seed) = self.seed {
                late.seed = mix(seed, late.seed);
            }
            late
        })
    }

    /// The plant settings as built: the noise seeded by the scenario's seed, if it has one.
    pub fn plant_config(&self) -> PlantConfig {
        let mut config = self.plant.clone();
        if let Some(seed) = self.seed {
            config.noise.seed = seed;
        }
        config
    }

    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let source = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ScenarioError::new(&source, "-", format!("cannot read: {e}")))?;
        Scenario::parse(&text, &source)
    }

    pub fn default_scenario() -> Scenario {
        Scenario::parse(DEFAULT_SCENARIO, "builtin:scenarios/default.toml")
            .expect("the embedded default scenario is valid")
    }

    /// The closed loop at t = 0.
    pub fn build(&self) -> Result<ClosedLoop, RunError> {
        let robot = Robot::load(&self.robot, None)
            .map_err(|e| RunError::Setup(format!("{}: robot: {e}", self.source)))?;
        if let Some(why) = crate::metrics::body_width_unreadable(&robot) {
            return Err(RunError::Setup(format!(
                "{}: robot '{}': {why}",
                self.source, self.robot
            )));
        }
        let terrain = build_terrain(&self.terrain(), &self.source)?;
        let plant = Plant::new(robot, terrain, self.plant_config())
            .map_err(|e| RunError::Setup(format!("{}: {e}", self.source)))?;
        // A load's link is known only with the robot: refused before the run, not when the event comes.
        for (i, event) in self.events.iter().enumerate() {
            if let Some(load) = &event.load {
                plant.check_load(load).map_err(|e| {
                    RunError::Setup(format!(
                        "{}: {}",
                        self.source,
                        e.under(&format!("event[{i}]"))
                    ))
                })?;
            }
        }
        let controller = Controller::new(self.controller_params()?)
            .map_err(|e| RunError::Setup(format!("{}: controller: {e}", self.source)))?;
        Ok(ClosedLoop {
            plant,
            controller,
            period: self.control_period,
            schedule: Schedule::new(&self.events, self.control_period),
            late: self.late_commands().map(CommandDelay::new),
            operator: self.operator,
        })
    }
}

/// SplitMix64 of the two seeds: nearby scenario seeds give unrelated fields (and, for `late_commands`, nearby
/// periods unrelated draws).
pub(crate) fn mix(scenario: u64, feature: u64) -> u64 {
    let mut z = scenario
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(feature);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
