//! Foxglove's 3D-panel messages, `foxglove.FrameTransforms` and `foxglove.SceneUpdate`, as JSON.
//!
//! The schemas below are the subset of Foxglove's published JSON Schemas that these messages use, under the exact
//! schema names Foxglove recognizes.

use serde::Serialize;
use serde::ser::{SerializeStruct, Serializer};
use serde_json::{Value, json};

pub const FRAME_TRANSFORMS: &str = "foxglove.FrameTransforms";
pub const SCENE_UPDATE: &str = "foxglove.SceneUpdate";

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

/// `foxglove.SceneUpdate` at `time`: the entities' cubes and spheres, none of the other primitives. Serialized from
/// the structs below, whose fields come in sorted order (as `FrameTransforms`'s do).
pub fn scene_update(time: f64, entities: &[Entity]) -> impl Serialize + '_ {
    SceneUpdate { time, entities }
}

struct SceneUpdate<'a> {
    time: f64,
    entities: &'a [Entity],
}

/// A list Foxglove's schema has and this scene leaves empty.
type Empty = [u8; 0];

#[derive(Serialize)]
struct Color {
    a: f64,
    b: f64,
    g: f64,
    r: f64,
}

#[derive(Serialize)]
struct Pose {
    orientation: Quaternion,
    position: Vector3,
}

/// A cube or a sphere: both are a pose, a size and a colour.
#[derive(Serialize)]
struct Primitive {
    color: Color,
    pose: Pose,
    size: Vector3,
}

#[derive(Serialize)]
struct SceneEntity<'a> {
    arrows: Empty,
    cubes: Vec<Primitive>,
    cylinders: Empty,
    frame_id: &'a str,
    frame_locked: bool,
    id: &'a str,
    lifetime: Time,
    lines: Empty,
    metadata: Empty,
    models: Empty,
    spheres: Vec<Primitive>,
    texts: Empty,
    timestamp: Time,
    triangles: Empty,
}

fn primitive(center: [f64; 3], size: [f64; 3], [r, g, b, a]: [f64; 4]) -> Primitive {
    let ([x, y, z], [sx, sy, sz]) = (center, size);
    Primitive {
        color: Color { a, b, g, r },
        pose: Pose {
            orientation: Quaternion {
                w: 1.0,
                x: 0.0,
                y: 0.0,
                z: 0.0,
            },
            position: Vector3 { x, y, z },
        },
        size: Vector3 {
            x: sx,
            y: sy,
            z: sz,
        },
    }
}

impl Serialize for SceneUpdate<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let entities: Vec<SceneEntity> = self
            .entities
            .iter()
            .map(|e| {
                let (mut cubes, mut spheres) = (Vec::new(), Vec::new());
                for s in &e.shapes {
                    match *s {
                        Shape::Cube {
                            center,
                            size,
                            color,
                        } => cubes.push(primitive(center, size, color)),
                        Shape::Sphere {
                            center,
                            diameter,
                            color,
                        } => spheres.push(primitive(center, [diameter; 3], color)),
                    }
                }
                SceneEntity {
                    arrows: [],
                    cubes,
                    cylinders: [],
                    frame_id: &e.frame,
                    frame_locked: true,
                    id: &e.id,
                    lifetime: Time { nsec: 0, sec: 0 },
                    lines: [],
                    metadata: [],
                    models: [],
                    spheres,
                    texts: [],
                    timestamp: Time::of(self.time),
                    triangles: [],
                }
            })
            .collect();
        let mut message = serializer.serialize_struct("SceneUpdate", 2)?;
        message.serialize_field("deletions", &[] as &Empty)?;
        message.serialize_field("entities", &entities)?;
        message.end()
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn keys(v: &Value) -> Vec<String> {
        let mut k: Vec<String> = v.as_object().expect("an object").keys().cloned().collect();
        k.sort();
        k
    }

    #[test]
    fn a_scene_update_has_the_fields_its_schema_names_and_its_shapes_in_place() {
        let entities = [Entity {
            id: "terrain".into(),
            frame: "world".into(),
            shapes: vec![
                Shape::Cube {
                    center: [1.0, 2.0, 3.0],
                    size: [0.1, 0.2, 0.3],
                    color: [0.5, 0.6, 0.7, 0.8],
                },
                Shape::Sphere {
                    center: [0.0, 0.0, 0.01],
                    diameter: 0.02,
                    color: [1.0, 0.0, 0.0, 1.0],
                },
            ],
        }];
        let message = serde_json::to_value(scene_update(1.5, &entities)).unwrap();
        let schema = scene_update_schema();
        assert_eq!(keys(&message), keys(&schema["properties"]));
        let entity = &message["entities"][0];
        let entity_schema = &schema["properties"]["entities"]["items"]["properties"];
        assert_eq!(keys(entity), keys(entity_schema));
        let cube = &entity["cubes"][0];
        assert_eq!(
            keys(cube),
            keys(&entity_schema["cubes"]["items"]["properties"])
        );
        assert_eq!(
            cube["pose"]["position"],
            json!({ "x": 1.0, "y": 2.0, "z": 3.0 })
        );
        assert_eq!(cube["pose"]["orientation"]["w"], json!(1.0));
        assert_eq!(cube["size"], json!({ "x": 0.1, "y": 0.2, "z": 0.3 }));
        assert_eq!(
            cube["color"],
            json!({ "r": 0.5, "g": 0.6, "b": 0.7, "a": 0.8 })
        );
        assert_eq!(
            entity["spheres"][0]["size"],
            json!({ "x": 0.02, "y": 0.02, "z": 0.02 })
        );
        assert_eq!(
            entity["timestamp"],
            json!({ "sec": 1, "nsec": 500_000_000 })
        );
        assert_eq!(entity["frame_id"], json!("world"));
        assert_eq!(message["deletions"], json!([]));
    }
}
