//! The quantities of the paper as types: poses, body twists, world velocities and the
//! relative state `η`. SI units, angles in radians.

use crate::error::{Error, finite};
use nalgebra::{RealField, Vector3};

/// The scalar of every type here: `f32` on a microcontroller, `f64` on a host.
///
/// The transcendental functions of the control path are the same code on every target and
/// every path of a type: for `f64` [`crate::trig`]'s, written once for one lane and for many,
/// so that one robot and several at once get the same bits; for `f32` single-precision ones,
/// so that a host computes the Cortex-M3's bits. The names differ from `RealField`'s so that
/// calls are unambiguous.
pub trait Real: RealField + Copy {
    /// `(sin x, cos x)`, sharing one argument reduction.
    fn sincos(self) -> (Self, Self);
    /// The four-quadrant arctangent of `self / x`, in `[−π, π]`.
    fn arctan2(self, x: Self) -> Self;
    /// `sin x`.
    fn sine(self) -> Self;
}

/// `f64` takes its trigonometry from [`crate::trig`], within one ulp of the true value.
impl Real for f64 {
    #[inline]
    fn sincos(self) -> (f64, f64) {
        crate::trig::sincos(self)
    }
    #[inline]
    fn arctan2(self, x: f64) -> f64 {
        crate::trig::atan2(self, x)
    }
    #[inline]
    fn sine(self) -> f64 {
        crate::trig::sincos(self).0
    }
}

/// `f32` takes its `sincos` from [`crate::kernels`] (single-precision arithmetic only, for a
/// chip that emulates floating point in software, where `libm`'s `sincosf` runs `f64`
/// kernels) and its `atan2` from `libm` (single precision already).
impl Real for f32 {
    #[inline]
    fn sincos(self) -> (f32, f32) {
        crate::kernels::sincos(self)
    }
    #[inline]
    fn arctan2(self, x: f32) -> f32 {
        libm::atan2f(self, x) // single precision already
    }
    #[inline]
    fn sine(self) -> f32 {
        crate::kernels::sincos(self).0
    }
}

/// A constant of the paper in the scalar type `T` (exact for `f64`, rounded for `f32`).
#[inline]
pub(crate) fn lit<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

/// `x` as `f64`, for error messages (NaN where it cannot be represented).
#[inline]
pub(crate) fn to_f64<T: Real>(x: T) -> f64 {
    nalgebra::try_convert::<T, f64>(x).unwrap_or(f64::NAN)
}

/// A robot's pose `ξ = [x, y, θ]` in the world frame (m, m, rad). The heading is continuous
/// (never wrapped).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose<T> {
    /// Position along the world x axis, m.
    pub x: T,
    /// Position along the world y axis, m.
    pub y: T,
    /// Heading from the world x axis, rad.
    pub theta: T,
}

/// A body twist `u = [v_x, v_y, ω]` in the robot's own frame (m/s, m/s, rad/s), eq. (1).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist<T> {
    /// Longitudinal velocity in the body frame, m/s.
    pub vx: T,
    /// Lateral velocity in the body frame, m/s.
    pub vy: T,
    /// Angular velocity, rad/s.
    pub omega: T,
}

/// A pose rate `ξ̇ = [ẋ, ẏ, θ̇]` in the world frame (m/s, m/s, rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WorldVelocity<T> {
    /// Velocity along the world x axis, m/s.
    pub vx: T,
    /// Velocity along the world y axis, m/s.
    pub vy: T,
    /// Angular velocity, rad/s.
    pub omega: T,
}

/// The relative state `η = [d, α, θ_F]` of eq. (2) (m, rad, rad); also used for its rate
/// `η̇` and for the error `e = η − η*`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Relative<T> {
    /// Leader-follower distance `d`, m (or its rate or error).
    pub distance: T,
    /// Angle `α` from the distance vector to the follower's frame, rad (or its rate or error).
    pub alpha: T,
    /// Follower heading `θ_F`, rad (or its rate or error).
    pub theta_f: T,
}

macro_rules! triple {
    ($ty:ident, $a:ident, $b:ident, $c:ident) => {
        impl<T: Real> $ty<T> {
            /// Builds it from its three components, in the order of the paper's vector.
            #[inline]
            pub const fn new($a: T, $b: T, $c: T) -> Self {
                Self { $a, $b, $c }
            }

            /// The components as a column vector, in the paper's order.
            #[inline]
            pub fn to_vector(&self) -> Vector3<T> {
                Vector3::new(self.$a, self.$b, self.$c)
            }

            /// Builds it from a column vector in the paper's order.
            #[inline]
            pub fn from_vector(v: &Vector3<T>) -> Self {
                Self::new(v.x, v.y, v.z)
            }

            /// The components as an array, in the paper's order.
            #[inline]
            pub fn to_array(&self) -> [T; 3] {
                [self.$a, self.$b, self.$c]
            }

            /// True when all three components are finite.
            #[inline]
            pub fn is_finite(&self) -> bool {
                self.$a.is_finite() && self.$b.is_finite() && self.$c.is_finite()
            }

            /// `Ok(self)` when finite, else [`Error::NonFinite`] naming `what`.
            #[inline]
            pub fn check_finite(self, what: &'static str) -> Result<Self, Error> {
                finite(self.$a, what)?;
                finite(self.$b, what)?;
                finite(self.$c, what)?;
                Ok(self)
            }
        }
    };
}

triple!(Pose, x, y, theta);
triple!(Twist, vx, vy, omega);
triple!(WorldVelocity, vx, vy, omega);
triple!(Relative, distance, alpha, theta_f);

impl<T: Real> Twist<T> {
    /// World-frame velocity of this body twist at heading `theta`: `ξ̇ = R(θ) u`, eq. (1).
    #[inline]
    pub fn to_world(&self, theta: T) -> WorldVelocity<T> {
        self.to_world_trig(theta.sincos())
    }

    /// [`Twist::to_world`] with `(sin θ, cos θ)` already computed.
    #[inline]
    pub fn to_world_trig(&self, (s, c): (T, T)) -> WorldVelocity<T> {
        WorldVelocity::new(
            c * self.vx - s * self.vy,
            s * self.vx + c * self.vy,
            self.omega,
        )
    }

    /// The twist scaled by `factor` (all three components, so its direction is kept).
    #[inline]
    pub fn scaled(&self, factor: T) -> Self {
        Self::new(self.vx * factor, self.vy * factor, self.omega * factor)
    }
}

impl<T: Real> Relative<T> {
    /// The formation error `e = η − η*` of eq. (7): `d − d*`, and the angle differences
    /// wrapped to `(−π, π]`.
    #[inline]
    pub fn error_from(&self, reference: &Relative<T>) -> Relative<T> {
        Relative::new(
            self.distance - reference.distance,
            crate::wrap_angle(self.alpha - reference.alpha),
            crate::wrap_angle(self.theta_f - reference.theta_f),
        )
    }
}

impl<T: Real> WorldVelocity<T> {
    /// Body twist of this world velocity at heading `theta`: `u = R(θ)ᵀ ξ̇`, eq. (1) inverted.
    #[inline]
    pub fn to_body(&self, theta: T) -> Twist<T> {
        self.to_body_trig(theta.sincos())
    }

    /// [`WorldVelocity::to_body`] with `(sin θ, cos θ)` already computed.
    #[inline]
    pub fn to_body_trig(&self, (s, c): (T, T)) -> Twist<T> {
        Twist::new(
            c * self.vx + s * self.vy,
            -s * self.vx + c * self.vy,
            self.omega,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;
    use core::f64::consts::FRAC_PI_2;

    const TOL: f64 = 1e-12;

    #[test]
    fn body_to_world_at_quarter_turn() {
        // At θ = π/2 the body x axis is the world y axis: R(π/2)[1, 2, 3] = [−2, 1, 3].
        let w = Twist::new(1.0, 2.0, 3.0).to_world(FRAC_PI_2);
        assert_abs_diff_eq!(w.vx, -2.0, epsilon = TOL);
        assert_abs_diff_eq!(w.vy, 1.0, epsilon = TOL);
        assert_abs_diff_eq!(w.omega, 3.0, epsilon = TOL);
        let back = w.to_body(FRAC_PI_2);
        assert_abs_diff_eq!(back.vx, 1.0, epsilon = TOL);
        assert_abs_diff_eq!(back.vy, 2.0, epsilon = TOL);
    }

    #[test]
    fn finiteness_is_checked_per_component() {
        assert!(Pose::new(0.0, f64::NAN, 0.0).check_finite("pose").is_err());
        assert_eq!(
            Twist::new(0.0, 0.0, f64::INFINITY).check_finite("twist"),
            Err(Error::NonFinite("twist"))
        );
        assert!(Relative::new(1.0, 2.0, 3.0).check_finite("eta").is_ok());
    }
}
