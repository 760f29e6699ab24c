//! The closest pair of robots in a sample, for the summary's collision check (Robotarium
//! counts the same). Brute force for small formations; for large ones a uniform grid whose
//! cell size is the previous sample's minimum, filled by a counting sort, so each robot meets
//! only its neighbours: expected O(N) a sample instead of O(N²) (a sorted list of cells, O(N
//! log N), where the robots spread over far more cells than there are robots). Squared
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
    cells: Vec<(i64, i64, usize)>,
    /// The counting sort's buffers: each robot's cell, the cells' starts, robots by cell.
    cell_of: Vec<u32>,
    starts: Vec<u32>,
    by_cell: Vec<u32>,
    hint: Option<f64>,
}

/// A grid of cells may have this many cells a robot before the sorted list is used instead.
const CELLS_PER_ROBOT: usize = 4;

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
            // hypot and the square root of the sum of squares differ by an ulp or two: a pair
            // whose squares exceed d² by more than 1e-12 relative is farther by hypot too.
            self.bound = d * d * (1.0 + 1e-12);
        }
    }
}

fn distance(a: &Pose<f64>, b: &Pose<f64>) -> f64 {
    (a.x - b.x).hypot(a.y - b.y)
}

impl Closest {
    /// The closest two robots of `poses`: `(distance, i, j)` with `i < j`; `None` for fewer
    /// than two robots or a non-finite pose.
    pub fn closest(&mut self, poses: &[Pose<f64>]) -> Option<(f64, usize, usize)> {
        if poses.len() < 2 || poses.iter().any(|p| !(p.x.is_finite() && p.y.is_finite())) {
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
        let diagonal = (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
        let typical = diagonal / (poses.len() as f64).sqrt();
        let mut h = self.hint.unwrap_or(typical).max(1e-9);
        loop {
            // Every pair closer than h shares a cell or touches one; if the closest pair seen
            // is closer than h it is the closest of all. Past the diagonal every pair is seen.
            if let Some(best) = self.within(poses, h)
                && (best.0 < h || h > diagonal)
            {
                self.hint = Some((1.5 * best.0).max(1e-9));
                return Some(best);
            }
            h *= 2.0;
        }
    }

    fn within(&mut self, poses: &[Pose<f64>], h: f64) -> Option<(f64, usize, usize)> {
        let cell = |p: &Pose<f64>| ((p.x / h).floor() as i64, (p.y / h).floor() as i64);
        let (mut lo, mut hi) = ((i64::MAX, i64::MAX), (i64::MIN, i64::MIN));
        for p in poses {
            let (cx, cy) = cell(p);
            lo = (lo.0.min(cx), lo.1.min(cy));
            hi = (hi.0.max(cx), hi.1.max(cy));
        }
        let (w, rows) = (hi.0 - lo.0 + 1, hi.1 - lo.1 + 1);
        let count = w.checked_mul(rows).and_then(|c| usize::try_from(c).ok());
        match count {
            Some(c) if c <= CELLS_PER_ROBOT * poses.len() + 64 => {
                self.counting_grid(poses, cell, lo, w, rows, c)
            }
            _ => self.sorted_cells(poses, h),
        }
    }

    /// The grid as `w` × `rows` cells from `lo`, robots placed by a counting sort.
    fn counting_grid(
        &mut self,
        poses: &[Pose<f64>],
        cell: impl Fn(&Pose<f64>) -> (i64, i64),
        lo: (i64, i64),
        w: i64,
        rows: i64,
        cells: usize,
    ) -> Option<(f64, usize, usize)> {
        // Column-major (x, then y) as the sorted list was, so neighbours are the same cells.
        let index = |cx: i64, cy: i64| ((cx - lo.0) * rows + (cy - lo.1)) as usize;
        self.cell_of.clear();
        self.starts.clear();
        self.starts.resize(cells + 1, 0);
        for p in poses {
            let (cx, cy) = cell(p);
            let c = index(cx, cy);
            self.cell_of.push(c as u32);
            if let Some(s) = self.starts.get_mut(c + 1) {
                *s += 1;
            }
        }
        for c in 1..self.starts.len() {
            self.starts[c] += self.starts[c - 1];
        }
        self.by_cell.clear();
        self.by_cell.resize(poses.len(), 0);
        {
            // Fill from each cell's start; `starts` is restored below.
            for (i, &c) in self.cell_of.iter().enumerate() {
                let slot = &mut self.starts[c as usize];
                self.by_cell[*slot as usize] = i as u32;
                *slot += 1;
            }
            for c in (1..self.starts.len()).rev() {
                self.starts[c] = self.starts[c - 1];
            }
            self.starts[0] = 0;
        }
        let members = |c: usize| {
            let (a, b) = (self.starts[c] as usize, self.starts[c + 1] as usize);
            &self.by_cell[a..b]
        };
        let mut best = Best::new();
        for cx in lo.0..lo.0 + w {
            for cy in lo.1..lo.1 + rows {
                let own = members(index(cx, cy));
                for (k, &i) in own.iter().enumerate() {
                    for &j in &own[k + 1..] {
                        best.consider(poses, i as usize, j as usize);
                    }
                }
                for (dx, dy) in [(0, 1), (1, -1), (1, 0), (1, 1)] {
                    let (nx, ny) = (cx + dx, cy + dy);
                    if nx >= lo.0 + w || ny < lo.1 || ny >= lo.1 + rows {
                        continue;
                    }
                    let theirs = members(index(nx, ny));
                    for &i in own {
                        for &j in theirs {
                            best.consider(poses, i as usize, j as usize);
                        }
                    }
                }
            }
        }
        best.best
    }

    /// The grid as a sorted list of occupied cells, for robots spread over many cells.
    fn sorted_cells(&mut self, poses: &[Pose<f64>], h: f64) -> Option<(f64, usize, usize)> {
        self.cells.clear();
        self.cells.extend(
            poses
                .iter()
                .enumerate()
                .map(|(i, p)| ((p.x / h).floor() as i64, (p.y / h).floor() as i64, i)),
        );
        self.cells.sort_unstable();
        let cells = &self.cells;
        let range = |cx: i64, cy: i64| {
            let a = cells.partition_point(|c| (c.0, c.1) < (cx, cy));
            let b = cells.partition_point(|c| (c.0, c.1) <= (cx, cy));
            cells.get(a..b).unwrap_or_default()
        };
        let mut best = Best::new();
        for (k, &(cx, cy, i)) in cells.iter().enumerate() {
            // The rest of its own cell, then the four neighbours "after" it.
            for &(ox, oy, j) in cells.get(k + 1..).unwrap_or_default() {
                if (ox, oy) != (cx, cy) {
                    break;
                }
                best.consider(poses, i, j);
            }
            for (dx, dy) in [(0, 1), (1, -1), (1, 0), (1, 1)] {
                for &(_, _, j) in range(cx + dx, cy + dy) {
                    best.consider(poses, i, j);
                }
            }
        }
        best.best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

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
