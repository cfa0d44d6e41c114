//! The FMI 2.0 co-simulation state table (FMI 2.0.4 §4.2.4): which function may be called in which state,
//! written down once from the standard, as the oracle of the random-call tests (fmu/fmi2/tests/abi.rs through the
//! layer, fmu/import/tests/c_abi.rs through the built binaries). Not derived from the layer's own masks: a mask
//! that drifts from the standard fails these tests.
//!
//! The error column: the getters (their values for diagnosis only), the FMU state functions (to go back to a state
//! saved before), fmi2Reset and fmi2FreeInstance (§2.1.3, footnote 7 of the table). stepInProgress is listed for
//! completeness: a synchronous step never leaves an instance in it.

#![allow(dead_code)]

/// The co-simulation states an instance can be in (startAndEnd, fatal: no instance to call).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CsState {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepInProgress,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
}

/// The functions called with an fmi2Component.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CsFunction {
    SetDebugLogging,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetVariable,
    SetVariable,
    GetFmuState,
    SetFmuState,
    FreeFmuState,
    SerializedFmuStateSize,
    SerializeFmuState,
    DeSerializeFmuState,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
}

use CsFunction as F;
use CsState as S;

/// Every state but stepInProgress.
const ALL_BUT_PROGRESS: &[CsState] = &[
    S::Instantiated,
    S::InitializationMode,
    S::StepComplete,
    S::StepFailed,
    S::StepCanceled,
    S::Terminated,
    S::Error,
];
/// Where the getters answer.
const GETTERS: &[CsState] = &[
    S::InitializationMode,
    S::StepComplete,
    S::StepFailed,
    S::StepCanceled,
    S::Terminated,
    S::Error,
];

/// The table, row by row. fmi2Set{Real,Integer,Boolean,String} share a row: in instantiated and initialization
/// mode only some variables may be set (the table's footnotes 1 and 2, causality/variability rules the tests
/// check apart).
pub const TABLE: &[(CsFunction, &[CsState])] = &[
    (
        F::SetDebugLogging,
        &[
            S::Instantiated,
            S::InitializationMode,
            S::StepComplete,
            S::StepInProgress,
            S::StepFailed,
            S::StepCanceled,
            S::Terminated,
            S::Error,
        ],
    ),
    (F::FreeInstance, ALL_BUT_PROGRESS),
    (F::SetupExperiment, &[S::Instantiated]),
    (F::EnterInitializationMode, &[S::Instantiated]),
    (F::ExitInitializationMode, &[S::InitializationMode]),
    (
        F::Terminate,
        &[S::StepComplete, S::StepFailed, S::StepCanceled],
    ),
    (F::Reset, ALL_BUT_PROGRESS),
    (F::GetVariable, GETTERS),
    (
        F::SetVariable,
        &[S::Instantiated, S::InitializationMode, S::StepComplete],
    ),
    (F::GetFmuState, ALL_BUT_PROGRESS),
    (F::SetFmuState, ALL_BUT_PROGRESS),
    (F::FreeFmuState, ALL_BUT_PROGRESS),
    (F::SerializedFmuStateSize, ALL_BUT_PROGRESS),
    (F::SerializeFmuState, ALL_BUT_PROGRESS),
    (F::DeSerializeFmuState, ALL_BUT_PROGRESS),
    (F::GetDirectionalDerivative, GETTERS),
    (
        F::SetRealInputDerivatives,
        &[S::Instantiated, S::InitializationMode, S::StepComplete],
    ),
    (
        F::GetRealOutputDerivatives,
        &[
            S::StepComplete,
            S::StepFailed,
            S::StepCanceled,
            S::Terminated,
            S::Error,
        ],
    ),
    (F::DoStep, &[S::StepComplete]),
    (F::CancelStep, &[S::StepInProgress]),
    (
        F::GetStatus,
        &[
            S::StepComplete,
            S::StepInProgress,
            S::StepFailed,
            S::Terminated,
        ],
    ),
];

/// May `f` be called in state `s`?
pub fn allowed(f: CsFunction, s: CsState) -> bool {
    TABLE
        .iter()
        .find(|(g, _)| *g == f)
        .is_some_and(|(_, states)| states.contains(&s))
}
