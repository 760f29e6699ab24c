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

#[cfg(test)]
mod tests {
    //! Every lane width computes the scalar path's bits: `trig` over `wide`'s vectors of 2, 4
    //! and 8 lanes against `trig` over `f64`, lane by lane, for generated arguments.
    use super::Lanes;
    use crate::trig;
    use proptest::prelude::*;

    macro_rules! lanes_of_wide {
        ($t:ty, $n:expr) => {
            impl Lanes for $t {
                type Mask = $t;
                const WIDTH: usize = $n;
                fn splat(x: f64) -> Self {
                    <$t>::splat(x)
                }
                fn abs(self) -> Self {
                    <$t>::abs(self)
                }
                fn lt(self, other: Self) -> Self {
                    self.simd_lt(other)
                }
                fn sign_bit(self) -> Self {
                    self.is_sign_negative()
                }
                fn select(mask: Self, a: Self, b: Self) -> Self {
                    mask.select(a, b)
                }
                fn any(mask: Self) -> bool {
                    mask.any()
                }
                fn lane(self, i: usize) -> f64 {
                    self.to_array()[i]
                }
                fn mask_lane(mask: Self, i: usize) -> bool {
                    mask.to_array()[i].to_bits() != 0
                }
                fn with_lane(self, i: usize, x: f64) -> Self {
                    let mut a = self.to_array();
                    a[i] = x;
                    <$t>::from_array(a)
                }
            }
        };
    }
    lanes_of_wide!(wide::f64x2, 2);
    lanes_of_wide!(wide::f64x4, 4);
    lanes_of_wide!(wide::f64x8, 8);

    /// Any double: ordinary sizes, huge ones, the specials, or a random bit pattern.
    fn any_f64() -> impl Strategy<Value = f64> {
        prop_oneof![
            -10.0..10.0f64,
            -3e6..3e6f64,
            Just(0.0),
            Just(-0.0),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            Just(f64::NAN),
            any::<u64>().prop_map(f64::from_bits),
        ]
    }

    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || a.is_nan() && b.is_nan()
    }

    macro_rules! width_test {
        ($name:ident, $t:ty, $n:expr) => {
            proptest! {
                #![proptest_config(ProptestConfig::with_cases(2000))]
                #[test]
                fn $name(x in proptest::array::uniform8(any_f64()), y in proptest::array::uniform8(any_f64())) {
                    let (xs, ys) = (&x[..$n], &y[..$n]);
                    let v = <$t>::from_array(xs.try_into().unwrap());
                    let w = <$t>::from_array(ys.try_into().unwrap());
                    let (s, c) = trig::sincos(v);
                    let a = trig::atan2(w, v);
                    for i in 0..$n {
                        let (s1, c1) = trig::sincos(xs[i]);
                        prop_assert!(same(s.lane(i), s1) && same(c.lane(i), c1), "sincos({}) lane {}", xs[i], i);
                        prop_assert!(same(a.lane(i), trig::atan2(ys[i], xs[i])), "atan2({}, {}) lane {}", ys[i], xs[i], i);
                    }
                }
            }
        };
    }
    width_test!(two_lanes_give_the_scalar_bits, wide::f64x2, 2);
    width_test!(four_lanes_give_the_scalar_bits, wide::f64x4, 4);
    width_test!(eight_lanes_give_the_scalar_bits, wide::f64x8, 8);
}
