//! What a sample computes for many robots at once in SIMD lanes ([`crate::lanes`]): each
//! measured heading's `(sin θ, cos θ)` ([`heading_trig`]), which a robot's own edge and its
//! children's edges read, computed before the walk down the tree since it needs the measured
//! poses alone; the geometry of `L::WIDTH` edges, eq. (2), which the walk level by level
//! computes for each depth's followers; and, in a simulation, every robot's pose advanced by
//! its command ([`advance`]). Every lane runs the scalar path's operations in its order with
//! no fused multiply-add, so the results are the bits of [`Real::sincos`](crate::Real::sincos),
//! [`Geometry::with_trig`](crate::Geometry::with_trig) and [`Pose::advance`] at every width.

use crate::lanes::{Lanes, whole_chunks, whole_chunks_mut};
use crate::mecanum::Saturated;
use crate::model::SINC_SERIES_BELOW;
use crate::tree::Edge;
use crate::trig;
use crate::types::{Pose, Relative, Twist};

/// Fills `trig[i]` with `(sin θ_i, cos θ_i)` of `measured[i]`, `L::WIDTH` poses at a time (up
/// to the shorter of the two slices).
#[inline(always)]
pub fn heading_trig<L: Lanes>(measured: &[Pose<f64>], trig: &mut [(f64, f64)]) {
    let (w, n) = (L::WIDTH, measured.len().min(trig.len()));
    let (poses, poses_rest) = whole_chunks(measured, n, w);
    let (out, out_rest) = whole_chunks_mut(trig, n, w);
    for (poses, out) in poses.chunks_exact(w).zip(out.chunks_exact_mut(w)) {
        heading_trig_chunk::<L>(poses, out);
    }
    if !poses_rest.is_empty() {
        heading_trig_chunk::<L>(poses_rest, out_rest);
    }
}

/// [`heading_trig`] of at most `L::WIDTH` poses.
#[inline(always)]
fn heading_trig_chunk<L: Lanes>(poses: &[Pose<f64>], out: &mut [(f64, f64)]) {
    let theta = L::from_fn(
        #[inline(always)]
        |j| poses.get(j).map_or(0.0, |p| p.theta),
    );
    let (s, c) = trig::sincos(theta);
    for (j, o) in out.iter_mut().enumerate() {
        *o = (s.lane(j), c.lane(j));
    }
}

/// [`Pose::advance`] of each pose by its command's twist for `h` seconds, eq. (1) integrated
/// exactly, `L::WIDTH` poses at a time (up to the shorter of the two slices): the same
/// operations lane by lane, so its bits.
#[inline(always)]
pub fn advance<L: Lanes>(poses: &mut [Pose<f64>], commands: &[Saturated<f64>], h: f64) {
    let (w, n) = (L::WIDTH, poses.len().min(commands.len()));
    let (whole, poses_rest) = whole_chunks_mut(poses, n, w);
    let (commands, commands_rest) = whole_chunks(commands, n, w);
    for (poses, commands) in whole.chunks_exact_mut(w).zip(commands.chunks_exact(w)) {
        advance_chunk::<L>(poses, commands, h);
    }
    if !poses_rest.is_empty() {
        advance_chunk::<L>(poses_rest, commands_rest, h);
    }
}

/// [`advance`] of at most `L::WIDTH` poses.
#[inline(always)]
fn advance_chunk<L: Lanes>(poses: &mut [Pose<f64>], commands: &[Saturated<f64>], h: f64) {
    let s = L::splat;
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
    // sinc's series in every lane that takes it, `sin(x)/x` in the others, selected; the
    // `sin` only where some lane needs it (a formation holding its shape turns slowly: every
    // lane's |ω h / 2| below 1e-3, most samples). A plain branch, not a closure: a closure
    // with its `sincos` was not inlined and ran at the baseline.
    let x2 = half_turn * half_turn;
    let series = s(1.0) - x2 / s(6.0) * (s(1.0) - x2 / s(20.0));
    let takes_series = x2.lt(s(SINC_SERIES_BELOW));
    let sinc = if L::any(!takes_series) {
        L::select(takes_series, series, trig::sincos(half_turn).0 / half_turn)
    } else {
        series
    };
    let k = s(h) * sinc;
    let x = x + k * (cos * vx - sin * vy);
    let y = y + k * (sin * vx + cos * vy);
    let theta = theta + omega * s(h);
    for (j, p) in poses.iter_mut().enumerate() {
        *p = Pose::new(x.lane(j), y.lane(j), theta.lane(j));
    }
}

/// `L::WIDTH` robots' measured poses and their heading trig, one side of as many edges.
#[derive(Clone, Copy)]
pub(crate) struct PoseLanes<L> {
    pub x: L,
    pub y: L,
    pub theta: L,
    pub sin: L,
    pub cos: L,
}

/// [`Geometry`](crate::Geometry) of `L::WIDTH` edges, field by field.
pub(crate) struct GeometryLanes<L> {
    pub relative: [L; 3],
    pub inverse_distance: L,
    pub cos_alpha: L,
    pub sin_alpha: L,
    pub cos_gamma: L,
    pub sin_gamma: L,
}

/// [`Geometry::with_trig`](crate::Geometry::with_trig) of `L::WIDTH` edges, operation for operation, from the parents'
/// (`l`) and the followers' (`f`) poses, and the lanes it accepts (finite poses, a finite
/// distance, `0 < d`, `d ≥` the minimum); a lane it does not accept holds what the arithmetic
/// gave, which the scalar path refuses.
#[inline(always)]
pub(crate) fn geometry_lanes<L: Lanes>(
    l: &PoseLanes<L>,
    f: &PoseLanes<L>,
    min_distance: L,
) -> (GeometryLanes<L>, L::Mask) {
    let s = L::splat;
    let (dx, dy) = (l.x - f.x, l.y - f.y);
    let d = (dx * dx + dy * dy).sqrt();
    let inverse_distance = s(1.0) / d;
    let (cos_phi, sin_phi) = (dx * inverse_distance, dy * inverse_distance);
    let cos_alpha = f.cos * cos_phi + f.sin * sin_phi;
    let sin_alpha = f.sin * cos_phi - f.cos * sin_phi;
    let cos_gamma = l.cos * cos_phi + l.sin * sin_phi;
    let sin_gamma = l.sin * cos_phi - l.cos * sin_phi;
    let alpha = trig::atan2(sin_alpha, cos_alpha);
    // α ≤ −π (α is not NaN where the lane is kept) maps to π.
    let alpha = L::select(
        s(-core::f64::consts::PI).lt(alpha),
        alpha,
        s(core::f64::consts::PI),
    );
    let finite = |v: L| v.abs().lt(s(f64::INFINITY));
    let kept = finite(l.x)
        & finite(l.y)
        & finite(l.theta)
        & finite(f.x)
        & finite(f.y)
        & finite(f.theta)
        & finite(d)
        & s(0.0).lt(d)
        & !d.lt(min_distance);
    let g = GeometryLanes {
        relative: [d, alpha, f.theta],
        inverse_distance,
        cos_alpha,
        sin_alpha,
        cos_gamma,
        sin_gamma,
    };
    (g, kept)
}

/// The widest lanes [`true_errors`] gathers into (its stack arrays' length); wider lanes run
/// one edge at a time.
const TRUE_ERRORS_MAX_WIDTH: usize = 4;

/// [`true_error`](crate::true_error) of every edge, `L::WIDTH` edges at a time: `out[i]` is
/// the error of robot `i + 1` from its parent in the true poses `truth`, given the parent's
/// commanded `ω` in `commands`, at time `t` (s); NaN where either robot or the command is
/// missing (up to the shorter of `edges` and `out`). Each lane runs `true_error`'s operations
/// in its order, its transcendental functions [`crate::trig`]'s and its wraps
/// [`wrap_angle_lanes`](crate::wrap_angle_lanes), so the errors are its bits.
#[inline(always)]
pub fn true_errors<L: Lanes>(
    edges: &[Edge<f64>],
    truth: &[Pose<f64>],
    commands: &[Saturated<f64>],
    t: f64,
    out: &mut [Relative<f64>],
) {
    let (w, n) = (L::WIDTH, edges.len().min(out.len()));
    if w > TRUE_ERRORS_MAX_WIDTH {
        for (i, (e, o)) in edges.iter().zip(out.iter_mut()).enumerate() {
            *o = true_errors_chunk::<f64>(core::slice::from_ref(e), i, truth, commands, t)[0];
        }
        return;
    }
    let (whole, rest) = whole_chunks(edges, n, w);
    let (out, out_rest) = whole_chunks_mut(out, n, w);
    for (k, (edges, out)) in whole
        .chunks_exact(w)
        .zip(out.chunks_exact_mut(w))
        .enumerate()
    {
        let errors = true_errors_chunk::<L>(edges, k * w, truth, commands, t);
        for (o, e) in out.iter_mut().zip(errors) {
            *o = e;
        }
    }
    if !rest.is_empty() {
        let errors = true_errors_chunk::<L>(rest, whole.len(), truth, commands, t);
        for (o, e) in out_rest.iter_mut().zip(errors) {
            *o = e;
        }
    }
}

/// [`true_errors`] of at most `L::WIDTH ≤ 4` edges, the first of them robot `first + 1`'s;
/// lanes past the chunk are NaN, computed and not meant to be read.
#[inline(always)]
fn true_errors_chunk<L: Lanes>(
    edges: &[Edge<f64>],
    first: usize,
    truth: &[Pose<f64>],
    commands: &[Saturated<f64>],
    t: f64,
) -> [Relative<f64>; TRUE_ERRORS_MAX_WIDTH] {
    let nan = f64::NAN;
    let missing = Relative::new(nan, nan, nan);
    // Each lane's parent, child and reference `η*`, evaluated as `true_error` evaluates it
    // (one lane at a time: a rigid or marching formation's is a copy, a flexible one's three
    // `sincos` of its profiles).
    let mut parent = [Pose::new(nan, nan, nan); TRUE_ERRORS_MAX_WIDTH];
    let mut child = parent;
    let mut eta = [missing; TRUE_ERRORS_MAX_WIDTH];
    for (j, e) in edges.iter().enumerate().take(TRUE_ERRORS_MAX_WIDTH) {
        let p = e.parent();
        if let (Some(pp), Some(c), Some(u), Some(ps), Some(cs), Some(es)) = (
            truth.get(p),
            truth.get(first + j + 1),
            commands.get(p),
            parent.get_mut(j),
            child.get_mut(j),
            eta.get_mut(j),
        ) {
            (*ps, *cs) = (*pp, *c);
            *es = e.formation().reference(t, pp.theta, u.twist.omega).eta;
        }
    }
    let lanes = |v: &[Pose<f64>; TRUE_ERRORS_MAX_WIDTH], f: fn(&Pose<f64>) -> f64| {
        L::from_fn(
            #[inline(always)]
            |j| v.get(j).map_or(nan, f),
        )
    };
    let of_eta = |f: fn(&Relative<f64>) -> f64| {
        L::from_fn(
            #[inline(always)]
            |j| eta.get(j).map_or(nan, f),
        )
    };
    let (dx, dy) = (
        lanes(&parent, |p| p.x) - lanes(&child, |p| p.x),
        lanes(&parent, |p| p.y) - lanes(&child, |p| p.y),
    );
    let theta = lanes(&child, |p| p.theta);
    let d = (dx * dx + dy * dy).sqrt();
    // `true_error` answers NaN for a NaN distance or one not above zero.
    let apart = L::splat(0.0).lt(d);
    let alpha = crate::wrap_angle_lanes(theta - trig::atan2(dy, dx));
    let error = [
        d - of_eta(|e| e.distance),
        crate::wrap_angle_lanes(alpha - of_eta(|e| e.alpha)),
        crate::wrap_angle_lanes(theta - of_eta(|e| e.theta_f)),
    ];
    let mut out = [missing; TRUE_ERRORS_MAX_WIDTH];
    for (j, o) in out.iter_mut().enumerate().take(L::WIDTH.min(edges.len())) {
        if L::mask_lane(apart, j) {
            *o = Relative::new(error[0].lane(j), error[1].lane(j), error[2].lane(j));
        }
    }
    out
}
