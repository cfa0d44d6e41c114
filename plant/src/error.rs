//! The plant's errors: each names the thing at fault and the reason. A bad input or terrain key is the shared
//! [`KeyError`] (`trunk force: must be finite, got [NaN, 0.0, 0.0]`); the other errors carry more than a key.

pub use spinal_params::KeyError;
use thiserror::Error;

/// A robot description (URDF or extras file) that cannot be used.
#[derive(Debug, Error)]
pub enum DescriptionError {
    #[error("{file}: {what}")]
    Invalid { file: String, what: String },
    #[error("unknown robot '{name}' (known: {known})")]
    UnknownRobot { name: String, known: String },
}

/// A scenario or terrain file that cannot be used: the file, and in it the key at fault and the reason
/// (`scenarios/x.toml: terrain.feature[2].height: must be finite, got NaN`).
#[derive(Debug, Error)]
#[error("{file}: {fault}")]
pub struct ScenarioError {
    pub file: String,
    /// The dotted key path at fault (`terrain.feature[2].height`), or `-` for the whole file, and the reason.
    /// Shown in the message already, so not a `source` (a chain printer would show it twice).
    pub fault: KeyError,
}

impl ScenarioError {
    pub fn new(file: impl Into<String>, key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::in_file(file, KeyError::new(key, reason))
    }

    /// A fault found by a check that knows the key but not the file it came from.
    pub fn in_file(file: impl Into<String>, fault: KeyError) -> Self {
        Self {
            file: file.into(),
            fault,
        }
    }
}

/// The simulation left the range where its numbers mean anything. It stops instead of handing NaN onward.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("simulation diverged at t = {time:.6} s: {body}: {quantity} = {value:e} ({reason})")]
pub struct Divergence {
    pub time: f64,
    /// The body (or contact) where it was seen.
    pub body: String,
    /// What went wrong, e.g. `joint rate`, `trunk twist`, `penetration`.
    pub quantity: String,
    pub value: f64,
    pub reason: String,
}
