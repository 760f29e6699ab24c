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
    /// `√x`, correctly rounded (IEEE), as `libm::sqrt` of each lane.
    fn sqrt(self) -> Self;
    /// `x` rounded toward zero to an integer, as `libm::trunc` of each lane (exact).
    fn trunc(self) -> Self;
    /// `self < other` (false where either is NaN).
    fn lt(self, other: Self) -> Self::Mask;
    /// Whether the sign bit is set (true for `−0`).
    fn sign_bit(self) -> Self::Mask;
    /// Whether bit `k` of the lane's IEEE representation is set (`k < 64`).
    fn bit(self, k: u32) -> Self::Mask;
    /// `a` where `mask`, else `b`.
    fn select(mask: Self::Mask, a: Self, b: Self) -> Self;
    /// `a()` where `mask`, else `b()`, for each of `K` values. A vector computes both and
    /// selects lane by lane; one lane computes only the one it takes, a branch that the
    /// control loop predicts (a heading's quadrant and a bearing's interval seldom change
    /// from one sample to the next). Either way each lane gets the same values.
    #[inline(always)]
    fn choose<const K: usize>(
        mask: Self::Mask,
        a: impl FnOnce() -> [Self; K],
        b: impl FnOnce() -> [Self; K],
    ) -> [Self; K] {
        let mut out = a();
        for (o, b) in out.iter_mut().zip(b()) {
            *o = Self::select(mask, *o, b);
        }
        out
    }
    /// Whether any lane of `mask` is set.
    fn any(mask: Self::Mask) -> bool;
    /// Lane `i` (`i < WIDTH`).
    fn lane(self, i: usize) -> f64;
    /// Whether lane `i` of `mask` is set.
    fn mask_lane(mask: Self::Mask, i: usize) -> bool;
    /// This vector with lane `i` replaced by `x`.
    fn with_lane(self, i: usize, x: f64) -> Self;
    /// The vector whose lane `i` is `f(i)`, in lane order. Vectors build it in registers: lane
    /// after lane through memory ([`Lanes::with_lane`]) stalls on every store a wider load reads.
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        let mut v = Self::splat(0.0);
        for i in 0..Self::WIDTH {
            v = v.with_lane(i, f(i));
        }
        v
    }
}

/// Whether every lane of every value is finite: `x − x` is `+0` for a finite `x` and NaN for
/// an infinite or NaN one, and a sum of them is `+0` only if every term is.
#[inline(always)]
#[allow(clippy::eq_op)] // `x − x` is the test itself
pub fn all_finite<L: Lanes>(values: &[L]) -> bool {
    // A loop, not `fold`: compiled without the caller's target features, `fold` would make
    // each AVX operation a call.
    let mut sum = L::splat(0.0);
    for &v in values {
        sum = sum + (v - v);
    }
    !L::any(!sum.lt(L::splat(1.0)))
}

/// The first `n` of `items` (at most all) split where their whole chunks of `width` end: the
/// whole chunks, for `chunks_exact(width)`, and the shorter rest. In a chunk whose length is
/// known when compiling, a lane's read needs no test; in `chunks(width)`, whose last chunk may
/// be short, each lane of every chunk is tested (a branch a lane: about half the instructions
/// of the capture's arithmetic in lanes).
#[inline(always)]
pub fn whole_chunks<T>(items: &[T], n: usize, width: usize) -> (&[T], &[T]) {
    let n = n.min(items.len());
    let whole = n - n % width.max(1);
    let (chunks, rest) = items.split_at_checked(whole).unwrap_or((items, &[]));
    (chunks, rest.get(..n - whole).unwrap_or(rest))
}

/// [`whole_chunks`] of a slice to write.
#[inline(always)]
pub fn whole_chunks_mut<T>(items: &mut [T], n: usize, width: usize) -> (&mut [T], &mut [T]) {
    let n = n.min(items.len());
    let whole = n - n % width.max(1);
    let Some((chunks, rest)) = items.split_at_mut_checked(whole) else {
        return (&mut [], &mut []); // not reached: `whole ≤ n ≤ items.len()`
    };
    (chunks, rest.get_mut(..n - whole).unwrap_or_default())
}

/// `x.round()` (halves away from zero) lane by lane, its bits. Beyond 2^52 every double is an
/// integer already (and NaN and the infinities stay); below, the truncation `t` is exact and so
/// is `x − t`, and the sign copied last gives `round`'s signed zeros.
#[inline(always)]
pub fn round<L: Lanes>(x: L) -> L {
    let s = L::splat;
    let whole = !x.abs().lt(s(4_503_599_627_370_496.0)); // NaN, ≥ 2^52 or infinite
    let t = x.trunc();
    let d = x - t;
    // d ≥ 0.5 and d ≤ −0.5 (d is not NaN where the lane is kept).
    let up = L::select(!d.lt(s(0.5)), s(1.0), s(0.0));
    let down = L::select(!s(-0.5).lt(d), s(1.0), s(0.0));
    let r = ((t + up) - down).abs();
    L::select(whole, x, L::select(x.sign_bit(), -r, r))
}

/// A computation written once over lanes of any width, for a caller that picks the width
/// (and the instruction set) at run time: `lf_control::simd::run` runs it over `F64x4` at the
/// baseline or in one AVX register ([`crate::avx2::run`]). Its `run` should be
/// `#[inline(always)]`: compiled out of line it would not get the caller's target features.
pub trait Kernel {
    /// What it returns.
    type Output;
    /// The computation over lanes `L`.
    fn run<L: Lanes>(self) -> Self::Output;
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
    fn sqrt(self) -> f64 {
        libm::sqrt(self)
    }
    #[inline(always)]
    fn trunc(self) -> f64 {
        libm::trunc(self)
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
    fn bit(self, k: u32) -> bool {
        self.to_bits() >> k & 1 == 1
    }
    #[inline(always)]
    fn select(mask: bool, a: f64, b: f64) -> f64 {
        // By bits, not `if`: the compiler keeps it free of branches, which the quadrants and
        // intervals of varying inputs would mispredict.
        let m = u64::from(mask).wrapping_neg();
        f64::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
    }
    #[inline(always)]
    fn choose<const K: usize>(
        mask: bool,
        a: impl FnOnce() -> [f64; K],
        b: impl FnOnce() -> [f64; K],
    ) -> [f64; K] {
        if mask { a() } else { b() }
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

/// Four lanes of `f64` without a dependency: plain arrays whose lane-by-lane operations the
/// compiler vectorizes (two SSE2 registers on the x86-64 baseline; in code compiled for AVX2
/// one AVX register where the compiler chooses it, which `examples/flops_floor.rs` found it
/// did not). IEEE operations lane by lane and no fused multiply-add, so they give
/// the scalar path's bits (the width tests below hold it to them).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(32))]
pub struct F64x4(pub [f64; 4]);

/// A mask of four lanes: all ones or all zeros in each.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C, align(32))]
pub struct Mask4([u64; 4]);

macro_rules! lanewise {
    ($ty:ident, $tr:ident, $f:ident, $op:tt) => {
        impl $tr for $ty {
            type Output = $ty;
            #[inline(always)]
            fn $f(self, o: $ty) -> $ty {
                let ([a0, a1, a2, a3], [b0, b1, b2, b3]) = (self.0, o.0);
                $ty([a0 $op b0, a1 $op b1, a2 $op b2, a3 $op b3])
            }
        }
    };
}
lanewise!(F64x4, Add, add, +);
lanewise!(F64x4, Sub, sub, -);
lanewise!(F64x4, Mul, mul, *);
lanewise!(F64x4, Div, div, /);
lanewise!(Mask4, BitAnd, bitand, &);
lanewise!(Mask4, BitOr, bitor, |);

impl Neg for F64x4 {
    type Output = F64x4;
    #[inline(always)]
    fn neg(self) -> F64x4 {
        F64x4(self.0.map(|a| -a))
    }
}

impl Not for Mask4 {
    type Output = Mask4;
    #[inline(always)]
    fn not(self) -> Mask4 {
        Mask4(self.0.map(|m| !m))
    }
}

impl F64x4 {
    /// The four values as lanes.
    #[inline(always)]
    pub const fn from_array(v: [f64; 4]) -> F64x4 {
        F64x4(v)
    }

    /// The lanes as four values.
    #[inline(always)]
    pub const fn to_array(self) -> [f64; 4] {
        self.0
    }

    #[inline(always)]
    fn mask(self, f: impl Fn(f64) -> bool) -> Mask4 {
        Mask4(self.0.map(|a| u64::from(f(a)).wrapping_neg()))
    }
}

impl Lanes for F64x4 {
    type Mask = Mask4;
    const WIDTH: usize = 4;
    #[inline(always)]
    fn splat(x: f64) -> F64x4 {
        F64x4([x; 4])
    }
    #[inline(always)]
    fn abs(self) -> F64x4 {
        F64x4(self.0.map(|a| f64::from_bits(a.to_bits() & !(1 << 63))))
    }
    #[inline(always)]
    fn sqrt(self) -> F64x4 {
        F64x4(self.0.map(libm::sqrt))
    }
    #[inline(always)]
    fn trunc(self) -> F64x4 {
        F64x4(self.0.map(libm::trunc))
    }
    #[inline(always)]
    fn lt(self, other: F64x4) -> Mask4 {
        let ([a0, a1, a2, a3], [b0, b1, b2, b3]) = (self.0, other.0);
        let m = |t: bool| u64::from(t).wrapping_neg();
        Mask4([m(a0 < b0), m(a1 < b1), m(a2 < b2), m(a3 < b3)])
    }
    #[inline(always)]
    fn sign_bit(self) -> Mask4 {
        self.mask(|a| a.to_bits() >> 63 == 1)
    }
    #[inline(always)]
    fn bit(self, k: u32) -> Mask4 {
        self.mask(|a| a.to_bits() >> k & 1 == 1)
    }
    #[inline(always)]
    fn select(mask: Mask4, a: F64x4, b: F64x4) -> F64x4 {
        let ([m0, m1, m2, m3], [a0, a1, a2, a3], [b0, b1, b2, b3]) = (mask.0, a.0, b.0);
        let s = |m: u64, a: f64, b: f64| f64::from_bits((a.to_bits() & m) | (b.to_bits() & !m));
        F64x4([s(m0, a0, b0), s(m1, a1, b1), s(m2, a2, b2), s(m3, a3, b3)])
    }
    #[inline(always)]
    fn any(mask: Mask4) -> bool {
        let [m0, m1, m2, m3] = mask.0;
        (m0 | m1 | m2 | m3) != 0
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.0.get(i).copied().unwrap_or(f64::NAN)
    }
    #[inline(always)]
    fn mask_lane(mask: Mask4, i: usize) -> bool {
        mask.0.get(i).is_some_and(|&m| m != 0)
    }
    #[inline(always)]
    fn with_lane(mut self, i: usize, x: f64) -> F64x4 {
        if let Some(v) = self.0.get_mut(i) {
            *v = x;
        }
        self
    }
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> F64x4 {
        F64x4(core::array::from_fn(f))
    }
}

#[cfg(test)]
mod tests {
    //! Every lane width computes the scalar path's bits: `trig` over `wide`'s vectors of 2, 4
    //! and 8 lanes, `F64x4` and one AVX register (`crate::avx2`, where this processor has AVX2)
    //! against `trig` over `f64`, lane by lane, for generated arguments; and the split into
    //! whole chunks.
    use super::{Lanes, whole_chunks, whole_chunks_mut};
    use crate::trig;
    use proptest::prelude::*;
    use std::vec::Vec;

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
                fn sqrt(self) -> Self {
                    <$t>::sqrt(self)
                }
                fn trunc(self) -> Self {
                    <$t>::from_array(self.to_array().map(libm::trunc))
                }
                fn lt(self, other: Self) -> Self {
                    self.simd_lt(other)
                }
                fn sign_bit(self) -> Self {
                    self.is_sign_negative()
                }
                fn bit(self, k: u32) -> Self {
                    let ones = f64::from_bits(u64::MAX);
                    <$t>::from_array(
                        self.to_array()
                            .map(|v| if v.to_bits() >> k & 1 == 1 { ones } else { 0.0 }),
                    )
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
            // Next to a multiple of π/2, where the reduction cancels and takes its second and
            // third rounds: a vector with some lanes there and some not.
            (-700_000i32..700_000, -4i64..4).prop_map(|(k, ulp)| {
                let x = f64::from(k) * core::f64::consts::FRAC_PI_2;
                f64::from_bits(x.to_bits().wrapping_add_signed(ulp))
            }),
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
    width_test!(f64x4_gives_the_scalar_bits, super::F64x4, 4);

    #[cfg(target_arch = "x86_64")]
    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4000))]
        #[test]
        fn one_avx_register_gives_the_scalar_bits(
            x in proptest::array::uniform5(any_f64()),
            y in proptest::array::uniform5(any_f64()),
        ) {
            if !std::arch::is_x86_feature_detected!("avx2") {
                return Ok(());
            }
            // Five values: one register and one lane of the next.
            let (mut sc, mut a) = ([(0.0, 0.0); 5], [0.0; 5]);
            // SAFETY: AVX2 found just above.
            #[allow(unsafe_code)]
            unsafe {
                crate::avx2::sincos_each(&x, &mut sc);
                crate::avx2::atan2_each(&y, &x, &mut a);
            }
            for i in 0..5 {
                let (s1, c1) = trig::sincos(x[i]);
                prop_assert!(same(sc[i].0, s1) && same(sc[i].1, c1), "sincos({}) lane {}", x[i], i);
                prop_assert!(same(a[i], trig::atan2(y[i], x[i])), "atan2({}, {}) lane {}", y[i], x[i], i);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        /// The whole chunks and the rest are, in order, the first `min(n, len)` items, the
        /// chunks a multiple of the width and the rest shorter than it; the same for a slice to
        /// write.
        #[test]
        fn whole_chunks_and_the_rest_are_the_first_n(
            len in 0usize..40,
            n in 0usize..50,
            width in 1usize..9,
        ) {
            let items: Vec<usize> = (0..len).collect();
            let (chunks, rest) = whole_chunks(&items, n, width);
            let first = n.min(len);
            prop_assert_eq!(chunks.len() % width, 0);
            prop_assert!(rest.len() < width);
            prop_assert_eq!([chunks, rest].concat(), (0..first).collect::<Vec<_>>());
            let mut items = items;
            let (chunks_mut, rest_mut) = whole_chunks_mut(&mut items, n, width);
            prop_assert_eq!((chunks_mut.len(), rest_mut.len()), (first - first % width, first % width));
        }
    }
}
