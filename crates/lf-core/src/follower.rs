//! The follower's feedback-linearizing law, eq. (6)-(7): `u_F = B⁻¹ (A u_L − p_d)`.

use crate::error::{Error, positive};
use crate::model::Geometry;
use crate::reference::Reference;
use crate::types::{Pose, Real, Relative, Twist, lit};

/// The gains `K = diag(k_d, k_α, k_θ)` of eq. (7) and (9) (1/s), each finite and `> 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains<T> {
    k_distance: T,
    k_alpha: T,
    k_theta: T,
}

impl<T: Real> Gains<T> {
    /// Validated gains (1/s): refuses NaN, infinities and values `≤ 0`, since `−K` must be
    /// Hurwitz for Theorem 1.
    pub fn new(k_distance: T, k_alpha: T, k_theta: T) -> Result<Self, Error> {
        Ok(Self {
            k_distance: positive(k_distance, "gain k_d")?,
            k_alpha: positive(k_alpha, "gain k_alpha")?,
            k_theta: positive(k_theta, "gain k_theta")?,
        })
    }

    /// The gains of the paper's experiment 1 (Fig. 5): `k = diag(0.4, 0.07, 0.07)`, 1/s.
    pub fn paper() -> Self {
        Self {
            k_distance: lit(0.4),
            k_alpha: lit(0.07),
            k_theta: lit(0.07),
        }
    }

    /// `k_d`, 1/s.
    pub fn k_distance(&self) -> T {
        self.k_distance
    }

    /// `k_α`, 1/s.
    pub fn k_alpha(&self) -> T {
        self.k_alpha
    }

    /// `k_θ`, 1/s.
    pub fn k_theta(&self) -> T {
        self.k_theta
    }
}

/// What one evaluation of the follower law computed: the command and the state it used.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowerStep<T> {
    /// The follower's body twist `u_F`, eq. (6).
    pub twist: Twist<T>,
    /// The relative state `η` of the poses the law was given, eq. (2).
    pub relative: Relative<T>,
    /// The error `e = η − η*`, angles wrapped to `(−π, π]`.
    pub error: Relative<T>,
}

/// The follower's controller: validated gains and the minimum distance it accepts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Follower<T> {
    gains: Gains<T>,
    min_distance: T,
}

impl<T: Real> Follower<T> {
    /// Default minimum distance, m: 5 cm, well inside the paper's robots' own size.
    pub fn default_min_distance() -> T {
        lit(0.05)
    }

    /// A follower with the given gains that refuses distances below `min_distance` (m, `> 0`).
    pub fn new(gains: Gains<T>, min_distance: T) -> Result<Self, Error> {
        Ok(Self {
            gains,
            min_distance: positive(min_distance, "minimum distance")?,
        })
    }

    /// The gains.
    pub fn gains(&self) -> &Gains<T> {
        &self.gains
    }

    /// The minimum distance, m.
    pub fn min_distance(&self) -> T {
        self.min_distance
    }

    /// Follower twist that linearizes the relative dynamics, eq. (6)-(7).
    #[inline]
    pub fn control(
        &self,
        leader: &Pose<T>,
        follower: &Pose<T>,
        u_leader: &Twist<T>,
        reference: &Reference<T>,
    ) -> Result<Twist<T>, Error> {
        self.step(leader, follower, u_leader, reference)
            .map(|s| s.twist)
    }

    /// Eq. (6)-(7) with the state they used: `u_F = B⁻¹ (A u_L − p_d)`,
    /// `p_d = η̇* − K e`, so that the closed loop is `ė = −K e`, eq. (9).
    ///
    /// Refuses non-finite input and a distance below the minimum with a typed error.
    #[inline]
    pub fn step(
        &self,
        leader: &Pose<T>,
        follower: &Pose<T>,
        u_leader: &Twist<T>,
        reference: &Reference<T>,
    ) -> Result<FollowerStep<T>, Error> {
        self.step_trig(
            leader,
            leader.theta.sincos(),
            follower,
            follower.theta.sincos(),
            u_leader,
            reference,
        )
    }

    /// [`Follower::step`] with `(sin θ, cos θ)` of both measured headings already computed.
    // Always inlined, for the same reason as `Geometry::with_trig`.
    #[inline(always)]
    pub fn step_trig(
        &self,
        leader: &Pose<T>,
        leader_trig: (T, T),
        follower: &Pose<T>,
        follower_trig: (T, T),
        u_leader: &Twist<T>,
        reference: &Reference<T>,
    ) -> Result<FollowerStep<T>, Error> {
        check_inputs(u_leader, reference)?;
        let g = Geometry::with_trig(
            leader,
            leader_trig,
            follower,
            follower_trig,
            self.min_distance,
        )?;
        self.checked_law(&g, u_leader, reference)
    }

    /// The law, its twist refused where not finite.
    #[inline(always)]
    fn checked_law(
        &self,
        g: &Geometry<T>,
        u_leader: &Twist<T>,
        reference: &Reference<T>,
    ) -> Result<FollowerStep<T>, Error> {
        let step = self.law(g, u_leader, reference);
        // Finite inputs of extreme size can overflow the law's products: refused, not passed on.
        step.twist.check_finite("follower twist")?;
        Ok(step)
    }

    /// The law proper, on a geometry of finite poses. Always inlined: when it had a second
    /// caller, the Cortex-M3's build (`opt-level = "s"`) kept it out of line, 80 instructions
    /// a sample more.
    #[inline(always)]
    fn law(
        &self,
        g: &Geometry<T>,
        u_leader: &Twist<T>,
        reference: &Reference<T>,
    ) -> FollowerStep<T> {
        let eta = g.relative;
        let error = eta.error_from(&reference.eta);
        // p_d of eq. (7).
        let rate = &reference.eta_rate;
        let p_d = Relative::new(
            rate.distance - self.gains.k_distance * error.distance,
            rate.alpha - self.gains.k_alpha * error.alpha,
            rate.theta_f - self.gains.k_theta * error.theta_f,
        );
        // B⁻¹ (A u_L − p_d), the zeros of A and B⁻¹ left out (A's last row is zero).
        let a_u = g.a_times(u_leader);
        let v = Relative::new(
            a_u.distance - p_d.distance,
            a_u.alpha - p_d.alpha,
            -p_d.theta_f,
        );
        FollowerStep {
            twist: g.b_inverse_times(&v),
            relative: eta,
            error,
        }
    }
}

/// What the law reads besides the poses, refused where not finite.
#[inline(always)]
fn check_inputs<T: Real>(u_leader: &Twist<T>, reference: &Reference<T>) -> Result<(), Error> {
    u_leader.check_finite("leader twist")?;
    reference.eta.check_finite("reference")?;
    reference.eta_rate.check_finite("reference rate")?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::relative_rate;
    use approx::assert_abs_diff_eq;
    use nalgebra::Vector3;

    const TOL: f64 = 1e-12;

    #[test]
    fn the_papers_gains_are_experiment_1s_validated() {
        assert_eq!(Gains::<f64>::paper(), Gains::new(0.4, 0.07, 0.07).unwrap());
        assert_eq!(Gains::<f32>::paper(), Gains::new(0.4, 0.07, 0.07).unwrap());
    }

    fn paper_follower() -> Follower<f64> {
        Follower::new(Gains::paper(), 0.05).unwrap()
    }

    #[test]
    fn at_rest_in_formation_the_follower_stays() {
        // Leader at (0.35, 0), follower at the origin, both facing +x: d = 0.35, α = 0.
        // With u_L = 0 and the Theorem 2 reference (d̄ = 0.35, ᾱ = 0), e = 0 and u_F = 0.
        let leader = Pose::new(0.35, 0.0, 0.0);
        let follower = Pose::new(0.0, 0.0, 0.0);
        let r = Reference::rigid_body(0.35, 0.0, 0.0, 0.0);
        let s = paper_follower()
            .step(&leader, &follower, &Twist::default(), &r)
            .unwrap();
        assert_abs_diff_eq!(s.twist.to_vector(), Vector3::zeros(), epsilon = TOL);
        assert_abs_diff_eq!(s.error.to_vector(), Vector3::zeros(), epsilon = TOL);
    }

    #[test]
    fn distance_error_alone_drives_along_the_bearing() {
        // Same geometry but d = 0.45, d̄ = 0.35: e_d = 0.1, p_d = [−0.04, 0, 0].
        // α = 0, so B⁻¹ p_d... u_F = B⁻¹(−p_d) = [0.04, 0, 0]: the follower closes in along +x.
        let leader = Pose::new(0.45, 0.0, 0.0);
        let follower = Pose::new(0.0, 0.0, 0.0);
        let r = Reference::rigid_body(0.35, 0.0, 0.0, 0.0);
        let s = paper_follower()
            .step(&leader, &follower, &Twist::default(), &r)
            .unwrap();
        assert_abs_diff_eq!(s.error.distance, 0.1, epsilon = TOL);
        assert_abs_diff_eq!(s.twist.vx, 0.04, epsilon = TOL);
        assert_abs_diff_eq!(s.twist.vy, 0.0, epsilon = TOL);
        assert_abs_diff_eq!(s.twist.omega, 0.0, epsilon = TOL);
    }

    #[test]
    fn heading_error_alone_turns_the_follower_and_moves_it_sideways() {
        // In formation but θ_F = 0.1, θ_L = 0: α = 0.1, e_α = 0.1, e_θ = 0.1.
        // p_d = [0, −0.007, −0.007]; u_F = B⁻¹(−p_d) with d = 0.35:
        //   ω_F = −(0.007) ... third row [0, 0, −1] · [0, 0.007, 0.007] = −0.007.
        let leader = Pose::new(0.35, 0.0, 0.0);
        let follower = Pose::new(0.0, 0.0, 0.1);
        let r = Reference::rigid_body(0.35, 0.0, 0.0, 0.0);
        let s = paper_follower()
            .step(&leader, &follower, &Twist::default(), &r)
            .unwrap();
        assert_abs_diff_eq!(s.error.alpha, 0.1, epsilon = TOL);
        assert_abs_diff_eq!(s.error.theta_f, 0.1, epsilon = TOL);
        assert_abs_diff_eq!(s.twist.omega, -0.007, epsilon = TOL);
        // The α-row: −d cos α · 0.007 + d cos α · 0.007 = 0 for v_y; v_x likewise cancels.
        assert_abs_diff_eq!(s.twist.vx, 0.0, epsilon = TOL);
        assert_abs_diff_eq!(s.twist.vy, 0.0, epsilon = TOL);
    }

    #[test]
    fn closed_loop_rate_is_minus_k_e() {
        let leader = Pose::new(0.46, -0.027, -0.3909);
        let follower = Pose::new(0.349, -0.297, -0.7115);
        let u_l = Twist::new(0.2, -0.05, 0.3);
        let r = Reference::rigid_body(0.35, 0.0, leader.theta, u_l.omega);
        let f = paper_follower();
        let s = f.step(&leader, &follower, &u_l, &r).unwrap();
        let g = Geometry::new(&leader, &follower, 0.05).unwrap();
        let eta_dot = relative_rate(&g, &u_l, &s.twist);
        assert_abs_diff_eq!(eta_dot.distance, -0.4 * s.error.distance, epsilon = TOL);
        assert_abs_diff_eq!(eta_dot.alpha, -0.07 * s.error.alpha, epsilon = TOL);
        assert_abs_diff_eq!(
            eta_dot.theta_f - u_l.omega,
            -0.07 * s.error.theta_f,
            epsilon = TOL
        );
    }

    #[test]
    fn bad_input_is_refused() {
        assert_eq!(
            Gains::new(0.0, 1.0, 1.0),
            Err(Error::NotPositive("gain k_d"))
        );
        assert_eq!(
            Gains::new(1.0, -1.0, 1.0),
            Err(Error::NotPositive("gain k_alpha"))
        );
        assert_eq!(
            Gains::new(1.0, 1.0, f64::NAN),
            Err(Error::NonFinite("gain k_theta"))
        );
        let g = Gains::new(1.0, 1.0, 1.0).unwrap();
        assert_eq!(
            Follower::new(g, 0.0),
            Err(Error::NotPositive("minimum distance"))
        );
        let f = Follower::new(g, 0.05).unwrap();
        let p = Pose::new(0.0, 0.0, 0.0);
        let r = Reference::rigid_body(0.35, 0.0, 0.0, 0.0);
        let too_close = f.control(&Pose::new(0.01, 0.0, 0.0), &p, &Twist::default(), &r);
        assert!(matches!(too_close, Err(Error::TooClose { .. })));
        let nan_twist = f.control(
            &Pose::new(1.0, 0.0, 0.0),
            &p,
            &Twist::new(f64::NAN, 0.0, 0.0),
            &r,
        );
        assert_eq!(nan_twist, Err(Error::NonFinite("leader twist")));
        let bad_ref = Reference::rigid_body(f64::INFINITY, 0.0, 0.0, 0.0);
        assert_eq!(
            f.control(&Pose::new(1.0, 0.0, 0.0), &p, &Twist::default(), &bad_ref),
            Err(Error::NonFinite("reference"))
        );
    }
}
