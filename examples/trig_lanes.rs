//! What `lf_core::trig` costs a value: one lane at a time (the scalar path), two and four at
//! once (`wide::f64x2`, `wide::f64x4` and lf-core's `F64x4`, SSE2 on the baseline x86-64
//! target, and one AVX register, `lf_core::avx2`, where the processor has AVX2), beside the
//! `libm` crate's, inputs
//! varying, or moving slowly as a robot's heading does (`-- --slow`).
//! `cargo run --release --example trig_lanes [-- --slow]` (BENCHMARKS.md, "One trigonometry").
//!
//! `Lanes` is lf-core's and `f64x4` is wide's, so the example wraps the vectors (`W` and `W2`,
//! their masks `M` and `M2`); lf-core's own test of the widths implements it directly.

use lf_core::lanes::Lanes;
use std::hint::black_box;
use std::ops::*;
use std::time::Instant;
use wide::{f64x2, f64x4};

macro_rules! op {
    ($tr:ident, $f:ident, $W:ident) => {
        impl $tr for $W {
            type Output = $W;
            fn $f(self, o: $W) -> $W {
                $W(self.0.$f(o.0))
            }
        }
    };
}

/// A wide vector as `Lanes` (`W` for four, `W2` for two), with its mask.
macro_rules! lanes_of {
    ($W:ident, $M:ident, $t:ty, $n:expr) => {
        #[derive(Clone, Copy)]
        struct $W($t);
        op!(Add, add, $W);
        op!(Sub, sub, $W);
        op!(Mul, mul, $W);
        op!(Div, div, $W);
        impl Neg for $W {
            type Output = $W;
            fn neg(self) -> $W {
                $W(-self.0)
            }
        }
        #[derive(Clone, Copy)]
        struct $M($t);
        impl BitAnd for $M {
            type Output = $M;
            fn bitand(self, o: $M) -> $M {
                $M(self.0 & o.0)
            }
        }
        impl BitOr for $M {
            type Output = $M;
            fn bitor(self, o: $M) -> $M {
                $M(self.0 | o.0)
            }
        }
        impl Not for $M {
            type Output = $M;
            fn not(self) -> $M {
                $M(!self.0)
            }
        }
        impl Lanes for $W {
            type Mask = $M;
            const WIDTH: usize = $n;
            #[inline(always)]
            fn splat(x: f64) -> $W {
                $W(<$t>::splat(x))
            }
            #[inline(always)]
            fn abs(self) -> $W {
                $W(self.0.abs())
            }
            #[inline(always)]
            fn sqrt(self) -> $W {
                $W(self.0.sqrt())
            }
            #[inline(always)]
            fn trunc(self) -> $W {
                $W(<$t>::from_array(self.0.to_array().map(libm::trunc)))
            }
            #[inline(always)]
            fn lt(self, o: $W) -> $M {
                $M(self.0.simd_lt(o.0))
            }
            #[inline(always)]
            fn sign_bit(self) -> $M {
                $M(self.0.is_sign_negative())
            }
            #[inline(always)]
            fn bit(self, k: u32) -> $M {
                let ones = f64::from_bits(u64::MAX);
                $M(<$t>::from_array(self.0.to_array().map(|v| {
                    if v.to_bits() >> k & 1 == 1 { ones } else { 0.0 }
                })))
            }
            #[inline(always)]
            fn select(m: $M, a: $W, b: $W) -> $W {
                $W(m.0.select(a.0, b.0))
            }
            #[inline(always)]
            fn any(m: $M) -> bool {
                m.0.any()
            }
            fn lane(self, i: usize) -> f64 {
                self.0.to_array()[i]
            }
            fn mask_lane(m: $M, i: usize) -> bool {
                m.0.to_array()[i].to_bits() != 0
            }
            fn with_lane(self, i: usize, x: f64) -> $W {
                let mut a = self.0.to_array();
                a[i] = x;
                $W(<$t>::from_array(a))
            }
        }
    };
}
lanes_of!(W, M, f64x4, 4);
lanes_of!(W2, M2, f64x2, 2);

/// Values a call into `lf_core::avx2` computes.
const BLOCK: usize = 1000;

/// Whether this processor has AVX2 (the row of `lf_core::avx2`; its times NaN without it).
fn has_avx2() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
}

/// Nanoseconds a value of `run` over `n` values, and the sum it returns (kept, so that
/// nothing is optimized away).
fn per_value(n: usize, run: impl FnOnce() -> f64) -> (f64, f64) {
    let t = Instant::now();
    let acc = run();
    (t.elapsed().as_nanos() as f64 / n as f64, acc)
}

/// The arguments: varying from one call to the next (every branch on the argument
/// mispredicted half the time), or as in the control loop (`slow`): a heading and a bearing
/// that move a little each call, through every quadrant and interval over the run.
fn arguments(n: usize, slow: bool) -> (Vec<f64>, Vec<f64>) {
    let f = |i: usize| i as f64;
    let xs = (0..n)
        .map(|i| {
            if slow {
                (f(i) * 3e-6).cos() * (1.0 + f(i) * 2e-5)
            } else {
                (f(i) * 0.37).sin() * 3.0
            }
        })
        .collect();
    let ys = (0..n)
        .map(|i| {
            if slow {
                (f(i) * 3e-6).sin() * 2.0
            } else {
                (f(i) * 0.91).cos() * 2.0
            }
        })
        .collect();
    (xs, ys)
}

/// `sincos` of `xs`: libm, one lane, wide's four, `F64x4`, wide's two (ns a value each).
fn sincos_row(xs: &[f64]) -> ([f64; 6], f64) {
    let n = xs.len();
    let (libm, a) = per_value(n, || {
        xs.iter()
            .map(|&x| libm::sincos(black_box(x)))
            .map(|(s, c)| s + c)
            .sum()
    });
    let (one, b) = per_value(n, || {
        xs.iter()
            .map(|&x| lf_core::trig::sincos(black_box(x)))
            .map(|(s, c)| s + c)
            .sum()
    });
    let (four, c) = per_value(n, || {
        xs.chunks_exact(4)
            .map(|ch| {
                let (s, c) =
                    lf_core::trig::sincos(black_box(W(f64x4::from_array(ch.try_into().unwrap()))));
                (s.0 + c.0).to_array()[0]
            })
            .sum()
    });
    let (ours, d) = per_value(n, || {
        xs.chunks_exact(4)
            .map(|ch| {
                let (s, c) =
                    lf_core::trig::sincos(black_box(lf_core::lanes::F64x4(ch.try_into().unwrap())));
                (s + c).0[0]
            })
            .sum()
    });
    let (two, e) = per_value(n, || {
        xs.chunks_exact(2)
            .map(|ch| {
                let (s, c) = lf_core::trig::sincos(black_box(W2(f64x2::from(
                    <[f64; 2]>::try_from(ch).unwrap(),
                ))));
                (s.0 + c.0).to_array()[0]
            })
            .sum()
    });
    // One call for a block of values (the call into code compiled for AVX2 is not inlined),
    // into a block that stays in the cache.
    let mut out = [(0.0, 0.0); BLOCK];
    let (avx, f) = per_value(n, || {
        if !has_avx2() {
            return 0.0;
        }
        let mut sum = 0.0;
        for block in xs.chunks(BLOCK) {
            #[allow(unsafe_code)]
            // SAFETY: `has_avx2()` found AVX2 above.
            unsafe {
                lf_core::avx2::sincos_each(black_box(block), &mut out)
            };
            sum += out[0].0 + out[BLOCK - 1].1;
        }
        sum
    });
    let avx = if has_avx2() { avx } else { f64::NAN };
    ([libm, one, four, ours, two, avx], a + b + c + d + e + f)
}

/// `atan2(ys, xs)`, the same six.
fn atan2_row(ys: &[f64], xs: &[f64]) -> ([f64; 6], f64) {
    let n = xs.len();
    let pairs = || ys.iter().zip(xs);
    let (libm, a) = per_value(n, || {
        pairs()
            .map(|(&y, &x)| libm::atan2(black_box(y), black_box(x)))
            .sum()
    });
    let (one, b) = per_value(n, || {
        pairs()
            .map(|(&y, &x)| lf_core::trig::atan2(black_box(y), black_box(x)))
            .sum()
    });
    let fours = || ys.chunks_exact(4).zip(xs.chunks_exact(4));
    let (four, c) = per_value(n, || {
        fours()
            .map(|(cy, cx)| {
                let y = black_box(W(f64x4::from_array(cy.try_into().unwrap())));
                lf_core::trig::atan2(y, W(f64x4::from_array(cx.try_into().unwrap())))
                    .0
                    .to_array()[0]
            })
            .sum()
    });
    let (ours, d) = per_value(n, || {
        fours()
            .map(|(cy, cx)| {
                let y = black_box(lf_core::lanes::F64x4(cy.try_into().unwrap()));
                lf_core::trig::atan2(y, lf_core::lanes::F64x4(cx.try_into().unwrap())).0[0]
            })
            .sum()
    });
    let (two, e) = per_value(n, || {
        ys.chunks_exact(2)
            .zip(xs.chunks_exact(2))
            .map(|(cy, cx)| {
                let y = black_box(W2(f64x2::from(<[f64; 2]>::try_from(cy).unwrap())));
                let x = W2(f64x2::from(<[f64; 2]>::try_from(cx).unwrap()));
                lf_core::trig::atan2(y, x).0.to_array()[0]
            })
            .sum()
    });
    let mut out = [0.0; BLOCK];
    let (avx, f) = per_value(n, || {
        if !has_avx2() {
            return 0.0;
        }
        let mut sum = 0.0;
        for (y, x) in ys.chunks(BLOCK).zip(xs.chunks(BLOCK)) {
            #[allow(unsafe_code)]
            // SAFETY: `has_avx2()` found AVX2 above.
            unsafe {
                lf_core::avx2::atan2_each(black_box(y), x, &mut out)
            };
            sum += out[0] + out[BLOCK - 1];
        }
        sum
    });
    let avx = if has_avx2() { avx } else { f64::NAN };
    ([libm, one, four, ours, two, avx], a + b + c + d + e + f)
}

fn main() {
    let n = 2_000_000usize;
    let slow = std::env::args().any(|a| a == "--slow");
    let (xs, ys) = arguments(n, slow);
    println!(
        "{}",
        if slow {
            "arguments moving slowly (--slow)"
        } else {
            "arguments varying"
        }
    );
    for round in 0..3 {
        let ([b, a, w, f, f2, v], s) = sincos_row(&xs);
        let ([d, c, e, g, g2, v2], t) = atan2_row(&ys, &xs);
        println!("one AVX register (lf_core::avx2) sincos {v:.1} ns, atan2 {v2:.1}");
        println!(
            "F64x4 sincos {f:.1} ns, atan2 {g:.1}; two lanes (wide::f64x2) sincos {f2:.1}, atan2 {g2:.1}"
        );
        println!(
            "round {round}: per value, sincos libm {b:.1} ns, trig x1 {a:.1}, trig x4 (SSE2) {w:.1}; atan2 libm {d:.1}, trig x1 {c:.1}, trig x4 {e:.1} ({:.3})",
            s + t
        );
    }
}
