//! Angle wrapping (SPEC §2): relative angles and errors are wrapped before a gain multiplies
//! them; true headings integrate continuously and are never wrapped.

use crate::types::Real;

/// Wraps an angle to `(−π, π]` (radians).
///
/// Non-finite input gives a non-finite output (never a panic).
#[inline]
pub fn wrap_angle<T: Real>(angle: T) -> T {
    let two_pi = T::two_pi();
    let mut wrapped = angle - two_pi * (angle / two_pi).round();
    if wrapped <= -T::pi() {
        wrapped += two_pi;
    } else if wrapped > T::pi() {
        wrapped -= two_pi;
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
