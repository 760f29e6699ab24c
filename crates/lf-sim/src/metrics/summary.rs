//! What a summary holds: per edge, per robot, for the whole formation; the worst over the
//! edges, computed once.

use super::summarizer::Summarizer;
use crate::sim::Run;
use lf_control::Stop;
use lf_core::Relative;

/// Settling tolerances for `[e_d, e_α, e_θ]` (m, rad, rad): 1 cm and about 2.9°.
pub const SETTLING_TOLERANCE: [f64; 3] = [0.01, 0.05, 0.05];

/// One follower's edge in a summary.
#[derive(Debug, Clone, PartialEq)]
pub struct EdgeSummary {
    /// The follower's index.
    pub robot: usize,
    /// The true error `e_true` ([`lf_core::true_error`]) at the last sample.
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
    /// The window of the rigid-body statistics, s, when any edge is rigid: the last lap, or
    /// the whole run when it is shorter.
    pub window_secs: Option<f64>,
    /// Per follower, in index order.
    pub edges: Vec<EdgeSummary>,
    /// Every edge rigid (Theorem 2 on the whole tree): each robot's position in robot 0's
    /// frame over the window, the largest spread from its mean, mm, and whose.
    pub formation_spread_mm: Option<(f64, usize)>,
    /// The closest approach of any two robots (not only parent and child).
    pub closest: Option<Approach>,
    /// The noise in the measured errors (`None` without samples).
    pub noise: Option<super::NoiseSeen>,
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
        for f in run.samples() {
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

    pub(super) fn name(&self, i: usize) -> &str {
        self.names.get(i).map_or("?", String::as_str)
    }

    pub(super) fn parent_name(&self, robot: usize) -> &str {
        self.parents
            .get(robot.wrapping_sub(1))
            .map_or("?", |&p| self.name(p))
    }
}

/// Of two `(value, robot)`, the larger value, the first on a tie (for `Iterator::reduce`).
pub(super) fn first_largest(a: (f64, usize), b: (f64, usize)) -> (f64, usize) {
    if a.0 >= b.0 { a } else { b }
}
