//! Random call sequences through the raw C functions of the two built binaries (loaded by the `fmi` crate's
//! bindings, generated from the standard's headers): illegal orders, unknown value references, NaN/inf and
//! out-of-range values, free/reset and FMU state get/set/serialize/deserialize in odd places.
//!
//! Checked on every call: the binary returns (no crash, no unwind), the status is one of fmi2OK … fmi2Fatal, a call
//! the FMI 2.0 co-simulation state machine forbids in the current state returns fmi2Error, and so do calls whose
//! failure does not depend on the model (unknown value reference, non-finite Real, a step that does not start at
//! the FMU's time or passes stopTime). A call the standard allows whose outcome cannot depend on values (getters,
//! fmi2GetFMUstate, fmi2Reset, …) must return fmi2OK. Checked over the whole run: the heap in use (glibc's
//! `mallinfo2`, which sees the binaries' allocations too) does not grow with the number of rounds.
//!
//! One test function only: the heap count is process-wide, so nothing may run beside it.

use fmi::fmi2::CallbackFunctions;
use fmi::fmi2::binding::{self, Fmi2Binding, fmi2Component, fmi2FMUstate};
use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::schema::ScalarVariableElement;
use fmi::traits::FmiImport;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use spinal_fmu_import::{CONTROLLER, PLANT, import, packed};
use std::ffi::{CString, c_char};

#[path = "../../fmi2/tests/support/cs_state_table.rs"]
mod cs_state_table;
use cs_state_table::{CsFunction, CsState as State};

const OK: u32 = binding::fmi2Status_fmi2OK;
const WARNING: u32 = binding::fmi2Status_fmi2Warning;
const DISCARD: u32 = binding::fmi2Status_fmi2Discard;
const ERROR: u32 = binding::fmi2Status_fmi2Error;

// The states a synchronous FMU can be in (never stepInProgress, and steps are never canceled).
use State::{Error, InitializationMode, Instantiated, StepComplete, StepFailed, Terminated};

/// The functions of a random sequence, and all of them in a list to draw from.
macro_rules! calls {
    ($($call:ident),* $(,)?) => {
        #[derive(Clone, Copy, Debug)]
        enum Call { $($call),* }
        const CALLS: &[Call] = &[$(Call::$call),*];
    };
}
calls!(
    SetDebugLogging,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    DoStep,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    GetFmuState,
    SetFmuState,
    FreeFmuState,
    Serialize,
    Deserialize,
    GetRealStatus,
    CancelStep,
    FreeInstance,
);
use Call::*;

/// The states in which the standard allows `call`: the row of the standard's table (FMI 2.0 §4.2.4,
/// fmu/fmi2/tests/support/cs_state_table.rs) of the function it calls.
fn allowed(call: Call, s: State) -> bool {
    let f = match call {
        SetDebugLogging => CsFunction::SetDebugLogging,
        SetupExperiment => CsFunction::SetupExperiment,
        EnterInitializationMode => CsFunction::EnterInitializationMode,
        ExitInitializationMode => CsFunction::ExitInitializationMode,
        DoStep => CsFunction::DoStep,
        Terminate => CsFunction::Terminate,
        Reset => CsFunction::Reset,
        GetReal | GetInteger | GetBoolean | GetString => CsFunction::GetVariable,
        SetReal | SetInteger | SetBoolean => CsFunction::SetVariable,
        GetFmuState => CsFunction::GetFmuState,
        SetFmuState => CsFunction::SetFmuState,
        FreeFmuState => CsFunction::FreeFmuState,
        Serialize => CsFunction::SerializeFmuState,
        Deserialize => CsFunction::DeSerializeFmuState,
        GetRealStatus => CsFunction::GetStatus,
        CancelStep => CsFunction::CancelStep,
        FreeInstance => CsFunction::FreeInstance,
    };
    cs_state_table::allowed(f, s)
}

/// The FMI base types, for value references of the right and the wrong family.
#[derive(Clone, Copy, PartialEq)]
enum Base {
    Real,
    Integer,
    Boolean,
    String,
}

/// One loaded binary with the facts the test needs from its description.
struct Fmu {
    import: Fmi2Import,
    api: Fmi2Binding,
    guid: CString,
    resources: CString,
    bases: Vec<Base>,
}

impl Fmu {
    fn new(import: Fmi2Import, identifier: &str) -> Fmu {
        let api = import.binding(identifier).expect("the binary loads");
        let d = import.model_description();
        let mut bases = vec![Base::Real; d.num_variables()];
        for v in d.get_model_variables() {
            bases[v.value_reference as usize] = match v.elem {
                ScalarVariableElement::Real(_) => Base::Real,
                ScalarVariableElement::Integer(_) | ScalarVariableElement::Enumeration => {
                    Base::Integer
                }
                ScalarVariableElement::Boolean(_) => Base::Boolean,
                ScalarVariableElement::String => Base::String,
            };
        }
        Fmu {
            guid: CString::new(d.guid.clone()).unwrap(),
            resources: CString::new(import.canonical_resource_path_string()).unwrap(),
            import,
            api,
            bases,
        }
    }
}

/// A saved FMU state and the machine state it restores.
struct Saved {
    ptr: fmi2FMUstate,
    /// False for one deserialized from a cut buffer: fmi2SetFMUstate may refuse it.
    intact: bool,
    state: State,
    time: f64,
    stop: Option<f64>,
}

/// One instance under test with the test's own account of where the state machine is.
struct Subject<'a> {
    fmu: &'a Fmu,
    c: fmi2Component,
    state: State,
    time: f64,
    stop: Option<f64>,
    saved: Vec<Saved>,
    blob: Option<(Vec<c_char>, State, f64, Option<f64>)>,
    callbacks: Box<CallbackFunctions>,
}

impl<'a> Subject<'a> {
    fn new(fmu: &'a Fmu) -> Subject<'a> {
        let callbacks = Box::<CallbackFunctions>::default();
        let c = unsafe {
            fmu.api.fmi2Instantiate(
                c"subject".as_ptr(),
                binding::fmi2Type_fmi2CoSimulation,
                fmu.guid.as_ptr(),
                fmu.resources.as_ptr(),
                &*callbacks as *const CallbackFunctions as *const binding::fmi2CallbackFunctions,
                0,
                1,
            )
        };
        assert!(!c.is_null(), "fmi2Instantiate returned NULL");
        Subject {
            fmu,
            c,
            state: Instantiated,
            time: 0.0,
            stop: None,
            saved: Vec::new(),
            blob: None,
            callbacks,
        }
    }

    /// Frees the instance as a master must: the FMU states it still holds first, then the instance.
    fn free(self) {
        let api = &self.fmu.api;
        unsafe {
            for mut s in self.saved {
                api.fmi2FreeFMUstate(self.c, &mut s.ptr);
            }
            api.fmi2FreeInstance(self.c);
        }
        drop(self.callbacks);
    }
}

/// A random value reference: mostly of the family asked for, sometimes of another one, sometimes unknown.
fn pick_vr(rng: &mut ChaCha8Rng, fmu: &Fmu, base: Base) -> (u32, bool) {
    let n = fmu.bases.len() as u32;
    if rng.random_bool(0.1) {
        return (n + rng.random_range(0..1000), false);
    }
    let same: Vec<u32> = (0..n).filter(|&v| fmu.bases[v as usize] == base).collect();
    if !same.is_empty() && rng.random_bool(0.8) {
        (same[rng.random_range(0..same.len())], true)
    } else {
        let v = rng.random_range(0..n);
        (v, fmu.bases[v as usize] == base)
    }
}

fn random_real(rng: &mut ChaCha8Rng) -> f64 {
    match rng.random_range(0..10) {
        0 => f64::NAN,
        1 => f64::INFINITY,
        2 => f64::NEG_INFINITY,
        3 => 1e9,
        4 => -1e-12,
        _ => rng.random_range(-2.0..2.0),
    }
}

/// A call that moves the state machine on along the happy path (with sane arguments), so that random sequences
/// reach every state instead of piling up in `Error`.
fn onward(rng: &mut ChaCha8Rng, s: State) -> Call {
    match s {
        Instantiated => [SetupExperiment, EnterInitializationMode][rng.random_range(0..2)],
        InitializationMode => ExitInitializationMode,
        StepComplete => [DoStep, DoStep, DoStep, GetFmuState, Terminate][rng.random_range(0..5)],
        Terminated => Reset,
        Error | StepFailed => [Reset, SetFmuState][rng.random_range(0..2)],
        other => unreachable!("a synchronous FMU is never in {other:?}"),
    }
}

/// Runs `call` on `s` with random arguments (valid ones if `sane`); returns the status and, where the outcome
/// does not depend on the model, the status it must be.
fn run(rng: &mut ChaCha8Rng, s: &mut Subject, call: Call, sane: bool) -> (u32, Option<u32>) {
    let api = &s.fmu.api;
    let c = s.c;
    let legal = allowed(call, s.state);
    let forbidden = if legal { None } else { Some(ERROR) };
    unsafe {
        match call {
            SetDebugLogging => {
                let known = rng.random_bool(0.8);
                let cats = [if known {
                    c"logEvents"
                } else {
                    c"noSuchCategory"
                }
                .as_ptr()];
                let n = rng.random_range(0..2);
                let st = api.fmi2SetDebugLogging(c, rng.random_range(0..2), n, cats.as_ptr());
                (
                    st,
                    forbidden.or(Some(if known || n == 0 { OK } else { ERROR })),
                )
            }
            SetupExperiment => {
                let start = match sane {
                    true => 0.0,
                    false => [0.0, 0.0, 0.5, f64::NAN, f64::INFINITY][rng.random_range(0..5)],
                };
                let stop =
                    (!sane && rng.random_bool(0.5)).then(|| start + rng.random_range(0.0..0.05));
                let st = api.fmi2SetupExperiment(
                    c,
                    0,
                    0.0,
                    start,
                    stop.is_some() as i32,
                    stop.unwrap_or(0.0),
                );
                if st == OK {
                    (s.time, s.stop) = (start, stop);
                }
                (st, forbidden.or((!start.is_finite()).then_some(ERROR)))
            }
            EnterInitializationMode => (api.fmi2EnterInitializationMode(c), forbidden.or(Some(OK))),
            ExitInitializationMode => (api.fmi2ExitInitializationMode(c), forbidden),
            DoStep => {
                let h = match sane {
                    true => 1e-3,
                    false => [1e-3, 2.5e-3, 1e-4, 0.0, -1e-3, f64::NAN][rng.random_range(0..6)],
                };
                let off_time = !sane && rng.random_bool(0.15);
                let t = if off_time { s.time + 0.1 } else { s.time };
                // The layer's tolerance on stopTime is relative, 1e-9 (fmu/README.md).
                let past_stop = s
                    .stop
                    .is_some_and(|stop| t + h > stop + 1e-9 * stop.abs().max(1.0));
                let st = api.fmi2DoStep(c, t, h, 1);
                if st == OK || st == WARNING {
                    s.time = t + h;
                }
                // A NaN step is as doomed as a non-positive one.
                let doomed = off_time || h.is_nan() || h <= 0.0 || past_stop;
                (st, forbidden.or(doomed.then_some(ERROR)))
            }
            Terminate => (api.fmi2Terminate(c), forbidden),
            Reset => {
                let st = api.fmi2Reset(c);
                if st == OK {
                    (s.time, s.stop) = (0.0, None);
                }
                (st, Some(OK))
            }
            GetReal | GetInteger | GetBoolean | GetString => {
                let base = match call {
                    GetReal => Base::Real,
                    GetInteger => Base::Integer,
                    GetBoolean => Base::Boolean,
                    _ => Base::String,
                };
                let (vr, fits) = pick_vr(rng, s.fmu, base);
                let st = match base {
                    Base::Real => api.fmi2GetReal(c, &vr, 1, &mut 0.0),
                    Base::Integer => api.fmi2GetInteger(c, &vr, 1, &mut 0),
                    Base::Boolean => api.fmi2GetBoolean(c, &vr, 1, &mut 0),
                    Base::String => api.fmi2GetString(c, &vr, 1, &mut std::ptr::null()),
                };
                (st, forbidden.or(Some(if fits { OK } else { ERROR })))
            }
            SetReal => {
                let (vr, fits) = pick_vr(rng, s.fmu, Base::Real);
                let x = random_real(rng);
                let st = api.fmi2SetReal(c, &vr, 1, &x);
                (st, forbidden.or((!fits || !x.is_finite()).then_some(ERROR)))
            }
            SetInteger => {
                let (vr, fits) = pick_vr(rng, s.fmu, Base::Integer);
                let st = api.fmi2SetInteger(c, &vr, 1, &rng.random_range(-2..6));
                (st, forbidden.or((!fits).then_some(ERROR)))
            }
            SetBoolean => {
                let (vr, fits) = pick_vr(rng, s.fmu, Base::Boolean);
                let st = api.fmi2SetBoolean(c, &vr, 1, &rng.random_range(0..2));
                (st, forbidden.or((!fits).then_some(ERROR)))
            }
            GetFmuState => {
                let mut ptr: fmi2FMUstate = std::ptr::null_mut();
                let st = api.fmi2GetFMUstate(c, &mut ptr);
                if !ptr.is_null() {
                    s.saved.push(Saved {
                        ptr,
                        intact: true,
                        state: s.state,
                        time: s.time,
                        stop: s.stop,
                    });
                }
                (st, forbidden.or(Some(OK)))
            }
            SetFmuState => match s.saved.len() {
                0 => (api.fmi2SetFMUstate(c, std::ptr::null_mut()), Some(ERROR)),
                n => {
                    let k = rng.random_range(0..n);
                    let st = api.fmi2SetFMUstate(c, s.saved[k].ptr);
                    if st == OK {
                        let saved = &s.saved[k];
                        (s.time, s.stop) = (saved.time, saved.stop);
                        // The saved machine state comes back with the model's.
                        s.state = saved.state;
                        return (st, Some(OK));
                    }
                    (st, s.saved[k].intact.then_some(OK))
                }
            },
            FreeFmuState => match s.saved.len() {
                0 => (api.fmi2FreeFMUstate(c, &mut std::ptr::null_mut()), Some(OK)),
                n => {
                    let mut saved = s.saved.swap_remove(rng.random_range(0..n));
                    (api.fmi2FreeFMUstate(c, &mut saved.ptr), Some(OK))
                }
            },
            Serialize => match s.saved.len() {
                0 => (OK, Some(OK)),
                n => {
                    let saved = &s.saved[rng.random_range(0..n)];
                    let mut size = 0usize;
                    let st = api.fmi2SerializedFMUstateSize(c, saved.ptr, &mut size);
                    if st != OK {
                        return (st, Some(OK));
                    }
                    // Sometimes a buffer too small: refused, nothing written past it.
                    let short = rng.random_bool(0.2) && size > 0;
                    let mut buf = vec![0 as c_char; if short { size - 1 } else { size }];
                    let st = api.fmi2SerializeFMUstate(c, saved.ptr, buf.as_mut_ptr(), buf.len());
                    if st == OK {
                        s.blob = Some((buf, saved.state, saved.time, saved.stop));
                    }
                    (st, Some(if short { ERROR } else { OK }))
                }
            },
            Deserialize => match &s.blob {
                None => (
                    api.fmi2DeSerializeFMUstate(
                        c,
                        [0 as c_char; 4].as_ptr(),
                        4,
                        &mut std::ptr::null_mut(),
                    ),
                    Some(ERROR),
                ),
                Some((bytes, state, time, stop)) => {
                    let mut ptr: fmi2FMUstate = std::ptr::null_mut();
                    // A cut (or damaged) buffer must be refused here or at fmi2SetFMUstate, never read past.
                    let cut = if rng.random_bool(0.3) {
                        rng.random_range(0..bytes.len())
                    } else {
                        bytes.len()
                    };
                    let st = api.fmi2DeSerializeFMUstate(c, bytes.as_ptr(), cut, &mut ptr);
                    if !ptr.is_null() {
                        s.saved.push(Saved {
                            ptr,
                            intact: cut == bytes.len(),
                            state: *state,
                            time: *time,
                            stop: *stop,
                        });
                    }
                    (st, (cut == bytes.len()).then_some(OK))
                }
            },
            GetRealStatus => {
                let mut v = 0.0;
                let st = api.fmi2GetRealStatus(
                    c,
                    binding::fmi2StatusKind_fmi2LastSuccessfulTime,
                    &mut v,
                );
                if st == OK {
                    assert_eq!(v, s.time, "fmi2LastSuccessfulTime");
                }
                (st, forbidden.or(Some(OK)))
            }
            CancelStep => (api.fmi2CancelStep(c), Some(ERROR)),
            FreeInstance => unreachable!("handled by the round"),
        }
    }
}

/// Where a successful call leaves the state machine (an error leaves it in `Error` whatever the call).
fn after(call: Call, s: State) -> State {
    match call {
        EnterInitializationMode => InitializationMode,
        ExitInitializationMode => StepComplete,
        Terminate => Terminated,
        Reset => Instantiated,
        _ => s,
    }
}

/// The heap in use, the binaries' allocations included (they allocate through the same malloc).
fn heap_in_use() -> usize {
    let m = unsafe { libc::mallinfo2() };
    m.uordblks + m.hblkhd
}

/// One round: an instance, `calls` random calls (with free + re-instantiate among them), then freed.
fn round(rng: &mut ChaCha8Rng, fmu: &Fmu, calls: usize, trace: &mut Vec<String>) {
    let mut s = Subject::new(fmu);
    trace.clear();
    for _ in 0..calls {
        let sane = rng.random_bool(0.5);
        let call = match sane {
            true => onward(rng, s.state),
            false => CALLS[rng.random_range(0..CALLS.len())],
        };
        if let FreeInstance = call {
            trace.push("fmi2FreeInstance + fmi2Instantiate".into());
            std::mem::replace(&mut s, Subject::new(fmu)).free();
            continue;
        }
        let before = s.state;
        let (status, expected) = run(rng, &mut s, call, sane);
        trace.push(format!("{call:?} in {before:?} -> {status}"));
        assert!(
            status <= binding::fmi2Status_fmi2Fatal,
            "not an fmi2Status: {trace:#?}"
        );
        if let Some(e) = expected {
            assert_eq!(status, e, "{call:?} in state {before:?}: {trace:#?}");
        }
        if !matches!(call, SetFmuState) || status != OK {
            s.state = match status {
                OK | WARNING => after(call, before),
                // A step the model could not complete (e.g. the plant diverged) leaves it inspectable.
                DISCARD if matches!(call, DoStep) => StepFailed,
                _ => Error,
            };
        }
    }
    s.free();
}

#[test]
fn random_call_sequences_through_the_c_abi() {
    let p = packed(std::path::Path::new(env!("CARGO_TARGET_TMPDIR")));
    let mut rng = ChaCha8Rng::seed_from_u64(0x5e9_1a1);
    let mut trace = Vec::new();
    for id in [CONTROLLER, PLANT] {
        let fmu = Fmu::new(import(p, id), id);
        // Warm-up: whatever the binaries allocate once per process (lazy tables, thread-locals) comes first.
        for _ in 0..5 {
            round(&mut rng, &fmu, 60, &mut trace);
        }
        let base = heap_in_use();
        let rounds = 60;
        for _ in 0..rounds {
            round(&mut rng, &fmu, 60, &mut trace);
        }
        let grown = heap_in_use() as i64 - base as i64;
        // An instance or an FMU state left behind per round would be tens of kB each time.
        assert!(
            grown < 64 * 1024,
            "{id}: {grown} bytes more in use after {rounds} rounds"
        );
        drop(fmu.import);
    }
}
