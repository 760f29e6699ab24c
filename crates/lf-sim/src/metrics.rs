//! The run summary: final errors and settling times of the true formation error (with the
//! measured error the law used beside them, and the measurement noise it carried), the
//! Theorem 2 and Corollary 4 residuals, the closest approach, wheel-speed peaks.

use crate::scenario::Scenario;
use crate::sim::Run;
use lf_control::{Frame, Sample, Stop};
use lf_core::{Edge, FormationKind, Pose, Relative, rigid_body_offset};
use std::collections::VecDeque;

/// Settling tolerances for `[e_d, e_α, e_θ]` (m, rad, rad): 1 cm and about 2.9°.
pub const SETTLING_TOLERANCE: [f64; 3] = [0.01, 0.05, 0.05];

/// Window for the rigid-body spread when the path has no lap time (a line), s.
const DEFAULT_WINDOW_SECS: f64 = 20.0;

/// The true formation error of an edge: `η` of the true poses of `parent` and `child`
/// (eq. (2): `d`, `α = θ_F − atan2(y_p − y_F, x_p − x_F)` wrapped, `θ_F`) minus the edge's
/// `η*` evaluated as the law evaluates it, but from the parent's true heading (and its
/// commanded `ω`, which only moves `η̇*`), angles wrapped. NaN if the two coincide. Computed
/// with one `atan2` rather than the law's geometry (two `sincos` more), since a summary
/// evaluates it on every edge of every sample; the two agree to the last bits (1e-15).
pub fn true_error(
    edge: &Edge<f64>,
    parent: &Pose<f64>,
    child: &Pose<f64>,
    parent_omega: f64,
    t: f64,
) -> Relative<f64> {
    use lf_core::Real as _;
    let reference = edge.formation().reference(t, parent.theta, parent_omega);
    let (dx, dy) = (parent.x - child.x, parent.y - child.y);
    let d = (dx * dx + dy * dy).sqrt();
    if d.is_nan() || d <= 0.0 {
        return Relative::new(f64::NAN, f64::NAN, f64::NAN);
    }
    let alpha = lf_core::wrap_angle(child.theta - dy.arctan2(dx));
    Relative::new(d, alpha, child.theta).error_from(&reference.eta)
}

/// Every edge's [`true_error`] in a frame, in robot index order.
pub fn true_errors<'a>(
    edges: &'a [Edge<f64>],
    f: &'a Frame<'_>,
) -> impl Iterator<Item = Relative<f64>> + 'a {
    edges.iter().enumerate().map(move |(i, e)| {
        let p = e.parent();
        match (f.truth.get(p), f.truth.get(i + 1), f.commands.get(p)) {
            (Some(parent), Some(child), Some(u)) => {
                true_error(e, parent, child, u.twist.omega, f.t)
            }
            _ => Relative::new(f64::NAN, f64::NAN, f64::NAN),
        }
    })
}

/// The measurement noise a run's errors carried: `e_measured − e_true` over every edge and
/// sample, per component (m, rad, rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseSeen {
    /// Root mean square.
    pub rms: [f64; 3],
    /// 95th percentile of the magnitude (exact up to [`NOISE_RESERVOIR`] values, of a
    /// uniform sample of them beyond).
    pub p95: [f64; 3],
    /// Values summed (edges × samples).
    pub count: usize,
}

/// Values of `|e_measured − e_true|` kept per component for the p95: a fixed-size uniform
/// sample (reservoir) with a deterministic stream, so memory does not grow with the run.
pub const NOISE_RESERVOIR: usize = 8192;

/// One follower's edge in a summary.
#[derive(Debug, Clone, PartialEq)]
pub struct EdgeSummary {
    /// The follower's index.
    pub robot: usize,
    /// The true error `e_true` ([`true_error`]) at the last sample.
    pub final_error: Relative<f64>,
    /// Per component, the first sample time after which `|e_true|` stays within
    /// [`SETTLING_TOLERANCE`] to the end; `None` if it is outside at the end.
    pub settling_secs: [Option<f64>; 3],
    /// The measured error the law used, at the last sample.
    pub measured_final_error: Relative<f64>,
    /// Settling of the measured error (noise restarts it; for comparison only).
    pub measured_settling_secs: [Option<f64>; 3],
    /// Rigid body: largest distance of the follower's position in its parent's frame from its
    /// mean over the window, mm (the Theorem 2 residual of this edge).
    pub rigid_body_spread_mm: Option<f64>,
    /// Rigid body: distance of that mean from `[−d̄ cos ᾱ, d̄ sin ᾱ]`, mm.
    pub rigid_body_offset_error_mm: Option<f64>,
    /// Marching: distance of the follower from `(x_p − d̄, y_p)` at the end, mm.
    pub marching_residual_mm: Option<f64>,
}

/// The closest two robots came, true poses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Approach {
    /// Their distance, m.
    pub distance: f64,
    /// The two robots' indices, smaller first.
    pub pair: (usize, usize),
    /// When, s.
    pub t: f64,
}

/// What `lf run` prints, and what Python's run object carries.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Robot names in index order.
    pub names: Vec<String>,
    /// The parent index of each follower (`parents[i − 1]` for robot `i`).
    pub parents: Vec<usize>,
    /// Samples recorded.
    pub samples: usize,
    /// Time of the last sample, s.
    pub end_secs: f64,
    /// The window of the rigid-body statistics, s (the last lap), when any edge is rigid.
    pub window_secs: Option<f64>,
    /// Per follower, in index order.
    pub edges: Vec<EdgeSummary>,
    /// Every edge rigid (Theorem 2 on the whole tree): each robot's position in robot 0's
    /// frame over the window, the largest spread from its mean, mm, and whose.
    pub formation_spread_mm: Option<(f64, usize)>,
    /// The closest approach of any two robots (not only parent and child).
    pub closest: Option<Approach>,
    /// The noise in the measured errors (`None` without samples).
    pub noise: Option<NoiseSeen>,
    /// Largest wheel speed of each robot, rad/s.
    pub peak_wheel: Vec<f64>,
    /// The limit, rad/s, if saturation is on.
    pub wheel_limit: Option<f64>,
    /// Samples in which each robot's twist was scaled.
    pub saturated: Vec<usize>,
    /// Why the run ended early, if it did.
    pub stop: Option<Stop>,
    /// The signal that ended the run early (`SIGINT`, `SIGTERM`), if one did.
    pub interrupted: Option<&'static str>,
    /// Which poses the numbers come from.
    pub poses: Poses,
    /// What the safety filter did, in a run with `[safety]`.
    pub safety: Option<SafetySeen>,
}

/// What the safety filter between robots did over a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetySeen {
    /// Samples in which it changed at least one robot's twist.
    pub active_samples: usize,
    /// The separation asked for, m.
    pub separation: f64,
    /// What the filter added to it for the measurement, m.
    pub margin: f64,
    /// Deadlocks declared (a robot held still against its law for a second).
    pub deadlocks: usize,
    /// Samples in which some robot kept right to break one.
    pub breaking_samples: usize,
}

/// `p` in the frame of `of`, `R(θ)ᵀ (p − p_of)`, m.
fn in_frame_of(of: &Pose<f64>, p: &Pose<f64>) -> [f64; 2] {
    in_turned_frame(of, of.theta.sin_cos(), p)
}

/// [`in_frame_of`] with `of.theta.sin_cos()` given (computed once a pose, not once a use).
fn in_turned_frame(of: &Pose<f64>, (sin, cos): (f64, f64), p: &Pose<f64>) -> [f64; 2] {
    let (dx, dy) = (p.x - of.x, p.y - of.y);
    [cos * dx + sin * dy, -sin * dx + cos * dy]
}

/// The follower's position in the leader's frame, `R(θ_L)ᵀ (p_F − p_L)`, true poses, m.
pub fn follower_in_leader_frame(s: &Sample) -> [f64; 2] {
    in_frame_of(&s.leader, &s.follower)
}

/// Largest distance from the mean of `points`, and the mean (the Theorem 2 statistics): the
/// definition [`Summarizer`]'s two-pass `tail_spreads` is tested against.
#[cfg(test)]
fn spread(points: &[[f64; 2]]) -> (f64, [f64; 2]) {
    let n = points.len() as f64;
    let mean = points
        .iter()
        .fold([0.0, 0.0], |m, p| [m[0] + p[0] / n, m[1] + p[1] / n]);
    let s = points
        .iter()
        .map(|p| (p[0] - mean[0]).hypot(p[1] - mean[1]))
        .fold(0.0, f64::max);
    (s, mean)
}

/// Settled from the first sample of the final run of samples within tolerance.
fn settle(slot: &mut [Option<f64>; 3], e: &Relative<f64>, t: f64) {
    for ((s, v), tol) in slot.iter_mut().zip(e.to_array()).zip(SETTLING_TOLERANCE) {
        // NaN (coincident robots) counts as outside.
        let within = v.abs() <= tol;
        if !within {
            *s = None;
        } else if s.is_none() {
            *s = Some(t);
        }
    }
}

/// A well-mixed 64-bit hash (SplitMix64's finalizer): the reservoir's deterministic stream.
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The 95th percentile of `values` (the smallest value at or above 95 % of them).
fn p95(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v = values.to_vec();
    let k = ((0.95 * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1;
    let (_, x, _) = v.select_nth_unstable_by(k, f64::total_cmp);
    *x
}

/// Of two `(value, robot)`, the larger value, the first on a tie (for `Iterator::reduce`).
fn first_largest(a: (f64, usize), b: (f64, usize)) -> (f64, usize) {
    if a.0 >= b.0 { a } else { b }
}

/// Robot-samples kept for the rigid-body statistics before the window is thinned.
const TAIL_BUDGET: usize = 1 << 22;

/// Which poses a summary's numbers come from, as its text says it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Poses {
    /// The simulator's true poses.
    #[default]
    True,
    /// A real run's measured poses: the motion capture's are the only ones.
    Measured,
}

impl Poses {
    /// `true` or `measured`.
    pub fn word(self) -> &'static str {
        match self {
            Poses::True => "true",
            Poses::Measured => "measured",
        }
    }
}

impl std::fmt::Display for Poses {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} poses", self.word())
    }
}

/// Builds a [`Summary`] one frame at a time, in memory bounded by one lap (the CLI streams
/// long runs through it; [`Summary::of`] feeds it a finished run).
#[derive(Debug, Clone)]
pub struct Summarizer {
    /// Which poses the frames' numbers are (the summary says it).
    poses: Poses,
    names: Vec<String>,
    parents: Vec<usize>,
    kinds: Vec<FormationKind<f64>>,
    any_rigid: bool,
    all_rigid: bool,
    window_secs: f64,
    /// Keep every `stride`-th frame in the tail (1 unless N × window is large).
    stride: usize,
    wheel_limit: Option<f64>,
    samples: usize,
    end_secs: f64,
    edge_defs: Vec<Edge<f64>>,
    final_errors: Vec<Relative<f64>>,
    measured_final_errors: Vec<Relative<f64>>,
    last_truth: Vec<Pose<f64>>,
    settling: Vec<[Option<f64>; 3]>,
    measured_settling: Vec<[Option<f64>; 3]>,
    noise_sq: [f64; 3],
    noise_count: usize,
    noise_sample: [Vec<f64>; 3],
    peaks: Vec<f64>,
    saturated: Vec<usize>,
    closest: Option<Approach>,
    pairs: crate::closest::Closest,
    motion: crate::closest::MotionBound,
    safety: Option<SafetySeen>,
    /// Times and true poses (N per time) over the last window, for rigid formations.
    tail_t: VecDeque<f64>,
    tail: VecDeque<Pose<f64>>,
}

impl Summarizer {
    /// Ready for the frames of a run of `scenario`.
    pub fn new(scenario: &Scenario) -> Self {
        let n = scenario.robots();
        let window_secs = scenario.path.lap_secs().unwrap_or(DEFAULT_WINDOW_SECS);
        let kinds: Vec<_> = scenario
            .edges
            .iter()
            .map(|e| *e.formation().kind())
            .collect();
        let rigid = |k: &FormationKind<f64>| matches!(k, FormationKind::RigidBody { .. });
        let any_rigid = kinds.iter().any(rigid);
        let window_samples = (window_secs / scenario.period_secs) as usize + 2;
        let stride = (window_samples * n).div_ceil(TAIL_BUDGET).max(1);
        let capacity = if any_rigid {
            (window_samples / stride + 1) * n
        } else {
            0
        };
        Self {
            names: scenario.names.clone(),
            parents: scenario.edges.iter().map(|e| e.parent()).collect(),
            all_rigid: any_rigid && kinds.iter().all(rigid),
            any_rigid,
            kinds,
            window_secs,
            stride,
            wheel_limit: scenario.wheel_limit(),
            samples: 0,
            end_secs: 0.0,
            edge_defs: scenario.edges.clone(),
            final_errors: vec![Relative::default(); n - 1],
            measured_final_errors: vec![Relative::default(); n - 1],
            last_truth: Vec::with_capacity(n),
            settling: vec![[None; 3]; n - 1],
            measured_settling: vec![[None; 3]; n - 1],
            noise_sq: [0.0; 3],
            noise_count: 0,
            noise_sample: std::array::from_fn(|_| Vec::with_capacity(NOISE_RESERVOIR.min(1 << 10))),
            peaks: vec![0.0; n],
            saturated: vec![0; n],
            closest: None,
            pairs: crate::closest::Closest::default(),
            motion: crate::closest::MotionBound::default(),
            safety: scenario.safety.map(|s| SafetySeen {
                active_samples: 0,
                separation: s.separation,
                margin: s.margin,
                deadlocks: 0,
                breaking_samples: 0,
            }),
            tail_t: VecDeque::with_capacity(capacity / n.max(1) + 1),
            tail: VecDeque::with_capacity(capacity),
            poses: Poses::True,
        }
    }

    /// The summarizer of a real run of `scenario`, whose frames' measured poses are the only
    /// poses: its summary says so, and has no noise figures (no truth to measure them by).
    pub fn of_measured(scenario: &Scenario) -> Self {
        Self {
            poses: Poses::Measured,
            ..Self::new(scenario)
        }
    }

    /// Takes the next frame.
    pub fn push(&mut self, f: &Frame<'_>) {
        let n = f.robots();
        self.samples += 1;
        if let Some(s) = &mut self.safety {
            s.active_samples += usize::from(f.safety.filtered > 0);
            s.deadlocks += f.safety.deadlocks;
            s.breaking_samples += usize::from(!f.safety.breaking.is_empty());
        }
        self.end_secs = f.t;
        for (i, (edge, truth)) in f
            .edges
            .iter()
            .zip(true_errors(&self.edge_defs, f))
            .enumerate()
        {
            if let (Some(s), Some(m), Some(last), Some(last_m)) = (
                self.settling.get_mut(i),
                self.measured_settling.get_mut(i),
                self.final_errors.get_mut(i),
                self.measured_final_errors.get_mut(i),
            ) {
                settle(s, &truth, f.t);
                settle(m, &edge.error, f.t);
                *last = truth;
                *last_m = edge.error;
            }
            let diff = [
                edge.error.distance - truth.distance,
                lf_core::wrap_angle(edge.error.alpha - truth.alpha),
                lf_core::wrap_angle(edge.error.theta_f - truth.theta_f),
            ];
            if diff.iter().all(|d| d.is_finite()) {
                let n = self.noise_count;
                // Algorithm R with a counter-based stream: the same run keeps the same values.
                let slot = if n < NOISE_RESERVOIR {
                    Some(n)
                } else {
                    let j = (splitmix64(n as u64) % (n as u64 + 1)) as usize;
                    (j < NOISE_RESERVOIR).then_some(j)
                };
                for (c, d) in diff.iter().enumerate() {
                    self.noise_sq[c] += d * d;
                    let sample = &mut self.noise_sample[c];
                    match slot {
                        Some(j) if j < sample.len() => sample[j] = d.abs(),
                        Some(_) => sample.push(d.abs()),
                        None => {}
                    }
                }
                self.noise_count += 1;
            }
        }
        let peak = |w: &[f64; 4]| w.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        for ((p, c), u) in self
            .peaks
            .iter_mut()
            .zip(&mut self.saturated)
            .zip(f.commands)
        {
            *p = p.max(peak(&u.wheels));
            *c += usize::from(u.acted);
        }
        // A sample whose pairs are all provably at least the closest approach so far apart
        // cannot change it (a later equal distance does not replace an earlier one).
        let cannot_beat = |c: &Approach| self.motion.lower_bound(f.truth) >= c.distance;
        let beaten = !self.closest.as_ref().is_some_and(cannot_beat);
        if beaten && let Some((distance, i, j)) = self.pairs.closest(f.truth) {
            self.motion.reset(f.truth, distance);
            if self.closest.is_none_or(|c| distance < c.distance) {
                self.closest = Some(Approach {
                    distance,
                    pair: (i, j),
                    t: f.t,
                });
            }
        }
        if self.any_rigid && (self.samples - 1).is_multiple_of(self.stride) {
            self.tail_t.push_back(f.t);
            self.tail.extend(f.truth.iter().copied());
            while self
                .tail_t
                .front()
                .is_some_and(|t| *t < f.t - self.window_secs)
            {
                self.tail_t.pop_front();
                self.tail.drain(..n);
            }
        }
        self.last_truth.clear();
        self.last_truth.extend_from_slice(f.truth);
    }

    /// For each `(of, child)`: [`spread`] of robot `child`'s true positions over the window
    /// in the frame of robot `of`. Two passes along the window for all pairs at once (the
    /// window is sample-major, and one pair at a time strides through all of it), each
    /// pair's sums in the order `spread` takes them, so the figures are its to the last bit;
    /// each sample's headings of the robots some pair is seen from turned into `sin_cos` once,
    /// not once a use.
    fn tail_spreads(&self, pairs: &[(usize, usize)]) -> Vec<(f64, [f64; 2])> {
        let n = self.names.len();
        let count = self.tail_t.len() as f64;
        let mut turns = vec![(0.0, 1.0); n];
        let mut turned = vec![false; n];
        for &(of, _) in pairs {
            if let Some(t) = turned.get_mut(of) {
                *t = true;
            }
        }
        let mut out = vec![(0.0_f64, [0.0_f64; 2]); pairs.len()];
        let (front, back) = self.tail.as_slices();
        let pose = |g: usize| {
            front
                .get(g)
                .or_else(|| back.get(g.wrapping_sub(front.len())))
        };
        for pass in 0..2 {
            for k in 0..self.tail_t.len() {
                for (i, t) in turns.iter_mut().enumerate() {
                    if turned.get(i) == Some(&true)
                        && let Some(p) = pose(k * n + i)
                    {
                        *t = p.theta.sin_cos();
                    }
                }
                for (&(of, child), (s, m)) in pairs.iter().zip(out.iter_mut()) {
                    let (Some(p), Some(c), Some(turn)) =
                        (pose(k * n + of), pose(k * n + child), turns.get(of))
                    else {
                        continue;
                    };
                    let q = in_turned_frame(p, *turn, c);
                    if pass == 0 {
                        *m = [m[0] + q[0] / count, m[1] + q[1] / count];
                    } else {
                        let (dx, dy) = (q[0] - m[0], q[1] - m[1]);
                        // Only a point within rounding of the largest so far can be the
                        // largest by `hypot`: the others are passed over without one.
                        if dx * dx + dy * dy >= *s * *s * (1.0 - 1e-12) {
                            *s = s.max(dx.hypot(dy));
                        }
                    }
                }
            }
        }
        out
    }

    /// The summary of the frames so far; `stop` is why the run ended early, if it did.
    pub fn finish(&self, stop: Option<Stop>) -> Summary {
        let mut edges = Vec::with_capacity(self.kinds.len());
        // The rigid edges' spreads (child in its parent's frame), then, for a rigid formation,
        // every robot's in the leader's frame.
        let mut pairs: Vec<(usize, usize)> = Vec::new();
        if self.samples > 0 {
            for (i, kind) in self.kinds.iter().enumerate() {
                if matches!(kind, FormationKind::RigidBody { .. }) {
                    pairs.push((self.parents.get(i).copied().unwrap_or(0), i + 1));
                }
            }
            if self.all_rigid {
                pairs.extend((1..self.names.len()).map(|i| (0, i)));
            }
        }
        let spreads = self.tail_spreads(&pairs);
        let mut rigid_spreads = spreads.iter();
        for (i, kind) in self.kinds.iter().enumerate() {
            let (robot, parent) = (i + 1, self.parents.get(i).copied().unwrap_or(0));
            let mut e = EdgeSummary {
                robot,
                final_error: self.final_errors.get(i).copied().unwrap_or_default(),
                settling_secs: self.settling.get(i).copied().unwrap_or([None; 3]),
                measured_final_error: self
                    .measured_final_errors
                    .get(i)
                    .copied()
                    .unwrap_or_default(),
                measured_settling_secs: self.measured_settling.get(i).copied().unwrap_or([None; 3]),
                rigid_body_spread_mm: None,
                rigid_body_offset_error_mm: None,
                marching_residual_mm: None,
            };
            match (*kind, self.samples > 0) {
                (FormationKind::RigidBody { distance, angle }, true) => {
                    let (s, mean) = rigid_spreads.next().copied().unwrap_or_default();
                    let [ox, oy] = rigid_body_offset(distance, angle);
                    e.rigid_body_spread_mm = Some(s * 1e3);
                    e.rigid_body_offset_error_mm = Some((mean[0] - ox).hypot(mean[1] - oy) * 1e3);
                }
                (FormationKind::Marching { distance }, true) => {
                    if let (Some(p), Some(c)) =
                        (self.last_truth.get(parent), self.last_truth.get(robot))
                    {
                        e.marching_residual_mm =
                            Some((c.x - (p.x - distance)).hypot(c.y - p.y) * 1e3);
                    }
                }
                _ => {}
            }
            edges.push(e);
        }
        let formation_spread_mm = (self.all_rigid && self.samples > 0)
            .then(|| {
                rigid_spreads
                    .zip(1..self.names.len())
                    .map(|((s, _), i)| (s * 1e3, i))
                    .reduce(first_largest)
            })
            .flatten();
        Summary {
            names: self.names.clone(),
            parents: self.parents.clone(),
            samples: self.samples,
            end_secs: self.end_secs,
            window_secs: (self.any_rigid && self.samples > 0).then_some(self.window_secs),
            edges,
            formation_spread_mm,
            closest: self.closest,
            noise: (self.noise_count > 0 && self.poses == Poses::True).then(|| NoiseSeen {
                rms: self.noise_sq.map(|s| (s / self.noise_count as f64).sqrt()),
                p95: [0, 1, 2].map(|c| p95(&self.noise_sample[c])),
                count: self.noise_count,
            }),
            peak_wheel: self.peaks.clone(),
            wheel_limit: self.wheel_limit,
            saturated: self.saturated.clone(),
            stop,
            interrupted: None,
            poses: self.poses,
            safety: self.safety,
        }
    }
}

/// The worst over a formation's edges, computed once for the JSON, the text report and the
/// sweep's columns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Worst {
    /// The largest `|e|` of each component at the end (`e_d`, `e_α`, `e_θ`).
    pub final_error: [f64; 3],
    /// The latest settling time of each component; `None` if an edge never settled.
    pub settling_secs: [Option<f64>; 3],
    /// Edges whose every component settled.
    pub edges_settled: usize,
    /// The largest Theorem 2 spread (mm) and its robot, over the rigid-body edges.
    pub rigid_body_spread_mm: Option<(f64, usize)>,
    /// The largest Corollary 4 residual (mm) and its robot, over the marching edges.
    pub marching_residual_mm: Option<(f64, usize)>,
}

impl Summary {
    /// Summarizes a finished run.
    pub fn of(run: &Run) -> Summary {
        let mut summarizer = Summarizer::new(&run.scenario);
        for f in run.frames() {
            summarizer.push(&f);
        }
        summarizer.finish(run.stop.clone())
    }

    /// The worst over the edges: a formation's figures (the pair's are its one edge's).
    pub fn worst(&self) -> Worst {
        let edges = &self.edges;
        let largest = |f: fn(&EdgeSummary) -> Option<f64>| {
            edges
                .iter()
                .filter_map(|e| f(e).map(|s| (s, e.robot)))
                .reduce(first_largest)
        };
        Worst {
            final_error: [0, 1, 2].map(|c| {
                edges
                    .iter()
                    .map(|e| e.final_error.to_array()[c].abs())
                    .fold(0.0, f64::max)
            }),
            settling_secs: [0, 1, 2].map(|c| {
                edges
                    .iter()
                    .map(|e| e.settling_secs[c])
                    .try_fold(0.0, |m: f64, s| s.map(|s| m.max(s)))
            }),
            edges_settled: edges
                .iter()
                .filter(|e| e.settling_secs.iter().all(Option::is_some))
                .count(),
            rigid_body_spread_mm: largest(|e| e.rigid_body_spread_mm),
            marching_residual_mm: largest(|e| e.marching_residual_mm),
        }
    }

    /// The first follower's edge: the whole formation of a two-robot run.
    pub fn first_edge(&self) -> Option<&EdgeSummary> {
        self.edges.first()
    }

    fn name(&self, i: usize) -> &str {
        self.names.get(i).map_or("?", String::as_str)
    }

    /// The summary as JSON (the MCAP's `summary` metadata and Python's `Run.summary`). The
    /// keys of the two-robot summary (`final_error`, `settling_secs`, …, `peak_wheel_leader`,
    /// `saturated_follower`) are the pair's, `null` for a formation of more robots; `robots`,
    /// `edges` (one object per follower), `worst_final_error`, `worst_settling_secs` (per
    /// component over the edges, `null` if one never settled), `edges_settled`,
    /// `worst_rigid_body_spread_mm`, `worst_marching_residual_mm`, `formation_spread_mm`,
    /// `closest_approach`, `peak_wheel` and `saturated` (per robot) describe any formation.
    pub fn to_json(&self) -> serde_json::Value {
        // The pair's keys describe the paper's pair only; a formation's are its own.
        let first = self.first_edge().filter(|_| self.names.len() == 2);
        let pair = |v: Option<&f64>| v.filter(|_| self.names.len() == 2).copied();
        let count = |v: Option<&usize>| v.filter(|_| self.names.len() == 2).copied();
        let worst = self.worst();
        let edges: Vec<_> = self
            .edges
            .iter()
            .map(|e| {
                serde_json::json!({
                    "robot": self.name(e.robot),
                    "final_error": e.final_error.to_array(),
                    "settling_secs": e.settling_secs,
                    "measured_final_error": e.measured_final_error.to_array(),
                    "measured_settling_secs": e.measured_settling_secs,
                    "rigid_body_spread_mm": e.rigid_body_spread_mm,
                    "rigid_body_offset_error_mm": e.rigid_body_offset_error_mm,
                    "marching_residual_mm": e.marching_residual_mm,
                })
            })
            .collect();
        let mut json = serde_json::json!({
            "samples": self.samples,
            "end_secs": self.end_secs,
            "final_error": first.map(|e| e.final_error.to_array()),
            "settling_secs": first.map(|e| e.settling_secs),
            "measured_final_error": first.map(|e| e.measured_final_error.to_array()),
            "measured_settling_secs": first.map(|e| e.measured_settling_secs),
            "noise": self.noise.map(|n| serde_json::json!({
                "rms": n.rms, "p95": n.p95, "count": n.count,
            })),
            "settling_tolerance": SETTLING_TOLERANCE,
            "window_secs": self.window_secs,
            "rigid_body_spread_mm": first.and_then(|e| e.rigid_body_spread_mm),
            "rigid_body_offset_error_mm": first.and_then(|e| e.rigid_body_offset_error_mm),
            "marching_residual_mm": first.and_then(|e| e.marching_residual_mm),
            "peak_wheel_leader": pair(self.peak_wheel.first()),
            "peak_wheel_follower": pair(self.peak_wheel.get(1)),
            "wheel_limit": self.wheel_limit,
            "saturated_leader": count(self.saturated.first()),
            "saturated_follower": count(self.saturated.get(1)),
            "robots": self.names,
            "edges": edges,
            "worst_final_error": worst.final_error,
            "worst_settling_secs": worst.settling_secs,
            "edges_settled": worst.edges_settled,
            "worst_rigid_body_spread_mm": worst.rigid_body_spread_mm.map(|(s, _)| s),
            "worst_marching_residual_mm": worst.marching_residual_mm.map(|(s, _)| s),
            "peak_wheel": self.peak_wheel,
            "saturated": self.saturated,
            "formation_spread_mm": self.formation_spread_mm.map(|(s, _)| s),
            "formation_spread_robot": self.formation_spread_mm.map(|(_, i)| self.name(i)),
            "closest_approach": self.closest.map(|c| serde_json::json!({
                "distance_m": c.distance,
                "robots": [self.name(c.pair.0), self.name(c.pair.1)],
                "t": c.t,
            })),
            "stop": self.stop.as_ref().map(|s| s.to_string()),
            "interrupted": self.interrupted,
        });
        // Only with `[safety]`: every other run's summary keeps its keys.
        if let (Some(s), Some(map)) = (&self.safety, json.as_object_mut()) {
            map.insert(
                "safety".into(),
                serde_json::json!({
                    "active_samples": s.active_samples,
                    "separation_m": s.separation,
                    "margin_m": s.margin,
                    "closest_approach_m": self.closest.map(|c| c.distance),
                    "deadlocks": s.deadlocks,
                    "breaking_samples": s.breaking_samples,
                }),
            );
        }
        json
    }

    /// Writes the summary; `verbose` lists every edge of a large formation.
    pub fn write(&self, f: &mut impl std::fmt::Write, verbose: bool) -> std::fmt::Result {
        writeln!(
            f,
            "samples           {} (t = 0 … {:.3} s)",
            self.samples, self.end_secs
        )?;
        if self.names.len() == 2 {
            if let Some(e) = self.first_edge() {
                self.write_pair(f, e)?;
            }
        } else {
            self.write_edges(f, verbose)?;
        }
        if let Some(n) = &self.noise
            // Noise off leaves the two formulas' last bits (below 1e-12): nothing to report.
            && n.rms.iter().any(|r| *r > 1e-12)
        {
            writeln!(
                f,
                "noise             measured − true error: e_d RMS {:.2} mm, p95 {:.2} mm; e_alpha RMS {:.2} mrad, p95 {:.2} mrad; e_theta RMS {:.2} mrad, p95 {:.2} mrad",
                n.rms[0] * 1e3,
                n.p95[0] * 1e3,
                n.rms[1] * 1e3,
                n.p95[1] * 1e3,
                n.rms[2] * 1e3,
                n.p95[2] * 1e3
            )?;
        }
        if let Some(c) = &self.closest {
            writeln!(
                f,
                "closest approach  {:.4} m between {} and {} at t = {:.2} s (any two robots, {})",
                c.distance,
                self.name(c.pair.0),
                self.name(c.pair.1),
                c.t,
                self.poses
            )?;
        }
        self.write_safety(f)?;
        self.write_wheels(f)?;
        if let Some(stop) = &self.stop {
            writeln!(f, "stopped early     {stop}")?;
        }
        if let Some(signal) = self.interrupted {
            writeln!(
                f,
                "interrupted       by {signal} after {} samples (t = {:.3} s); the logs hold them all",
                self.samples, self.end_secs
            )?;
        }
        Ok(())
    }

    /// The safety filter's lines, with `[safety]`.
    fn write_safety(&self, f: &mut impl std::fmt::Write) -> std::fmt::Result {
        if let Some(s) = &self.safety {
            writeln!(
                f,
                "safety: active in {} samples, closest approach {} m (separation {} m)",
                s.active_samples,
                self.closest
                    .map_or("-".to_string(), |c| format!("{:.4}", c.distance)),
                s.separation
            )?;
            if s.deadlocks > 0 {
                writeln!(
                    f,
                    "deadlocks         {} declared (a robot held still against its law for {} s); {}",
                    s.deadlocks,
                    lf_core::safety::Deadlock::DETECT_SECS,
                    if s.breaking_samples > 0 {
                        format!("broken by keeping right in {} samples", s.breaking_samples)
                    } else {
                        "waited (deadlock = \"wait\")".to_string()
                    }
                )?;
            }
        }
        Ok(())
    }

    /// The wheels' line: their peak speeds and saturated samples.
    fn write_wheels(&self, f: &mut impl std::fmt::Write) -> std::fmt::Result {
        let limit = self
            .wheel_limit
            .map_or("no limit".to_string(), |l| format!("limit {l:.2} rad/s"));
        if self.names.len() == 2 {
            writeln!(
                f,
                "wheels            peak leader {:.2} rad/s, follower {:.2} rad/s ({limit}); saturated samples: leader {}, follower {}",
                self.peak_wheel.first().unwrap_or(&0.0),
                self.peak_wheel.get(1).unwrap_or(&0.0),
                self.saturated.first().unwrap_or(&0),
                self.saturated.get(1).unwrap_or(&0)
            )?;
        } else {
            let (peak, who) = self
                .peak_wheel
                .iter()
                .enumerate()
                .fold((0.0_f64, 0), |m, (i, p)| if *p > m.0 { (*p, i) } else { m });
            let saturated: usize = self.saturated.iter().sum();
            let robots_saturated = self.saturated.iter().filter(|c| **c > 0).count();
            writeln!(
                f,
                "wheels            peak {peak:.2} rad/s ({}) ({limit}); saturated samples: {saturated} over {robots_saturated} of {} robots",
                self.name(who),
                self.names.len()
            )?;
        }
        Ok(())
    }

    fn write_pair(&self, f: &mut impl std::fmt::Write, e: &EdgeSummary) -> std::fmt::Result {
        let (r, m) = (e.final_error, e.measured_final_error);
        writeln!(
            f,
            "final error       {}: e_d = {:+.6} m, e_alpha = {:+.6} rad, e_theta = {:+.6} rad",
            self.poses, r.distance, r.alpha, r.theta_f
        )?;
        writeln!(
            f,
            "                  measured (what the law used): e_d = {:+.6} m, e_alpha = {:+.6} rad, e_theta = {:+.6} rad",
            m.distance, m.alpha, m.theta_f
        )?;
        let settle = |v: Option<f64>| v.map_or("not settled".to_string(), |t| format!("{t:.2} s"));
        writeln!(
            f,
            "settling          {}: e_d {} (|e| ≤ {} m), e_alpha {} (≤ {} rad), e_theta {} (≤ {} rad)",
            self.poses,
            settle(e.settling_secs[0]),
            SETTLING_TOLERANCE[0],
            settle(e.settling_secs[1]),
            SETTLING_TOLERANCE[1],
            settle(e.settling_secs[2]),
            SETTLING_TOLERANCE[2]
        )?;
        if let (Some(spread), Some(offset), Some(w)) = (
            e.rigid_body_spread_mm,
            e.rigid_body_offset_error_mm,
            self.window_secs,
        ) {
            writeln!(
                f,
                "theorem 2         {}: follower in leader frame over the last {w:.1} s: spread {spread:.4} mm, mean off target {offset:.4} mm",
                self.poses
            )?;
        }
        if let Some(r) = e.marching_residual_mm {
            writeln!(
                f,
                "corollary 4       {}: follower from (x_L − d̄, y_L) at the end: {r:.4} mm",
                self.poses
            )?;
        }
        Ok(())
    }

    fn write_edges(&self, f: &mut impl std::fmt::Write, verbose: bool) -> std::fmt::Result {
        const WORST: usize = 5;
        let settle = |v: Option<f64>| v.map_or("never".to_string(), |t| format!("{t:.2}"));
        let worst_settling = |e: &EdgeSummary| {
            e.settling_secs
                .iter()
                .map(|s| s.unwrap_or(f64::INFINITY))
                .fold(0.0, f64::max)
        };
        let mut order: Vec<&EdgeSummary> = self.edges.iter().collect();
        order.sort_by(|a, b| worst_settling(b).total_cmp(&worst_settling(a)));
        let shown = if verbose {
            order.len()
        } else {
            WORST.min(order.len())
        };
        writeln!(
            f,
            "formation         {} robots, {} edges; {}",
            self.names.len(),
            self.edges.len(),
            if shown < order.len() {
                format!("the {shown} slowest to settle (--verbose for all)")
            } else {
                "every edge".to_string()
            }
        )?;
        writeln!(
            f,
            "  {:<12} {:<12} {:>32}   {:>26}   residual",
            "",
            "",
            format!("final error ({})", self.poses),
            format!("settled at [s] ({})", self.poses.word())
        )?;
        writeln!(
            f,
            "  {:<12} {:<12} {:>10} {:>10} {:>10}   {:>8} {:>8} {:>8}   [mm]",
            "robot", "follows", "e_d [m]", "e_alpha", "e_theta", "e_d", "e_alpha", "e_theta"
        )?;
        for e in order.iter().take(shown) {
            let r = e.final_error;
            let residual = match (e.rigid_body_spread_mm, e.marching_residual_mm) {
                (Some(s), _) => format!("{s:.4} (thm 2)"),
                (_, Some(m)) => format!("{m:.4} (cor 4)"),
                _ => "-".to_string(),
            };
            writeln!(
                f,
                "  {:<12} {:<12} {:>+10.6} {:>+10.6} {:>+10.6}   {:>8} {:>8} {:>8}   {}",
                self.name(e.robot),
                self.parent_name(e.robot),
                r.distance,
                r.alpha,
                r.theta_f,
                settle(e.settling_secs[0]),
                settle(e.settling_secs[1]),
                settle(e.settling_secs[2]),
                residual
            )?;
        }
        let worst = self.worst();
        let settled = worst.edges_settled;
        writeln!(
            f,
            "edges settled     {settled} of {} (every |e| within {:?} to the end)",
            self.edges.len(),
            SETTLING_TOLERANCE
        )?;
        if let (Some((s, i)), Some(w)) = (worst.rigid_body_spread_mm, self.window_secs) {
            writeln!(
                f,
                "theorem 2         worst edge: {} in {}'s frame over the last {w:.1} s, spread {s:.4} mm",
                self.name(i),
                self.parent_name(i)
            )?;
        }
        if let Some((s, i)) = worst.marching_residual_mm {
            writeln!(
                f,
                "corollary 4       worst edge: {} from (x_p − d̄, y_p) of {} at the end, {s:.4} mm",
                self.name(i),
                self.parent_name(i)
            )?;
        }
        if let (Some((s, i)), Some(w)) = (self.formation_spread_mm, self.window_secs) {
            writeln!(
                f,
                "rigid body        every robot in {}'s frame over the last {w:.1} s: worst spread {s:.4} mm ({})",
                self.name(0),
                self.name(i)
            )?;
        }
        Ok(())
    }

    fn parent_name(&self, robot: usize) -> &str {
        self.parents
            .get(robot.wrapping_sub(1))
            .map_or("?", |&p| self.name(p))
    }
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.write(f, false)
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

#[cfg(test)]
mod tests {
    use super::*;
    use lf_core::{Pose, Twist};

    use lf_core::{EdgeState, Saturated};

    #[test]
    fn the_window_spreads_are_each_pairs_spread_bit_for_bit() {
        let s = crate::formations::lattice(4, 5, 0.4)
            .and_then(|f| f.validate())
            .expect("a lattice");
        let mut summary = Summarizer::new(&s);
        let mut sim = crate::Simulator::new(&s, 3).unwrap();
        while let Some(Ok(f)) = sim.step() {
            summary.push(&f);
        }
        let n = s.robots();
        let samples = summary.tail_t.len();
        assert!(samples > 100, "{samples}");
        let pairs: Vec<(usize, usize)> = (1..n)
            .map(|i| (summary.parents[i - 1], i))
            .chain((1..n).map(|i| (0, i)))
            .collect();
        for ((of, child), got) in pairs.iter().zip(summary.tail_spreads(&pairs)) {
            let points: Vec<[f64; 2]> = (0..samples)
                .map(|k| in_frame_of(&summary.tail[k * n + of], &summary.tail[k * n + child]))
                .collect();
            let want = spread(&points);
            assert_eq!(got.0.to_bits(), want.0.to_bits(), "{of} -> {child}");
            assert_eq!(
                got.1.map(f64::to_bits),
                want.1.map(f64::to_bits),
                "{of} -> {child}"
            );
        }
    }

    #[test]
    fn the_closest_approach_is_every_samples_every_pair_with_the_motion_bound() {
        for (name, s) in [
            (
                "lattice 9 x 9",
                crate::formations::lattice(9, 9, 0.4).and_then(|f| f.validate()),
            ),
            ("wedge5", crate::Scenario::load("wedge5")),
            ("experiment2", crate::Scenario::load("experiment2")),
        ] {
            let s = s.expect("a valid scenario");
            let run = crate::simulate(&s, 5);
            let mut want: Option<(f64, (usize, usize), f64)> = None;
            for f in run.frames() {
                for i in 0..f.truth.len() {
                    for j in i + 1..f.truth.len() {
                        let (a, b) = (f.truth[i], f.truth[j]);
                        let d = (a.x - b.x).hypot(a.y - b.y);
                        if want.is_none_or(|w| d < w.0) {
                            want = Some((d, (i, j), f.t));
                        }
                    }
                }
            }
            let got = Summary::of(&run).closest.map(|c| (c.distance, c.pair, c.t));
            assert_eq!(got, want, "{name}");
        }
    }

    const TRUTH: [Pose<f64>; 2] = [Pose::new(0.35, 0.0, 0.0), Pose::new(0.0, 0.0, 0.0)];

    fn frame_parts(t: f64, e_d: f64) -> ([Saturated<f64>; 2], [EdgeState<f64>; 1]) {
        let still = |wheels: [f64; 4], acted| Saturated {
            twist: Twist::default(),
            wheels,
            scale: 1.0,
            acted,
        };
        (
            [
                still([1.0, -3.0, 2.0, 0.0], t > 1.5),
                still([0.0; 4], false),
            ],
            [EdgeState {
                error: Relative::new(e_d, 0.0, 0.0),
                ..EdgeState::default()
            }],
        )
    }

    #[test]
    fn settling_is_the_start_of_the_final_stretch_within_tolerance() {
        let scenario = Scenario::builtin("experiment1").unwrap().unwrap();
        let run = |errors: &[f64]| {
            let mut s = Summarizer::new(&scenario);
            for (k, e) in errors.iter().enumerate() {
                let (commands, edges) = frame_parts(k as f64, *e);
                s.push(&Frame {
                    t: k as f64,
                    truth: &TRUTH,
                    measured: &TRUTH,
                    target: Pose::default(),
                    commands: &commands,
                    edges: &edges,
                    safety: Default::default(),
                });
            }
            s.finish(None)
        };
        // The measured error settles where the samples say; the true one (the follower sits
        // exactly at its place) from the first sample.
        let settling = |s: Summary| {
            assert_eq!(s.edges[0].settling_secs, [Some(0.0); 3]);
            s.edges[0].measured_settling_secs[0]
        };
        // Within 1 cm from t = 0 on: settled at the first sample.
        assert_eq!(settling(run(&[0.0, 0.001, 0.0])), Some(0.0));
        // Out, in, out, in, in: settled at t = 3, the start of the final stretch.
        assert_eq!(settling(run(&[0.5, 0.0, 0.02, 0.0, 0.0])), Some(3.0));
        // Out at the end: not settled.
        assert_eq!(settling(run(&[0.0, 0.0, 0.02])), None);
        let s = run(&[0.0, 0.0, 0.0]);
        assert_eq!((s.peak_wheel[0], s.saturated[0], s.samples), (3.0, 1, 3));
        // The follower sits 0.35 m behind the leader on its x axis: Theorem 2's ᾱ = 0 target.
        let e = &s.edges[0];
        assert!(
            e.rigid_body_offset_error_mm.unwrap() < 1e-9 && e.rigid_body_spread_mm.unwrap() < 1e-9
        );
        let c = s.closest.unwrap();
        assert_eq!((c.distance, c.pair, c.t), (0.35, (0, 1), 0.0));
    }
}
