//! The MCAP writer of lf-sim before issue 12 (serde JSON through the `mcap` crate, hand-written
//! Foxglove types), kept verbatim as the baseline of `benches/mcap_log.rs` only: the product
//! writes through the Foxglove SDK (`lf_sim::McapLog`). Not part of any crate.

pub mod types {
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
}

use leader_follower::sim::{Closest, Frame, Run, Sample, Scenario, SimError, Summary, true_errors};
use lf_core::Trajectory;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use types::{
    ArrowPrimitive, Color, CubePrimitive, FrameTransform, FrameTransforms, LinePrimitive, Pose,
    SceneEntity, SceneUpdate, SpherePrimitive, TextPrimitive, Time, Vector3, nanos, schema_bytes,
};

/// A planar pose `[x, y, θ]` (m, m, rad), channel schema `lf.Pose2D`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Pose2D {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad.
    pub theta: f64,
}

/// A body twist (m/s, m/s, rad/s), channel schema `lf.Twist`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TwistMsg {
    /// v_x, m/s.
    pub vx: f64,
    /// v_y, m/s.
    pub vy: f64,
    /// ω, rad/s.
    pub omega: f64,
}

/// `η` or `η*` (m, rad, rad).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct EtaMsg {
    /// d, m.
    pub d: f64,
    /// α, rad.
    pub alpha: f64,
    /// θ_F, rad.
    pub theta_f: f64,
}

/// `e = η − η*` (m, rad, rad).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ErrorMsg {
    /// e_d, m.
    pub e_d: f64,
    /// e_α, rad.
    pub e_alpha: f64,
    /// e_θ, rad.
    pub e_theta: f64,
}

/// The relative state, its reference and the error, channel schema `lf.Formation`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FormationMsg {
    /// η from the measured poses.
    pub eta: EtaMsg,
    /// η*.
    pub eta_ref: EtaMsg,
    /// e, measured (what the law used).
    pub error: ErrorMsg,
    /// e from the true poses (`metrics::true_error`).
    pub error_true: ErrorMsg,
}

fn error_msg(e: &lf_core::Relative<f64>) -> ErrorMsg {
    ErrorMsg {
        e_d: e.distance,
        e_alpha: e.alpha,
        e_theta: e.theta_f,
    }
}

/// Wheel speeds (rad/s) and whether the limit scaled the twist, schema `lf.Wheels`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct WheelsMsg {
    /// ω₁ … ω₄, rad/s, eq. (14).
    pub speeds: [f64; 4],
    /// True when the twist was scaled down.
    pub saturated: bool,
}

/// One follower's edge in a sample, an entry of `/formation/edges`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct EdgeMsg {
    /// The follower's name.
    pub robot: String,
    /// Its parent's name.
    pub follows: String,
    /// `e = η − η*` of its edge, measured poses.
    pub error: ErrorMsg,
    /// The same from the true poses.
    pub error_true: ErrorMsg,
    /// Its command held over `[t_k, t_{k+1})`.
    pub command: TwistMsg,
    /// Its wheel speeds, rad/s.
    pub wheels: [f64; 4],
    /// Whether the wheel limit scaled its twist.
    pub saturated: bool,
}

/// Every follower's edge in one message, schema `lf.FormationEdges`: the Plot panels pick one
/// robot with a filter on a global variable, `/formation/edges.edges[:]{robot==$robot}`, so
/// one layout serves any formation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FormationEdgesMsg {
    /// In robot index order.
    pub edges: Vec<EdgeMsg>,
}

/// The whole formation in a sample, schema `lf.FormationSummary`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FormationSummaryMsg {
    /// Largest `|e_d|` over the edges, m.
    pub worst_e_d: f64,
    /// Largest `|e_α|`, rad.
    pub worst_e_alpha: f64,
    /// Largest `|e_θ|`, rad.
    pub worst_e_theta: f64,
    /// The follower with the largest `|e_d|`.
    pub worst_robot: String,
    /// The closest two robots' distance, m (true poses).
    pub closest_m: f64,
    /// Those two robots.
    pub closest: [String; 2],
}

/// The channels of a two-robot log: topic and schema name. A formation logs the same per
/// robot, `/{name}/…` (see [`robot_channels`]).
pub const CHANNELS: [(&str, &str); 15] = [
    ("/tf", "foxglove.FrameTransforms"),
    ("/scene", "foxglove.SceneUpdate"),
    ("/formation/edges", "lf.FormationEdges"),
    ("/formation/summary", "lf.FormationSummary"),
    ("/leader/command", "lf.Twist"),
    ("/leader/wheels", "lf.Wheels"),
    ("/leader/true", "lf.Pose2D"),
    ("/leader/measured", "lf.Pose2D"),
    ("/leader/target", "lf.Pose2D"),
    ("/follower/command", "lf.Twist"),
    ("/follower/wheels", "lf.Wheels"),
    ("/follower/true", "lf.Pose2D"),
    ("/follower/measured", "lf.Pose2D"),
    ("/follower/formation", "lf.Formation"),
    ("/follower/desired", "lf.Pose2D"),
];

/// Robots whose own plot channels a log carries (in index order): a 1,000-robot log with all
/// 6,000 of them is 280 MB a minute. Every robot is on `/tf`, `/scene` and
/// `/formation/edges` whatever the size.
pub const PLOT_CHANNEL_ROBOTS: usize = 100;

/// The plot channels of one robot: `/{name}/command`, `wheels`, `true`, `measured`, and
/// `target` for the leader or `formation` and `desired` for a follower.
pub fn robot_channels(name: &str, leader: bool) -> Vec<(String, &'static str)> {
    let mut c = vec![
        (format!("/{name}/command"), "lf.Twist"),
        (format!("/{name}/wheels"), "lf.Wheels"),
        (format!("/{name}/true"), "lf.Pose2D"),
        (format!("/{name}/measured"), "lf.Pose2D"),
    ];
    if leader {
        c.push((format!("/{name}/target"), "lf.Pose2D"));
    } else {
        c.push((format!("/{name}/formation"), "lf.Formation"));
        c.push((format!("/{name}/desired"), "lf.Pose2D"));
    }
    c
}

const LEADER_COLOR: Color = Color {
    r: 0.85,
    g: 0.12,
    b: 0.12,
    a: 1.0,
};
const FOLLOWER_COLOR: Color = Color {
    r: 0.12,
    g: 0.32,
    b: 0.9,
    a: 1.0,
};
const PATH_COLOR: Color = Color {
    r: 0.5,
    g: 0.5,
    b: 0.5,
    a: 0.8,
};
const BODY_HEIGHT: f64 = 0.08;

fn out(e: impl std::fmt::Display) -> SimError {
    SimError::Output(format!("MCAP: {e}"))
}

fn pose2d(p: &lf_core::Pose<f64>) -> Pose2D {
    Pose2D {
        x: p.x,
        y: p.y,
        theta: p.theta,
    }
}

fn twist(u: &lf_core::Twist<f64>) -> TwistMsg {
    TwistMsg {
        vx: u.vx,
        vy: u.vy,
        omega: u.omega,
    }
}

fn eta(r: &lf_core::Relative<f64>) -> EtaMsg {
    EtaMsg {
        d: r.distance,
        alpha: r.alpha,
        theta_f: r.theta_f,
    }
}

/// Where an edge's reference wants the follower: `p_p − d* [cos φ*, sin φ*]`,
/// `φ* = θ* − α*`, heading `θ*`, from the parent's true position.
pub fn desired_pose(
    parent: &lf_core::Pose<f64>,
    reference: &lf_core::Relative<f64>,
) -> lf_core::Pose<f64> {
    let phi = reference.theta_f - reference.alpha;
    let d = reference.distance;
    lf_core::Pose::new(
        parent.x - d * phi.cos(),
        parent.y - d * phi.sin(),
        reference.theta_f,
    )
}

/// Where the formation wants the follower of a two-robot sample ([`desired_pose`]).
pub fn desired_follower(s: &Sample) -> lf_core::Pose<f64> {
    desired_pose(&s.leader, &s.eta_ref)
}

struct Log<W: Write + Seek> {
    writer: mcap::Writer<W>,
    sequence: u32,
}

impl<W: Write + Seek> Log<W> {
    fn put<T: Serialize>(&mut self, channel_id: u16, t: f64, message: &T) -> Result<(), SimError> {
        let data = serde_json::to_vec(message).map_err(out)?;
        self.sequence = self.sequence.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: self.sequence,
            log_time: nanos(t),
            publish_time: nanos(t),
        };
        self.writer
            .write_to_known_channel(&header, &data)
            .map_err(out)
    }
}

fn schema_for(name: &str) -> Vec<u8> {
    match name {
        "foxglove.FrameTransforms" => schema_bytes::<FrameTransforms>(name),
        "foxglove.SceneUpdate" => schema_bytes::<SceneUpdate>(name),
        "lf.Formation" => schema_bytes::<FormationMsg>(name),
        "lf.Twist" => schema_bytes::<TwistMsg>(name),
        "lf.Wheels" => schema_bytes::<WheelsMsg>(name),
        "lf.FormationEdges" => schema_bytes::<FormationEdgesMsg>(name),
        "lf.FormationSummary" => schema_bytes::<FormationSummaryMsg>(name),
        _ => schema_bytes::<Pose2D>(name),
    }
}

/// The robot drawn as a box of its wheel footprint, `2(L + r)` by `2(l + r)`, with a heading
/// arrow and a label, locked to its frame.
fn body(scenario: &Scenario, frame: &str, color: Color) -> SceneEntity {
    let [length, width] = scenario.footprint();
    let mut e = SceneEntity::new(0.0, frame, &format!("{frame}_body"), true);
    e.cubes.push(CubePrimitive {
        pose: Pose::planar(0.0, 0.0, BODY_HEIGHT / 2.0, 0.0),
        size: Vector3 {
            x: length,
            y: width,
            z: BODY_HEIGHT,
        },
        color: Color { a: 0.6, ..color },
    });
    e.arrows.push(ArrowPrimitive {
        pose: Pose::planar(0.0, 0.0, BODY_HEIGHT + 0.01, 0.0),
        shaft_length: 0.6 * length,
        shaft_diameter: 0.015,
        head_length: 0.05,
        head_diameter: 0.04,
        color,
    });
    e.texts.push(TextPrimitive {
        pose: Pose::planar(0.0, 0.0, BODY_HEIGHT + 0.08, 0.0),
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color,
        text: frame.into(),
    });
    e
}

fn line(kind: u8, points: Vec<Vector3>, color: Color, thickness: f64) -> LinePrimitive {
    LinePrimitive {
        kind,
        pose: Pose::planar(0.0, 0.0, 0.0, 0.0),
        thickness,
        scale_invariant: false,
        points,
        color,
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

fn point(p: &lf_core::Pose<f64>) -> Vector3 {
    Vector3 {
        x: p.x,
        y: p.y,
        z: 0.005,
    }
}

fn transform(t: f64, child: &str, p: &lf_core::Pose<f64>) -> FrameTransform {
    let pose = Pose::planar(p.x, p.y, 0.0, p.theta);
    FrameTransform {
        timestamp: Time::from_secs(t),
        parent_frame_id: "world".into(),
        child_frame_id: child.into(),
        translation: pose.position,
        rotation: pose.orientation,
    }
}

/// One robot's plot channel ids.
struct RobotIds {
    command: u16,
    wheels: u16,
    truth: u16,
    measured: u16,
    /// `target` for the leader, `formation` for a follower.
    edge: u16,
    /// `desired` for a follower.
    desired: Option<u16>,
}

/// An MCAP log being written one frame at a time, so that a long run streams to disk.
pub struct McapLog<W: Write + Seek> {
    log: Log<W>,
    tf: u16,
    scene: u16,
    edges: u16,
    formation: u16,
    closest: Closest,
    robots: Vec<RobotIds>,
    edge_defs: Vec<lf_core::Edge<f64>>,
    names: Vec<String>,
    parents: Vec<usize>,
    /// The true poses of the last scene update, where the next trail segments start.
    previous: Vec<lf_core::Pose<f64>>,
    /// Frames written so far.
    count: usize,
    /// Frames between scene updates, [`scene_stride`].
    scene_stride: usize,
    /// Frames between chunk closes, [`flush_stride`].
    flush_stride: usize,
}

/// Simulated time after which the log closes its chunk and flushes it to the file, s: a
/// process killed outright (SIGKILL, power loss) loses at most this much of the log (or one
/// chunk, 1 MiB of uncompressed messages for a pair, if that comes first).
pub const FLUSH_INTERVAL_SECS: f64 = 10.0;

/// Frames between chunk closes for a control period ([`FLUSH_INTERVAL_SECS`]).
pub fn flush_stride(period_secs: f64) -> usize {
    ((FLUSH_INTERVAL_SECS / period_secs).floor() as usize).max(1)
}

/// Frames between `/scene` updates: at most every 50 ms of simulated time (every sample at the
/// paper's 117 ms), and for large formations at most every `N` × 0.5 ms (every 0.5 s at
/// 1,000 robots), so that the scene grows by at most about 2,000 robot entities a simulated
/// second.
pub fn scene_stride(period_secs: f64, robots: usize) -> usize {
    let interval = 0.05_f64.max(0.0005 * robots as f64);
    ((interval / period_secs).ceil() as usize).max(1)
}

/// Uncompressed bytes a chunk holds before it is closed: the MCAP default (1 MiB), or 16 KiB
/// per channel for many channels. The writer keeps every chunk's index, one offset per channel
/// in it, until the summary is written; larger chunks keep that memory small (1,000 robots:
/// 10 MB chunks, about 1 MB of index a simulated minute instead of 13 MB, BENCHMARKS.md).
pub fn chunk_size(channels: usize) -> u64 {
    mcap::WriteOptions::DEFAULT_CHUNK_SIZE.max(16 * 1024 * channels as u64)
}

fn color_of(i: usize) -> Color {
    if i == 0 { LEADER_COLOR } else { FOLLOWER_COLOR }
}

impl<W: Write + Seek> McapLog<W> {
    /// Starts a log of a run of `scenario` with noise `seed`: schemas, channels, the scenario
    /// as metadata, and the static scene at `t = 0`.
    pub fn create(sink: W, scenario: &Scenario, seed: u64) -> Result<Self, SimError> {
        let channels = 4 + 6 * scenario.robots().min(PLOT_CHANNEL_ROBOTS);
        let writer = mcap::WriteOptions::new()
            // zstd level 1 on the calling thread: 5x smaller than raw JSON at about the cost
            // of serializing it; the default level and worker threads cost half again as much.
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(chunk_size(channels)))
            .compression_threads(0)
            .compression_level(1)
            .library(concat!("lf-sim ", env!("CARGO_PKG_VERSION")))
            .create(sink)
            .map_err(out)?;
        let mut log = Log {
            writer,
            sequence: 0,
        };
        let mut schemas: BTreeMap<&'static str, u16> = BTreeMap::new();
        let mut channel = |log: &mut Log<W>, topic: &str, schema: &'static str| {
            let schema_id = match schemas.get(schema) {
                Some(id) => *id,
                None => {
                    let id = log
                        .writer
                        .add_schema(schema, "jsonschema", &schema_for(schema))
                        .map_err(out)?;
                    schemas.insert(schema, id);
                    id
                }
            };
            log.writer
                .add_channel(schema_id, topic, "json", &BTreeMap::new())
                .map_err(out)
        };
        let tf = channel(&mut log, "/tf", "foxglove.FrameTransforms")?;
        let scene = channel(&mut log, "/scene", "foxglove.SceneUpdate")?;
        let edges = channel(&mut log, "/formation/edges", "lf.FormationEdges")?;
        let formation = channel(&mut log, "/formation/summary", "lf.FormationSummary")?;
        let mut robots = Vec::new();
        for (i, name) in scenario.names.iter().enumerate().take(PLOT_CHANNEL_ROBOTS) {
            let ids = robot_channels(name, i == 0)
                .iter()
                .map(|(topic, schema)| channel(&mut log, topic, schema))
                .collect::<Result<Vec<u16>, _>>()?;
            let (&[command, wheels, truth, measured, edge], desired) = (
                ids.first_chunk::<5>().unwrap_or(&[0; 5]),
                ids.get(5).copied(),
            );
            robots.push(RobotIds {
                command,
                wheels,
                truth,
                measured,
                edge,
                desired,
            });
        }
        let meta = BTreeMap::from([
            ("toml".to_string(), scenario.file.to_toml()),
            ("seed".to_string(), seed.to_string()),
            (
                "period_secs".to_string(),
                format!("{:?}", scenario.period_secs),
            ),
            (
                "footprint".to_string(),
                format!("{:?}", scenario.footprint()),
            ),
        ]);
        log.writer
            .write_metadata(&mcap::records::Metadata {
                name: "scenario".into(),
                metadata: meta,
            })
            .map_err(out)?;

        // Static scene at t = 0: the leader's reference path and every body.
        // Every 0.1 s of the reference, at most 10,000 points (a longer run spreads them out).
        let step = (scenario.duration_secs / 10_000.0).max(0.1);
        let path_points = (0..=(scenario.duration_secs / step).ceil() as usize)
            .map(|i| {
                point(
                    &scenario
                        .path
                        .sample((i as f64 * step).min(scenario.duration_secs))
                        .pose,
                )
            })
            .collect();
        let mut path = SceneEntity::new(0.0, "world", "leader_reference_path", false);
        path.lines.push(line(0, path_points, PATH_COLOR, 0.006));
        let mut entities = vec![path];
        entities.extend(
            scenario
                .names
                .iter()
                .enumerate()
                .map(|(i, name)| body(scenario, name, color_of(i))),
        );
        log.put(
            scene,
            0.0,
            &SceneUpdate {
                deletions: Vec::new(),
                entities,
            },
        )?;
        Ok(Self {
            log,
            tf,
            scene,
            edges,
            formation,
            closest: Closest::default(),
            robots,
            edge_defs: scenario.edges.clone(),
            names: scenario.names.clone(),
            parents: scenario.edges.iter().map(|e| e.parent()).collect(),
            previous: Vec::new(),
            count: 0,
            scene_stride: scene_stride(scenario.period_secs, scenario.robots()),
            flush_stride: flush_stride(scenario.period_secs),
        })
    }

    /// Writes one frame on every channel.
    pub fn write(&mut self, frame: &Frame<'_>) -> Result<(), SimError> {
        let t = frame.t;
        let n = frame.robots();
        let parent_pose = |i: usize| {
            self.parents
                .get(i)
                .and_then(|&p| frame.truth.get(p))
                .copied()
                .unwrap_or_default()
        };
        let desired: Vec<lf_core::Pose<f64>> = frame
            .edges
            .iter()
            .enumerate()
            .map(|(i, e)| desired_pose(&parent_pose(i), &e.reference.eta))
            .collect();
        let mut transforms = Vec::with_capacity(2 * n);
        for (name, pose) in self.names.iter().zip(frame.truth) {
            transforms.push(transform(t, name, pose));
        }
        transforms.push(transform(t, "leader_reference", &frame.target));
        for (name, pose) in self.names.iter().skip(1).zip(&desired) {
            transforms.push(transform(t, &format!("{name}_desired"), pose));
        }
        self.log.put(self.tf, t, &FrameTransforms { transforms })?;
        // The scene at most every [`scene_stride`] frames: at 1 ms it would be 20 times the
        // data for nothing a viewer can see.
        if self.count.is_multiple_of(self.scene_stride) {
            self.write_scene(frame, &desired)?;
        }
        self.count += 1;
        let truths: Vec<lf_core::Relative<f64>> = true_errors(&self.edge_defs, frame).collect();
        self.write_formation(frame, &truths)?;
        let log = &mut self.log;
        for (i, ids) in self.robots.iter().enumerate() {
            let (Some(pose), Some(measured), Some(u)) = (
                frame.truth.get(i),
                frame.measured.get(i),
                frame.commands.get(i),
            ) else {
                break;
            };
            log.put(ids.command, t, &twist(&u.twist))?;
            log.put(
                ids.wheels,
                t,
                &WheelsMsg {
                    speeds: u.wheels,
                    saturated: u.acted,
                },
            )?;
            log.put(ids.truth, t, &pose2d(pose))?;
            log.put(ids.measured, t, &pose2d(measured))?;
            match (
                i.checked_sub(1).and_then(|e| frame.edges.get(e)),
                ids.desired,
            ) {
                (Some(edge), Some(desired_id)) => {
                    let truth = truths.get(i - 1).copied().unwrap_or_default();
                    log.put(
                        ids.edge,
                        t,
                        &FormationMsg {
                            eta: eta(&edge.relative),
                            eta_ref: eta(&edge.reference.eta),
                            error: error_msg(&edge.error),
                            error_true: error_msg(&truth),
                        },
                    )?;
                    let d = desired.get(i - 1).copied().unwrap_or_default();
                    log.put(desired_id, t, &pose2d(&d))?;
                }
                _ => log.put(ids.edge, t, &pose2d(&frame.target))?,
            }
        }
        if self.count.is_multiple_of(self.flush_stride) {
            self.log.writer.flush().map_err(out)?;
        }
        Ok(())
    }

    fn write_formation(
        &mut self,
        frame: &Frame<'_>,
        truths: &[lf_core::Relative<f64>],
    ) -> Result<(), SimError> {
        let t = frame.t;
        let name = |i: usize| self.names.get(i).cloned().unwrap_or_default();
        let mut worst = (0.0_f64, 0.0_f64, 0.0_f64, 0_usize);
        let mut edges = Vec::with_capacity(frame.edges.len());
        for (i, (edge, u)) in frame
            .edges
            .iter()
            .zip(frame.commands.iter().skip(1))
            .enumerate()
        {
            let e = edge.error;
            if e.distance.abs() >= worst.0 {
                worst.0 = e.distance.abs();
                worst.3 = i + 1;
            }
            worst.1 = worst.1.max(e.alpha.abs());
            worst.2 = worst.2.max(e.theta_f.abs());
            edges.push(EdgeMsg {
                robot: name(i + 1),
                follows: name(self.parents.get(i).copied().unwrap_or(0)),
                error: error_msg(&e),
                error_true: error_msg(&truths.get(i).copied().unwrap_or_default()),
                command: twist(&u.twist),
                wheels: u.wheels,
                saturated: u.acted,
            });
        }
        self.log.put(self.edges, t, &FormationEdgesMsg { edges })?;
        let (closest_m, a, b) = self
            .closest
            .closest(frame.truth)
            .unwrap_or((f64::NAN, 0, 0));
        self.log.put(
            self.formation,
            t,
            &FormationSummaryMsg {
                worst_e_d: worst.0,
                worst_e_alpha: worst.1,
                worst_e_theta: worst.2,
                worst_robot: name(worst.3),
                closest_m,
                closest: [name(a), name(b)],
            },
        )
    }

    fn write_scene(
        &mut self,
        frame: &Frame<'_>,
        desired: &[lf_core::Pose<f64>],
    ) -> Result<(), SimError> {
        let t = frame.t;
        let mut entities = Vec::with_capacity(2 * frame.robots() + 1);
        for (name, d) in self.names.iter().skip(1).zip(desired) {
            let mut target = SceneEntity::new(t, "world", &format!("{name}_desired"), false);
            target.spheres.push(SpherePrimitive {
                pose: Pose::planar(d.x, d.y, 0.02, d.theta),
                size: Vector3 {
                    x: 0.04,
                    y: 0.04,
                    z: 0.04,
                },
                color: Color {
                    a: 0.5,
                    ..FOLLOWER_COLOR
                },
            });
            entities.push(target);
        }
        // Trails grow by one segment per robot and scene update (unique ids, kept forever),
        // so the log stays linear in the run's length.
        for (i, ((name, a), b)) in self
            .names
            .iter()
            .zip(&self.previous)
            .zip(frame.truth)
            .enumerate()
        {
            let id = format!("{name}_trail_{:06}", (t * 1e3).round());
            let mut seg = SceneEntity::new(t, "world", &id, false);
            seg.lines
                .push(line(2, vec![point(a), point(b)], color_of(i), 0.004));
            entities.push(seg);
        }
        // The tree itself: a line from every follower to its parent, replaced each update.
        if frame.robots() > 2 {
            let mut points = Vec::with_capacity(2 * self.parents.len());
            for (child, &parent) in frame.truth.iter().skip(1).zip(&self.parents) {
                if let Some(p) = frame.truth.get(parent) {
                    points.push(point(p));
                    points.push(point(child));
                }
            }
            let mut edges = SceneEntity::new(t, "world", "formation_edges", false);
            edges.lines.push(line(2, points, PATH_COLOR, 0.003));
            entities.push(edges);
        }
        self.log.put(
            self.scene,
            t,
            &SceneUpdate {
                deletions: Vec::new(),
                entities,
            },
        )?;
        self.previous.clear();
        self.previous.extend_from_slice(frame.truth);
        Ok(())
    }

    /// Writes the run's summary (with why it stopped, if it did) as metadata and finishes the
    /// file: summary section and footer, so that readers see a complete log.
    pub fn finish(mut self, summary: &Summary) -> Result<(), SimError> {
        let meta = BTreeMap::from([("json".to_string(), summary.to_json().to_string())]);
        self.log
            .writer
            .write_metadata(&mcap::records::Metadata {
                name: "summary".into(),
                metadata: meta,
            })
            .map_err(out)?;
        self.log.writer.finish().map_err(out)?;
        Ok(())
    }
}

/// Writes a finished run as MCAP into `sink` and finishes the file.
pub fn write_mcap<W: Write + Seek>(sink: W, run: &Run) -> Result<(), SimError> {
    let mut log = McapLog::create(sink, &run.scenario, run.seed)?;
    for frame in run.frames() {
        log.write(&frame)?;
    }
    log.finish(&Summary::of(run))
}

/// Messages in the log of `samples` samples of `robots` robots at `period_secs`: `/tf`,
/// `/formation/edges`, `/formation/summary` and each robot's plot channel once a sample, `/scene` every [`scene_stride`] samples plus the static
/// scene at `t = 0`.
pub fn expected_message_count(samples: usize, period_secs: f64, robots: usize) -> usize {
    let plotted = robots.min(PLOT_CHANNEL_ROBOTS);
    let plot_channels = 6 * plotted - usize::from(plotted > 0);
    samples * (3 + plot_channels) + samples.div_ceil(scene_stride(period_secs, robots)) + 1
}
