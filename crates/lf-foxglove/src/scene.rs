//! The 3D panel's picture of a run: every robot's body on `/tf`, the leader's reference path,
//! trails, desired poses and the tree's edges on `/scene`, as the SDK's typed messages.

use crate::messages::timestamp;
use foxglove::messages::{
    ArrowPrimitive, Color, CubePrimitive, Duration, FrameTransform, FrameTransforms, LinePrimitive,
    Point3, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, TextPrimitive, Vector3,
    line_primitive,
};
use lf_core::Trajectory;
use lf_sim::Scenario;

const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}
const LEADER_COLOR: Color = rgba(0.85, 0.12, 0.12, 1.0);
const FOLLOWER_COLOR: Color = rgba(0.12, 0.32, 0.9, 1.0);
const PATH_COLOR: Color = rgba(0.5, 0.5, 0.5, 0.8);
const SAFETY_COLOR: Color = rgba(1.0, 0.55, 0.0, 0.95);
const BODY_HEIGHT: f64 = 0.08;

/// The leader red, every follower blue.
pub(crate) fn color_of(i: usize) -> Color {
    if i == 0 { LEADER_COLOR } else { FOLLOWER_COLOR }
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
pub(crate) fn set_transform(tf: &mut FrameTransform, t: f64, p: &lf_core::Pose<f64>) {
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

/// `/tf`'s transforms, named once: every robot, the leader's reference, then every follower's
/// desired pose (`{name}_desired`); their poses are set per frame ([`set_transform`]).
pub(crate) fn transforms(scenario: &Scenario) -> FrameTransforms {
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
    FrameTransforms { transforms }
}

/// The scene at `t = 0`: the leader's reference path, a point every 0.1 s of the reference and
/// at most 10,000 points (a longer run spreads them out), and every robot's body.
pub(crate) fn static_scene(scenario: &Scenario) -> SceneUpdate {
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
    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}

/// The safety filter's active constraints at `t` as orange lines between the robots they bind
/// (true poses), one entity replaced each update: empty when none is active.
pub(crate) fn safety_lines(
    t: f64,
    constraints: &[lf_sim::Constraint],
    truth: &[lf_core::Pose<f64>],
) -> SceneEntity {
    let mut points = Vec::with_capacity(2 * constraints.len());
    for c in constraints {
        if let (Some(a), Some(b)) = (truth.get(c.robot as usize), truth.get(c.neighbour as usize)) {
            points.push(point(a));
            points.push(point(b));
        }
    }
    let mut e = entity(t, "world", "safety_constraints", false);
    if !points.is_empty() {
        e.lines.push(line(
            line_primitive::Type::LineList,
            points,
            SAFETY_COLOR,
            0.008,
        ));
    }
    e
}

/// A scene update at `t`: each follower's desired pose as a sphere, a trail segment per robot
/// from its pose at the last update (`previous`) to `truth`, and, for more than two robots, a
/// line from every follower to its parent.
pub(crate) fn update(
    t: f64,
    names: &[String],
    parents: &[usize],
    previous: &[lf_core::Pose<f64>],
    truth: &[lf_core::Pose<f64>],
    desired: &[lf_core::Pose<f64>],
) -> SceneUpdate {
    let mut entities = Vec::with_capacity(2 * truth.len() + 1);
    for (name, d) in names.iter().skip(1).zip(desired) {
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
    // Trails grow by one segment per robot and scene update (unique ids, kept forever), so the
    // log stays linear in the run's length.
    for (i, ((name, a), b)) in names.iter().zip(previous).zip(truth).enumerate() {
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
    if truth.len() > 2 {
        let mut points = Vec::with_capacity(2 * parents.len());
        for (child, &parent) in truth.iter().skip(1).zip(parents) {
            if let Some(p) = truth.get(parent) {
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
    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}
