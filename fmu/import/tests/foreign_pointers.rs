//! Both FMUs' binaries loaded in one process, as a master that couples them loads them, and each handed pointers
//! that are not its own: the other binary's fmi2Component, an fmi2FMUstate where a component belongs, a component
//! where a state belongs. Every such call must return fmi2Error (the layer reads the pointer's first word, a magic
//! folded with the model, before it forms a reference), and the instance the pointer really is must come through
//! unharmed: a foreign fmi2FreeInstance must not free it.
//!
//! This is the case the in-process tests of `spinal-fmi2` cannot build: there, two models share one copy of the
//! layer, here each binary carries its own.

use fmi::fmi2::CallbackFunctions;
use fmi::fmi2::binding::{self, Fmi2Binding, fmi2Component, fmi2FMUstate};
use fmi::fmi2::import::Fmi2Import;
use fmi::traits::FmiImport;
use spinal_fmu_import::{CONTROLLER, PLANT, import, packed};
use std::ffi::CString;

const OK: u32 = binding::fmi2Status_fmi2OK;
const ERROR: u32 = binding::fmi2Status_fmi2Error;

/// One loaded binary and one initialized instance of it.
struct Loaded {
    // Keeps the unzipped FMU (and so the loaded library's file) for as long as the instance lives.
    _import: Fmi2Import,
    api: Fmi2Binding,
    c: fmi2Component,
    _callbacks: Box<CallbackFunctions>,
}

impl Loaded {
    fn new(identifier: &str) -> Loaded {
        let p = packed(std::path::Path::new(env!("CARGO_TARGET_TMPDIR")));
        let import = import(p, identifier);
        let api = import.binding(identifier).expect("the binary loads");
        let d = import.model_description();
        let guid = CString::new(d.guid.clone()).unwrap();
        let resources = CString::new(import.canonical_resource_path_string()).unwrap();
        let callbacks = Box::<CallbackFunctions>::default();
        let c = unsafe {
            api.fmi2Instantiate(
                c"foreign".as_ptr(),
                binding::fmi2Type_fmi2CoSimulation,
                guid.as_ptr(),
                resources.as_ptr(),
                &*callbacks as *const CallbackFunctions as *const binding::fmi2CallbackFunctions,
                0,
                0,
            )
        };
        assert!(!c.is_null(), "{identifier}: fmi2Instantiate returned NULL");
        unsafe {
            assert_eq!(api.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
            assert_eq!(api.fmi2EnterInitializationMode(c), OK);
            assert_eq!(api.fmi2ExitInitializationMode(c), OK);
        }
        Loaded {
            _import: import,
            api,
            c,
            _callbacks: callbacks,
        }
    }

    /// The instance still answers as itself: it is at time `t`, and a step from there is taken. Returns the time
    /// reached.
    fn still_works(&self, t: f64) -> f64 {
        let h = 1e-3;
        unsafe {
            assert_eq!(self.time(), t);
            assert_eq!(self.api.fmi2DoStep(self.c, t, h, 1), OK);
            assert_eq!(self.time(), t + h);
        }
        t + h
    }

    /// The end of the last completed step (fmi2LastSuccessfulTime).
    fn time(&self) -> f64 {
        let mut t = f64::NAN;
        let kind = binding::fmi2StatusKind_fmi2LastSuccessfulTime;
        assert_eq!(
            unsafe { self.api.fmi2GetRealStatus(self.c, kind, &mut t) },
            OK
        );
        t
    }
}

impl Drop for Loaded {
    fn drop(&mut self) {
        unsafe { self.api.fmi2FreeInstance(self.c) };
    }
}

/// Every call of `api` that takes an fmi2Component, handed `c`, which is not one of its instances.
fn refuses_as_component(api: &Fmi2Binding, c: fmi2Component, what: &str) {
    let vr = 0u32;
    let mut real = 0.0;
    let mut state: fmi2FMUstate = std::ptr::null_mut();
    let mut size = 0usize;
    unsafe {
        let calls: [(&str, u32); 10] = [
            (
                "fmi2SetupExperiment",
                api.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0),
            ),
            (
                "fmi2EnterInitializationMode",
                api.fmi2EnterInitializationMode(c),
            ),
            ("fmi2DoStep", api.fmi2DoStep(c, 0.0, 1e-3, 1)),
            ("fmi2GetReal", api.fmi2GetReal(c, &vr, 1, &mut real)),
            ("fmi2SetReal", api.fmi2SetReal(c, &vr, 1, &1.0)),
            ("fmi2GetFMUstate", api.fmi2GetFMUstate(c, &mut state)),
            (
                "fmi2SerializedFMUstateSize",
                api.fmi2SerializedFMUstateSize(c, state, &mut size),
            ),
            ("fmi2Reset", api.fmi2Reset(c)),
            ("fmi2Terminate", api.fmi2Terminate(c)),
            (
                "fmi2SetDebugLogging",
                api.fmi2SetDebugLogging(c, 1, 0, std::ptr::null()),
            ),
        ];
        for (name, status) in calls {
            assert_eq!(
                status, ERROR,
                "{name} on {what} returned {status}, not fmi2Error"
            );
        }
        assert!(
            state.is_null(),
            "fmi2GetFMUstate on {what} handed out a state"
        );
        // Must do nothing: the instance is not this binary's to free.
        api.fmi2FreeInstance(c);
    }
}

#[test]
fn each_binary_refuses_the_other_binarys_component() {
    let controller = Loaded::new(CONTROLLER);
    let plant = Loaded::new(PLANT);
    refuses_as_component(&controller.api, plant.c, "the plant's component");
    refuses_as_component(&plant.api, controller.c, "the controller's component");
    // Both survived the foreign calls, the foreign fmi2FreeInstance included.
    let t = plant.still_works(0.0);
    plant.still_works(t);
    controller.still_works(0.0);
}

#[test]
fn a_state_is_no_component_and_a_component_is_no_state() {
    let plant = Loaded::new(PLANT);
    let controller = Loaded::new(CONTROLLER);
    let mut saved: fmi2FMUstate = std::ptr::null_mut();
    unsafe {
        assert_eq!(plant.api.fmi2GetFMUstate(plant.c, &mut saved), OK);
        assert!(!saved.is_null());
        // The plant's state where its own or the controller's component belongs.
        refuses_as_component(
            &plant.api,
            saved as fmi2Component,
            "the plant's own FMU state",
        );
        refuses_as_component(
            &controller.api,
            saved as fmi2Component,
            "the plant's FMU state",
        );
        // Offered where a state belongs: each to a fresh instance, whose state machine allows the call, so the
        // fmi2Error is the pointer's (it also ends that instance in the error state, as any fmi2Error does).
        let refusals: [(&str, &str, fmi2FMUstate); 3] = [
            (CONTROLLER, "the plant's FMU state", saved),
            (
                PLANT,
                "the controller's component",
                controller.c as fmi2FMUstate,
            ),
            (PLANT, "the plant's own component", plant.c as fmi2FMUstate),
        ];
        for (identifier, what, state) in refusals {
            let fresh = Loaded::new(identifier);
            let status = fresh.api.fmi2SetFMUstate(fresh.c, state);
            assert_eq!(status, ERROR, "{identifier}'s fmi2SetFMUstate took {what}");
            let fresh = Loaded::new(identifier);
            let mut foreign = state;
            let status = fresh.api.fmi2FreeFMUstate(fresh.c, &mut foreign);
            assert_eq!(
                status, ERROR,
                "{identifier}'s fmi2FreeFMUstate freed {what}"
            );
            assert_eq!(foreign, state);
        }
        // The real state still restores: step on, go back, and the FMU is at the saved time again.
        let t = plant.still_works(0.0);
        plant.still_works(t);
        assert_eq!(plant.api.fmi2SetFMUstate(plant.c, saved), OK);
        plant.still_works(0.0);
        assert_eq!(plant.api.fmi2FreeFMUstate(plant.c, &mut saved), OK);
        assert!(saved.is_null());
    }
    controller.still_works(0.0);
}
