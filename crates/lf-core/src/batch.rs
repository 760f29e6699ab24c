//! What a sample computes for many robots at once in SIMD lanes ([`crate::lanes`]): each
//! measured heading's `(sin θ, cos θ)` ([`heading_trig`]), which a robot's own edge and its
//! children's edges read; each edge's geometry, eq. (2) ([`geometry`]); and, in a simulation,
//! every robot's pose advanced by its command ([`advance`]). The trig and the geometry need
//! the measured poses alone (only the reference and the law need a parent's command), so they
//! are computed before the walk down the tree, `L::WIDTH` at a time, and
//! [`FormationTree::step_lanes`](crate::FormationTree::step_lanes) walks the tree over them.
//! Every lane runs the scalar path's operations in its order with no fused multiply-add, so
//! the results are the bits of [`Real::sincos`](crate::Real::sincos),
//! [`Geometry::with_trig`] and [`Pose::advance`] at every width.

use crate::error::Error;
use crate::lanes::Lanes;
use crate::mecanum::Saturated;
use crate::model::{Geometry, SINC_SERIES_BELOW};
use crate::tree::Edge;
use crate::trig;
use crate::types::{Pose, Relative, Twist};

/// Fills `trig[i]` with `(sin θ_i, cos θ_i)` of `measured[i]`, `L::WIDTH` poses at a time (up
/// to the shorter of the two slices).
#[inline(always)]
pub fn heading_trig<L: Lanes>(measured: &[Pose<f64>], trig: &mut [(f64, f64)]) {
    let w = L::WIDTH;
    for (poses, out) in measured.chunks(w).zip(trig.chunks_mut(w)) {
        let theta = L::from_fn(
            #[inline(always)]
            |j| poses.get(j).map_or(0.0, |p| p.theta),
        );
        let (s, c) = trig::sincos(theta);
        for (j, o) in out.iter_mut().enumerate() {
            *o = (s.lane(j), c.lane(j));
        }
    }
}

/// [`Pose::advance`] of each pose by its command's twist for `h` seconds, eq. (1) integrated
/// exactly, `L::WIDTH` poses at a time (up to the shorter of the two slices): the same
/// operations lane by lane, so its bits.
#[inline(always)]
pub fn advance<L: Lanes>(poses: &mut [Pose<f64>], commands: &[Saturated<f64>], h: f64) {
    let (w, s) = (L::WIDTH, L::splat);
    for (poses, commands) in poses.chunks_mut(w).zip(commands.chunks(w)) {
        // Lanes past the slices' ends are zero poses at rest, computed and not written back.
        let pose = |f: fn(&Pose<f64>) -> f64| {
            L::from_fn(
                #[inline(always)]
                |j| poses.get(j).map_or(0.0, f),
            )
        };
        let (x, y, theta) = (pose(|p| p.x), pose(|p| p.y), pose(|p| p.theta));
        let twist = |f: fn(&Twist<f64>) -> f64| {
            L::from_fn(
                #[inline(always)]
                |j| commands.get(j).map_or(0.0, |u| f(&u.twist)),
            )
        };
        let (vx, vy, omega) = (twist(|u| u.vx), twist(|u| u.vy), twist(|u| u.omega));
        // Pose::advance and sinc, operation for operation.
        let half_turn = omega * s(h) * s(0.5);
        let (sin, cos) = trig::sincos(theta + half_turn);
        // Both of sinc's branches, selected: a closure for one of them, with its `sincos`,
        // was not inlined and ran at the baseline.
        let x2 = half_turn * half_turn;
        let series = s(1.0) - x2 / s(6.0) * (s(1.0) - x2 / s(20.0));
        let sinc = L::select(
            x2.lt(s(SINC_SERIES_BELOW)),
            series,
            trig::sincos(half_turn).0 / half_turn,
        );
        let k = s(h) * sinc;
        let x = x + k * (cos * vx - sin * vy);
        let y = y + k * (sin * vx + cos * vy);
        let theta = theta + omega * s(h);
        for (j, p) in poses.iter_mut().enumerate() {
            *p = Pose::new(x.lane(j), y.lane(j), theta.lane(j));
        }
    }
}

/// [`Geometry::with_trig`] of every edge, eq. (2), `L::WIDTH` edges at a time: `out[i]` for
/// robot `i + 1` and its parent, from the measured poses and their heading trig (up to the
/// shortest of `edges`, `out` and what the poses cover). The same operations lane by lane, so
/// the same bits; an edge whose poses are not finite or too close gets the scalar path's
/// refusal, computed by it.
#[inline(always)]
pub fn geometry<L: Lanes>(
    edges: &[Edge<f64>],
    measured: &[Pose<f64>],
    trig: &[(f64, f64)],
    out: &mut [Result<Geometry<f64>, Error>],
) {
    let (w, s) = (L::WIDTH, L::splat);
    for (chunk, (edges, out)) in edges.chunks(w).zip(out.chunks_mut(w)).enumerate() {
        let first = chunk * w + 1;
        // A lane's parent and own pose and trig; lanes without an edge read zeros.
        let parent = |j: usize| edges.get(j).map(|e| e.parent());
        let lf = |f: fn(&Pose<f64>, (f64, f64)) -> f64| {
            let p = L::from_fn(
                #[inline(always)]
                |j| {
                    parent(j)
                        .and_then(|p| Some(f(measured.get(p)?, *trig.get(p)?)))
                        .unwrap_or(0.0)
                },
            );
            let o = L::from_fn(
                #[inline(always)]
                |j| {
                    measured
                        .get(first + j)
                        .zip(trig.get(first + j))
                        .map_or(0.0, |(pose, t)| f(pose, *t))
                },
            );
            (p, o)
        };
        let ((lx, fx), (ly, fy)) = (lf(|p, _| p.x), lf(|p, _| p.y));
        let (l_theta, f_theta) = lf(|p, _| p.theta);
        let ((sin_l, sin_f), (cos_l, cos_f)) = (lf(|_, t| t.0), lf(|_, t| t.1));
        let min_distance = L::from_fn(
            #[inline(always)]
            |j| edges.get(j).map_or(0.0, |e| e.follower().min_distance()),
        );
        // Geometry::with_trig, operation for operation.
        let (dx, dy) = (lx - fx, ly - fy);
        let d = (dx * dx + dy * dy).sqrt();
        let inverse_distance = s(1.0) / d;
        let (cos_phi, sin_phi) = (dx * inverse_distance, dy * inverse_distance);
        let cos_alpha = cos_f * cos_phi + sin_f * sin_phi;
        let sin_alpha = sin_f * cos_phi - cos_f * sin_phi;
        let cos_gamma = cos_l * cos_phi + sin_l * sin_phi;
        let sin_gamma = sin_l * cos_phi - cos_l * sin_phi;
        let alpha = trig::atan2(sin_alpha, cos_alpha);
        // α ≤ −π (α is not NaN where the lane is kept) maps to π.
        let alpha = L::select(
            s(-core::f64::consts::PI).lt(alpha),
            alpha,
            s(core::f64::consts::PI),
        );
        // What with_trig accepts: finite poses, a finite distance, 0 < d, d ≥ the minimum.
        let finite = |v: L| v.abs().lt(s(f64::INFINITY));
        let kept = finite(lx)
            & finite(ly)
            & finite(l_theta)
            & finite(fx)
            & finite(fy)
            & finite(f_theta)
            & finite(d)
            & s(0.0).lt(d)
            & !d.lt(min_distance);
        for (j, slot) in out.iter_mut().enumerate() {
            *slot = if L::mask_lane(kept, j) {
                Ok(Geometry {
                    relative: Relative::new(d.lane(j), alpha.lane(j), f_theta.lane(j)),
                    inverse_distance: inverse_distance.lane(j),
                    cos_alpha: cos_alpha.lane(j),
                    sin_alpha: sin_alpha.lane(j),
                    cos_gamma: cos_gamma.lane(j),
                    sin_gamma: sin_gamma.lane(j),
                })
            } else {
                scalar_geometry(edges.get(j), first + j, measured, trig)
            }
        }
    }
}

/// The scalar path's geometry of one edge (its refusal, where the lanes found one).
#[cold]
fn scalar_geometry(
    edge: Option<&Edge<f64>>,
    robot: usize,
    measured: &[Pose<f64>],
    trig: &[(f64, f64)],
) -> Result<Geometry<f64>, Error> {
    let missing = Error::NonFinite("edge geometry");
    let edge = edge.ok_or(missing)?;
    let p = edge.parent();
    let (leader, follower) = (measured.get(p), measured.get(robot));
    let (leader, follower) = leader.zip(follower).ok_or(missing)?;
    let (lt, ft) = trig.get(p).zip(trig.get(robot)).ok_or(missing)?;
    Geometry::with_trig(leader, *lt, follower, *ft, edge.follower().min_distance())
}
