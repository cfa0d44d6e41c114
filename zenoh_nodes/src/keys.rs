//! Key expressions, all under `spinal/<robot>/`.

/// The nodes of a deployment; each declares the liveliness token `spinal/<robot>/alive/<name>`.
pub const PLANT: &str = "plant";
/// The whole controller in one node (`Controller::step`), the single-process alternative to the three stages.
pub const CONTROLLER: &str = "controller";
pub const VESTIBULAR: &str = "vestibular";
pub const CPG: &str = "cpg";
pub const REFLEX: &str = "reflex";
pub const RECORDER: &str = "recorder";

/// The key expressions of one robot.
#[derive(Clone, Debug)]
pub struct Keys {
    pub robot: String,
}

impl Keys {
    /// A robot id is one key-expression chunk: no `/`, `*`, `$`, `?`, `#` and not empty.
    pub fn new(robot: &str) -> Result<Keys, String> {
        if robot.is_empty() || robot.contains(['/', '*', '$', '?', '#']) {
            return Err(format!(
                "robot id '{robot}' must be one key chunk (no '/', '*', '$', '?', '#')"
            ));
        }
        Ok(Keys {
            robot: robot.to_string(),
        })
    }

    fn key(&self, suffix: &str) -> String {
        format!("spinal/{}/{suffix}", self.robot)
    }

    /// `Sensors_k`, plant → all.
    pub fn sensors(&self) -> String {
        self.key("sensors")
    }
    /// `Attitude_k`, vestibular → cpg, reflex, recorder.
    pub fn attitude(&self) -> String {
        self.key("attitude")
    }
    /// The cpg stage's output of period k (`spinal_controller::CpgOutput`: `CpgState_k` and the legs the
    /// corrective stepping response raised), cpg → reflex, recorder.
    pub fn cpg(&self) -> String {
        self.key("cpg")
    }
    /// `Commands_k`, reflex → plant.
    pub fn commands(&self) -> String {
        self.key("commands")
    }
    /// What the reflex layer keeps for the CPG after period k (`spinal_controller::ReflexFeedback`), reflex →
    /// the cpg of period k + 1.
    pub fn feedback(&self) -> String {
        self.key("reflex/feedback")
    }
    /// Run events (the end of a run), plant → all.
    pub fn events(&self) -> String {
        self.key("events")
    }
    /// The plant's state after each period (`PlantSnapshot`), plant → recorder: the recorder restores it into its
    /// own plant to take the ground truth and the frames from, as `RunRecorder` does in process.
    pub fn plant_state(&self) -> String {
        self.key("plant/state")
    }
    /// The controller parameters: a get returns them as JSON, a get with `KEY=VALUE` sets one (the node that
    /// emits the commands answers).
    pub fn parameters(&self) -> String {
        self.key("parameters")
    }
    /// One controller-side node's own copy of the parameters (get only).
    pub fn parameters_of(&self, node: &str) -> String {
        self.key(&format!("parameters/{node}"))
    }
    /// Every accepted parameter change, from the node that answers `parameters` to the other controller-side
    /// nodes.
    pub fn parameters_changed(&self) -> String {
        self.key("parameters/changed")
    }
    /// A node's liveliness token.
    pub fn alive(&self, node: &str) -> String {
        self.key(&format!("alive/{node}"))
    }
    /// All the liveliness tokens of this robot.
    pub fn alive_all(&self) -> String {
        self.key("alive/*")
    }
    /// A node's readiness token: it sees the liveliness tokens of every node that consumes its outputs, so
    /// (their subscriptions being declared before their tokens) none of its messages can be missed.
    pub fn ready(&self, node: &str) -> String {
        self.key(&format!("ready/{node}"))
    }
    pub fn ready_all(&self) -> String {
        self.key("ready/*")
    }
}
