//! A uniform grid of square cells over planar points, rebuilt each sample into reused buffers,
//! so that a point meets only the points of its own and the eight cells around it: the safety
//! filter's neighbours within sensing, and the closest-pair search's candidates. Cells are
//! numbered from the points' lower corner; when the points spread over far more cells than
//! there are points, the occupied cells are kept as a sorted list instead of a dense array
//! (O(N log N) rather than memory for every empty cell). Hand-written because the spatial
//! index crates answer one query at a time into fresh allocations, while a sample here asks
//! every point's neighbours and must allocate nothing once warm.

/// A dense array may have this many cells a point (plus a few) before the sorted list is used.
const CELLS_PER_POINT: usize = 4;

/// The grid's cells and which points each holds.
#[derive(Debug, Clone, Default)]
pub struct Grid {
    lo: [f64; 2],
    inv: f64,
    /// Columns and rows of the dense array (or the extent of the sorted one).
    w: i64,
    rows: i64,
    dense: bool,
    /// Dense: each point's cell; the cells' starts (one more than cells); points by cell.
    cell_of: Vec<u32>,
    starts: Vec<u32>,
    by_cell: Vec<u32>,
    /// Sorted: `(column, row)` of each point in cell order, alongside `by_cell`.
    keys: Vec<(i64, i64, u32)>,
}

impl Grid {
    /// Buckets `points` into cells of side `h` (m, > 0; cells of `1e-9` m at the least).
    /// Non-finite points are the caller's to refuse: they land in cell 0.
    pub fn build(&mut self, points: &[[f64; 2]], h: f64) {
        let lo = points.iter().fold([f64::INFINITY; 2], |lo, p| {
            [lo[0].min(p[0]), lo[1].min(p[1])]
        });
        self.lo = if points.is_empty() { [0.0; 2] } else { lo };
        self.inv = 1.0 / h.max(1e-9);
        let mut top = (0, 0);
        for p in points {
            let (cx, cy) = self.cell(*p);
            top = (top.0.max(cx), top.1.max(cy));
        }
        (self.w, self.rows) = (top.0 + 1, top.1 + 1);
        let cells = self
            .w
            .checked_mul(self.rows)
            .and_then(|c| usize::try_from(c).ok())
            .filter(|&c| c <= CELLS_PER_POINT * points.len() + 64);
        self.by_cell.clear();
        self.keys.clear();
        match cells {
            Some(cells) => {
                self.dense = true;
                self.counting_sort(points, cells);
            }
            None => {
                self.dense = false;
                let mut keys = std::mem::take(&mut self.keys);
                keys.extend(points.iter().enumerate().map(|(i, p)| {
                    let (cx, cy) = self.cell(*p);
                    (cx, cy, i as u32)
                }));
                self.keys = keys;
                self.keys.sort_unstable();
                self.by_cell.extend(self.keys.iter().map(|k| k.2));
            }
        }
    }

    /// The cell of `p`: measured from the lower corner every coordinate is ≥ 0, so truncation
    /// is the floor (a call to `floor` a point otherwise, on x86-64's baseline without SSE4.1).
    pub fn cell(&self, p: [f64; 2]) -> (i64, i64) {
        (
            ((p[0] - self.lo[0]) * self.inv) as i64,
            ((p[1] - self.lo[1]) * self.inv) as i64,
        )
    }

    /// Columns and rows the points span.
    pub fn extent(&self) -> (i64, i64) {
        (self.w, self.rows)
    }

    fn counting_sort(&mut self, points: &[[f64; 2]], cells: usize) {
        let rows = self.rows;
        self.cell_of.clear();
        self.starts.clear();
        self.starts.resize(cells + 1, 0);
        for p in points {
            let (cx, cy) = self.cell(*p);
            // Column-major (x, then y).
            let c = (cx * rows + cy) as usize;
            self.cell_of.push(c as u32);
            if let Some(s) = self.starts.get_mut(c + 1) {
                *s += 1;
            }
        }
        for c in 1..self.starts.len() {
            self.starts[c] += self.starts[c - 1];
        }
        self.by_cell.resize(points.len(), 0);
        // Fill from each cell's start, then restore the starts.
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

    /// The points of cell `(cx, cy)`, in index order (empty outside the grid).
    pub fn members(&self, cx: i64, cy: i64) -> &[u32] {
        if cx < 0 || cy < 0 || cx >= self.w || cy >= self.rows {
            return &[];
        }
        if self.dense {
            let c = (cx * self.rows + cy) as usize;
            let (a, b) = (self.starts[c] as usize, self.starts[c + 1] as usize);
            return self.by_cell.get(a..b).unwrap_or_default();
        }
        let a = self.keys.partition_point(|k| (k.0, k.1) < (cx, cy));
        let b = self.keys.partition_point(|k| (k.0, k.1) <= (cx, cy));
        self.by_cell.get(a..b).unwrap_or_default()
    }

    /// The occupied cells, each once, in column-major order.
    pub fn occupied(&self) -> impl Iterator<Item = (i64, i64)> + '_ {
        let dense = (0..self.w)
            .flat_map(move |cx| (0..self.rows).map(move |cy| (cx, cy)))
            .filter(move |&(cx, cy)| self.dense && !self.members(cx, cy).is_empty());
        let sorted = self
            .keys
            .iter()
            .enumerate()
            .filter(move |(k, key)| {
                !self.dense
                    && (*k == 0 || (self.keys[k - 1].0, self.keys[k - 1].1) != (key.0, key.1))
            })
            .map(|(_, key)| (key.0, key.1));
        dense.chain(sorted)
    }

    /// Every point of the nine cells around `p`'s (its own included): each point within `h`
    /// of `p` among them, and some farther.
    pub fn around(&self, p: [f64; 2]) -> impl Iterator<Item = usize> + '_ {
        let (cx, cy) = self.cell(p);
        (-1..=1).flat_map(move |dx| {
            (-1..=1).flat_map(move |dy| self.members(cx + dx, cy + dy).iter().map(|&j| j as usize))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every pair within `h` is found around each point, in both layouts.
    #[test]
    fn around_finds_every_point_within_a_cell_in_both_layouts() {
        let mut seed: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut rand = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        // Dense: 300 points in 3 m; sorted: 30 clusters of ten in 1 m each, spread over 1 km,
        // with cells of 0.5 m.
        for (spread, dense) in [(3.0, true), (1000.0, false)] {
            let mut points: Vec<[f64; 2]> = Vec::new();
            for _ in 0..30 {
                let (cx, cy) = (spread * rand() - 7.0, spread * rand() + 2.0);
                let r = spread.min(1.0);
                points.extend((0..10).map(|_| [cx + r * rand(), cy + r * rand()]));
            }
            let h = 0.5;
            let mut g = Grid::default();
            g.build(&points, h);
            assert_eq!(g.dense, dense);
            let mut seen = 0;
            for (i, p) in points.iter().enumerate() {
                let near: Vec<usize> = g.around(*p).collect();
                assert!(near.contains(&i));
                for (j, q) in points.iter().enumerate() {
                    if (p[0] - q[0]).hypot(p[1] - q[1]) <= h {
                        assert!(near.contains(&j), "{i} misses {j}");
                        seen += 1;
                    }
                }
            }
            assert!(seen > 300, "vacuous: {seen}");
            let members: usize = g.occupied().map(|(x, y)| g.members(x, y).len()).sum();
            assert_eq!(members, points.len());
        }
    }
}
