//! Where the formation wants each robot and how far it is: the true error of every edge of a
//! frame (`lf_core::true_error`, eq. (2) from the true poses), the desired poses, positions
//! in a robot's frame.

use lf_control::simd::LANES_FROM;
use lf_control::{PairSample, Sample};
use lf_core::lanes::{Kernel, Lanes};
use lf_core::{Edge, Pose, Relative, true_error};

/// Every edge's [`true_error`] in a frame, in robot index order, into `out` (made N − 1 long):
/// one edge at a time below [`LANES_FROM`] robots, from there in SIMD lanes at the current
/// level ([`lf_core::batch::true_errors`], `true_error`'s bits in every lane). NaN for an edge
/// whose robots or parent's command the frame lacks.
#[inline]
pub fn true_errors(edges: &[Edge<f64>], f: &Sample<'_>, out: &mut Vec<Relative<f64>>) {
    out.resize(edges.len(), Relative::default());
    if edges.len() + 1 < LANES_FROM {
        for (i, (e, o)) in edges.iter().zip(out.iter_mut()).enumerate() {
            let p = e.parent();
            *o = match (f.truth.get(p), f.truth.get(i + 1), f.commands.get(p)) {
                (Some(parent), Some(child), Some(u)) => {
                    true_error(e.formation(), parent, child, u.twist.omega, f.t)
                }
                _ => Relative::new(f64::NAN, f64::NAN, f64::NAN),
            };
        }
        return;
    }
    lf_control::simd::run(TrueErrors { edges, f, out });
}

/// [`true_errors`]' lanes, as a kernel for the SIMD level chosen at run time.
struct TrueErrors<'a, 's> {
    edges: &'a [Edge<f64>],
    f: &'a Sample<'s>,
    out: &'a mut [Relative<f64>],
}

impl Kernel for TrueErrors<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn run<L: Lanes>(self) {
        let TrueErrors { edges, f, out } = self;
        lf_core::batch::true_errors::<L>(edges, f.truth, f.commands, f.t, out);
    }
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
