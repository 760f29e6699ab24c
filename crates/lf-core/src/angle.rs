//! Angle wrapping (docs/simulation.md): relative angles and errors are wrapped before a gain multiplies
//! them; true headings integrate continuously and are never wrapped.

use crate::lanes::Lanes;
use crate::types::Real;

/// Wraps an angle to `(−π, π]` (radians).
///
/// Differences of wrapped angles lie within `3π`, so one conditional shift serves the
/// control path; larger angles take the general `round` (as costly as the law's `atan2`).
/// Non-finite input gives a non-finite output (never a panic).
#[inline]
pub fn wrap_angle<T: Real>(angle: T) -> T {
    let (pi, two_pi) = (T::pi(), T::two_pi());
    let three_pi = pi + two_pi;
    let mut wrapped = if angle.abs() <= three_pi {
        angle
    } else {
        angle - two_pi * (angle / two_pi).round()
    };
    if wrapped > pi {
        wrapped -= two_pi;
    } else if wrapped <= -pi {
        wrapped += two_pi;
    }
    // A value within 3π may need a second shift (e.g. 2.9π → 0.9π after one).
    if wrapped > pi {
        wrapped -= two_pi;
    } else if wrapped <= -pi {
        wrapped += two_pi;
    }
    wrapped
}

/// [`wrap_angle`] of `f64` lane by lane, its operations in its order, so each lane's bits are
/// `wrap_angle`'s. A NaN lane, which `wrap_angle` sends down its general branch, is kept as it
/// is here; either way it stays NaN. The general branch (beyond 3π) is computed only where some
/// lane needs it: a true heading integrates continuously and leaves 3π after a turn and a half.
#[inline(always)]
pub fn wrap_angle_lanes<L: Lanes>(angle: L) -> L {
    let (pi, two_pi) = (pi::<f64>(), two_pi::<f64>());
    let three_pi = L::splat(pi + two_pi);
    let (pi, two_pi) = (L::splat(pi), L::splat(two_pi));
    let beyond = three_pi.lt(angle.abs());
    let wrapped = if L::any(beyond) {
        L::select(
            beyond,
            angle - two_pi * crate::lanes::round(angle / two_pi),
            angle,
        )
    } else {
        angle
    };
    shift(shift(wrapped, pi, two_pi), pi, two_pi)
}

/// `T::pi()`, the constant `wrap_angle` takes (a function: `RealField`'s name, unambiguous).
pub(crate) fn pi<T: Real>() -> T {
    T::pi()
}

/// `T::two_pi()`, as [`pi`].
pub(crate) fn two_pi<T: Real>() -> T {
    T::two_pi()
}

/// One of [`wrap_angle`]'s conditional shifts: `w − 2π` above π, `w + 2π` at or below −π. A
/// function, not a closure: always inlined, it is compiled with its caller's target features
/// (a closure out of line is not, and each AVX operation in it becomes a call).
#[inline(always)]
pub(crate) fn shift<L: Lanes>(w: L, pi: L, two_pi: L) -> L {
    let above = pi.lt(w);
    let at_or_below = !(-pi).lt(w);
    L::select(above, w - two_pi, L::select(at_or_below, w + two_pi, w))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;
    use core::f64::consts::PI;

    const TOL: f64 = 1e-12;

    #[test]
    fn wraps_into_half_open_interval() {
        assert_abs_diff_eq!(wrap_angle(PI), PI, epsilon = TOL);
        assert_abs_diff_eq!(wrap_angle(-PI), PI, epsilon = TOL);
        assert_abs_diff_eq!(wrap_angle(3.0 * PI), PI, epsilon = TOL);
        assert_abs_diff_eq!(wrap_angle(0.5), 0.5, epsilon = TOL);
        assert_abs_diff_eq!(wrap_angle(-0.5), -0.5, epsilon = TOL);
        // 7 rad = 7 − 2π ≈ 0.7168 rad.
        assert_abs_diff_eq!(wrap_angle(7.0), 7.0 - 2.0 * PI, epsilon = TOL);
        assert_abs_diff_eq!(wrap_angle(-7.0), -7.0 + 2.0 * PI, epsilon = TOL);
        assert_abs_diff_eq!(wrap_angle(100.0 * PI + 0.25), 0.25, epsilon = 1e-10);
    }

    #[test]
    fn every_branch_lands_in_the_interval() {
        let mut x = -40.0;
        while x < 40.0 {
            let w = wrap_angle(x);
            assert!(w > -PI && w <= PI, "{x} → {w}");
            // Same angle: the difference is a whole number of turns.
            let turns = (x - w) / (2.0 * PI);
            assert_abs_diff_eq!(turns, turns.round(), epsilon = 1e-9);
            x += 0.0137;
        }
    }

    #[test]
    fn f32_wraps_too() {
        assert_abs_diff_eq!(
            wrap_angle(7.0_f32),
            7.0 - 2.0 * core::f32::consts::PI,
            epsilon = 1e-6
        );
    }

    #[test]
    fn in_lanes_each_lane_is_wrap_angles_bits() {
        use crate::lanes::F64x4;
        let check = |values: [f64; 4]| {
            let four = wrap_angle_lanes(F64x4(values));
            for (&v, &w4) in values.iter().zip(&four.0) {
                let want = wrap_angle(v);
                for w in [wrap_angle_lanes(v), w4] {
                    assert!(
                        w.to_bits() == want.to_bits() || w.is_nan() && want.is_nan(),
                        "{v}"
                    );
                }
            }
        };
        check([f64::NAN, f64::INFINITY, -f64::INFINITY, 1e300]);
        check([0.0, -0.0, 3.0 * PI, -3.0 * PI]);
        let mut x = -200.0;
        while x < 200.0 {
            // Around every multiple of π, within an ulp, and the steps between; mixed with
            // angles within 3π, so that both branches meet in one vector.
            let k = (x / PI).round() * PI;
            check([x, k, k.next_up(), k.next_down()]);
            check([x, 0.5, -x, k]);
            x += 0.0173;
        }
    }

    #[test]
    fn non_finite_stays_non_finite() {
        assert!(wrap_angle(f64::NAN).is_nan());
        assert!(!wrap_angle(f64::INFINITY).is_finite());
    }
}
