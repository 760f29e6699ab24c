//! Lanes of `f64`: what the transcendental functions of [`crate::trig`] are written against,
//! so that one text of each serves one robot (`f64`, one lane) and many at once (a SIMD
//! vector of lanes), and every width computes the same bits: each lane goes through the same
//! IEEE operations, in the same order, with no fused multiply-add.

use core::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// A vector of `f64` lanes and its comparisons, lane by lane.
pub trait Lanes:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// One `bool` a lane.
    type Mask: Copy
        + BitAnd<Output = Self::Mask>
        + BitOr<Output = Self::Mask>
        + Not<Output = Self::Mask>;
    /// Number of lanes.
    const WIDTH: usize;

    /// `x` in every lane.
    fn splat(x: f64) -> Self;
    /// `|x|`, the sign bit cleared (so `|−0| = +0`, NaN stays NaN).
    fn abs(self) -> Self;
    /// `self < other` (false where either is NaN).
    fn lt(self, other: Self) -> Self::Mask;
    /// Whether the sign bit is set (true for `−0`).
    fn sign_bit(self) -> Self::Mask;
    /// `a` where `mask`, else `b`.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
    /// Whether any lane of `mask` is set.
    fn any(mask: Self::Mask) -> bool;
    /// Lane `i` (`i < WIDTH`).
    fn lane(self, i: usize) -> f64;
    /// Whether lane `i` of `mask` is set.
    fn mask_lane(mask: Self::Mask, i: usize) -> bool;
    /// This vector with lane `i` replaced by `x`.
    fn with_lane(self, i: usize, x: f64) -> Self;
}

/// One lane: the scalar path.
impl Lanes for f64 {
    type Mask = bool;
    const WIDTH: usize = 1;

    #[inline(always)]
    fn splat(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn abs(self) -> f64 {
        f64::from_bits(self.to_bits() & !(1 << 63))
    }
    #[inline(always)]
    fn lt(self, other: f64) -> bool {
        self < other
    }
    #[inline(always)]
    fn sign_bit(self) -> bool {
        self.to_bits() >> 63 == 1
    }
    #[inline(always)]
    fn select(mask: bool, a: f64, b: f64) -> f64 {
        // By bits, not `if`: the compiler keeps it free of branches, which the quadrants and
        // intervals of varying inputs would mispredict.
        let m = u64::from(mask).wrapping_neg();
        f64::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
    }
    #[inline(always)]
    fn any(mask: bool) -> bool {
        mask
    }
    #[inline(always)]
    fn lane(self, _: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn mask_lane(mask: bool, _: usize) -> bool {
        mask
    }
    #[inline(always)]
    fn with_lane(self, _: usize, x: f64) -> f64 {
        x
    }
}
