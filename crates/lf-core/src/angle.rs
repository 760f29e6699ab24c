//! Angle wrapping (docs/simulation.md): relative angles and errors are wrapped before a gain multiplies
//! them; true headings integrate continuously and are never wrapped.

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
    fn non_finite_stays_non_finite() {
        assert!(wrap_angle(f64::NAN).is_nan());
        assert!(!wrap_angle(f64::INFINITY).is_finite());
    }
}
