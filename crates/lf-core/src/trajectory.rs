//! Leader trajectories: position, velocity, heading and heading rate at time `t`. The paper's
//! circle, a straight line and a figure-eight, each headed along its velocity plus an offset
//! (the paper uses `−π/2`).

use crate::error::{Error, finite, positive};
use crate::types::{Pose, Real, WorldVelocity};

/// The leader's desired pose `ξ_L*(t)` and its rate `ξ̇_L*(t)`, world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrajectorySample<T> {
    /// `ξ_L* = [m_x, m_y, θ*]` (m, m, rad); the heading may be wrapped.
    pub pose: Pose<T>,
    /// `ξ̇_L* = [ṁ_x, ṁ_y, θ̇*]` (m/s, m/s, rad/s).
    pub velocity: WorldVelocity<T>,
}

/// Anything the leader can track.
pub trait Trajectory<T: Real> {
    /// The desired pose and rate at time `t` (s).
    fn sample(&self, t: T) -> TrajectorySample<T>;
}

/// Heading `atan2(ṁ_y, ṁ_x) + offset` and its rate `(ṁ_x m̈_y − ṁ_y m̈_x) / (ṁ_x² + ṁ_y²)`
/// from a path's velocity and acceleration. A path at rest keeps the offset heading.
fn headed<T: Real>(p: [T; 2], v: [T; 2], a: [T; 2], offset: T) -> TrajectorySample<T> {
    let [vx, vy] = v;
    let [ax, ay] = a;
    let speed2 = vx * vx + vy * vy;
    let rate = if speed2 > T::zero() {
        (vx * ay - vy * ax) / speed2
    } else {
        T::zero()
    };
    TrajectorySample {
        pose: Pose::new(p[0], p[1], vy.arctan2(vx) + offset),
        velocity: WorldVelocity::new(vx, vy, rate),
    }
}

/// A circle traversed clockwise from its top: `m_x = c_x + ρ sin(2πt/P + φ)`,
/// `m_y = c_y + ρ cos(2πt/P + φ)`, the paper's leader reference with `ρ = 0.7 m`, `P = 20 s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle<T> {
    center: [T; 2],
    radius: T,
    period_secs: T,
    phase: T,
    heading_offset: T,
}

impl<T: Real> Circle<T> {
    /// A validated circle: radius (m) and period (s) `> 0`, everything finite.
    pub fn new(
        center: [T; 2],
        radius: T,
        period_secs: T,
        phase: T,
        heading_offset: T,
    ) -> Result<Self, Error> {
        Ok(Self {
            center: [
                finite(center[0], "circle center")?,
                finite(center[1], "circle center")?,
            ],
            radius: positive(radius, "circle radius")?,
            period_secs: positive(period_secs, "circle period")?,
            phase: finite(phase, "circle phase")?,
            heading_offset: finite(heading_offset, "heading offset")?,
        })
    }

    /// The paper's circle: centre at the origin, 0.7 m, 20 s, heading offset `−π/2`.
    pub fn paper() -> Self {
        Self {
            center: [T::zero(), T::zero()],
            radius: crate::types::lit(0.7),
            period_secs: crate::types::lit(20.0),
            phase: T::zero(),
            heading_offset: -T::frac_pi_2(),
        }
    }

    /// Time for one lap, s.
    pub fn period_secs(&self) -> T {
        self.period_secs
    }
}

impl<T: Real> Trajectory<T> for Circle<T> {
    fn sample(&self, t: T) -> TrajectorySample<T> {
        let w = T::two_pi() / self.period_secs;
        let (s, c) = (w * t + self.phase).sincos();
        let r = self.radius;
        headed(
            [self.center[0] + r * s, self.center[1] + r * c],
            [r * w * c, -r * w * s],
            [-r * w * w * s, -r * w * w * c],
            self.heading_offset,
        )
    }
}

/// A straight line at constant velocity: `m = start + v t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line<T> {
    start: [T; 2],
    velocity: [T; 2],
    heading_offset: T,
}

impl<T: Real> Line<T> {
    /// A validated line: start (m) and velocity (m/s) finite.
    pub fn new(start: [T; 2], velocity: [T; 2], heading_offset: T) -> Result<Self, Error> {
        Ok(Self {
            start: [
                finite(start[0], "line start")?,
                finite(start[1], "line start")?,
            ],
            velocity: [
                finite(velocity[0], "line velocity")?,
                finite(velocity[1], "line velocity")?,
            ],
            heading_offset: finite(heading_offset, "heading offset")?,
        })
    }
}

impl<T: Real> Trajectory<T> for Line<T> {
    fn sample(&self, t: T) -> TrajectorySample<T> {
        let [vx, vy] = self.velocity;
        headed(
            [self.start[0] + vx * t, self.start[1] + vy * t],
            [vx, vy],
            [T::zero(), T::zero()],
            self.heading_offset,
        )
    }
}

/// A figure-eight (lemniscate of Gerono): `m_x = c_x + a sin(ωt)`, `m_y = c_y + b sin(2ωt)`,
/// `ω = 2π/P`; its speed never vanishes, so its heading is always defined.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FigureEight<T> {
    center: [T; 2],
    half_width: T,
    half_height: T,
    period_secs: T,
    heading_offset: T,
}

impl<T: Real> FigureEight<T> {
    /// A validated figure-eight: half width `a` and half height `b` (m) and period (s) `> 0`.
    pub fn new(
        center: [T; 2],
        half_width: T,
        half_height: T,
        period_secs: T,
        heading_offset: T,
    ) -> Result<Self, Error> {
        Ok(Self {
            center: [
                finite(center[0], "figure-eight center")?,
                finite(center[1], "figure-eight center")?,
            ],
            half_width: positive(half_width, "figure-eight half width")?,
            half_height: positive(half_height, "figure-eight half height")?,
            period_secs: positive(period_secs, "figure-eight period")?,
            heading_offset: finite(heading_offset, "heading offset")?,
        })
    }

    /// Time for one lap, s.
    pub fn period_secs(&self) -> T {
        self.period_secs
    }
}

impl<T: Real> Trajectory<T> for FigureEight<T> {
    fn sample(&self, t: T) -> TrajectorySample<T> {
        let w = T::two_pi() / self.period_secs;
        let two: T = crate::types::lit(2.0);
        let four: T = crate::types::lit(4.0);
        let (s1, c1) = (w * t).sincos();
        let (s2, c2) = (two * w * t).sincos();
        let (a, b) = (self.half_width, self.half_height);
        headed(
            [self.center[0] + a * s1, self.center[1] + b * s2],
            [a * w * c1, two * b * w * c2],
            [-a * w * w * s1, -four * b * w * w * s2],
            self.heading_offset,
        )
    }
}

/// One of the built-in paths, without dynamic dispatch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Path<T> {
    /// A circle.
    Circle(Circle<T>),
    /// A straight line.
    Line(Line<T>),
    /// A figure-eight.
    FigureEight(FigureEight<T>),
}

impl<T: Real> Path<T> {
    /// Time for one lap (s), for closed paths.
    pub fn lap_secs(&self) -> Option<T> {
        match self {
            Path::Circle(c) => Some(c.period_secs()),
            Path::FigureEight(f) => Some(f.period_secs()),
            Path::Line(_) => None,
        }
    }
}

impl<T: Real> Trajectory<T> for Path<T> {
    fn sample(&self, t: T) -> TrajectorySample<T> {
        match self {
            Path::Circle(c) => c.sample(t),
            Path::Line(l) => l.sample(t),
            Path::FigureEight(f) => f.sample(t),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wrap_angle;
    use approx::assert_abs_diff_eq;
    use core::f64::consts::{FRAC_PI_2, PI};

    const TOL: f64 = 1e-12;

    #[test]
    fn paper_circle_by_hand() {
        // t = 0: m = (0, 0.7), ṁ = (0.7 · 2π/20, 0), heading atan2(0, +) − π/2 = −π/2,
        // θ̇* = −2π/20 (clockwise).
        let c = Circle::<f64>::paper();
        let s = c.sample(0.0);
        assert_abs_diff_eq!(s.pose.x, 0.0, epsilon = TOL);
        assert_abs_diff_eq!(s.pose.y, 0.7, epsilon = TOL);
        assert_abs_diff_eq!(s.pose.theta, -FRAC_PI_2, epsilon = TOL);
        assert_abs_diff_eq!(s.velocity.vx, 0.07 * PI, epsilon = TOL);
        assert_abs_diff_eq!(s.velocity.vy, 0.0, epsilon = TOL);
        assert_abs_diff_eq!(s.velocity.omega, -PI / 10.0, epsilon = TOL);
        // t = 5 s, a quarter lap: m = (0.7, 0), heading −π/2 − π/2 = −π.
        let s = c.sample(5.0);
        assert_abs_diff_eq!(s.pose.x, 0.7, epsilon = TOL);
        assert_abs_diff_eq!(s.pose.y, 0.0, epsilon = 1e-12);
        assert_abs_diff_eq!(wrap_angle(s.pose.theta - (-PI)), 0.0, epsilon = 1e-12);
    }

    #[test]
    fn heading_rate_matches_a_finite_difference() {
        let e = FigureEight::new([0.1, -0.2], 1.0, 0.5, 30.0, 0.0).unwrap();
        for t in [0.0, 3.3, 7.5, 12.0, 22.2] {
            let h = 1e-6;
            let rate =
                wrap_angle(e.sample(t + h).pose.theta - e.sample(t - h).pose.theta) / (2.0 * h);
            assert_abs_diff_eq!(e.sample(t).velocity.omega, rate, epsilon = 1e-6);
            let vx = (e.sample(t + h).pose.x - e.sample(t - h).pose.x) / (2.0 * h);
            assert_abs_diff_eq!(e.sample(t).velocity.vx, vx, epsilon = 1e-7);
        }
    }

    #[test]
    fn line_is_straight() {
        let l = Line::new([1.0, 2.0], [0.1, 0.1], 0.0).unwrap();
        let s = l.sample(10.0);
        assert_abs_diff_eq!(s.pose.x, 2.0, epsilon = TOL);
        assert_abs_diff_eq!(s.pose.y, 3.0, epsilon = TOL);
        assert_abs_diff_eq!(s.pose.theta, PI / 4.0, epsilon = TOL);
        assert_abs_diff_eq!(s.velocity.omega, 0.0, epsilon = TOL);
    }

    #[test]
    fn bad_paths_are_refused() {
        assert_eq!(
            Circle::new([0.0, 0.0], -1.0, 20.0, 0.0, 0.0),
            Err(Error::NotPositive("circle radius"))
        );
        assert_eq!(
            Circle::new([0.0, 0.0], 1.0, 0.0, 0.0, 0.0),
            Err(Error::NotPositive("circle period"))
        );
        assert_eq!(
            Line::new([f64::NAN, 0.0], [0.0, 0.0], 0.0),
            Err(Error::NonFinite("line start"))
        );
        assert!(FigureEight::new([0.0, 0.0], 1.0, 0.0, 10.0, 0.0).is_err());
    }
}
