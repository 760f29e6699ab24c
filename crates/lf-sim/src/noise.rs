//! The motion-capture model of docs/simulation.md: the true pose, delayed by whole samples,
//! plus seeded Gaussian jitter, positions rounded to the capture grid, and dropped frames that
//! hold the last pose. One ChaCha8 stream per run (`crate::stream`), its Gaussian draws
//! `rand_distr`'s (`crate::normal`); noise off returns the true pose untouched.

use crate::normal::{common_case, standard_normal};
use crate::scenario::Noise;
use crate::stream::{CaptureStream, unit_interval};
use lf_core::Pose;
use lf_core::lanes::{Kernel, Lanes, whole_chunks, whole_chunks_mut};
use rand::RngExt;

/// A simulated motion-capture system for the robots of a formation.
#[derive(Debug, Clone)]
pub struct MotionCapture {
    noise: Noise,
    rng: CaptureStream,
    robots: usize,
    /// The true poses of the last `delay + 1` samples, a ring of samples (robots in index
    /// order within one) whose oldest is `oldest`; sized once, never grows. A ring of slots
    /// rather than a `VecDeque` of poses: extending a deque pose by pose cost the pair's
    /// sample 146 instructions (callgrind), 3 % of a sweep's run.
    history: Vec<Pose<f64>>,
    /// Samples in `history` (at most `delay + 1`).
    stored: usize,
    /// The slot of the oldest sample in `history`.
    oldest: usize,
    /// The previous measurement of every robot, for dropped frames.
    last: Vec<Pose<f64>>,
    /// Room for one sample's jitter draws, `[x, y, θ]` a robot, where the capture runs in
    /// lanes (`LANES_FROM` robots or more, no dropouts).
    draws: Vec<[f64; 3]>,
}

impl MotionCapture {
    /// A capture system with this model for `robots` robots, seeded (the seed is ignored with
    /// noise off).
    pub fn new(noise: Noise, robots: usize, seed: u64) -> Self {
        // The ring only with a delay, the last frames only with dropouts (`measure` uses
        // neither otherwise).
        let delayed = noise.enabled && noise.delay_samples > 0;
        let dropping = noise.enabled && noise.dropout_probability > 0.0;
        Self {
            noise,
            rng: CaptureStream::seed_from_u64(seed),
            robots,
            history: Vec::with_capacity(if delayed {
                (noise.delay_samples as usize + 1) * robots
            } else {
                0
            }),
            stored: 0,
            oldest: 0,
            last: Vec::with_capacity(if dropping { robots } else { 0 }),
            draws: if noise.enabled && !dropping && robots >= LANES_FROM {
                vec![[0.0; 3]; robots]
            } else {
                Vec::new()
            },
        }
    }

    /// Measures every robot's pose at one sample into `out` (both in index order, of the
    /// length given to `new`); allocation-free after `new`.
    ///
    /// Per robot and sample, in index order, the stream is drawn in a fixed order (dropout,
    /// then x, y, θ jitter) whatever the parameters, so one seed always gives the same run and
    /// a two-robot run draws exactly what it drew before N robots existed (docs/formations.md).
    /// From [`LANES_FROM`](lf_control::simd::LANES_FROM) robots without dropouts every
    /// robot's draws are made first and the jitter and the rounding then run four robots at a
    /// time in SIMD lanes (`lf_control::simd::run`): the same draws and operations, so the same
    /// bits.
    pub fn measure(&mut self, truth: &[Pose<f64>], out: &mut [Pose<f64>]) {
        if !self.noise.enabled {
            for (o, t) in out.iter_mut().zip(truth) {
                *o = *t;
            }
            return;
        }
        let n = self.robots;
        let slots = self.noise.delay_samples as usize + 1;
        let Self {
            noise,
            rng,
            history,
            stored,
            oldest,
            last,
            draws,
            ..
        } = self;
        // Without delay the measurement is of this sample's truth, read where it is; with a
        // delay, this sample's truth replaces the oldest once the ring is full and the
        // measurement is of the oldest held then (`delay` samples ago, or the first sample
        // before that).
        let poses = (0..n).map(|i| truth.get(i).copied().unwrap_or_default());
        let seen: &[Pose<f64>] = if slots == 1 {
            truth
        } else {
            if *stored < slots {
                history.extend(poses);
                *stored += 1;
            } else {
                let start = *oldest * n;
                for (slot, pose) in history.iter_mut().skip(start).take(n).zip(poses) {
                    *slot = pose;
                }
                *oldest = (*oldest + 1) % slots;
            }
            history.get(*oldest * n..).unwrap_or_default()
        };
        // A frame is held only where one can be dropped: with no dropouts the last
        // measurements are not kept (the draw is still made, for the stream's order).
        let holds = noise.dropout_probability > 0.0;
        if !holds && n >= LANES_FROM && seen.len() >= n && out.len() >= n && draws.len() >= n {
            // Every robot's draws first, in the stream's order, then the arithmetic four
            // robots at a time: the same draws and operations, so the same bits.
            for d in draws.iter_mut().take(n) {
                (_, *d) = robot_draws(rng);
            }
            lf_control::simd::run(Jitter {
                noise,
                seen,
                draws,
                out,
            });
            return;
        }
        let held = holds && last.len() == n;
        for (i, slot) in out.iter_mut().enumerate().take(n) {
            let pose = seen.get(i).copied().unwrap_or_default();
            let (u, [jx, jy, jt]) = robot_draws(rng);
            let dropped = u < noise.dropout_probability;
            *slot = match (dropped && held, last.get(i)) {
                (true, Some(h)) => *h,
                _ => Pose::new(
                    quantize(noise.quantum, pose.x + noise.sigma_xy * jx),
                    quantize(noise.quantum, pose.y + noise.sigma_xy * jy),
                    pose.theta + noise.sigma_theta * jt,
                ),
            };
        }
        if holds {
            last.clear();
            last.extend(out.iter().take(n).copied());
        }
    }
}

/// One robot's draws of a sample, in the stream's order: the dropout's uniform draw in [0, 1)
/// and the x, y and θ jitter's standard normal ones. The robot's four words are read at once
/// where the buffer holds them and each Gaussian draw is its common case (about 95 % of
/// robots); else one by one. The same words and values either way.
#[inline(always)]
fn robot_draws(rng: &mut CaptureStream) -> (f64, [f64; 3]) {
    let common = |[dropout, x, y, t]: [u64; 4]| {
        Some((
            unit_interval(dropout),
            [common_case(x)?, common_case(y)?, common_case(t)?],
        ))
    };
    if let Some(draws) = rng.take_if(common) {
        return draws;
    }
    let dropout: f64 = rng.random();
    let jitter = [
        standard_normal(rng),
        standard_normal(rng),
        standard_normal(rng),
    ];
    (dropout, jitter)
}

/// From this many robots the capture's arithmetic runs in lanes (as the sample's does).
const LANES_FROM: usize = lf_control::simd::LANES_FROM;

/// The capture's arithmetic after the draws, over lanes: `out[i]` is `seen[i]` jittered by
/// `draws[i]` and its position rounded to the grid, the scalar path's operations lane by lane.
struct Jitter<'a> {
    noise: &'a Noise,
    seen: &'a [Pose<f64>],
    draws: &'a [[f64; 3]],
    out: &'a mut [Pose<f64>],
}

impl Kernel for Jitter<'_> {
    type Output = ();

    #[inline(always)]
    fn run<L: Lanes>(self) {
        let Jitter {
            noise,
            seen,
            draws,
            out,
        } = self;
        let (w, n) = (L::WIDTH, seen.len().min(draws.len()).min(out.len()));
        let (seen, seen_rest) = whole_chunks(seen, n, w);
        let (draws, draws_rest) = whole_chunks(draws, n, w);
        let (out, out_rest) = whole_chunks_mut(out, n, w);
        for ((seen, draws), out) in seen
            .chunks_exact(w)
            .zip(draws.chunks_exact(w))
            .zip(out.chunks_exact_mut(w))
        {
            jitter_chunk::<L>(noise, seen, draws, out);
        }
        if !seen_rest.is_empty() {
            jitter_chunk::<L>(noise, seen_rest, draws_rest, out_rest);
        }
    }
}

/// [`Jitter`] of at most `L::WIDTH` robots (lanes past the chunk's end computed from zeros and
/// not written).
#[inline(always)]
fn jitter_chunk<L: Lanes>(
    noise: &Noise,
    seen: &[Pose<f64>],
    draws: &[[f64; 3]],
    out: &mut [Pose<f64>],
) {
    let s = L::splat;
    let pose = |f: fn(&Pose<f64>) -> f64| {
        L::from_fn(
            #[inline(always)]
            |j| seen.get(j).map_or(0.0, f),
        )
    };
    let draw = |k: usize| {
        L::from_fn(
            #[inline(always)]
            |j| draws.get(j).and_then(|d| d.get(k)).copied().unwrap_or(0.0),
        )
    };
    let x = quantize_lanes(noise.quantum, pose(|p| p.x) + s(noise.sigma_xy) * draw(0));
    let y = quantize_lanes(noise.quantum, pose(|p| p.y) + s(noise.sigma_xy) * draw(1));
    let theta = pose(|p| p.theta) + s(noise.sigma_theta) * draw(2);
    for (j, o) in out.iter_mut().enumerate() {
        *o = Pose::new(x.lane(j), y.lane(j), theta.lane(j));
    }
}

/// [`quantize`] lane by lane.
#[inline(always)]
fn quantize_lanes<L: Lanes>(q: f64, v: L) -> L {
    if q > 0.0 {
        lf_core::lanes::round(v / L::splat(q)) * L::splat(q)
    } else {
        v
    }
}

/// Rounds a position to the nearest point of the grid `q` (m; 0 leaves it).
#[inline]
fn quantize(q: f64, v: f64) -> f64 {
    if q > 0.0 { round(v / q) * q } else { v }
}

/// `x.round()` (halves away from zero), bit for bit, without a call: the x86-64 baseline has
/// no rounding instruction, so `f64::round` is a call into the C library there, and the
/// capture rounds two coordinates of every robot in every sample. Beyond 2^52 every double
/// is an integer already; below, the truncation `t` is exact and so is `x − t`.
#[inline]
fn round(x: f64) -> f64 {
    if x.is_nan() || x.abs() >= 4_503_599_627_370_496.0 {
        return x; // NaN, ≥ 2^52 or infinite
    }
    let t = (x as i64) as f64;
    let d = x - t;
    // Selected rather than branched on: which way a noisy coordinate rounds is a coin toss,
    // and a mispredicted branch costs more than both sums (each exact, |t| < 2^52).
    let up = if d >= 0.5 { 1.0 } else { 0.0 };
    let down = if d <= -0.5 { 1.0 } else { 0.0 };
    ((t + up) - down).copysign(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::StandardNormal;

    fn noise() -> Noise {
        Noise {
            enabled: true,
            quantum: 0.005,
            sigma_xy: 0.0,
            sigma_theta: 0.0,
            delay_samples: 0,
            dropout_probability: 0.0,
        }
    }

    fn pair(m: &mut MotionCapture, truth: [Pose<f64>; 2]) -> [Pose<f64>; 2] {
        let mut out = [Pose::default(); 2];
        m.measure(&truth, &mut out);
        out
    }

    /// `round(x)` against `f64::round(x)`, bit for bit.
    fn same_round(x: f64) -> Result<(), proptest::test_runner::TestCaseError> {
        let (ours, std) = (round(x), x.round());
        proptest::prop_assert!(
            ours.to_bits() == std.to_bits() || ours.is_nan() && std.is_nan(),
            "{x}: {ours} vs {std}"
        );
        Ok(())
    }

    /// What the capture measured before its delay line was a ring: a queue of poses, the
    /// same draws in the same order.
    fn queued(
        n: usize,
        delay: u32,
        drop: f64,
        seed: u64,
        truths: &[Vec<Pose<f64>>],
    ) -> Vec<Vec<Pose<f64>>> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut queue = std::collections::VecDeque::new();
        let mut last: Vec<Pose<f64>> = Vec::new();
        let mut all = Vec::new();
        for truth in truths {
            if queue.len() > delay as usize * n {
                queue.drain(..n);
            }
            queue.extend(truth.iter().copied());
            let held = last.len() == n;
            let want: Vec<Pose<f64>> = (0..n)
                .map(|i| {
                    let pose = queue[i];
                    let dropped = rng.random::<f64>() < drop;
                    let j: [f64; 3] = [(); 3].map(|()| rng.sample(StandardNormal));
                    if dropped && held {
                        last[i]
                    } else {
                        Pose::new(
                            quantize(0.005, pose.x + 0.01 * j[0]),
                            quantize(0.005, pose.y + 0.01 * j[1]),
                            pose.theta,
                        )
                    }
                })
                .collect();
            last = want.clone();
            all.push(want);
        }
        all
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(20_000))]
        /// The capture's rounding is `f64::round`, bit for bit, for any double: halves,
        /// signed zeros, the neighbours of 2^52, infinities and NaN among them.
        #[test]
        fn round_is_the_standard_librarys(
            bits in proptest::prelude::any::<u64>(),
            k in -1e6..1e6f64,
        ) {
            let near = 4_503_599_627_370_496f64.to_bits().wrapping_add(bits % 64).wrapping_sub(32);
            for x in [f64::from_bits(bits), (k * 2.0).round() / 2.0, f64::from_bits(near), k, -0.0] {
                same_round(x)?;
            }
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(300))]
        /// The ring of past samples delays as a queue of poses does (what it replaced): for
        /// any delay, robot count and dropout rate (none among them), the same measurements from
        /// the same seed; from `LANES_FROM` robots without dropouts, in lanes.
        #[test]
        fn the_ring_delays_as_a_queue_does(
            delay in 0u32..5,
            n in proptest::prop_oneof![1usize..6, LANES_FROM..LANES_FROM + 9],
            drop in proptest::prop_oneof![proptest::strategy::Just(0.0), 0.0..0.5f64],
            seed in 0u64..1000,
        ) {
            let mut model = noise();
            (model.delay_samples, model.dropout_probability, model.sigma_xy) = (delay, drop, 0.01);
            let mut ring = MotionCapture::new(model, n, seed);
            let truths: Vec<Vec<Pose<f64>>> = (0..25)
                .map(|k| (0..n).map(|i| Pose::new(k as f64, i as f64, 0.1 * k as f64)).collect())
                .collect();
            for (k, (truth, want)) in truths.iter().zip(queued(n, delay, drop, seed, &truths)).enumerate() {
                let mut out = vec![Pose::default(); n];
                ring.measure(truth, &mut out);
                proptest::prop_assert_eq!(&out, &want, "sample {}", k);
            }
        }
    }

    #[test]
    fn quantizes_to_the_grid() {
        let mut m = MotionCapture::new(noise(), 2, 1);
        let [l, f] = pair(
            &mut m,
            [
                Pose::new(0.4612, -0.0274, 0.3),
                Pose::new(0.0024, 0.0026, 0.0),
            ],
        );
        assert!((l.x - 0.460).abs() < 1e-12 && (l.y + 0.025).abs() < 1e-12);
        assert!((f.x - 0.0).abs() < 1e-12 && (f.y - 0.005).abs() < 1e-12);
        assert_eq!(l.theta, 0.3);
    }

    #[test]
    fn noise_off_is_the_truth() {
        let mut n = noise();
        n.enabled = false;
        let truth = [Pose::new(0.4612, -0.0274, 0.3), Pose::new(0.1, 0.2, 0.0)];
        assert_eq!(pair(&mut MotionCapture::new(n, 2, 7), truth), truth);
    }

    #[test]
    fn delay_returns_older_poses() {
        let mut n = noise();
        n.quantum = 0.0;
        n.delay_samples = 2;
        let mut m = MotionCapture::new(n, 2, 1);
        let p = |x: f64| [Pose::new(x, 0.0, 0.0), Pose::new(x, 1.0, 0.0)];
        let seen: Vec<f64> = (0..5).map(|k| pair(&mut m, p(f64::from(k)))[0].x).collect();
        assert_eq!(seen, [0.0, 0.0, 0.0, 1.0, 2.0]);
    }

    #[test]
    fn dropouts_hold_the_last_pose_and_seeds_matter() {
        let mut n = noise();
        n.quantum = 0.0;
        n.sigma_xy = 0.01;
        n.dropout_probability = 0.5;
        let run = |seed| {
            let mut m = MotionCapture::new(n, 2, seed);
            (0..200)
                .map(|k| pair(&mut m, [Pose::new(f64::from(k), 0.0, 0.0); 2])[0].x)
                .collect::<Vec<_>>()
        };
        let a = run(3);
        assert_eq!(a, run(3));
        assert_ne!(a, run(4));
        // Held frames repeat the previous value exactly; about half the frames are held.
        let held = a.windows(2).filter(|w| w[0] == w[1]).count();
        assert!((70..130).contains(&held), "held {held} of 199");
    }

    /// `Jitter`'s rounding alone, as a kernel: `lf_core::lanes::round` of each value.
    struct Rounds<'a>(&'a [f64], &'a mut [f64]);

    impl Kernel for Rounds<'_> {
        type Output = ();
        #[inline(always)]
        fn run<L: Lanes>(self) {
            for (x, out) in self.0.chunks(L::WIDTH).zip(self.1.chunks_mut(L::WIDTH)) {
                let v = lf_core::lanes::round(L::from_fn(|j| x.get(j).copied().unwrap_or(0.0)));
                for (j, o) in out.iter_mut().enumerate() {
                    *o = v.lane(j);
                }
            }
        }
    }

    /// A value to round: halves and their neighbours, small, large, near 2^52, the specials.
    fn to_round() -> impl proptest::strategy::Strategy<Value = f64> {
        use proptest::prelude::*;
        prop_oneof![
            (-1_000_000i64..1_000_000, -2i64..=2).prop_map(|(k, ulp)| {
                let half = k as f64 + 0.5;
                f64::from_bits(half.to_bits().wrapping_add_signed(ulp))
            }),
            -3.0..3.0f64,
            -1e17..1e17f64,
            (-3i64..=3).prop_map(|ulp| f64::from_bits(
                4_503_599_627_370_496.0f64
                    .to_bits()
                    .wrapping_add_signed(ulp)
            )),
            Just(0.0),
            Just(-0.0),
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(f64::NEG_INFINITY),
            any::<u64>().prop_map(f64::from_bits),
        ]
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(2000))]
        /// The capture's rounding in lanes gives `round`'s bits at every level this processor
        /// has (one lane, `F64x4` at the baseline, one AVX register), 9 values: two vectors and
        /// one lane of a third.
        #[test]
        fn rounding_in_lanes_is_rounds_bits(x in proptest::collection::vec(to_round(), 9)) {
            let want: Vec<u64> = x.iter().map(|&v| round(v).to_bits()).collect();
            let mut one = vec![0.0; 9];
            Rounds(&x, &mut one).run::<f64>();
            let one: Vec<u64> = one.iter().map(|v| v.to_bits()).collect();
            proptest::prop_assert_eq!(&one, &want);
            for level in lf_control::simd::Level::ALL.into_iter().filter(|l| l.available()) {
                let mut got = vec![0.0; 9];
                lf_control::simd::run_at(level, Rounds(&x, &mut got));
                let got: Vec<u64> = got.iter().map(|v| v.to_bits()).collect();
                proptest::prop_assert_eq!(&got, &want, "{}", level.name());
            }
        }
    }

    /// From `LANES_FROM` robots without dropouts the capture runs in lanes: the same poses as
    /// the scalar path, drawn from the same stream, for 40 samples of 16, 17 and 23 robots
    /// (their draws cross the stream's buffer and take its rarer cases a few dozen times), and
    /// the stream's next word is the same after them.
    #[test]
    fn the_capture_in_lanes_measures_the_scalar_paths_bits() {
        let noisy = Noise {
            quantum: 0.005,
            sigma_xy: 0.003,
            sigma_theta: 0.01,
            ..noise()
        };
        for n in [LANES_FROM, LANES_FROM + 1, 23] {
            let mut capture = MotionCapture::new(noisy, n, 7);
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            for k in 0..40 {
                let truth: Vec<_> = (0..n)
                    .map(|i| Pose::new(0.37 * i as f64 - 2.0, 0.011 * k as f64, 0.2 * i as f64))
                    .collect();
                let mut got = vec![Pose::default(); n];
                capture.measure(&truth, &mut got);
                let want: Vec<_> = truth
                    .iter()
                    .map(|p| {
                        let _dropout: f64 = rng.random();
                        let (jx, jy, jt): (f64, f64, f64) = (
                            rng.sample(StandardNormal),
                            rng.sample(StandardNormal),
                            rng.sample(StandardNormal),
                        );
                        Pose::new(
                            quantize(noisy.quantum, p.x + noisy.sigma_xy * jx),
                            quantize(noisy.quantum, p.y + noisy.sigma_xy * jy),
                            p.theta + noisy.sigma_theta * jt,
                        )
                    })
                    .collect();
                assert_eq!(
                    format!("{got:?}"),
                    format!("{want:?}"),
                    "n = {n}, sample {k}"
                );
            }
            assert_eq!(capture.rng.next_u64(), rng.next_u64(), "n = {n}");
        }
    }
}
