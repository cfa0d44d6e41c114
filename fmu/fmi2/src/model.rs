//! What a model gives the ABI layer: its variable table, values by value reference, a step, and its state as bytes.
//!
//! The table ([`Variable`]) is the one source of truth: `modelDescription.xml` is written from it
//! ([`crate::description`]) and the ABI layer checks every get/set against it (type, causality, variability, range,
//! finiteness) before the model sees the call.

use std::path::PathBuf;

/// FMI 2.0 causality (only those a co-simulation slave of this project uses).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
}

impl Causality {
    pub fn as_str(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

impl Variability {
    /// The variability of an input or output signal of type `ty`: continuous for a Real, discrete for the other
    /// types (FMI 2.0 allows `continuous` only for Reals).
    pub fn of_signal(ty: &VarType) -> Variability {
        match ty {
            VarType::Real { .. } => Variability::Continuous,
            _ => Variability::Discrete,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Variability::Constant => "constant",
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

/// FMI 2.0 `initial`; `None` leaves the attribute out (inputs, for which the standard forbids it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Initial {
    Exact,
    Approx,
    Calculated,
    None,
}

impl Initial {
    pub fn as_str(self) -> Option<&'static str> {
        match self {
            Initial::Exact => Some("exact"),
            Initial::Approx => Some("approx"),
            Initial::Calculated => Some("calculated"),
            Initial::None => None,
        }
    }
}

/// The FMI base type of a variable, with its attributes.
#[derive(Clone, Debug, PartialEq)]
pub enum VarType {
    Real {
        unit: Option<&'static str>,
        min: Option<f64>,
        max: Option<f64>,
    },
    Integer {
        min: Option<i32>,
        max: Option<i32>,
    },
    Boolean,
    String,
    /// An enumeration declared in [`ModelInfo::enumerations`] by this name; values are the items' 1-based values.
    Enumeration(&'static str),
}

impl VarType {
    pub fn real(unit: &'static str) -> VarType {
        VarType::Real {
            unit: if unit.is_empty() { None } else { Some(unit) },
            min: None,
            max: None,
        }
    }

    /// The FMI function family that reads and writes it.
    pub fn kind(&self) -> Kind {
        match self {
            VarType::Real { .. } => Kind::Real,
            VarType::Integer { .. } | VarType::Enumeration(_) => Kind::Integer,
            VarType::Boolean => Kind::Boolean,
            VarType::String => Kind::String,
        }
    }
}

/// Which of fmi2Get/SetReal, Integer, Boolean, String serves a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Real,
    Integer,
    Boolean,
    String,
}

impl Kind {
    pub fn as_str(self) -> &'static str {
        match self {
            Kind::Real => "Real",
            Kind::Integer => "Integer",
            Kind::Boolean => "Boolean",
            Kind::String => "String",
        }
    }
}

/// A value crossing the ABI.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
}

impl Value {
    /// Which FMI function family carries this value.
    pub fn kind(&self) -> Kind {
        match self {
            Value::Real(_) => Kind::Real,
            Value::Integer(_) => Kind::Integer,
            Value::Boolean(_) => Kind::Boolean,
            Value::String(_) => Kind::String,
        }
    }

    /// The error of an accessor asked for another type than the value holds; the layer prefixes the variable's
    /// name when a model returns it from `set`.
    fn mismatch(&self, wanted: Kind) -> String {
        format!(
            "a {} value where a {} is needed",
            self.kind().as_str(),
            wanted.as_str()
        )
    }

    /// The Real it holds. No conversion from the other types: a value of the wrong type is a bug the caller must
    /// hear about, not a NaN or a 0 that runs on.
    pub fn real(&self) -> Result<f64, String> {
        match self {
            Value::Real(x) => Ok(*x),
            _ => Err(self.mismatch(Kind::Real)),
        }
    }

    /// The Integer (or enumeration item) it holds.
    pub fn integer(&self) -> Result<i32, String> {
        match self {
            Value::Integer(i) => Ok(*i),
            _ => Err(self.mismatch(Kind::Integer)),
        }
    }

    /// The Boolean it holds.
    pub fn boolean(&self) -> Result<bool, String> {
        match self {
            Value::Boolean(b) => Ok(*b),
            _ => Err(self.mismatch(Kind::Boolean)),
        }
    }

    /// The String it holds.
    pub fn string(&self) -> Result<&str, String> {
        match self {
            Value::String(s) => Ok(s),
            _ => Err(self.mismatch(Kind::String)),
        }
    }
}

/// One row of the variable table. Its value reference is its index in the table.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    /// Structured name (`lf.hip_pitch.angle`, `params.cpg.weights[1,2]`).
    pub name: String,
    pub description: String,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Initial,
    pub ty: VarType,
    /// Start value (required for inputs and for `initial` exact/approx; absent for calculated).
    pub start: Option<Value>,
}

impl Variable {
    /// A parameter with an exact start value. `Fixed` ones may be set only before fmi2ExitInitializationMode
    /// (what the model builds from them is built once), `Tunable` ones also between steps.
    pub fn parameter(
        name: impl Into<String>,
        description: impl Into<String>,
        variability: Variability,
        ty: VarType,
        start: Value,
    ) -> Variable {
        Variable {
            name: name.into(),
            description: description.into(),
            causality: Causality::Parameter,
            variability,
            initial: Initial::Exact,
            ty,
            start: Some(start),
        }
    }

    /// An input: `start` is its value until the master sets one (the standard forbids `initial` on inputs).
    /// Continuous if a Real, discrete otherwise (only Reals may be continuous).
    pub fn input(
        name: impl Into<String>,
        description: impl Into<String>,
        ty: VarType,
        start: Value,
    ) -> Variable {
        Variable {
            name: name.into(),
            description: description.into(),
            causality: Causality::Input,
            variability: Variability::of_signal(&ty),
            initial: Initial::None,
            ty,
            start: Some(start),
        }
    }

    /// An output the model calculates (no start value: it is known once the model is initialized, and listed
    /// among the `InitialUnknowns`). Continuous if a Real, discrete otherwise.
    pub fn calculated_output(
        name: impl Into<String>,
        description: impl Into<String>,
        ty: VarType,
    ) -> Variable {
        Variable {
            name: name.into(),
            description: description.into(),
            causality: Causality::Output,
            variability: Variability::of_signal(&ty),
            initial: Initial::Calculated,
            ty,
            start: None,
        }
    }

    /// An output with an exact start value, what it holds until the first step computes it. Continuous if a
    /// Real, discrete otherwise.
    pub fn exact_output(
        name: impl Into<String>,
        description: impl Into<String>,
        ty: VarType,
        start: Value,
    ) -> Variable {
        Variable {
            name: name.into(),
            description: description.into(),
            causality: Causality::Output,
            variability: Variability::of_signal(&ty),
            initial: Initial::Exact,
            ty,
            start: Some(start),
        }
    }
}

/// An enumeration type of the model description.
#[derive(Clone, Debug, PartialEq)]
pub struct Enumeration {
    pub name: &'static str,
    /// (item name, description); item k has value k + 1.
    pub items: Vec<(String, String)>,
}

/// The model-level facts of the description.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelInfo {
    /// modelName and modelIdentifier (the binary is `binaries/linux64/<identifier>.so`).
    pub identifier: &'static str,
    pub description: &'static str,
    pub version: &'static str,
    pub author: &'static str,
    pub default_step: f64,
    pub default_stop: f64,
    /// The longest communicationStepSize fmi2DoStep accepts (s). A step runs to its end inside the call (no
    /// asynchronous fmi2Pending), so this bounds how long one call can take: a step of 1e9 s is refused by name
    /// instead of running for hours.
    pub max_step: f64,
    pub enumerations: Vec<Enumeration>,
    /// Units used by the variables, each with its SI base-unit exponents (kg, m, s, rad, ...).
    pub units: Vec<Unit>,
}

/// A unit definition: name and SI exponents.
#[derive(Clone, Debug, PartialEq)]
pub struct Unit {
    pub name: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub rad: i32,
}

impl Unit {
    pub const fn new(name: &'static str, kg: i32, m: i32, s: i32, rad: i32) -> Unit {
        Unit {
            name,
            kg,
            m,
            s,
            rad,
        }
    }
}

/// The log categories every model of this layer knows (FMI 2.0 §2.2.4 names where they exist).
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    (
        "logStatusError",
        "Errors: rejected calls, bad values, failed steps",
    ),
    ("logStatusWarning", "Warnings"),
    (
        "logEvents",
        "Model events (reflex activity, plant divergence)",
    ),
    ("logCalls", "Every FMI function call with its arguments"),
];

/// Index of a category in [`LOG_CATEGORIES`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Category {
    Error = 0,
    Warning = 1,
    Events = 2,
    Calls = 3,
}

impl Category {
    pub fn name(self) -> &'static str {
        LOG_CATEGORIES[self as usize].0
    }
}

/// Why a step did not complete.
#[derive(Clone, Debug, PartialEq)]
pub enum StepError {
    /// The model cannot complete this step but is intact for inspection (e.g. the plant diverged): the layer
    /// returns fmi2Discard and enters stepFailed, where the master may read the outputs and the status, restore
    /// an earlier FMU state, reset or terminate.
    Discard(String),
    /// Anything else (an internal or I/O error): fmi2Error.
    Error(String),
}

/// The `?` of a `Result<_, String>` inside `do_step` is an error, not a discard: discarding is a decision.
impl From<String> for StepError {
    fn from(e: String) -> Self {
        StepError::Error(e)
    }
}

/// What the instance tells its model at creation.
#[derive(Clone, Debug)]
pub struct Context {
    pub instance_name: String,
    /// The FMU's `resources/` folder, from `fmuResourceLocation` (a file URI), when given.
    pub resources: Option<PathBuf>,
}

/// A message the model wants logged (category and text); the layer adds the instance name and environment.
pub type Log<'a> = &'a mut dyn FnMut(Category, &str);

/// A model exported through the FMI 2.0 Co-Simulation ABI.
///
/// The layer calls `get`/`set` only with value references of the right kind, with finite Reals inside the table's
/// min/max, and only when the FMI state machine and the variable's causality/variability allow it. The model
/// still validates meaning (e.g. a parameter set the controller rejects) and reports it as an error message that
/// the layer logs with the variable's name.
pub trait FmuModel: Sized + Send + 'static {
    fn info() -> ModelInfo;
    /// The variable table; value reference = index.
    fn variables() -> Vec<Variable>;
    fn new(ctx: &Context) -> Result<Self, String>;
    /// The current value of variable `vr` (of the kind the table says).
    fn get(&mut self, vr: u32) -> Result<Value, String>;
    /// Sets variable `vr`; `initialized` is false before fmi2ExitInitializationMode. A multi-value fmi2Set* is
    /// all or nothing: if the model rejects one value, the layer restores the model's state from before the call
    /// (through `save`/`restore`), except for a call that sets inputs only (the one a master makes every step,
    /// kept free of copies): there every value has passed the table's checks and [`Self::check_input`] first,
    /// so setting an input must not fail.
    fn set(&mut self, vr: u32, value: Value, initialized: bool) -> Result<(), String>;
    /// Whether input `vr` accepts `value` beyond the table's type and min/max (e.g. a command whose valid range
    /// depends on the parameters), without changing anything. The layer asks it for every input of an fmi2Set*
    /// before setting any.
    fn check_input(&self, _vr: u32, _value: &Value) -> Result<(), String> {
        Ok(())
    }
    /// fmi2ExitInitializationMode: the parameters are final; build what the steps need.
    fn initialize(&mut self, start_time: f64, log: Log) -> Result<(), String>;
    /// One communication step over [t, t + h]; h may vary from call to call (internal sub-stepping).
    fn do_step(&mut self, t: f64, h: f64, log: Log) -> Result<(), StepError>;
    /// Everything needed to resume bit-identically, by value.
    fn save(&self) -> Result<Vec<u8>, String>;
    /// The inverse of `save`.
    fn restore(&mut self, bytes: &[u8]) -> Result<(), String>;
    /// fmi2Terminate: flush what must be flushed.
    fn terminate(&mut self, _log: Log) -> Result<(), String> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shapes the constructors give are the ones the standard allows: no `initial` on inputs, no start on a
    /// calculated output, only Reals continuous.
    #[test]
    fn constructors_give_the_standard_shapes() {
        let i = Variable::input("a", "", VarType::Boolean, Value::Boolean(false));
        assert_eq!(
            (i.causality, i.variability, i.initial),
            (Causality::Input, Variability::Discrete, Initial::None)
        );
        assert_eq!(i.start, Some(Value::Boolean(false)));
        let o = Variable::calculated_output("b", "", VarType::real("m"));
        assert_eq!(
            (o.causality, o.variability, o.initial, o.start),
            (
                Causality::Output,
                Variability::Continuous,
                Initial::Calculated,
                None
            )
        );
        let e = Variable::exact_output("c", "", VarType::Enumeration("E"), Value::Integer(3));
        assert_eq!(
            (e.variability, e.initial, e.start),
            (
                Variability::Discrete,
                Initial::Exact,
                Some(Value::Integer(3))
            )
        );
        let p = Variable::parameter(
            "d",
            "",
            Variability::Tunable,
            VarType::String,
            Value::String("x".into()),
        );
        assert_eq!(
            (p.causality, p.variability, p.initial),
            (Causality::Parameter, Variability::Tunable, Initial::Exact)
        );
    }
}
