//! The ABI layer driven directly: a toy model, the state machine, the checks, and random call sequences with
//! random (often invalid) arguments that must never crash, and must leave the instance usable after a reset.

use spinal_fmi2::abi::{self, *};
use spinal_fmi2::{
    Causality, Context, FmuModel, Initial, Log, ModelInfo, Value, VarType, Variability, Variable,
};
use std::ffi::{CString, c_char};

/// x' = -k x + u over each step (explicit sub-steps of 1 ms); y = x.
struct Toy {
    k: f64,
    u: f64,
    x: f64,
}

impl FmuModel for Toy {
    fn info() -> ModelInfo {
        ModelInfo {
            identifier: "Toy",
            description: "toy",
            version: "1",
            author: "",
            default_step: 1e-3,
            default_stop: 1.0,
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
        Ok(Toy {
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
            0 => self.k = v.real()?,
            1 => self.u = v.real()?,
            _ => return Err("no".into()),
        }
        Ok(())
    }
    fn initialize(&mut self, _: f64, _: Log) -> Result<(), String> {
        Ok(())
    }
    fn do_step(&mut self, _t: f64, h: f64, _: Log) -> Result<(), String> {
        if h > 0.5 {
            panic!("a model bug the layer must contain");
        }
        let n = (h / 1e-3).ceil().max(1.0) as usize;
        for _ in 0..n {
            self.x += h / n as f64 * (-self.k * self.x + self.u);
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
        let mut size = 0usize;
        assert_eq!(
            abi::serialized_fmu_state_size::<Toy>(c, s, &mut size),
            FMI2_OK
        );
        let mut buf = vec![0 as c_char; size];
        assert_eq!(
            abi::serialize_fmu_state::<Toy>(c, s, buf.as_mut_ptr(), size),
            FMI2_OK
        );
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

#[test]
fn random_call_sequences_never_crash() {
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
    ];
    for _round in 0..200 {
        let c = instance();
        let mut states: Vec<Fmi2FmuState> = Vec::new();
        let mut blob: Vec<c_char> = Vec::new();
        let mut t = 0.0;
        for _ in 0..60 {
            let r = rnd();
            let x = reals[(r >> 8) as usize % reals.len()];
            let vr = (r >> 16) as u32 % 5;
            let status = unsafe {
                match r % 20 {
                    0 => abi::setup_experiment::<Toy>(c, 0, 0.0, x, (r >> 20) as i32 & 1, x + 1.0),
                    1 => abi::enter_initialization_mode::<Toy>(c),
                    2 => abi::exit_initialization_mode::<Toy>(c),
                    3..=5 => {
                        let s = abi::do_step::<Toy>(c, if r & 64 == 0 { t } else { x }, x.abs(), 0);
                        if s == FMI2_OK {
                            t += x.abs();
                        }
                        s
                    }
                    6 | 7 => abi::set_real::<Toy>(c, &vr, 1, &x),
                    8 => {
                        let mut v = 0.0;
                        abi::get_real::<Toy>(c, &vr, 1, &mut v)
                    }
                    9 => {
                        let mut v = 0;
                        abi::get_integer::<Toy>(c, &vr, 1, &mut v)
                    }
                    10 => abi::set_boolean::<Toy>(c, &vr, 1, &1),
                    11 => {
                        let mut s: Fmi2FmuState = std::ptr::null_mut();
                        let st = abi::get_fmu_state::<Toy>(c, &mut s);
                        if !s.is_null() {
                            states.push(s);
                        }
                        st
                    }
                    12 => match states.last() {
                        Some(s) => abi::set_fmu_state::<Toy>(c, *s),
                        None => abi::set_fmu_state::<Toy>(c, std::ptr::null_mut()),
                    },
                    13 => match states.last() {
                        Some(s) => {
                            let mut n = 0;
                            let st = abi::serialized_fmu_state_size::<Toy>(c, *s, &mut n);
                            if st == FMI2_OK {
                                blob = vec![0; n];
                                abi::serialize_fmu_state::<Toy>(c, *s, blob.as_mut_ptr(), n)
                            } else {
                                st
                            }
                        }
                        None => FMI2_OK,
                    },
                    14 => {
                        let mut s: Fmi2FmuState = std::ptr::null_mut();
                        let cut = (r >> 24) as usize % (blob.len() + 1);
                        let st = abi::deserialize_fmu_state::<Toy>(c, blob.as_ptr(), cut, &mut s);
                        if !s.is_null() {
                            states.push(s);
                        }
                        st
                    }
                    15 => abi::terminate::<Toy>(c),
                    16 => abi::reset::<Toy>(c),
                    17 => abi::cancel_step::<Toy>(c),
                    18 => {
                        let cat = [c"logEvents".as_ptr(), c"nope".as_ptr()];
                        abi::set_debug_logging::<Toy>(c, 1, (r >> 30) as usize % 3, cat.as_ptr())
                    }
                    _ => {
                        let mut v = 0.0;
                        abi::get_real_status::<Toy>(c, (r >> 4) as i32 % 4, &mut v)
                    }
                }
            };
            assert!((FMI2_OK..=FMI2_FATAL).contains(&status), "status {status}");
        }
        unsafe {
            // Whatever happened, reset brings the instance back to a working one.
            assert_eq!(abi::reset::<Toy>(c), FMI2_OK);
            init(c);
            assert_eq!(abi::do_step::<Toy>(c, 0.0, 1e-3, 0), FMI2_OK);
            for mut s in states {
                assert_eq!(abi::free_fmu_state::<Toy>(c, &mut s), FMI2_OK);
            }
            abi::free_instance::<Toy>(c);
        }
    }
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
    let logger: unsafe extern "C" fn(
        Fmi2ComponentEnvironment,
        Fmi2String,
        Fmi2Status,
        Fmi2String,
        Fmi2String,
    ) = record;
    let callbacks = Box::leak(Box::new(Fmi2CallbackFunctions {
        logger: Some(unsafe { std::mem::transmute::<_, Fmi2Logger>(logger) }),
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
        let mut size = 0usize;
        assert_eq!(
            abi::serialized_fmu_state_size::<Toy>(c, s, &mut size),
            FMI2_OK
        );
        let mut buf = vec![0 as c_char; size];
        assert_eq!(
            abi::serialize_fmu_state::<Toy>(c, s, buf.as_mut_ptr(), size),
            FMI2_OK
        );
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
