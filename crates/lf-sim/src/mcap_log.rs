//! The MCAP log: Foxglove-typed `/tf` and `/scene` channels, plain JSON channels for the
//! Plot panel, and the scenario with its seed as metadata. Log time is simulation time.

use crate::error::SimError;
use crate::foxglove::{
    ArrowPrimitive, Color, CubePrimitive, FrameTransform, FrameTransforms, LinePrimitive, Pose,
    SceneEntity, SceneUpdate, SpherePrimitive, TextPrimitive, Time, Vector3, nanos, schema_bytes,
};
use crate::metrics::Summary;
use crate::scenario::Scenario;
use crate::sim::{Run, Sample};
use lf_core::Trajectory;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::{Seek, Write};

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
    /// e.
    pub error: ErrorMsg,
}

/// Wheel speeds (rad/s) and whether the limit scaled the twist, schema `lf.Wheels`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct WheelsMsg {
    /// ω₁ … ω₄, rad/s, eq. (14).
    pub speeds: [f64; 4],
    /// True when the twist was scaled down.
    pub saturated: bool,
}

/// Channels: topic, schema name, and whether the schema is Foxglove's.
pub const CHANNELS: [(&str, &str); 13] = [
    ("/tf", "foxglove.FrameTransforms"),
    ("/scene", "foxglove.SceneUpdate"),
    ("/formation", "lf.Formation"),
    ("/leader/command", "lf.Twist"),
    ("/follower/command", "lf.Twist"),
    ("/leader/wheels", "lf.Wheels"),
    ("/follower/wheels", "lf.Wheels"),
    ("/leader/true", "lf.Pose2D"),
    ("/follower/true", "lf.Pose2D"),
    ("/leader/measured", "lf.Pose2D"),
    ("/follower/measured", "lf.Pose2D"),
    ("/leader/target", "lf.Pose2D"),
    ("/follower/desired", "lf.Pose2D"),
];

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

/// Where the formation wants the follower: `p_L − d* [cos φ*, sin φ*]`, `φ* = θ_F* − α*`,
/// heading `θ_F*`, from the true leader position.
pub fn desired_follower(s: &Sample) -> lf_core::Pose<f64> {
    let phi = s.eta_ref.theta_f - s.eta_ref.alpha;
    let d = s.eta_ref.distance;
    lf_core::Pose::new(
        s.leader.x - d * phi.cos(),
        s.leader.y - d * phi.sin(),
        s.eta_ref.theta_f,
    )
}

struct Log<W: Write + Seek> {
    writer: mcap::Writer<W>,
    ids: BTreeMap<&'static str, u16>,
    sequence: u32,
}

impl<W: Write + Seek> Log<W> {
    fn put<T: Serialize>(&mut self, topic: &str, t: f64, message: &T) -> Result<(), SimError> {
        let channel_id = *self
            .ids
            .get(topic)
            .ok_or_else(|| out(format!("no channel {topic}")))?;
        let data = serde_json::to_vec(message).map_err(out)?;
        self.sequence += 1;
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

/// An MCAP log being written one sample at a time, so that a long run streams to disk.
pub struct McapLog<W: Write + Seek> {
    log: Log<W>,
    /// The sample of the last scene update, where the next trail segments start.
    previous: Option<Sample>,
    /// Samples written so far.
    count: usize,
    /// Samples between scene updates, [`scene_stride`].
    scene_stride: usize,
}

/// Samples between `/scene` updates for a control period: the scene is updated at most every
/// 50 ms of simulated time, so every sample at the paper's 117 ms.
pub fn scene_stride(period_secs: f64) -> usize {
    ((0.05 / period_secs).ceil() as usize).max(1)
}

impl<W: Write + Seek> McapLog<W> {
    /// Starts a log of a run of `scenario` with noise `seed`: schemas, channels, the scenario
    /// as metadata, and the static scene at `t = 0`.
    pub fn create(sink: W, scenario: &Scenario, seed: u64) -> Result<Self, SimError> {
        let writer = mcap::WriteOptions::new()
            // zstd level 1 on the calling thread: 5x smaller than raw JSON at about the cost
            // of serializing it; the default level and worker threads cost half again as much.
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .compression_level(1)
            .library(concat!("lf-sim ", env!("CARGO_PKG_VERSION")))
            .create(sink)
            .map_err(out)?;
        let mut log = Log {
            writer,
            ids: BTreeMap::new(),
            sequence: 0,
        };
        for (topic, schema) in CHANNELS {
            let schema_id = log
                .writer
                .add_schema(schema, "jsonschema", &schema_for(schema))
                .map_err(out)?;
            let id = log
                .writer
                .add_channel(schema_id, topic, "json", &BTreeMap::new())
                .map_err(out)?;
            log.ids.insert(topic, id);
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

        // Static scene at t = 0: the leader's reference path and both bodies.
        let path_points = (0..=(scenario.duration_secs * 10.0).ceil() as usize)
            .map(|i| {
                point(
                    &scenario
                        .path
                        .sample((i as f64 * 0.1).min(scenario.duration_secs))
                        .pose,
                )
            })
            .collect();
        let mut path = SceneEntity::new(0.0, "world", "leader_reference_path", false);
        path.lines.push(line(0, path_points, PATH_COLOR, 0.006));
        let statics = SceneUpdate {
            deletions: Vec::new(),
            entities: vec![
                path,
                body(scenario, "leader", LEADER_COLOR),
                body(scenario, "follower", FOLLOWER_COLOR),
            ],
        };
        log.put("/scene", 0.0, &statics)?;
        Ok(Self {
            log,
            previous: None,
            count: 0,
            scene_stride: scene_stride(scenario.period_secs),
        })
    }

    /// Writes one sample on every channel.
    pub fn write(&mut self, sample: &Sample) -> Result<(), SimError> {
        let log = &mut self.log;
        let t = sample.t;
        let desired = desired_follower(sample);
        log.put(
            "/tf",
            t,
            &FrameTransforms {
                transforms: vec![
                    transform(t, "leader", &sample.leader),
                    transform(t, "follower", &sample.follower),
                    transform(t, "leader_reference", &sample.leader_target),
                    transform(t, "follower_desired", &desired),
                ],
            },
        )?;
        // The scene at most every 50 ms of simulated time (every sample at the paper's
        // 117 ms): at 1 ms it would be 20 times the data for nothing a viewer can see.
        if self.count.is_multiple_of(self.scene_stride) {
            let mut entities = Vec::with_capacity(3);
            let mut target = SceneEntity::new(t, "world", "follower_desired", false);
            target.spheres.push(SpherePrimitive {
                pose: Pose::planar(desired.x, desired.y, 0.02, desired.theta),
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
            if let Some(p) = &self.previous {
                // Trails grow by one segment per scene update (unique ids, kept forever), so the log
                // stays linear in the run's length.
                for (name, a, b, color) in [
                    ("leader", p.leader, sample.leader, LEADER_COLOR),
                    ("follower", p.follower, sample.follower, FOLLOWER_COLOR),
                ] {
                    let id = format!("{name}_trail_{:06}", (t * 1e3).round());
                    let mut seg = SceneEntity::new(t, "world", &id, false);
                    seg.lines
                        .push(line(2, vec![point(&a), point(&b)], color, 0.004));
                    entities.push(seg);
                }
            }
            log.put(
                "/scene",
                t,
                &SceneUpdate {
                    deletions: Vec::new(),
                    entities,
                },
            )?;
            self.previous = Some(*sample);
        }
        self.count += 1;
        let error = ErrorMsg {
            e_d: sample.error.distance,
            e_alpha: sample.error.alpha,
            e_theta: sample.error.theta_f,
        };
        log.put(
            "/formation",
            t,
            &FormationMsg {
                eta: eta(&sample.eta),
                eta_ref: eta(&sample.eta_ref),
                error,
            },
        )?;
        log.put("/leader/command", t, &twist(&sample.u_leader))?;
        log.put("/follower/command", t, &twist(&sample.u_follower))?;
        log.put(
            "/leader/wheels",
            t,
            &WheelsMsg {
                speeds: sample.wheels_leader,
                saturated: sample.saturated_leader,
            },
        )?;
        log.put(
            "/follower/wheels",
            t,
            &WheelsMsg {
                speeds: sample.wheels_follower,
                saturated: sample.saturated_follower,
            },
        )?;
        log.put("/leader/true", t, &pose2d(&sample.leader))?;
        log.put("/follower/true", t, &pose2d(&sample.follower))?;
        log.put("/leader/measured", t, &pose2d(&sample.measured_leader))?;
        log.put("/follower/measured", t, &pose2d(&sample.measured_follower))?;
        log.put("/leader/target", t, &pose2d(&sample.leader_target))?;
        log.put("/follower/desired", t, &pose2d(&desired))?;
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
    for sample in &run.samples {
        log.write(sample)?;
    }
    log.finish(&Summary::of(run))
}

/// Messages in the log of `samples` samples at `period_secs`: one per channel and sample, but
/// `/scene` only every [`scene_stride`] samples, plus the static scene at `t = 0`.
pub fn expected_message_count(samples: usize, period_secs: f64) -> usize {
    samples * (CHANNELS.len() - 1) + samples.div_ceil(scene_stride(period_secs)) + 1
}
