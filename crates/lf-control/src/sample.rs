//! What one control sample produced, whatever its clock: a [`Sample`] of N robots (the
//! simulator's true and measured poses, or a real-time loop's measured ones as both), the
//! paper's pair by name ([`PairSample`]), and why a run stopped early ([`Stop`]).

use crate::filter::SafetySample;
use crate::scenario::Scenario;
use lf_core::{EdgeState, Pose, Relative, Saturated, Twist, WheelSpeeds};

/// One sample `k` of a two-robot run, by name: the paper's pair (docs/scenarios.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairSample {
    /// `t_k = k T`, s.
    pub t: f64,
    /// True leader pose at `t_k` (before the step).
    pub leader: Pose<f64>,
    /// True follower pose at `t_k`.
    pub follower: Pose<f64>,
    /// Measured leader pose.
    pub measured_leader: Pose<f64>,
    /// Measured follower pose.
    pub measured_follower: Pose<f64>,
    /// The leader's reference `ξ_L*(t_k)`.
    pub leader_target: Pose<f64>,
    /// `η` from the measured poses.
    pub eta: Relative<f64>,
    /// `η*`.
    pub eta_ref: Relative<f64>,
    /// `e = η − η*`, angles wrapped.
    pub error: Relative<f64>,
    /// Leader twist held over `[t_k, t_{k+1})` (after saturation).
    pub u_leader: Twist<f64>,
    /// Follower twist held over `[t_k, t_{k+1})` (after saturation).
    pub u_follower: Twist<f64>,
    /// Leader wheel speeds, rad/s.
    pub wheels_leader: WheelSpeeds<f64>,
    /// Follower wheel speeds, rad/s.
    pub wheels_follower: WheelSpeeds<f64>,
    /// Whether the wheel limit scaled the leader's twist.
    pub saturated_leader: bool,
    /// Whether the wheel limit scaled the follower's twist.
    pub saturated_follower: bool,
}

/// Everything known about one sample `k` of a formation, robots in index order. Borrowed
/// from the [`Simulator`] (or a [`Run`]): nothing is copied to make it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample<'a> {
    /// `t_k = k T`, s.
    pub t: f64,
    /// True poses at `t_k` (before the step), N.
    pub truth: &'a [Pose<f64>],
    /// Measured poses, N.
    pub measured: &'a [Pose<f64>],
    /// The leader's reference `ξ_0*(t_k)`.
    pub target: Pose<f64>,
    /// The commands held over `[t_k, t_{k+1})` after saturation, with their wheel speeds, N.
    pub commands: &'a [Saturated<f64>],
    /// Each follower's `η`, `η*` and `e`, N − 1 (`edges[i − 1]` for robot `i`).
    pub edges: &'a [EdgeState<f64>],
    /// What the safety filter did (empty without `[safety]`).
    pub safety: SafetySample<'a>,
}

impl Sample<'_> {
    /// Number of robots.
    pub fn robots(&self) -> usize {
        self.truth.len()
    }

    /// The sample of a two-robot formation as the paper's pair; `None` for other sizes.
    pub fn pair(&self) -> Option<PairSample> {
        let ([leader, follower], [ml, mf], [ul, uf], [edge]) =
            (self.truth, self.measured, self.commands, self.edges)
        else {
            return None;
        };
        Some(PairSample {
            t: self.t,
            leader: *leader,
            follower: *follower,
            measured_leader: *ml,
            measured_follower: *mf,
            leader_target: self.target,
            eta: edge.relative,
            eta_ref: edge.reference.eta,
            error: edge.error,
            u_leader: ul.twist,
            u_follower: uf.twist,
            wheels_leader: ul.wheels,
            wheels_follower: uf.wheels,
            saturated_leader: ul.acted,
            saturated_follower: uf.acted,
        })
    }
}

/// Why a run ended before its duration: robot `robot`'s law refused at `t`.
#[derive(Debug, Clone, PartialEq)]
pub struct Stop {
    /// Sample time at which the law refused, s.
    pub t: f64,
    /// Index of the robot whose law refused.
    pub robot: usize,
    /// Its name.
    pub name: String,
    /// The law's reason.
    pub reason: lf_core::Error,
}

impl Stop {
    /// A robot of `scenario` refused at `t`, as the law said.
    pub fn at(scenario: &Scenario, t: f64, refusal: lf_core::RobotError) -> Self {
        Self {
            t,
            robot: refusal.robot,
            name: scenario
                .names
                .get(refusal.robot)
                .cloned()
                .unwrap_or_default(),
            reason: refusal.error,
        }
    }
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "controller refused at t = {:.3} s for {}: {}",
            self.t, self.name, self.reason
        )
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
