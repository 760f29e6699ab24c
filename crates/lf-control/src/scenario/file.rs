//! The scenario file format (TOML through serde, unknown fields refused), the built-in
//! scenarios by name, and keyed overrides of single fields. The format is described field by
//! field in `docs/scenarios.md`.

use crate::error::{ScenarioError, field};
use lf_core::{
    AX12W_NO_LOAD_SPEED, Circle, FigureEight, Follower, LeaderGains, Line, Mecanum, Path,
};
use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_2;

/// The most robots (leader included) a scenario may hold. Memory and time grow linearly with
/// it (a few hundred bytes a robot, `BENCHMARKS.md`); the cap keeps a typo of a generated file
/// from asking for more than a machine has.
pub const MAX_ROBOTS: usize = 100_000;

/// The most samples a run may have (`duration / period + 1`): a typo in a duration or a
/// period should be refused with the number, not fill the memory.
pub const MAX_SAMPLES: usize = 1_000_000_000;

/// The leader's name in every formation (reserved: no follower may take it).
pub const LEADER_NAME: &str = "leader";

/// The follower's name in the two-robot form (`[follower]` + `[formation]`).
pub const FOLLOWER_NAME: &str = "follower";

/// The built-in scenarios: name and TOML source.
pub const BUILTIN: [(&str, &str); 8] = [
    (
        "experiment1",
        include_str!("../../../../scenarios/experiment1.toml"),
    ),
    (
        "experiment2",
        include_str!("../../../../scenarios/experiment2.toml"),
    ),
    (
        "flexible",
        include_str!("../../../../scenarios/flexible.toml"),
    ),
    ("wedge5", include_str!("../../../../scenarios/wedge5.toml")),
    (
        "chain10",
        include_str!("../../../../scenarios/chain10.toml"),
    ),
    (
        "lattice3x3",
        include_str!("../../../../scenarios/lattice3x3.toml"),
    ),
    ("swap4", include_str!("../../../../scenarios/swap4.toml")),
    (
        "overtake",
        include_str!("../../../../scenarios/overtake.toml"),
    ),
];

/// Short override names and the scenario field each sets (Python's `**overrides`).
pub const OVERRIDES: [(&str, &str); 21] = [
    ("k_d", "follower.gains.k_d"),
    ("k_alpha", "follower.gains.k_alpha"),
    ("k_theta", "follower.gains.k_theta"),
    ("gains", "follower.gains"),
    ("min_distance", "follower.min_distance"),
    ("d_bar", "formation.distance"),
    ("alpha_bar", "formation.angle"),
    ("formation", "formation"),
    ("leader_pose", "leader.initial_pose"),
    ("follower_pose", "follower.initial_pose"),
    ("leader_gains", "leader.gains"),
    ("trajectory", "leader.trajectory"),
    ("quantum", "noise.quantum"),
    ("sigma_xy", "noise.sigma_xy"),
    ("sigma_theta", "noise.sigma_theta"),
    ("delay_samples", "noise.delay_samples"),
    ("dropout_probability", "noise.dropout_probability"),
    ("wheel_speed_limit", "robot.wheel_speed_limit"),
    ("saturate", "robot.saturate"),
    ("robot", "robot"),
    ("parent_twist", "parent_twist"),
];

fn contains_integer(v: &toml::Value) -> bool {
    match v {
        toml::Value::Integer(_) => true,
        toml::Value::Array(a) => a.iter().any(contains_integer),
        toml::Value::Table(t) => t.values().any(contains_integer),
        _ => false,
    }
}

fn integers_to_floats(v: toml::Value) -> toml::Value {
    match v {
        toml::Value::Integer(i) => toml::Value::Float(i as f64),
        toml::Value::Array(a) => {
            toml::Value::Array(a.into_iter().map(integers_to_floats).collect())
        }
        toml::Value::Table(t) => toml::Value::Table(
            t.into_iter()
                .map(|(k, v)| (k, integers_to_floats(v)))
                .collect(),
        ),
        other => other,
    }
}

/// `item` with the field at a dotted `path` set to `value`, through its TOML form: unknown
/// keys and wrong types are refused as the file format refuses them.
fn set_in<T: Serialize + serde::de::DeserializeOwned>(
    item: &T,
    path: &str,
    value: toml::Value,
) -> Result<T, ScenarioError> {
    let mut root =
        toml::Value::try_from(item).map_err(|e| ScenarioError::field(path, e.to_string()))?;
    let mut node = &mut root;
    let keys: Vec<&str> = path.split('.').collect();
    for (i, key) in keys.iter().enumerate() {
        let table = node
            .as_table_mut()
            .ok_or_else(|| ScenarioError::field(path, "is not a table".to_string()))?;
        if i + 1 == keys.len() {
            table.insert((*key).to_string(), value.clone());
            break;
        }
        node = table
            .entry((*key).to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    }
    root.try_into()
        .map_err(|e: toml::de::Error| ScenarioError::field(path, e.message().to_string()))
}

/// [`set_in`], taking an integer where the format wants a float as that float.
fn set_with_integers<T: Serialize + serde::de::DeserializeOwned>(
    item: &T,
    path: &str,
    value: &toml::Value,
) -> Result<T, ScenarioError> {
    match set_in(item, path, value.clone()) {
        Err(e) if contains_integer(value) => {
            set_in(item, path, integers_to_floats(value.clone())).map_err(|_| e)
        }
        other => other,
    }
}

/// A scenario file as written: every field of the TOML format, unvalidated.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Short name, used for default output file names.
    pub name: String,
    /// One line for `lf list`.
    #[serde(default)]
    pub description: String,
    /// Control period `T`, s (the paper's 0.117 s).
    #[serde(default = "default_period")]
    pub period_secs: f64,
    /// Simulated time, s: samples at `t_k = k T ≤ duration`.
    #[serde(default = "default_duration")]
    pub duration_secs: f64,
    /// What a follower feeds forward as its parent's twist: the parent's command (shared
    /// commands, the paper's exact linearization) or an estimate from measured poses.
    #[serde(default, skip_serializing_if = "ParentTwistFile::is_commanded")]
    pub parent_twist: ParentTwistFile,
    /// The leader robot.
    pub leader: LeaderFile,
    /// The two-robot form: the one follower, named `follower`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub follower: Option<FollowerFile>,
    /// The two-robot form: the formation the follower holds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub formation: Option<FormationFile>,
    /// The motion-capture model.
    #[serde(default)]
    pub noise: NoiseFile,
    /// Every robot's wheel geometry and speed limit.
    #[serde(default)]
    pub robot: RobotFile,
    /// The N-robot form (docs/formations.md): one entry per follower, in any order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub followers: Vec<FollowerEntry>,
    /// How the motion capture names the robots, for `lf drive` (default: by their names).
    /// `[mocap]`; `[vicon]`, its name when Vicon was the only source, reads the same.
    #[serde(default, alias = "vicon", skip_serializing_if = "Option::is_none")]
    pub mocap: Option<MocapFile>,
    /// The safety filter between robots (docs/safety.md); none without it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub safety: Option<SafetyFile>,
}

/// `[safety]`: the barrier filter between robots (docs/safety.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetyFile {
    /// The separation `D` to keep, centre to centre, m.
    pub separation: f64,
    /// `γ`, 1/s (`γ T ≤ 1`).
    pub rate: f64,
    /// Only robots this close are constraints, m (default: every robot).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensing: Option<f64>,
    /// `"decentralized"` (the default) or `"centralized"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode: Option<String>,
    /// Added to `D` for what the measured poses can be off, m (default: from `[noise]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin: Option<f64>,
    /// What a robot the filter holds still against its law does: `"keep_right"` (the
    /// default) or `"wait"` (docs/safety.md, "Deadlocks").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deadlock: Option<String>,
}

/// `[mocap]`: a robot's name in the motion capture where it is not the robot's own (a Vicon
/// object's, a ROS 2 mocap topic's `{robot}`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MocapFile {
    /// Robot name → its motion capture name (a Vicon object's at most 24 bytes, Tracker's
    /// name field).
    #[serde(default)]
    pub names: std::collections::BTreeMap<String, String>,
    /// The fastest a robot can be seen to move, m/s: a pose farther from its robot's last
    /// accepted one is dropped (default: the wheels' top speed, with a margin).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_speed: Option<f64>,
    /// The fastest a robot can be seen to turn, rad/s (default as `max_speed`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_turn_rate: Option<f64>,
}

/// `parent_twist`: which twist of its parent each follower feeds forward in eq. (6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ParentTwistFile {
    /// The parent's saturated command of the sample (docs/formations.md).
    #[default]
    Commanded,
    /// A finite difference of the parent's last two measured poses (no shared commands).
    Estimated,
}

impl ParentTwistFile {
    fn is_commanded(&self) -> bool {
        *self == ParentTwistFile::Commanded
    }
}

/// `[[followers]]`: one follower of the N-robot form (docs/formations.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FollowerEntry {
    /// Unique, not `leader`; letters, digits, `_` and `-`.
    pub name: String,
    /// The parent's name (`leader` for robot 0).
    pub follows: String,
    /// `[x, y, θ]` at `t = 0` (m, m, rad).
    pub initial_pose: [f64; 3],
    /// `K = diag(k_d, k_α, k_θ)`, 1/s.
    pub gains: GainsFile,
    /// The reference this robot holds to its parent.
    pub formation: FormationFile,
    /// The law refuses distances to the parent below this, m.
    #[serde(default = "default_min_distance")]
    pub min_distance: f64,
}

/// `[leader]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LeaderFile {
    /// `[x, y, θ]` at `t = 0` (m, m, rad).
    pub initial_pose: [f64; 3],
    /// `k_L = diag(k_x, k_y, k_θ)`, 1/s.
    #[serde(default = "default_leader_gains")]
    pub gains: [f64; 3],
    /// The path the leader tracks.
    #[serde(default)]
    pub trajectory: TrajectoryFile,
}

/// `[leader.trajectory]`, by `type`; headings are the velocity direction plus
/// `heading_offset` (rad, default `−π/2` as in the paper).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum TrajectoryFile {
    /// `m = c + ρ [sin(2πt/P + φ), cos(2πt/P + φ)]`.
    Circle {
        /// Centre, m.
        #[serde(default)]
        center: [f64; 2],
        /// Radius `ρ`, m.
        radius: f64,
        /// Lap time `P`, s.
        period_secs: f64,
        /// Phase `φ`, rad.
        #[serde(default)]
        phase: f64,
        /// Heading minus velocity direction, rad.
        #[serde(default = "default_heading_offset")]
        heading_offset: f64,
    },
    /// `m = start + v t`.
    Line {
        /// Position at `t = 0`, m.
        start: [f64; 2],
        /// Constant velocity, m/s.
        velocity: [f64; 2],
        /// Heading minus velocity direction, rad.
        #[serde(default = "default_heading_offset")]
        heading_offset: f64,
    },
    /// `m = c + [a sin(2πt/P), b sin(4πt/P)]`.
    FigureEight {
        /// Centre, m.
        #[serde(default)]
        center: [f64; 2],
        /// `a`, m.
        half_width: f64,
        /// `b`, m.
        half_height: f64,
        /// Lap time `P`, s.
        period_secs: f64,
        /// Heading minus velocity direction, rad.
        #[serde(default = "default_heading_offset")]
        heading_offset: f64,
    },
}

impl TrajectoryFile {
    /// The validated path; errors name `leader.trajectory`.
    pub fn path(&self) -> Result<Path<f64>, ScenarioError> {
        Ok(match *self {
            TrajectoryFile::Circle {
                center,
                radius,
                period_secs,
                phase,
                heading_offset,
            } => Path::Circle(field(
                "leader.trajectory",
                Circle::new(center, radius, period_secs, phase, heading_offset),
            )?),
            TrajectoryFile::Line {
                start,
                velocity,
                heading_offset,
            } => Path::Line(field(
                "leader.trajectory",
                Line::new(start, velocity, heading_offset),
            )?),
            TrajectoryFile::FigureEight {
                center,
                half_width,
                half_height,
                period_secs,
                heading_offset,
            } => Path::FigureEight(field(
                "leader.trajectory",
                FigureEight::new(center, half_width, half_height, period_secs, heading_offset),
            )?),
        })
    }
}

impl Default for TrajectoryFile {
    fn default() -> Self {
        TrajectoryFile::Circle {
            center: [0.0, 0.0],
            radius: 0.7,
            period_secs: 20.0,
            phase: 0.0,
            heading_offset: -FRAC_PI_2,
        }
    }
}

/// `[follower]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FollowerFile {
    /// `[x, y, θ]` at `t = 0` (m, m, rad).
    pub initial_pose: [f64; 3],
    /// `K = diag(k_d, k_α, k_θ)`, 1/s.
    pub gains: GainsFile,
    /// The law refuses distances below this, m.
    #[serde(default = "default_min_distance")]
    pub min_distance: f64,
}

/// `[follower.gains]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GainsFile {
    /// `k_d`, 1/s.
    pub k_d: f64,
    /// `k_α`, 1/s.
    pub k_alpha: f64,
    /// `k_θ`, 1/s.
    pub k_theta: f64,
}

/// `[formation]`, by `mode`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case", deny_unknown_fields)]
pub enum FormationFile {
    /// Theorem 2: `d* = distance`, `α* = angle`, `θ_F* = θ_L`.
    RigidBody {
        /// `d̄`, m.
        distance: f64,
        /// `ᾱ`, rad.
        #[serde(default)]
        angle: f64,
    },
    /// Corollary 4: `d* = distance`, `α* = θ_F* = θ_L`.
    Marching {
        /// `d̄`, m.
        distance: f64,
    },
    /// `d*(t)`, `α*(t)` and `θ_F* = θ_L + δ(t)`, each `mean + amplitude sin(2πt/P + φ)`.
    TimeVarying {
        /// `d*(t)`, m.
        distance: ProfileFile,
        /// `α*(t)`, rad.
        #[serde(default)]
        angle: ProfileFile,
        /// `δ(t)`, rad.
        #[serde(default)]
        heading_offset: ProfileFile,
    },
}

impl FormationFile {
    /// The same formation in another mode, keeping its distance (and angle, for a rigid body).
    pub fn with_mode(&self, mode: &str) -> Result<FormationFile, ScenarioError> {
        let distance = match self {
            FormationFile::RigidBody { distance, .. } | FormationFile::Marching { distance } => {
                *distance
            }
            FormationFile::TimeVarying { distance, .. } => distance.mean,
        };
        let angle = match self {
            FormationFile::RigidBody { angle, .. } => *angle,
            _ => 0.0,
        };
        Ok(match mode {
            "rigid_body" => FormationFile::RigidBody { distance, angle },
            "marching" => FormationFile::Marching { distance },
            "time_varying" => FormationFile::TimeVarying {
                distance: ProfileFile {
                    mean: distance,
                    ..ProfileFile::default()
                },
                angle: ProfileFile {
                    mean: angle,
                    ..ProfileFile::default()
                },
                heading_offset: ProfileFile::default(),
            },
            other => {
                return Err(ScenarioError::field(
                    "formation.mode",
                    format!("unknown mode '{other}' (rigid_body, marching, time_varying)"),
                ));
            }
        })
    }
}

/// A sinusoidal profile `mean + amplitude · sin(2πt/period + phase)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileFile {
    /// Mean value.
    #[serde(default)]
    pub mean: f64,
    /// Amplitude.
    #[serde(default)]
    pub amplitude: f64,
    /// Period, s.
    #[serde(default = "default_profile_period")]
    pub period_secs: f64,
    /// Phase, rad.
    #[serde(default)]
    pub phase: f64,
}

impl Default for ProfileFile {
    fn default() -> Self {
        Self {
            mean: 0.0,
            amplitude: 0.0,
            period_secs: default_profile_period(),
            phase: 0.0,
        }
    }
}

/// `[noise]`: the motion-capture model of docs/simulation.md.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseFile {
    /// Off means the true pose, unquantized.
    #[serde(default = "yes")]
    pub enabled: bool,
    /// Position grid, m (the Vicon's 5 mm); 0 disables rounding.
    #[serde(default = "default_quantum")]
    pub quantum: f64,
    /// Gaussian position jitter before rounding, m.
    #[serde(default = "default_sigma_xy")]
    pub sigma_xy: f64,
    /// Gaussian heading jitter, rad.
    #[serde(default = "default_sigma_theta")]
    pub sigma_theta: f64,
    /// Measurement delay, samples.
    #[serde(default)]
    pub delay_samples: u32,
    /// Probability that a frame is dropped (the last pose is held), in `[0, 1)`.
    #[serde(default)]
    pub dropout_probability: f64,
}

impl Default for NoiseFile {
    fn default() -> Self {
        Self {
            enabled: true,
            quantum: default_quantum(),
            sigma_xy: default_sigma_xy(),
            sigma_theta: default_sigma_theta(),
            delay_samples: 0,
            dropout_probability: 0.0,
        }
    }
}

/// `[robot]`: mecanum geometry of eq. (14) and the wheel-speed limit, for both robots.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    /// `L`, m.
    #[serde(default = "default_half_length")]
    pub half_length: f64,
    /// `l`, m.
    #[serde(default = "default_half_width")]
    pub half_width: f64,
    /// `r`, m.
    #[serde(default = "default_wheel_radius")]
    pub wheel_radius: f64,
    /// Wheel speed limit, rad/s (default: the AX-12W's no-load speed).
    #[serde(default = "default_wheel_limit")]
    pub wheel_speed_limit: f64,
    /// Whether twists are scaled down to respect the limit.
    #[serde(default = "yes")]
    pub saturate: bool,
}

impl Default for RobotFile {
    fn default() -> Self {
        Self {
            half_length: default_half_length(),
            half_width: default_half_width(),
            wheel_radius: default_wheel_radius(),
            wheel_speed_limit: default_wheel_limit(),
            saturate: true,
        }
    }
}

fn default_period() -> f64 {
    0.117
}
fn default_duration() -> f64 {
    60.0
}
fn default_leader_gains() -> [f64; 3] {
    LeaderGains::<f64>::paper().to_array()
}
fn default_heading_offset() -> f64 {
    -FRAC_PI_2
}
fn default_min_distance() -> f64 {
    Follower::<f64>::default_min_distance()
}
fn default_profile_period() -> f64 {
    1.0
}
fn yes() -> bool {
    true
}
fn default_quantum() -> f64 {
    0.005
}
fn default_sigma_xy() -> f64 {
    0.001
}
fn default_sigma_theta() -> f64 {
    0.002
}
fn default_half_length() -> f64 {
    Mecanum::<f64>::paper().half_length()
}
fn default_half_width() -> f64 {
    Mecanum::<f64>::paper().half_width()
}
fn default_wheel_radius() -> f64 {
    Mecanum::<f64>::paper().wheel_radius()
}
fn default_wheel_limit() -> f64 {
    AX12W_NO_LOAD_SPEED
}

impl ScenarioFile {
    /// Parses TOML; the error names the line, column and field (toml's own message).
    pub fn from_toml(source: &str) -> Result<Self, ScenarioError> {
        toml::from_str(source).map_err(|e: toml::de::Error| ScenarioError::Parse {
            message: e.message().to_string(),
            span: e.span(),
        })
    }

    /// The file as TOML.
    pub fn to_toml(&self) -> String {
        // Serializing plain structs of numbers, strings and tables cannot fail.
        toml::to_string(self).unwrap_or_default()
    }

    /// Sets one field by its dotted path (e.g. `follower.gains.k_d`), checked against the
    /// format; unknown keys and wrong types are refused. An integer given where the format
    /// wants a float is taken as that float.
    pub fn set(&mut self, path: &str, value: toml::Value) -> Result<(), ScenarioError> {
        match self.try_set(path, value.clone()) {
            Err(e) if contains_integer(&value) => {
                self.try_set(path, integers_to_floats(value)).map_err(|_| e)
            }
            other => other,
        }
    }

    fn try_set(&mut self, path: &str, value: toml::Value) -> Result<(), ScenarioError> {
        *self = set_in(&*self, path, value)?;
        Ok(())
    }

    /// Switches the formation's mode, keeping its distance (and angle, for a rigid body): the
    /// two-robot form's `[formation]`, or every follower's in the N-robot form.
    pub fn set_mode(&mut self, mode: &str) -> Result<(), ScenarioError> {
        if let Some(f) = &mut self.formation {
            *f = f.with_mode(mode)?;
        }
        for entry in &mut self.followers {
            entry.formation = entry.formation.with_mode(mode)?;
        }
        Ok(())
    }

    /// Applies one override by its short name (see [`OVERRIDES`]) or by a dotted path with
    /// `__` for the dots (`noise__sigma_xy`).
    pub fn apply_override(&mut self, key: &str, value: toml::Value) -> Result<(), ScenarioError> {
        if key == "mode" {
            let mode = value
                .as_str()
                .ok_or_else(|| ScenarioError::Input("override mode: expected a string".into()))?;
            return self.set_mode(mode);
        }
        if key == "safety" {
            // `false` drops `[safety]`; `true` keeps the scenario's (there is no default
            // separation to switch on).
            return match value {
                toml::Value::Boolean(false) => {
                    self.safety = None;
                    Ok(())
                }
                toml::Value::Boolean(true) if self.safety.is_some() => Ok(()),
                toml::Value::Boolean(true) => Err(ScenarioError::Input(
                    "override safety: true needs the scenario's own [safety] (separation, rate)"
                        .into(),
                )),
                _ => Err(ScenarioError::Input(
                    "override safety: false (drop the scenario's [safety]) or true (keep it)"
                        .into(),
                )),
            };
        }
        let path = match OVERRIDES.iter().find(|(k, _)| *k == key) {
            Some((_, path)) => (*path).to_string(),
            None if key.contains("__") => key.replace("__", "."),
            None => {
                let names: Vec<&str> = OVERRIDES.iter().map(|(k, _)| *k).collect();
                return Err(ScenarioError::Input(format!(
                    "unknown override '{key}': use one of {}, mode, safety, or a dotted path with __ (e.g. noise__sigma_xy)",
                    names.join(", ")
                )));
            }
        };
        let in_each = path
            .strip_prefix("follower.")
            .or(path.starts_with("formation").then_some(path.as_str()));
        let result = match in_each {
            // A formation: a follower's field (its gains, minimum distance, reference) is set
            // on every follower alike.
            Some(sub) if !self.followers.is_empty() => {
                if sub == "initial_pose" {
                    return Err(ScenarioError::Input(format!(
                        "override {key}: each follower of a formation has its own pose (set followers in the file)"
                    )));
                }
                self.followers.iter_mut().try_for_each(|entry| {
                    *entry = set_with_integers(entry, sub, &value)?;
                    Ok(())
                })
            }
            _ => self.set(&path, value),
        };
        result.map_err(|e| ScenarioError::Input(format!("override {key}: {e}")))
    }
}
