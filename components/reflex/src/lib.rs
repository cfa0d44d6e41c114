//! The reflex layer (DESIGN.md §5.3): virtual spring–damper system A/B/C, reflexes on one timing mechanism,
//! Patrush's oscillator torque, torque limits.

pub mod kinematics;
pub mod layer;
pub mod params;
pub mod timing;

pub use kinematics::{BodySchema, LegGeometry};
pub use layer::{LegReflexState, ReflexLayer};
pub use params::*;
pub use timing::{ReflexTimer, ReflexTiming};
