//! The log of a run through the official Foxglove SDK (the `foxglove` crate): `/tf` and
//! `/scene` as Foxglove's own typed messages, the plot channels as small structs the SDK
//! encodes as protobuf (`#[derive(foxglove::Encode)]`, schemas embedded), and the scenario with
//! its seed as metadata. Log time is simulation time.
//!
//! One [`McapLog`] owns one SDK [`Context`]: its channels go to an MCAP file, to a live
//! WebSocket server for the Foxglove app ([`crate::live`]), or to both, message for message.
//!
//! Why protobuf for the plot channels too: they are most of a log's messages (six a robot a
//! sample), so JSON there would keep most of the cost the SDK removes from `/tf` and `/scene`
//! (BENCHMARKS.md, "Logs"); the Plot panel reads protobuf fields by the same paths.

use crate::error::SimError;
use crate::live::{Live, LiveOptions};
use crate::metrics::Summary;
use crate::scenario::Scenario;
use crate::sim::{Frame, Run, Sample};
use foxglove::messages::{
    ArrowPrimitive, Color, CubePrimitive, Duration, FrameTransform, FrameTransforms, LinePrimitive,
    Point3, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, TextPrimitive, Timestamp,
    Vector3, line_primitive,
};
use foxglove::{
    ChannelBuilder, Context, Encode, McapWriter, McapWriterHandle, PartialMetadata, RawChannel,
    SinkId,
};
use lf_core::Trajectory;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::marker::PhantomData;
use std::sync::{Arc, OnceLock};

/// A planar pose `[x, y, θ]` (m, m, rad), schema `pose2d.Pose2D`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct Pose2D {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad.
    pub theta: f64,
}

/// A body twist (m/s, m/s, rad/s), schema `twist2d.Twist2D`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct Twist2D {
    /// v_x, m/s.
    pub vx: f64,
    /// v_y, m/s.
    pub vy: f64,
    /// ω, rad/s.
    pub omega: f64,
}

/// `η` or `η*` (m, rad, rad).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct Eta {
    /// d, m.
    pub d: f64,
    /// α, rad.
    pub alpha: f64,
    /// θ_F, rad.
    pub theta_f: f64,
}

/// `e = η − η*` (m, rad, rad).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct EtaError {
    /// e_d, m.
    pub e_d: f64,
    /// e_α, rad.
    pub e_alpha: f64,
    /// e_θ, rad.
    pub e_theta: f64,
}

/// A follower's relative state, its reference and the error, schema
/// `followerformation.FollowerFormation` (`/{name}/formation`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct FollowerFormation {
    /// η from the measured poses.
    pub eta: Eta,
    /// η*.
    pub eta_ref: Eta,
    /// e, measured (what the law used).
    pub error: EtaError,
    /// e from the true poses (`metrics::true_error`).
    pub error_true: EtaError,
}

fn eta_error(e: &lf_core::Relative<f64>) -> EtaError {
    EtaError {
        e_d: e.distance,
        e_alpha: e.alpha,
        e_theta: e.theta_f,
    }
}

/// Wheel speeds (rad/s) and whether the limit scaled the twist, schema `wheels.Wheels`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct Wheels {
    /// ω₁ … ω₄, rad/s, eq. (14).
    pub speeds: [f64; 4],
    /// True when the twist was scaled down.
    pub saturated: bool,
}

/// One follower's edge in a sample, an entry of `/formation/edges`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct FormationEdge {
    /// The follower's name.
    pub robot: String,
    /// Its parent's name.
    pub follows: String,
    /// `e = η − η*` of its edge, measured poses.
    pub error: EtaError,
    /// The same from the true poses.
    pub error_true: EtaError,
    /// Its command held over `[t_k, t_{k+1})`.
    pub command: Twist2D,
    /// Its wheel speeds, rad/s.
    pub wheels: [f64; 4],
    /// Whether the wheel limit scaled its twist.
    pub saturated: bool,
}

/// Every follower's edge in one message, schema `formationedges.FormationEdges`: the Plot
/// panels pick one robot with a filter on a global variable,
/// `/formation/edges.edges[:]{robot==$robot}`, so one layout serves any formation.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct FormationEdges {
    /// In robot index order.
    pub edges: Vec<FormationEdge>,
}

/// The whole formation in a sample, schema `formationsummary.FormationSummary`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, Encode)]
pub struct FormationSummary {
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

/// Schema names as the SDK derives them (`lowercase.Name`).
const POSE2D: &str = "pose2d.Pose2D";
const TWIST2D: &str = "twist2d.Twist2D";
const WHEELS: &str = "wheels.Wheels";
const FOLLOWER_FORMATION: &str = "followerformation.FollowerFormation";

/// The channels of a two-robot log: topic and schema name. A formation logs the same per
/// robot, `/{name}/…` (see [`robot_channels`]). Every channel is protobuf.
pub const CHANNELS: [(&str, &str); 15] = [
    ("/tf", "foxglove.FrameTransforms"),
    ("/scene", "foxglove.SceneUpdate"),
    ("/formation/edges", "formationedges.FormationEdges"),
    ("/formation/summary", "formationsummary.FormationSummary"),
    ("/leader/command", TWIST2D),
    ("/leader/wheels", WHEELS),
    ("/leader/true", POSE2D),
    ("/leader/measured", POSE2D),
    ("/leader/target", POSE2D),
    ("/follower/command", TWIST2D),
    ("/follower/wheels", WHEELS),
    ("/follower/true", POSE2D),
    ("/follower/measured", POSE2D),
    ("/follower/formation", FOLLOWER_FORMATION),
    ("/follower/desired", POSE2D),
];

/// Robots whose own plot channels a log carries (in index order): a 1,000-robot log with all
/// 6,000 of them would be mostly plot channels nobody opens. Every robot is on `/tf`, `/scene`
/// and `/formation/edges` whatever the size.
pub const PLOT_CHANNEL_ROBOTS: usize = 100;

/// The plot channels of one robot: `/{name}/command`, `wheels`, `true`, `measured`, and
/// `target` for the leader or `formation` and `desired` for a follower.
pub fn robot_channels(name: &str, leader: bool) -> Vec<(String, &'static str)> {
    let mut c = vec![
        (format!("/{name}/command"), TWIST2D),
        (format!("/{name}/wheels"), WHEELS),
        (format!("/{name}/true"), POSE2D),
        (format!("/{name}/measured"), POSE2D),
    ];
    if leader {
        c.push((format!("/{name}/target"), POSE2D));
    } else {
        c.push((format!("/{name}/formation"), FOLLOWER_FORMATION));
        c.push((format!("/{name}/desired"), POSE2D));
    }
    c
}

const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}
const LEADER_COLOR: Color = rgba(0.85, 0.12, 0.12, 1.0);
const FOLLOWER_COLOR: Color = rgba(0.12, 0.32, 0.9, 1.0);
const PATH_COLOR: Color = rgba(0.5, 0.5, 0.5, 0.8);
const BODY_HEIGHT: f64 = 0.08;

fn out(e: impl std::fmt::Display) -> SimError {
    SimError::Output(format!("MCAP: {e}"))
}

/// Simulation seconds as whole nanoseconds (MCAP log time).
pub fn nanos(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

/// A `foxglove.Timestamp` of simulation time `t ≥ 0`.
fn timestamp(t: f64) -> Timestamp {
    let ns = nanos(t);
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new_checked(sec, (ns % 1_000_000_000) as u32).unwrap_or(Timestamp::MAX)
}

fn pose2d(p: &lf_core::Pose<f64>) -> Pose2D {
    Pose2D {
        x: p.x,
        y: p.y,
        theta: p.theta,
    }
}

fn twist(u: &lf_core::Twist<f64>) -> Twist2D {
    Twist2D {
        vx: u.vx,
        vy: u.vy,
        omega: u.omega,
    }
}

fn eta(r: &lf_core::Relative<f64>) -> Eta {
    Eta {
        d: r.distance,
        alpha: r.alpha,
        theta_f: r.theta_f,
    }
}

/// A rotation by `theta` about +z.
fn yaw(theta: f64) -> Quaternion {
    let (s, c) = (theta * 0.5).sin_cos();
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: s,
        w: c,
    }
}

/// A planar pose at height `z`.
fn planar(x: f64, y: f64, z: f64, theta: f64) -> Option<Pose> {
    Some(Pose {
        position: Some(Vector3 { x, y, z }),
        orientation: Some(yaw(theta)),
    })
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

fn entity(t: f64, frame_id: &str, id: &str, frame_locked: bool) -> SceneEntity {
    SceneEntity {
        timestamp: Some(timestamp(t)),
        frame_id: frame_id.into(),
        id: id.into(),
        // Zero: shown until replaced.
        lifetime: Some(Duration::default()),
        frame_locked,
        ..SceneEntity::default()
    }
}

/// The robot drawn as a box of its wheel footprint, `2(L + r)` by `2(l + r)`, with a heading
/// arrow and a label, locked to its frame.
fn body(scenario: &Scenario, frame: &str, color: Color) -> SceneEntity {
    let [length, width] = scenario.footprint();
    let mut e = entity(0.0, frame, &format!("{frame}_body"), true);
    e.cubes.push(CubePrimitive {
        pose: planar(0.0, 0.0, BODY_HEIGHT / 2.0, 0.0),
        size: Some(Vector3 {
            x: length,
            y: width,
            z: BODY_HEIGHT,
        }),
        color: Some(Color { a: 0.6, ..color }),
    });
    e.arrows.push(ArrowPrimitive {
        pose: planar(0.0, 0.0, BODY_HEIGHT + 0.01, 0.0),
        shaft_length: 0.6 * length,
        shaft_diameter: 0.015,
        head_length: 0.05,
        head_diameter: 0.04,
        color: Some(color),
    });
    e.texts.push(TextPrimitive {
        pose: planar(0.0, 0.0, BODY_HEIGHT + 0.08, 0.0),
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color: Some(color),
        text: frame.into(),
    });
    e
}

fn line(
    kind: line_primitive::Type,
    points: Vec<Point3>,
    color: Color,
    thickness: f64,
) -> LinePrimitive {
    LinePrimitive {
        r#type: kind as i32,
        pose: planar(0.0, 0.0, 0.0, 0.0),
        thickness,
        scale_invariant: false,
        points,
        color: Some(color),
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

fn point(p: &lf_core::Pose<f64>) -> Point3 {
    Point3 {
        x: p.x,
        y: p.y,
        z: 0.005,
    }
}

/// Sets a transform of `/tf` to the planar pose `p` at `t`.
fn set_transform(tf: &mut FrameTransform, t: f64, p: &lf_core::Pose<f64>) {
    tf.timestamp = Some(timestamp(t));
    tf.translation = Some(Vector3 {
        x: p.x,
        y: p.y,
        z: 0.0,
    });
    tf.rotation = Some(yaw(p.theta));
}

fn transform_named(child: String) -> FrameTransform {
    FrameTransform {
        parent_frame_id: "world".into(),
        child_frame_id: child,
        ..FrameTransform::default()
    }
}

/// One robot's plot channels.
struct RobotChannels {
    command: Typed<Twist2D>,
    wheels: Typed<Wheels>,
    truth: Typed<Pose2D>,
    measured: Typed<Pose2D>,
    /// `target` for the leader.
    target: Option<Typed<Pose2D>>,
    /// `formation` and `desired` for a follower.
    follower: Option<(Typed<FollowerFormation>, Typed<Pose2D>)>,
}

/// The file the MCAP sink writes into, remembering the first error it returned: the SDK's
/// sinks log a failed write as a warning and go on, so the log asks this after every frame
/// and reports the file's error itself (a full disk: exit 1 with the file's name).
struct Checked<W> {
    inner: W,
    failed: Arc<OnceLock<String>>,
}

impl<W> Checked<W> {
    fn check<T>(&self, r: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &r {
            let _ = self.failed.set(e.to_string());
        }
        r
    }
}

impl<W: Write> Write for Checked<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let r = self.inner.write(buf);
        self.check(r)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        let r = self.inner.flush();
        self.check(r)
    }
}

impl<W: Seek> Seek for Checked<W> {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        let r = self.inner.seek(pos);
        self.check(r)
    }
}

/// The log of a run being written one frame at a time, to an MCAP file (streamed, so that a
/// long run needs no memory for its messages), to a live view, or to both.
pub struct McapLog<W: Write + Seek + Send + 'static> {
    // The handle is declared before the context: it must close (and so unregister) first.
    mcap: Option<McapWriterHandle<Checked<W>>>,
    failed: Arc<OnceLock<String>>,
    live: Option<Live>,
    _context: Arc<Context>,
    tf: Typed<FrameTransforms>,
    scene: Typed<SceneUpdate>,
    edges: Typed<FormationEdges>,
    formation: Typed<FormationSummary>,
    /// The encoding buffer, reused by every message.
    buf: Vec<u8>,
    robots: Vec<RobotChannels>,
    closest: crate::closest::Closest,
    edge_defs: Vec<lf_core::Edge<f64>>,
    names: Vec<String>,
    parents: Vec<usize>,
    /// `/tf` of the last frame: the frame ids are made once, the poses replaced each frame.
    transforms: FrameTransforms,
    /// `/formation/edges` of the last frame, likewise.
    edge_msgs: FormationEdges,
    /// The scene at `t = 0` (reference path and bodies), sent again to every live client
    /// that subscribes to `/scene` after the start.
    static_scene: SceneUpdate,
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

/// A channel of `T` (one of the SDK's messages or a derived one) with the SDK's schema and
/// encoding, which encodes into the log's buffer. The SDK's own `Channel<T>` encodes each
/// message into a fresh 256 KiB `SmallVec` that checks its capacity byte by byte: 14 % of
/// the writer's instructions for experiment 1 (callgrind), gone with a reused `Vec`.
struct Typed<T> {
    raw: Arc<RawChannel>,
    _message: PhantomData<fn(&T)>,
}

impl<T: Encode> Typed<T> {
    fn new(ctx: &Arc<Context>, topic: &str) -> Self {
        Self {
            raw: ChannelBuilder::new(topic)
                .context(ctx)
                .build::<T>()
                .into_inner(),
            _message: PhantomData,
        }
    }

    /// Logs `message` at `ns` to every sink.
    fn log(&self, buf: &mut Vec<u8>, message: &T, ns: u64) {
        self.log_to(buf, message, ns, None);
    }

    /// Logs `message` at `ns` to every sink, or to `sink` only.
    fn log_to(&self, buf: &mut Vec<u8>, message: &T, ns: u64, sink: Option<SinkId>) {
        if !self.raw.has_sinks() {
            return;
        }
        buf.clear();
        // A Vec grows as needed: encoding into it cannot run out of room.
        if message.encode(buf).is_ok() {
            self.raw
                .log_with_meta_to_sink(buf, PartialMetadata::with_log_time(ns), sink);
        }
    }
}

fn channel<T: Encode>(ctx: &Arc<Context>, topic: &str) -> Typed<T> {
    Typed::new(ctx, topic)
}

impl<W: Write + Seek + Send + 'static> McapLog<W> {
    /// Starts an MCAP log of a run of `scenario` with noise `seed`: the scenario as metadata,
    /// and the static scene at `t = 0`.
    pub fn create(sink: W, scenario: &Scenario, seed: u64) -> Result<Self, SimError> {
        Self::new(Some(sink), None, scenario, seed)
    }

    /// Starts a log into an MCAP file (`mcap`), a live WebSocket server (`live`; it waits for
    /// a client first if told to), or both. With neither, frames are only counted.
    pub fn new(
        mcap: Option<W>,
        live: Option<&LiveOptions>,
        scenario: &Scenario,
        seed: u64,
    ) -> Result<Self, SimError> {
        let ctx = Context::new();
        let failed = Arc::new(OnceLock::new());
        let channels = 4 + 6 * scenario.robots().min(PLOT_CHANNEL_ROBOTS);
        let mcap = match mcap {
            Some(sink) => {
                let options = mcap::WriteOptions::new()
                    // zstd level 1 on the calling thread: the default level and worker
                    // threads cost more than the encoding itself (BENCHMARKS.md).
                    .compression(Some(mcap::Compression::Zstd))
                    .chunk_size(Some(chunk_size(channels)))
                    .compression_threads(0)
                    .compression_level(1);
                let handle = McapWriter::with_options(options)
                    .context(&ctx)
                    .create(Checked {
                        inner: sink,
                        failed: Arc::clone(&failed),
                    })
                    .map_err(out)?;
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
                    (
                        "writer".to_string(),
                        concat!("lf-sim ", env!("CARGO_PKG_VERSION")).to_string(),
                    ),
                ]);
                handle.write_metadata("scenario", meta).map_err(out)?;
                Some(handle)
            }
            None => None,
        };
        let tf = channel(&ctx, "/tf");
        let scene = channel(&ctx, "/scene");
        let edges = channel(&ctx, "/formation/edges");
        let formation = channel(&ctx, "/formation/summary");
        let robots = scenario
            .names
            .iter()
            .enumerate()
            .take(PLOT_CHANNEL_ROBOTS)
            .map(|(i, name)| RobotChannels {
                command: channel(&ctx, &format!("/{name}/command")),
                wheels: channel(&ctx, &format!("/{name}/wheels")),
                truth: channel(&ctx, &format!("/{name}/true")),
                measured: channel(&ctx, &format!("/{name}/measured")),
                target: (i == 0).then(|| channel(&ctx, &format!("/{name}/target"))),
                follower: (i > 0).then(|| {
                    (
                        channel(&ctx, &format!("/{name}/formation")),
                        channel(&ctx, &format!("/{name}/desired")),
                    )
                }),
            })
            .collect();
        let parents: Vec<usize> = scenario.edges.iter().map(|e| e.parent()).collect();
        let name = |i: usize| scenario.names.get(i).cloned().unwrap_or_default();
        let mut transforms: Vec<FrameTransform> = scenario
            .names
            .iter()
            .cloned()
            .map(transform_named)
            .collect();
        transforms.push(transform_named("leader_reference".into()));
        transforms.extend(
            scenario
                .names
                .iter()
                .skip(1)
                .map(|n| transform_named(format!("{n}_desired"))),
        );
        let edge_msgs = FormationEdges {
            edges: parents
                .iter()
                .enumerate()
                .map(|(i, &p)| FormationEdge {
                    robot: name(i + 1),
                    follows: name(p),
                    ..FormationEdge::default()
                })
                .collect(),
        };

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
        let mut path = entity(0.0, "world", "leader_reference_path", false);
        path.lines.push(line(
            line_primitive::Type::LineStrip,
            path_points,
            PATH_COLOR,
            0.006,
        ));
        let mut entities = vec![path];
        entities.extend(
            scenario
                .names
                .iter()
                .enumerate()
                .map(|(i, name)| body(scenario, name, color_of(i))),
        );
        let static_scene = SceneUpdate {
            deletions: Vec::new(),
            entities,
        };
        let mut buf = Vec::with_capacity(1 << 16);
        scene.log(&mut buf, &static_scene, 0);
        let live = match live {
            Some(options) => Some(Live::start(&ctx, options, scenario)?),
            None => None,
        };
        let log = Self {
            mcap,
            failed,
            live,
            _context: ctx,
            tf,
            scene,
            edges,
            formation,
            buf,
            robots,
            closest: crate::closest::Closest::default(),
            edge_defs: scenario.edges.clone(),
            names: scenario.names.clone(),
            parents,
            transforms: FrameTransforms { transforms },
            edge_msgs,
            static_scene,
            previous: Vec::new(),
            count: 0,
            scene_stride: scene_stride(scenario.period_secs, scenario.robots()),
            flush_stride: flush_stride(scenario.period_secs),
        };
        log.check()?;
        Ok(log)
    }

    /// The live server, if the log has one.
    pub fn live(&self) -> Option<&Live> {
        self.live.as_ref()
    }

    fn check(&self) -> Result<(), SimError> {
        match self.failed.get() {
            Some(e) => Err(out(e)),
            None => Ok(()),
        }
    }

    /// Writes one frame on every channel (the caller paces a live view, [`Live::pace`]).
    pub fn write(&mut self, frame: &Frame<'_>) -> Result<(), SimError> {
        let t = frame.t;
        if let Some(live) = &self.live {
            for sink in live.new_scene_subscribers() {
                self.scene
                    .log_to(&mut self.buf, &self.static_scene, nanos(t), Some(sink));
            }
        }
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
        // The robots, the leader's reference, then every follower's desired pose.
        let poses = frame
            .truth
            .iter()
            .chain(std::iter::once(&frame.target))
            .chain(&desired);
        for (tf, pose) in self.transforms.transforms.iter_mut().zip(poses) {
            set_transform(tf, t, pose);
        }
        self.tf.log(&mut self.buf, &self.transforms, nanos(t));
        // The scene at most every [`scene_stride`] frames: at 1 ms it would be 20 times the
        // data for nothing a viewer can see.
        if self.count.is_multiple_of(self.scene_stride) {
            self.write_scene(frame, &desired);
        }
        self.count += 1;
        let truths: Vec<lf_core::Relative<f64>> =
            crate::metrics::true_errors(&self.edge_defs, frame).collect();
        self.write_formation(frame, &truths);
        let ns = nanos(t);
        for (i, ch) in self.robots.iter().enumerate() {
            let (Some(pose), Some(measured), Some(u)) = (
                frame.truth.get(i),
                frame.measured.get(i),
                frame.commands.get(i),
            ) else {
                break;
            };
            ch.command.log(&mut self.buf, &twist(&u.twist), ns);
            ch.wheels.log(
                &mut self.buf,
                &Wheels {
                    speeds: u.wheels,
                    saturated: u.acted,
                },
                ns,
            );
            ch.truth.log(&mut self.buf, &pose2d(pose), ns);
            ch.measured.log(&mut self.buf, &pose2d(measured), ns);
            if let Some(target) = &ch.target {
                target.log(&mut self.buf, &pose2d(&frame.target), ns);
            }
            if let (Some((formation, desired_ch)), Some(edge)) = (
                &ch.follower,
                i.checked_sub(1).and_then(|e| frame.edges.get(e)),
            ) {
                let truth = truths.get(i - 1).copied().unwrap_or_default();
                formation.log(
                    &mut self.buf,
                    &FollowerFormation {
                        eta: eta(&edge.relative),
                        eta_ref: eta(&edge.reference.eta),
                        error: eta_error(&edge.error),
                        error_true: eta_error(&truth),
                    },
                    ns,
                );
                let d = desired.get(i - 1).copied().unwrap_or_default();
                desired_ch.log(&mut self.buf, &pose2d(&d), ns);
            }
        }
        if let Some(live) = &self.live {
            live.broadcast_time(ns);
        }
        if self.count.is_multiple_of(self.flush_stride)
            && let Some(mcap) = &self.mcap
        {
            mcap.flush().map_err(out)?;
        }
        self.check()
    }

    fn write_formation(&mut self, frame: &Frame<'_>, truths: &[lf_core::Relative<f64>]) {
        let ns = nanos(frame.t);
        let mut worst = (0.0_f64, 0.0_f64, 0.0_f64, 0_usize);
        for (i, ((msg, edge), u)) in self
            .edge_msgs
            .edges
            .iter_mut()
            .zip(frame.edges)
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
            msg.error = eta_error(&e);
            msg.error_true = eta_error(&truths.get(i).copied().unwrap_or_default());
            msg.command = twist(&u.twist);
            msg.wheels = u.wheels;
            msg.saturated = u.acted;
        }
        self.edges.log(&mut self.buf, &self.edge_msgs, ns);
        let name = |i: usize| self.names.get(i).cloned().unwrap_or_default();
        let (closest_m, a, b) = self
            .closest
            .closest(frame.truth)
            .unwrap_or((f64::NAN, 0, 0));
        self.formation.log(
            &mut self.buf,
            &FormationSummary {
                worst_e_d: worst.0,
                worst_e_alpha: worst.1,
                worst_e_theta: worst.2,
                worst_robot: name(worst.3),
                closest_m,
                closest: [name(a), name(b)],
            },
            ns,
        );
    }

    fn write_scene(&mut self, frame: &Frame<'_>, desired: &[lf_core::Pose<f64>]) {
        let t = frame.t;
        let mut entities = Vec::with_capacity(2 * frame.robots() + 1);
        for (name, d) in self.names.iter().skip(1).zip(desired) {
            let mut target = entity(t, "world", &format!("{name}_desired"), false);
            target.spheres.push(SpherePrimitive {
                pose: planar(d.x, d.y, 0.02, d.theta),
                size: Some(Vector3 {
                    x: 0.04,
                    y: 0.04,
                    z: 0.04,
                }),
                color: Some(Color {
                    a: 0.5,
                    ..FOLLOWER_COLOR
                }),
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
            let mut seg = entity(t, "world", &id, false);
            seg.lines.push(line(
                line_primitive::Type::LineList,
                vec![point(a), point(b)],
                color_of(i),
                0.004,
            ));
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
            let mut edges = entity(t, "world", "formation_edges", false);
            edges.lines.push(line(
                line_primitive::Type::LineList,
                points,
                PATH_COLOR,
                0.003,
            ));
            entities.push(edges);
        }
        self.scene.log(
            &mut self.buf,
            &SceneUpdate {
                deletions: Vec::new(),
                entities,
            },
            nanos(t),
        );
        self.previous.clear();
        self.previous.extend_from_slice(frame.truth);
    }

    /// Writes the run's summary (with why it stopped, if it did) as metadata and finishes the
    /// file: summary section and footer, so that readers see a complete log. Returns the
    /// MCAP's sink, if the log had one. A live server stays up until the [`Live`] it returns
    /// is stopped or dropped.
    pub fn finish(self, summary: &Summary) -> Result<(Option<W>, Option<Live>), SimError> {
        let Self {
            mcap, failed, live, ..
        } = self;
        let sink = match mcap {
            Some(handle) => {
                let meta = BTreeMap::from([("json".to_string(), summary.to_json().to_string())]);
                handle.write_metadata("summary", meta).map_err(out)?;
                let written = handle.close().map_err(out)?;
                if let Some(e) = failed.get() {
                    return Err(out(e));
                }
                Some(written.inner)
            }
            None => None,
        };
        Ok((sink, live))
    }
}

/// Writes a finished run as MCAP into `sink`, finishes the file and returns the sink.
pub fn write_mcap<W: Write + Seek + Send + 'static>(sink: W, run: &Run) -> Result<W, SimError> {
    let mut log = McapLog::create(sink, &run.scenario, run.seed)?;
    for frame in run.frames() {
        log.write(&frame)?;
    }
    let (sink, _) = log.finish(&Summary::of(run))?;
    sink.ok_or_else(|| out("no sink"))
}

/// Messages in the log of `samples` samples of `robots` robots at `period_secs`: `/tf`,
/// `/formation/edges`, `/formation/summary` and each robot's plot channel once a sample,
/// `/scene` every [`scene_stride`] samples plus the static scene at `t = 0`.
pub fn expected_message_count(samples: usize, period_secs: f64, robots: usize) -> usize {
    let plotted = robots.min(PLOT_CHANNEL_ROBOTS);
    let plot_channels = 6 * plotted - usize::from(plotted > 0);
    samples * (3 + plot_channels) + samples.div_ceil(scene_stride(period_secs, robots)) + 1
}
