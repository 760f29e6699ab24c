//! A scenario file validated into the core's types: [`Scenario`], what the simulator and the
//! real-time loop run. Every value is checked once here, so that a run fails only on state.

use super::file::{
    BUILTIN, FollowerEntry, FormationFile, LEADER_NAME, MAX_SAMPLES, MocapFile, NoiseFile,
    ParentTwistFile, ProfileFile, RobotFile, SafetyFile, ScenarioFile,
};
use super::topology::{FieldPaths, robot_order};
use crate::error::{ScenarioError, check, ensure, field, field_at};
use lf_core::{Drive, Edge, Follower, Formation, Gains, LeaderGains, Mecanum, Path, Pose, Profile};

/// What a run asks of a scenario beyond its file ([`Scenario::configured`]).
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// Keyed overrides, by short name or `section__field`, in order (`mode` goes first).
    pub overrides: Vec<(String, toml::Value)>,
    /// Simulated time, s, instead of the scenario's.
    pub duration: Option<f64>,
    /// Control period, s, instead of the scenario's.
    pub period: Option<f64>,
    /// False measures the true poses whatever the scenario says.
    pub noise: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            overrides: Vec::new(),
            duration: None,
            period: None,
            noise: true,
        }
    }
}

/// How fast a robot can be seen to move between two of its poses: a motion capture pose
/// that would mean faster is not the robot's (a stray datagram, a swapped body).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionLimits {
    /// m/s.
    pub max_speed: f64,
    /// rad/s.
    pub max_turn_rate: f64,
}

/// The defaults' margin over the wheels' top speed: `[mocap] max_speed` is
/// `MOTION_MARGIN · r · ω_max` (every wheel at its no-load speed `ω_max`, eq. (14) with the
/// twist along x), `max_turn_rate` `MOTION_MARGIN · r · ω_max / (L + l)`. A base cannot go
/// faster than its wheels; the margin covers slip and a pose's noise over one frame.
pub const MOTION_MARGIN: f64 = 1.5;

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
    /// The robots' names in index order (docs/formations.md): `leader`, then the followers in the
    /// stable topological order of the file.
    pub names: Vec<String>,
    /// Every robot's pose at `t = 0`, in index order.
    pub starts: Vec<Pose<f64>>,
    /// `edges[i − 1]`: robot `i`'s parent, law and reference (a valid `FormationTree`).
    pub edges: Vec<Edge<f64>>,
    /// The leader's gains.
    pub leader_gains: LeaderGains<f64>,
    /// The leader's path.
    pub path: Path<f64>,
    /// Whether followers use their parent's command or an estimate of its twist.
    pub parent_twist: ParentTwistFile,
    /// The motion-capture model.
    pub noise: Noise,
    /// Wheel geometry and limit (every robot).
    pub drive: Drive<f64>,
    /// Each robot's name in the motion capture (a Vicon object's, a ROS 2 mocap topic's
    /// `{robot}`), in index order: its name unless `[mocap] names` maps it.
    pub mocap_names: Vec<String>,
    /// How fast a robot can be seen to move (`[mocap] max_speed`, `max_turn_rate`).
    pub motion: MotionLimits,
    /// The safety filter between robots, if `[safety]` asks for it.
    pub safety: Option<Safety>,
}

/// `[safety]` validated: the barrier the filter keeps (its separation is `D` plus the margin
/// for what the measured poses can be off) and which problem it solves (docs/safety.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Safety {
    /// `D`, the separation asked for, m.
    pub separation: f64,
    /// What the filter adds to `D` for the measurement, m.
    pub margin: f64,
    /// The barrier at `D + margin`.
    pub barrier: lf_core::safety::Barrier<f64>,
    /// Decentralized or centralized.
    pub mode: crate::safety::Mode,
    /// What a robot held still against its law does.
    pub breaking: lf_core::safety::Breaking,
}

/// The default margin: twice the largest error of a measured position, each axis off by up
/// to half a quantum and three standard deviations (`√2 (q/2 + 3σ)` a robot), and for a delay
/// of `d` samples what a robot at the wheel limit's speed covers in `d T` (zero without noise).
fn default_margin(noise: &Noise, period: f64, top_speed: f64) -> f64 {
    if !noise.enabled {
        return 0.0;
    }
    let position = std::f64::consts::SQRT_2 * (noise.quantum / 2.0 + 3.0 * noise.sigma_xy);
    let stale = top_speed * f64::from(noise.delay_samples) * period;
    2.0 * (position + stale)
}

fn safety(
    file: Option<&SafetyFile>,
    noise: &Noise,
    period: f64,
    drive: &Drive<f64>,
) -> Result<Option<Safety>, ScenarioError> {
    let Some(f) = file else {
        return Ok(None);
    };
    positive_field("safety.separation", f.separation)?;
    positive_field("safety.rate", f.rate)?;
    check(
        "safety.rate",
        f.rate * period <= 1.0,
        format!(
            "rate × period_secs must be at most 1 for the barrier to hold from sample to sample (got {} × {period} = {})",
            f.rate,
            f.rate * period
        ),
    )?;
    let mode = match f.mode.as_deref() {
        None => crate::safety::Mode::Decentralized,
        Some(m) => crate::safety::Mode::parse(m).ok_or_else(|| {
            ScenarioError::Input(format!(
                "safety.mode: 'decentralized' or 'centralized' (got '{m}')"
            ))
        })?,
    };
    let breaking = match f.deadlock.as_deref() {
        None | Some("keep_right") => lf_core::safety::Breaking::KeepRight,
        Some("wait") => lf_core::safety::Breaking::Wait,
        Some(m) => {
            return Err(ScenarioError::Input(format!(
                "safety.deadlock: 'keep_right' or 'wait' (got '{m}')"
            )));
        }
    };
    let top_speed = drive
        .limit()
        .map_or(0.0, |w| w * drive.base().wheel_radius());
    let margin = f
        .margin
        .unwrap_or_else(|| default_margin(noise, period, top_speed));
    check(
        "safety.margin",
        margin.is_finite() && margin >= 0.0,
        format!("must be non-negative and finite (got {margin})"),
    )?;
    let sensing = f.sensing.unwrap_or(f64::INFINITY);
    check(
        "safety.sensing",
        sensing >= f.separation + margin,
        format!(
            "must be at least separation + margin, {} m (got {sensing})",
            f.separation + margin
        ),
    )?;
    let barrier = lf_core::safety::Barrier::new(f.separation + margin, f.rate, sensing)
        .map_err(|e| ScenarioError::Input(format!("safety: {e}")))?;
    Ok(Some(Safety {
        separation: f.separation,
        margin,
        barrier,
        mode,
        breaking,
    }))
}

fn positive_field(path: &str, v: f64) -> Result<(), ScenarioError> {
    check(
        path,
        v.is_finite() && v > 0.0,
        format!("must be positive and finite (got {v})"),
    )
}

fn pose(p: [f64; 3], path: impl FnOnce() -> String) -> Result<Pose<f64>, ScenarioError> {
    field_at(path, Pose::new(p[0], p[1], p[2]).check_finite("pose"))
}

fn profile(p: &ProfileFile, path: impl FnOnce() -> String) -> Result<Profile<f64>, ScenarioError> {
    field_at(
        path,
        Profile::new(p.mean, p.amplitude, p.period_secs, p.phase),
    )
}

impl ScenarioFile {
    /// Validates every value and builds the core's types. Checked in file order (times, the
    /// leader, the tree, the noise, the robot), so that the first bad field is the one named.
    pub fn validate(&self) -> Result<Scenario, ScenarioError> {
        self.check_times()?;
        let leader_start = pose(self.leader.initial_pose, || "leader.initial_pose".into())?;
        let leader_gains = leader_gains(self.leader.gains)?;
        let path = self.leader.trajectory.path()?;
        let Tree {
            names,
            starts,
            edges,
        } = self.tree(leader_start)?;
        let noise = noise(&self.noise)?;
        let drive = drive(&self.robot)?;
        let mocap_names = mocap_names(self.mocap.as_ref(), &names)?;
        let motion = motion(self.mocap.as_ref(), &self.robot)?;
        let safety = safety(self.safety.as_ref(), &noise, self.period_secs, &drive)?;
        Ok(Scenario {
            file: self.clone(),
            period_secs: self.period_secs,
            duration_secs: self.duration_secs,
            names,
            starts,
            edges,
            leader_gains,
            path,
            parent_twist: self.parent_twist,
            noise,
            drive,
            mocap_names,
            motion,
            safety,
        })
    }

    /// The period, the duration, and the number of samples they make.
    fn check_times(&self) -> Result<(), ScenarioError> {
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
        check(
            "period_secs",
            self.duration_secs == 0.0 || self.period_secs <= self.duration_secs,
            format!(
                "{} s is longer than duration_secs = {} s: the run would hold t = 0 only",
                self.period_secs, self.duration_secs
            ),
        )?;
        let samples = (self.duration_secs / self.period_secs).floor() + 1.0;
        check(
            "duration_secs",
            samples <= MAX_SAMPLES as f64,
            format!(
                "{} s at period_secs = {} s is {samples:.0} samples, more than this program runs ({MAX_SAMPLES})",
                seconds(self.duration_secs),
                seconds(self.period_secs)
            ),
        )
    }

    /// The robots in index order (parents first), their starts and the edges of the tree.
    fn tree(&self, leader_start: Pose<f64>) -> Result<Tree, ScenarioError> {
        let entries = self.follower_entries()?;
        let order = robot_order(&entries)?;
        let mut tree = Tree {
            names: vec![LEADER_NAME.to_string()],
            starts: vec![leader_start],
            edges: Vec::with_capacity(entries.len()),
        };
        let mut index = std::collections::HashMap::with_capacity(entries.len() + 1);
        index.insert(LEADER_NAME, 0_usize);
        for &i in &order {
            let Some((paths, e)) = entries.get(i) else {
                continue;
            };
            let start = pose(e.initial_pose, || paths.initial_pose())?;
            let follower = follower(e, *paths)?;
            let formation = formation(&e.formation, || paths.formation())?;
            // `robot_order` put every parent first, so its index is known.
            let parent = index.get(e.follows.as_str()).copied().unwrap_or(0);
            let parent_start = tree.starts.get(parent).copied().unwrap_or(leader_start);
            check_start(*paths, e, &parent_start, &start, follower.min_distance())?;
            index.insert(e.name.as_str(), tree.names.len());
            tree.names.push(e.name.clone());
            tree.starts.push(start);
            tree.edges.push(Edge::new(parent, follower, formation));
        }
        // The order above guarantees it; the core's own check is the proof.
        field(
            "followers",
            lf_core::FormationTree::new(&tree.edges).map(|_| ()),
        )?;
        Ok(tree)
    }
}

/// A validated tree: names, starts and edges in robot index order.
struct Tree {
    names: Vec<String>,
    starts: Vec<Pose<f64>>,
    edges: Vec<Edge<f64>>,
}

fn leader_gains([kx, ky, kt]: [f64; 3]) -> Result<LeaderGains<f64>, ScenarioError> {
    for (key, v) in [("k_x", kx), ("k_y", ky), ("k_theta", kt)] {
        check(
            "leader.gains",
            v.is_finite() && v > 0.0,
            format!("{key} must be positive and finite (got {v})"),
        )?;
    }
    field("leader.gains", LeaderGains::new(kx, ky, kt))
}

/// One follower's law: its gains (each named on its own) and minimum distance.
fn follower(e: &FollowerEntry, paths: FieldPaths) -> Result<Follower<f64>, ScenarioError> {
    let g = e.gains;
    for (key, v) in [
        ("k_d", g.k_d),
        ("k_alpha", g.k_alpha),
        ("k_theta", g.k_theta),
    ] {
        ensure(v.is_finite() && v > 0.0, || {
            ScenarioError::field(
                &format!("{}.{key}", paths.gains()),
                format!("must be positive and finite (got {v})"),
            )
        })?;
    }
    let gains = field_at(|| paths.gains(), Gains::new(g.k_d, g.k_alpha, g.k_theta))?;
    field_at(
        || paths.min_distance(),
        Follower::new(gains, e.min_distance),
    )
}

/// A follower must start at least its minimum distance from its parent.
fn check_start(
    paths: FieldPaths,
    e: &FollowerEntry,
    parent_start: &Pose<f64>,
    start: &Pose<f64>,
    min_distance: f64,
) -> Result<(), ScenarioError> {
    let start_distance = (parent_start.x - start.x).hypot(parent_start.y - start.y);
    ensure(start_distance >= min_distance, || {
        let message = if paths.two_robot() {
            format!(
                "the robots start {start_distance} m apart, closer than follower.min_distance = {min_distance} m"
            )
        } else {
            format!(
                "'{}' starts {start_distance} m from '{}', closer than its min_distance = {min_distance} m",
                e.name, e.follows
            )
        };
        ScenarioError::field(&paths.initial_pose(), message)
    })
}

fn noise(n: &NoiseFile) -> Result<Noise, ScenarioError> {
    let non_negative = |path: &str, v: f64| {
        check(
            path,
            v.is_finite() && v >= 0.0,
            format!("must be >= 0 (got {v})"),
        )
    };
    non_negative("noise.quantum", n.quantum)?;
    non_negative("noise.sigma_xy", n.sigma_xy)?;
    non_negative("noise.sigma_theta", n.sigma_theta)?;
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
    Ok(Noise {
        enabled: n.enabled,
        quantum: n.quantum,
        sigma_xy: n.sigma_xy,
        sigma_theta: n.sigma_theta,
        delay_samples: n.delay_samples,
        dropout_probability: n.dropout_probability,
    })
}

/// Each robot's motion capture name: its own, or `[mocap] names`' (`[vicon]` reads too, its
/// name before ROS 2's sources); each names one robot, is not empty and is used once. What a
/// source allows beyond that is checked where it is used (Tracker's 24 bytes by the Vicon
/// receiver, a ROS name by a topic's `{robot}`).
fn mocap_names(mocap: Option<&MocapFile>, robots: &[String]) -> Result<Vec<String>, ScenarioError> {
    let Some(map) = mocap.map(|v| &v.names).filter(|m| !m.is_empty()) else {
        // Each robot by its own name: already checked unique and plain.
        return Ok(robots.to_vec());
    };
    let known: std::collections::HashSet<&str> = robots.iter().map(String::as_str).collect();
    for robot in map.keys() {
        check(
            &format!("mocap.names.{robot}"),
            known.contains(robot.as_str()),
            format!("'{robot}' is not a robot of this scenario"),
        )?;
    }
    let names: Vec<String> = robots
        .iter()
        .map(|r| map.get(r).unwrap_or(r).clone())
        .collect();
    let mut seen = std::collections::HashSet::with_capacity(names.len());
    for (robot, name) in robots.iter().zip(&names) {
        let path = format!("mocap.names.{robot}");
        check(
            &path,
            !name.is_empty() && !name.contains('\0'),
            format!("'{name}': a motion capture name is not empty and holds no NUL"),
        )?;
        check(
            &path,
            seen.insert(name.as_str()),
            format!("'{name}' names two robots"),
        )?;
    }
    Ok(names)
}

/// `[mocap] max_speed` and `max_turn_rate`, or their defaults from the wheels (checked).
fn motion(mocap: Option<&MocapFile>, r: &RobotFile) -> Result<MotionLimits, ScenarioError> {
    let top = MOTION_MARGIN * r.wheel_radius * r.wheel_speed_limit;
    let (speed, turn) = mocap.map_or((None, None), |m| (m.max_speed, m.max_turn_rate));
    let limits = MotionLimits {
        max_speed: speed.unwrap_or(top),
        max_turn_rate: turn.unwrap_or(top / (r.half_length + r.half_width)),
    };
    positive_field("mocap.max_speed", limits.max_speed)?;
    positive_field("mocap.max_turn_rate", limits.max_turn_rate)?;
    Ok(limits)
}

/// The wheel geometry of eq. (14) and the wheel-speed limit.
fn drive(r: &RobotFile) -> Result<Drive<f64>, ScenarioError> {
    positive_field("robot.half_length", r.half_length)?;
    positive_field("robot.half_width", r.half_width)?;
    positive_field("robot.wheel_radius", r.wheel_radius)?;
    let base = field(
        "robot",
        Mecanum::new(r.half_length, r.half_width, r.wheel_radius),
    )?;
    positive_field("robot.wheel_speed_limit", r.wheel_speed_limit)?;
    field(
        "robot.wheel_speed_limit",
        Drive::new(base, r.saturate.then_some(r.wheel_speed_limit)),
    )
}

/// A follower's formation; `path` gives where it lies in the file, formatted only for an error.
fn formation(
    f: &FormationFile,
    path: impl Fn() -> String,
) -> Result<Formation<f64>, ScenarioError> {
    let at = |key: &str| format!("{}.{key}", path());
    match *f {
        FormationFile::RigidBody { distance: d, angle } => {
            field_at(|| at("distance"), Formation::rigid_body(d, angle))
        }
        FormationFile::Marching { distance: d } => {
            field_at(|| at("distance"), Formation::marching(d))
        }
        FormationFile::TimeVarying {
            distance: d,
            angle,
            heading_offset,
        } => field_at(
            || at("distance"),
            Formation::flexible(
                profile(&d, || at("distance"))?,
                profile(&angle, || at("angle"))?,
                profile(&heading_offset, || at("heading_offset"))?,
            ),
        ),
    }
}

impl Scenario {
    /// A built-in scenario by name: parsed and validated on first use, then cloned (a
    /// Python loop calling `simulate("experiment1")` would otherwise parse it every call).
    pub fn builtin(name: &str) -> Option<Result<Scenario, ScenarioError>> {
        static PARSED: [std::sync::OnceLock<Result<Scenario, ScenarioError>>; BUILTIN.len()] =
            [const { std::sync::OnceLock::new() }; BUILTIN.len()];
        let ((n, src), parsed) = BUILTIN.iter().zip(&PARSED).find(|((n, _), _)| *n == name)?;
        Some(
            parsed
                .get_or_init(|| Scenario::from_toml(src, &format!("<built-in {n}>")))
                .clone(),
        )
    }

    /// Parses and validates TOML from `origin` (a file name, for messages): errors name the
    /// origin, the line and the field.
    pub fn from_toml(source: &str, origin: &str) -> Result<Scenario, ScenarioError> {
        ScenarioFile::from_toml(source)
            .and_then(|f| f.validate())
            .map_err(|e| e.located(origin, source))
    }

    /// A built-in name or a path to a `.toml` file.
    pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
        if let Some(s) = Scenario::builtin(name_or_path) {
            return s;
        }
        let path = std::path::Path::new(name_or_path);
        if path.extension().is_none_or(|e| e != "toml") && !path.exists() {
            let names: Vec<&str> = BUILTIN.iter().map(|(n, _)| *n).collect();
            return Err(ScenarioError::Input(format!(
                "unknown scenario '{name_or_path}': not a built-in ({}) nor a .toml file",
                names.join(", ")
            )));
        }
        let source = std::fs::read_to_string(path).map_err(|e| {
            ScenarioError::Input(format!("cannot read scenario {}: {e}", path.display()))
        })?;
        Scenario::from_toml(&source, &path.display().to_string())
    }

    /// The robots' wheel footprint `[2(L + r), 2(l + r)]`, m: the box drawn for each robot.
    pub fn footprint(&self) -> [f64; 2] {
        let b = self.drive.base();
        [
            2.0 * (b.half_length() + b.wheel_radius()),
            2.0 * (b.half_width() + b.wheel_radius()),
        ]
    }

    /// Number of robots `N`, the leader included.
    pub fn robots(&self) -> usize {
        self.names.len()
    }

    /// The parent index of each follower, `follows[i − 1]` for robot `i`.
    pub fn parent(&self, robot: usize) -> Option<usize> {
        robot
            .checked_sub(1)
            .and_then(|i| self.edges.get(i))
            .map(|e| e.parent())
    }

    /// The wheel-speed limit, rad/s, or `None` when saturation is off.
    pub fn wheel_limit(&self) -> Option<f64> {
        self.drive.limit()
    }

    /// The scenario's name.
    pub fn name(&self) -> &str {
        &self.file.name
    }

    /// Revalidated after changing its file with `edit` (overrides from the CLI or Python).
    pub fn with(
        &self,
        edit: impl FnOnce(&mut ScenarioFile) -> Result<(), ScenarioError>,
    ) -> Result<Scenario, ScenarioError> {
        let mut file = self.file.clone();
        edit(&mut file)?;
        file.validate()
    }

    /// This scenario as a run asks for it: keyed overrides applied (see
    /// [`ScenarioFile::apply_override`]; `mode` first, so that `d_bar` and `alpha_bar` apply to
    /// the new formation), then the duration, period and noise switch; revalidated. The one
    /// path of the CLI's `run` and `sweep` and of Python's keyword arguments.
    pub fn configured(&self, options: &RunOptions) -> Result<Scenario, ScenarioError> {
        // Nothing asked: the scenario as it is (validating a 10,000-robot file again costs
        // about 12 ms; the answer would be this one).
        if options.overrides.is_empty()
            && options.duration.is_none()
            && options.period.is_none()
            && (options.noise || !self.noise.enabled)
        {
            return Ok(self.clone());
        }
        let mut edits: Vec<&(String, toml::Value)> = options.overrides.iter().collect();
        edits.sort_by_key(|(k, _)| k != "mode");
        self.with(|f| {
            for (k, v) in edits {
                f.apply_override(k, v.clone())?;
            }
            if let Some(d) = options.duration {
                f.duration_secs = d;
            }
            if let Some(p) = options.period {
                f.period_secs = p;
            }
            if !options.noise {
                f.noise.enabled = false;
            }
            Ok(())
        })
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

/// A time for a message: as written for everyday values, in scientific notation for the tiny
/// and the huge (`1e-308`, not three hundred zeros).
fn seconds(x: f64) -> String {
    if x == 0.0 || (1e-4..1e16).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}
