//! `sincos` for `f32` in single-precision arithmetic only, for the control path on a chip
//! without an FPU (the robots' LPC1768, QEMU's Cortex-M3).
//!
//! `libm`'s `sincosf` evaluates its kernels in `f64`, which such a chip emulates in software:
//! 2,900 instructions a call on the Cortex-M3, against 1,700 for this one (BENCHMARKS.md, "On
//! the Cortex-M3"). The `micromath` crate is faster but approximate (errors of order 1e-3 by
//! its own account, far beyond the laws' needs); no `no_std` crate gives both, hence this,
//! written by hand in the classic Cody–Waite / Cephes style: `x = k π/2 + r` with `π/2` split
//! in three parts whose products with `k` are exact in `f32` for `|x| ≤ 8192`, then minimax
//! polynomials on `|r| ≤ π/4` (Cephes' `sinf` / `cosf` coefficients). Beyond `|x| = 8192`
//! (1,300 turns of a continuous heading) the three-part reduction loses bits and
//! `libm::sincosf` (exact reduction) takes over.
//!
//! `atan2` needs no such kernel: `libm::atan2f` is single precision already (1,260
//! instructions on the chip; one written here in the same style took 1,350 and was dropped).
//!
//! Errors against `f64` (tests below, a dense grid and random bit patterns): `sincos` within
//! [`SINCOS_MAX_ULP`] ulps of the correctly rounded value where the value is not near a zero
//! (≥ 1/16) or no reduction is needed (`|x| ≤ π/4`), and within [`SINCOS_MAX_ABS`] absolute
//! everywhere: near a zero of sine or cosine the reduction's last bits are all the value has.
//! `libm::atan2f` measured the same way stays within [`ATAN2_MAX_ULP`] ulps. The `f64` path
//! does not use this module.

// The constants are written with the digits of their sources (Cephes, the split of π/2),
// more than an f32 holds: the compiler rounds them, and the digits say what they are.
#![allow(clippy::excessive_precision)]

/// Largest error of [`sincos`] in units in the last place, away from the zeros.
pub const SINCOS_MAX_ULP: u32 = 2;
/// Largest absolute error of [`sincos`] anywhere (the zeros of sine and cosine included).
pub const SINCOS_MAX_ABS: f32 = 1.2e-7;
/// Largest error of `libm::atan2f`, the `f32` path's `atan2`, in units in the last place.
pub const ATAN2_MAX_ULP: u32 = 1;

/// Inputs up to this size are reduced in `f32`; larger ones by `libm`.
const REDUCED_IN_F32: f32 = 8192.0;

// π/2 in three parts: the first two with trailing zero bits, so that k · part is exact for
// |k| < 2^13 (Cephes' DP1..DP3 for π/4, doubled).
const PIO2_1: f32 = 1.570_312_5;
const PIO2_2: f32 = 4.837_512_969_970_703e-4;
const PIO2_3: f32 = 7.549_789_954_891_882e-8;
const TWO_OVER_PI: f32 = core::f32::consts::FRAC_2_PI;

/// `sin r` for `|r| ≤ π/4`.
#[inline]
fn sin_kernel(r: f32, z: f32) -> f32 {
    let p = (-1.951_529_6e-4 * z + 8.332_161e-3) * z - 1.666_665_5e-1;
    r + r * z * p
}

/// `cos r` for `|r| ≤ π/4`, `z = r²`.
#[inline]
fn cos_kernel(z: f32) -> f32 {
    let p = (2.443_315_7e-5 * z - 1.388_731_6e-3) * z + 4.166_664_6e-2;
    1.0 - 0.5 * z + z * z * p
}

/// `(sin x, cos x)`; NaN for non-finite `x`.
#[inline]
pub fn sincos(x: f32) -> (f32, f32) {
    if x.is_nan() || x.abs() > REDUCED_IN_F32 {
        // Large or non-finite: libm's exact reduction, NaN for NaN and ∞.
        return libm::sincosf(x);
    }
    if x == 0.0 {
        return (x, 1.0); // sin(±0) = ±0, which the polynomial would round to +0
    }
    // k = x · 2/π rounded to the nearest integer, |k| ≤ 5216 (`as` saturates, never panics).
    let q = x * TWO_OVER_PI;
    let k = (q + if q < 0.0 { -0.5 } else { 0.5 }) as i32;
    let kf = k as f32;
    let r = ((x - kf * PIO2_1) - kf * PIO2_2) - kf * PIO2_3;
    let z = r * r;
    let (s, c) = (sin_kernel(r, z), cos_kernel(z));
    match k & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::vec::Vec;

    /// Distance in units in the last place between two finite f32 (0 for equal, NaN = NaN).
    fn ulps(a: f32, b: f32) -> u32 {
        if a.is_nan() && b.is_nan() {
            return 0;
        }
        let key = |v: f32| {
            let i = v.to_bits() as i32;
            i64::from(if i < 0 { i32::MIN - i } else { i })
        };
        (key(a) - key(b)).unsigned_abs().min(u64::from(u32::MAX)) as u32
    }

    /// Every input a test tries: a dense grid, wider sparse ones, and random bit patterns.
    fn inputs(limit: f32) -> Vec<f32> {
        let mut v: Vec<f32> = (-2_000_000..=2_000_000)
            .map(|i| i as f32 * 3.3e-5)
            .collect();
        v.extend((-400_000..=400_000).map(|i| i as f32 * (limit / 400_000.0)));
        // xorshift: random bit patterns over the whole range, signs and exponents included.
        let mut s: u32 = 0x9E37_79B9;
        for _ in 0..2_000_000 {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            v.push(f32::from_bits(s));
        }
        v
    }

    #[test]
    fn sincos_is_within_its_stated_error_of_f64_everywhere() {
        // Worst ulps where the value is not near a zero (|value| ≥ 1/16) or no reduction is
        // needed (|x| ≤ π/4, any size), and the worst absolute error anywhere.
        let (mut worst_ulp, mut worst_abs) = ((0, 0.0_f32), (0.0_f32, 0.0_f32));
        for x in inputs(REDUCED_IN_F32) {
            let (s, c) = sincos(x);
            if !x.is_finite() {
                assert!(s.is_nan() && c.is_nan(), "{x}");
                continue;
            }
            let (s64, c64) = libm::sincos(f64::from(x));
            for (got, want) in [(s, s64), (c, c64)] {
                let abs = (f64::from(got) - want).abs() as f32;
                if want.abs() >= 0.0625 || x.abs() <= core::f32::consts::FRAC_PI_4 {
                    let u = ulps(got, want as f32);
                    if u > worst_ulp.0 {
                        worst_ulp = (u, x);
                    }
                }
                if abs > worst_abs.0 {
                    worst_abs = (abs, x);
                }
            }
        }
        std::println!("sincos: worst {worst_ulp:?} ulp, worst absolute {worst_abs:?}");
        assert!(worst_ulp.0 <= SINCOS_MAX_ULP, "{worst_ulp:?}");
        assert!(worst_abs.0 <= SINCOS_MAX_ABS, "{worst_abs:?}");
    }

    #[test]
    fn libms_atan2f_is_within_the_stated_error_of_f64_everywhere() {
        let xs = inputs(1e4);
        let mut worst = (0, 0.0_f32, 0.0_f32);
        for (i, &y) in xs.iter().enumerate() {
            // Pairs: each input against a neighbour and against a reversed partner.
            for x in [xs[(i * 7 + 1) % xs.len()], xs[xs.len() - 1 - i], 1.0, -1.0] {
                let got = libm::atan2f(y, x);
                let want = libm::atan2(f64::from(y), f64::from(x)) as f32;
                let u = ulps(got, want);
                if u > worst.0 {
                    worst = (u, y, x);
                }
            }
        }
        std::println!("atan2: worst {worst:?}");
        assert!(worst.0 <= ATAN2_MAX_ULP, "{worst:?}");
    }

    #[test]
    fn special_values_are_libms() {
        let special = [
            0.0,
            -0.0,
            1.0,
            -1.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
            f32::MIN_POSITIVE,
            1e-45,
            8192.0,
            -8192.0,
            8192.001,
        ];
        for y in special {
            let (s, c) = sincos(y);
            if y.is_finite() {
                assert!(
                    (s - libm::sinf(y)).abs() <= SINCOS_MAX_ABS
                        && (c - libm::cosf(y)).abs() <= SINCOS_MAX_ABS,
                    "{y}"
                );
            } else {
                assert!(s.is_nan() && c.is_nan(), "{y}");
            }
        }
        // Signed zeros keep their sign, as libm's.
        assert_eq!(sincos(-0.0).0.to_bits(), (-0.0_f32).to_bits());
        assert_eq!(sincos(0.0), (0.0, 1.0));
    }
}
