//! Mecanum wheel kinematics, eq. (14), its least-squares inverse, and a direction-preserving
//! saturation of the twist against a wheel-speed limit.

use crate::error::{Error, positive};
use crate::lanes::Lanes;
use crate::types::{Real, Twist, lit};
use nalgebra::Matrix4x3;

/// Wheel angular speeds `[ω₁, ω₂, ω₃, ω₄]`, rad/s, in the order of eq. (14).
pub type WheelSpeeds<T> = [T; 4];

/// No-load speed of the Dynamixel AX-12W in wheel mode at 12 V: 470 rev/min ≈ 49.2 rad/s.
pub const AX12W_NO_LOAD_SPEED: f64 = 470.0 * 2.0 * core::f64::consts::PI / 60.0;

/// A mecanum-wheeled base: half wheelbase `L`, half track `l` and wheel radius `r` (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mecanum<T> {
    half_length: T,
    half_width: T,
    wheel_radius: T,
    /// `1 / r`, for eq. (14) without a division a wheel.
    inverse_radius: T,
}

/// A twist after saturation, with the wheel speeds it gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Saturated<T> {
    /// The twist, scaled so that no wheel exceeds the limit.
    pub twist: Twist<T>,
    /// Wheel speeds of the scaled twist, rad/s.
    pub wheels: WheelSpeeds<T>,
    /// The factor in `(0, 1]` the twist was scaled by.
    pub scale: T,
    /// True when the limit acted (`scale < 1`).
    pub acted: bool,
}

impl<T: Real> Mecanum<T> {
    /// A validated base: `L`, `l`, `r` finite and `> 0` (m).
    pub fn new(half_length: T, half_width: T, wheel_radius: T) -> Result<Self, Error> {
        let wheel_radius = positive(wheel_radius, "wheel radius r")?;
        Ok(Self {
            half_length: positive(half_length, "half length L")?,
            half_width: positive(half_width, "half width l")?,
            wheel_radius,
            inverse_radius: T::one() / wheel_radius,
        })
    }

    /// The paper's robots: `L = 0.10 m`, `l = 0.05 m`, `r = 0.0275 m`.
    pub fn paper() -> Self {
        Self {
            half_length: lit(0.10),
            half_width: lit(0.05),
            wheel_radius: lit(0.0275),
            inverse_radius: T::one() / lit(0.0275),
        }
    }

    /// `L`, m.
    pub fn half_length(&self) -> T {
        self.half_length
    }

    /// `l`, m.
    pub fn half_width(&self) -> T {
        self.half_width
    }

    /// `r`, m.
    pub fn wheel_radius(&self) -> T {
        self.wheel_radius
    }

    /// The matrix `M` of eq. (14), so that `ω_wheels = (1/r) M u`.
    #[rustfmt::skip]
    pub fn matrix(&self) -> Matrix4x3<T> {
        let k = self.half_length + self.half_width;
        let i = T::one();
        Matrix4x3::new(
             i, i, -k,
            -i, i,  k,
            -i, i, -k,
             i, i,  k,
        )
    }

    /// Wheel speeds of a body twist, eq. (14), rad/s: `(1/r) M u` without the matrix, its
    /// rows the sums `v_x + v_y` and `v_y − v_x` with `± (L + l) ω`.
    #[inline]
    pub fn wheel_speeds(&self, twist: &Twist<T>) -> WheelSpeeds<T> {
        let along = twist.vx + twist.vy;
        let across = twist.vy - twist.vx;
        let turn = (self.half_length + self.half_width) * twist.omega;
        [along - turn, across + turn, across - turn, along + turn].map(|w| w * self.inverse_radius)
    }

    /// The body twist of four wheel speeds: the least-squares inverse of eq. (14).
    ///
    /// `M`'s columns are orthogonal (`MᵀM = diag(4, 4, 4(L+l)²)`), so the pseudo-inverse is
    /// `(MᵀM)⁻¹ Mᵀ` in closed form; exact for wheel speeds that come from a twist.
    pub fn twist(&self, wheels: &WheelSpeeds<T>) -> Twist<T> {
        let [w1, w2, w3, w4] = *wheels;
        let quarter_r = self.wheel_radius * lit(0.25);
        Twist::new(
            quarter_r * (w1 - w2 - w3 + w4),
            quarter_r * (w1 + w2 + w3 + w4),
            quarter_r * (-w1 + w2 - w3 + w4) / (self.half_length + self.half_width),
        )
    }

    /// Scales the whole twist so that no wheel exceeds `limit` (rad/s, `> 0`), keeping its
    /// direction; reports whether the limit acted.
    // Always inlined, for the same reason as `Geometry::with_trig`.
    #[inline(always)]
    pub fn saturate(&self, twist: &Twist<T>, limit: T) -> Result<Saturated<T>, Error> {
        let limit = positive(limit, "wheel speed limit")?;
        if limit < lit(1e-9) {
            return Err(Error::NotPositive(
                "wheel speed limit (at least 1e-9 rad/s)",
            ));
        }
        let twist = twist.check_finite("twist")?;
        let wheels = finite_wheels(self.wheel_speeds(&twist))?;
        let peak = wheels.iter().fold(T::zero(), |m, w| m.max(w.abs()));
        if peak > limit {
            // Found by fuzzing: a subnormal limit, or a twist some 1e300 times over it, makes
            // the scale subnormal (too coarse to keep the limit) or zero (no direction kept).
            if peak > limit * lit(1e30) {
                return Err(Error::NonFinite("wheel speeds (over 1e30 times the limit)"));
            }
            let scale = limit / peak;
            Ok(Saturated {
                twist: twist.scaled(scale),
                wheels: wheels.map(|w| w * scale),
                scale,
                acted: true,
            })
        } else {
            Ok(Saturated {
                twist,
                wheels,
                scale: T::one(),
                acted: false,
            })
        }
    }
}

impl Mecanum<f64> {
    /// [`Mecanum::wheel_speeds`] of each lane's twist `[v_x, v_y, ω]`: its operations in its
    /// order, so its bits.
    #[inline(always)]
    pub(crate) fn wheel_speeds_lanes<L: Lanes>(&self, [vx, vy, omega]: [L; 3]) -> [L; 4] {
        let along = vx + vy;
        let across = vy - vx;
        let turn = L::splat(self.half_length + self.half_width) * omega;
        let k = L::splat(self.inverse_radius);
        // Written out, not `map`: compiled without the caller's target features, a `map`
        // would make each AVX operation a call.
        [
            (along - turn) * k,
            (across + turn) * k,
            (across - turn) * k,
            (along + turn) * k,
        ]
    }
}

/// The wheel speeds if all are finite: a finite twist of extreme size can overflow eq. (14).
fn finite_wheels<T: Real>(w: WheelSpeeds<T>) -> Result<WheelSpeeds<T>, Error> {
    if w.iter().all(|x| x.is_finite()) {
        Ok(w)
    } else {
        Err(Error::NonFinite("wheel speeds"))
    }
}

/// How a body twist reaches the ground: the wheel geometry and, when saturation is on, the
/// wheel-speed limit every command is scaled to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive<T> {
    base: Mecanum<T>,
    limit: Option<T>,
}

impl<T: Real> Drive<T> {
    /// A drive on `base`; `limit` (rad/s, `> 0`) or `None` for no saturation.
    pub fn new(base: Mecanum<T>, limit: Option<T>) -> Result<Self, Error> {
        if let Some(l) = limit {
            positive(l, "wheel speed limit")?;
        }
        Ok(Self { base, limit })
    }

    /// The wheel geometry.
    pub fn base(&self) -> &Mecanum<T> {
        &self.base
    }

    /// The wheel-speed limit, rad/s, if saturation is on.
    pub fn limit(&self) -> Option<T> {
        self.limit
    }

    /// The command as driven: saturated against the limit (direction kept), or as it is with
    /// its wheel speeds when there is none. Refuses a non-finite twist.
    // Always inlined, for the same reason as `Geometry::with_trig`.
    #[inline(always)]
    pub fn apply(&self, twist: &Twist<T>) -> Result<Saturated<T>, Error> {
        match self.limit {
            Some(limit) => self.base.saturate(twist, limit),
            None => Ok(Saturated {
                twist: twist.check_finite("twist")?,
                wheels: finite_wheels(self.base.wheel_speeds(twist))?,
                scale: T::one(),
                acted: false,
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    const TOL: f64 = 1e-12;

    #[test]
    fn wheel_speeds_by_hand() {
        // v_x = 0.11 m/s: (1/r)[1, −1, −1, 1] · 0.11 = ±4 rad/s with r = 0.0275.
        let m = Mecanum::<f64>::paper();
        let w = m.wheel_speeds(&Twist::new(0.11, 0.0, 0.0));
        for (got, want) in w.iter().zip([4.0, -4.0, -4.0, 4.0]) {
            assert_abs_diff_eq!(*got, want, epsilon = TOL);
        }
        // ω = 1 rad/s: (L + l)/r = 0.15 / 0.0275 ≈ 5.4545 rad/s, signs [−, +, −, +].
        let w = m.wheel_speeds(&Twist::new(0.0, 0.0, 1.0));
        let k = 0.15 / 0.0275;
        for (got, want) in w.iter().zip([-k, k, -k, k]) {
            assert_abs_diff_eq!(*got, want, epsilon = TOL);
        }
        // And back.
        let t = m.twist(&w);
        assert_abs_diff_eq!(
            t.to_vector(),
            Twist::new(0.0, 0.0, 1.0).to_vector(),
            epsilon = TOL
        );
    }

    #[test]
    fn ax12w_limit() {
        assert_abs_diff_eq!(AX12W_NO_LOAD_SPEED, 49.218_284_906_240_3, epsilon = 1e-9);
    }

    #[test]
    fn saturation_scales_the_whole_twist() {
        // v_y = 2 m/s gives 72.7 rad/s on every wheel; limited to 49.2 the scale is 49.2/72.7.
        let m = Mecanum::<f64>::paper();
        let s = m
            .saturate(&Twist::new(0.0, 2.0, 0.5), AX12W_NO_LOAD_SPEED)
            .unwrap();
        assert!(s.acted);
        let peak = s.wheels.iter().fold(0.0_f64, |a, w| a.max(w.abs()));
        assert_abs_diff_eq!(peak, AX12W_NO_LOAD_SPEED, epsilon = 1e-9);
        assert_abs_diff_eq!(s.twist.vy / s.twist.omega, 4.0, epsilon = TOL);
        let calm = m
            .saturate(&Twist::new(0.1, 0.0, 0.0), AX12W_NO_LOAD_SPEED)
            .unwrap();
        assert!(!calm.acted);
        assert_eq!(calm.scale, 1.0);
    }

    #[test]
    fn bad_geometry_and_limits_are_refused() {
        assert_eq!(
            Mecanum::new(0.1, 0.0, 0.03),
            Err(Error::NotPositive("half width l"))
        );
        assert_eq!(
            Mecanum::new(0.1, 0.05, f64::NAN),
            Err(Error::NonFinite("wheel radius r"))
        );
        let m = Mecanum::<f64>::paper();
        assert_eq!(
            m.saturate(&Twist::default(), -1.0),
            Err(Error::NotPositive("wheel speed limit"))
        );
        assert_eq!(
            m.saturate(&Twist::new(f64::NAN, 0.0, 0.0), 10.0),
            Err(Error::NonFinite("twist"))
        );
        // Found by fuzzing: a subnormal limit, or a twist 1e30 times over the limit, would
        // leave a scale too coarse (or zero) to keep the limit and the direction.
        assert_eq!(
            m.saturate(&Twist::new(1.0, 0.0, 0.0), 1e-310),
            Err(Error::NotPositive(
                "wheel speed limit (at least 1e-9 rad/s)"
            ))
        );
        assert_eq!(
            m.saturate(&Twist::new(1e300, 0.0, 0.0), 1.0),
            Err(Error::NonFinite("wheel speeds (over 1e30 times the limit)"))
        );
        assert_eq!(
            m.saturate(&Twist::new(1e308, 1e308, 0.0), 1.0),
            Err(Error::NonFinite("wheel speeds"))
        );
    }
}
