//! Sweeps: many runs of many scenarios, in parallel, keeping the summary of each and only the
//! arrays asked for, so that memory is proportional to what is kept. The metric columns here
//! are the one definition the CLI's `lf sweep` CSV and Python's `lf.sweep` DataFrame share.

use crate::metrics::{Summarizer, Summary};
use crate::scenario::Scenario;
use crate::sim::{Simulator, targets};
use lf_control::Sample;
use lf_core::TrajectorySample;
use rayon::prelude::*;
use std::sync::OnceLock;

/// An array a sweep may keep per run, named as in Python's runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Array {
    /// `t_k`, s: (samples,).
    Time,
    /// True poses: (samples, N, 3).
    Poses,
    /// Measured poses: (samples, N, 3).
    Measured,
    /// Commands held over the sample: (samples, N, 3).
    Twists,
    /// Wheel speeds: (samples, N, 4).
    Wheels,
    /// Each edge's measured `e`, the law's: (samples, N − 1, 3).
    Errors,
    /// Each edge's true `e` (`metrics::true_error`): (samples, N − 1, 3).
    ErrorsTrue,
    /// Each edge's `η`: (samples, N − 1, 3).
    Eta,
    /// Each edge's `η*`: (samples, N − 1, 3).
    EtaRef,
}

impl Array {
    /// Every array, with its name.
    pub const ALL: [(&'static str, Array); 9] = [
        ("t", Array::Time),
        ("poses", Array::Poses),
        ("measured", Array::Measured),
        ("twists", Array::Twists),
        ("wheels", Array::Wheels),
        ("errors", Array::Errors),
        ("errors_true", Array::ErrorsTrue),
        ("eta", Array::Eta),
        ("eta_ref", Array::EtaRef),
    ];

    /// The array of this name.
    pub fn named(name: &str) -> Option<Array> {
        Self::ALL.iter().find(|(n, _)| *n == name).map(|(_, a)| *a)
    }

    /// Its name.
    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(_, a)| *a == self)
            .map_or("?", |(n, _)| n)
    }

    /// Values a sample adds: per sample, per robot (or edge), per component.
    pub fn shape(self, robots: usize) -> (usize, usize) {
        match self {
            Array::Time => (1, 1),
            Array::Poses | Array::Measured | Array::Twists => (robots, 3),
            Array::Wheels => (robots, 4),
            Array::Errors | Array::ErrorsTrue | Array::Eta | Array::EtaRef => {
                (robots.saturating_sub(1), 3)
            }
        }
    }

    /// Appends this array's values of `f`, whose true errors (one an edge) are `truths`.
    fn push(self, truths: &[lf_core::Relative<f64>], f: &Sample<'_>, out: &mut Vec<f64>) {
        match self {
            Array::ErrorsTrue => truths.iter().for_each(|e| out.extend(e.to_array())),
            Array::Time => out.push(f.t),
            Array::Poses => f.truth.iter().for_each(|p| out.extend(p.to_array())),
            Array::Measured => f.measured.iter().for_each(|p| out.extend(p.to_array())),
            Array::Twists => f
                .commands
                .iter()
                .for_each(|u| out.extend(u.twist.to_array())),
            Array::Wheels => f.commands.iter().for_each(|u| out.extend(u.wheels)),
            Array::Errors => f.edges.iter().for_each(|e| out.extend(e.error.to_array())),
            Array::Eta => f
                .edges
                .iter()
                .for_each(|e| out.extend(e.relative.to_array())),
            Array::EtaRef => f
                .edges
                .iter()
                .for_each(|e| out.extend(e.reference.eta.to_array())),
        }
    }
}

/// One run of a sweep: its summary and the arrays it was asked to keep (flat, sample-major).
#[derive(Debug, Clone, PartialEq)]
pub struct Kept {
    /// The run's summary.
    pub summary: Summary,
    /// The kept arrays, in the order asked.
    pub arrays: Vec<Vec<f64>>,
}

/// Runs `scenario` with `seed`, streaming every sample into the summary and the kept arrays
/// only: no other sample is stored.
pub fn run_kept(scenario: &Scenario, seed: u64, keep: &[Array]) -> Kept {
    run_kept_sharing(scenario, seed, keep, &[])
}

/// [`run_kept`] with the leader's references of `targets` (`sim::targets` of `scenario`).
fn run_kept_sharing(
    scenario: &Scenario,
    seed: u64,
    keep: &[Array],
    targets: &[TrajectorySample<f64>],
) -> Kept {
    let mut summarizer = Summarizer::new(scenario);
    let n = scenario.robots();
    let mut arrays: Vec<Vec<f64>> = keep
        .iter()
        .map(|a| {
            let (per, c) = a.shape(n);
            Vec::with_capacity(scenario.sample_count() * per * c)
        })
        .collect();
    let mut sim = match Simulator::sharing(scenario, seed, targets) {
        Ok(sim) => sim,
        Err(stop) => {
            return Kept {
                summary: summarizer.finish(Some(stop)),
                arrays,
            };
        }
    };
    let mut stop = None;
    while let Some(step) = sim.step() {
        match step {
            Ok(sample) => {
                summarizer.push(&sample);
                for (a, out) in keep.iter().zip(&mut arrays) {
                    a.push(summarizer.true_errors(), &sample, out);
                }
            }
            Err(s) => stop = Some(s),
        }
    }
    Kept {
        summary: summarizer.finish(stop),
        arrays,
    }
}

/// Runs every `(point, seed)` of `runs` (a point indexes `points`) in parallel on all cores
/// (rayon), in the order given; each equals `run_kept(&points[point], seed, keep)`. A point
/// out of range gives `None`.
///
/// The runs of a point share its leader's references, computed once by the first of them to
/// start (the path's sample is the same for every seed: about a twelfth of a noisy
/// experiment-1 run), where the point has two runs or more and the references of all such
/// points fit in [`SHARED_TARGETS_BYTES`]; the others sample the path as they go. The same
/// runs, bit for bit, either way.
pub fn sweep(points: &[Scenario], runs: &[(usize, u64)], keep: &[Array]) -> Vec<Option<Kept>> {
    let mut runs_of = vec![0_usize; points.len()];
    for &(p, _) in runs {
        if let Some(count) = runs_of.get_mut(p) {
            *count += 1;
        }
    }
    let mut room = SHARED_TARGETS_BYTES;
    let shared: Vec<bool> = points
        .iter()
        .zip(&runs_of)
        .map(|(s, &count)| {
            let bytes = s.sample_count() * std::mem::size_of::<TrajectorySample<f64>>();
            let share = count >= 2 && bytes <= room;
            if share {
                room -= bytes;
            }
            share
        })
        .collect();
    let tables: Vec<OnceLock<Vec<TrajectorySample<f64>>>> =
        points.iter().map(|_| OnceLock::new()).collect();
    runs.par_iter()
        .map(|&(p, seed)| {
            let s = points.get(p)?;
            let table = match (shared.get(p), tables.get(p)) {
                (Some(true), Some(table)) => table.get_or_init(|| targets(s)).as_slice(),
                _ => &[],
            };
            Some(run_kept_sharing(s, seed, keep, table))
        })
        .collect()
}

/// The most memory a [`sweep`]'s shared references take, bytes (48 a sample: 64 MiB is 2,700
/// points of experiment 1).
pub const SHARED_TARGETS_BYTES: usize = 64 << 20;

/// One metric column: its name and one value per run (NaN where a run has none: a metric of
/// another formation kind, a settling time never reached, a run with no samples).
pub type Column = (&'static str, Vec<f64>);

/// The metric columns that count (samples, saturated samples, settled edges) or say yes/no
/// (`stopped`): whole numbers, written without a decimal point.
pub const COUNT_COLUMNS: [&str; 8] = [
    "samples",
    "stopped",
    "saturated_leader",
    "saturated_follower",
    "saturated",
    "edges_settled",
    "safety_active_samples",
    "safety_deadlocks",
];

fn opt(v: Option<f64>) -> f64 {
    v.unwrap_or(f64::NAN)
}

/// The metric columns of a sweep's runs: for the paper's pair its edge's final errors,
/// settling times, Theorem 2 and Corollary 4 residuals and both robots' wheel figures; for a
/// formation the worst of each over its edges and robots ([`Summary::worst`]); for both the
/// samples, whether the controller stopped the run, and the closest approach of any two robots
/// (and, with `[safety]`, the samples the filter acted in and its separation). `pair` chooses
/// (a sweep runs one scenario's variants, so all runs have one size).
pub fn metric_columns(summaries: &[&Summary], pair: bool) -> Vec<Column> {
    let col = |name: &'static str, f: &dyn Fn(&Summary) -> f64| -> Column {
        (name, summaries.iter().map(|s| f(s)).collect())
    };
    let mut cols = vec![
        col("samples", &|s| s.samples as f64),
        col("stopped", &|s| f64::from(u8::from(s.stop.is_some()))),
    ];
    if pair {
        pair_columns(&col, &mut cols);
    } else {
        formation_columns(&col, &mut cols);
    }
    cols.push(col("closest_approach_m", &|s| {
        opt(s.closest.map(|c| c.distance))
    }));
    // Only for scenarios with `[safety]`: every other sweep keeps its columns.
    if summaries.iter().any(|s| s.safety.is_some()) {
        cols.push(col("safety_active_samples", &|s| {
            opt(s.safety.map(|x| x.active_samples as f64))
        }));
        cols.push(col("safety_separation_m", &|s| {
            opt(s.safety.map(|x| x.separation))
        }));
        cols.push(col("safety_deadlocks", &|s| {
            opt(s.safety.map(|x| x.deadlocks as f64))
        }));
    }
    cols
}

/// A column of every run's value of one metric.
type ColumnOf<'a> = dyn Fn(&'static str, &dyn Fn(&Summary) -> f64) -> Column + 'a;

/// The pair's columns: its one edge's figures and both robots' wheels.
fn pair_columns(col: &ColumnOf<'_>, cols: &mut Vec<Column>) {
    let first = |s: &Summary| s.first_edge().cloned();
    for (i, name) in ["final_e_d", "final_e_alpha", "final_e_theta"]
        .into_iter()
        .enumerate()
    {
        cols.push(col(name, &|s| {
            opt(first(s).map(|e| e.final_error.to_array()[i]))
        }));
    }
    for (i, name) in ["settling_e_d", "settling_e_alpha", "settling_e_theta"]
        .into_iter()
        .enumerate()
    {
        cols.push(col(name, &|s| {
            opt(first(s).and_then(|e| e.settling_secs[i]))
        }));
    }
    cols.push(col("rigid_body_spread_mm", &|s| {
        opt(first(s).and_then(|e| e.rigid_body_spread_mm))
    }));
    cols.push(col("rigid_body_offset_error_mm", &|s| {
        opt(first(s).and_then(|e| e.rigid_body_offset_error_mm))
    }));
    cols.push(col("marching_residual_mm", &|s| {
        opt(first(s).and_then(|e| e.marching_residual_mm))
    }));
    cols.push(col("peak_wheel_leader", &|s| {
        opt(s.peak_wheel.first().copied())
    }));
    cols.push(col("peak_wheel_follower", &|s| {
        opt(s.peak_wheel.get(1).copied())
    }));
    cols.push(col("saturated_leader", &|s| {
        opt(s.saturated.first().map(|c| *c as f64))
    }));
    cols.push(col("saturated_follower", &|s| {
        opt(s.saturated.get(1).map(|c| *c as f64))
    }));
}

/// A formation's columns: the worst over its edges and robots.
fn formation_columns(col: &ColumnOf<'_>, cols: &mut Vec<Column>) {
    for (i, name) in [
        "worst_final_e_d",
        "worst_final_e_alpha",
        "worst_final_e_theta",
    ]
    .into_iter()
    .enumerate()
    {
        cols.push(col(name, &|s| s.worst().final_error[i]));
    }
    for (i, name) in [
        "worst_settling_e_d",
        "worst_settling_e_alpha",
        "worst_settling_e_theta",
    ]
    .into_iter()
    .enumerate()
    {
        // NaN if any edge never settled.
        cols.push(col(name, &|s| opt(s.worst().settling_secs[i])));
    }
    cols.push(col("edges_settled", &|s| s.worst().edges_settled as f64));
    cols.push(col("worst_rigid_body_spread_mm", &|s| {
        opt(s.worst().rigid_body_spread_mm.map(|(v, _)| v))
    }));
    cols.push(col("worst_marching_residual_mm", &|s| {
        opt(s.worst().marching_residual_mm.map(|(v, _)| v))
    }));
    cols.push(col("formation_spread_mm", &|s| {
        opt(s.formation_spread_mm.map(|(v, _)| v))
    }));
    cols.push(col("peak_wheel", &|s| {
        opt(s.peak_wheel.iter().copied().reduce(f64::max))
    }));
    cols.push(col("saturated", &|s| {
        s.saturated.iter().sum::<usize>() as f64
    }));
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs that share their point's references are the runs that sample the path, to the
    /// last bit of every kept array: noisy experiment 1 (dropouts and a delay) and a lattice,
    /// with the other point's lone run not sharing.
    #[test]
    fn runs_sharing_the_leaders_references_are_the_runs_alone() {
        let pair = Scenario::load("experiment1").unwrap();
        let lattice = crate::formations::lattice(3, 4, 0.4)
            .and_then(|f| f.validate())
            .unwrap();
        let points = [pair, lattice];
        let runs = [(0, 0), (0, 7), (1, 2), (0, 9)];
        let keep: Vec<Array> = Array::ALL.iter().map(|(_, a)| *a).collect();
        let swept = sweep(&points, &runs, &keep);
        for (&(p, seed), got) in runs.iter().zip(&swept) {
            let alone = run_kept(&points[p], seed, &keep);
            let got = got.as_ref().unwrap();
            assert_eq!(got.summary, alone.summary, "point {p}, seed {seed}");
            for (a, b) in got.arrays.iter().zip(&alone.arrays) {
                let bits = |v: &Vec<f64>| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(a), bits(b), "point {p}, seed {seed}");
            }
        }
    }

    #[test]
    fn a_kept_run_is_the_recorded_run() {
        let s = Scenario::builtin("wedge5")
            .unwrap()
            .unwrap()
            .with(|f| {
                f.duration_secs = 10.0;
                Ok(())
            })
            .unwrap();
        let run = crate::simulate(&s, 3);
        let kept = run_kept(&s, 3, &[Array::Errors, Array::Poses]);
        assert_eq!(kept.summary, Summary::of(&run));
        let errors: Vec<f64> = run.edges.iter().flat_map(|e| e.error.to_array()).collect();
        let poses: Vec<f64> = run.truth.iter().flat_map(|p| p.to_array()).collect();
        assert_eq!(kept.arrays, vec![errors, poses]);
        // Metrics only keeps nothing but the summary.
        assert!(run_kept(&s, 3, &[]).arrays.is_empty());
        let many = sweep(std::slice::from_ref(&s), &[(0, 3), (0, 4), (1, 0)], &[]);
        assert_eq!(many[0].as_ref().unwrap().summary, kept.summary);
        assert_ne!(many[1].as_ref().unwrap().summary, kept.summary);
        assert!(many[2].is_none());
        let summaries: Vec<&Summary> = many.iter().flatten().map(|k| &k.summary).collect();
        let cols = metric_columns(&summaries, false);
        let worst = cols.iter().find(|(n, _)| *n == "worst_final_e_d").unwrap();
        assert_eq!(
            worst.1[0],
            kept.summary
                .edges
                .iter()
                .map(|e| e.final_error.distance.abs())
                .fold(0.0, f64::max)
        );
    }
}
