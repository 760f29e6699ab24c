//! The closest pair of robots in a sample, for the summary's collision check (Robotarium
//! counts the same). Brute force for small formations; for large ones the neighbour grid of
//! [`crate::grid`] (the safety filter's too) with cells a little over the previous sample's
//! minimum, so each robot meets only its neighbours: expected O(N) a sample instead of O(N²)
//! (O(N log N) where the robots spread over far more cells than there are robots). Squared
//! distances screen the pairs; `hypot` decides between those within rounding of the best, so
//! the answer is bit for bit the one of comparing every pair by `hypot`. Hand-written because
//! the spatial-index crates answer nearest-neighbour queries per point, while this needs one
//! global minimum, reusing buffers.

use lf_core::Pose;

/// Formations up to this size are checked pair by pair.
const BRUTE_FORCE_MAX: usize = 64;

/// Reusable state of the closest-pair search.
#[derive(Debug, Clone, Default)]
pub struct Closest {
    grid: crate::grid::Grid,
    points: Vec<[f64; 2]>,
    hint: Option<f64>,
}

/// The next sample's cell size over this sample's closest distance.
const HINT_MARGIN: f64 = 1.05;

/// The best pair so far, by `hypot`, ties to the smaller pair; squared distances beyond its
/// square (with room for rounding) are passed over without a `hypot`.
#[derive(Debug, Clone, Copy)]
struct Best {
    best: Option<(f64, usize, usize)>,
    bound: f64,
}

impl Best {
    fn new() -> Self {
        Self {
            best: None,
            bound: f64::INFINITY,
        }
    }

    #[inline]
    fn consider(&mut self, poses: &[Pose<f64>], i: usize, j: usize) {
        let (Some(a), Some(b)) = (poses.get(i), poses.get(j)) else {
            return;
        };
        let (dx, dy) = (a.x - b.x, a.y - b.y);
        if dx * dx + dy * dy > self.bound {
            return;
        }
        let d = dx.hypot(dy);
        let pair = (i.min(j), i.max(j));
        if self
            .best
            .is_none_or(|(m, bi, bj)| d < m || (d == m && pair < (bi, bj)))
        {
            self.best = Some((d, pair.0, pair.1));
            self.bound = farther_squared(d);
        }
    }
}

/// The squared distance past which a pair is farther than `d` by `hypot` too: `hypot` and the
/// square root of the sum of squares differ by an ulp or two, so squares that exceed `d²` by
/// more than 1e-12 relative prove it.
#[inline]
fn farther_squared(d: f64) -> f64 {
    d * d * (1.0 + 1e-12)
}

/// Whether every pair of `poses` is provably farther apart than `d` by `hypot`, from squared
/// distances alone (the screen of [`Best`], with its room for rounding): then no pair of them
/// is as close as `d`. False where a pose is not finite. The summary's screen of a sample of a
/// few robots: a square a pair, where the pair itself costs a `hypot`.
#[inline]
pub fn all_farther(poses: &[Pose<f64>], d: f64) -> bool {
    let bound = farther_squared(d);
    poses.iter().enumerate().all(|(i, a)| {
        poses.iter().skip(i + 1).all(|b| {
            let (dx, dy) = (a.x - b.x, a.y - b.y);
            dx * dx + dy * dy > bound
        })
    })
}

fn distance(a: &Pose<f64>, b: &Pose<f64>) -> f64 {
    (a.x - b.x).hypot(a.y - b.y)
}

impl Closest {
    /// The closest two robots of `poses`: `(distance, i, j)` with `i < j`; `None` for fewer
    /// than two robots or a non-finite pose.
    #[inline]
    pub fn closest(&mut self, poses: &[Pose<f64>]) -> Option<(f64, usize, usize)> {
        let finite = |p: &Pose<f64>| p.x.is_finite() && p.y.is_finite();
        // The pair, every sample of a two-robot run: its one distance, without the loops.
        if let [a, b] = poses {
            return (finite(a) && finite(b)).then(|| (distance(a, b), 0, 1));
        }
        if poses.len() < 2 || !poses.iter().all(finite) {
            return None;
        }
        if poses.len() <= BRUTE_FORCE_MAX {
            let mut best: Option<(f64, usize, usize)> = None;
            for (i, a) in poses.iter().enumerate() {
                for (j, b) in poses.iter().enumerate().skip(i + 1) {
                    let d = distance(a, b);
                    if best.is_none_or(|(m, _, _)| d < m) {
                        best = Some((d, i, j));
                    }
                }
            }
            return best;
        }
        let (lo, hi) = poses.iter().fold(
            ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
            |(lo, hi), p| {
                (
                    [lo[0].min(p.x), lo[1].min(p.y)],
                    [hi[0].max(p.x), hi[1].max(p.y)],
                )
            },
        );
        let span = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        let diagonal = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
        let typical = diagonal / (poses.len() as f64).sqrt();
        let mut h = self.hint.unwrap_or(typical).max(1e-9);
        loop {
            // Every pair closer than h (less the cell coordinates' rounding, a few ulps of
            // span / h) shares a cell or touches one; if the closest pair seen is that close it
            // is the closest of all. Past the diagonal every pair is seen.
            let sure = h * (1.0 - 8.0 * f64::EPSILON * (span / h + 1.0));
            if let Some(best) = self.within(poses, h)
                && (best.0 < sure || h > diagonal)
            {
                // Cells a little wider than the closest pair: about one robot a cell in a
                // lattice, and the next sample's closest pair, which moves little, still fits.
                self.hint = Some((HINT_MARGIN * best.0).max(1e-9));
                return Some(best);
            }
            h *= 2.0;
        }
    }

    fn within(&mut self, poses: &[Pose<f64>], h: f64) -> Option<(f64, usize, usize)> {
        // The shared neighbour grid (crate::grid, also the safety filter's), over the
        // positions copied once into a reused buffer.
        self.points.clear();
        self.points.extend(poses.iter().map(|p| [p.x, p.y]));
        self.grid.build(&self.points, h);
        let grid = &self.grid;
        let mut best = Best::new();
        for (cx, cy) in grid.occupied() {
            let own = grid.members(cx, cy);
            for (k, &i) in own.iter().enumerate() {
                for &j in &own[k + 1..] {
                    best.consider(poses, i as usize, j as usize);
                }
            }
            for (dx, dy) in [(0, 1), (1, -1), (1, 0), (1, 1)] {
                let theirs = grid.members(cx + dx, cy + dy);
                for &i in own {
                    for &j in theirs {
                        best.consider(poses, i as usize, j as usize);
                    }
                }
            }
        }
        best.best
    }
}

/// A lower bound on a sample's closest pair from a reference sample whose closest pair is
/// known, so that a run's closest approach needs the search only in samples that could beat
/// it. The rigid motion (rotation and translation, the 2-D Procrustes fit) that best maps the
/// reference positions onto the sample's leaves each robot a residual `δᵢ`; distances are
/// kept by rigid motions, so every pair is at least the reference's closest distance less
/// `2 max |δᵢ|` apart. A formation moving as one body (the paper's point) has small
/// residuals, and most samples are decided by three passes over the robots instead of a grid.
#[derive(Debug, Clone, Default)]
pub struct MotionBound {
    /// The reference positions less their centroid, and the centroid.
    reference: Vec<[f64; 2]>,
    centroid: [f64; 2],
    /// The reference's closest distance, and the largest |position − centroid| in it.
    closest: f64,
    radius: f64,
}

impl MotionBound {
    /// `poses` become the reference; their closest pair is `closest` apart.
    pub fn reset(&mut self, poses: &[Pose<f64>], closest: f64) {
        self.centroid = centroid(poses);
        let [cx, cy] = self.centroid;
        self.reference.clear();
        self.reference
            .extend(poses.iter().map(|p| [p.x - cx, p.y - cy]));
        self.radius = self
            .reference
            .iter()
            .fold(0.0, |r, a| r.max(a[0].abs() + a[1].abs()));
        self.closest = closest;
    }

    /// A distance no pair of `poses` is closer than (−∞ without a reference of as many
    /// robots; NaN, which compares false, for non-finite poses).
    pub fn lower_bound(&self, poses: &[Pose<f64>]) -> f64 {
        if poses.len() != self.reference.len() || poses.is_empty() {
            return f64::NEG_INFINITY;
        }
        let [bx, by] = centroid(poses);
        let (mut dot, mut cross, mut radius) = (0.0, 0.0, 0.0_f64);
        for (a, p) in self.reference.iter().zip(poses) {
            let (x, y) = (p.x - bx, p.y - by);
            dot += a[0] * x + a[1] * y;
            cross += a[0] * y - a[1] * x;
            radius = radius.max(x.abs() + y.abs());
        }
        let r = dot.hypot(cross);
        let (cos, sin) = if r > 0.0 {
            (dot / r, cross / r)
        } else {
            (1.0, 0.0)
        };
        let worst = self
            .reference
            .iter()
            .zip(poses)
            .map(|(a, p)| {
                let (dx, dy) = (
                    p.x - bx - (cos * a[0] - sin * a[1]),
                    p.y - by - (sin * a[0] + cos * a[1]),
                );
                dx * dx + dy * dy
            })
            // The largest, NaN once any is NaN (f64::max would pass it over).
            .fold(0.0, |w, d| if d > w || d.is_nan() { d } else { w });
        // The residuals are computed to a few ulps of the coordinates' size; 1e-12 of it
        // (and 1e-12 m) covers that and the distances' own rounding many times over.
        let slack = 1e-12 * (1.0 + self.radius + radius);
        self.closest - 2.0 * worst.sqrt() - slack
    }
}

fn centroid(poses: &[Pose<f64>]) -> [f64; 2] {
    let n = poses.len().max(1) as f64;
    let [x, y] = poses
        .iter()
        .fold([0.0, 0.0], |s, p| [s[0] + p.x, s[1] + p.y]);
    [x / n, y / n]
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::{RngExt, SeedableRng};

    proptest! {
        /// Where the screen says every pair is farther than `d`, the closest pair is, by
        /// `hypot`; and it never says so of the closest distance itself, or of one an ulp or a
        /// rounding above it. `d` is the closest distance moved by up to 1e-9 relative.
        #[test]
        fn the_screen_never_passes_over_a_pair_as_close(
            xy in proptest::collection::vec((-5.0_f64..5.0, -5.0_f64..5.0), 2..5),
            shift in -1e-9_f64..1e-9,
        ) {
            let poses: Vec<_> = xy.iter().map(|&(x, y)| Pose::new(x, y, 0.0)).collect();
            let (closest, _, _) = Closest::default().closest(&poses).unwrap();
            let d = closest * (1.0 + shift);
            if all_farther(&poses, d) {
                prop_assert!(closest > d, "{closest} against {d}");
            }
            let up = [f64::from_bits(closest.to_bits() + 1), closest * (1.0 + 1e-13)];
            for at_or_above in [closest, up[0], up[1]] {
                prop_assert!(!all_farther(&poses, at_or_above));
            }
        }
    }

    #[test]
    fn the_screen_refuses_a_pose_that_is_not_finite() {
        let poses = [Pose::new(0.0, 0.0, 0.0), Pose::new(f64::NAN, 1.0, 0.0)];
        assert!(!all_farther(&poses, 0.5));
        let far = [Pose::new(0.0, 0.0, 0.0), Pose::new(3.0, 4.0, 0.0)];
        assert!(all_farther(&far, 4.9) && !all_farther(&far, 5.0));
    }

    #[test]
    fn the_grid_finds_the_brute_force_answer() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut grid = Closest::default();
        for n in [65, 200, 1000] {
            for _ in 0..5 {
                let poses: Vec<Pose<f64>> = (0..n)
                    .map(|_| Pose::new(rng.random::<f64>() * 10.0, rng.random::<f64>() * 3.0, 0.0))
                    .collect();
                let mut brute = f64::INFINITY;
                for i in 0..n {
                    for j in i + 1..n {
                        brute = brute.min(distance(&poses[i], &poses[j]));
                    }
                }
                let (d, i, j) = grid.closest(&poses).unwrap();
                assert_eq!(d, brute, "n = {n}");
                assert_eq!(d, distance(&poses[i], &poses[j]));
            }
        }
        // A lattice: many equal distances, the hint from a sparser cloud.
        let lattice: Vec<Pose<f64>> = (0..400)
            .map(|k| Pose::new(f64::from(k % 20) * 0.3, f64::from(k / 20) * 0.3, 0.0))
            .collect();
        let (d, _, _) = grid.closest(&lattice).unwrap();
        assert!((d - 0.3).abs() < 1e-12, "{d}");
        assert_eq!(grid.closest(&lattice[..1]), None);
        // Two robots: their distance, or none where a position is not finite.
        let (a, b) = (Pose::new(0.3, -0.2, 1.0), Pose::new(-0.1, 0.25, 0.0));
        assert_eq!(grid.closest(&[a, b]), Some((0.4_f64.hypot(-0.45), 0, 1)));
        for bad in [f64::NAN, f64::INFINITY] {
            assert_eq!(grid.closest(&[a, Pose::new(0.0, bad, 0.0)]), None);
            assert_eq!(grid.closest(&[Pose::new(bad, 0.0, 0.0), b]), None);
        }
    }

    /// Every pair by `hypot`, ties to the smaller pair: what the grid must answer exactly.
    fn brute_force(poses: &[Pose<f64>]) -> (f64, usize, usize) {
        let mut best = (f64::INFINITY, 0, 0);
        for i in 0..poses.len() {
            for j in i + 1..poses.len() {
                let d = distance(&poses[i], &poses[j]);
                if d < best.0 {
                    best = (d, i, j);
                }
            }
        }
        best
    }

    #[test]
    fn the_motion_bound_is_below_every_pair_and_tight_for_a_rigid_motion() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let reference: Vec<Pose<f64>> = (0..200)
            .map(|k| Pose::new(f64::from(k % 20) * 0.4, f64::from(k / 20) * 0.4, 0.0))
            .collect();
        let (closest, _, _) = brute_force(&reference);
        let mut bound = MotionBound::default();
        assert_eq!(bound.lower_bound(&reference), f64::NEG_INFINITY);
        bound.reset(&reference, closest);
        for step in 0..200 {
            // A rigid motion (turn, shift) and, for most, each robot off it by up to `jitter`.
            let (turn, shift) = (
                rng.random::<f64>() * 6.0,
                [rng.random::<f64>() * 50.0, -30.0],
            );
            let jitter = if step % 4 == 0 {
                0.0
            } else {
                rng.random::<f64>() * 0.05
            };
            let (sin, cos) = turn.sin_cos();
            let moved: Vec<Pose<f64>> = reference
                .iter()
                .map(|p| {
                    let (ex, ey) = (rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5);
                    Pose::new(
                        cos * p.x - sin * p.y + shift[0] + jitter * ex,
                        sin * p.x + cos * p.y + shift[1] + jitter * ey,
                        0.0,
                    )
                })
                .collect();
            let (actual, _, _) = brute_force(&moved);
            let lower = bound.lower_bound(&moved);
            assert!(lower <= actual, "step {step}: {lower} > {actual}");
            if jitter == 0.0 {
                assert!(
                    closest - lower < 1e-9,
                    "step {step}: a rigid motion, {lower} vs {closest}"
                );
            }
        }
        let mut far = reference.clone();
        far[3].x = f64::NAN;
        assert!(bound.lower_bound(&far).is_nan());
        assert_eq!(bound.lower_bound(&reference[..10]), f64::NEG_INFINITY);
    }

    #[test]
    fn both_grids_give_the_brute_force_pair_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        for n in [65, 300, 2000] {
            // Dense (the counting grid), and dense with a far outlier, which spreads the
            // robots over far more cells than robots (the sorted list).
            for outlier in [false, true] {
                let mut grid = Closest::default();
                for _ in 0..4 {
                    let mut poses: Vec<Pose<f64>> = (0..n)
                        .map(|_| {
                            Pose::new(rng.random::<f64>() * 8.0, rng.random::<f64>() * 8.0, 0.0)
                        })
                        .collect();
                    if outlier {
                        poses[n / 2] = Pose::new(1e6, -1e6, 0.0);
                    }
                    assert_eq!(
                        grid.closest(&poses),
                        Some(brute_force(&poses)),
                        "n = {n}, outlier {outlier}"
                    );
                }
            }
        }
        // A lattice, where many pairs tie: the smallest pair wins, as pair by pair.
        let lattice: Vec<Pose<f64>> = (0..900)
            .map(|k| Pose::new(f64::from(k % 30) * 0.4, f64::from(k / 30) * 0.4, 0.0))
            .collect();
        assert_eq!(
            Closest::default().closest(&lattice),
            Some(brute_force(&lattice))
        );
    }
}
