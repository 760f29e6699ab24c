//! The safety filter between robots: a control barrier function for every pair (Ames et al.
//! 2017; Wang, Ames & Egerstedt 2017, the Robotarium's barrier certificates), decentralized.
//!
//! Robots `i`, `j` at planar positions `p_i`, `p_j` (world frame) with world velocities `v_i`,
//! `v_j`; for a separation `D` (centre to centre), `h_ij = |p_i − p_j|² − D²` and
//! `ḣ_ij = 2 (p_i − p_j)ᵀ (v_i − v_j)`. Keeping `ḣ_ij ≥ −γ h_ij` keeps `h_ij ≥ 0` once it is.
//! Each robot takes half the responsibility: robot `i` solves
//!
//! ```text
//! minimize |v − v̂|²  subject to  2 (p_i − p_j)ᵀ v ≥ −(γ/2) h_ij  for every j within sensing,
//! ```
//!
//! and when both robots of a pair satisfy theirs, the pair's constraint holds. `v = 0` is
//! feasible whenever every `h ≥ 0`, so the problem always has a solution; a pair already
//! closer than `D` (`h < 0`) is asked only not to close in further (its bound is capped at 0),
//! which keeps `v = 0` feasible there too. Only the planar velocity is filtered; `ω` is not.
//!
//! Sampled data: with the velocity held over `T`, `h` at the next sample is
//! `h + T ḣ + T² |v_i − v_j|² ≥ (1 − γ T) h`, so `γ T ≤ 1` keeps `h ≥ 0` from sample to sample
//! for robots whose world velocity is constant over the period (a test checks it).
//!
//! The QP has 2 variables and `K` half-planes; solved exactly here by enumerating its active
//! sets (the optimum is the nominal itself, its projection onto one constraint's line, or the
//! crossing of two lines): at most `K + K (K − 1)/2` candidates, each checked against every
//! constraint, `O(K³)` operations, no iteration to converge and no allocation. Written by hand
//! because no `no_std` QP solver exists; the tests hold it to Clarabel's answers.

use crate::error::Error;
use crate::types::{Real, lit};

/// One constraint on a robot's planar world velocity `v`: `a · v ≥ b`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HalfPlane<T> {
    /// `2 (p_i − p_j)`.
    pub a: [T; 2],
    /// `−(γ/2) h_ij`, at most 0.
    pub b: T,
}

impl<T: Real> HalfPlane<T> {
    /// Whether `v` lies on this plane's line (to 1e-9 of the terms' size): the constraint is
    /// active at `v`, as it is at a filtered velocity it bent.
    pub fn is_tight(&self, v: [T; 2]) -> bool {
        let scale = T::one() + self.b.abs() + (self.a[0] * v[0]).abs() + (self.a[1] * v[1]).abs();
        (dot(self.a, v) - self.b).abs() <= lit::<T>(1e-9) * scale
    }
}

/// The barrier's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Barrier<T> {
    separation: T,
    rate: T,
    sensing: T,
}

impl<T: Real> Barrier<T> {
    /// Separation `D` (m, > 0), rate `γ` (1/s, > 0), sensing radius (m, ≥ `D`; infinite for
    /// every robot).
    pub fn new(separation: T, rate: T, sensing: T) -> Result<Self, Error> {
        let zero = T::zero();
        if !(separation.is_finite() && separation > zero) {
            return Err(Error::NotPositive("separation"));
        }
        if !(rate.is_finite() && rate > zero) {
            return Err(Error::NotPositive("rate"));
        }
        if sensing.partial_cmp(&separation).is_none_or(|o| o.is_lt()) {
            return Err(Error::Invalid("sensing must be at least the separation"));
        }
        Ok(Self {
            separation,
            rate,
            sensing,
        })
    }

    /// `D`, m.
    pub fn separation(&self) -> T {
        self.separation
    }

    /// `γ`, 1/s.
    pub fn rate(&self) -> T {
        self.rate
    }

    /// Sensing radius, m.
    pub fn sensing(&self) -> T {
        self.sensing
    }

    /// `h = |p − q|² − D²`.
    pub fn h(&self, p: [T; 2], q: [T; 2]) -> T {
        let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
        dx * dx + dy * dy - self.separation * self.separation
    }

    /// Robot `p`'s half-plane from a neighbour at `q`: `None` beyond sensing. Refuses
    /// non-finite positions.
    pub fn plane(&self, p: [T; 2], q: [T; 2]) -> Result<Option<HalfPlane<T>>, Error> {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(Error::NonFinite("robot position"));
        }
        if !(q[0].is_finite() && q[1].is_finite()) {
            return Err(Error::NonFinite("neighbour position"));
        }
        let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
        let d2 = dx * dx + dy * dy;
        if d2 > self.sensing * self.sensing {
            return Ok(None);
        }
        let h = d2 - self.separation * self.separation;
        let b = -self.rate * lit(0.5) * h;
        let two: T = lit(2.0);
        Ok(Some(HalfPlane {
            a: [two * dx, two * dy],
            b: if b > T::zero() { T::zero() } else { b },
        }))
    }

    /// Robot `p`'s half-planes from the robots at `others` (itself excluded by the caller)
    /// within sensing, into `out`; returns how many. Refuses non-finite positions and more
    /// neighbours within sensing than `out` holds (dropping one would drop its guarantee).
    pub fn constraints(
        &self,
        p: [T; 2],
        others: impl IntoIterator<Item = [T; 2]>,
        out: &mut [HalfPlane<T>],
    ) -> Result<usize, Error> {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(Error::NonFinite("robot position"));
        }
        let mut n = 0;
        for q in others {
            let Some(plane) = self.plane(p, q)? else {
                continue;
            };
            let slot = out.get_mut(n).ok_or(Error::Invalid(
                "more neighbours within sensing than the buffer holds",
            ))?;
            *slot = plane;
            n += 1;
        }
        Ok(n)
    }
}

/// The filter's answer for one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Filtered<T> {
    /// The velocity to use.
    pub velocity: [T; 2],
    /// Constraints active at it (0: the nominal, unchanged).
    pub active: usize,
}

fn dot<T: Real>(a: [T; 2], v: [T; 2]) -> T {
    a[0] * v[0] + a[1] * v[1]
}

/// Whether `v` satisfies every plane, to rounding (1e-12 of the terms' size).
fn feasible<T: Real>(v: [T; 2], planes: &[HalfPlane<T>]) -> bool {
    let eps: T = lit(1e-12);
    planes.iter().all(|c| {
        let scale = T::one() + c.b.abs() + (c.a[0] * v[0]).abs() + (c.a[1] * v[1]).abs();
        dot(c.a, v) - c.b >= -eps * scale
    })
}

/// The decentralized QP: the `v` nearest `nominal` with `a · v ≥ b` for every plane. Returns
/// `nominal` itself (bit for bit) when it satisfies them all. With every `b ≤ 0`, as
/// [`Barrier::constraints`] makes them, `v = 0` is feasible and an answer always exists; for
/// planes of any `b` with no feasible point, zero is returned and `active` is the number of
/// planes (a caller's contract broken, reported rather than a panic).
pub fn filter<T: Real>(nominal: [T; 2], planes: &[HalfPlane<T>]) -> Filtered<T> {
    if feasible(nominal, planes) {
        return Filtered {
            velocity: nominal,
            active: 0,
        };
    }
    let distance = |v: [T; 2]| {
        let (dx, dy) = (v[0] - nominal[0], v[1] - nominal[1]);
        dx * dx + dy * dy
    };
    let mut best: Option<([T; 2], T, usize)> = None;
    let mut consider = |v: [T; 2], active: usize| {
        if !(v[0].is_finite() && v[1].is_finite() && feasible(v, planes)) {
            return;
        }
        let d = distance(v);
        if best.is_none_or(|(_, bd, _)| d < bd) {
            best = Some((v, d, active));
        }
    };
    // One active constraint: the projection onto its line.
    for c in planes {
        let norm2 = dot(c.a, c.a);
        let gap = c.b - dot(c.a, nominal);
        if norm2 > T::zero() && gap > T::zero() {
            let s = gap / norm2;
            consider([nominal[0] + s * c.a[0], nominal[1] + s * c.a[1]], 1);
        }
    }
    // Two: where their lines cross (parallel lines have no crossing and are passed over).
    for (k, c) in planes.iter().enumerate() {
        for d in planes.iter().skip(k + 1) {
            let det = c.a[0] * d.a[1] - c.a[1] * d.a[0];
            let size = (c.a[0].abs() + c.a[1].abs()) * (d.a[0].abs() + d.a[1].abs());
            if det.abs() <= lit::<T>(1e-12) * size {
                continue;
            }
            let v = [
                (c.b * d.a[1] - d.b * c.a[1]) / det,
                (c.a[0] * d.b - d.a[0] * c.b) / det,
            ];
            consider(v, 2);
        }
    }
    match best {
        Some((velocity, _, active)) => Filtered { velocity, active },
        None => Filtered {
            velocity: [T::zero(); 2],
            active: planes.len(),
        },
    }
}

/// How a robot held still by the filter against its law is handled (docs/safety.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Breaking {
    /// Detected, and broken by keeping right: the robot's nominal velocity turns 45° to its
    /// right (and grows by √2) for [`Deadlock::hold`] samples, then its law resumes.
    #[default]
    KeepRight,
    /// Detected and counted only; the robot waits.
    Wait,
}

/// One robot's deadlock state: samples stuck so far, samples of breaking left.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stuck {
    stuck: u32,
    breaking: u32,
}

impl Stuck {
    /// Whether the robot is breaking a deadlock now (its nominal turned to its right).
    pub fn is_breaking(&self) -> bool {
        self.breaking > 0
    }
}

/// Deadlock detection and breaking. A robot is *stuck* in a sample when the filter is active
/// for it, its law asks for at least [`Deadlock::MIN_SPEED`] and the filtered velocity is at
/// most [`Deadlock::RATIO`] of the law's: two robots pushing against each other, or a ring of
/// them around a point, are held so forever when the scene is symmetric. Stuck for
/// [`Deadlock::detect`] samples in a row (1 s) is a deadlock. Keeping right turns the nominal,
/// never the filter: every constraint still holds while a deadlock is broken, and a ring of
/// robots all keeping right circulates one way round, as traffic at a roundabout does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Deadlock {
    detect: u32,
    hold: u32,
    breaking: Breaking,
}

impl Deadlock {
    /// Least speed of the law's velocity for a robot to count as held back, m/s.
    pub const MIN_SPEED: f64 = 0.01;
    /// Filtered over nominal speed at or under which a robot is held back.
    pub const RATIO: f64 = 0.1;
    /// Time stuck before a deadlock is declared, s.
    pub const DETECT_SECS: f64 = 1.0;
    /// Time a robot keeps right once a deadlock is declared, s.
    pub const HOLD_SECS: f64 = 2.0;

    /// For a control period `period_secs` (s, > 0): the times above in whole samples, at
    /// least one each.
    pub fn new<T: Real>(period_secs: T, breaking: Breaking) -> Self {
        let samples = |secs: f64| {
            // Whole samples, rounded up (less rounding's 1e-9), at least one; `as` saturates.
            let n = libm::ceil(crate::types::to_f64(lit::<T>(secs) / period_secs) - 1e-9);
            if n >= 1.0 { n as u32 } else { 1 }
        };
        Self {
            detect: samples(Self::DETECT_SECS),
            hold: samples(Self::HOLD_SECS),
            breaking,
        }
    }

    /// Samples stuck before a deadlock is declared.
    pub fn detect(&self) -> u32 {
        self.detect
    }

    /// Samples a robot keeps right.
    pub fn hold(&self) -> u32 {
        self.hold
    }

    /// The velocity to filter for a robot whose law asks for `nominal`: turned 45° to its
    /// right and √2 longer while it breaks a deadlock, `nominal` itself otherwise.
    pub fn nominal<T: Real>(&self, state: &Stuck, nominal: [T; 2]) -> [T; 2] {
        if state.breaking > 0 {
            [nominal[0] + nominal[1], nominal[1] - nominal[0]]
        } else {
            nominal
        }
    }

    /// After a sample: `nominal` the law's velocity (not turned), `filtered` what the filter
    /// let through, `active` whether the filter bent it. Returns true in the sample a deadlock
    /// is declared (once an episode: a robot that keeps waiting is not counted again).
    pub fn update<T: Real>(
        &self,
        state: &mut Stuck,
        nominal: [T; 2],
        filtered: [T; 2],
        active: bool,
    ) -> bool {
        if state.breaking > 0 {
            state.breaking -= 1;
            state.stuck = 0;
            return false;
        }
        let speed2 = dot(nominal, nominal);
        let min: T = lit(Self::MIN_SPEED);
        let ratio: T = lit(Self::RATIO);
        let held =
            active && speed2 >= min * min && dot(filtered, filtered) <= ratio * ratio * speed2;
        if !held {
            state.stuck = 0;
            return false;
        }
        state.stuck = state.stuck.saturating_add(1);
        if state.stuck != self.detect {
            return false;
        }
        if self.breaking == Breaking::KeepRight {
            state.breaking = self.hold;
            state.stuck = 0;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec::Vec;

    fn barrier() -> Barrier<f64> {
        Barrier::new(0.3, 2.0, f64::INFINITY).unwrap()
    }

    #[test]
    fn a_nominal_that_satisfies_everything_comes_back_bit_for_bit() {
        let b = barrier();
        let mut planes = [HalfPlane::default(); 4];
        let n = b
            .constraints([0.0, 0.0], [[1.0, 0.0], [0.0, 2.0]], &mut planes)
            .unwrap();
        assert_eq!(n, 2);
        let v = [-0.123_456_789, 0.000_1];
        assert_eq!(
            filter(v, &planes[..n]),
            Filtered {
                velocity: v,
                active: 0
            }
        );
    }

    #[test]
    fn head_on_at_the_separation_the_approach_is_removed_and_the_slide_kept() {
        // A neighbour exactly D ahead on x: h = 0, so the robot may not approach (vx ≤ 0) and
        // keeps its lateral speed.
        let b = barrier();
        let mut planes = [HalfPlane::default(); 1];
        let n = b
            .constraints([0.0, 0.0], [[0.3, 0.0]], &mut planes)
            .unwrap();
        let f = filter([0.5, 0.2], &planes[..n]);
        assert_eq!(f.active, 1);
        assert!(
            f.velocity[0].abs() < 1e-15 && (f.velocity[1] - 0.2).abs() < 1e-15,
            "{f:?}"
        );
    }

    #[test]
    fn parallel_and_repeated_constraints_and_a_corner() {
        // The same neighbour twice (parallel, identical lines) and a wall of two: the answer
        // is the corner where the two distinct lines cross.
        let planes = [
            HalfPlane {
                a: [-1.0_f64, 0.0],
                b: -0.1,
            }, // vx ≤ 0.1
            HalfPlane {
                a: [-1.0, 0.0],
                b: -0.1,
            },
            HalfPlane {
                a: [-2.0, 0.0],
                b: -0.2,
            }, // the same line, scaled
            HalfPlane {
                a: [0.0, -1.0],
                b: -0.05,
            }, // vy ≤ 0.05
        ];
        let f = filter([1.0, 1.0], &planes);
        assert_eq!(f.active, 2);
        assert!((f.velocity[0] - 0.1).abs() < 1e-15 && (f.velocity[1] - 0.05).abs() < 1e-15);
    }

    #[test]
    fn surrounded_by_many_neighbours_it_stops() {
        // Twelve neighbours at the separation all around: only v = 0 is left.
        let b = barrier();
        let ring: Vec<[f64; 2]> = (0..12)
            .map(|k| {
                let a = f64::from(k) * core::f64::consts::PI / 6.0;
                [0.3 * a.cos(), 0.3 * a.sin()]
            })
            .collect();
        let mut planes = [HalfPlane::default(); 16];
        let n = b.constraints([0.0, 0.0], ring, &mut planes).unwrap();
        assert_eq!(n, 12);
        let f = filter([0.4, -0.3], &planes[..n]);
        assert!(
            f.velocity[0].abs() < 1e-12 && f.velocity[1].abs() < 1e-12,
            "{f:?}"
        );
    }

    #[test]
    fn bad_parameters_and_a_full_buffer_are_refused() {
        assert!(Barrier::new(0.0, 1.0, f64::INFINITY).is_err());
        assert!(Barrier::new(0.3, f64::NAN, f64::INFINITY).is_err());
        assert!(Barrier::new(0.3, 1.0, 0.2).is_err());
        let b = Barrier::new(0.3, 1.0, 1.0).unwrap();
        let mut one = [HalfPlane::default(); 1];
        // Beyond sensing: not a constraint.
        assert_eq!(b.constraints([0.0, 0.0], [[5.0, 0.0]], &mut one), Ok(0));
        assert!(
            b.constraints([0.0, 0.0], [[0.5, 0.0], [0.0, 0.5]], &mut one)
                .is_err()
        );
        assert!(
            b.constraints([f64::NAN, 0.0], [[0.5, 0.0]], &mut one)
                .is_err()
        );
    }

    /// Single integrators under the filter, the velocity held over T with γ T ≤ 1: h ≥ 0 at
    /// every sample (to rounding), for random robots heading through each other.
    #[test]
    fn held_over_a_period_the_barrier_keeps_every_pair_apart() {
        let mut seed: u64 = 0x2545_F491_4F6C_DD1D;
        let mut rand = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for trial in 0..40 {
            let n = 3 + trial % 6;
            let b = Barrier::new(0.3, 4.0, f64::INFINITY).unwrap();
            let period = 0.25; // γ T = 1
            // Positions spread 0.35 m apart or more on a ring, goals across it.
            let mut p: Vec<[f64; 2]> = (0..n)
                .map(|k| {
                    let a = k as f64 * 2.0 * core::f64::consts::PI / n as f64 + 0.1 * rand();
                    [
                        a.cos() * (0.4 + 0.1 * n as f64),
                        a.sin() * (0.4 + 0.1 * n as f64),
                    ]
                })
                .collect();
            let goals: Vec<[f64; 2]> = p.iter().map(|q| [-q[0], -q[1]]).collect();
            let (mut closest, mut acted) = (f64::INFINITY, 0);
            for _ in 0..200 {
                let mut next = p.clone();
                for i in 0..n {
                    let nominal = [
                        (goals[i][0] - p[i][0]).clamp(-0.5, 0.5),
                        (goals[i][1] - p[i][1]).clamp(-0.5, 0.5),
                    ];
                    let others = p
                        .iter()
                        .enumerate()
                        .filter(|(j, _)| *j != i)
                        .map(|(_, q)| *q);
                    let mut planes = [HalfPlane::default(); 16];
                    let k = b.constraints(p[i], others, &mut planes).unwrap();
                    let f = filter(nominal, &planes[..k]);
                    acted += usize::from(f.active > 0);
                    let v = f.velocity;
                    next[i] = [p[i][0] + period * v[0], p[i][1] + period * v[1]];
                }
                p = next;
                // A plane is met to 1e-12 of its terms' size (≤ 4 here), so a step may lose
                // 2 · T · 4e-12 of h to rounding: 200 steps, 4e-10 at most.
                for i in 0..n {
                    for j in i + 1..n {
                        let h = b.h(p[i], p[j]);
                        closest = closest.min(h);
                        assert!(h >= -4e-10, "trial {trial}: h = {h}");
                    }
                }
            }
            // Not vacuous: the robots met, and the filter held them at the separation.
            assert!(
                acted > 0 && closest < 0.01,
                "trial {trial}: {acted} filtered, h ≥ {closest}"
            );
        }
    }

    /// Two single integrators head on, mirror images of each other: the filter alone holds
    /// them at the separation for good (a deadlock, detected once each); keeping right, both
    /// reach their goals and are never closer than the separation.
    #[test]
    fn a_head_on_deadlock_is_detected_and_broken_by_keeping_right() {
        let b = Barrier::new(0.3, 4.0, f64::INFINITY).unwrap();
        let period = 0.05;
        for breaking in [Breaking::Wait, Breaking::KeepRight] {
            let rule = Deadlock::new(period, breaking);
            assert_eq!((rule.detect(), rule.hold()), (20, 40));
            let goals: [[f64; 2]; 2] = [[0.0, -0.6], [0.0, 0.6]];
            let mut p: [[f64; 2]; 2] = [[0.0, 0.6], [0.0, -0.6]];
            let mut states = [Stuck::default(); 2];
            let (mut declared, mut closest) = ([0; 2], f64::INFINITY);
            for _ in 0..1200 {
                let mut next = p;
                for i in 0..2 {
                    let law = [
                        (goals[i][0] - p[i][0]).clamp(-0.3, 0.3),
                        (goals[i][1] - p[i][1]).clamp(-0.3, 0.3),
                    ];
                    let mut planes = [HalfPlane::default(); 1];
                    let k = b.constraints(p[i], [p[1 - i]], &mut planes).unwrap();
                    let f = filter(rule.nominal(&states[i], law), &planes[..k]);
                    declared[i] +=
                        usize::from(rule.update(&mut states[i], law, f.velocity, f.active > 0));
                    next[i] = [
                        p[i][0] + period * f.velocity[0],
                        p[i][1] + period * f.velocity[1],
                    ];
                }
                p = next;
                closest = closest.min(b.h(p[0], p[1]));
            }
            assert!(closest >= -1e-12, "{breaking:?}: h = {closest}");
            let off = |i: usize| (p[i][0] - goals[i][0]).hypot(p[i][1] - goals[i][1]);
            match breaking {
                Breaking::Wait => {
                    assert_eq!(declared, [1, 1]);
                    assert!(off(0) > 0.4 && off(1) > 0.4, "{p:?}");
                }
                Breaking::KeepRight => {
                    assert!(declared[0] >= 1 && declared[1] >= 1, "{declared:?}");
                    assert!(off(0) < 1e-3 && off(1) < 1e-3, "{p:?}");
                }
            }
        }
    }
}
