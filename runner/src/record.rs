//! Recording a closed-loop run as an MCAP trace: the signal groups at every control period, the robot's frames
//! and a 3D scene for Foxglove at a display rate.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::thread::JoinHandle;

use serde::Serialize;
use serde_json::Value;

use spinal_plant::Plant;
use spinal_plant::robot::ContactRole;
use spinal_trace::foxglove::{self, Entity, Frame, Shape};
use spinal_trace::{Compressor, TraceError, TraceMeta, TraceWriter, topics};

use crate::{Period, Scenario};

/// The frames and the contacts go out at this rate: enough to watch, a small share of the recording cost.
const FRAME_RATE_HZ: f64 = 100.0;

/// Periods handed over to the writer at a time: one wake-up of the writer per batch instead of per period.
const BATCH: usize = 64;

/// Batches in flight, filled or being written, before the loop waits for the writer (about a second of a 1 kHz
/// run).
const POOL: usize = 16;

/// One contact sphere's state at a period, without its name (the writer has the names).
#[derive(Clone, Copy, Debug)]
struct ContactState {
    active: bool,
    point: [f64; 3],
    force: [f64; 3],
    slipping: bool,
}

/// A body's pose in the world: translation, rotation quaternion (x, y, z, w).
type BodyPose = ([f64; 3], [f64; 4]);

/// One period as the loop hands it over.
struct Entry {
    /// The period's messages, its ground truth without the contacts.
    period: Period,
    /// This many of this period's contact states follow in [`Batch::contacts`] (at the display rate).
    contacts: Option<usize>,
    /// The frames taken after this period, at this time, follow in [`Batch::poses`], this many.
    frames: Option<(f64, usize)>,
}

/// Periods for the writer, in plain values: the batches go round between the loop and the writer and are reused,
/// so the loop's thread neither allocates nor frees per period, and serializing happens on the writer's thread.
#[derive(Default)]
struct Batch {
    entries: Vec<Entry>,
    contacts: Vec<ContactState>,
    poses: Vec<BodyPose>,
}

impl Batch {
    /// The contacts and poses grow to their size in a batch's first round and keep it.
    fn new() -> Batch {
        Batch {
            entries: Vec::with_capacity(BATCH),
            ..Batch::default()
        }
    }

    fn clear(&mut self) {
        self.entries.clear();
        self.contacts.clear();
        self.poses.clear();
    }
}

/// What the writer needs to name the contacts and frames.
struct Names {
    contacts: Vec<String>,
    bodies: Vec<String>,
}

/// Records a run. Serializing and compressing happen on a writer thread: the loop copies each period into a
/// reused batch, and the poses for the 3D panel at a display rate.
pub struct RunRecorder {
    batch: Batch,
    /// Filled batches to the writer.
    jobs: Option<SyncSender<Batch>>,
    /// Written batches back from it, to be filled again.
    spare: Receiver<Batch>,
    /// Batches made so far (at most [`POOL`]).
    made: usize,
    writer: Option<JoinHandle<Result<Option<f64>, TraceError>>>,
    next_frames: f64,
    next_contacts: f64,
}

impl RunRecorder {
    /// Opens the trace with the scenario's metadata and attachments, and the terrain and robot scene at t = 0.
    pub fn create(
        path: &Path,
        scenario: &Scenario,
        plant: &Plant,
        parameters_toml: &str,
    ) -> Result<RunRecorder, TraceError> {
        let robot = plant.robot();
        let metadata = BTreeMap::from([
            ("scenario".to_string(), scenario.text.clone()),
            ("scenario_name".to_string(), scenario.name.clone()),
            ("robot".to_string(), robot.name.clone()),
            ("preset".to_string(), scenario.preset.clone()),
            ("parameters".to_string(), parameters_toml.to_string()),
            (
                "control_period".to_string(),
                scenario.control_period.to_string(),
            ),
            ("version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ]);
        let attachments = vec![
            (
                format!("{}.urdf", robot.name),
                "application/xml".to_string(),
                robot.urdf.clone().into_bytes(),
            ),
            (
                "scenario.toml".to_string(),
                "application/toml".to_string(),
                scenario.text.clone().into_bytes(),
            ),
        ];
        // The writer has a thread of its own: compressing there too leaves the other core to the loop.
        let mut trace = TraceWriter::create_with(
            path,
            &TraceMeta {
                metadata,
                attachments,
            },
            Compressor::Inline,
        )?;
        let entities = scene_entities(plant);
        let scene = foxglove::scene_update(0.0, &entities);
        trace.write(
            topics::SCENE,
            Some(&foxglove::scene_update_schema()),
            0.0,
            &scene,
        )?;
        let names = Names {
            contacts: robot.contacts.iter().map(|c| c.name.clone()).collect(),
            bodies: robot.model.bodies.iter().map(|b| b.name.clone()).collect(),
        };
        let mut poses = Vec::new();
        take_poses(plant, &mut poses);
        let frame_schema = foxglove::frame_transforms_schema();
        write_frames(&mut trace, &frame_schema, &names, plant.time(), &poses)?;
        let (jobs, queue) = sync_channel(POOL);
        let (give_back, spare) = sync_channel(POOL);
        let writer = std::thread::Builder::new()
            .name("trace-writer".into())
            .spawn(move || write_batches(trace, names, queue, give_back))
            .map_err(|e| TraceError::Io {
                path: path.display().to_string(),
                reason: format!("cannot start the writer thread: {e}"),
            })?;
        Ok(RunRecorder {
            batch: Batch::new(),
            jobs: Some(jobs),
            spare,
            made: 1,
            writer: Some(writer),
            next_frames: plant.time() + 1.0 / FRAME_RATE_HZ,
            next_contacts: 0.0,
        })
    }

    /// Records one period; `plant` is the plant after it.
    pub fn record(&mut self, mut period: Period, plant: &Plant) -> Result<(), TraceError> {
        let t = period.sensors.time;
        // Every contact at every period would be half the trace: they go out at the display rate.
        let mut contacts = None;
        if t + 1e-12 >= self.next_contacts {
            self.next_contacts = t + 1.0 / FRAME_RATE_HZ;
            contacts = Some(period.truth.contacts.len());
            self.batch
                .contacts
                .extend(period.truth.contacts.iter().map(|c| ContactState {
                    active: c.active,
                    point: c.point,
                    force: c.force,
                    slipping: c.slipping,
                }));
        }
        // The names stay here, freed where they were made.
        period.truth.contacts = Vec::new();
        let mut frames = None;
        if plant.time() + 1e-12 >= self.next_frames {
            self.next_frames = plant.time() + 1.0 / FRAME_RATE_HZ;
            frames = Some((plant.time(), take_poses(plant, &mut self.batch.poses)));
        }
        self.batch.entries.push(Entry {
            period,
            contacts,
            frames,
        });
        if self.batch.entries.len() >= BATCH {
            self.hand_over()?;
        }
        Ok(())
    }

    /// Sends the filled batch to the writer and takes an empty one: a written one back, a new one while the pool
    /// is not full, else waits for the writer.
    fn hand_over(&mut self) -> Result<(), TraceError> {
        let next = match self.spare.try_recv() {
            Ok(b) => Some(b),
            Err(_) if self.made < POOL => {
                self.made += 1;
                Some(Batch::new())
            }
            Err(_) => self.spare.recv().ok(),
        };
        let delivered = next.is_some()
            && self.jobs.as_ref().is_some_and(|jobs| {
                jobs.send(std::mem::replace(&mut self.batch, next.unwrap()))
                    .is_ok()
            });
        if delivered {
            return Ok(());
        }
        // The writer stopped: its error says why.
        self.jobs = None;
        match self.writer.take().map(|w| w.join()) {
            Some(Ok(Err(e))) => Err(e),
            _ => Err(TraceError::Io {
                path: "trace".into(),
                reason: "the writer thread stopped".into(),
            }),
        }
    }

    /// Hands over the periods of the batch being filled, if the writer is still there.
    fn hand_over_last(&mut self) {
        if !self.batch.entries.is_empty()
            && let Some(jobs) = self.jobs.as_ref()
        {
            // A failed send means the writer stopped: joining it gives its error.
            let _ = jobs.send(std::mem::take(&mut self.batch));
        }
        self.jobs = None;
    }

    /// Hands over the last periods, waits for the writer to write everything, then the summary, and closes the
    /// file. Returns the writer thread's CPU time, s, where the system tells it.
    pub fn finish(mut self) -> Result<Option<f64>, TraceError> {
        self.hand_over_last();
        match self.writer.take().map(|w| w.join()) {
            Some(Ok(result)) => result,
            Some(Err(_)) => Err(TraceError::Io {
                path: "trace".into(),
                reason: "the writer thread panicked".into(),
            }),
            None => Ok(None),
        }
    }
}

/// A recorder dropped unfinished (a failed run) still writes what it was given, as far as the process lives.
impl Drop for RunRecorder {
    fn drop(&mut self) {
        self.hand_over_last();
    }
}

/// CPU time of the calling thread, s (Linux: `/proc/thread-self/schedstat`): what recording costs the loop's
/// thread, however loaded the machine.
pub fn thread_cpu_time() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns as f64 * 1e-9)
}

/// Appends the bodies' poses to `poses`; returns how many.
fn take_poses(plant: &Plant, poses: &mut Vec<BodyPose>) -> usize {
    let bodies = &plant.kinematics().pose;
    poses.extend(bodies.iter().map(|pose| {
        let q = pose.quaternion();
        (pose.origin.into(), [q.i, q.j, q.k, q.w])
    }));
    bodies.len()
}

fn write_frames(
    trace: &mut TraceWriter,
    schema: &Value,
    names: &Names,
    t: f64,
    poses: &[BodyPose],
) -> Result<(), TraceError> {
    let frames: Vec<Frame> = names
        .bodies
        .iter()
        .zip(poses)
        .map(|(name, &(translation, rotation))| Frame {
            parent: "world",
            child: name,
            translation,
            rotation,
        })
        .collect();
    trace.write(
        topics::FRAMES,
        Some(schema),
        t,
        &foxglove::FrameTransforms {
            time: t,
            frames: &frames,
        },
    )
}

/// A contact as `/contacts` carries it: its fields in the order a JSON object's keys sort in.
#[derive(Serialize)]
struct NamedContact<'a> {
    active: bool,
    force: [f64; 3],
    name: &'a str,
    point: [f64; 3],
    slipping: bool,
}

#[derive(Serialize)]
struct Contacts<'a> {
    contacts: Vec<NamedContact<'a>>,
}

fn write_batches(
    mut trace: TraceWriter,
    names: Names,
    jobs: Receiver<Batch>,
    give_back: SyncSender<Batch>,
) -> Result<Option<f64>, TraceError> {
    let frame_schema = foxglove::frame_transforms_schema();
    for mut batch in jobs {
        let (mut contacts, mut poses) = (&batch.contacts[..], &batch.poses[..]);
        for e in &batch.entries {
            let p = &e.period;
            let t = p.sensors.time;
            trace.write(topics::SENSORS, None, t, &p.sensors)?;
            trace.write(topics::ATTITUDE, None, t, &p.attitude)?;
            trace.write(topics::CPG, None, t, &p.cpg)?;
            trace.write(topics::COMMANDS, None, t, &p.commands)?;
            if let Some(n) = e.contacts {
                let states;
                (states, contacts) = contacts.split_at(n);
                let message = Contacts {
                    contacts: names
                        .contacts
                        .iter()
                        .zip(states)
                        .map(|(name, c)| NamedContact {
                            active: c.active,
                            force: c.force,
                            name,
                            point: c.point,
                            slipping: c.slipping,
                        })
                        .collect(),
                };
                trace.write(topics::CONTACTS, None, t, &message)?;
            }
            trace.write(topics::GROUND_TRUTH, None, t, &p.truth)?;
            if let Some((t, n)) = e.frames {
                let body_poses;
                (body_poses, poses) = poses.split_at(n);
                write_frames(&mut trace, &frame_schema, &names, t, body_poses)?;
            }
        }
        batch.clear();
        // The loop may have finished and gone: then the batch is not needed.
        let _ = give_back.try_send(batch);
    }
    trace.finish()?;
    Ok(thread_cpu_time())
}

/// The terrain in the world frame, and the robot's bodies and contact spheres in their own frames.
fn scene_entities(plant: &Plant) -> Vec<Entity> {
    let ground = [0.55, 0.5, 0.45, 1.0];
    let obstacle = [0.7, 0.45, 0.3, 1.0];
    let mut terrain = vec![Shape::Cube {
        center: [5.0, 0.0, -0.005],
        size: [20.0, 4.0, 0.01],
        color: ground,
    }];
    for (min, max) in plant.terrain().boxes() {
        let c = (min + max) / 2.0;
        let s = max - min;
        terrain.push(Shape::Cube {
            center: c.into(),
            size: s.into(),
            color: obstacle,
        });
    }
    for (c, r) in plant.terrain().pebbles() {
        terrain.push(Shape::Sphere {
            center: c.into(),
            diameter: 2.0 * r,
            color: obstacle,
        });
    }
    let mut entities = vec![Entity {
        id: "terrain".into(),
        frame: "world".into(),
        shapes: terrain,
    }];
    let robot = plant.robot();
    for (i, body) in robot.model.bodies.iter().enumerate() {
        let mut shapes = vec![Shape::Sphere {
            center: [0.0; 3],
            diameter: 0.02,
            color: [0.2, 0.4, 0.8, 1.0],
        }];
        for c in robot.contacts.iter().filter(|c| c.body == i) {
            let color = match c.role {
                ContactRole::Foot => [0.1, 0.1, 0.1, 1.0],
                ContactRole::Knee => [0.3, 0.3, 0.6, 1.0],
                ContactRole::Body => [0.8, 0.3, 0.2, 0.6],
            };
            shapes.push(Shape::Sphere {
                center: c.position.into(),
                diameter: 2.0 * c.radius,
                color,
            });
        }
        entities.push(Entity {
            id: format!("robot/{}", body.name),
            frame: body.name.clone(),
            shapes,
        });
    }
    entities
}
