//! `sin`, `cos` and `atan2` for `f64`, written once over [`Lanes`]: a scalar path (one
//! robot, the pair, Python's laws) and a path over many robots at once run the same
//! operations lane by lane, so they give the same bits.
//!
//! The control path's for `f64` ([`crate::Real`]): the laws, the integration and every
//! other path that computes a heading's trigonometry take it from here, so that a sample of
//! many robots in lanes can reproduce one robot's bits. One lane costs about what `libm`'s
//! functions cost (BENCHMARKS.md, "One trigonometry").
//!
//! The algorithms are fdlibm's, as musl (and the `libm` crate) carry them, made branch-free so
//! that every lane takes one path, except where a vector computes a step for the lanes that
//! need it (then every lane's bits are still the scalar path's):
//!
//! - `sincos`: `x = n π/2 + r` by fdlibm's medium reduction (`__rem_pio2`): `π/2` to 86
//!   bits, a second round to 119 bits where the first cancelled more than 16 bits and a third
//!   (152) past 49, `r` a double-double `y0 + y1`; a vector takes a round when any lane needs
//!   it and keeps it in those lanes. fdlibm's kernels `__sin`, `__cos` on `|r| ≤ π/4`; the
//!   quadrant `n mod 4` (the low bits of the rounding sum) picks and negates. Lanes with
//!   `|x| ≥ 2^20` (or not finite) are handed to `libm::sincos`, whose reduction is exact for
//!   any size: a heading of 2^20 rad is 166,000 turns.
//! - `atan2`: `atan(|y| / |x|)` by fdlibm's four intervals (the breakpoints 7/16, 11/16,
//!   19/16, 39/16), each interval's reduced argument formed from `|y|` and `|x|` with one
//!   division, a reciprocal (fdlibm divides `y / x`, then again), and its rounding error kept;
//!   its odd polynomial, then the quadrant with the tails of `π` and of `atan` kept. Lanes
//!   where `x` or `y` is zero, infinite, NaN or beyond `2^±900` are handed to `libm::atan2`,
//!   which has every IEEE special case right.
//!
//! Why by hand: libm's functions branch on their argument and take one value at a time; no
//! `no_std` crate gives these for any lane width with a stated bound. Measured against
//! correctly rounded values (mpmath, `python/tests/test_trig.py`, millions of arguments incl.
//! large ones and the special values): within [`SINCOS_MAX_ULP`] and [`ATAN2_MAX_ULP`] units
//! in the last place (worst seen over 2,000,000: 0.77 and 0.88); libm's `sincos` is too, its
//! `atan2` reaches 1.28 (it rounds `y / x` before the reduction).

// fdlibm's constants, written with their digits: the bit patterns are in the comments.
#![allow(clippy::excessive_precision)]

use crate::lanes::Lanes;

/// Largest error of [`sincos`] in units in the last place (mpmath, `test_trig.py`).
pub const SINCOS_MAX_ULP: f64 = 1.0;
/// Largest error of [`atan2`] in units in the last place (mpmath, `test_trig.py`).
pub const ATAN2_MAX_ULP: f64 = 1.0;

/// Arguments at least this large (or not finite) are reduced by `libm`.
const REDUCED_HERE: f64 = 1_048_576.0; // 2^20

/// Rounds to the nearest integer (ties to even) for `|x| < 2^51`: `(x + 1.5·2^52) − 1.5·2^52`.
const TO_INT: f64 = 6_755_399_441_055_744.0;

// 2/π and π/2 in three 33-bit parts with their tails (fdlibm's __rem_pio2).
const INV_PIO2: f64 = core::f64::consts::FRAC_2_PI; // 0x3FE45F30_6DC9C883
const PIO2_1: f64 = 1.57079632673412561417e+00; // 0x3FF921FB_54400000
const PIO2_1T: f64 = 6.07710050650619224932e-11; // 0x3DD0B461_1A626331
const PIO2_2: f64 = 6.07710050630396597660e-11; // 0x3DD0B461_1A600000
const PIO2_2T: f64 = 2.02226624879595063154e-21; // 0x3BA3198A_2E037073
const PIO2_3: f64 = 2.02226624871116645580e-21; // 0x3BA3198A_2E000000
const PIO2_3T: f64 = 8.47842766036889956997e-32; // 0x397B839A_252049C1

// __sin's and __cos's minimax coefficients on [−π/4, π/4].
const S1: f64 = -1.66666666666666324348e-01; // 0xBFC55555_55555549
const S2: f64 = 8.33333333332248946124e-03; // 0x3F811111_1110F8A6
const S3: f64 = -1.98412698298579493134e-04; // 0xBF2A01A0_19C161D5
const S4: f64 = 2.75573137070700676789e-06; // 0x3EC71DE3_57B1FE7D
const S5: f64 = -2.50507602534068634195e-08; // 0xBE5AE5E6_8A2B9CEB
const S6: f64 = 1.58969099521155010221e-10; // 0x3DE5D93A_5ACFD57C
const C1: f64 = 4.16666666666666019037e-02; // 0x3FA55555_5555554C
const C2: f64 = -1.38888888888741095749e-03; // 0xBF56C16C_16C15177
const C3: f64 = 2.48015872894767294178e-05; // 0x3EFA01A0_19CB1590
const C4: f64 = -2.75573143513906633035e-07; // 0xBE927E4F_809C52AD
const C5: f64 = 2.08757232129817482790e-09; // 0x3E21EE9E_BDB4B1C4
const C6: f64 = -1.13596475577881948265e-11; // 0xBDA8FAE9_BE8838D4

/// `(a − b, e)` with `a − b = (a − b rounded) + e` exactly (Knuth's two-sum, any order).
#[inline(always)]
fn two_diff<L: Lanes>(a: L, b: L) -> (L, L) {
    let d = a - b;
    let bb = d - a;
    (d, (a - (d - bb)) - (b + bb))
}

/// `sin(y0 + y1)` for `|y0 + y1| ≤ π/4`, `|y1|` below half an ulp of `y0` (fdlibm's `__sin`).
#[inline(always)]
fn sin_kernel<L: Lanes>(x: L, y: L) -> L {
    let s = L::splat;
    let z = x * x;
    let w = z * z;
    let r = s(S2) + z * (s(S3) + z * s(S4)) + z * w * (s(S5) + z * s(S6));
    let v = z * x;
    x - ((z * (s(0.5) * y - v * r) - y) - v * s(S1))
}

/// `cos(y0 + y1)` for `|y0 + y1| ≤ π/4` (fdlibm's `__cos`).
#[inline(always)]
fn cos_kernel<L: Lanes>(x: L, y: L) -> L {
    let s = L::splat;
    let z = x * x;
    let w = z * z;
    let r = z * (s(C1) + z * (s(C2) + z * s(C3))) + w * w * (s(C4) + z * (s(C5) + z * s(C6)));
    let hz = s(0.5) * z;
    let w = s(1.0) - hz;
    w + (((s(1.0) - w) - hz) + (z * r - x * y))
}

/// `(sin x, cos x)` in every lane, sharing one reduction.
#[inline(always)]
pub fn sincos<L: Lanes>(x: L) -> (L, L) {
    let s = L::splat;
    let by_libm = !x.abs().lt(s(REDUCED_HERE));
    // n = round(x · 2/π), |n| < 2^20: each n · PIO2_k below is exact. The biased sum's low
    // bits are n's two's complement: its two lowest are the quadrant n mod 4.
    let biased = x * s(INV_PIO2) + s(TO_INT);
    let n = biased - s(TO_INT);
    let (y0, y1) = reduce(x, n);
    let (sin_r, cos_r) = (sin_kernel(y0, y1), cos_kernel(y0, y1));
    // The quadrant q = n mod 4 = 2 half + odd: (sin r, cos r), (cos r, −sin r), and the
    // two negated for q = 2, 3. Two choices in turn, not one inside the other: a vector's
    // nested closures were left out of line (the note on `veltkamp`).
    let (odd, half) = (biased.bit(0), biased.bit(1));
    let [a, b] = L::choose(
        odd,
        #[inline(always)]
        || [cos_r, -sin_r],
        #[inline(always)]
        || [sin_r, cos_r],
    );
    let [sv, cv] = L::choose(
        half,
        #[inline(always)]
        || [-a, -b],
        #[inline(always)]
        || [a, b],
    );
    // sin(±0) = ±0: the reduction's sums would round −0 to +0.
    let zero = !s(0.0).lt(x.abs());
    let mut out = (L::select(zero, x, sv), cv);
    if L::any(by_libm) {
        for i in 0..L::WIDTH {
            if L::mask_lane(by_libm, i) {
                let (a, b) = libm::sincos(x.lane(i));
                out = (out.0.with_lane(i, a), out.1.with_lane(i, b));
            }
        }
    }
    out
}

/// `x − n π/2` as a double-double `y0 + y1`, fdlibm's medium reduction (`__rem_pio2` for
/// `|n| < 2^20`): one round with `π/2` to 86 bits, a second (119 bits) where the first
/// cancelled more than 16 bits, a third (152) past 49. A lane takes a round only if it
/// needs it, as fdlibm's branches do; a vector computes a round when any lane needs it and
/// keeps it in those lanes, so every width gives every lane the scalar path's bits.
#[inline(always)]
fn reduce<L: Lanes>(x: L, n: L) -> (L, L) {
    let s = L::splat;
    let r = x - n * s(PIO2_1); // exact: PIO2_1 has 33 bits, n 20
    let w = n * s(PIO2_1T);
    let (mut r, mut w, mut y0) = (r, w, r - w);
    // Cancellation past 16 bits (fdlibm: the exponents of x and y0 16 apart).
    let second = y0.abs().lt(x.abs() * s(1.0 / 65_536.0));
    if L::any(second) {
        let t = r;
        let w2 = n * s(PIO2_2);
        let r2 = t - w2;
        let w2 = n * s(PIO2_2T) - ((t - r2) - w2);
        let y2 = r2 - w2;
        let third = second & y2.abs().lt(x.abs() * s(1.0 / 562_949_953_421_312.0)); // 2^49
        let (mut r2, mut w2, mut y2) = (r2, w2, y2);
        if L::any(third) {
            let t = r2;
            let w3 = n * s(PIO2_3);
            let r3 = t - w3;
            let w3 = n * s(PIO2_3T) - ((t - r3) - w3);
            (r2, w2, y2) = (
                L::select(third, r3, r2),
                L::select(third, w3, w2),
                L::select(third, r3 - w3, y2),
            );
        }
        (r, w, y0) = (
            L::select(second, r2, r),
            L::select(second, w2, w),
            L::select(second, y2, y0),
        );
    }
    (y0, (r - y0) - w)
}

// atan's values at 1/2, 1, 3/2 and ∞ in two parts, and its odd polynomial (fdlibm's atan).
const ATAN_HI: [f64; 4] = [
    4.63647609000806093515e-01,   // 0x3FDDAC67_0561BB4F
    core::f64::consts::FRAC_PI_4, // 0x3FE921FB_54442D18
    9.82793723247329054082e-01,   // 0x3FEF730B_D281F69B
    core::f64::consts::FRAC_PI_2, // 0x3FF921FB_54442D18
];
const ATAN_LO: [f64; 4] = [
    2.26987774529616870924e-17, // 0x3C7A2B7F_222F65E2
    3.06161699786838301793e-17, // 0x3C81A626_33145C07
    1.39033110312309984516e-17, // 0x3C700788_7AF0CBBD
    6.12323399573676603587e-17, // 0x3C91A626_33145C07
];
const AT: [f64; 11] = [
    3.33333333333329318027e-01,  // 0x3FD55555_5555550D
    -1.99999999998764832476e-01, // 0xBFC99999_9998EBC4
    1.42857142725034663711e-01,  // 0x3FC24924_920083FF
    -1.11111104054623557880e-01, // 0xBFBC71C6_FE231671
    9.09088713343650656196e-02,  // 0x3FB745CD_C54C206E
    -7.69187620504482999495e-02, // 0xBFB3B0F2_AF749A6D
    6.66107313738753120669e-02,  // 0x3FB10D66_A0D03D51
    -5.83357013379057348645e-02, // 0xBFADDE2D_52DEFD9A
    4.97687799461593236017e-02,  // 0x3FA97B4B_24760DEB
    -3.65315727442169155270e-02, // 0xBFA2B444_2C6A6C2F
    1.62858201153657823623e-02,  // 0x3F90AD3A_E322DA11
];
const PI: f64 = core::f64::consts::PI; // 0x400921FB_54442D18
/// `atan2` reduces here when `TINY < |x|, |y| < HUGE`, 2^−900 and 2^900: Veltkamp's split
/// of `2.5 HUGE` stays finite, and no product of halves is subnormal.
const TINY: f64 = 1.183_052_186_166_774_7e-271;
const HUGE: f64 = 8.452_712_498_170_644e270;
const PI_LO: f64 = 1.2246467991473531772e-16; // 0x3CA1A626_33145C07

/// `a b` as `(p, e)` with `p + e = a b` exactly, without a fused multiply-add (which not
/// every path has): Dekker's product of Veltkamp's halves.
#[inline(always)]
fn two_product<L: Lanes>(a: L, b: L) -> (L, L) {
    let p = a * b;
    let ((ah, al), (bh, bl)) = (veltkamp(a), veltkamp(b));
    (p, ((ah * bh - p) + ah * bl + al * bh) + al * bl)
}

/// `v` as `(high, low)`, each half with at most 26 significant bits (Veltkamp's split).
///
/// The helpers that a function calls more than once are functions, not closures, here and
/// below: a closure cannot be marked `#[inline(always)]`, and one left out of line is compiled
/// without the caller's target features, so a vector of `crate::avx2` in it calls each
/// instruction's wrapper.
#[inline(always)]
fn veltkamp<L: Lanes>(v: L) -> (L, L) {
    let c = L::splat(134_217_729.0) * v; // 2^27 + 1
    let high = c - (c - v);
    (high, v - high)
}

/// `a + b` as `(s, e)` with `s + e = a + b` exactly, for `|a| ≥ |b|` (Dekker).
#[inline(always)]
fn fast_two_sum<L: Lanes>(a: L, b: L) -> (L, L) {
    let s = a + b;
    (s, b - (s - a))
}

/// `atan(ay / ax)` for `ay, ax > 0` and finite, as the rounded value and what its rounding left
/// (`π − atan` needs it to stay within an ulp). fdlibm's intervals and polynomial, but each
/// interval's reduced argument `t = (a − c) / (1 + c a)` is formed from `ay` and `ax` (one
/// division, the numerator exact or rounded once) where fdlibm divides `y / x` first and
/// then again: the quotient's rounding is what took fdlibm's `atan2` past one ulp.
#[inline(always)]
fn atan_of_ratio<L: Lanes>(ay: L, ax: L) -> (L, L) {
    let s = L::splat;
    // Intervals of a = ay / ax: [0, 7/16) as it is, then around 1/2, 1, 3/2 and ∞.
    let (i0, i1, i2, i3) = (
        ay.lt(s(0.4375) * ax),
        ay.lt(s(0.6875) * ax),
        ay.lt(s(1.1875) * ax),
        ay.lt(s(2.4375) * ax),
    );
    // Each interval's argument num / den and atan's value at its centre, hi + lo: a, then
    // (2a − 1) / (2 + a), (a − 1) / (a + 1), (a − 1.5) / (1 + 1.5 a), −1 / a. One lane
    // computes its own interval's; a vector all five, each lane keeping its own.
    let k = interval::<L>;
    let [num, den, hi, lo] = L::choose(
        i0,
        #[inline(always)]
        || k(ay, ax, 0),
        #[inline(always)]
        || {
            L::choose(
                i1,
                #[inline(always)]
                || k(s(2.0) * ay - ax, s(2.0) * ax + ay, 1),
                #[inline(always)]
                || {
                    L::choose(
                        i2,
                        #[inline(always)]
                        || k(ay - ax, ay + ax, 2),
                        #[inline(always)]
                        || {
                            L::choose(
                                i3,
                                #[inline(always)]
                                || {
                                    // 1.5 ax needs a bit more than a double: exactly h + l, so
                                    // that ay − h is exact too.
                                    let (h, l) = fast_two_sum(ax, s(0.5) * ax);
                                    k((ay - h) - l, ax + s(1.5) * ay, 3)
                                },
                                #[inline(always)]
                                || k(-ax, ay, 4),
                            )
                        },
                    )
                },
            )
        },
    );
    // t ≈ num / den and what it leaves, tl = (num − t den) / den: num − t den is exact with
    // t den as Dekker's two-product, so t + tl is the quotient to twice a double's precision
    // whether or not t is the rounded quotient, and one division (the reciprocal) serves
    // both. Without tl, a quotient just above 1/4 (whose atan is just below, an ulp half as
    // large) came out 1.4 ulp off.
    let inverse = s(1.0) / den;
    let t = num * inverse;
    let (p, pe) = two_product(t, den);
    let tl = ((num - p) - pe) * inverse;
    let z = t * t;
    let w = z * z;
    let s1 = z
        * (s(AT[0])
            + w * (s(AT[2]) + w * (s(AT[4]) + w * (s(AT[6]) + w * (s(AT[8]) + w * s(AT[10]))))));
    let s2 = w * (s(AT[1]) + w * (s(AT[3]) + w * (s(AT[5]) + w * (s(AT[7]) + w * s(AT[9])))));
    // fdlibm's t − t (s1 + s2) and hi − ((t (s1 + s2) − lo) − t), with t's tail.
    let [head, rest] = L::choose(
        i0,
        #[inline(always)]
        || [t, tl - t * (s1 + s2)],
        #[inline(always)]
        || [hi, tl - ((t * (s1 + s2) - lo) - t)],
    );
    fast_two_sum(head, rest)
}

/// Interval `i`'s reduced argument `num / den` and atan's value at its centre, `hi + lo`
/// (zero for the first interval, which is not reduced): `[num, den, hi, lo]`.
#[inline(always)]
fn interval<L: Lanes>(num: L, den: L, i: usize) -> [L; 4] {
    let at = |v: &[f64; 4]| {
        i.checked_sub(1)
            .and_then(|j| v.get(j))
            .copied()
            .unwrap_or(0.0)
    };
    [num, den, L::splat(at(&ATAN_HI)), L::splat(at(&ATAN_LO))]
}

/// Whether `TINY < v < HUGE`, lane by lane: where `atan2` reduces by itself.
#[inline(always)]
fn in_range<L: Lanes>(v: L) -> L::Mask {
    L::splat(TINY).lt(v) & v.lt(L::splat(HUGE))
}

/// The four-quadrant arctangent of `y / x` in every lane, in `[−π, π]`, as `libm::atan2`
/// defines it at the signed zeros, the infinities and NaN.
#[inline(always)]
pub fn atan2<L: Lanes>(y: L, x: L) -> L {
    let s = L::splat;
    let (ay, ax) = (y.abs(), x.abs());
    // Zeros, infinities and NaN: libm's special cases; beyond 2^±900 (a product of two
    // robots' coordinates never is), libm too.
    let by_libm = !(in_range(ay) & in_range(ax));
    let (z, z_tail) = atan_of_ratio(ay, ax);
    let (x_neg, y_neg) = (x.sign_bit(), y.sign_bit());
    // Left half: π − atan a with π's and atan's tails (fdlibm rounds π − (z − π_lo) twice,
    // up to 1.24 ulp; this stays within one).
    let (d, e) = two_diff(s(PI), z);
    let left = d + ((e + s(PI_LO)) - z_tail);
    let right = L::select(x_neg, left, z);
    let mut out = L::select(y_neg, -right, right);
    if L::any(by_libm) {
        for i in 0..L::WIDTH {
            if L::mask_lane(by_libm, i) {
                out = out.with_lane(i, libm::atan2(y.lane(i), x.lane(i)));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place between two f64 (0 for equal, NaN = NaN).
    fn ulps(a: f64, b: f64) -> u64 {
        if a.is_nan() && b.is_nan() {
            return 0;
        }
        let key = |v: f64| {
            let i = v.to_bits() as i64;
            i128::from(if i < 0 { i64::MIN - i } else { i })
        };
        (key(a) - key(b)).unsigned_abs().min(u128::from(u64::MAX)) as u64
    }

    /// Random bit patterns and a few scales: xorshift64.
    fn inputs(n: usize, seed: u64) -> impl Iterator<Item = f64> {
        let mut s = seed;
        (0..n).map(move |i| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let unit = (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
            match i % 4 {
                0 => unit * 4.0,
                1 => unit * 400.0,
                2 => unit * 2e6,
                _ => f64::from_bits(s),
            }
        })
    }

    #[test]
    fn sincos_is_libms_to_one_ulp_and_its_special_values_are_libms_bits() {
        let mut worst = 0;
        for x in inputs(2_000_000, 0x9E37_79B9_7F4A_7C15) {
            let (s, c) = sincos(x);
            let (ls, lc) = libm::sincos(x);
            worst = worst.max(ulps(s, ls)).max(ulps(c, lc));
        }
        assert!(worst <= 1, "worst {worst} ulps from libm");
        for x in [
            0.0,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            1e300,
            -1e22,
            1048576.0,
            f64::MIN_POSITIVE,
            5e-324,
        ] {
            let ((s, c), (ls, lc)) = (sincos(x), libm::sincos(x));
            assert!(
                ulps(s, ls) == 0 && ulps(c, lc) == 0 && s.to_bits() == ls.to_bits() || s.is_nan(),
                "{x}: {s} {c} vs {ls} {lc}"
            );
        }
    }

    #[test]
    fn atan2_is_libms_to_two_ulps_and_its_special_values_are_libms_bits() {
        let mut worst = 0;
        let xs: std::vec::Vec<f64> = inputs(1_000_000, 7).collect();
        for (i, y) in inputs(1_000_000, 11).enumerate() {
            let x = xs[i];
            worst = worst.max(ulps(atan2(y, x), libm::atan2(y, x)));
        }
        // libm's own error reaches 1.2 ulp (it rounds y / x first); this one stays within 1
        // of the true value (test_trig.py), so the two may be 2 apart.
        assert!(worst <= 2, "worst {worst} ulps from libm");
        let special = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            5e-324,
            1e308,
        ];
        for y in special {
            for x in special {
                let (got, want) = (atan2(y, x), libm::atan2(y, x));
                assert!(
                    got.to_bits() == want.to_bits()
                        || got.is_nan() && want.is_nan()
                        || ulps(got, want) <= 1,
                    "atan2({y}, {x}) = {got}, libm {want}"
                );
            }
        }
    }
}
