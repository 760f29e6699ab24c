//! The follower's references `η*`, `η̇*`: Theorem 2 (rigid body), Corollary 4 (marching) and a
//! time-varying "flexible" formation, the future work the paper names.

use crate::error::{Error, finite, positive};
use crate::types::{Pose, Real, Relative};

/// A reference `η* = [d*, α*, θ_F*]` with its rate `η̇*` for the follower law, eq. (7).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference<T> {
    /// `η*` (m, rad, rad).
    pub eta: Relative<T>,
    /// `η̇*` (m/s, rad/s, rad/s).
    pub eta_rate: Relative<T>,
}

impl<T: Real> Reference<T> {
    /// Any reference, e.g. a time-varying one: `η*` and `η̇*`.
    pub fn new(eta: Relative<T>, eta_rate: Relative<T>) -> Self {
        Self { eta, eta_rate }
    }

    /// Theorem 2: `d* = d̄`, `α* = ᾱ` constant, `θ_F* = θ_L`, so `θ̇_F* = ω_L`.
    ///
    /// `leader_heading` (rad) and `leader_omega` (rad/s) are the measured leader heading and
    /// the leader's commanded angular velocity of this sample (docs/simulation.md).
    pub fn rigid_body(distance: T, angle: T, leader_heading: T, leader_omega: T) -> Self {
        let zero = T::zero();
        Self::new(
            Relative::new(distance, angle, leader_heading),
            Relative::new(zero, zero, leader_omega),
        )
    }

    /// Corollary 4: `d* = d̄`, `α* = θ_F* = θ_L`, so `α̇* = θ̇_F* = ω_L` (marching).
    pub fn marching(distance: T, leader_heading: T, leader_omega: T) -> Self {
        Self::new(
            Relative::new(distance, leader_heading, leader_heading),
            Relative::new(T::zero(), leader_omega, leader_omega),
        )
    }
}

/// The follower's steady-state position in the leader's frame under Theorem 2:
/// `R(θ_L)ᵀ (p_F − p_L) = [−d̄ cos ᾱ, d̄ sin ᾱ]` (m), the rigid-body identity (11) = (13).
pub fn rigid_body_offset<T: Real>(distance: T, angle: T) -> [T; 2] {
    let (s, c) = angle.sincos();
    [-distance * c, distance * s]
}

/// The true formation error of an edge holding `formation`: `η` of the true poses of `parent`
/// and `child` (eq. (2): `d`, `α = θ_F − atan2(y_p − y_F, x_p − x_F)` wrapped, `θ_F`) minus
/// the reference `η*` evaluated as the law evaluates it, but from the parent's true heading (and its
/// commanded `ω`, which only moves `η̇*`), angles wrapped. NaN if the two coincide. Computed
/// with one `atan2` rather than the law's geometry (two `sincos` more), since a summary
/// evaluates it on every edge of every sample; the two agree to the last bits (1e-15).
// Always inlined, for the same reason as `Geometry::with_trig`: its result comes back through
// memory, and the summary read it in loads the store buffer cannot forward.
#[inline(always)]
pub fn true_error(
    formation: &Formation<f64>,
    parent: &Pose<f64>,
    child: &Pose<f64>,
    parent_omega: f64,
    t: f64,
) -> Relative<f64> {
    let reference = formation.reference(t, parent.theta, parent_omega);
    let (dx, dy) = (parent.x - child.x, parent.y - child.y);
    // libm's square root is correctly rounded, as every IEEE 754 one: the same bits anywhere.
    let d = libm::sqrt(dx * dx + dy * dy);
    if d.is_nan() || d <= 0.0 {
        return Relative::new(f64::NAN, f64::NAN, f64::NAN);
    }
    let alpha = crate::wrap_angle(child.theta - dy.arctan2(dx));
    Relative::new(d, alpha, child.theta).error_from(&reference.eta)
}

/// A smooth scalar profile `v(t) = mean + amplitude · sin(2π t / period + phase)` with its
/// exact derivative, for time-varying references.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile<T> {
    mean: T,
    amplitude: T,
    period_secs: T,
    phase: T,
}

impl<T: Real> Profile<T> {
    /// A validated profile: all finite, `period_secs > 0`.
    pub fn new(mean: T, amplitude: T, period_secs: T, phase: T) -> Result<Self, Error> {
        Ok(Self {
            mean: finite(mean, "profile mean")?,
            amplitude: finite(amplitude, "profile amplitude")?,
            period_secs: positive(period_secs, "profile period")?,
            phase: finite(phase, "profile phase")?,
        })
    }

    /// A constant profile.
    pub fn constant(value: T) -> Result<Self, Error> {
        Self::new(value, T::zero(), T::one(), T::zero())
    }

    /// The smallest value the profile takes.
    pub fn min(&self) -> T {
        self.mean - self.amplitude.abs()
    }

    /// Value and rate at time `t` (s).
    pub fn at(&self, t: T) -> (T, T) {
        let w = T::two_pi() / self.period_secs;
        let (s, c) = (w * t + self.phase).sincos();
        (self.mean + self.amplitude * s, self.amplitude * w * c)
    }
}

/// Which reference a formation asks of the follower.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FormationKind<T> {
    /// Theorem 2 with `d̄` (m) and `ᾱ` (rad).
    RigidBody {
        /// `d̄`, m.
        distance: T,
        /// `ᾱ`, rad.
        angle: T,
    },
    /// Corollary 4 with `d̄` (m).
    Marching {
        /// `d̄`, m.
        distance: T,
    },
    /// A flexible formation: `d*(t)`, `α*(t)` and `θ_F* = θ_L + δ(t)`. With constant
    /// profiles and `δ = 0` it is Theorem 2.
    Flexible {
        /// `d*(t)`, m.
        distance: Profile<T>,
        /// `α*(t)`, rad.
        angle: Profile<T>,
        /// `δ(t)`, the follower's heading offset from the leader's, rad.
        heading_offset: Profile<T>,
    },
}

/// A validated formation: produces the follower's reference each sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Formation<T> {
    kind: FormationKind<T>,
}

impl<T: Real> Formation<T> {
    /// Theorem 2's rigid body at distance `d̄ > 0` (m) and angle `ᾱ` (rad).
    pub fn rigid_body(distance: T, angle: T) -> Result<Self, Error> {
        Ok(Self {
            kind: FormationKind::RigidBody {
                distance: positive(distance, "formation distance")?,
                angle: finite(angle, "formation angle")?,
            },
        })
    }

    /// Corollary 4's marching formation at distance `d̄ > 0` (m).
    pub fn marching(distance: T) -> Result<Self, Error> {
        Ok(Self {
            kind: FormationKind::Marching {
                distance: positive(distance, "formation distance")?,
            },
        })
    }

    /// A flexible formation; its distance profile must stay `> 0`.
    pub fn flexible(
        distance: Profile<T>,
        angle: Profile<T>,
        heading_offset: Profile<T>,
    ) -> Result<Self, Error> {
        positive(distance.min(), "formation distance (its minimum)")?;
        Ok(Self {
            kind: FormationKind::Flexible {
                distance,
                angle,
                heading_offset,
            },
        })
    }

    /// Which formation this is.
    pub fn kind(&self) -> &FormationKind<T> {
        &self.kind
    }

    /// The reference at time `t` (s), given the measured leader heading (rad) and the leader's
    /// commanded angular velocity (rad/s).
    // Always inlined: its 48-byte `Reference` came back through the stack, read in 32-byte
    // loads that no single store covers, which the store buffer cannot forward (perf, the
    // level walk).
    #[inline(always)]
    pub fn reference(&self, t: T, leader_heading: T, leader_omega: T) -> Reference<T> {
        match self.kind {
            FormationKind::RigidBody { distance, angle } => {
                Reference::rigid_body(distance, angle, leader_heading, leader_omega)
            }
            FormationKind::Marching { distance } => {
                Reference::marching(distance, leader_heading, leader_omega)
            }
            FormationKind::Flexible {
                distance,
                angle,
                heading_offset,
            } => {
                let (d, d_rate) = distance.at(t);
                let (a, a_rate) = angle.at(t);
                let (h, h_rate) = heading_offset.at(t);
                Reference::new(
                    Relative::new(d, a, leader_heading + h),
                    Relative::new(d_rate, a_rate, leader_omega + h_rate),
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;
    use core::f64::consts::{FRAC_PI_2, PI};

    const TOL: f64 = 1e-12;

    #[test]
    fn theorem_2_and_corollary_4_references() {
        let r = Reference::rigid_body(0.35, 0.2, 1.0, 0.3);
        assert_eq!(r.eta.to_array(), [0.35, 0.2, 1.0]);
        assert_eq!(r.eta_rate.to_array(), [0.0, 0.0, 0.3]);
        let m = Reference::marching(0.35, 1.0, 0.3);
        assert_eq!(m.eta.to_array(), [0.35, 1.0, 1.0]);
        assert_eq!(m.eta_rate.to_array(), [0.0, 0.3, 0.3]);
    }

    #[test]
    fn rigid_body_offset_by_hand() {
        // ᾱ = 0: the follower sits d̄ behind the leader on its x axis.
        let [x, y] = rigid_body_offset(0.35, 0.0);
        assert_abs_diff_eq!(x, -0.35, epsilon = TOL);
        assert_abs_diff_eq!(y, 0.0, epsilon = TOL);
        // ᾱ = π/2: on the leader's +y axis.
        let [x, y] = rigid_body_offset(0.35, FRAC_PI_2);
        assert_abs_diff_eq!(x, 0.0, epsilon = TOL);
        assert_abs_diff_eq!(y, 0.35, epsilon = TOL);
    }

    #[test]
    fn profile_value_and_rate() {
        // 0.35 + 0.05 sin(2π t / 10): at t = 2.5 s the sine peaks and the rate is zero.
        let p = Profile::new(0.35, 0.05, 10.0, 0.0).unwrap();
        let (v, r) = p.at(2.5);
        assert_abs_diff_eq!(v, 0.40, epsilon = TOL);
        assert_abs_diff_eq!(r, 0.0, epsilon = TOL);
        // At t = 0 the rate is A · 2π / P = 0.05 · 2π / 10.
        assert_abs_diff_eq!(p.at(0.0).1, 0.01 * PI, epsilon = TOL);
        assert_abs_diff_eq!(p.min(), 0.30, epsilon = TOL);
    }

    #[test]
    fn formations_validate_and_produce_references() {
        assert_eq!(
            Formation::rigid_body(0.0, 0.0),
            Err(Error::NotPositive("formation distance"))
        );
        assert_eq!(
            Formation::marching(f64::NAN),
            Err(Error::NonFinite("formation distance"))
        );
        assert_eq!(
            Profile::new(0.3, 0.1, 0.0, 0.0),
            Err(Error::NotPositive("profile period"))
        );
        let shrinking = Profile::new(0.1, 0.2, 10.0, 0.0).unwrap();
        let zero = Profile::constant(0.0).unwrap();
        assert!(Formation::flexible(shrinking, zero, zero).is_err());
        let steady = Formation::flexible(Profile::constant(0.35).unwrap(), zero, zero).unwrap();
        let rigid = Formation::rigid_body(0.35, 0.0).unwrap();
        assert_eq!(
            steady.reference(3.0, 0.5, 0.1),
            rigid.reference(3.0, 0.5, 0.1)
        );
    }
}
