//! Where the formation wants each robot and how far it is: the true error of every edge of a
//! frame (`lf_core::true_error`, eq. (2) from the true poses), the desired poses, positions
//! in a robot's frame.

use lf_control::{PairSample, Sample};
use lf_core::{Edge, Pose, Relative, true_error};

/// Every edge's [`true_error`] in a frame, in robot index order.
pub fn true_errors<'a>(
    edges: &'a [Edge<f64>],
    f: &'a Sample<'_>,
) -> impl Iterator<Item = Relative<f64>> + 'a {
    edges.iter().enumerate().map(move |(i, e)| {
        let p = e.parent();
        match (f.truth.get(p), f.truth.get(i + 1), f.commands.get(p)) {
            (Some(parent), Some(child), Some(u)) => {
                true_error(e.formation(), parent, child, u.twist.omega, f.t)
            }
            _ => Relative::new(f64::NAN, f64::NAN, f64::NAN),
        }
    })
}

/// `p` in the frame of `of`, `R(θ)ᵀ (p − p_of)`, m.
pub(super) fn in_frame_of(of: &Pose<f64>, p: &Pose<f64>) -> [f64; 2] {
    in_turned_frame(of, of.theta.sin_cos(), p)
}

/// [`in_frame_of`] with `of.theta.sin_cos()` given (computed once a pose, not once a use).
pub(super) fn in_turned_frame(of: &Pose<f64>, (sin, cos): (f64, f64), p: &Pose<f64>) -> [f64; 2] {
    let (dx, dy) = (p.x - of.x, p.y - of.y);
    [cos * dx + sin * dy, -sin * dx + cos * dy]
}

/// The follower's position in the leader's frame, `R(θ_L)ᵀ (p_F − p_L)`, true poses, m.
pub fn follower_in_leader_frame(s: &PairSample) -> [f64; 2] {
    in_frame_of(&s.leader, &s.follower)
}

pub use lf_control::desired_pose;

/// Where the formation wants the follower of a two-robot sample ([`desired_pose`]).
pub fn desired_follower(s: &PairSample) -> lf_core::Pose<f64> {
    desired_pose(&s.leader, &s.eta_ref)
}
