//! Scenarios: the TOML file format (serde, unknown fields refused), its validation into the
//! core's types, the paper's two experiments built in by name, and keyed overrides.

use crate::error::SimError;
use lf_core::{
    AX12W_NO_LOAD_SPEED, Circle, FigureEight, Follower, Formation, Gains, LeaderGains, Line,
    Mecanum, Path, Pose, Profile,
};
use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_2;

/// The built-in scenarios: name and TOML source.
pub const BUILTIN: [(&str, &str); 3] = [
    (
        "experiment1",
        include_str!("../../../scenarios/experiment1.toml"),
    ),
    (
        "experiment2",
        include_str!("../../../scenarios/experiment2.toml"),
    ),
    ("flexible", include_str!("../../../scenarios/flexible.toml")),
];

/// Short override names and the scenario field each sets (Python's `**overrides`).
pub const OVERRIDES: [(&str, &str); 20] = [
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
    /// The leader robot.
    pub leader: LeaderFile,
    /// The follower robot.
    pub follower: FollowerFile,
    /// The formation the follower holds.
    pub formation: FormationFile,
    /// The motion-capture model.
    #[serde(default)]
    pub noise: NoiseFile,
    /// Both robots' wheel geometry and speed limit.
    #[serde(default)]
    pub robot: RobotFile,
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

/// `[noise]`: the motion-capture model of SPEC §4.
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

/// The measurement model, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// False: measurements are the true poses.
    pub enabled: bool,
    /// Position grid, m (0: no rounding).
    pub quantum: f64,
    /// Position jitter, m.
    pub sigma_xy: f64,
    /// Heading jitter, rad.
    pub sigma_theta: f64,
    /// Delay, samples.
    pub delay_samples: u32,
    /// Dropout probability.
    pub dropout_probability: f64,
}

/// A validated scenario: everything the simulator needs, as the core's types.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The file it came from, for reporting and overrides.
    pub file: ScenarioFile,
    /// `T`, s.
    pub period_secs: f64,
    /// Simulated time, s.
    pub duration_secs: f64,
    /// Leader pose at `t = 0`.
    pub leader_start: Pose<f64>,
    /// Follower pose at `t = 0`.
    pub follower_start: Pose<f64>,
    /// The leader's gains.
    pub leader_gains: LeaderGains<f64>,
    /// The leader's path.
    pub path: Path<f64>,
    /// The follower's law.
    pub follower: Follower<f64>,
    /// The formation.
    pub formation: Formation<f64>,
    /// The motion-capture model.
    pub noise: Noise,
    /// Wheel geometry (both robots).
    pub base: Mecanum<f64>,
    /// Wheel speed limit, rad/s, or `None` when saturation is off.
    pub wheel_limit: Option<f64>,
}

/// A field error: its dotted path in the file and what is wrong.
fn field<T>(path: &str, r: Result<T, lf_core::Error>) -> Result<T, SimError> {
    r.map_err(|e| SimError::field(path, e.to_string()))
}

fn check(path: &str, ok: bool, message: impl Into<String>) -> Result<(), SimError> {
    if ok {
        Ok(())
    } else {
        Err(SimError::field(path, message))
    }
}

fn positive_field(path: &str, v: f64) -> Result<(), SimError> {
    check(
        path,
        v.is_finite() && v > 0.0,
        format!("must be positive and finite (got {v})"),
    )
}

fn pose(p: [f64; 3], path: &str) -> Result<Pose<f64>, SimError> {
    field(path, Pose::new(p[0], p[1], p[2]).check_finite("pose"))
}

fn profile(p: &ProfileFile, path: &str) -> Result<Profile<f64>, SimError> {
    field(
        path,
        Profile::new(p.mean, p.amplitude, p.period_secs, p.phase),
    )
}

impl ScenarioFile {
    /// Parses TOML; the error names the line, column and field (toml's own message).
    pub fn from_toml(source: &str) -> Result<Self, SimError> {
        toml::from_str(source).map_err(|e: toml::de::Error| SimError::Parse {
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
    pub fn set(&mut self, path: &str, value: toml::Value) -> Result<(), SimError> {
        match self.try_set(path, value.clone()) {
            Err(e) if contains_integer(&value) => {
                self.try_set(path, integers_to_floats(value)).map_err(|_| e)
            }
            other => other,
        }
    }

    fn try_set(&mut self, path: &str, value: toml::Value) -> Result<(), SimError> {
        let mut root =
            toml::Value::try_from(&*self).map_err(|e| SimError::field(path, e.to_string()))?;
        let mut node = &mut root;
        let keys: Vec<&str> = path.split('.').collect();
        for (i, key) in keys.iter().enumerate() {
            let table = node
                .as_table_mut()
                .ok_or_else(|| SimError::field(path, "is not a table".to_string()))?;
            if i + 1 == keys.len() {
                table.insert((*key).to_string(), value.clone());
                break;
            }
            node = table
                .entry((*key).to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        }
        *self = root
            .try_into()
            .map_err(|e: toml::de::Error| SimError::field(path, e.message().to_string()))?;
        Ok(())
    }

    /// Switches the formation's mode, keeping its distance (and angle, for a rigid body).
    pub fn set_mode(&mut self, mode: &str) -> Result<(), SimError> {
        let distance = match &self.formation {
            FormationFile::RigidBody { distance, .. } | FormationFile::Marching { distance } => {
                *distance
            }
            FormationFile::TimeVarying { distance, .. } => distance.mean,
        };
        let angle = match &self.formation {
            FormationFile::RigidBody { angle, .. } => *angle,
            _ => 0.0,
        };
        self.formation = match mode {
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
                return Err(SimError::field(
                    "formation.mode",
                    format!("unknown mode '{other}' (rigid_body, marching, time_varying)"),
                ));
            }
        };
        Ok(())
    }

    /// Applies one override by its short name (see [`OVERRIDES`]) or by a dotted path with
    /// `__` for the dots (`noise__sigma_xy`).
    pub fn apply_override(&mut self, key: &str, value: toml::Value) -> Result<(), SimError> {
        if key == "mode" {
            let mode = value
                .as_str()
                .ok_or_else(|| SimError::Input("override mode: expected a string".into()))?;
            return self.set_mode(mode);
        }
        let path = match OVERRIDES.iter().find(|(k, _)| *k == key) {
            Some((_, path)) => (*path).to_string(),
            None if key.contains("__") => key.replace("__", "."),
            None => {
                let names: Vec<&str> = OVERRIDES.iter().map(|(k, _)| *k).collect();
                return Err(SimError::Input(format!(
                    "unknown override '{key}': use one of {}, mode, or a dotted path with __ (e.g. noise__sigma_xy)",
                    names.join(", ")
                )));
            }
        };
        self.set(&path, value)
            .map_err(|e| SimError::Input(format!("override {key}: {e}")))
    }

    /// Validates every value and builds the core's types.
    pub fn validate(&self) -> Result<Scenario, SimError> {
        check(
            "period_secs",
            self.period_secs.is_finite() && self.period_secs > 0.0,
            format!("must be positive and finite (got {})", self.period_secs),
        )?;
        check(
            "duration_secs",
            self.duration_secs.is_finite() && self.duration_secs >= 0.0,
            format!(
                "must be non-negative and finite (got {})",
                self.duration_secs
            ),
        )?;
        let leader_start = pose(self.leader.initial_pose, "leader.initial_pose")?;
        let follower_start = pose(self.follower.initial_pose, "follower.initial_pose")?;
        let [kx, ky, kt] = self.leader.gains;
        for (key, v) in [("k_x", kx), ("k_y", ky), ("k_theta", kt)] {
            check(
                "leader.gains",
                v.is_finite() && v > 0.0,
                format!("{key} must be positive and finite (got {v})"),
            )?;
        }
        let leader_gains = field("leader.gains", LeaderGains::new(kx, ky, kt))?;
        let path = match self.leader.trajectory {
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
        };
        let g = self.follower.gains;
        for (key, v) in [
            ("k_d", g.k_d),
            ("k_alpha", g.k_alpha),
            ("k_theta", g.k_theta),
        ] {
            positive_field(&format!("follower.gains.{key}"), v)?;
        }
        let gains = field("follower.gains", Gains::new(g.k_d, g.k_alpha, g.k_theta))?;
        let follower = field(
            "follower.min_distance",
            Follower::new(gains, self.follower.min_distance),
        )?;
        let formation = match self.formation {
            FormationFile::RigidBody { distance, angle } => {
                field("formation.distance", Formation::rigid_body(distance, angle))?
            }
            FormationFile::Marching { distance } => {
                field("formation.distance", Formation::marching(distance))?
            }
            FormationFile::TimeVarying {
                distance,
                angle,
                heading_offset,
            } => field(
                "formation.distance",
                Formation::flexible(
                    profile(&distance, "formation.distance")?,
                    profile(&angle, "formation.angle")?,
                    profile(&heading_offset, "formation.heading_offset")?,
                ),
            )?,
        };
        let start_distance =
            (leader_start.x - follower_start.x).hypot(leader_start.y - follower_start.y);
        check(
            "follower.initial_pose",
            start_distance >= follower.min_distance(),
            format!(
                "the robots start {start_distance} m apart, closer than follower.min_distance = {} m",
                follower.min_distance()
            ),
        )?;
        let n = self.noise;
        check(
            "noise.quantum",
            n.quantum.is_finite() && n.quantum >= 0.0,
            format!("must be >= 0 (got {})", n.quantum),
        )?;
        check(
            "noise.sigma_xy",
            n.sigma_xy.is_finite() && n.sigma_xy >= 0.0,
            format!("must be >= 0 (got {})", n.sigma_xy),
        )?;
        check(
            "noise.sigma_theta",
            n.sigma_theta.is_finite() && n.sigma_theta >= 0.0,
            format!("must be >= 0 (got {})", n.sigma_theta),
        )?;
        check(
            "noise.dropout_probability",
            (0.0..1.0).contains(&n.dropout_probability),
            format!("must be in [0, 1) (got {})", n.dropout_probability),
        )?;
        check(
            "noise.delay_samples",
            n.delay_samples <= 1000,
            format!("must be at most 1000 (got {})", n.delay_samples),
        )?;
        let r = self.robot;
        positive_field("robot.half_length", r.half_length)?;
        positive_field("robot.half_width", r.half_width)?;
        positive_field("robot.wheel_radius", r.wheel_radius)?;
        let base = field(
            "robot",
            Mecanum::new(r.half_length, r.half_width, r.wheel_radius),
        )?;
        positive_field("robot.wheel_speed_limit", r.wheel_speed_limit)?;
        Ok(Scenario {
            file: self.clone(),
            period_secs: self.period_secs,
            duration_secs: self.duration_secs,
            leader_start,
            follower_start,
            leader_gains,
            path,
            follower,
            formation,
            noise: Noise {
                enabled: n.enabled,
                quantum: n.quantum,
                sigma_xy: n.sigma_xy,
                sigma_theta: n.sigma_theta,
                delay_samples: n.delay_samples,
                dropout_probability: n.dropout_probability,
            },
            base,
            wheel_limit: r.saturate.then_some(r.wheel_speed_limit),
        })
    }
}

impl Scenario {
    /// A built-in scenario by name.
    pub fn builtin(name: &str) -> Option<Result<Scenario, SimError>> {
        BUILTIN
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(n, src)| Scenario::from_toml(src, &format!("<built-in {n}>")))
    }

    /// Parses and validates TOML from `origin` (a file name, for messages): errors name the
    /// origin, the line and the field.
    pub fn from_toml(source: &str, origin: &str) -> Result<Scenario, SimError> {
        ScenarioFile::from_toml(source)
            .and_then(|f| f.validate())
            .map_err(|e| e.located(origin, source))
    }

    /// A built-in name or a path to a `.toml` file.
    pub fn load(name_or_path: &str) -> Result<Scenario, SimError> {
        if let Some(s) = Scenario::builtin(name_or_path) {
            return s;
        }
        let path = std::path::Path::new(name_or_path);
        if path.extension().is_none_or(|e| e != "toml") && !path.exists() {
            let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
            return Err(SimError::Input(format!(
                "unknown scenario '{name_or_path}': not a built-in ({}) nor a .toml file",
                names.join(", ")
            )));
        }
        let source = std::fs::read_to_string(path).map_err(|e| {
            SimError::Input(format!("cannot read scenario {}: {e}", path.display()))
        })?;
        Scenario::from_toml(&source, &path.display().to_string())
    }

    /// The robots' wheel footprint `[2(L + r), 2(l + r)]`, m: the box drawn for each robot.
    pub fn footprint(&self) -> [f64; 2] {
        let b = &self.base;
        [
            2.0 * (b.half_length() + b.wheel_radius()),
            2.0 * (b.half_width() + b.wheel_radius()),
        ]
    }

    /// The scenario's name.
    pub fn name(&self) -> &str {
        &self.file.name
    }

    /// Revalidated after changing its file with `edit` (overrides from the CLI or Python).
    pub fn with(
        &self,
        edit: impl FnOnce(&mut ScenarioFile) -> Result<(), SimError>,
    ) -> Result<Scenario, SimError> {
        let mut file = self.file.clone();
        edit(&mut file)?;
        file.validate()
    }

    /// Number of samples `k` with `t_k = k T ≤ duration`.
    pub fn sample_count(&self) -> usize {
        let mut n = (self.duration_secs / self.period_secs).floor() as usize + 1;
        // Correct the float division at the boundary so that exactly `k T ≤ duration` holds.
        while n > 0 && ((n - 1) as f64) * self.period_secs > self.duration_secs {
            n -= 1;
        }
        while (n as f64) * self.period_secs <= self.duration_secs {
            n += 1;
        }
        n
    }
}
