//! The kinematic model, eq. (1) with its exact sample-and-hold integration, and the relative
//! model, eq. (2)-(5), with the closed-form `B⁻¹`.

use crate::error::Error;
use crate::types::{Pose, Real, Relative, Twist, lit, to_f64};
use nalgebra::Matrix3;

/// The rotation `R(θ)` of eq. (1), mapping a body twist to a world velocity.
#[rustfmt::skip]
pub fn rotation<T: Real>(theta: T) -> Matrix3<T> {
    let (s, c) = theta.sincos();
    let (o, i) = (T::zero(), T::one());
    Matrix3::new(
        c, -s, o,
        s,  c, o,
        o,  o, i,
    )
}

/// `A(θ_F, θ_L, α, d)` of eq. (5), from `cos γ`, `sin γ` (`γ = θ_L − θ_F + α`) and `d` (m).
#[rustfmt::skip]
pub fn a_matrix<T: Real>(cos_gamma: T, sin_gamma: T, d: T) -> Matrix3<T> {
    let o = T::zero();
    Matrix3::new(
         cos_gamma,      -sin_gamma,      o,
        -sin_gamma / d,  -cos_gamma / d,  o,
         o,               o,              o,
    )
}

/// `B(α, d)` of eq. (5), from `cos α`, `sin α` and `d` (m); `det B = 1/d`.
#[rustfmt::skip]
pub fn b_matrix<T: Real>(cos_alpha: T, sin_alpha: T, d: T) -> Matrix3<T> {
    let (o, i) = (T::zero(), T::one());
    Matrix3::new(
         cos_alpha,      -sin_alpha,      o,
        -sin_alpha / d,  -cos_alpha / d, -i,
         o,               o,             -i,
    )
}

/// The closed-form inverse of `B(α, d)` (docs/simulation.md); no general inversion on the control path.
///
/// Derivation: the first two rows of `B` are a rotation by `−α` with the second row scaled
/// by `−1/d`, plus the column `[0, −1, −1]ᵀ`; undoing the scale and the rotation and then
/// the column gives the matrix below, and `B · B⁻¹ = I` by `cos² α + sin² α = 1`.
#[rustfmt::skip]
pub fn b_inverse<T: Real>(cos_alpha: T, sin_alpha: T, d: T) -> Matrix3<T> {
    let (o, i) = (T::zero(), T::one());
    Matrix3::new(
         cos_alpha,  -d * sin_alpha,  d * sin_alpha,
        -sin_alpha,  -d * cos_alpha,  d * cos_alpha,
         o,           o,             -i,
    )
}

/// The relative state `η` of two poses with the trigonometry that eq. (5)-(6) need, computed
/// with one `atan2` and two `sin_cos` (docs/simulation.md: `α = θ_F − φ`, `γ = θ_L − φ`, and `cos φ`,
/// `sin φ` come from the bearing unit vector).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry<T> {
    /// `η = [d, α, θ_F]`, with `α` wrapped to `(−π, π]`.
    pub relative: Relative<T>,
    /// `1 / d`, 1/m.
    pub inverse_distance: T,
    /// `cos α`.
    pub cos_alpha: T,
    /// `sin α`.
    pub sin_alpha: T,
    /// `cos γ`, `γ = θ_L − θ_F + α`.
    pub cos_gamma: T,
    /// `sin γ`.
    pub sin_gamma: T,
}

impl<T: Real> Geometry<T> {
    /// The geometry of a leader and a follower pose, eq. (2).
    ///
    /// Refuses non-finite poses and a distance that is zero or below `min_distance` (m).
    #[inline]
    pub fn new(leader: &Pose<T>, follower: &Pose<T>, min_distance: T) -> Result<Self, Error> {
        Self::with_trig(
            leader,
            leader.theta.sincos(),
            follower,
            follower.theta.sincos(),
            min_distance,
        )
    }

    /// [`Geometry::new`] with `(sin θ, cos θ)` of both headings already computed (a formation
    /// computes each robot's once, for its own edge and its children's).
    // Always inlined: a call returns its `Result` through memory in 8-byte stores, which the
    // caller copied in 16-byte loads the store buffer cannot forward (perf, experiment 1).
    #[inline(always)]
    pub fn with_trig(
        leader: &Pose<T>,
        (sin_l, cos_l): (T, T),
        follower: &Pose<T>,
        (sin_f, cos_f): (T, T),
        min_distance: T,
    ) -> Result<Self, Error> {
        leader.check_finite("leader pose")?;
        follower.check_finite("follower pose")?;
        let dx = leader.x - follower.x;
        let dy = leader.y - follower.y;
        // √(d_x² + d_y²) rather than `hypot`: the platform's correctly rounded hypot costs as
        // much as a third of the law, and its overflow guard only matters beyond 1e154 m.
        let d = (dx * dx + dy * dy).sqrt();
        // Finite poses can still be too far apart for the arithmetic (|Δ| beyond 1e154 m).
        if !d.is_finite() {
            return Err(Error::NonFinite("leader-follower distance"));
        }
        if !(d > T::zero() && d >= min_distance) {
            return Err(Error::TooClose {
                distance: to_f64(d),
                minimum: to_f64(min_distance),
            });
        }
        // Bearing φ = atan2(d_y, d_x) as a unit vector: one division, whose reciprocal the
        // law's `A` uses again.
        let inverse_distance = T::one() / d;
        let (cos_phi, sin_phi) = (dx * inverse_distance, dy * inverse_distance);
        // α = θ_F − φ and γ = θ_L − φ by angle subtraction.
        let cos_alpha = cos_f * cos_phi + sin_f * sin_phi;
        let sin_alpha = sin_f * cos_phi - cos_f * sin_phi;
        let cos_gamma = cos_l * cos_phi + sin_l * sin_phi;
        let sin_gamma = sin_l * cos_phi - cos_l * sin_phi;
        // atan2 of a unit vector lies in [−π, π]; map −π to π for (−π, π].
        let mut alpha = sin_alpha.arctan2(cos_alpha);
        if alpha <= -T::pi() {
            alpha = T::pi();
        }
        Ok(Self {
            relative: Relative::new(d, alpha, follower.theta),
            inverse_distance,
            cos_alpha,
            sin_alpha,
            cos_gamma,
            sin_gamma,
        })
    }

    /// `A` of eq. (5) at this geometry.
    pub fn a(&self) -> Matrix3<T> {
        a_matrix(self.cos_gamma, self.sin_gamma, self.relative.distance)
    }

    /// `B` of eq. (5) at this geometry.
    pub fn b(&self) -> Matrix3<T> {
        b_matrix(self.cos_alpha, self.sin_alpha, self.relative.distance)
    }

    /// `B⁻¹` in closed form at this geometry.
    pub fn b_inverse(&self) -> Matrix3<T> {
        b_inverse(self.cos_alpha, self.sin_alpha, self.relative.distance)
    }

    /// `A u` of eq. (5) without the matrix: its zeros left out and its `1/d` the geometry's,
    /// `[cos γ u_x − sin γ u_y, −(sin γ u_x + cos γ u_y) / d, 0]`.
    #[inline]
    pub fn a_times(&self, u: &Twist<T>) -> Relative<T> {
        let (c, s) = (self.cos_gamma, self.sin_gamma);
        Relative::new(
            c * u.vx - s * u.vy,
            -(s * u.vx + c * u.vy) * self.inverse_distance,
            T::zero(),
        )
    }

    /// `B⁻¹ v` without the matrix: with `w = d (v_θ − v_α)`, `[cos α v_d + sin α w,
    /// cos α w − sin α v_d, −v_θ]` (the closed form of [`b_inverse`], its zeros left out and
    /// its two columns that differ only in sign taken together).
    #[inline]
    pub fn b_inverse_times(&self, v: &Relative<T>) -> Twist<T> {
        let (c, s) = (self.cos_alpha, self.sin_alpha);
        let w = self.relative.distance * (v.theta_f - v.alpha);
        Twist::new(c * v.distance + s * w, c * w - s * v.distance, -v.theta_f)
    }
}

/// The relative state `η = [d, α, θ_F]` of eq. (2), `α` wrapped to `(−π, π]`.
///
/// Refuses non-finite poses and coincident robots (`α` is undefined at `d = 0`).
pub fn relative<T: Real>(leader: &Pose<T>, follower: &Pose<T>) -> Result<Relative<T>, Error> {
    Geometry::new(leader, follower, T::zero()).map(|g| g.relative)
}

/// The rate `η̇ = A u_L − B u_F` of the relative model, eq. (5).
pub fn relative_rate<T: Real>(
    geometry: &Geometry<T>,
    leader: &Twist<T>,
    follower: &Twist<T>,
) -> Relative<T> {
    Relative::from_vector(
        &(geometry.a() * leader.to_vector() - geometry.b() * follower.to_vector()),
    )
}

/// `x²` below which [`sinc`] takes its series (`lf_core::batch::advance`'s lanes select by it
/// too).
pub(crate) const SINC_SERIES_BELOW: f64 = 1e-6;

/// `sin(x)/x`, exact at 0; the series below |x| < 1e-3, where it is already exact to the last
/// bit of `f64`, so the integration needs no branch on `ω = 0`.
#[inline]
pub(crate) fn sinc<T: Real>(x: T) -> T {
    let x2 = x * x;
    if x2 < lit(SINC_SERIES_BELOW) {
        T::one() - x2 / lit(6.0) * (T::one() - x2 / lit(20.0))
    } else {
        x.sine() / x
    }
}

impl<T: Real> Pose<T> {
    /// The pose after holding the body twist `u` for `h` seconds: eq. (1) integrated exactly.
    ///
    /// With `θ₁ = θ₀ + ω h`, docs/simulation.md gives `Δx = (v_x (sin θ₁ − sin θ₀) + v_y (cos θ₁ − cos θ₀)) / ω`;
    /// by the sum-to-product identities this is the body velocity rotated to the mid-heading
    /// `θ₀ + ω h / 2` and scaled by `h · sinc(ω h / 2)`, which is stable as `ω h → 0`.
    #[inline]
    pub fn advance(&self, u: &Twist<T>, h: T) -> Pose<T> {
        let half_turn = u.omega * h * lit(0.5);
        let (s, c) = (self.theta + half_turn).sincos();
        let k = h * sinc(half_turn);
        Pose::new(
            self.x + k * (c * u.vx - s * u.vy),
            self.y + k * (s * u.vx + c * u.vy),
            self.theta + u.omega * h,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;
    use core::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    const TOL: f64 = 1e-12;

    #[test]
    fn relative_coordinates_by_hand() {
        // Leader at (1, 1), follower at the origin facing +y: d = √2, φ = π/4,
        // α = θ_F − φ = π/2 − π/4 = π/4.
        let leader = Pose::new(1.0, 1.0, 0.0);
        let follower = Pose::new(0.0, 0.0, FRAC_PI_2);
        let eta = relative(&leader, &follower).unwrap();
        assert_abs_diff_eq!(eta.distance, 2.0_f64.sqrt(), epsilon = TOL);
        assert_abs_diff_eq!(eta.alpha, FRAC_PI_4, epsilon = TOL);
        assert_abs_diff_eq!(eta.theta_f, FRAC_PI_2, epsilon = TOL);
        // γ = θ_L − φ = −π/4.
        let g = Geometry::new(&leader, &follower, 0.0).unwrap();
        assert_abs_diff_eq!(g.cos_gamma, FRAC_PI_4.cos(), epsilon = TOL);
        assert_abs_diff_eq!(g.sin_gamma, -FRAC_PI_4.sin(), epsilon = TOL);
    }

    #[test]
    fn alpha_is_wrapped() {
        // Leader straight behind (−x), follower facing +x: φ = π, α = 0 − π ≡ π.
        let eta = relative(&Pose::new(-1.0, 0.0, 0.0), &Pose::new(0.0, 0.0, 0.0)).unwrap();
        assert_abs_diff_eq!(eta.alpha, PI, epsilon = TOL);
        // A heading of 4π is kept as it is (never wrapped); α is wrapped.
        let eta = relative(
            &Pose::new(1.0, 0.0, 0.0),
            &Pose::new(0.0, 0.0, 4.0 * PI + 0.1),
        )
        .unwrap();
        assert_abs_diff_eq!(eta.theta_f, 4.0 * PI + 0.1, epsilon = TOL);
        assert_abs_diff_eq!(eta.alpha, 0.1, epsilon = 1e-12);
    }

    #[test]
    fn b_inverse_by_hand() {
        // α = 0, d = 2: B = [[1,0,0],[0,−½,−1],[0,0,−1]], B⁻¹ = [[1,0,0],[0,−2,2],[0,0,−1]].
        let b = b_matrix(1.0, 0.0, 2.0);
        let bi = b_inverse(1.0, 0.0, 2.0);
        assert_abs_diff_eq!(b[(1, 1)], -0.5, epsilon = TOL);
        assert_abs_diff_eq!(bi[(1, 1)], -2.0, epsilon = TOL);
        assert_abs_diff_eq!(bi[(1, 2)], 2.0, epsilon = TOL);
        assert_abs_diff_eq!(b * bi, Matrix3::identity(), epsilon = TOL);
        // det B = 1/d.
        assert_abs_diff_eq!(b.determinant(), 0.5, epsilon = TOL);
    }

    #[test]
    fn too_close_and_non_finite_are_refused() {
        let p = Pose::new(0.0, 0.0, 0.0);
        assert!(matches!(relative(&p, &p), Err(Error::TooClose { .. })));
        let near = Pose::new(0.005, 0.0, 0.0);
        assert!(matches!(
            Geometry::new(&near, &p, 0.05),
            Err(Error::TooClose { distance, minimum }) if (distance - 0.005).abs() < TOL && minimum == 0.05
        ));
        assert_eq!(
            relative(&Pose::new(f64::NAN, 0.0, 0.0), &p),
            Err(Error::NonFinite("leader pose"))
        );
    }

    #[test]
    fn advance_straight_and_on_an_arc() {
        // ω = 0: a straight line, 1 s at v_x = 1 along heading π/2 gives (0, 1).
        let p = Pose::new(0.0, 0.0, FRAC_PI_2).advance(&Twist::new(1.0, 0.0, 0.0), 1.0);
        assert_abs_diff_eq!(p.x, 0.0, epsilon = TOL);
        assert_abs_diff_eq!(p.y, 1.0, epsilon = TOL);
        // v_x = 1, ω = 1 from the origin facing +x: a unit circle centred at (0, 1);
        // after π/2 s the robot is at (1, 1) facing +y.
        let p = Pose::new(0.0, 0.0, 0.0).advance(&Twist::new(1.0, 0.0, 1.0), FRAC_PI_2);
        assert_abs_diff_eq!(p.x, 1.0, epsilon = TOL);
        assert_abs_diff_eq!(p.y, 1.0, epsilon = TOL);
        assert_abs_diff_eq!(p.theta, FRAC_PI_2, epsilon = TOL);
    }

    #[test]
    fn advance_matches_the_spec_formula_and_is_continuous_at_zero_rate() {
        let p0 = Pose::new(0.3, -0.2, 0.7);
        let (vx, vy, h) = (0.4, -0.3, 0.117);
        for omega in [0.9, 1e-3, 1e-6, 1e-9, 0.0, -1e-9, -0.5] {
            let p1 = p0.advance(&Twist::new(vx, vy, omega), h);
            let (t0, t1): (f64, f64) = (p0.theta, p0.theta + omega * h);
            let (dx, dy, tol) = if omega.abs() >= 1e-3 {
                // The exact formula, accurate where ω is not small.
                (
                    (vx * (t1.sin() - t0.sin()) + vy * (t1.cos() - t0.cos())) / omega,
                    (-vx * (t1.cos() - t0.cos()) + vy * (t1.sin() - t0.sin())) / omega,
                    1e-12,
                )
            } else {
                // ω → 0 limit: straight motion along the initial heading; the arc departs
                // from it by |ω| h² |v| / 2 to first order.
                (
                    h * (vx * t0.cos() - vy * t0.sin()),
                    h * (vx * t0.sin() + vy * t0.cos()),
                    omega.abs() * h * h * 0.5 + 1e-15,
                )
            };
            assert_abs_diff_eq!(p1.x - p0.x, dx, epsilon = tol);
            assert_abs_diff_eq!(p1.y - p0.y, dy, epsilon = tol);
        }
    }

    #[test]
    fn sinc_is_smooth_across_the_series_threshold() {
        for x in [0.0, 1e-8, 9.99e-4, 1.001e-3, 0.1] {
            let exact: f64 = if x == 0.0 { 1.0 } else { libm::sin(x) / x };
            assert_abs_diff_eq!(sinc(x), exact, epsilon = 1e-15);
        }
    }
}
