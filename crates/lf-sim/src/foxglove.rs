//! The Foxglove message types the log uses, as serde structs whose JSON Schemas `schemars`
//! derives (inlined, so the MCAP carries self-contained schemas). Field names and layout
//! follow Foxglove's official schemas; a test validates messages against those files.

use schemars::JsonSchema;
use serde::Serialize;

/// A JSON Schema for `T` with every sub-schema inlined, as bytes for an MCAP schema record.
pub fn schema_bytes<T: JsonSchema>(title: &str) -> Vec<u8> {
    let generator = schemars::generate::SchemaSettings::draft2020_12()
        .with(|s| s.inline_subschemas = true)
        .into_generator();
    let mut schema = generator.into_root_schema_for::<T>();
    schema.insert("title".into(), title.into());
    serde_json::to_vec(&schema).unwrap_or_default()
}

/// `foxglove.Timestamp` (also used for `foxglove.Duration`).
#[derive(Debug, Clone, Copy, Serialize, JsonSchema)]
pub struct Time {
    /// Seconds.
    pub sec: u32,
    /// Nanoseconds, below 10⁹.
    pub nsec: u32,
}

impl Time {
    /// From simulation seconds (`t ≥ 0`).
    pub fn from_secs(t: f64) -> Self {
        let ns = nanos(t);
        Time {
            sec: u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX),
            nsec: (ns % 1_000_000_000) as u32,
        }
    }

    /// Zero: for a lifetime, "forever".
    pub const ZERO: Time = Time { sec: 0, nsec: 0 };
}

/// Simulation seconds as whole nanoseconds (MCAP log time).
pub fn nanos(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

/// `foxglove.Vector3` and `foxglove.Point3`.
#[derive(Debug, Clone, Copy, Serialize, JsonSchema)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `foxglove.Quaternion`.
#[derive(Debug, Clone, Copy, Serialize, JsonSchema)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Quaternion {
    /// A rotation by `theta` about +z.
    pub fn yaw(theta: f64) -> Self {
        let (s, c) = (theta * 0.5).sin_cos();
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }
}

/// `foxglove.Pose`.
#[derive(Debug, Clone, Copy, Serialize, JsonSchema)]
pub struct Pose {
    /// Position.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

impl Pose {
    /// A planar pose at height `z`.
    pub fn planar(x: f64, y: f64, z: f64, theta: f64) -> Self {
        Pose {
            position: Vector3 { x, y, z },
            orientation: Quaternion::yaw(theta),
        }
    }
}

/// `foxglove.FrameTransform`.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct FrameTransform {
    /// Time of the transform.
    pub timestamp: Time,
    /// Parent frame.
    pub parent_frame_id: String,
    /// Child frame.
    pub child_frame_id: String,
    /// Child origin in the parent frame.
    pub translation: Vector3,
    /// Child orientation in the parent frame.
    pub rotation: Quaternion,
}

/// `foxglove.FrameTransforms`.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct FrameTransforms {
    /// The transforms.
    pub transforms: Vec<FrameTransform>,
}

/// `foxglove.Color`, components in `[0, 1]`.
#[derive(Debug, Clone, Copy, Serialize, JsonSchema)]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Alpha.
    pub a: f64,
}

/// `foxglove.CubePrimitive`.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct CubePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Size along each axis, m.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.SpherePrimitive`.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct SpherePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Size along each axis, m.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.ArrowPrimitive`.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct ArrowPrimitive {
    /// Tail and direction (+x of the pose).
    pub pose: Pose,
    /// Shaft length, m.
    pub shaft_length: f64,
    /// Shaft diameter, m.
    pub shaft_diameter: f64,
    /// Head length, m.
    pub head_length: f64,
    /// Head diameter, m.
    pub head_diameter: f64,
    /// Colour.
    pub color: Color,
}

/// `foxglove.LinePrimitive`.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct LinePrimitive {
    /// 0 line strip, 1 line loop, 2 line list.
    #[serde(rename = "type")]
    pub kind: u8,
    /// Origin of the points.
    pub pose: Pose,
    /// Thickness, m.
    pub thickness: f64,
    /// Thickness in pixels instead of metres.
    pub scale_invariant: bool,
    /// Vertices.
    pub points: Vec<Vector3>,
    /// Colour of the whole line.
    pub color: Color,
    /// Per-vertex colours (empty: use `color`).
    pub colors: Vec<Color>,
    /// Vertex indices (empty: all in order).
    pub indices: Vec<u32>,
}

/// `foxglove.TextPrimitive`.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct TextPrimitive {
    /// Anchor.
    pub pose: Pose,
    /// Always face the camera.
    pub billboard: bool,
    /// Font size.
    pub font_size: f64,
    /// Size in pixels instead of metres.
    pub scale_invariant: bool,
    /// Colour.
    pub color: Color,
    /// The text.
    pub text: String,
}

/// `foxglove.KeyValuePair`.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct KeyValuePair {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// `foxglove.SceneEntity`; the primitive kinds the log does not use stay empty.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct SceneEntity {
    /// Time of the entity.
    pub timestamp: Time,
    /// Frame its primitives are expressed in.
    pub frame_id: String,
    /// Identifier; a later entity with the same id replaces it.
    pub id: String,
    /// How long it is shown; zero is forever.
    pub lifetime: Time,
    /// Move with `frame_id` after publication.
    pub frame_locked: bool,
    /// Metadata.
    pub metadata: Vec<KeyValuePair>,
    /// Arrows.
    pub arrows: Vec<ArrowPrimitive>,
    /// Boxes.
    pub cubes: Vec<CubePrimitive>,
    /// Spheres.
    pub spheres: Vec<SpherePrimitive>,
    /// Unused.
    pub cylinders: Vec<serde_json::Value>,
    /// Lines.
    pub lines: Vec<LinePrimitive>,
    /// Unused.
    pub triangles: Vec<serde_json::Value>,
    /// Labels.
    pub texts: Vec<TextPrimitive>,
    /// Unused.
    pub models: Vec<serde_json::Value>,
}

impl SceneEntity {
    /// An empty entity.
    pub fn new(t: f64, frame_id: &str, id: &str, frame_locked: bool) -> Self {
        SceneEntity {
            timestamp: Time::from_secs(t),
            frame_id: frame_id.into(),
            id: id.into(),
            lifetime: Time::ZERO,
            frame_locked,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
            lines: Vec::new(),
            triangles: Vec::new(),
            texts: Vec::new(),
            models: Vec::new(),
        }
    }
}

/// `foxglove.SceneEntityDeletion` (never sent; the schema needs the type).
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct SceneEntityDeletion {
    /// Time of the deletion.
    pub timestamp: Time,
    /// 0 matching id, 1 all.
    #[serde(rename = "type")]
    pub kind: u8,
    /// The id to delete.
    pub id: String,
}

/// `foxglove.SceneUpdate`.
#[derive(Debug, Clone, Serialize, JsonSchema)]
pub struct SceneUpdate {
    /// Deletions, applied first.
    pub deletions: Vec<SceneEntityDeletion>,
    /// Entities to add or replace.
    pub entities: Vec<SceneEntity>,
}
