//! The central pattern generator layer (DESIGN.md §5.1–5.2).
//!
//! - [`matsuoka`]: the extensor/flexor neuron pair per leg and its network, integrated with fixed-step RK4
//!   (seed 003 eq. 1–2).
//! - [`gait`]: the inter-leg weights w_ij that make trot, pace, walk, pronk and bound.
//! - [`analysis`]: Matsuoka's analytic oscillation conditions and period estimate, and cycle measurement.
//! - [`responses`]: the sensory feedback `Feed` (tonic stretch with vestibulospinal correction, tonic labyrinthine
//!   responses in roll and pitch), the corrective stepping response, τ = 0.12·WSM and the cerebellar τ adjustment.

pub mod analysis;
pub mod gait;
pub mod matsuoka;
pub mod responses;

pub use gait::{Gait, Weights};
pub use matsuoka::{LegDrive, MatsuokaNetwork, NeuronState, OscillatorParams, TimeConstants};
pub use responses::{CerebellarTauAdjustment, CerebellumState, ResponseParams, WsmTauState};
