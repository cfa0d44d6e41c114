//! The ABI layer driven directly: a toy model, the state machine, the checks, and random call sequences with
//! random (often invalid) arguments checked against the standard's state table, that must never crash, and must
//! leave the instance usable after a reset.

#[path = "support/cs_state_table.rs"]
mod cs_state_table;
use cs_state_table::{CsFunction, CsState, allowed};

use spinal_fmi2::abi::{self, *};
use spinal_fmi2::{
    Causality, Context, FmuModel, Initial, Log, ModelInfo, StepError, Value, VarType, Variability,
    Variable,
};
use std::ffi::{CString, c_char};

/// x' = -k x + u over each step (explicit sub-steps of 1 ms); y = x. The model refuses k = 7 (a value its table
/// allows), warns while u > 5 and discards a step that takes x out of [-1e3, 1e3]. `ID` makes distinct model
/// types of the same code, for the tests of one model's pointers given to another's functions.
struct ToyOf<const ID: u8> {
    k: f64,
    u: f64,
    x: f64,
}

type Toy = ToyOf<0>;
/// Another model type, for the pointer checks.
type Other = ToyOf<1>;

impl<const ID: u8> FmuModel for ToyOf<ID> {
    fn info() -> ModelInfo {
        ModelInfo {
            identifier: "Toy",
            description: "toy",
            version: "1",
            author: "",
            default_step: 1e-3,
            default_stop: 1.0,
            max_step: 1.0,
            enumerations: vec![],
            units: vec![],
        }
    }
    fn variables() -> Vec<Variable> {
        let v = |name: &str, c, var, init, min: Option<f64>, start: Option<f64>| Variable {
            name: name.into(),
            description: String::new(),
            causality: c,
            variability: var,
            initial: init,
            ty: VarType::Real {
                unit: None,
                min,
                max: min.map(|_| 10.0),
            },
            start: start.map(Value::Real),
        };
        vec![
            v(
                "k",
                Causality::Parameter,
                Variability::Tunable,
                Initial::Exact,
                Some(0.0),
                Some(1.0),
            ),
            v(
                "u",
                Causality::Input,
                Variability::Continuous,
                Initial::None,
                None,
                Some(0.0),
            ),
            v(
                "y",
                Causality::Output,
                Variability::Continuous,
                Initial::Calculated,
                None,
                None,
            ),
        ]
    }
    fn new(_: &Context) -> Result<Self, String> {
        Ok(ToyOf {
            k: 1.0,
            u: 0.0,
            x: 1.0,
        })
    }
    fn get(&mut self, vr: u32) -> Result<Value, String> {
        Ok(Value::Real([self.k, self.u, self.x][vr as usize]))
    }
    fn set(&mut self, vr: u32, v: Value, _: bool) -> Result<(), String> {
        match vr {
            0 if v.real()? == 7.0 => return Err("k = 7 is refused by the model".into()),
            0 => self.k = v.real()?,
            1 => self.u = v.real()?,
            _ => return Err("no".into()),
        }
        Ok(())
    }
    fn initialize(&mut self, _: f64, _: Log) -> Result<(), String> {
        Ok(())
    }
    fn do_step(&mut self, _t: f64, h: f64, log: Log) -> Result<(), StepError> {
        if h > 0.5 {
            panic!("a model bug the layer must contain");
        }
        if self.u > 5.0 {
            log(spinal_fmi2::Category::Warning, "u above 5");
        }
        let n = (h / 1e-3).ceil().max(1.0) as usize;
        for _ in 0..n {
            self.x += h / n as f64 * (-self.k * self.x + self.u);
        }
        if self.x.abs() > 1e3 {
            return Err(StepError::Discard(format!(
                "x = {} left [-1e3, 1e3]",
                self.x
            )));
        }
        Ok(())
    }
    fn save(&self) -> Result<Vec<u8>, String> {
        Ok([self.k, self.u, self.x]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect())
    }
    fn restore(&mut self, b: &[u8]) -> Result<(), String> {
        if b.len() != 24 {
            return Err("bad state".into());
        }
        let f = |i: usize| f64::from_le_bytes(b[i * 8..i * 8 + 8].try_into().unwrap());
        (self.k, self.u, self.x) = (f(0), f(1), f(2));
        Ok(())
    }
}

fn instance() -> Fmi2Component {
    let guid = CString::new(spinal_fmi2::description::guid::<Toy>()).unwrap();
    unsafe {
        abi::instantiate::<Toy>(
            c"toy".as_ptr(),
            FMI2_CO_SIMULATION,
            guid.as_ptr(),
            std::ptr::null(),
            std::ptr::null(),
            0,
            0,
        )
    }
}

fn init(c: Fmi2Component) {
    unsafe {
        assert_eq!(
            abi::setup_experiment::<Toy>(c, 0, 0.0, 0.0, 0, 0.0),
            FMI2_OK
        );
        assert_eq!(abi::enter_initialization_mode::<Toy>(c), FMI2_OK);
        assert_eq!(abi::exit_initialization_mode::<Toy>(c), FMI2_OK);
    }
}

/// The bytes of FMU state `s` of instance `c`, through fmi2SerializedFMUstateSize and fmi2SerializeFMUstate.
fn serialized(c: Fmi2Component, s: Fmi2FmuState) -> Vec<c_char> {
    let mut size = 0usize;
    unsafe {
        assert_eq!(
            abi::serialized_fmu_state_size::<Toy>(c, s, &mut size),
            FMI2_OK
        );
        let mut buf = vec![0 as c_char; size];
        assert_eq!(
            abi::serialize_fmu_state::<Toy>(c, s, buf.as_mut_ptr(), size),
            FMI2_OK
        );
        buf
    }
}

fn y(c: Fmi2Component) -> f64 {
    let mut v = 0.0;
    assert_eq!(unsafe { abi::get_real::<Toy>(c, &2, 1, &mut v) }, FMI2_OK);
    v
}

#[test]
fn the_description_validates_its_own_structure() {
    let xml = spinal_fmi2::description::model_description::<Toy>("2024-01-01T00:00:00Z");
    assert!(xml.contains("variableNamingConvention=\"structured\""));
    assert!(xml.contains("<Outputs>\n      <Unknown index=\"3\" dependencies=\"\"/>"));
    assert!(xml.contains("<InitialUnknowns>\n      <Unknown index=\"3\"/>"));
    assert!(xml.contains(&spinal_fmi2::description::guid::<Toy>()));
}

#[test]
fn wrong_guid_or_type_is_refused() {
    unsafe {
        let c = abi::instantiate::<Toy>(
            c"t".as_ptr(),
            FMI2_CO_SIMULATION,
            c"{x}".as_ptr(),
            std::ptr::null(),
            std::ptr::null(),
            0,
            0,
        );
        assert!(c.is_null());
        let g = CString::new(spinal_fmi2::description::guid::<Toy>()).unwrap();
        let c = abi::instantiate::<Toy>(
            c"t".as_ptr(),
            FMI2_MODEL_EXCHANGE,
            g.as_ptr(),
            std::ptr::null(),
            std::ptr::null(),
            0,
            0,
        );
        assert!(c.is_null());
    }
}

#[test]
fn state_machine_checks_values_and_state_round_trip() {
    let c = instance();
    unsafe {
        assert_eq!(abi::do_step::<Toy>(c, 0.0, 1e-3, 0), FMI2_ERROR); // not initialized
        assert_eq!(abi::reset::<Toy>(c), FMI2_OK);
        init(c);
        assert_eq!(abi::set_real::<Toy>(c, &1, 1, &f64::NAN), FMI2_ERROR);
        assert_eq!(abi::reset::<Toy>(c), FMI2_OK);
        init(c);
        assert_eq!(abi::set_real::<Toy>(c, &0, 1, &11.0), FMI2_ERROR); // above max
        assert_eq!(abi::reset::<Toy>(c), FMI2_OK);
        init(c);
        let mut v = 0.0;
        assert_eq!(abi::get_real::<Toy>(c, &7, 1, &mut v), FMI2_ERROR); // unknown vr
        assert_eq!(abi::reset::<Toy>(c), FMI2_OK);
        init(c);
        assert_eq!(abi::do_step::<Toy>(c, 0.0, 1e-3, 0), FMI2_OK);
        let mut s: Fmi2FmuState = std::ptr::null_mut();
        assert_eq!(abi::get_fmu_state::<Toy>(c, &mut s), FMI2_OK);
        let mut buf = serialized(c, s);
        let size = buf.len();
        assert_eq!(abi::do_step::<Toy>(c, 1e-3, 1e-3, 0), FMI2_OK);
        let after = y(c);
        // Another instance picks the serialized state up, time and machine state included.
        let d = instance();
        let mut s2: Fmi2FmuState = std::ptr::null_mut();
        assert_eq!(
            abi::deserialize_fmu_state::<Toy>(d, buf.as_ptr(), size, &mut s2),
            FMI2_OK
        );
        assert_eq!(abi::set_fmu_state::<Toy>(d, s2), FMI2_OK);
        assert_eq!(abi::do_step::<Toy>(d, 1e-3, 1e-3, 0), FMI2_OK);
        assert_eq!(y(d).to_bits(), after.to_bits());
        // A damaged buffer is refused.
        buf[0] = 0;
        let mut s3: Fmi2FmuState = std::ptr::null_mut();
        assert_eq!(
            abi::deserialize_fmu_state::<Toy>(d, buf.as_ptr(), size, &mut s3),
            FMI2_ERROR
        );
        // A panic inside the model is contained.
        assert_eq!(abi::reset::<Toy>(d), FMI2_OK);
        init(d);
        assert_eq!(abi::do_step::<Toy>(d, 0.0, 0.9, 0), FMI2_ERROR);
        assert_eq!(abi::set_fmu_state::<Toy>(d, s2), FMI2_OK); // and a saved state brings it back
        assert_eq!(abi::do_step::<Toy>(d, 1e-3, 1e-3, 0), FMI2_OK);
        for st in [&mut s, &mut s2] {
            assert_eq!(abi::free_fmu_state::<Toy>(c, st), FMI2_OK);
        }
        abi::free_instance::<Toy>(c);
        abi::free_instance::<Toy>(d);
    }
}

/// Reads k, u, y (value references 0, 1, 2).
fn values(c: Fmi2Component) -> [f64; 3] {
    let mut v = [0.0; 3];
    assert_eq!(
        unsafe { abi::get_real::<Toy>(c, [0, 1, 2].as_ptr(), 3, v.as_mut_ptr()) },
        FMI2_OK
    );
    v
}

/// Random calls with random (often invalid) arguments, checked against the standard's state table kept by the
/// test itself: a call the table forbids in the state the test knows the instance is in returns fmi2Error and
/// changes no value; a call it allows whose outcome cannot depend on the arguments (fmi2Reset, a getter of a
/// known variable, fmi2GetRealStatus(fmi2LastSuccessfulTime)) answers fmi2OK, the status the right time.
#[test]
fn random_call_sequences_follow_the_standard_state_table() {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        seed
    };
    let reals = [
        0.0,
        1e-3,
        -1.0,
        2.0,
        20.0,
        f64::NAN,
        f64::INFINITY,
        0.9,
        1e-9,
        7.0,
        1e7,
    ];
    let mut seen = std::collections::BTreeSet::new();
    for _round in 0..200 {
        let c = instance();
        // The FMU states taken, with the machine state and time each restores.
        let mut states: Vec<(Fmi2FmuState, CsState, f64)> = Vec::new();
        let mut blob: Option<(Vec<c_char>, CsState, f64)> = None;
        let mut st = CsState::Instantiated;
        let mut t = 0.0;
        for _ in 0..60 {
            let r = rnd();
            // Half the calls move the instance on (as a master would), so the sequences reach the later states.
            let sane = (r >> 40) & 1 == 0;
            let x = if sane {
                1e-3
            } else {
                reals[(r >> 8) as usize % reals.len()]
            };
            let vr = (r >> 16) as u32 % 5;
            let choice = match (sane, st) {
                (true, CsState::Instantiated) => 1,
                (true, CsState::InitializationMode) => 2,
                (true, CsState::StepComplete) if r & 64 == 0 => 3,
                // An input that makes the next step diverge (discarded).
                (true, CsState::StepComplete) if r & 128 == 0 => 21,
                (true, CsState::Error | CsState::StepFailed | CsState::Terminated) => 16,
                _ => r % 21,
            };
            let function = match choice {
                0 => CsFunction::SetupExperiment,
                1 => CsFunction::EnterInitializationMode,
                2 => CsFunction::ExitInitializationMode,
                3..=5 => CsFunction::DoStep,
                6 | 7 | 10 | 21 => CsFunction::SetVariable,
                8 | 9 => CsFunction::GetVariable,
                11 => CsFunction::GetFmuState,
                12 => CsFunction::SetFmuState,
                13 => CsFunction::SerializeFmuState,
                14 => CsFunction::DeSerializeFmuState,
                15 => CsFunction::Terminate,
                16 => CsFunction::Reset,
                17 => CsFunction::CancelStep,
                18 => CsFunction::SetDebugLogging,
                _ => CsFunction::GetStatus,
            };
            let legal = allowed(function, st);
            let before = allowed(CsFunction::GetVariable, st).then(|| values(c));
            // What the call restores, for fmi2SetFMUstate / fmi2DeSerializeFMUstate.
            let mut restores = None;
            let mut must_be_ok = false;
            let status = unsafe {
                match choice {
                    0 => {
                        let s = abi::setup_experiment::<Toy>(
                            c,
                            0,
                            0.0,
                            x,
                            (r >> 20) as i32 & 1,
                            x + 1.0,
                        );
                        if s == FMI2_OK {
                            t = x;
                        }
                        s
                    }
                    1 => abi::enter_initialization_mode::<Toy>(c),
                    2 => abi::exit_initialization_mode::<Toy>(c),
                    3..=5 => {
                        let s = abi::do_step::<Toy>(c, if r & 64 == 0 { t } else { x }, x.abs(), 0);
                        if s == FMI2_OK || s == FMI2_WARNING {
                            t += x.abs();
                        }
                        s
                    }
                    6 | 7 => abi::set_real::<Toy>(c, &vr, 1, &x),
                    8 => {
                        let mut v = 0.0;
                        must_be_ok = vr < 3;
                        abi::get_real::<Toy>(c, &vr, 1, &mut v)
                    }
                    9 => {
                        let mut v = 0;
                        abi::get_integer::<Toy>(c, &vr, 1, &mut v)
                    }
                    10 => abi::set_boolean::<Toy>(c, &vr, 1, &1),
                    21 => abi::set_real::<Toy>(c, &1, 1, &1e7),
                    11 => {
                        let mut s: Fmi2FmuState = std::ptr::null_mut();
                        let status = abi::get_fmu_state::<Toy>(c, &mut s);
                        if !s.is_null() {
                            states.push((s, st, t));
                        }
                        must_be_ok = true;
                        status
                    }
                    12 => match states.last() {
                        Some(&(s, state, time)) => {
                            restores = Some((state, time));
                            must_be_ok = true;
                            abi::set_fmu_state::<Toy>(c, s)
                        }
                        None => abi::set_fmu_state::<Toy>(c, std::ptr::null_mut()),
                    },
                    13 => match states.last() {
                        Some(&(s, state, time)) => {
                            let mut n = 0;
                            let status = abi::serialized_fmu_state_size::<Toy>(c, s, &mut n);
                            if status == FMI2_OK {
                                let mut b = vec![0; n];
                                let status =
                                    abi::serialize_fmu_state::<Toy>(c, s, b.as_mut_ptr(), n);
                                blob = Some((b, state, time));
                                status
                            } else {
                                status
                            }
                        }
                        None => abi::serialize_fmu_state::<Toy>(
                            c,
                            std::ptr::null_mut(),
                            std::ptr::null_mut(),
                            0,
                        ),
                    },
                    14 => {
                        let mut s: Fmi2FmuState = std::ptr::null_mut();
                        let (b, state, time) = blob.clone().unwrap_or((Vec::new(), st, t));
                        let cut = (r >> 24) as usize % (b.len() + 1);
                        let status = abi::deserialize_fmu_state::<Toy>(c, b.as_ptr(), cut, &mut s);
                        if !s.is_null() {
                            // A cut buffer that passed the header check may be refused by fmi2SetFMUstate:
                            // not one to set with must_be_ok.
                            if cut == b.len() {
                                states.push((s, state, time));
                            } else {
                                assert_eq!(abi::free_fmu_state::<Toy>(c, &mut s), FMI2_OK);
                            }
                        }
                        status
                    }
                    15 => abi::terminate::<Toy>(c),
                    16 => {
                        must_be_ok = true;
                        let s = abi::reset::<Toy>(c);
                        if s == FMI2_OK {
                            t = 0.0;
                        }
                        s
                    }
                    17 => abi::cancel_step::<Toy>(c),
                    18 => {
                        let cat = [c"logEvents".as_ptr(), c"nope".as_ptr()];
                        abi::set_debug_logging::<Toy>(c, 1, (r >> 30) as usize % 3, cat.as_ptr())
                    }
                    _ => {
                        let mut v = f64::NAN;
                        let kind = (r >> 4) as i32 % 4;
                        must_be_ok = kind == FMI2_LAST_SUCCESSFUL_TIME;
                        let s = abi::get_real_status::<Toy>(c, kind, &mut v);
                        if s == FMI2_OK {
                            assert_eq!(v, t, "fmi2LastSuccessfulTime");
                        }
                        s
                    }
                }
            };
            seen.insert((format!("{function:?}"), legal, status));
            assert!(
                (FMI2_OK..=FMI2_FATAL).contains(&status),
                "{function:?}: status {status}"
            );
            if !legal {
                assert_eq!(status, FMI2_ERROR, "{function:?} in {st:?} is not allowed");
                if let Some(b) = before {
                    // Now in the error state, where the getters answer: the refused call changed no value.
                    assert_eq!(
                        values(c).map(f64::to_bits),
                        b.map(f64::to_bits),
                        "{function:?} in {st:?}"
                    );
                }
                st = CsState::Error;
                continue;
            }
            if must_be_ok {
                assert_eq!(status, FMI2_OK, "{function:?} in {st:?}");
            }
            st = match (status, function) {
                (FMI2_ERROR, _) => CsState::Error,
                (FMI2_DISCARD, CsFunction::DoStep) => CsState::StepFailed,
                (_, CsFunction::EnterInitializationMode) => CsState::InitializationMode,
                (_, CsFunction::ExitInitializationMode | CsFunction::DoStep) => {
                    CsState::StepComplete
                }
                (_, CsFunction::Terminate) => CsState::Terminated,
                (_, CsFunction::Reset) => CsState::Instantiated,
                (_, CsFunction::SetFmuState) => {
                    let (state, time) = restores.expect("a state was set");
                    t = time;
                    state
                }
                _ => st,
            };
        }
        unsafe {
            // Whatever happened, reset brings the instance back to a working one.
            assert_eq!(abi::reset::<Toy>(c), FMI2_OK);
            init(c);
            assert_eq!(abi::do_step::<Toy>(c, 0.0, 1e-3, 0), FMI2_OK);
            for (mut s, _, _) in states {
                assert_eq!(abi::free_fmu_state::<Toy>(c, &mut s), FMI2_OK);
            }
            abi::free_instance::<Toy>(c);
        }
    }
    // The sequences reach both sides of the table and the discarded step.
    assert!(seen.iter().any(|(_, legal, s)| !legal && *s == FMI2_ERROR));
    assert!(
        seen.iter()
            .any(|(f, legal, s)| *legal && *s == FMI2_OK && f == "DoStep")
    );
    assert!(
        seen.iter()
            .any(|(f, _, s)| *s == FMI2_DISCARD && f == "DoStep"),
        "{seen:?}"
    );
}

thread_local! {
    /// What the logger of [`logged_instance`] received on this thread: (status, category, message).
    static LOG: std::cell::RefCell<Vec<(Fmi2Status, String, String)>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// A logger without the variadic tail: the layer passes the message as the format string with no arguments
/// ('%' escaped), so the C calling convention of the call is that of this 5-argument function.
unsafe extern "C" fn record(
    _env: Fmi2ComponentEnvironment,
    _name: Fmi2String,
    status: Fmi2Status,
    category: Fmi2String,
    message: Fmi2String,
) {
    let s = |p: Fmi2String| {
        unsafe { std::ffi::CStr::from_ptr(p) }
            .to_string_lossy()
            .into_owned()
    };
    LOG.with(|l| l.borrow_mut().push((status, s(category), s(message))));
}

/// The log so far, emptied.
fn take_log() -> Vec<(Fmi2Status, String, String)> {
    LOG.with(|l| std::mem::take(&mut *l.borrow_mut()))
}

/// An instance whose messages land in [`LOG`] (logging on, all categories).
fn logged_instance() -> Fmi2Component {
    let guid = CString::new(spinal_fmi2::description::guid::<Toy>()).unwrap();
    type Record = unsafe extern "C" fn(
        Fmi2ComponentEnvironment,
        Fmi2String,
        Fmi2Status,
        Fmi2String,
        Fmi2String,
    );
    let logger: Record = record;
    let callbacks = Box::leak(Box::new(Fmi2CallbackFunctions {
        logger: Some(unsafe { std::mem::transmute::<Record, Fmi2Logger>(logger) }),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: std::ptr::null_mut(),
    }));
    take_log();
    unsafe {
        abi::instantiate::<Toy>(
            c"toy".as_ptr(),
            FMI2_CO_SIMULATION,
            guid.as_ptr(),
            std::ptr::null(),
            callbacks,
            0,
            1,
        )
    }
}

/// A serialized state whose payload length is corrupt (u64::MAX, which overflows the read offset) is refused
/// with a message naming the offset, not a panic.
#[test]
fn a_corrupt_state_length_is_refused_by_name() {
    let c = logged_instance();
    unsafe {
        init(c);
        let mut s: Fmi2FmuState = std::ptr::null_mut();
        assert_eq!(abi::get_fmu_state::<Toy>(c, &mut s), FMI2_OK);
        let mut buf = serialized(c, s);
        let size = buf.len();
        // The payload length is the 8 bytes before the Toy's 24-byte payload.
        let at = size - 24 - 8;
        for b in &mut buf[at..at + 8] {
            *b = -1;
        }
        let mut bad: Fmi2FmuState = std::ptr::null_mut();
        assert_eq!(
            abi::deserialize_fmu_state::<Toy>(c, buf.as_ptr(), size, &mut bad),
            FMI2_OK
        );
        take_log();
        assert_eq!(abi::set_fmu_state::<Toy>(c, bad), FMI2_ERROR);
        let log = take_log();
        assert!(
            log.iter().any(|(st, _, m)| *st == FMI2_ERROR
                && m.contains("truncated or corrupt")
                && m.contains(&format!("offset {}", at + 8))),
            "{log:?}"
        );
        assert!(!log.iter().any(|(_, _, m)| m.contains("panic")), "{log:?}");
        for st in [&mut s, &mut bad] {
            assert_eq!(abi::free_fmu_state::<Toy>(c, st), FMI2_OK);
        }
        abi::free_instance::<Toy>(c);
    }
}

/// An instance of Toy with k, u set and initialized, its log emptied.
fn logged_running(k: f64, u: f64) -> Fmi2Component {
    let c = logged_instance();
    unsafe {
        assert_eq!(
            abi::set_real::<Toy>(c, [0, 1].as_ptr(), 2, [k, u].as_ptr()),
            FMI2_OK
        );
        init(c);
    }
    take_log();
    c
}

/// A multi-value fmi2SetReal the model rejects at its second value leaves the first unapplied.
#[test]
fn a_rejected_multi_value_set_changes_nothing() {
    let c = logged_running(1.0, 0.5);
    unsafe {
        // u (an input) first, then k = 7, which the model (not the table) refuses.
        assert_eq!(
            abi::set_real::<Toy>(c, [1, 0].as_ptr(), 2, [3.0, 7.0].as_ptr()),
            FMI2_ERROR
        );
        let log = take_log();
        assert!(
            log.iter().any(|(_, _, m)| m.contains("k = 7 is refused")),
            "{log:?}"
        );
        assert_eq!(values(c)[..2], [1.0, 0.5], "u as before the call");
        abi::free_instance::<Toy>(c);
    }
}

/// fmi2SetDebugLogging(on, [categories]) enables exactly those (FMI 2.0 §2.1.5); with no categories, all.
#[test]
fn debug_logging_with_categories_enables_only_those() {
    let c = logged_running(1.0, 0.0);
    // The logCalls messages of one fmi2GetReal (the log of the calls before dropped).
    let calls = |c| {
        take_log();
        values(c);
        take_log()
            .iter()
            .filter(|(_, cat, _)| cat == "logCalls")
            .count()
    };
    unsafe {
        assert!(calls(c) > 0, "instantiated with logging on: every category");
        let cats = [c"logEvents".as_ptr()];
        assert_eq!(
            abi::set_debug_logging::<Toy>(c, 1, 1, cats.as_ptr()),
            FMI2_OK
        );
        assert_eq!(calls(c), 0, "only logEvents is on");
        assert_eq!(
            abi::set_debug_logging::<Toy>(c, 1, 0, std::ptr::null()),
            FMI2_OK
        );
        assert!(calls(c) > 0, "all on again");
        let cats = [c"logCalls".as_ptr()];
        assert_eq!(
            abi::set_debug_logging::<Toy>(c, 0, 1, cats.as_ptr()),
            FMI2_OK
        );
        assert_eq!(calls(c), 0, "logCalls off");
        abi::free_instance::<Toy>(c);
    }
}

/// A warning the model logs goes out with status fmi2Warning, and the call returns fmi2Warning.
#[test]
fn a_model_warning_returns_fmi2_warning() {
    let c = logged_running(1.0, 6.0);
    unsafe {
        assert_eq!(abi::do_step::<Toy>(c, 0.0, 1e-3, 0), FMI2_WARNING);
        let log = take_log();
        assert!(
            log.iter().any(|(s, cat, m)| *s == FMI2_WARNING
                && cat == "logStatusWarning"
                && m == "u above 5"),
            "{log:?}"
        );
        // A warning is no failure: the step is done and the next one runs.
        assert_eq!(abi::set_real::<Toy>(c, &1, 1, &0.0), FMI2_OK);
        assert_eq!(abi::do_step::<Toy>(c, 1e-3, 1e-3, 0), FMI2_OK);
        abi::free_instance::<Toy>(c);
    }
}

/// A step the model discards returns fmi2Discard and enters stepFailed: the status getters answer as the
/// standard says, the outputs can be read, a further step is refused, and a saved state brings the run back.
#[test]
fn a_discarded_step_enters_step_failed() {
    let c = logged_running(0.0, 0.0);
    unsafe {
        assert_eq!(abi::do_step::<Toy>(c, 0.0, 0.25, 0), FMI2_OK);
        let mut terminated = 1;
        assert_eq!(
            abi::get_boolean_status::<Toy>(c, FMI2_TERMINATED, &mut terminated),
            FMI2_OK
        );
        assert_eq!(
            terminated, 0,
            "a slave in stepComplete does not ask to stop"
        );
        let mut saved: Fmi2FmuState = std::ptr::null_mut();
        assert_eq!(abi::get_fmu_state::<Toy>(c, &mut saved), FMI2_OK);
        assert_eq!(abi::set_real::<Toy>(c, &1, 1, &1e7), FMI2_OK);
        take_log();
        assert_eq!(abi::do_step::<Toy>(c, 0.25, 0.25, 0), FMI2_DISCARD);
        let log = take_log();
        assert!(
            log.iter()
                .any(|(s, _, m)| *s == FMI2_DISCARD && m.contains("left [-1e3, 1e3]")),
            "the reason is logged: {log:?}"
        );
        let mut t = 0.0;
        assert_eq!(
            abi::get_real_status::<Toy>(c, FMI2_LAST_SUCCESSFUL_TIME, &mut t),
            FMI2_OK
        );
        assert_eq!(t, 0.25, "the end of the last completed step");
        assert_eq!(
            abi::get_boolean_status::<Toy>(c, FMI2_TERMINATED, &mut terminated),
            FMI2_OK
        );
        assert_eq!(terminated, 1);
        let mut status = FMI2_OK;
        assert_eq!(
            abi::get_status::<Toy>(c, FMI2_DO_STEP_STATUS, &mut status),
            FMI2_DISCARD,
            "no asynchronous step to report on"
        );
        let mut text: Fmi2String = std::ptr::null();
        assert_eq!(
            abi::get_string_status::<Toy>(c, FMI2_PENDING_STATUS, &mut text),
            FMI2_DISCARD
        );
        assert!(
            values(c)[2].abs() > 1e3,
            "the failed state can be inspected"
        );
        assert_eq!(
            abi::do_step::<Toy>(c, 0.25, 1e-3, 0),
            FMI2_ERROR,
            "no step from stepFailed"
        );
        assert_eq!(abi::set_fmu_state::<Toy>(c, saved), FMI2_OK);
        assert_eq!(abi::set_real::<Toy>(c, &1, 1, &0.0), FMI2_OK);
        assert_eq!(
            abi::do_step::<Toy>(c, 0.25, 0.25, 0),
            FMI2_OK,
            "resumed from the saved state"
        );
        assert_eq!(abi::free_fmu_state::<Toy>(c, &mut saved), FMI2_OK);
        abi::free_instance::<Toy>(c);
    }
}

/// A step longer than the model's max_step is refused with a message naming communicationStepSize and the bound.
#[test]
fn a_step_above_the_maximum_is_refused_by_name() {
    let c = logged_running(1.0, 0.0);
    unsafe {
        assert_eq!(abi::do_step::<Toy>(c, 0.0, 1e9, 0), FMI2_ERROR);
        let log = take_log();
        assert!(
            log.iter()
                .any(|(_, _, m)| m.contains("communicationStepSize 1000000000")
                    && m.contains("maximum of 1 s")),
            "{log:?}"
        );
        abi::free_instance::<Toy>(c);
    }
}

/// An FMU state given as a component, a component as a state, and one model's pointers given to another
/// model's functions are refused with fmi2Error (the magic differs), not read as what they are not.
#[test]
fn foreign_pointers_are_refused() {
    let c = logged_running(1.0, 0.0);
    let guid = CString::new(spinal_fmi2::description::guid::<Other>()).unwrap();
    unsafe {
        let other = abi::instantiate::<Other>(
            c"other".as_ptr(),
            FMI2_CO_SIMULATION,
            guid.as_ptr(),
            std::ptr::null(),
            std::ptr::null(),
            0,
            0,
        );
        assert!(!other.is_null());
        let mut s: Fmi2FmuState = std::ptr::null_mut();
        assert_eq!(abi::get_fmu_state::<Toy>(c, &mut s), FMI2_OK);
        assert_eq!(
            abi::do_step::<Toy>(s, 0.0, 1e-3, 0),
            FMI2_ERROR,
            "a state as a component"
        );
        assert_eq!(abi::reset::<Toy>(s), FMI2_ERROR);
        abi::free_instance::<Toy>(s); // ignored, not freed as an instance
        assert_eq!(
            abi::set_fmu_state::<Toy>(c, c),
            FMI2_ERROR,
            "a component as a state"
        );
        assert_eq!(abi::reset::<Toy>(c), FMI2_OK);
        assert_eq!(
            abi::reset::<Other>(c),
            FMI2_ERROR,
            "Toy's component to Other's library"
        );
        assert_eq!(
            abi::set_fmu_state::<Other>(other, s),
            FMI2_ERROR,
            "Toy's state to Other's instance"
        );
        abi::free_instance::<Other>(c); // ignored
        assert_eq!(abi::reset::<Toy>(c), FMI2_OK, "c is still alive");
        assert_eq!(abi::free_fmu_state::<Toy>(c, &mut s), FMI2_OK);
        abi::free_instance::<Toy>(c);
        abi::free_instance::<Other>(other);
    }
}
