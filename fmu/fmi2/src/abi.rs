//! The 34 FMI 2.0 functions (common + co-simulation), written once for any [`FmuModel`].
//!
//! - No globals: an instance is a boxed [`Instance`] behind the `fmi2Component` pointer; many instances may live
//!   in one process and run in parallel threads.
//! - Every entry runs inside `catch_unwind`: a panic becomes `fmi2Error` with a log message, never an unwind
//!   across the C ABI.
//! - Every function checks the FMI 2.0 co-simulation state machine (its allowed-state mask); an illegal call
//!   sequence returns `fmi2Error` with a message naming the function and the state.
//! - Values are checked against the variable table before the model sees them: unknown value references, wrong
//!   base type, causality/variability that forbids the set in this state, NaN/inf, and values outside min/max
//!   are rejected with a message naming the variable.
//! - After an `fmi2Error` the instance is in the error state: only getters (for diagnosis), `fmi2SetFMUstate`
//!   (to resume from a state saved before), `fmi2Reset` and `fmi2FreeInstance` are allowed (FMI 2.0 §2.1.3).
//!   The rejected call changed nothing: a multi-value fmi2Set* is all or nothing.
//! - A step the model cannot complete but can still be inspected after (the plant diverged) returns
//!   `fmi2Discard` and enters stepFailed (FMI 2.0 §4.2.3): the outputs, fmi2GetRealStatus(fmi2LastSuccessfulTime)
//!   and fmi2GetBooleanStatus(fmi2Terminated) answer there.
//! - A message the model logs as a warning goes to the logger with status fmi2Warning, and the call that logged
//!   it returns fmi2Warning (FMI 2.0 §2.1.3).

use std::ffi::{CStr, CString, c_char, c_int, c_uint, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;

use crate::description;
use crate::model::{
    Category, Causality, Context, FmuModel, Kind, StepError, Value, VarType, Variability, Variable,
};

pub type Fmi2Component = *mut c_void;
pub type Fmi2ComponentEnvironment = *mut c_void;
pub type Fmi2FmuState = *mut c_void;
pub type Fmi2ValueReference = c_uint;
pub type Fmi2Status = c_int;
pub type Fmi2Boolean = c_int;
pub type Fmi2String = *const c_char;

pub const FMI2_OK: Fmi2Status = 0;
pub const FMI2_WARNING: Fmi2Status = 1;
pub const FMI2_DISCARD: Fmi2Status = 2;
pub const FMI2_ERROR: Fmi2Status = 3;
pub const FMI2_FATAL: Fmi2Status = 4;
pub const FMI2_PENDING: Fmi2Status = 5;

/// fmi2Type
pub const FMI2_MODEL_EXCHANGE: c_int = 0;
pub const FMI2_CO_SIMULATION: c_int = 1;

/// fmi2StatusKind
pub const FMI2_DO_STEP_STATUS: c_int = 0;
pub const FMI2_PENDING_STATUS: c_int = 1;
pub const FMI2_LAST_SUCCESSFUL_TIME: c_int = 2;
pub const FMI2_TERMINATED: c_int = 3;

pub type Fmi2Logger = unsafe extern "C" fn(
    Fmi2ComponentEnvironment,
    Fmi2String,
    Fmi2Status,
    Fmi2String,
    Fmi2String,
    ...
);

#[repr(C)]
pub struct Fmi2CallbackFunctions {
    pub logger: Option<Fmi2Logger>,
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    pub step_finished: Option<unsafe extern "C" fn(Fmi2ComponentEnvironment, Fmi2Status)>,
    pub component_environment: Fmi2ComponentEnvironment,
}

/// The FMI 2.0 co-simulation states, as bits for the allowed-state masks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum State {
    Instantiated = 1,
    InitializationMode = 2,
    StepComplete = 4,
    StepInProgress = 8,
    StepFailed = 16,
    StepCanceled = 32,
    Terminated = 64,
    Error = 128,
    Fatal = 256,
}

impl State {
    fn from_bits(b: u32) -> Option<State> {
        use State::*;
        [
            Instantiated,
            InitializationMode,
            StepComplete,
            StepInProgress,
            StepFailed,
            StepCanceled,
            Terminated,
            Error,
            Fatal,
        ]
        .into_iter()
        .find(|s| *s as u32 == b)
    }
}

const INST: u32 = State::Instantiated as u32;
const INIT: u32 = State::InitializationMode as u32;
const DONE: u32 = State::StepComplete as u32;
const PROG: u32 = State::StepInProgress as u32;
const FAIL: u32 = State::StepFailed as u32;
const CANC: u32 = State::StepCanceled as u32;
const TERM: u32 = State::Terminated as u32;
const ERR: u32 = State::Error as u32;

/// Allowed-state masks, row by row the co-simulation state table of FMI 2.0 §4.2.4 (the error column: the
/// getters for diagnosis, the FMU state functions to go back to a state saved before, reset and free).
/// fmi2FreeInstance, allowed everywhere but stepInProgress (a state a synchronous step never leaves the
/// instance in), checks no mask.
pub mod mask {
    use super::*;
    pub const SET_DEBUG_LOGGING: u32 = INST | INIT | DONE | PROG | FAIL | CANC | TERM | ERR;
    pub const SETUP_EXPERIMENT: u32 = INST;
    pub const ENTER_INITIALIZATION_MODE: u32 = INST;
    pub const EXIT_INITIALIZATION_MODE: u32 = INIT;
    pub const TERMINATE: u32 = DONE | FAIL | CANC;
    pub const RESET: u32 = INST | INIT | DONE | FAIL | CANC | TERM | ERR;
    pub const GET: u32 = INIT | DONE | FAIL | CANC | TERM | ERR;
    pub const SET_REAL: u32 = INST | INIT | DONE;
    pub const SET_OTHER: u32 = INST | INIT | DONE;
    pub const GET_FMU_STATE: u32 = INST | INIT | DONE | FAIL | CANC | TERM | ERR;
    pub const SET_FMU_STATE: u32 = GET_FMU_STATE;
    pub const FREE_FMU_STATE: u32 = GET_FMU_STATE;
    pub const SERIALIZE: u32 = GET_FMU_STATE;
    pub const GET_DIRECTIONAL_DERIVATIVE: u32 = INIT | DONE | FAIL | CANC | TERM | ERR;
    pub const SET_REAL_INPUT_DERIVATIVES: u32 = INST | INIT | DONE;
    pub const GET_REAL_OUTPUT_DERIVATIVES: u32 = DONE | FAIL | CANC | TERM | ERR;
    pub const DO_STEP: u32 = DONE;
    pub const CANCEL_STEP: u32 = PROG;
    pub const GET_STATUS: u32 = DONE | PROG | FAIL | TERM;
}

/// The first word of an [`Instance`] and of a [`SavedState`], each folded with the model (see [`magic`]): an
/// fmi2FMUstate passed as an fmi2Component, or one model's component passed to another model's library, is
/// refused with fmi2Error instead of being read as what it is not.
const INSTANCE_TAG: u64 = 0x5350_494e_414c_4649; // "SPINALFI"
const SAVED_STATE_TAG: u64 = 0x5350_494e_414c_5354; // "SPINALST"
/// The first bytes of a serialized FMU state.
const STATE_MAGIC: &[u8; 8] = b"SPNLFMU\0";
/// Version of the serialized FMU state layout (header + model payload).
/// 2: the payloads carry the messages of `spinal_msgs::SCHEMA_VERSION` 2 (a sixth joint slot, hip roll).
/// 3: … of `SCHEMA_VERSION` 3 (the commands' servo laws, in the controller's saved commands).
pub const STATE_FORMAT_VERSION: u32 = 3;

/// `tag` folded with the model type (FNV-1a of its Rust type name: distinct per model, no allocation per call).
fn magic<M: FmuModel>(tag: u64) -> u64 {
    std::any::type_name::<M>()
        .bytes()
        .fold(tag ^ 0xcbf2_9ce4_8422_2325, |h, b| {
            (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
        })
}

/// The first word behind `p`, read as a plain u64 before any reference to what `p` claims to be is formed
/// (unaligned: a foreign pointer need not be aligned). NULL reads as 0.
///
/// # Safety
/// `p` must be NULL or point to at least 8 readable bytes (what the standard promises of an fmi2Component or an
/// fmi2FMUstate the caller got from an FMU).
unsafe fn first_word(p: *const c_void) -> u64 {
    if p.is_null() {
        0
    } else {
        unsafe { (p as *const u64).read_unaligned() }
    }
}

/// One FMU instance. `repr(C)` with the magic first, so [`first_word`] reads it whatever `M` is.
#[repr(C)]
pub struct Instance<M: FmuModel> {
    magic: u64,
    name: CString,
    env: Fmi2ComponentEnvironment,
    logger: Option<Fmi2Logger>,
    logging_on: bool,
    categories: [bool; crate::model::LOG_CATEGORIES.len()],
    state: State,
    guid: String,
    context: Context,
    vars: Vec<Variable>,
    start_time: f64,
    stop_time: Option<f64>,
    time: f64,
    model: M,
    /// Backing store of the strings returned by fmi2GetString (valid until the next call).
    strings: Vec<CString>,
}

/// A saved FMU state (by value). `repr(C)` with the magic first, as [`Instance`].
#[repr(C)]
struct SavedState {
    magic: u64,
    bytes: Vec<u8>,
}

// The environment pointer is the caller's; we only hand it back to the caller's logger.
unsafe impl<M: FmuModel> Send for Instance<M> {}

fn cstr(p: *const c_char) -> Option<String> {
    if p.is_null() {
        None
    } else {
        Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    }
}

fn state_name(s: State) -> &'static str {
    match s {
        State::Instantiated => "instantiated",
        State::InitializationMode => "initialization mode",
        State::StepComplete => "step complete",
        State::StepInProgress => "step in progress",
        State::StepFailed => "step failed",
        State::StepCanceled => "step canceled",
        State::Terminated => "terminated",
        State::Error => "error",
        State::Fatal => "fatal",
    }
}

impl<M: FmuModel> Instance<M> {
    fn log(&self, status: Fmi2Status, cat: Category, msg: &str) {
        let Some(logger) = self.logger else { return };
        if status < FMI2_ERROR && !(self.logging_on && self.categories[cat as usize]) {
            return;
        }
        // The message goes as the format string: escape '%' so printf-style loggers print it verbatim.
        let text = CString::new(msg.replace('%', "%%").replace('\0', " ")).unwrap_or_default();
        let cat = CString::new(cat.name()).unwrap_or_default();
        unsafe {
            logger(
                self.env,
                self.name.as_ptr(),
                status,
                cat.as_ptr(),
                text.as_ptr(),
            )
        };
    }

    /// Logs what the model reported during a call (warnings with status fmi2Warning, the rest as fmi2OK) and
    /// returns the status the call gives when it otherwise succeeds: fmi2Warning if one was a warning.
    fn log_model(&self, logs: Vec<(Category, String)>) -> Fmi2Status {
        let mut status = FMI2_OK;
        for (cat, m) in logs {
            let s = if cat == Category::Warning {
                FMI2_WARNING
            } else {
                FMI2_OK
            };
            status = status.max(s);
            self.log(s, cat, &m);
        }
        status
    }

    fn error(&mut self, msg: &str) -> Fmi2Status {
        self.log(FMI2_ERROR, Category::Error, msg);
        if self.state != State::Fatal {
            self.state = State::Error;
        }
        FMI2_ERROR
    }

    fn check(&mut self, function: &str, allowed: u32) -> Result<(), Fmi2Status> {
        if self.state as u32 & allowed == 0 {
            let msg = format!(
                "{function} is not allowed in state '{}'",
                state_name(self.state)
            );
            // An illegal call from the error/fatal state leaves that state as it is.
            self.log(FMI2_ERROR, Category::Error, &msg);
            if !matches!(self.state, State::Error | State::Fatal) {
                self.state = State::Error;
            }
            return Err(FMI2_ERROR);
        }
        if self.logging_on && self.categories[Category::Calls as usize] {
            self.log(FMI2_OK, Category::Calls, function);
        }
        Ok(())
    }

    /// May variable `v` be set now?
    fn settable(&self, v: &Variable) -> Result<(), String> {
        let st = self.state;
        let ok = match v.causality {
            Causality::Input => matches!(
                st,
                State::Instantiated | State::InitializationMode | State::StepComplete
            ),
            Causality::Parameter => match v.variability {
                Variability::Tunable => matches!(
                    st,
                    State::Instantiated | State::InitializationMode | State::StepComplete
                ),
                Variability::Fixed => {
                    matches!(st, State::Instantiated | State::InitializationMode)
                }
                _ => false,
            },
            _ => false,
        };
        if ok {
            Ok(())
        } else {
            Err(format!(
                "'{}' ({} {}) cannot be set in state '{}'",
                v.name,
                v.variability.as_str(),
                v.causality.as_str(),
                state_name(st)
            ))
        }
    }

    fn get_values(&mut self, vr: &[Fmi2ValueReference], kind: Kind) -> Result<Vec<Value>, String> {
        let mut out = Vec::with_capacity(vr.len());
        for &r in vr {
            let v = variable(&self.vars, r, kind)?;
            let value = self
                .model
                .get(r)
                .map_err(|e| format!("'{}': {e}", v.name))?;
            // A model answering with another type than its table says is a model bug: an error naming the
            // variable, not a 0, false or NaN handed to the master.
            if value.kind() != kind {
                return Err(format!(
                    "'{}': the model gave a {} value for this {} variable",
                    v.name,
                    value.kind().as_str(),
                    kind.as_str()
                ));
            }
            out.push(value);
        }
        Ok(out)
    }

    fn set_values(
        &mut self,
        vr: &[Fmi2ValueReference],
        values: Vec<Value>,
        kind: Kind,
    ) -> Result<(), String> {
        // Check every value first, so a rejected call changes nothing.
        for (&r, value) in vr.iter().zip(&values) {
            let v = variable(&self.vars, r, kind)?;
            self.settable(v)?;
            match (&v.ty, value) {
                (VarType::Real { min, max, .. }, Value::Real(x)) => {
                    if !x.is_finite() {
                        return Err(format!("'{}': {x} is not a finite value", v.name));
                    }
                    if min.is_some_and(|m| *x < m) || max.is_some_and(|m| *x > m) {
                        return Err(format!(
                            "'{}': {x} is outside [{}, {}]",
                            v.name,
                            min.map_or("-inf".into(), |m| m.to_string()),
                            max.map_or("inf".into(), |m| m.to_string())
                        ));
                    }
                }
                (VarType::Integer { min, max }, Value::Integer(i))
                    if min.is_some_and(|m| *i < m) || max.is_some_and(|m| *i > m) =>
                {
                    return Err(format!("'{}': {i} is outside its range", v.name));
                }
                (VarType::Enumeration(t), Value::Integer(i)) => {
                    let n = M::info()
                        .enumerations
                        .iter()
                        .find(|e| e.name == *t)
                        .map_or(0, |e| e.items.len());
                    if *i < 1 || *i as usize > n {
                        return Err(format!(
                            "'{}': {i} is not an item of enumeration {t} (1..{n})",
                            v.name
                        ));
                    }
                }
                _ => {}
            }
            if v.causality == Causality::Input {
                self.model
                    .check_input(r, value)
                    .map_err(|e| format!("'{}': {e}", v.name))?;
            }
        }
        let initialized = !matches!(self.state, State::Instantiated | State::InitializationMode);
        // All or nothing: the model may reject a value the table allows (a parameter set the controller refuses)
        // after it took the ones before; the state before the call is then put back. Inputs checked above
        // (check_input) cannot be rejected (FmuModel::set), so a call setting inputs only, the one a master
        // makes every step, needs no copy.
        let inputs_only = vr
            .iter()
            .all(|&r| self.vars[r as usize].causality == Causality::Input);
        let before = if vr.len() > 1 && !inputs_only {
            Some(self.model.save()?)
        } else {
            None
        };
        for (&r, value) in vr.iter().zip(values) {
            let name = &self.vars[r as usize].name;
            let r = self.model.set(r, value, initialized).map_err(|e| {
                if e.contains(name.as_str()) {
                    e
                } else {
                    format!("'{name}': {e}")
                }
            });
            if let Err(e) = r {
                if let Some(b) = &before {
                    self.model.restore(b).map_err(|r| {
                        format!("{e}; and the values set before it could not be undone: {r}")
                    })?;
                }
                return Err(e);
            }
        }
        Ok(())
    }

    fn save(&self) -> Result<Vec<u8>, String> {
        let payload = self.model.save()?;
        let mut b = Vec::with_capacity(payload.len() + 128);
        b.extend_from_slice(STATE_MAGIC);
        b.extend_from_slice(&STATE_FORMAT_VERSION.to_le_bytes());
        b.extend_from_slice(&(self.guid.len() as u32).to_le_bytes());
        b.extend_from_slice(self.guid.as_bytes());
        b.extend_from_slice(&(self.state as u32).to_le_bytes());
        b.extend_from_slice(&self.time.to_le_bytes());
        b.extend_from_slice(&self.start_time.to_le_bytes());
        b.push(self.stop_time.is_some() as u8);
        b.extend_from_slice(&self.stop_time.unwrap_or(0.0).to_le_bytes());
        b.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        b.extend_from_slice(&payload);
        Ok(b)
    }

    fn restore(&mut self, b: &[u8]) -> Result<(), String> {
        let mut at = 0usize;
        let mut take = |n: usize| -> Result<&[u8], String> {
            // n comes from the buffer itself: a corrupt length must not overflow the offset.
            let s = at
                .checked_add(n)
                .and_then(|end| b.get(at..end))
                .ok_or_else(|| {
                    format!("the FMU state is truncated or corrupt: {n} bytes wanted at offset {at} of {}", b.len())
                })?;
            at += n;
            Ok(s)
        };
        if take(8)? != STATE_MAGIC {
            return Err("not an FMU state of this FMU (bad magic)".into());
        }
        let version = u32::from_le_bytes(take(4)?.try_into().unwrap());
        if version != STATE_FORMAT_VERSION {
            return Err(format!(
                "FMU state format version {version}, this binary reads {STATE_FORMAT_VERSION}"
            ));
        }
        let n = u32::from_le_bytes(take(4)?.try_into().unwrap()) as usize;
        let guid = String::from_utf8_lossy(take(n)?).into_owned();
        if guid != self.guid {
            return Err(format!(
                "the FMU state belongs to GUID {guid}, this FMU is {}",
                self.guid
            ));
        }
        let state = State::from_bits(u32::from_le_bytes(take(4)?.try_into().unwrap()))
            .ok_or("the FMU state has an invalid machine state")?;
        let f = |s: &[u8]| f64::from_le_bytes(s.try_into().unwrap());
        let time = f(take(8)?);
        let start_time = f(take(8)?);
        let has_stop = take(1)?[0] != 0;
        let stop = f(take(8)?);
        let len = u64::from_le_bytes(take(8)?.try_into().unwrap()) as usize;
        let payload = take(len)?;
        self.model.restore(payload)?;
        self.state = state;
        self.time = time;
        self.start_time = start_time;
        self.stop_time = has_stop.then_some(stop);
        Ok(())
    }
}

/// Runs an entry point with a live instance: checks the pointer and the state mask, and turns panics into
/// `fmi2Error`.
unsafe fn with<M: FmuModel>(
    c: Fmi2Component,
    function: &str,
    allowed: u32,
    body: impl FnOnce(&mut Instance<M>) -> Fmi2Status,
) -> Fmi2Status {
    // Not an instance of this model (NULL, freed, an FMU state, another model's): nothing to log to.
    if unsafe { first_word(c) } != magic::<M>(INSTANCE_TAG) {
        return FMI2_ERROR;
    }
    let inst = unsafe { &mut *(c as *mut Instance<M>) };
    let result = catch_unwind(AssertUnwindSafe(|| {
        if let Err(s) = inst.check(function, allowed) {
            return s;
        }
        body(inst)
    }));
    match result {
        Ok(s) => s,
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            // The instance may be half-updated: only a state saved before can bring it back.
            let _ = catch_unwind(AssertUnwindSafe(|| {
                inst.error(&format!("{function}: internal error (panic): {what}"))
            }));
            inst.state = State::Error;
            FMI2_ERROR
        }
    }
}

/// The variable `vr` names, if it is of `kind`. A free function over the table, so that callers can hold the
/// variable while the model (another field of the instance) is borrowed mutably, without copying its name.
fn variable(vars: &[Variable], vr: Fmi2ValueReference, kind: Kind) -> Result<&Variable, String> {
    let v = vars
        .get(vr as usize)
        .ok_or_else(|| format!("unknown value reference {vr}"))?;
    if v.ty.kind() != kind {
        return Err(format!(
            "'{}' (value reference {vr}) is a {}, not a {}",
            v.name,
            v.ty.kind().as_str(),
            kind.as_str()
        ));
    }
    Ok(v)
}

fn status_of(inst: &mut impl ErrorSink, r: Result<(), String>, function: &str) -> Fmi2Status {
    match r {
        Ok(()) => FMI2_OK,
        Err(e) => inst.fail(&format!("{function}: {e}")),
    }
}

trait ErrorSink {
    fn fail(&mut self, msg: &str) -> Fmi2Status;
}

impl<M: FmuModel> ErrorSink for Instance<M> {
    fn fail(&mut self, msg: &str) -> Fmi2Status {
        self.error(msg)
    }
}

fn slice<'a, T>(p: *const T, n: usize) -> Result<&'a [T], String> {
    if n == 0 {
        Ok(&[])
    } else if p.is_null() {
        Err("a NULL array with a non-zero length".into())
    } else {
        Ok(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

fn slice_mut<'a, T>(p: *mut T, n: usize) -> Result<&'a mut [T], String> {
    if n == 0 {
        Ok(&mut [])
    } else if p.is_null() {
        Err("a NULL array with a non-zero length".into())
    } else {
        Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

fn resource_path(uri: &str) -> Option<PathBuf> {
    let rest = uri
        .strip_prefix("file://")
        .or_else(|| uri.strip_prefix("file:"))?;
    // file:///abs, file:/abs, file://localhost/abs
    let rest = rest.strip_prefix("localhost").unwrap_or(rest);
    let mut out = Vec::new();
    let bytes = rest.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%'
            && i + 2 < bytes.len()
            && let Ok(v) = u8::from_str_radix(std::str::from_utf8(&bytes[i + 1..i + 3]).ok()?, 16)
        {
            out.push(v);
            i += 3;
            continue;
        }
        out.push(bytes[i]);
        i += 1;
    }
    Some(PathBuf::from(String::from_utf8_lossy(&out).into_owned()))
}

// ---------------------------------------------------------------------------------------------------------------
// The entry points. `crate::export_fmu!` forwards the C symbols to these.
// ---------------------------------------------------------------------------------------------------------------

pub fn get_types_platform() -> Fmi2String {
    c"default".as_ptr()
}

pub fn get_version() -> Fmi2String {
    c"2.0".as_ptr()
}

/// # Safety
/// The pointers must be valid C strings / callback struct as the FMI standard requires (or NULL).
pub unsafe fn instantiate<M: FmuModel>(
    instance_name: Fmi2String,
    fmu_type: c_int,
    fmu_guid: Fmi2String,
    resource_location: Fmi2String,
    functions: *const Fmi2CallbackFunctions,
    _visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    let r = catch_unwind(AssertUnwindSafe(|| {
        let (logger, env) = if functions.is_null() {
            (None, std::ptr::null_mut())
        } else {
            let f = unsafe { &*functions };
            (f.logger, f.component_environment)
        };
        let name = cstr(instance_name).unwrap_or_default();
        let cname = CString::new(name.clone()).unwrap_or_default();
        let fail = |msg: String| {
            if let Some(l) = logger {
                let text = CString::new(msg.replace('%', "%%")).unwrap_or_default();
                unsafe {
                    l(
                        env,
                        cname.as_ptr(),
                        FMI2_ERROR,
                        c"logStatusError".as_ptr(),
                        text.as_ptr(),
                    )
                };
            }
            std::ptr::null_mut::<c_void>()
        };
        if name.is_empty() {
            return fail("fmi2Instantiate: instanceName must be a non-empty string".into());
        }
        if fmu_type != FMI2_CO_SIMULATION {
            return fail(format!(
                "fmi2Instantiate: {} supports co-simulation only (fmuType {fmu_type})",
                M::info().identifier
            ));
        }
        let guid = description::guid::<M>();
        match cstr(fmu_guid) {
            Some(g) if g == guid => {}
            other => {
                return fail(format!(
                    "fmi2Instantiate: GUID {} does not match this binary's {guid}",
                    other.unwrap_or_else(|| "NULL".into())
                ));
            }
        }
        let context = Context {
            instance_name: name.clone(),
            resources: cstr(resource_location).and_then(|u| resource_path(&u)),
        };
        let model = match M::new(&context) {
            Ok(m) => m,
            Err(e) => return fail(format!("fmi2Instantiate: {e}")),
        };
        let inst = Box::new(Instance::<M> {
            magic: magic::<M>(INSTANCE_TAG),
            name: cname.clone(),
            env,
            logger,
            logging_on: logging_on != 0,
            categories: [true; crate::model::LOG_CATEGORIES.len()],
            state: State::Instantiated,
            guid,
            context,
            vars: M::variables(),
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            model,
            strings: Vec::new(),
        });
        Box::into_raw(inst) as *mut c_void
    }));
    r.unwrap_or(std::ptr::null_mut())
}

/// # Safety
/// `c` must be NULL or a pointer returned by [`instantiate`] for the same `M`, not yet freed.
pub unsafe fn free_instance<M: FmuModel>(c: Fmi2Component) {
    if unsafe { first_word(c) } != magic::<M>(INSTANCE_TAG) {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let inst = unsafe { &mut *(c as *mut Instance<M>) };
        inst.magic = 0;
        drop(unsafe { Box::from_raw(c as *mut Instance<M>) });
    }));
}

/// # Safety
/// `c` as for [`free_instance`]; `categories` an array of `n` C strings.
pub unsafe fn set_debug_logging<M: FmuModel>(
    c: Fmi2Component,
    logging_on: Fmi2Boolean,
    n: usize,
    categories: *const Fmi2String,
) -> Fmi2Status {
    unsafe {
        with::<M>(c, "fmi2SetDebugLogging", mask::SET_DEBUG_LOGGING, |inst| {
            let cats = match slice(categories, n) {
                Ok(c) => c,
                Err(e) => return inst.error(&format!("fmi2SetDebugLogging: {e}")),
            };
            let on = logging_on != 0;
            if n == 0 {
                inst.logging_on = on;
                inst.categories = [on; crate::model::LOG_CATEGORIES.len()];
                return FMI2_OK;
            }
            // With categories, loggingOn applies to those only (FMI 2.0 §2.1.5): on enables exactly the listed
            // ones, off disables the listed ones and leaves the others as they were.
            let mut cs = if on {
                [false; crate::model::LOG_CATEGORIES.len()]
            } else {
                inst.categories
            };
            for &p in cats {
                let name = cstr(p).unwrap_or_default();
                match crate::model::LOG_CATEGORIES
                    .iter()
                    .position(|(n, _)| *n == name)
                {
                    Some(k) => cs[k] = on,
                    None => {
                        return inst.error(&format!(
                            "fmi2SetDebugLogging: unknown log category '{name}'"
                        ));
                    }
                }
            }
            inst.categories = cs;
            inst.logging_on = cs.iter().any(|&x| x);
            FMI2_OK
        })
    }
}

/// # Safety
/// `c` as for [`free_instance`].
pub unsafe fn setup_experiment<M: FmuModel>(
    c: Fmi2Component,
    _tolerance_defined: Fmi2Boolean,
    _tolerance: f64,
    start_time: f64,
    stop_time_defined: Fmi2Boolean,
    stop_time: f64,
) -> Fmi2Status {
    unsafe {
        with::<M>(c, "fmi2SetupExperiment", mask::SETUP_EXPERIMENT, |inst| {
            if !start_time.is_finite() {
                return inst.error(&format!(
                    "fmi2SetupExperiment: startTime {start_time} is not finite"
                ));
            }
            if stop_time_defined != 0 && !(stop_time.is_finite() && stop_time >= start_time) {
                return inst.error(&format!(
                    "fmi2SetupExperiment: stopTime {stop_time} is not a finite time after startTime {start_time}"
                ));
            }
            inst.start_time = start_time;
            inst.time = start_time;
            inst.stop_time = (stop_time_defined != 0).then_some(stop_time);
            FMI2_OK
        })
    }
}

/// # Safety
/// `c` as for [`free_instance`].
pub unsafe fn enter_initialization_mode<M: FmuModel>(c: Fmi2Component) -> Fmi2Status {
    unsafe {
        with::<M>(
            c,
            "fmi2EnterInitializationMode",
            mask::ENTER_INITIALIZATION_MODE,
            |inst| {
                inst.state = State::InitializationMode;
                FMI2_OK
            },
        )
    }
}

/// # Safety
/// `c` as for [`free_instance`].
pub unsafe fn exit_initialization_mode<M: FmuModel>(c: Fmi2Component) -> Fmi2Status {
    unsafe {
        with::<M>(
            c,
            "fmi2ExitInitializationMode",
            mask::EXIT_INITIALIZATION_MODE,
            |inst| {
                let mut logs = Vec::new();
                let r = inst.model.initialize(inst.start_time, &mut |cat, m: &str| {
                    logs.push((cat, m.to_string()))
                });
                let status = inst.log_model(logs);
                if let Err(e) = r {
                    return inst.error(&format!("fmi2ExitInitializationMode: {e}"));
                }
                inst.time = inst.start_time;
                inst.state = State::StepComplete;
                status
            },
        )
    }
}

/// # Safety
/// `c` as for [`free_instance`].
pub unsafe fn terminate<M: FmuModel>(c: Fmi2Component) -> Fmi2Status {
    unsafe {
        with::<M>(c, "fmi2Terminate", mask::TERMINATE, |inst| {
            let mut logs = Vec::new();
            let r = inst
                .model
                .terminate(&mut |cat, m: &str| logs.push((cat, m.to_string())));
            let status = inst.log_model(logs);
            if let Err(e) = r {
                return inst.error(&format!("fmi2Terminate: {e}"));
            }
            inst.state = State::Terminated;
            status
        })
    }
}

/// # Safety
/// `c` as for [`free_instance`].
pub unsafe fn reset<M: FmuModel>(c: Fmi2Component) -> Fmi2Status {
    unsafe {
        with::<M>(c, "fmi2Reset", mask::RESET, |inst| {
            match M::new(&inst.context) {
                Ok(m) => {
                    // As after fmi2Instantiate: default values, initial state and time.
                    inst.model = m;
                    inst.start_time = 0.0;
                    inst.stop_time = None;
                    inst.time = 0.0;
                    inst.state = State::Instantiated;
                    FMI2_OK
                }
                Err(e) => inst.error(&format!("fmi2Reset: {e}")),
            }
        })
    }
}

macro_rules! getter {
    ($fn:ident, $cname:literal, $ty:ty, $kind:expr, $conv:expr) => {
        /// # Safety
        /// `c` as for [`free_instance`]; `vr` and `value` arrays of length `n`.
        pub unsafe fn $fn<M: FmuModel>(
            c: Fmi2Component,
            vr: *const Fmi2ValueReference,
            n: usize,
            value: *mut $ty,
        ) -> Fmi2Status {
            unsafe {
                with::<M>(c, $cname, mask::GET, |inst| {
                    let r = (|| {
                        let vr = slice(vr, n)?;
                        let out = slice_mut(value, n)?;
                        let values = inst.get_values(vr, $kind)?;
                        let conv: fn(Value) -> Result<$ty, String> = $conv;
                        for (o, v) in out.iter_mut().zip(values) {
                            *o = conv(v)?;
                        }
                        Ok(())
                    })();
                    status_of(inst, r, $cname)
                })
            }
        }
    };
}

getter!(get_real, "fmi2GetReal", f64, Kind::Real, |v| v.real());
getter!(get_integer, "fmi2GetInteger", c_int, Kind::Integer, |v| v
    .integer());
getter!(
    get_boolean,
    "fmi2GetBoolean",
    Fmi2Boolean,
    Kind::Boolean,
    |v| v.boolean().map(c_int::from)
);

/// # Safety
/// `c` as for [`free_instance`]; `vr` and `value` arrays of length `n`.
pub unsafe fn get_string<M: FmuModel>(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    n: usize,
    value: *mut Fmi2String,
) -> Fmi2Status {
    unsafe {
        with::<M>(c, "fmi2GetString", mask::GET, |inst| {
            let r = (|| {
                let vr = slice(vr, n)?;
                let out = slice_mut(value, n)?;
                let values = inst.get_values(vr, Kind::String)?;
                inst.strings = values
                    .iter()
                    .map(|v| {
                        v.string()
                            .map(|s| CString::new(s.replace('\0', " ")).unwrap_or_default())
                    })
                    .collect::<Result<_, _>>()?;
                for (o, s) in out.iter_mut().zip(&inst.strings) {
                    *o = s.as_ptr();
                }
                Ok(())
            })();
            status_of(inst, r, "fmi2GetString")
        })
    }
}

macro_rules! setter {
    ($fn:ident, $cname:literal, $mask:expr, $ty:ty, $kind:expr, $conv:expr) => {
        /// # Safety
        /// `c` as for [`free_instance`]; `vr` and `value` arrays of length `n`.
        pub unsafe fn $fn<M: FmuModel>(
            c: Fmi2Component,
            vr: *const Fmi2ValueReference,
            n: usize,
            value: *const $ty,
        ) -> Fmi2Status {
            unsafe {
                with::<M>(c, $cname, $mask, |inst| {
                    let r = (|| {
                        let vr = slice(vr, n)?;
                        let vals = slice(value, n)?;
                        let conv: fn(&$ty) -> Result<Value, String> = $conv;
                        let vals = vals.iter().map(conv).collect::<Result<Vec<_>, _>>()?;
                        inst.set_values(vr, vals, $kind)
                    })();
                    status_of(inst, r, $cname)
                })
            }
        }
    };
}

setter!(
    set_real,
    "fmi2SetReal",
    mask::SET_REAL,
    f64,
    Kind::Real,
    |x| Ok(Value::Real(*x))
);
setter!(
    set_integer,
    "fmi2SetInteger",
    mask::SET_OTHER,
    c_int,
    Kind::Integer,
    |x| Ok(Value::Integer(*x))
);
setter!(
    set_boolean,
    "fmi2SetBoolean",
    mask::SET_OTHER,
    Fmi2Boolean,
    Kind::Boolean,
    |x| Ok(Value::Boolean(*x != 0))
);
setter!(
    set_string,
    "fmi2SetString",
    mask::SET_OTHER,
    Fmi2String,
    Kind::String,
    |p| cstr(*p)
        .map(Value::String)
        .ok_or_else(|| "a NULL string".to_string())
);

/// # Safety
/// `c` as for [`free_instance`]; `state` a valid pointer to an `fmi2FMUstate` (NULL or from this FMU).
pub unsafe fn get_fmu_state<M: FmuModel>(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    unsafe {
        with::<M>(c, "fmi2GetFMUstate", mask::GET_FMU_STATE, |inst| {
            if state.is_null() {
                return inst.error("fmi2GetFMUstate: FMUstate pointer is NULL");
            }
            let bytes = match inst.save() {
                Ok(b) => b,
                Err(e) => return inst.error(&format!("fmi2GetFMUstate: {e}")),
            };
            match saved::<M>(*state) {
                Some(existing) => existing.bytes = bytes,
                None => {
                    *state = Box::into_raw(Box::new(SavedState {
                        magic: magic::<M>(SAVED_STATE_TAG),
                        bytes,
                    })) as *mut c_void
                }
            }
            FMI2_OK
        })
    }
}

/// The saved state behind `p`, if it is one of this model's (checked as a plain word before it is referenced).
unsafe fn saved<'a, M: FmuModel>(p: Fmi2FmuState) -> Option<&'a mut SavedState> {
    if unsafe { first_word(p) } != magic::<M>(SAVED_STATE_TAG) {
        None
    } else {
        Some(unsafe { &mut *(p as *mut SavedState) })
    }
}

/// # Safety
/// `c` as for [`free_instance`]; `state` from [`get_fmu_state`] or [`deserialize_fmu_state`].
pub unsafe fn set_fmu_state<M: FmuModel>(c: Fmi2Component, state: Fmi2FmuState) -> Fmi2Status {
    unsafe {
        with::<M>(c, "fmi2SetFMUstate", mask::SET_FMU_STATE, |inst| {
            let Some(s) = saved::<M>(state) else {
                return inst.error("fmi2SetFMUstate: not an FMU state of this FMU (or NULL)");
            };
            let bytes = s.bytes.clone();
            let r = inst.restore(&bytes);
            status_of(inst, r, "fmi2SetFMUstate")
        })
    }
}

/// # Safety
/// `c` as for [`free_instance`]; `state` a pointer to an `fmi2FMUstate` of this FMU (or to NULL).
pub unsafe fn free_fmu_state<M: FmuModel>(
    c: Fmi2Component,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    unsafe {
        with::<M>(c, "fmi2FreeFMUstate", mask::FREE_FMU_STATE, |inst| {
            if state.is_null() || (*state).is_null() {
                return FMI2_OK;
            }
            match saved::<M>(*state) {
                Some(s) => {
                    s.magic = 0;
                    drop(Box::from_raw(s as *mut SavedState));
                    *state = std::ptr::null_mut();
                    FMI2_OK
                }
                None => inst.error("fmi2FreeFMUstate: not an FMU state of this FMU"),
            }
        })
    }
}

/// # Safety
/// `c` as for [`free_instance`]; `state` from this FMU; `size` a valid pointer.
pub unsafe fn serialized_fmu_state_size<M: FmuModel>(
    c: Fmi2Component,
    state: Fmi2FmuState,
    size: *mut usize,
) -> Fmi2Status {
    unsafe {
        with::<M>(
            c,
            "fmi2SerializedFMUstateSize",
            mask::SERIALIZE,
            |inst| match (saved::<M>(state), size.is_null()) {
                (Some(s), false) => {
                    *size = s.bytes.len();
                    FMI2_OK
                }
                _ => inst
                    .error("fmi2SerializedFMUstateSize: NULL size or not an FMU state of this FMU"),
            },
        )
    }
}

/// # Safety
/// `c` as for [`free_instance`]; `bytes` a buffer of `size` bytes.
pub unsafe fn serialize_fmu_state<M: FmuModel>(
    c: Fmi2Component,
    state: Fmi2FmuState,
    bytes: *mut c_char,
    size: usize,
) -> Fmi2Status {
    unsafe {
        with::<M>(c, "fmi2SerializeFMUstate", mask::SERIALIZE, |inst| {
            let Some(s) = saved::<M>(state) else {
                return inst.error("fmi2SerializeFMUstate: not an FMU state of this FMU");
            };
            if size < s.bytes.len() || bytes.is_null() {
                return inst.error(&format!(
                    "fmi2SerializeFMUstate: buffer of {size} bytes, the state needs {}",
                    s.bytes.len()
                ));
            }
            std::ptr::copy_nonoverlapping(s.bytes.as_ptr(), bytes as *mut u8, s.bytes.len());
            FMI2_OK
        })
    }
}

/// # Safety
/// `c` as for [`free_instance`]; `bytes` a buffer of `size` bytes; `state` a valid pointer.
pub unsafe fn deserialize_fmu_state<M: FmuModel>(
    c: Fmi2Component,
    bytes: *const c_char,
    size: usize,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    unsafe {
        with::<M>(c, "fmi2DeSerializeFMUstate", mask::SERIALIZE, |inst| {
            if state.is_null() {
                return inst.error("fmi2DeSerializeFMUstate: FMUstate pointer is NULL");
            }
            let data = match slice(bytes as *const u8, size) {
                Ok(d) => d.to_vec(),
                Err(e) => return inst.error(&format!("fmi2DeSerializeFMUstate: {e}")),
            };
            // Check the header now, so a foreign or damaged buffer is rejected here and not at fmi2SetFMUstate.
            let ok = data.len() >= 16
                && &data[..8] == STATE_MAGIC
                && u32::from_le_bytes(data[8..12].try_into().unwrap()) == STATE_FORMAT_VERSION;
            if !ok {
                return inst.error(&format!(
                    "fmi2DeSerializeFMUstate: not a serialized state of this FMU (format version {STATE_FORMAT_VERSION})"
                ));
            }
            let boxed = SavedState {
                magic: magic::<M>(SAVED_STATE_TAG),
                bytes: data,
            };
            match saved::<M>(*state) {
                Some(s) => *s = boxed,
                None => *state = Box::into_raw(Box::new(boxed)) as *mut c_void,
            }
            FMI2_OK
        })
    }
}

/// # Safety
/// `c` as for [`free_instance`].
pub unsafe fn get_directional_derivative<M: FmuModel>(c: Fmi2Component) -> Fmi2Status {
    unsafe {
        with::<M>(
            c,
            "fmi2GetDirectionalDerivative",
            mask::GET_DIRECTIONAL_DERIVATIVE,
            |inst| {
                inst.error("fmi2GetDirectionalDerivative: not provided (providesDirectionalDerivative=false)")
            },
        )
    }
}

/// # Safety
/// `c` as for [`free_instance`].
pub unsafe fn set_real_input_derivatives<M: FmuModel>(c: Fmi2Component, n: usize) -> Fmi2Status {
    unsafe {
        with::<M>(
            c,
            "fmi2SetRealInputDerivatives",
            mask::SET_REAL_INPUT_DERIVATIVES,
            |inst| {
                if n == 0 {
                    return FMI2_OK;
                }
                inst.error("fmi2SetRealInputDerivatives: inputs are held constant over a step (canInterpolateInputs=false)")
            },
        )
    }
}

/// # Safety
/// `c` as for [`free_instance`].
pub unsafe fn get_real_output_derivatives<M: FmuModel>(c: Fmi2Component, n: usize) -> Fmi2Status {
    unsafe {
        with::<M>(
            c,
            "fmi2GetRealOutputDerivatives",
            mask::GET_REAL_OUTPUT_DERIVATIVES,
            |inst| {
                if n == 0 {
                    return FMI2_OK;
                }
                inst.error(
                    "fmi2GetRealOutputDerivatives: not provided (maxOutputDerivativeOrder=0)",
                )
            },
        )
    }
}

/// # Safety
/// `c` as for [`free_instance`].
pub unsafe fn do_step<M: FmuModel>(
    c: Fmi2Component,
    t: f64,
    h: f64,
    _no_set_prior: Fmi2Boolean,
) -> Fmi2Status {
    unsafe {
        with::<M>(c, "fmi2DoStep", mask::DO_STEP, |inst| {
            if !(t.is_finite() && h.is_finite() && h > 0.0) {
                return inst.error(&format!(
                    "fmi2DoStep: currentCommunicationPoint {t} and communicationStepSize {h} must be finite, the step > 0"
                ));
            }
            let tol = 1e-9 * inst.time.abs().max(1.0);
            if (t - inst.time).abs() > tol {
                return inst.error(&format!(
                    "fmi2DoStep: currentCommunicationPoint {t} is not the FMU's time {} (the last step ended there)",
                    inst.time
                ));
            }
            let max = M::info().max_step;
            if h > max {
                return inst.error(&format!(
                    "fmi2DoStep: communicationStepSize {h} s is above this FMU's maximum of {max} s (a step runs to \
                     its end inside the call; take several)"
                ));
            }
            if let Some(stop) = inst.stop_time
                && t + h > stop + 1e-9 * stop.abs().max(1.0)
            {
                return inst.error(&format!(
                    "fmi2DoStep: the step [{t}, {}] goes past stopTime {stop}",
                    t + h
                ));
            }
            let mut logs = Vec::new();
            let r = inst
                .model
                .do_step(t, h, &mut |cat, m: &str| logs.push((cat, m.to_string())));
            let status = inst.log_model(logs);
            match r {
                Ok(()) => {
                    inst.time = t + h;
                    status
                }
                Err(StepError::Discard(e)) => {
                    // The time stays at t, the end of the last successful step (fmi2LastSuccessfulTime).
                    inst.log(
                        FMI2_DISCARD,
                        Category::Error,
                        &format!("fmi2DoStep over [{t}, {}]: {e}", t + h),
                    );
                    inst.state = State::StepFailed;
                    FMI2_DISCARD
                }
                Err(StepError::Error(e)) => inst.error(&format!("fmi2DoStep at t = {t}: {e}")),
            }
        })
    }
}

/// # Safety
/// `c` as for [`free_instance`].
pub unsafe fn cancel_step<M: FmuModel>(c: Fmi2Component) -> Fmi2Status {
    // Steps run synchronously, so there is never a step in progress: the mask rejects every call.
    unsafe { with::<M>(c, "fmi2CancelStep", mask::CANCEL_STEP, |_| FMI2_OK) }
}

/// The answer of a status getter the standard defines but this FMU cannot give: fmi2Discard (FMI 2.0 §2.1.3, "the
/// slave is not able to return the required status information"), logged, the state unchanged.
fn unavailable<M: FmuModel>(inst: &Instance<M>, msg: &str) -> Fmi2Status {
    inst.log(FMI2_DISCARD, Category::Error, msg);
    FMI2_DISCARD
}

/// # Safety
/// `c` as for [`free_instance`]; `value` a valid pointer.
pub unsafe fn get_status<M: FmuModel>(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2Status,
) -> Fmi2Status {
    unsafe {
        with::<M>(c, "fmi2GetStatus", mask::GET_STATUS, |inst| {
            if value.is_null() || kind != FMI2_DO_STEP_STATUS {
                return inst.error(&format!(
                    "fmi2GetStatus: status kind {kind} is not an fmi2Status kind (only fmi2DoStepStatus), or value is NULL"
                ));
            }
            // fmi2DoStepStatus is the result of an asynchronous step, and steps here are synchronous.
            unavailable(
                inst,
                "fmi2GetStatus(fmi2DoStepStatus): no asynchronous step (fmi2DoStep never returns fmi2Pending here)",
            )
        })
    }
}

/// # Safety
/// `c` as for [`free_instance`]; `value` a valid pointer.
pub unsafe fn get_real_status<M: FmuModel>(
    c: Fmi2Component,
    kind: c_int,
    value: *mut f64,
) -> Fmi2Status {
    unsafe {
        with::<M>(c, "fmi2GetRealStatus", mask::GET_STATUS, |inst| {
            if value.is_null() || kind != FMI2_LAST_SUCCESSFUL_TIME {
                return inst.error(&format!(
                    "fmi2GetRealStatus: status kind {kind} is not a Real status kind (only fmi2LastSuccessfulTime), or value is NULL"
                ));
            }
            // The end of the last completed step: a failed step leaves the time where it started.
            *value = inst.time;
            FMI2_OK
        })
    }
}

/// # Safety
/// `c` as for [`free_instance`]; `value` a valid pointer.
pub unsafe fn get_integer_status<M: FmuModel>(
    c: Fmi2Component,
    kind: c_int,
    _value: *mut c_int,
) -> Fmi2Status {
    unsafe {
        with::<M>(c, "fmi2GetIntegerStatus", mask::GET_STATUS, |inst| {
            inst.error(&format!(
                "fmi2GetIntegerStatus: status kind {kind}: FMI 2.0 defines no Integer status"
            ))
        })
    }
}

/// # Safety
/// `c` as for [`free_instance`]; `value` a valid pointer.
pub unsafe fn get_boolean_status<M: FmuModel>(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    unsafe {
        with::<M>(c, "fmi2GetBooleanStatus", mask::GET_STATUS, |inst| {
            if value.is_null() || kind != FMI2_TERMINATED {
                return inst.error(&format!(
                    "fmi2GetBooleanStatus: status kind {kind} is not a Boolean status kind (only fmi2Terminated), or value is NULL"
                ));
            }
            // After a discarded step the model cannot go on from here (a diverged plant stays stopped): the
            // slave wants the simulation to end, unless the master restores an earlier FMU state.
            *value = (inst.state == State::StepFailed) as Fmi2Boolean;
            FMI2_OK
        })
    }
}

/// # Safety
/// `c` as for [`free_instance`]; `value` a valid pointer.
pub unsafe fn get_string_status<M: FmuModel>(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2String,
) -> Fmi2Status {
    unsafe {
        with::<M>(c, "fmi2GetStringStatus", mask::GET_STATUS, |inst| {
            if value.is_null() || kind != FMI2_PENDING_STATUS {
                return inst.error(&format!(
                    "fmi2GetStringStatus: status kind {kind} is not a String status kind (only fmi2PendingStatus), or value is NULL"
                ));
            }
            // fmi2PendingStatus describes a running asynchronous step; why a step failed is in the log.
            unavailable(
                inst,
                "fmi2GetStringStatus(fmi2PendingStatus): no asynchronous step (fmi2DoStep never returns fmi2Pending here)",
            )
        })
    }
}
