//! # spinal-trace
//!
//! Every run, in every deployment, writes an MCAP trace (DESIGN.md §8): one JSON channel per signal group, each
//! with a JSON Schema, Foxglove's `foxglove.FrameTransforms` and `foxglove.SceneUpdate` for the 3D panel, a
//! metadata record (scenario, parameters, version) and the URDF and scenario as attachments written at the start.
//! Chunks are small and closed regularly, so a killed writer leaves a file readable up to its last chunk.
//!
//! [`compare`] reads two traces back and compares them signal by signal.

pub mod compare;
pub mod foxglove;
mod read;
pub mod schema;
pub mod topics;
mod writer;

pub use read::{ReadError, Trace, read_trace};
pub use topics::Channel;
pub use writer::{Compressor, TraceError, TraceMeta, TraceWriter};

/// Log time of a simulation instant, ns. Times are rounded to the nanosecond so that two fixed-step runs put
/// their messages on identical stamps.
pub fn log_time(seconds: f64) -> u64 {
    (seconds * 1e9).round().max(0.0) as u64
}
