//! # NeuralController.fmu
//!
//! The spinal neural controller ([`spinal_controller::Controller`]) as an FMI 2.0 co-simulation slave. No
//! locomotion logic lives here: the model holds the inputs, calls `Controller::step` and exposes what it returns.
//!
//! **Timing (DESIGN.md §3).** `fmi2DoStep(t_k, H)` takes the sensor inputs set before it as `Sensors_k` (time
//! stamp t_k = the communication point), runs `Controller::step(Sensors_k, H)` — vestibular, cpg over
//! [t_k, t_k + H], reflex — and exposes `Commands_k` as its outputs when it returns. A master that then sets those
//! outputs on the plant and steps the plant over the same [t_k, t_k + H] reproduces `ClosedLoop::step` exactly.
//! A step longer than `control_period` is split into ⌈H / control_period⌉ equal control periods with the inputs
//! held (variable communication steps by internal sub-stepping); the outputs are the last period's commands.
//!
//! **Variables.** Inputs: the sensor signals (`spinal-fmu-signals` names: `lf.hip_pitch.angle`, …) and the upper
//! level `upper.u0`, `upper.speed`, `upper.turn`. Outputs: `lf.hip_pitch.torque`, … (after the torque limits),
//! `lf.state` (spring–damper A/B/C), `lf.cpg.y`, `lf.reflex.<name>` flags, `attitude.pitch|roll`.
//! Parameters: `preset` (enumeration of `spinal_controller::PRESETS`), `control_period`, `trace_file`,
//! `mechanisms.<name>` (every switch of `MECHANISMS`, tunable) and `params.<dotted TOML key>` (every number and
//! flag of the presets' parameter tables; arrays as `[i]`, matrices as `[i,j]`, 1-based).
//!
//! **Presets and overrides.** The parameter table is the union over all presets; start values are the default
//! preset's (`tekken2-low-trot`). The controller is built from the chosen preset plus the parameters that were
//! *set*; a parameter that was never set follows the preset. Setting one the chosen preset lacks (e.g.
//! `params.phase.omega` with a Matsuoka preset) is an error naming it. `upper.*` inputs follow the preset too until
//! they are set.

#![allow(non_snake_case)]

use serde::{Deserialize, Serialize};
use serde_json::Value as Json;
use spinal_controller::{
    Controller, ControllerParams, ControllerState, MECHANISMS, PRESETS, TURN_LIMIT, overrides,
    preset,
};
use spinal_fmi2::{
    Category, Causality, Context, Enumeration, FmuModel, Log, ModelInfo, StepError, Value, VarType,
    Variability, Variable,
};
use spinal_fmu_signals::{
    SensorSlot, read_sensor, sensor_variables, torque_variables, write_sensor,
};
use spinal_msgs::{
    Commands, CpgState, Leg, LegJoint, Reflex, Sensors, SpringDamperState, UpperLevel,
};
use spinal_trace::{TraceMeta, TraceWriter, topics};
use std::collections::BTreeMap;

pub use spinal_controller::DEFAULT_PRESET;
const IDENTIFIER: &str = "NeuralController";

/// A step of a path into the parameter tree.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Seg {
    Key(String),
    Index(usize),
}

#[derive(Clone, Debug, PartialEq)]
enum Slot {
    Preset,
    ControlPeriod,
    TraceFile,
    Param(Vec<Seg>),
    Mechanism(usize),
    Sensor(SensorSlot),
    Upper(usize),
    Torque(Leg, LegJoint),
    State(Leg),
    CpgY(Leg),
    Reflex(Leg, Reflex),
    Attitude(usize),
}

fn is_ident(s: &str) -> bool {
    let mut c = s.chars();
    matches!(c.next(), Some(ch) if ch == '_' || ch.is_ascii_alphabetic())
        && c.all(|ch| ch == '_' || ch.is_ascii_alphanumeric())
}

/// `cpg.weights[1,2]`-style name of a path (1-based indices, consecutive indices merged).
fn path_name(path: &[Seg]) -> String {
    let mut s = String::new();
    let mut i = 0;
    while i < path.len() {
        match &path[i] {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                if is_ident(k) {
                    s.push_str(k);
                } else {
                    s.push_str(&format!("'{}'", k.replace('\'', "\\'")));
                }
                i += 1;
            }
            Seg::Index(_) => {
                let mut idx = Vec::new();
                while let Some(Seg::Index(n)) = path.get(i) {
                    idx.push((n + 1).to_string());
                    i += 1;
                }
                s.push_str(&format!("[{}]", idx.join(",")));
            }
        }
    }
    s
}

/// The dotted TOML key of a path (for matching MECHANISMS and for messages).
fn path_key(path: &[Seg]) -> String {
    path.iter()
        .map(|s| match s {
            Seg::Key(k) => k.clone(),
            Seg::Index(i) => i.to_string(),
        })
        .collect::<Vec<_>>()
        .join(".")
}

fn leaves(v: &Json, path: &mut Vec<Seg>, out: &mut Vec<(Vec<Seg>, Json)>) {
    match v {
        Json::Object(m) => {
            for (k, x) in m {
                path.push(Seg::Key(k.clone()));
                leaves(x, path, out);
                path.pop();
            }
        }
        Json::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                path.push(Seg::Index(i));
                leaves(x, path, out);
                path.pop();
            }
        }
        Json::Number(_) | Json::Bool(_) => out.push((path.clone(), v.clone())),
        _ => {}
    }
}

fn lookup<'a>(v: &'a Json, path: &[Seg]) -> Option<&'a Json> {
    path.iter().try_fold(v, |v, s| match s {
        Seg::Key(k) => v.get(k),
        Seg::Index(i) => v.get(i),
    })
}

fn key_path(key: &str) -> Vec<Seg> {
    key.split('.').map(|k| Seg::Key(k.to_string())).collect()
}

fn preset_json(name: &str) -> Json {
    serde_json::to_value(preset(name).expect("a listed preset")).expect("parameters serialize")
}

/// The index of `DEFAULT_PRESET` in `PRESETS` (the `preset` enumeration's start, less one).
fn default_preset_index() -> usize {
    PRESETS
        .iter()
        .position(|p| *p == DEFAULT_PRESET)
        .expect("DEFAULT_PRESET is one of PRESETS")
}

/// A parameter leaf as a value of its row's type; `None` if the leaf is of another type (a row's type is that
/// of the first preset that has it, and presets of different kinds may share a path).
fn json_to_value(j: &Json, ty: &VarType) -> Option<Value> {
    match ty {
        VarType::Boolean => j.as_bool().map(Value::Boolean),
        VarType::Integer { .. } => j
            .as_i64()
            .and_then(|i| i32::try_from(i).ok())
            .map(Value::Integer),
        _ => j.as_f64().map(Value::Real),
    }
}

/// A value set through FMI as the JSON leaf it replaces.
fn value_to_json(v: &Value) -> Result<Json, String> {
    Ok(match v {
        // The layer passes only finite Reals, but a restored FMU state is bytes from outside.
        Value::Real(x) => Json::Number(
            serde_json::Number::from_f64(*x).ok_or_else(|| format!("{x} is not a finite Real"))?,
        ),
        Value::Integer(i) => Json::from(*i),
        Value::Boolean(b) => Json::Bool(*b),
        Value::String(s) => Json::String(s.clone()),
    })
}

fn reflex_name(r: Reflex) -> String {
    match serde_json::to_value(r) {
        Ok(Json::String(name)) => name,
        other => unreachable!("a Reflex serializes as its name, not {other:?}"),
    }
}

/// The variable table with the model's slot for each row (value reference = index), in the order of the
/// description.
fn table() -> Vec<(Variable, Slot)> {
    [
        setup_parameters(),
        mechanism_switches(),
        preset_gains(),
        sensor_inputs(),
        upper_level_inputs(),
        torque_outputs(),
        leg_outputs(),
        attitude_outputs(),
    ]
    .into_iter()
    .flatten()
    .collect()
}

/// What the controller is built from at fmi2ExitInitializationMode: the preset (start: the default one), the
/// longest control period and the trace path. Fixed: a preset swaps the whole parameter tree and the kind of
/// state, the period is the discretisation the state evolves with, the trace file is opened once.
fn setup_parameters() -> Vec<(Variable, Slot)> {
    let default = default_preset_index();
    vec![
        (
            Variable::parameter(
                "preset",
                "controller preset (spinal_controller::PRESETS)",
                Variability::Fixed,
                VarType::Enumeration("Preset"),
                Value::Integer(default as i32 + 1),
            ),
            Slot::Preset,
        ),
        (
            Variable::parameter(
                "control_period",
                "longest control period h; a longer communication step is split into equal periods",
                Variability::Fixed,
                VarType::Real {
                    unit: Some("s"),
                    min: Some(1e-6),
                    max: Some(0.05),
                },
                Value::Real(1e-3),
            ),
            Slot::ControlPeriod,
        ),
        (
            Variable::parameter(
                "trace_file",
                "if not empty: write an MCAP trace (sensors, attitude, cpg, commands per control period) to this path",
                Variability::Fixed,
                VarType::String,
                Value::String(String::new()),
            ),
            Slot::TraceFile,
        ),
    ]
}

/// One Boolean per switch of `MECHANISMS` (a reflex or response on or off), under the name
/// `Controller::set_enabled` knows it by rather than its parameter path. Tunable: an experiment switches a mechanism mid-run. The
/// start is the default preset's; a switch it lacks starts as the first preset that has it.
fn mechanism_switches() -> Vec<(Variable, Slot)> {
    let mut t = Vec::new();
    for (k, (name, key)) in MECHANISMS.iter().enumerate() {
        let path = key_path(key);
        let switch_of = |p: &str| lookup(&preset_json(p), &path).and_then(Json::as_bool);
        let start = switch_of(DEFAULT_PRESET)
            .or_else(|| PRESETS.iter().find_map(|p| switch_of(p)))
            .expect("every switch of MECHANISMS is a flag of some preset");
        t.push((
            Variable::parameter(
                format!("mechanisms.{name}"),
                format!(
                    "switch of {key}; reads as the chosen preset's until set (the start is the default preset's), \
                     and a value set overrides the preset even if equal to the start"
                ),
                Variability::Tunable,
                VarType::Boolean,
                Value::Boolean(start),
            ),
            Slot::Mechanism(k),
        ));
    }
    t
}

/// Every number and flag of the presets' parameter trees (less the switches, which are `mechanisms.*`), as
/// `params.<path>`. One description serves every preset, so the rows are the union of all presets' leaves: the
/// default preset's first, in its own order, then each other preset's (in `PRESETS` order) that no earlier one
/// has; a row's start is the first of these presets that has it, named in its description. Setting a row the
/// chosen preset lacks is an error (`NeuralController::effective`).
///
/// The oscillators' initial state (`<group>.initial`, `<group>.initial_phase`) is Fixed: the controller reads it
/// only when first built, and a rebuild mid-run carries the running state over. Every other leaf is Tunable: a
/// gain set between steps rebuilds the controller with its state.
fn preset_gains() -> Vec<(Variable, Slot)> {
    let mut t = Vec::new();
    let switches: Vec<String> = MECHANISMS.iter().map(|(_, k)| k.to_string()).collect();
    let mut seen: Vec<Vec<Seg>> = Vec::new();
    let mut order: Vec<&str> = vec![DEFAULT_PRESET];
    order.extend(PRESETS.iter().copied().filter(|p| *p != DEFAULT_PRESET));
    for p in order {
        let mut out = Vec::new();
        leaves(&preset_json(p), &mut Vec::new(), &mut out);
        for (path, v) in out {
            if seen.contains(&path) || switches.contains(&path_key(&path)) {
                continue;
            }
            seen.push(path.clone());
            let fixed =
                matches!(path.get(1), Some(Seg::Key(k)) if k == "initial" || k == "initial_phase");
            let (ty, start) = match &v {
                Json::Bool(b) => (VarType::Boolean, Value::Boolean(*b)),
                Json::Number(n) if n.is_f64() => (
                    VarType::real(""),
                    Value::Real(n.as_f64().expect("an f64 number")),
                ),
                Json::Number(n) => (
                    VarType::Integer {
                        min: None,
                        max: None,
                    },
                    Value::Integer(
                        n.as_i64()
                            .and_then(|i| i32::try_from(i).ok())
                            .expect("the presets' integers fit an FMI Integer (i32)"),
                    ),
                ),
                _ => unreachable!("leaves() yields numbers and flags only"),
            };
            t.push((
                Variable::parameter(
                    format!("params.{}", path_name(&path)),
                    format!(
                        "controller parameter {}; reads as the chosen preset's until set (the start is preset {p}'s), \
                         and a value set overrides the preset even if equal to the start",
                        path_key(&path)
                    ),
                    if fixed {
                        Variability::Fixed
                    } else {
                        Variability::Tunable
                    },
                    ty,
                    start,
                ),
                Slot::Param(path),
            ));
        }
    }
    t
}

/// The sensor signals, under the names the plant FMU outputs them by (`spinal-fmu-signals`), so an SSP connects
/// them by name.
fn sensor_inputs() -> Vec<(Variable, Slot)> {
    sensor_variables(Causality::Input)
        .into_iter()
        .map(|(v, s)| (v, Slot::Sensor(s)))
        .collect()
}

/// The upper level's commands (tonic input, speed, turn). Their start is the default preset's, and until the
/// master sets one it follows the chosen preset (`upper_set`), so a master that never sets them runs the
/// preset's gait.
fn upper_level_inputs() -> Vec<(Variable, Slot)> {
    let up = preset(DEFAULT_PRESET).expect("default preset").upper;
    [
        ("u0", "", "tonic input u0 to every neuron", up.u0),
        (
            "speed",
            "",
            "speed command (θ_stance rad, G5 N m/rad or ω factor, by preset)",
            up.speed,
        ),
        (
            "turn",
            "rad",
            "turn command: hip yaw offset, counter-clockwise +",
            up.turn,
        ),
    ]
    .into_iter()
    .enumerate()
    .map(|(k, (name, unit, d, start))| {
        // The turn's range is the parameters' own (TURN_LIMIT); speed's sign rule depends on the preset, so the
        // FMU checks it when set (check_input) and declares no range.
        let limit = (name == "turn").then_some(TURN_LIMIT);
        (
            Variable::input(
                format!("upper.{name}"),
                format!("{d}; follows the preset until set"),
                VarType::Real {
                    unit: (!unit.is_empty()).then_some(unit),
                    min: limit.map(|l| -l),
                    max: limit,
                },
                Value::Real(start),
            ),
            Slot::Upper(k),
        )
    })
    .collect()
}

/// The joint torques after the torque limits, under the names the plant FMU takes them by
/// (`spinal-fmu-signals`); exact start 0, nothing is commanded before the first step.
fn torque_outputs() -> Vec<(Variable, Slot)> {
    torque_variables(Causality::Output)
        .into_iter()
        .map(|(v, (leg, joint))| (v, Slot::Torque(leg, joint)))
        .collect()
}

/// Per leg, what the controller decided besides the torques: the virtual spring-damper state (exact start C,
/// stance: the state of `Commands::default`), the CPG output (calculated: the initial CPG state of the
/// parameters as they stand, readable in initialization mode) and one flag per reflex (exact start false: no
/// reflex before the first step).
fn leg_outputs() -> Vec<(Variable, Slot)> {
    let mut t = Vec::new();
    for leg in Leg::ALL {
        let p = leg.prefix();
        t.push((
            Variable::exact_output(
                format!("{p}.state"),
                format!("{p} virtual spring-damper state (A swing up, B swing forward, C stance)"),
                VarType::Enumeration("SpringDamperState"),
                Value::Integer(3),
            ),
            Slot::State(leg),
        ));
        t.push((
            Variable::calculated_output(
                format!("{p}.cpg.y"),
                format!("{p} CPG output y = -y_e + y_f (flexor/swing active when > 0)"),
                VarType::real(""),
            ),
            Slot::CpgY(leg),
        ));
        for r in Reflex::ALL {
            let name = reflex_name(r);
            t.push((
                Variable::exact_output(
                    format!("{p}.reflex.{name}"),
                    format!("{p}: {name} active in the last control period"),
                    VarType::Boolean,
                    Value::Boolean(false),
                ),
                Slot::Reflex(leg, r),
            ));
        }
    }
    t
}

/// The vestibular attitude estimate the responses use (calculated by each step; zero before the first).
fn attitude_outputs() -> Vec<(Variable, Slot)> {
    ["pitch", "roll"]
        .iter()
        .enumerate()
        .map(|(k, a)| {
            (
                Variable::calculated_output(
                    format!("attitude.{a}"),
                    format!("vestibular estimate of body {a}"),
                    VarType::real("rad"),
                ),
                Slot::Attitude(k),
            )
        })
        .collect()
}

/// The serializable part of the model (the FMU state payload).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Saved {
    preset: usize,
    control_period: f64,
    trace_file: String,
    overrides: Vec<(u32, SavedValue)>,
    upper: [f64; 3],
    upper_set: [bool; 3],
    sensors: Sensors,
    commands: Commands,
    cpg: CpgState,
    attitude: [f64; 2],
    controller: Option<ControllerState>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
enum SavedValue {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

impl From<&Value> for SavedValue {
    fn from(v: &Value) -> Self {
        match v {
            Value::Real(x) => SavedValue::Real(*x),
            Value::Integer(i) => SavedValue::Integer(*i),
            Value::Boolean(b) => SavedValue::Boolean(*b),
            Value::String(s) => SavedValue::String(s.clone()),
        }
    }
}

impl From<SavedValue> for Value {
    fn from(v: SavedValue) -> Self {
        match v {
            SavedValue::Real(x) => Value::Real(x),
            SavedValue::Integer(i) => Value::Integer(i),
            SavedValue::Boolean(b) => Value::Boolean(b),
            SavedValue::String(s) => Value::String(s),
        }
    }
}

pub struct NeuralController {
    vars: Vec<Variable>,
    slots: Vec<Slot>,
    preset: usize,
    control_period: f64,
    trace_file: String,
    /// Parameters set through FMI (params.* and mechanisms.*), by value reference.
    overrides: BTreeMap<u32, Value>,
    /// The effective parameters: preset + overrides (as JSON, and parsed).
    params_json: Json,
    params: ControllerParams,
    upper: [f64; 3],
    upper_set: [bool; 3],
    sensors: Sensors,
    commands: Commands,
    cpg: CpgState,
    attitude: [f64; 2],
    controller: Option<Controller>,
    /// Parameters changed since the controller was built.
    dirty: bool,
    /// The MCAP trace of `trace_file`: the same channels as `spinal run` writes for the controller's signals.
    trace: Option<TraceWriter>,
}

impl NeuralController {
    /// Preset + overrides (+ one candidate change), parsed and validated; errors name the FMI variable.
    fn effective(
        &self,
        preset_index: usize,
        overrides: &BTreeMap<u32, Value>,
    ) -> Result<(Json, ControllerParams), String> {
        let name = PRESETS[preset_index];
        // The rows the master set are overrides of the preset by their dotted keys, applied as the CLI's are
        // (`spinal_controller::overrides::apply`): typed, validated, and refused where the speed command replaces
        // them, judged on the result.
        let mut set = Vec::new();
        let mut rows = Vec::new();
        for (vr, v) in overrides {
            let key = match &self.slots[*vr as usize] {
                Slot::Param(p) => path_key(p),
                Slot::Mechanism(k) => MECHANISMS[*k].1.to_string(),
                _ => continue,
            };
            let var = &self.vars[*vr as usize].name;
            let value = value_to_json(v).map_err(|e| format!("'{var}': {e}"))?;
            set.push(overrides::Override {
                key: key.clone(),
                value,
            });
            rows.push((key, var));
        }
        let base = preset(name).map_err(|e| format!("preset '{name}': {e}"))?;
        let params = overrides::apply(&base, &set).map_err(|e| {
            match rows.iter().find(|(key, _)| *key == e.key) {
                Some((_, var)) => format!("'{var}' under preset '{name}': {}", e.reason),
                None => format!("preset '{name}' with the parameters set: params.{e}"),
            }
        })?;
        let j = serde_json::to_value(&params).expect("parameters serialize");
        Ok((j, params))
    }

    fn upper_level(&self) -> UpperLevel {
        self.upper_level_under(&self.params)
    }

    /// The upper-level commands under parameters `p`: those the master set, the rest `p`'s preset values.
    fn upper_level_under(&self, p: &ControllerParams) -> UpperLevel {
        let u = p.upper;
        let pick = |k: usize, preset: f64| {
            if self.upper_set[k] {
                self.upper[k]
            } else {
                preset
            }
        };
        UpperLevel {
            u0: pick(0, u.u0),
            speed: pick(1, u.speed),
            turn: pick(2, u.turn),
        }
    }

    fn build(&mut self) -> Result<(), String> {
        let mut c = Controller::new(self.params.clone()).map_err(|e| format!("params.{e}"))?;
        if let Some(old) = &self.controller {
            // A tunable parameter changed mid-run: same state, new parameters.
            c.restore(old.state().clone())
                .map_err(|e| format!("cannot carry the state over: {e}"))?;
        }
        self.cpg = *c.cpg_state();
        self.controller = Some(c);
        self.dirty = false;
        Ok(())
    }

    fn write_trace(&mut self, sensors: &Sensors) -> Result<(), String> {
        if let (Some(w), Some(c)) = (&mut self.trace, &self.controller) {
            let t = sensors.time;
            let fail =
                |e: spinal_trace::TraceError| format!("trace_file '{}': {e}", self.trace_file);
            w.write(topics::SENSORS, None, t, sensors).map_err(fail)?;
            w.write(topics::ATTITUDE, None, t, c.attitude())
                .map_err(fail)?;
            w.write(topics::CPG, None, t, c.cpg_state()).map_err(fail)?;
            w.write(topics::COMMANDS, None, t, &self.commands)
                .map_err(fail)?;
        }
        Ok(())
    }
}

impl FmuModel for NeuralController {
    fn info() -> ModelInfo {
        ModelInfo {
            identifier: IDENTIFIER,
            description: "spinal neural controller: Matsuoka CPGs (or phase oscillators), responses, reflexes and a virtual spring-damper; sensors in, joint torques out",
            version: env!("CARGO_PKG_VERSION"),
            author: "spinal",
            default_step: 1e-3,
            default_stop: 5.0,
            // 60 s of control periods (or plant sub-steps) is tens of seconds of CPU at most in one call.
            max_step: 60.0,
            enumerations: vec![
                Enumeration {
                    name: "Preset",
                    items: PRESETS
                        .iter()
                        .map(|p| (p.to_string(), format!("controller preset {p}")))
                        .collect(),
                },
                Enumeration {
                    name: "SpringDamperState",
                    items: vec![
                        ("A".into(), "swing up".into()),
                        ("B".into(), "swing forward".into()),
                        ("C".into(), "stance".into()),
                    ],
                },
            ],
            units: spinal_fmu_signals::units(),
        }
    }

    fn variables() -> Vec<Variable> {
        table().into_iter().map(|(v, _)| v).collect()
    }

    fn new(_ctx: &Context) -> Result<Self, String> {
        let (vars, slots): (Vec<_>, Vec<_>) = table().into_iter().unzip();
        let preset_index = default_preset_index();
        let params = preset(DEFAULT_PRESET).map_err(|e| e.to_string())?;
        let up = params.upper;
        let mut m = NeuralController {
            vars,
            slots,
            preset: preset_index,
            control_period: 1e-3,
            trace_file: String::new(),
            overrides: BTreeMap::new(),
            params_json: Json::Null,
            params,
            upper: [up.u0, up.speed, up.turn],
            upper_set: [false; 3],
            sensors: Sensors::default(),
            commands: Commands::default(),
            cpg: CpgState::default(),
            attitude: [0.0; 2],
            controller: None,
            dirty: true,
            trace: None,
        };
        let (j, p) = m.effective(preset_index, &BTreeMap::new())?;
        m.params_json = j;
        m.params = p;
        Ok(m)
    }

    fn get(&mut self, vr: u32) -> Result<Value, String> {
        let i = vr as usize;
        Ok(match &self.slots[i] {
            Slot::Preset => Value::Integer(self.preset as i32 + 1),
            Slot::ControlPeriod => Value::Real(self.control_period),
            Slot::TraceFile => Value::String(self.trace_file.clone()),
            Slot::Param(path) => match lookup(&self.params_json, path) {
                Some(j) => json_to_value(j, &self.vars[i].ty).ok_or_else(|| {
                    format!(
                        "preset '{}' holds {j} here, not a {}",
                        PRESETS[self.preset],
                        self.vars[i].ty.kind().as_str()
                    )
                })?,
                // A parameter the chosen preset lacks has no effect; it reads as its start, so an importer
                // that reads every parameter still can (setting it is the error).
                None => self.vars[i]
                    .start
                    .clone()
                    .expect("every parameter row has a start value"),
            },
            // A switch the chosen preset lacks is a mechanism it does not have: off.
            Slot::Mechanism(k) => match lookup(&self.params_json, &key_path(MECHANISMS[*k].1)) {
                Some(j) => Value::Boolean(j.as_bool().ok_or_else(|| {
                    format!(
                        "preset '{}' holds {j} here, not a flag",
                        PRESETS[self.preset]
                    )
                })?),
                None => Value::Boolean(false),
            },
            Slot::Sensor(s) => read_sensor(&self.sensors, *s),
            Slot::Upper(k) => {
                let u = self.upper_level();
                Value::Real([u.u0, u.speed, u.turn][*k])
            }
            Slot::Torque(leg, joint) => Value::Real(self.commands.leg(*leg).torque(*joint)),
            Slot::State(leg) => Value::Integer(match self.commands.leg(*leg).state {
                SpringDamperState::A => 1,
                SpringDamperState::B => 2,
                SpringDamperState::C => 3,
            }),
            Slot::CpgY(leg) => {
                if self.controller.is_none() || self.dirty {
                    // Initialization mode: the initial CPG state of the parameters as they stand.
                    let c =
                        Controller::new(self.params.clone()).map_err(|e| format!("params.{e}"))?;
                    return Ok(Value::Real(c.cpg_state().legs[leg.index()].y));
                }
                Value::Real(self.cpg.legs[leg.index()].y)
            }
            Slot::Reflex(leg, r) => {
                Value::Boolean(self.commands.events.legs[leg.index()].contains(*r))
            }
            Slot::Attitude(k) => Value::Real(self.attitude[*k]),
        })
    }

    fn set(&mut self, vr: u32, value: Value, _initialized: bool) -> Result<(), String> {
        match self.slots[vr as usize].clone() {
            Slot::Preset => {
                // 1-based item; the layer checked it is one of the enumeration's.
                let k = value.integer()? as usize - 1;
                let (j, p) = self.effective(k, &self.overrides)?;
                p.check_upper_level(&self.upper_level_under(&p))
                    .map_err(|e| {
                        format!("preset {} with the upper.* inputs set: {e}", PRESETS[k])
                    })?;
                self.preset = k;
                self.params_json = j;
                self.params = p;
                self.dirty = true;
            }
            Slot::ControlPeriod => self.control_period = value.real()?,
            Slot::TraceFile => self.trace_file = value.string()?.to_string(),
            Slot::Param(_) | Slot::Mechanism(_) => {
                let mut o = self.overrides.clone();
                o.insert(vr, value);
                let (j, p) = self.effective(self.preset, &o)?;
                p.check_upper_level(&self.upper_level_under(&p))
                    .map_err(|e| format!("with the upper.* inputs set: {e}"))?;
                self.overrides = o;
                self.params_json = j;
                self.params = p;
                self.dirty = true;
            }
            Slot::Sensor(s) => write_sensor(&mut self.sensors, s, &value)?,
            Slot::Upper(k) => {
                self.upper[k] = value.real()?;
                self.upper_set[k] = true;
            }
            _ => return Err("not settable".into()),
        }
        Ok(())
    }

    fn check_input(&self, vr: u32, value: &Value) -> Result<(), String> {
        if let Slot::Upper(k) = self.slots[vr as usize] {
            let mut u = self.upper_level();
            *[&mut u.u0, &mut u.speed, &mut u.turn][k] = value.real()?;
            self.params
                .check_upper_level(&u)
                .map_err(|e| format!("{e} (preset {})", PRESETS[self.preset]))?;
        }
        Ok(())
    }

    fn initialize(&mut self, start_time: f64, log: Log) -> Result<(), String> {
        self.controller = None;
        self.build()?;
        self.commands = Commands {
            time: start_time,
            ..Commands::default()
        };
        if !self.trace_file.is_empty() {
            let metadata = BTreeMap::from([
                ("preset".to_string(), PRESETS[self.preset].to_string()),
                ("parameters".to_string(), self.params.to_toml()),
                ("deployment".to_string(), "NeuralController.fmu".to_string()),
                ("version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
            ]);
            let meta = TraceMeta {
                metadata,
                attachments: vec![],
            };
            let w = TraceWriter::create(std::path::Path::new(&self.trace_file), &meta)
                .map_err(|e| format!("trace_file: {e}"))?;
            self.trace = Some(w);
        }
        log(
            Category::Events,
            &format!(
                "controller built from preset {} ({} parameters set)",
                PRESETS[self.preset],
                self.overrides.len()
            ),
        );
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64, log: Log) -> Result<(), StepError> {
        if self.dirty || self.controller.is_none() {
            self.build()?;
            log(Category::Events, &format!("parameters changed at t = {t}"));
        }
        let upper = self.upper_level();
        let n = spinal_msgs::elapsed::steps_to_cover(h, self.control_period).max(1) as usize;
        let dt = h / n as f64;
        let before = self.commands.events;
        for i in 0..n {
            let mut s = self.sensors;
            s.time = if i == 0 { t } else { t + dt * i as f64 };
            let c = self.controller.as_mut().expect("built");
            c.set_upper_level(upper);
            self.commands = c.step(&s, dt);
            self.write_trace(&s)?;
        }
        let c = self.controller.as_ref().expect("built");
        self.cpg = *c.cpg_state();
        let a = c.attitude();
        self.attitude = [a.pitch, a.roll];
        for leg in Leg::ALL {
            let now = self.commands.events.legs[leg.index()];
            for r in now.iter() {
                if !before.legs[leg.index()].contains(r) {
                    log(
                        Category::Events,
                        &format!("t = {t}: {} {} on", leg.prefix(), reflex_name(r)),
                    );
                }
            }
        }
        let bad = self
            .commands
            .legs
            .iter()
            .flat_map(|l| LegJoint::ALL.map(|j| l.torque(j)))
            .any(|x| !x.is_finite());
        if bad {
            // The commands are there to read (which joint, which leg): a discarded step, not a broken FMU.
            return Err(StepError::Discard(
                "the controller produced a non-finite torque".into(),
            ));
        }
        Ok(())
    }

    fn save(&self) -> Result<Vec<u8>, String> {
        let s = Saved {
            preset: self.preset,
            control_period: self.control_period,
            trace_file: self.trace_file.clone(),
            overrides: self.overrides.iter().map(|(k, v)| (*k, v.into())).collect(),
            upper: self.upper,
            upper_set: self.upper_set,
            sensors: self.sensors,
            commands: self.commands,
            cpg: self.cpg,
            attitude: self.attitude,
            // If parameters changed since the last step, this is still the state to carry into the rebuilt one.
            controller: self.controller.as_ref().map(|c| c.state().clone()),
        };
        serde_json::to_vec(&s).map_err(|e| e.to_string())
    }

    fn restore(&mut self, bytes: &[u8]) -> Result<(), String> {
        let s: Saved =
            serde_json::from_slice(bytes).map_err(|e| format!("controller state: {e}"))?;
        let overrides: BTreeMap<u32, Value> = s
            .overrides
            .into_iter()
            .map(|(k, v)| (k, v.into()))
            .collect();
        if overrides.keys().any(|k| *k as usize >= self.slots.len()) || s.preset >= PRESETS.len() {
            return Err("controller state: from a different variable table".into());
        }
        let (j, p) = self.effective(s.preset, &overrides)?;
        let controller = match s.controller {
            Some(st) => {
                let mut c = Controller::new(p.clone()).map_err(|e| format!("params.{e}"))?;
                c.restore(st)
                    .map_err(|e| format!("controller state: {e}"))?;
                Some(c)
            }
            None => None,
        };
        self.preset = s.preset;
        self.control_period = s.control_period;
        self.trace_file = s.trace_file;
        self.overrides = overrides;
        self.params_json = j;
        self.params = p;
        self.upper = s.upper;
        self.upper_set = s.upper_set;
        self.sensors = s.sensors;
        self.commands = s.commands;
        self.cpg = s.cpg;
        self.attitude = s.attitude;
        self.dirty = controller.is_none();
        self.controller = controller;
        Ok(())
    }

    fn terminate(&mut self, _log: Log) -> Result<(), String> {
        if let Some(w) = self.trace.take() {
            w.finish().map_err(|e| format!("trace_file: {e}"))?;
        }
        Ok(())
    }
}

spinal_fmi2::export_fmu!(NeuralController);

#[cfg(test)]
mod tests {
    use super::*;

    /// The JSON pointer of a parameter's path.
    fn pointer(path: &[Seg]) -> String {
        path.iter()
            .map(|s| match s {
                Seg::Key(k) => format!("/{k}"),
                Seg::Index(i) => format!("/{i}"),
            })
            .collect()
    }

    #[test]
    fn names_are_unique_and_structured() {
        let vars = NeuralController::variables();
        let mut names: Vec<_> = vars.iter().map(|v| v.name.clone()).collect();
        names.sort();
        let n = names.len();
        names.dedup();
        assert_eq!(n, names.len());
        assert!(
            names.iter().any(|n| n == "params.cpg.weights[1,2]"),
            "{names:?}"
        );
    }

    /// A leaf of another type than its row reads as an error naming the preset, not as NaN, 0 or false.
    #[test]
    fn a_parameter_of_another_type_reads_as_an_error() {
        let ctx = Context {
            instance_name: "c".into(),
            resources: None,
        };
        let mut m = NeuralController::new(&ctx).unwrap();
        let (vr, path) = m
            .slots
            .iter()
            .enumerate()
            .find_map(|(i, s)| match s {
                Slot::Param(p) if m.vars[i].ty.kind() == spinal_fmi2::Kind::Real => {
                    Some((i as u32, p.clone()))
                }
                _ => None,
            })
            .unwrap();
        assert!(matches!(m.get(vr), Ok(Value::Real(x)) if x.is_finite()));
        *m.params_json.pointer_mut(&pointer(&path)).unwrap() = Json::Bool(true);
        let e = m.get(vr).unwrap_err();
        assert!(
            e.contains(DEFAULT_PRESET) && e.contains("not a Real"),
            "{e}"
        );
        assert_eq!(json_to_value(&Json::from(1.5), &VarType::Boolean), None);
        assert_eq!(
            json_to_value(
                &Json::from(1i64 << 40),
                &VarType::Integer {
                    min: None,
                    max: None
                }
            ),
            None,
            "out of an FMI Integer's range"
        );
    }

    fn model() -> NeuralController {
        let ctx = Context {
            instance_name: "c".into(),
            resources: None,
        };
        NeuralController::new(&ctx).unwrap()
    }

    fn vr(m: &NeuralController, name: &str) -> u32 {
        m.vars.iter().position(|v| v.name == name).unwrap() as u32
    }

    /// A parameter the speed command overwrites every period is refused over FMI as on the CLI, naming the key
    /// and upper.speed, and changes nothing.
    #[test]
    fn a_parameter_the_speed_command_replaces_is_refused() {
        let mut m = model();
        let sd = m.params.reflex.as_ref().unwrap().spring_damper.unwrap();
        let field = sd
            .speed_command
            .replaced_key()
            .expect("the default preset has a speed command");
        let name = format!("params.reflex.spring_damper.fore.{field}");
        let before = m.params.clone();
        let e = m.set(vr(&m, &name), Value::Real(0.5), false).unwrap_err();
        assert!(e.contains(&name) && e.contains("upper.speed"), "{e}");
        assert!(m.overrides.is_empty());
        assert_eq!(m.params, before);
    }

    /// upper.turn carries the parameters' range in the table; upper.speed's sign is checked by the preset's
    /// reading of it, when set and when the preset changes under it.
    #[test]
    fn upper_level_inputs_are_checked_by_the_controller() {
        let mut m = model();
        let turn = &m.vars[vr(&m, "upper.turn") as usize];
        assert_eq!(
            turn.ty,
            VarType::Real {
                unit: Some("rad"),
                min: Some(-TURN_LIMIT),
                max: Some(TURN_LIMIT)
            }
        );
        let speed = vr(&m, "upper.speed");
        // The default preset reads speed as the stance gain G5: not negative.
        let e = m.check_input(speed, &Value::Real(-0.5)).unwrap_err();
        assert!(
            e.contains("upper.speed") && e.contains(DEFAULT_PRESET),
            "{e}"
        );
        m.check_input(speed, &Value::Real(0.5)).unwrap();
        // Under tekken-walk (θ_stance) a negative speed is an angle; switching back to a gain preset is refused.
        let tekken = PRESETS.iter().position(|p| *p == "tekken-walk").unwrap();
        m.set(vr(&m, "preset"), Value::Integer(tekken as i32 + 1), false)
            .unwrap();
        m.check_input(speed, &Value::Real(-0.9)).unwrap();
        m.set(speed, Value::Real(-0.9), false).unwrap();
        let e = m
            .set(
                vr(&m, "preset"),
                Value::Integer(default_preset_index() as i32 + 1),
                false,
            )
            .unwrap_err();
        assert!(e.contains("upper.speed"), "{e}");
        assert_eq!(m.preset, tekken, "the refused preset changed nothing");
    }

    #[test]
    fn a_non_finite_override_is_an_error_not_a_null() {
        let e = value_to_json(&Value::Real(f64::NAN)).unwrap_err();
        assert!(e.contains("NaN"), "{e}");
    }

    #[test]
    fn a_step_equals_controller_step() {
        let ctx = Context {
            instance_name: "c".into(),
            resources: None,
        };
        let mut m = NeuralController::new(&ctx).unwrap();
        m.initialize(0.0, &mut |_, _| {}).unwrap();
        let mut reference = Controller::from_preset(DEFAULT_PRESET).unwrap();
        let mut s = Sensors::default();
        s.legs[0].hip_pitch.angle = 0.1;
        s.legs[2].foot_contact = true;
        m.sensors = s;
        for k in 0..50 {
            let t = k as f64 * 1e-3;
            m.do_step(t, 1e-3, &mut |_, _| {}).unwrap();
            let mut s2 = s;
            s2.time = t;
            assert_eq!(m.commands, reference.step(&s2, 1e-3));
        }
    }
}
