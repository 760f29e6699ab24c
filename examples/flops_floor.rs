//! What one core of this machine can do per second in `f64`: additions and multiplications
//! (no fused multiply-add: the control path has none) and divisions, each as many independent
//! chains as keep every port busy: `lf_core::lanes::F64x4` at the x86-64 baseline (SSE2, two
//! lanes a register) and, where the processor has it, `__m256d` at AVX2 (four lanes a
//! register). BENCHMARKS.md, "The floor", divides a robot-sample's operations by these.
//!
//! Then what the simulated motion capture costs a robot-sample, a part of the floor that is
//! not arithmetic: the whole `MotionCapture::measure` of 1,000 robots with the lattice's noise,
//! and its random stream alone (one uniform and three Gaussian draws from one ChaCha8 stream,
//! robot after robot, in the order the capture draws them; the outputs depend on that order).
//!
//!     cargo run --release --example flops_floor
use leader_follower::sim::{MotionCapture, Scenario, formations::lattice, standard_normal};
use lf_core::Pose;
use lf_core::lanes::F64x4;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::time::Instant;

/// `steps` rounds of `x = x·a + b` on `N` independent chains of four lanes: 2 flops a lane.
#[inline(always)]
fn mul_add<const N: usize>(steps: usize, seed: f64) -> f64 {
    let (a, b) = (F64x4([0.999_999_9; 4]), F64x4([1e-9; 4]));
    let mut acc = [F64x4([seed; 4]); N];
    for _ in 0..steps {
        for v in acc.iter_mut() {
            *v = *v * a + b;
        }
    }
    acc.iter().map(|v| v.0.iter().sum::<f64>()).sum()
}

/// `steps` rounds of `x = c / x` on `N` independent chains of four lanes: 1 division a lane.
#[inline(always)]
fn divide<const N: usize>(steps: usize, seed: f64) -> f64 {
    let c = F64x4([1.000_000_1; 4]);
    let mut acc = [F64x4([seed; 4]); N];
    for _ in 0..steps {
        for v in acc.iter_mut() {
            *v = c / *v;
        }
    }
    acc.iter().map(|v| v.0.iter().sum::<f64>()).sum()
}

/// The kernels at the baseline: mul-add (0) and division (1) on 6 chains (12 of the 16 SSE
/// registers), mul-add on 3 (2).
fn baseline(which: u8, steps: usize) -> f64 {
    let s = black_box(1.5);
    match which {
        0 => mul_add::<6>(steps, s),
        1 => divide::<6>(steps, s),
        _ => mul_add::<3>(steps, s),
    }
}

/// The same kernels in AVX registers of four lanes, on 12 chains (and 6). Written with
/// `__m256d` because compiled for AVX2 from the arrays, the compiler kept two-lane registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn avx2(which: u8, steps: usize) -> f64 {
    match which {
        0 => ymm::<12>(steps, false),
        1 => ymm::<12>(steps, true),
        _ => ymm::<6>(steps, false),
    }
}

/// `steps` rounds of `x = x·a + b` (or `x = c / x`) on `N` chains of `__m256d`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn ymm<const N: usize>(steps: usize, divide: bool) -> f64 {
    use std::arch::x86_64::*;
    let (a, b, c) = (
        _mm256_set1_pd(0.999_999_9),
        _mm256_set1_pd(1e-9),
        _mm256_set1_pd(1.000_000_1),
    );
    let mut acc = [_mm256_set1_pd(black_box(1.5)); N];
    for _ in 0..steps {
        for v in acc.iter_mut() {
            *v = if divide {
                _mm256_div_pd(c, *v)
            } else {
                _mm256_add_pd(_mm256_mul_pd(*v, a), b)
            };
        }
    }
    let sum = acc
        .iter()
        .fold(_mm256_setzero_pd(), |s, v| _mm256_add_pd(s, *v));
    let (lo, hi) = (_mm256_castpd256_pd128(sum), _mm256_extractf128_pd::<1>(sum));
    _mm_cvtsd_f64(_mm_add_pd(lo, hi))
}

/// Giga-operations a second of `run`'s kernel `which` (`per_lane` operations a lane a
/// step): the median of five timed runs.
fn rate(run: &dyn Fn(u8, usize) -> f64, which: u8, per_lane: f64, chains: usize) -> f64 {
    let steps = 1_000_000;
    let mut rates: Vec<f64> = (0..5)
        .map(|_| {
            let t = Instant::now();
            black_box(run(which, steps));
            per_lane * (chains * 4 * steps) as f64 / t.elapsed().as_secs_f64() / 1e9
        })
        .collect();
    rates.sort_by(f64::total_cmp);
    rates[2]
}

/// Nanoseconds a robot-sample of `run(robots, samples)`: the median of five timed runs.
fn ns_per_robot_sample(run: &dyn Fn(usize, usize) -> f64) -> f64 {
    let (robots, samples) = (1_000, 2_000);
    let mut ns: Vec<f64> = (0..5)
        .map(|_| {
            let t = Instant::now();
            black_box(run(robots, samples));
            t.elapsed().as_secs_f64() * 1e9 / (robots * samples) as f64
        })
        .collect();
    ns.sort_by(f64::total_cmp);
    ns[2]
}

/// The capture of a 25 × 40 lattice at rest, noise on (its scenario's model).
fn capture(robots: usize, samples: usize) -> f64 {
    let s: Scenario = lattice(25, robots / 25, 0.4)
        .and_then(|f| f.validate())
        .expect("a valid lattice");
    let truth = &s.starts;
    let mut out = vec![Pose::default(); robots];
    let mut mocap = MotionCapture::new(s.noise, robots, 7);
    for _ in 0..samples {
        mocap.measure(truth, &mut out);
    }
    out.iter().map(|p| p.x).sum()
}

/// The capture's draws alone: per robot a uniform (the dropout) and three Gaussians.
fn draws(robots: usize, samples: usize) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut acc = 0.0;
    for _ in 0..robots * samples {
        let u: f64 = rng.random();
        let (x, y, t): (f64, f64, f64) = (
            standard_normal(&mut rng),
            standard_normal(&mut rng),
            standard_normal(&mut rng),
        );
        acc += u + x + y + t;
    }
    acc
}

fn main() {
    let show = |name: &str, run: &dyn Fn(u8, usize) -> f64, chains: usize| {
        let f = rate(run, 0, 2.0, chains).max(rate(run, 2, 2.0, chains / 2));
        let d = rate(run, 1, 1.0, chains);
        println!("{name}: {f:.2} GFLOP/s (additions and multiplications), {d:.3} G divisions/s");
    };
    show("baseline (SSE2)", &baseline, 6);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor has AVX2 (checked on the line above), the one condition of
        // calling a `target_feature(enable = "avx2")` function.
        #[allow(unsafe_code)]
        show("AVX2", &|w, n| unsafe { avx2(w, n) }, 12);
    }
    println!(
        "the capture, 1,000 robots: {:.1} ns a robot-sample, of which its random stream {:.1} ns",
        ns_per_robot_sample(&capture),
        ns_per_robot_sample(&draws)
    );
}
