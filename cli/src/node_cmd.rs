//! `spinal node plant|vestibular|cpg|reflex|controller|recorder --robot ID [--config FILE.json5] [--mode lockstep]`: one Zenoh node
//! (spinal-zenoh, DESIGN.md §8).

pub use spinal_zenoh::cli::NodeArgs;

pub fn execute(args: NodeArgs) -> Result<(), String> {
    spinal_zenoh::cli::node(args)
}
