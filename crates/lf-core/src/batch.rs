//! What a sample computes for many robots at once in SIMD lanes ([`crate::lanes`]): each
//! measured heading's `(sin θ, cos θ)` ([`heading_trig`]), which a robot's own edge and its
//! children's edges read, and, in a simulation, every robot's pose advanced by its command
//! ([`advance`]). The trig needs no parent's command (only the reference and the law do), so
//! it is computed before the walk down the tree, `L::WIDTH` robots at a time, and
//! [`FormationTree::step_lanes`](crate::FormationTree::step_lanes) walks the tree over it. Every lane runs the scalar path's operations in its order with no fused
//! multiply-add, so the results are the bits of [`Real::sincos`](crate::Real::sincos) and
//! [`Pose::advance`] at every width.
//!
//! The edges' geometry, eq. (2), needs the measured poses alone too, but it is not computed
//! here: its `atan2` over `F64x4` ran no faster than one robot at a time (BENCHMARKS.md,
//! "Lanes chosen at run time").

use crate::lanes::Lanes;
use crate::mecanum::Saturated;
use crate::model::SINC_SERIES_BELOW;
use crate::trig;
use crate::types::Pose;

/// Fills `trig[i]` with `(sin θ_i, cos θ_i)` of `measured[i]`, `L::WIDTH` poses at a time (up
/// to the shorter of the two slices).
#[inline(always)]
pub fn heading_trig<L: Lanes>(measured: &[Pose<f64>], trig: &mut [(f64, f64)]) {
    let w = L::WIDTH;
    for (poses, out) in measured.chunks(w).zip(trig.chunks_mut(w)) {
        let mut theta = L::splat(0.0);
        for (j, p) in poses.iter().enumerate() {
            theta = theta.with_lane(j, p.theta);
        }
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
        let zero = s(0.0);
        let [mut x, mut y, mut theta, mut vx, mut vy, mut omega] = [zero; 6];
        for (j, (p, u)) in poses.iter().zip(commands).enumerate() {
            (x, y, theta) = (
                x.with_lane(j, p.x),
                y.with_lane(j, p.y),
                theta.with_lane(j, p.theta),
            );
            let u = &u.twist;
            (vx, vy, omega) = (
                vx.with_lane(j, u.vx),
                vy.with_lane(j, u.vy),
                omega.with_lane(j, u.omega),
            );
        }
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
