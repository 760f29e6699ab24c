//! Four lanes of `f64` in one AVX register, for x86-64 processors that have AVX2: the sample's
//! lanes ([`crate::batch`], [`FormationTree::step_lanes`]) and [`crate::trig`] over
//! `core::arch`'s `__m256d`, with the masks in vector registers too.
//!
//! [`crate::lanes::F64x4`] (plain arrays) leaves the choice of registers to the compiler, which
//! kept it in two-lane registers even in code compiled for AVX2, and the edges' geometry over
//! it made a sample slower, not faster (BENCHMARKS.md, "One register of its own"). Here every
//! operation is one instruction on the whole register: IEEE arithmetic lane by lane (no fused
//! multiply-add, which AVX2 does not imply), comparisons that give all-ones masks, blends that
//! pick by them. So every lane computes the scalar path's bits, as at every other width
//! (`lanes`' tests and `tests/lanes_step.rs` hold it to them).
//!
//! # Safety
//! An AVX instruction on a processor without it is undefined behaviour, so the lane type is
//! this crate's own (`pub(crate)`): a value of it is made only inside the `unsafe` functions
//! below (a [`Kernel`] that [`run`] runs among them), whose callers promise that the processor
//! has AVX2 (`is_x86_feature_detected!("avx2")`; `lf_control::simd` chooses them at run
//! time). Each intrinsic's `unsafe` block rests on that promise.
#![allow(unsafe_code)]

use crate::lanes::{Kernel, Lanes};
use crate::mecanum::Saturated;
use crate::{Error, FormationTree, LaneRoom, Pose, RobotError, SampleInput, SampleOutput, Twist};
use core::arch::x86_64::*;
use core::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Four `f64` lanes in one AVX register.
#[derive(Clone, Copy)]
pub(crate) struct Avx(__m256d);

/// A mask of four lanes, all ones or all zeros in each, in one AVX register.
#[derive(Clone, Copy)]
pub(crate) struct AvxMask(__m256d);

/// `$body` over the register, under the module's promise that the processor has AVX2.
macro_rules! avx {
    ($body:expr) => {
        // SAFETY: an `Avx` or `AvxMask` exists only inside the functions below, whose callers
        // promise AVX2 (the module's "Safety").
        unsafe { $body }
    };
}

macro_rules! binary {
    ($ty:ident, $tr:ident, $f:ident, $intrinsic:ident) => {
        impl $tr for $ty {
            type Output = $ty;
            #[inline(always)]
            fn $f(self, o: $ty) -> $ty {
                $ty(avx!($intrinsic(self.0, o.0)))
            }
        }
    };
}
binary!(Avx, Add, add, _mm256_add_pd);
binary!(Avx, Sub, sub, _mm256_sub_pd);
binary!(Avx, Mul, mul, _mm256_mul_pd);
binary!(Avx, Div, div, _mm256_div_pd);
binary!(AvxMask, BitAnd, bitand, _mm256_and_pd);
binary!(AvxMask, BitOr, bitor, _mm256_or_pd);

impl Neg for Avx {
    type Output = Avx;
    /// The sign bit flipped, as `-x` of one `f64` (NaN included).
    #[inline(always)]
    fn neg(self) -> Avx {
        Avx(avx!(_mm256_xor_pd(self.0, _mm256_set1_pd(-0.0))))
    }
}

impl Not for AvxMask {
    type Output = AvxMask;
    #[inline(always)]
    fn not(self) -> AvxMask {
        AvxMask(avx!(_mm256_xor_pd(
            self.0,
            _mm256_castsi256_pd(_mm256_set1_epi64x(-1))
        )))
    }
}

impl Avx {
    #[inline(always)]
    fn to_array(self) -> [f64; 4] {
        // SAFETY: `__m256d` and `[f64; 4]` are 32 bytes of four `f64`, every bit pattern valid.
        unsafe { core::mem::transmute::<__m256d, [f64; 4]>(self.0) }
    }

    #[inline(always)]
    fn from_array(a: [f64; 4]) -> Avx {
        // SAFETY: as in `to_array`.
        Avx(unsafe { core::mem::transmute::<[f64; 4], __m256d>(a) })
    }
}

impl Lanes for Avx {
    type Mask = AvxMask;
    const WIDTH: usize = 4;

    #[inline(always)]
    fn splat(x: f64) -> Avx {
        Avx(avx!(_mm256_set1_pd(x)))
    }
    #[inline(always)]
    fn abs(self) -> Avx {
        Avx(avx!(_mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0)))
    }
    #[inline(always)]
    fn sqrt(self) -> Avx {
        Avx(avx!(_mm256_sqrt_pd(self.0)))
    }
    #[inline(always)]
    fn trunc(self) -> Avx {
        Avx(avx!(_mm256_round_pd::<
            { _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC },
        >(self.0)))
    }
    #[inline(always)]
    fn lt(self, other: Avx) -> AvxMask {
        // Ordered and quiet: false where either lane is NaN, as `<` of two `f64`.
        AvxMask(avx!(_mm256_cmp_pd::<_CMP_LT_OQ>(self.0, other.0)))
    }
    #[inline(always)]
    fn sign_bit(self) -> AvxMask {
        // The lane as an `i64` is negative exactly when its sign bit is set (`−0` too).
        AvxMask(avx!(_mm256_castsi256_pd(_mm256_cmpgt_epi64(
            _mm256_setzero_si256(),
            _mm256_castpd_si256(self.0)
        ))))
    }
    #[inline(always)]
    fn bit(self, k: u32) -> AvxMask {
        let b = avx!(_mm256_set1_epi64x((1u64 << (k & 63)) as i64));
        AvxMask(avx!(_mm256_castsi256_pd(_mm256_cmpeq_epi64(
            _mm256_and_si256(_mm256_castpd_si256(self.0), b),
            b
        ))))
    }
    #[inline(always)]
    fn select(mask: AvxMask, a: Avx, b: Avx) -> Avx {
        // `blendv` takes its second operand where the mask's sign bit is set: all of a lane's
        // bits are, or none.
        Avx(avx!(_mm256_blendv_pd(b.0, a.0, mask.0)))
    }
    #[inline(always)]
    fn any(mask: AvxMask) -> bool {
        avx!(_mm256_movemask_pd(mask.0)) != 0
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.to_array().get(i).copied().unwrap_or(f64::NAN)
    }
    #[inline(always)]
    fn mask_lane(mask: AvxMask, i: usize) -> bool {
        avx!(_mm256_movemask_pd(mask.0)) >> (i & 3) & 1 == 1 && i < 4
    }
    #[inline(always)]
    fn with_lane(self, i: usize, x: f64) -> Avx {
        let mut a = self.to_array();
        if let Some(v) = a.get_mut(i) {
            *v = x;
        }
        Avx::from_array(a)
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Avx {
        let (a, b, c, d) = (f(0), f(1), f(2), f(3));
        Avx(avx!(_mm256_setr_pd(a, b, c, d)))
    }
}

/// `out[i] = `[`crate::trig::sincos`]`(x[i])`, four values a register (up to the shorter of
/// the two slices).
///
/// # Safety
/// The processor must have AVX2.
#[target_feature(enable = "avx2")]
pub unsafe fn sincos_each(x: &[f64], out: &mut [(f64, f64)]) {
    for (x, out) in x.chunks(4).zip(out.chunks_mut(4)) {
        let v = Avx::from_fn(
            #[inline(always)]
            |j| x.get(j).copied().unwrap_or(0.0),
        );
        let (s, c) = crate::trig::sincos(v);
        for (j, o) in out.iter_mut().enumerate() {
            *o = (s.lane(j), c.lane(j));
        }
    }
}

/// `out[i] = `[`crate::trig::atan2`]`(y[i], x[i])`, four pairs a register (up to the shortest
/// of the three slices).
///
/// # Safety
/// The processor must have AVX2.
#[target_feature(enable = "avx2")]
pub unsafe fn atan2_each(y: &[f64], x: &[f64], out: &mut [f64]) {
    for ((y, x), out) in y.chunks(4).zip(x.chunks(4)).zip(out.chunks_mut(4)) {
        let lane = |v: &[f64]| {
            Avx::from_fn(
                #[inline(always)]
                |j| v.get(j).copied().unwrap_or(0.0),
            )
        };
        let a = crate::trig::atan2(lane(y), lane(x));
        for (j, o) in out.iter_mut().enumerate() {
            *o = a.lane(j);
        }
    }
}

/// `kernel` over this module's registers, four lanes in one.
///
/// # Safety
/// The processor must have AVX2.
#[target_feature(enable = "avx2")]
pub unsafe fn run<K: Kernel>(kernel: K) -> K::Output {
    kernel.run::<Avx>()
}

/// [`FormationTree::step_lanes`] over this module's registers.
///
/// # Safety
/// The processor must have AVX2.
#[target_feature(enable = "avx2")]
pub unsafe fn step_lanes(
    tree: &FormationTree<'_, f64>,
    input: &SampleInput<'_, f64>,
    room: LaneRoom<'_>,
    output: SampleOutput<'_, f64>,
    shape: impl Fn(usize, &Pose<f64>, (f64, f64), Twist<f64>) -> Result<Twist<f64>, Error>,
) -> Result<(), RobotError> {
    tree.step_lanes::<Avx>(input, room, output, shape)
}

/// [`crate::batch::advance`] over this module's registers.
///
/// # Safety
/// The processor must have AVX2.
#[target_feature(enable = "avx2")]
pub unsafe fn advance(poses: &mut [Pose<f64>], commands: &[Saturated<f64>], h: f64) {
    crate::batch::advance::<Avx>(poses, commands, h)
}
