//! # spinal-zenoh
//!
//! The spinal deployment over Zenoh (DESIGN.md §8): the plant, the vestibular, cpg and reflex stages of the
//! controller (or the whole controller in one node, `--combined`) and the recorder as processes. Each node is a
//! thin adapter around its sans-IO core (`spinal_plant::Plant`, the stages of `spinal_controller::Controller`,
//! `spinal_runner::RunRecorder`): no locomotion logic lives here. Each stage node owns a controller of its own
//! and updates only its stage's part of the state.
//!
//! **Lock-step** follows the one schedule of `spinal_runner::ClosedLoop::step` across processes: at t_k the plant
//! publishes `Sensors_k`; vestibular answers with `Attitude_k`; cpg, from `Sensors_k`, `Attitude_k` and the
//! reflex's feedback of period k − 1, with the cpg output (`CpgState_k` and the legs the corrective stepping
//! response raised); reflex with its feedback for period k + 1 and `Commands_k`; the plant holds `Commands_k`
//! over [t_k, t_k + h] and publishes its state at t_k + h for the recorder. Every message carries its period k, so
//! nothing is matched by arrival order.
//!
//! A scenario's timed `[[event]]`s act where their target runs, at the periods `spinal run` applies them
//! (`spinal_runner::Schedule`): the plant node fixes the loads and holds the pushes before `Sensors_k`; every
//! controller-side node applies the upper-level inputs and switched parameters to its own copy before its stage of
//! period k; the recorder's plant takes the loads too, for the ground truth.
//!
//! **Real time** (`--mode realtime`): the plant steps on the wall clock, period k starting at k h after step 0;
//! it publishes `Sensors_k`, takes commands as they arrive until the period's deadline and holds the newest: when
//! `Commands_k` missed the deadline, the newest older ones' servo laws (`spinal_msgs::ServoLaw`) evaluated on
//! `Sensors_k`, as a robot's servo loops at its motors would, not their old torques (commands carrying a law a servo
//! cannot run, say a NaN gain or a negative limit, are dropped whole and counted like a malformed message). The
//! other nodes run on arrival, each on the newest complete period it has (older, incomplete ones are dropped; a node
//! that fell behind decodes only the newest unread sample of each input). The loop's per-period messages are
//! express at zenoh's real-time priority and dropped rather than waited for on a congested link
//! (`nodes::Carries`, `nodes::congestion`: a peer that stops reading must not stall the plant's clock), and the
//! recorder's working thread yields to the loop's nodes (`--recorder-nice`).
//! A message's period comes from the wire and is bounded (`gather`): the plant drops and counts commands of a
//! period it has not reached (`future period`); a stage refuses a period far beyond the newest it has seen unless
//! the next message confirms the jump, and a key whose periods go far back (a plant restarted from period 0)
//! starts the node's gathering over, so a restarted plant is followed.
//! The recorder writes the periods whose messages all arrived (while a node is down, its periods are missing, and
//! so are those a node skipped to catch up), each with the ground truth of the plant's state after the period
//! before (filed as it comes, recorded or not), and after the `end` event still takes the late messages for
//! `--stale-after`. A recorder refuses an existing `--out` unless `--force` (a restarted one would wipe the trace
//! its predecessor left; `spinal launch` replaces its own).
//! The controller was tuned for commands of the same period: on a loaded machine, where they lag several periods
//! (two real-time deployments on 2 cores: every period late), the simulated closed loop can diverge, and the
//! plant then stops the run with the divergence's joint and reason.
//! The plant counts the periods whose own commands were late and its own overruns, and reports them at the end
//! (log and the `end` event). Its watchdog ([`nodes::Watchdog`]) holds the joints in a damped PD at the robot's
//! standing pose (`--safe-kp`, `--safe-kd`) while the newest commands are older than `--stale-after` or a
//! controller-side node's `alive` token is gone (also before the first commands), publishes `safe_posture` and
//! `resumed` events on `spinal/<robot>/events`, and resumes by itself when the node is back: a restarted node
//! rejoins without restarting the others (the peers reconnect to their configured endpoints). `spinal launch`
//! still stops every node when one fails (the recorder first gets SIGTERM and a few seconds to finish its trace; a
//! plant that fails after step 0 still publishes its `end` event, with the reason, so the others end at once); to kill and restart a node, start the nodes one by one with
//! `spinal node` (as the real-time test does with [`cli::node_args`]).
//!
//! **Encoding**: one envelope for every message, JSON (`application/json`), see [`Envelope`]; a Python client
//! decodes it with the standard `json` module (`json.loads(sample.payload.to_bytes())`). A payload that is not an
//! envelope, has another schema version, schema or robot, or data that does not decode is dropped, counted per key
//! and kind, logged once per kind, and the counts are printed when the node ends ([`Decoder`]): the run goes on.
//! One exception: in lock-step, `Commands_k` whose header is the period's own (schema, version, robot, seq k) but
//! whose data does not decode will not come again, and the plant ends the run at once, naming the key and the
//! JSON error (waiting would end in the timeout, blamed on a lost peer). A timeout's error carries the drop counts.
//!
//! **Parameters** at run time: `spinal/<robot>/parameters` is answered by the node that emits the commands
//! (reflex, or the combined controller). A get returns the controller parameters as JSON; a get with `KEY=VALUE`
//! as payload or selector parameters (`spinal/r1/parameters?reflex.spring_damper.fore.knee_c_gain=20`, the dotted
//! key of the TOML dump, the value in TOML/JSON syntax) sets one, validated like a parameter file: the reply is
//! `{"key", "value"}`, or an error reply `{"key", "reason", "error"}`. Accepted changes go to the other nodes on
//! `parameters/changed`; `parameters/<node>` answers with that node's own copy. Each node applies a change
//! between two periods of its own, so a run with changes is no longer comparable with an in-process run, and a
//! restarted node starts from the scenario's parameters.
//!
//! **Topologies** (zenoh_config/README.md): a full mesh of peers on loopback (`spinal launch`), or every node a
//! client of one router (`zenohd`; `spinal launch --router E [--router-config F]`, which starts it with F),
//! optionally the secured set (TLS with mTLS,
//! `--tls DIR`; user/password per node, `--credentials FILE`; the ACL under which only the reflex node may put
//! commands).
//!
//! **Key expressions** ([`keys`]): `spinal/<robot>/sensors|attitude|cpg|commands|reflex/feedback|events|
//! plant/state`, and the liveliness tokens `spinal/<robot>/alive/<node>` (the node runs) and
//! `spinal/<robot>/ready/<node>` (it sees every consumer of its outputs).

pub mod cli;
pub mod envelope;
mod gather;
pub mod keys;
pub mod nodes;
pub mod watchdog;

pub use envelope::{Decoder, Envelope};

/// The peer config of `zenoh_config/peer.json5`, used when a node is given no `--config`.
pub const DEFAULT_PEER_CONFIG: &str = include_str!("../../zenoh_config/peer.json5");

/// The client config of `zenoh_config/client.json5`, used by a node given `--client` and no `--config` (the nodes
/// `spinal launch --router` starts).
pub const DEFAULT_CLIENT_CONFIG: &str = include_str!("../../zenoh_config/client.json5");
