//! The channels of a spinal trace: one home for each topic and its schema name, used by every deployment's recorder
//! (the in-process run, the controller FMU, the Zenoh recorder), so their traces compare channel by channel.

use crate::foxglove;

/// A trace channel: the topic its messages go out on and the name of their schema. The two travel together, so a
/// message can never be written on one channel's topic under another's schema.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Channel<'a> {
    pub topic: &'a str,
    pub schema: &'a str,
}

pub const SENSORS: Channel<'static> = Channel {
    topic: "/sensors",
    schema: "spinal.Sensors",
};
pub const ATTITUDE: Channel<'static> = Channel {
    topic: "/attitude",
    schema: "spinal.Attitude",
};
pub const CPG: Channel<'static> = Channel {
    topic: "/cpg",
    schema: "spinal.CpgState",
};
pub const COMMANDS: Channel<'static> = Channel {
    topic: "/commands",
    schema: "spinal.Commands",
};
pub const GROUND_TRUTH: Channel<'static> = Channel {
    topic: "/ground_truth",
    schema: "spinal.GroundTruth",
};
pub const CONTACTS: Channel<'static> = Channel {
    topic: "/contacts",
    schema: "spinal.Contacts",
};
/// Foxglove's 3D panel: the bodies' frames, under the schema name it recognizes.
pub const FRAMES: Channel<'static> = Channel {
    topic: "/tf",
    schema: foxglove::FRAME_TRANSFORMS,
};
/// Foxglove's 3D panel: the terrain and the robot's shapes.
pub const SCENE: Channel<'static> = Channel {
    topic: "/scene",
    schema: foxglove::SCENE_UPDATE,
};
