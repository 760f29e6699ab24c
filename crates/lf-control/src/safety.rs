//! The safety filter over every robot at once: the decentralized problem of
//! [`lf_core::safety`] solved robot by robot, or the centralized one through Clarabel.
//!
//! Centralized: minimize `Σ |v_i − v̂_i|²` over all planar world velocities subject to
//! `2 (p_i − p_j)ᵀ (v_i − v_j) ≥ −γ h_ij` for every pair within sensing (a pair already closer
//! than the separation, `h < 0`, with its bound capped at 0, as the decentralized filter caps
//! it, so that `v = 0` stays feasible). When the nominal velocities satisfy every pair's
//! constraint they are returned unchanged, bit for bit; otherwise Clarabel (an interior-point
//! solver, to 1e-9 here) solves the QP: `x` the `2N` velocities, `P = 2I`, `q = −2 v̂`, a row
//! `[−aᵀ at i, aᵀ at j] x ≤ −b` a pair in its nonnegative cone.

use crate::error::ScenarioError;
use crate::grid::Grid;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use lf_core::RobotError;
use lf_core::safety::{Barrier, HalfPlane, filter};

/// Which of the two problems the filter solves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Each robot alone, half of each pair's responsibility (`lf_core::safety`).
    #[default]
    Decentralized,
    /// All robots in one QP (Clarabel).
    Centralized,
}

impl Mode {
    /// `"decentralized"` or `"centralized"`.
    pub fn parse(name: &str) -> Option<Mode> {
        match name {
            "decentralized" => Some(Mode::Decentralized),
            "centralized" => Some(Mode::Centralized),
            _ => None,
        }
    }
}

/// The filtered velocities of every robot, and how many robots' changed.
#[derive(Debug, Clone, PartialEq)]
pub struct Filtered {
    /// Planar world velocities, one a robot.
    pub velocities: Vec<[f64; 2]>,
    /// Robots whose velocity the filter changed.
    pub changed: usize,
}

fn input_error(e: impl std::fmt::Display) -> ScenarioError {
    ScenarioError::Input(e.to_string())
}

/// Filters `nominal` (planar world velocities, one a robot at `positions`) with `barrier`.
pub fn filter_all(
    barrier: &Barrier<f64>,
    mode: Mode,
    positions: &[[f64; 2]],
    nominal: &[[f64; 2]],
) -> Result<Filtered, ScenarioError> {
    if positions.len() != nominal.len() {
        return Err(ScenarioError::Input(format!(
            "{} positions and {} velocities: one of each a robot",
            positions.len(),
            nominal.len()
        )));
    }
    if let Some(i) = nominal
        .iter()
        .position(|v| !(v[0].is_finite() && v[1].is_finite()))
    {
        return Err(ScenarioError::Input(format!(
            "velocity of robot {i} is not finite"
        )));
    }
    match mode {
        Mode::Decentralized => decentralized(barrier, positions, nominal),
        Mode::Centralized => centralized(barrier, positions, nominal),
    }
}

/// Formations of more robots than this, with a finite sensing radius, find each robot's
/// neighbours through a [`Grid`] of cells as wide as the radius; smaller ones or unlimited
/// sensing compare every robot with every other.
pub const GRID_MIN_ROBOTS: usize = 32;

/// Which robots can constrain which in a sample.
#[derive(Debug, Clone, Default)]
pub struct Neighbours {
    grid: Grid,
    gridded: bool,
    robots: usize,
    /// With the grid: every robot's neighbours within sensing, `list[starts[i]..starts[i + 1]]`
    /// (each pair found once, from a cell and the four cells after it, then listed both ways).
    starts: Vec<u32>,
    list: Vec<u32>,
    found: Vec<(u32, u32)>,
}

impl Neighbours {
    /// Ready for the sample of robots at `positions`; refuses a non-finite position (by
    /// robot index).
    pub fn update(
        &mut self,
        barrier: &Barrier<f64>,
        positions: &[[f64; 2]],
    ) -> Result<(), RobotError> {
        if let Some(robot) = positions
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(RobotError {
                robot,
                error: lf_core::Error::NonFinite("robot position"),
            });
        }
        self.robots = positions.len();
        self.gridded = barrier.sensing().is_finite() && positions.len() > GRID_MIN_ROBOTS;
        if self.gridded {
            let r2 = barrier.sensing() * barrier.sensing();
            self.grid.build(positions, barrier.sensing());
            self.found.clear();
            let (grid, found) = (&self.grid, &mut self.found);
            let mut near = |i: u32, j: u32| {
                let (p, q) = (positions[i as usize], positions[j as usize]);
                let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
                if dx * dx + dy * dy <= r2 {
                    found.push((i, j));
                }
            };
            for (cx, cy) in grid.occupied() {
                let own = grid.members(cx, cy);
                for (k, &i) in own.iter().enumerate() {
                    for &j in &own[k + 1..] {
                        near(i, j);
                    }
                }
                for (dx, dy) in [(0, 1), (1, -1), (1, 0), (1, 1)] {
                    for &j in grid.members(cx + dx, cy + dy) {
                        for &i in own {
                            near(i, j);
                        }
                    }
                }
            }
            // Counting sort of both directions into each robot's list.
            self.starts.clear();
            self.starts.resize(positions.len() + 1, 0);
            for &(i, j) in &self.found {
                self.starts[i as usize + 1] += 1;
                self.starts[j as usize + 1] += 1;
            }
            for k in 1..self.starts.len() {
                self.starts[k] += self.starts[k - 1];
            }
            self.list.clear();
            self.list.resize(2 * self.found.len(), 0);
            for &(i, j) in &self.found {
                for (a, b) in [(i, j), (j, i)] {
                    let slot = &mut self.starts[a as usize];
                    self.list[*slot as usize] = b;
                    *slot += 1;
                }
            }
            for k in (1..self.starts.len()).rev() {
                self.starts[k] = self.starts[k - 1];
            }
            self.starts[0] = 0;
        }
        Ok(())
    }

    /// Calls `each` with every robot other than `i` that may be within sensing of it: with the
    /// grid exactly those within sensing; otherwise every other robot in index order (the
    /// barrier passes over those beyond).
    pub fn candidates<E>(
        &self,
        i: usize,
        mut each: impl FnMut(usize) -> Result<(), E>,
    ) -> Result<(), E> {
        if self.gridded {
            let (a, b) = match (self.starts.get(i), self.starts.get(i + 1)) {
                (Some(&a), Some(&b)) => (a as usize, b as usize),
                _ => return Ok(()),
            };
            for &j in self.list.get(a..b).unwrap_or_default() {
                each(j as usize)?;
            }
            return Ok(());
        }
        for j in (0..self.robots).filter(|&j| j != i) {
            each(j)?;
        }
        Ok(())
    }

    /// Robot `i`'s half-planes into `planes`, the neighbour each came from into `from`;
    /// returns how many (both buffers hold one less than the robots).
    pub fn planes(
        &self,
        barrier: &Barrier<f64>,
        positions: &[[f64; 2]],
        i: usize,
        planes: &mut [HalfPlane<f64>],
        from: &mut [u32],
    ) -> Result<usize, lf_core::Error> {
        let own = positions.get(i).copied().unwrap_or_default();
        let mut k = 0;
        self.candidates(i, |j| {
            let q = positions.get(j).copied().unwrap_or_default();
            if let Some(c) = barrier.plane(own, q)? {
                let (Some(slot), Some(who)) = (planes.get_mut(k), from.get_mut(k)) else {
                    return Err(lf_core::Error::Invalid(
                        "more neighbours within sensing than the buffer holds",
                    ));
                };
                (*slot, *who) = (c, j as u32);
                k += 1;
            }
            Ok(())
        })?;
        Ok(k)
    }
}

/// The neighbours of a sample, a non-finite position refused by robot index.
fn neighbours(barrier: &Barrier<f64>, positions: &[[f64; 2]]) -> Result<Neighbours, ScenarioError> {
    let mut near = Neighbours::default();
    near.update(barrier, positions).map_err(|e| {
        ScenarioError::Input(format!("position of robot {} is not finite", e.robot))
    })?;
    Ok(near)
}

fn decentralized(
    barrier: &Barrier<f64>,
    positions: &[[f64; 2]],
    nominal: &[[f64; 2]],
) -> Result<Filtered, ScenarioError> {
    let near = neighbours(barrier, positions)?;
    let mut planes = vec![HalfPlane::default(); positions.len().saturating_sub(1)];
    let mut from = vec![0; planes.len()];
    let mut out = Vec::with_capacity(positions.len());
    let mut changed = 0;
    for (i, v) in nominal.iter().enumerate() {
        let k = near
            .planes(barrier, positions, i, &mut planes, &mut from)
            .map_err(input_error)?;
        let f = filter(*v, planes.get(..k).unwrap_or_default());
        changed += usize::from(f.active > 0);
        out.push(f.velocity);
    }
    Ok(Filtered {
        velocities: out,
        changed,
    })
}

/// A pair's constraint `(i, j, a, b)`: `a · (v_i − v_j) ≥ b`.
pub type Pair = (usize, usize, [f64; 2], f64);

/// Each pair `i < j` within sensing, with its constraint, into `out` (cleared first).
pub fn pairs(
    barrier: &Barrier<f64>,
    near: &Neighbours,
    positions: &[[f64; 2]],
    out: &mut Vec<Pair>,
) {
    out.clear();
    for (i, p) in positions.iter().enumerate() {
        let _ = near.candidates(i, |j| {
            if j > i
                && let Some(q) = positions.get(j)
            {
                let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
                if dx * dx + dy * dy <= barrier.sensing() * barrier.sensing() {
                    let h = barrier.h(*p, *q);
                    out.push((i, j, [2.0 * dx, 2.0 * dy], -barrier.rate() * h.max(0.0)));
                }
            }
            Ok::<(), ()>(())
        });
    }
}

/// Whether pair `(i, j, a, b)` is active at the velocities `v`: its slack within `1e-6` of
/// its terms' size (the interior-point answer meets an active constraint to about that).
pub fn is_active(pair: &Pair, v: &[[f64; 2]]) -> bool {
    let &(i, j, a, b) = pair;
    let (Some(vi), Some(vj)) = (v.get(i), v.get(j)) else {
        return false;
    };
    let d = [vi[0] - vj[0], vi[1] - vj[1]];
    let lhs = a[0] * d[0] + a[1] * d[1];
    let scale = 1.0 + b.abs() + (a[0] * d[0]).abs() + (a[1] * d[1]).abs();
    (lhs - b).abs() <= 1e-6 * scale
}

fn centralized(
    barrier: &Barrier<f64>,
    positions: &[[f64; 2]],
    nominal: &[[f64; 2]],
) -> Result<Filtered, ScenarioError> {
    let near = neighbours(barrier, positions)?;
    let mut rows = Vec::new();
    pairs(barrier, &near, positions, &mut rows);
    centralized_qp(&rows, nominal)
}

/// The centralized QP over the pairs `rows` ([`pairs`]) for the nominal velocities, one a
/// robot: `nominal` itself when it meets every row, else Clarabel's answer.
pub fn centralized_qp(rows: &[Pair], nominal: &[[f64; 2]]) -> Result<Filtered, ScenarioError> {
    let holds = |v: &[[f64; 2]]| {
        rows.iter().all(|&(i, j, a, b)| match (v.get(i), v.get(j)) {
            (Some(vi), Some(vj)) => a[0] * (vi[0] - vj[0]) + a[1] * (vi[1] - vj[1]) >= b,
            _ => true,
        })
    };
    if holds(nominal) {
        return Ok(Filtered {
            velocities: nominal.to_vec(),
            changed: 0,
        });
    }
    let n = 2 * nominal.len();
    let p = {
        let mut p = CscMatrix::<f64>::identity(n);
        p.nzval.iter_mut().for_each(|x| *x = 2.0);
        p
    };
    let q: Vec<f64> = nominal
        .iter()
        .flat_map(|v| [-2.0 * v[0], -2.0 * v[1]])
        .collect();
    let (mut ri, mut ci, mut vals, mut rhs) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (r, &(i, j, a, b)) in rows.iter().enumerate() {
        for (col, value) in [
            (2 * i, -a[0]),
            (2 * i + 1, -a[1]),
            (2 * j, a[0]),
            (2 * j + 1, a[1]),
        ] {
            ri.push(r);
            ci.push(col);
            vals.push(value);
        }
        rhs.push(-b);
    }
    let a = CscMatrix::new_from_triplets(rows.len(), n, ri, ci, vals);
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .map_err(|e| ScenarioError::Input(format!("the centralized filter's settings: {e:?}")))?;
    let cones = [NonnegativeConeT(rows.len())];
    let mut solver = DefaultSolver::new(&p, &q, &a, &rhs, &cones, settings)
        .map_err(|e| ScenarioError::Input(format!("the centralized filter's problem: {e:?}")))?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        other => {
            return Err(ScenarioError::Input(format!(
                "the centralized filter's QP was not solved ({other:?})"
            )));
        }
    }
    let x = &solver.solution.x;
    let velocities: Vec<[f64; 2]> = (0..nominal.len())
        .map(|i| {
            [
                x.get(2 * i).copied().unwrap_or(0.0),
                x.get(2 * i + 1).copied().unwrap_or(0.0),
            ]
        })
        .collect();
    let changed = velocities
        .iter()
        .zip(nominal)
        .filter(|(v, w)| (v[0] - w[0]).abs() + (v[1] - w[1]).abs() > 1e-9)
        .count();
    Ok(Filtered {
        velocities,
        changed,
    })
}
