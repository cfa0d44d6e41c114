//! Foxglove's 3D-panel messages, `foxglove.FrameTransforms` and `foxglove.SceneUpdate`, as JSON.
//!
//! The schemas below are the subset of Foxglove's published JSON Schemas that these messages use, under the exact
//! schema names Foxglove recognizes.

use serde::Serialize;
use serde::ser::{SerializeStruct, Serializer};
use serde_json::{Value, json};

pub const FRAME_TRANSFORMS: &str = "foxglove.FrameTransforms";
pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";

fn time_of(seconds: f64) -> Value {
    let ns = crate::log_time(seconds);
    json!({ "sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000 })
}

fn vector(v: [f64; 3]) -> Value {
    json!({ "x": v[0], "y": v[1], "z": v[2] })
}

fn quaternion(q: [f64; 4]) -> Value {
    json!({ "x": q[0], "y": q[1], "z": q[2], "w": q[3] })
}

/// A frame placed in its parent: translation and rotation quaternion (x, y, z, w).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame<'a> {
    pub parent: &'a str,
    pub child: &'a str,
    pub translation: [f64; 3],
    pub rotation: [f64; 4],
}

/// `foxglove.FrameTransforms` at `time`, serialized straight from the frames: they go out at a display rate all
/// run long, where building a JSON value first would cost several times the writing. The keys come in sorted
/// order, as in the messages built as values.
#[derive(Clone, Copy, Debug)]
pub struct FrameTransforms<'a> {
    pub time: f64,
    pub frames: &'a [Frame<'a>],
}

#[derive(Serialize)]
struct Time {
    nsec: u64,
    sec: u64,
}

impl Time {
    fn of(seconds: f64) -> Time {
        let ns = crate::log_time(seconds);
        Time {
            nsec: ns % 1_000_000_000,
            sec: ns / 1_000_000_000,
        }
    }
}

#[derive(Serialize)]
struct Vector3 {
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize)]
struct Quaternion {
    w: f64,
    x: f64,
    y: f64,
    z: f64,
}

#[derive(Serialize)]
struct Transform<'a> {
    child_frame_id: &'a str,
    parent_frame_id: &'a str,
    rotation: Quaternion,
    timestamp: Time,
    translation: Vector3,
}

impl Serialize for FrameTransforms<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        struct Transforms<'a>(&'a FrameTransforms<'a>);
        impl Serialize for Transforms<'_> {
            fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
                let FrameTransforms { time, frames } = *self.0;
                serializer.collect_seq(frames.iter().map(|f| {
                    let ([tx, ty, tz], [qx, qy, qz, qw]) = (f.translation, f.rotation);
                    Transform {
                        child_frame_id: f.child,
                        parent_frame_id: f.parent,
                        rotation: Quaternion {
                            w: qw,
                            x: qx,
                            y: qy,
                            z: qz,
                        },
                        timestamp: Time::of(time),
                        translation: Vector3 {
                            x: tx,
                            y: ty,
                            z: tz,
                        },
                    }
                }))
            }
        }
        let mut message = serializer.serialize_struct("FrameTransforms", 1)?;
        message.serialize_field("transforms", &Transforms(self))?;
        message.end()
    }
}

/// A shape of a scene entity, in the entity's frame.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Cube {
        center: [f64; 3],
        size: [f64; 3],
        color: [f64; 4],
    },
    Sphere {
        center: [f64; 3],
        diameter: f64,
        color: [f64; 4],
    },
}

/// One entity: shapes fixed in `frame`.
#[derive(Clone, Debug, PartialEq)]
pub struct Entity {
    pub id: String,
    pub frame: String,
    pub shapes: Vec<Shape>,
}

pub fn scene_update(time: f64, entities: &[Entity]) -> Value {
    let identity = quaternion([0.0, 0.0, 0.0, 1.0]);
    let color = |c: &[f64; 4]| json!({ "r": c[0], "g": c[1], "b": c[2], "a": c[3] });
    let entities: Vec<Value> = entities
        .iter()
        .map(|e| {
            let mut cubes = Vec::new();
            let mut spheres = Vec::new();
            for s in &e.shapes {
                match s {
                    Shape::Cube { center, size, color: c } => cubes.push(json!({
                        "pose": { "position": vector(*center), "orientation": identity }, "size": vector(*size), "color": color(c),
                    })),
                    Shape::Sphere { center, diameter, color: c } => spheres.push(json!({
                        "pose": { "position": vector(*center), "orientation": identity },
                        "size": vector([*diameter; 3]), "color": color(c),
                    })),
                }
            }
            json!({
                "timestamp": time_of(time), "frame_id": e.frame, "id": e.id, "lifetime": { "sec": 0, "nsec": 0 },
                "frame_locked": true, "metadata": [], "arrows": [], "cubes": cubes, "spheres": spheres,
                "cylinders": [], "lines": [], "triangles": [], "texts": [], "models": [],
            })
        })
        .collect();
    json!({ "deletions": [], "entities": entities })
}

fn object(title: &str, properties: Value) -> Value {
    json!({ "title": title, "type": "object", "properties": properties })
}

fn time_schema() -> Value {
    json!({ "type": "object", "title": "time", "properties": {
        "sec": { "type": "integer", "minimum": 0 }, "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 } } })
}

fn vector_schema() -> Value {
    object(
        "foxglove.Vector3",
        json!({ "x": { "type": "number" }, "y": { "type": "number" }, "z": { "type": "number" } }),
    )
}

fn quaternion_schema() -> Value {
    object(
        "foxglove.Quaternion",
        json!({ "x": { "type": "number" }, "y": { "type": "number" }, "z": { "type": "number" }, "w": { "type": "number" } }),
    )
}

pub fn frame_transforms_schema() -> Value {
    let transform = object(
        "foxglove.FrameTransform",
        json!({ "timestamp": time_schema(), "parent_frame_id": { "type": "string" }, "child_frame_id": { "type": "string" },
                "translation": vector_schema(), "rotation": quaternion_schema() }),
    );
    object(
        FRAME_TRANSFORMS,
        json!({ "transforms": { "type": "array", "items": transform } }),
    )
}

pub fn scene_update_schema() -> Value {
    let pose = object(
        "foxglove.Pose",
        json!({ "position": vector_schema(), "orientation": quaternion_schema() }),
    );
    let color = object(
        "foxglove.Color",
        json!({ "r": { "type": "number" }, "g": { "type": "number" }, "b": { "type": "number" }, "a": { "type": "number" } }),
    );
    let primitive = |title: &str| {
        object(
            title,
            json!({ "pose": pose, "size": vector_schema(), "color": color }),
        )
    };
    let any_list = json!({ "type": "array" });
    let entity = object(
        "foxglove.SceneEntity",
        json!({
            "timestamp": time_schema(), "frame_id": { "type": "string" }, "id": { "type": "string" },
            "lifetime": { "type": "object", "title": "duration", "properties": { "sec": { "type": "integer" }, "nsec": { "type": "integer", "minimum": 0, "maximum": 999_999_999 } } },
            "frame_locked": { "type": "boolean" }, "metadata": any_list, "arrows": any_list,
            "cubes": { "type": "array", "items": primitive("foxglove.CubePrimitive") },
            "spheres": { "type": "array", "items": primitive("foxglove.SpherePrimitive") },
            "cylinders": any_list, "lines": any_list, "triangles": any_list, "texts": any_list, "models": any_list,
        }),
    );
    let deletion = object(
        "foxglove.SceneEntityDeletion",
        json!({ "timestamp": time_schema(), "type": { "type": "integer" }, "id": { "type": "string" } }),
    );
    object(
        SCENE_UPDATE,
        json!({ "deletions": { "type": "array", "items": deletion }, "entities": { "type": "array", "items": entity } }),
    )
}
