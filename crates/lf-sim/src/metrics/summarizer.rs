//! The [`Summarizer`]: a run's summary made one sample at a time, in memory bounded by one lap.

use super::geometry::{in_turned_frame, true_errors};
use super::reservoir::Reservoir;
use super::summary::{
    Approach, EdgeSummary, Poses, SETTLING_TOLERANCE, SafetySeen, Summary, first_largest,
};
use crate::scenario::Scenario;
use lf_control::{Sample, Stop};
use lf_core::{Edge, FormationKind, Pose, Relative, rigid_body_offset};
use std::collections::VecDeque;

/// Window for the rigid-body spread when the path has no lap time (a line), s.
const DEFAULT_WINDOW_SECS: f64 = 20.0;

/// Largest distance from the mean of `points`, and the mean (the Theorem 2 statistics): the
/// definition [`Summarizer`]'s two-pass `tail_spreads` is tested against.
#[cfg(test)]
fn spread(points: &[[f64; 2]]) -> (f64, [f64; 2]) {
    let n = points.len() as f64;
    let mean = points
        .iter()
        .fold([0.0, 0.0], |m, p| [m[0] + p[0] / n, m[1] + p[1] / n]);
    let s = points
        .iter()
        .map(|p| (p[0] - mean[0]).hypot(p[1] - mean[1]))
        .fold(0.0, f64::max);
    (s, mean)
}

/// Settled from the first sample of the final run of samples within tolerance.
fn settle(slot: &mut [Option<f64>; 3], e: &Relative<f64>, t: f64) {
    for ((s, v), tol) in slot.iter_mut().zip(e.to_array()).zip(SETTLING_TOLERANCE) {
        // NaN (coincident robots) counts as outside.
        let within = v.abs() <= tol;
        if !within {
            *s = None;
        } else if s.is_none() {
            *s = Some(t);
        }
    }
}

/// Robot-samples kept for the rigid-body statistics before the window is thinned.
const TAIL_BUDGET: usize = 1 << 22;

/// From this many pair-samples in the window (about 1 ms of work) [`Summarizer::finish`]
/// computes the rigid-body spreads on all cores.
const PARALLEL_PAIR_SAMPLES: usize = 1 << 20;

/// Up to this many robots a sample is screened by its pairs' squared distances
/// ([`crate::closest::all_farther`]), past it by the motion bound
/// ([`crate::closest::MotionBound`]), before its closest pair is computed.
const DIRECT_PAIRS_MAX: usize = 3;

/// Builds a [`Summary`] one sample at a time, in memory bounded by one lap (the CLI streams
/// long runs through it; [`Summary::of`] feeds it a finished run).
#[derive(Debug, Clone)]
pub struct Summarizer {
    /// Which poses the samples' numbers are (the summary says it).
    poses: Poses,
    names: Vec<String>,
    parents: Vec<usize>,
    kinds: Vec<FormationKind<f64>>,
    any_rigid: bool,
    all_rigid: bool,
    window_secs: f64,
    /// Keep every `stride`-th sample in the tail (1 unless N × window is large).
    stride: usize,
    wheel_limit: Option<f64>,
    samples: usize,
    end_secs: f64,
    edge_defs: Vec<Edge<f64>>,
    final_errors: Vec<Relative<f64>>,
    measured_final_errors: Vec<Relative<f64>>,
    last_truth: Vec<Pose<f64>>,
    settling: Vec<[Option<f64>; 3]>,
    measured_settling: Vec<[Option<f64>; 3]>,
    noise: Reservoir,
    peaks: Vec<f64>,
    saturated: Vec<usize>,
    closest: Option<Approach>,
    pairs: crate::closest::Closest,
    motion: crate::closest::MotionBound,
    safety: Option<SafetySeen>,
    /// The last sample's true errors, one an edge ([`true_errors`]).
    truths: Vec<Relative<f64>>,
    /// Times and true poses (N per time) over the last window, for rigid formations.
    tail_t: VecDeque<f64>,
    tail: VecDeque<Pose<f64>>,
}

impl Summarizer {
    /// Ready for the samples of a run of `scenario`.
    pub fn new(scenario: &Scenario) -> Self {
        let n = scenario.robots();
        let window_secs = scenario.path.lap_secs().unwrap_or(DEFAULT_WINDOW_SECS);
        let kinds: Vec<_> = scenario
            .edges
            .iter()
            .map(|e| *e.formation().kind())
            .collect();
        let rigid = |k: &FormationKind<f64>| matches!(k, FormationKind::RigidBody { .. });
        let any_rigid = kinds.iter().any(rigid);
        let window_samples = (window_secs / scenario.period_secs) as usize + 2;
        let stride = (window_samples * n).div_ceil(TAIL_BUDGET).max(1);
        let capacity = if any_rigid {
            (window_samples / stride + 1) * n
        } else {
            0
        };
        Self {
            names: scenario.names.clone(),
            parents: scenario.edges.iter().map(|e| e.parent()).collect(),
            all_rigid: any_rigid && kinds.iter().all(rigid),
            any_rigid,
            kinds,
            window_secs,
            stride,
            wheel_limit: scenario.wheel_limit(),
            samples: 0,
            end_secs: 0.0,
            edge_defs: scenario.edges.clone(),
            final_errors: vec![Relative::default(); n - 1],
            measured_final_errors: vec![Relative::default(); n - 1],
            last_truth: Vec::with_capacity(n),
            settling: vec![[None; 3]; n - 1],
            measured_settling: vec![[None; 3]; n - 1],
            noise: Reservoir::new(),
            peaks: vec![0.0; n],
            saturated: vec![0; n],
            closest: None,
            pairs: crate::closest::Closest::default(),
            motion: crate::closest::MotionBound::default(),
            safety: scenario.safety.map(|s| SafetySeen {
                active_samples: 0,
                separation: s.separation,
                margin: s.margin,
                deadlocks: 0,
                breaking_samples: 0,
            }),
            truths: Vec::with_capacity(n - 1),
            tail_t: VecDeque::with_capacity(capacity / n.max(1) + 1),
            tail: VecDeque::with_capacity(capacity),
            poses: Poses::True,
        }
    }

    /// The summarizer of a real run of `scenario`, whose samples' measured poses are the only
    /// poses: its summary says so, and has no noise figures (no truth to measure them by).
    pub fn of_measured(scenario: &Scenario) -> Self {
        Self {
            poses: Poses::Measured,
            ..Self::new(scenario)
        }
    }

    /// Takes the next sample.
    pub fn push(&mut self, f: &Sample<'_>) {
        let n = f.robots();
        self.samples += 1;
        if let Some(s) = &mut self.safety {
            s.active_samples += usize::from(f.safety.filtered > 0);
            s.deadlocks += f.safety.deadlocks;
            s.breaking_samples += usize::from(!f.safety.breaking.is_empty());
        }
        self.end_secs = f.t;
        true_errors(&self.edge_defs, f, &mut self.truths);
        for (i, (edge, &truth)) in f.edges.iter().zip(&self.truths).enumerate() {
            if let (Some(s), Some(m), Some(last), Some(last_m)) = (
                self.settling.get_mut(i),
                self.measured_settling.get_mut(i),
                self.final_errors.get_mut(i),
                self.measured_final_errors.get_mut(i),
            ) {
                settle(s, &truth, f.t);
                settle(m, &edge.error, f.t);
                *last = truth;
                *last_m = edge.error;
            }
            let diff = [
                edge.error.distance - truth.distance,
                lf_core::wrap_angle(edge.error.alpha - truth.alpha),
                lf_core::wrap_angle(edge.error.theta_f - truth.theta_f),
            ];
            if diff.iter().all(|d| d.is_finite()) {
                self.noise.push(diff);
            }
        }
        let peak = |w: &[f64; 4]| w.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        for ((p, c), u) in self
            .peaks
            .iter_mut()
            .zip(&mut self.saturated)
            .zip(f.commands)
        {
            *p = p.max(peak(&u.wheels));
            *c += usize::from(u.acted);
        }
        // A sample whose pairs are all provably at least the closest approach so far apart
        // cannot change it (a later equal distance does not replace an earlier one). Up to
        // three robots their squared distances prove it (a pair's square against the bound's
        // three passes), and only a sample they do not decide computes its pairs.
        let bounded = n > DIRECT_PAIRS_MAX;
        let cannot_beat = |c: &Approach| {
            if bounded {
                self.motion.lower_bound(f.truth) >= c.distance
            } else {
                crate::closest::all_farther(f.truth, c.distance)
            }
        };
        let beaten = !self.closest.as_ref().is_some_and(cannot_beat);
        if beaten && let Some((distance, i, j)) = self.pairs.closest(f.truth) {
            if bounded {
                self.motion.reset(f.truth, distance);
            }
            if self.closest.is_none_or(|c| distance < c.distance) {
                self.closest = Some(Approach {
                    distance,
                    pair: (i, j),
                    t: f.t,
                });
            }
        }
        if self.any_rigid && (self.samples - 1).is_multiple_of(self.stride) {
            self.tail_t.push_back(f.t);
            self.tail.extend(f.truth);
            while self
                .tail_t
                .front()
                .is_some_and(|t| *t < f.t - self.window_secs)
            {
                self.tail_t.pop_front();
                self.tail.drain(..n);
            }
        }
        self.last_truth.clear();
        self.last_truth.extend_from_slice(f.truth);
    }

    /// The true error of each edge in the last sample taken (`lf_core::true_error`, robot
    /// index order; empty before the first).
    pub fn true_errors(&self) -> &[Relative<f64>] {
        &self.truths
    }

    /// For each `(of, child)`: [`spread`] of robot `child`'s true positions over the window
    /// in the frame of robot `of`. Two passes along the window for all pairs at once (the
    /// window is sample-major, and one pair at a time strides through all of it), each
    /// pair's sums in the order `spread` takes them, so the figures are its to the last bit.
    /// The headings of the robots some pair is seen from are turned into `sin_cos` once a
    /// sample in the first pass and kept for the second (each `sin_cos` was half the cost of
    /// a pass), and each sample's poses are read as one slice of the window. A pair asked for
    /// twice (a rigid edge from the leader is also one of a rigid formation's pairs seen from
    /// the leader) is computed once. From [`PARALLEL_PAIR_SAMPLES`] the pairs are split by
    /// child among rayon's threads (each pair's figures do not depend on the others, so they
    /// are the same bits): at the end of `lf run` the step's core is idle, and a large
    /// formation's window is read once by each core, half of it each.
    fn tail_spreads(&self, pairs: &[(usize, usize)]) -> Vec<(f64, [f64; 2])> {
        let parts = if pairs.len() * self.tail_t.len() >= PARALLEL_PAIR_SAMPLES {
            rayon::current_num_threads()
        } else {
            1
        };
        self.tail_spreads_in(pairs, parts)
    }

    /// [`Self::tail_spreads`] with the distinct pairs in `parts` runs of children, computed in
    /// parallel when there are several.
    fn tail_spreads_in(&self, pairs: &[(usize, usize)], parts: usize) -> Vec<(f64, [f64; 2])> {
        use rayon::prelude::*;
        let by_child = |&(of, child): &(usize, usize)| (child, of);
        let mut distinct = pairs.to_vec();
        distinct.sort_unstable_by_key(by_child);
        distinct.dedup();
        let spreads = if parts > 1 {
            distinct
                .par_chunks(distinct.len().div_ceil(parts).max(1))
                .flat_map_iter(|part| self.distinct_spreads(part))
                .collect()
        } else {
            self.distinct_spreads(&distinct)
        };
        pairs
            .iter()
            .map(|pair| {
                let k = distinct
                    .binary_search_by_key(&by_child(pair), by_child)
                    .ok();
                k.and_then(|k| spreads.get(k)).copied().unwrap_or_default()
            })
            .collect()
    }

    /// [`Self::tail_spreads`] of pairs each asked for once.
    fn distinct_spreads(&self, pairs: &[(usize, usize)]) -> Vec<(f64, [f64; 2])> {
        let n = self.names.len();
        let samples = self.tail_t.len();
        let count = samples as f64;
        // The robots seen from, each with its place in a sample's row of turns.
        let mut place = vec![usize::MAX; n];
        let mut seen_from = Vec::new();
        for &(of, _) in pairs {
            if let Some(slot) = place.get_mut(of)
                && *slot == usize::MAX
            {
                *slot = seen_from.len();
                seen_from.push(of);
            }
        }
        let m = seen_from.len();
        let mut turns = vec![(0.0, 1.0); samples * m];
        let mut out = vec![(0.0_f64, [0.0_f64; 2]); pairs.len()];
        let (front, back) = self.tail.as_slices();
        // Sample `k`'s poses: one slice of the ring's two, or, for the one sample that may
        // straddle them, a copy.
        let mut straddling = Vec::new();
        for pass in 0..2 {
            for k in 0..samples {
                let (start, end) = (k * n, (k + 1) * n);
                let frame = if end <= front.len() {
                    front.get(start..end).unwrap_or_default()
                } else if start >= front.len() {
                    back.get(start - front.len()..end - front.len())
                        .unwrap_or_default()
                } else {
                    straddling.clear();
                    straddling.extend(front.get(start..).unwrap_or_default());
                    straddling.extend(back.get(..end - front.len()).unwrap_or_default());
                    &straddling
                };
                let row = turns.get_mut(k * m..(k + 1) * m).unwrap_or(&mut []);
                if pass == 0 {
                    for (t, &of) in row.iter_mut().zip(&seen_from) {
                        if let Some(p) = frame.get(of) {
                            *t = p.theta.sin_cos();
                        }
                    }
                }
                for (&(of, child), (s, mean)) in pairs.iter().zip(out.iter_mut()) {
                    let turn = place.get(of).and_then(|&slot| row.get(slot));
                    let (Some(p), Some(c), Some(turn)) = (frame.get(of), frame.get(child), turn)
                    else {
                        continue;
                    };
                    let q = in_turned_frame(p, *turn, c);
                    if pass == 0 {
                        *mean = [mean[0] + q[0] / count, mean[1] + q[1] / count];
                    } else {
                        let (dx, dy) = (q[0] - mean[0], q[1] - mean[1]);
                        // Only a point within rounding of the largest so far can be the
                        // largest by `hypot`: the others are passed over without one.
                        if dx * dx + dy * dy >= *s * *s * (1.0 - 1e-12) {
                            *s = s.max(dx.hypot(dy));
                        }
                    }
                }
            }
        }
        out
    }

    /// The summary of the samples so far; `stop` is why the run ended early, if it did.
    pub fn finish(&self, stop: Option<Stop>) -> Summary {
        let mut edges = Vec::with_capacity(self.kinds.len());
        // The rigid edges' spreads (child in its parent's frame), then, for a rigid formation,
        // every robot's in the leader's frame.
        let mut pairs: Vec<(usize, usize)> = Vec::new();
        if self.samples > 0 {
            for (i, kind) in self.kinds.iter().enumerate() {
                if matches!(kind, FormationKind::RigidBody { .. }) {
                    pairs.push((self.parents.get(i).copied().unwrap_or(0), i + 1));
                }
            }
            if self.all_rigid {
                pairs.extend((1..self.names.len()).map(|i| (0, i)));
            }
        }
        let spreads = self.tail_spreads(&pairs);
        let mut rigid_spreads = spreads.iter();
        for (i, kind) in self.kinds.iter().enumerate() {
            let (robot, parent) = (i + 1, self.parents.get(i).copied().unwrap_or(0));
            let mut e = EdgeSummary {
                robot,
                final_error: self.final_errors.get(i).copied().unwrap_or_default(),
                settling_secs: self.settling.get(i).copied().unwrap_or([None; 3]),
                measured_final_error: self
                    .measured_final_errors
                    .get(i)
                    .copied()
                    .unwrap_or_default(),
                measured_settling_secs: self.measured_settling.get(i).copied().unwrap_or([None; 3]),
                rigid_body_spread_mm: None,
                rigid_body_offset_error_mm: None,
                marching_residual_mm: None,
            };
            match (*kind, self.samples > 0) {
                (FormationKind::RigidBody { distance, angle }, true) => {
                    let (s, mean) = rigid_spreads.next().copied().unwrap_or_default();
                    let [ox, oy] = rigid_body_offset(distance, angle);
                    e.rigid_body_spread_mm = Some(s * 1e3);
                    e.rigid_body_offset_error_mm = Some((mean[0] - ox).hypot(mean[1] - oy) * 1e3);
                }
                (FormationKind::Marching { distance }, true) => {
                    if let (Some(p), Some(c)) =
                        (self.last_truth.get(parent), self.last_truth.get(robot))
                    {
                        e.marching_residual_mm =
                            Some((c.x - (p.x - distance)).hypot(c.y - p.y) * 1e3);
                    }
                }
                _ => {}
            }
            edges.push(e);
        }
        let formation_spread_mm = (self.all_rigid && self.samples > 0)
            .then(|| {
                rigid_spreads
                    .zip(1..self.names.len())
                    .map(|((s, _), i)| (s * 1e3, i))
                    .reduce(first_largest)
            })
            .flatten();
        Summary {
            names: self.names.clone(),
            parents: self.parents.clone(),
            samples: self.samples,
            end_secs: self.end_secs,
            window_secs: (self.any_rigid && self.samples > 0)
                .then_some(self.window_secs.min(self.end_secs)),
            edges,
            formation_spread_mm,
            closest: self.closest,
            noise: self.noise.seen().filter(|_| self.poses == Poses::True),
            peak_wheel: self.peaks.clone(),
            wheel_limit: self.wheel_limit,
            saturated: self.saturated.clone(),
            stop,
            interrupted: None,
            poses: self.poses,
            safety: self.safety,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::geometry::in_frame_of;
    use super::*;
    use lf_core::{Pose, Twist};

    use lf_core::{EdgeState, Saturated};

    #[test]
    fn the_window_spreads_are_each_pairs_spread_bit_for_bit() {
        let s = crate::formations::lattice(4, 5, 0.4)
            .and_then(|f| f.validate())
            .expect("a lattice");
        let mut summary = Summarizer::new(&s);
        let mut sim = crate::Simulator::new(&s, 3).unwrap();
        while let Some(Ok(f)) = sim.step() {
            summary.push(&f);
        }
        let n = s.robots();
        let samples = summary.tail_t.len();
        assert!(samples > 100, "{samples}");
        let pairs: Vec<(usize, usize)> = (1..n)
            .map(|i| (summary.parents[i - 1], i))
            .chain((1..n).map(|i| (0, i)))
            .collect();
        let agrees = |summary: &Summarizer| {
            // As `finish` takes them, and in three parallel runs of children (a large
            // formation's: a part ends within the pairs of a child).
            let whole = summary.tail_spreads(&pairs);
            let parts = summary.tail_spreads_in(&pairs, 3);
            assert_eq!(parts.len(), whole.len());
            for (a, b) in parts.iter().zip(&whole) {
                assert_eq!(a.0.to_bits(), b.0.to_bits());
                assert_eq!(a.1.map(f64::to_bits), b.1.map(f64::to_bits));
            }
            for ((of, child), got) in pairs.iter().zip(whole) {
                let points: Vec<[f64; 2]> = (0..samples)
                    .map(|k| in_frame_of(&summary.tail[k * n + of], &summary.tail[k * n + child]))
                    .collect();
                let want = spread(&points);
                assert_eq!(got.0.to_bits(), want.0.to_bits(), "{of} -> {child}");
                assert_eq!(
                    got.1.map(f64::to_bits),
                    want.1.map(f64::to_bits),
                    "{of} -> {child}"
                );
            }
        };
        agrees(&summary);
        // The same window in a ring wrapped 7 poses from its end, so that one sample lies
        // across the ring's two slices.
        let len = summary.tail.len();
        let mut ring = VecDeque::with_capacity(len);
        ring.extend(summary.tail.iter().take(7).copied());
        while ring.pop_front().is_some() {}
        ring.extend(summary.tail.iter().copied());
        let front = ring.as_slices().0.len();
        assert!(front < len && front % n != 0, "{front} of {len}");
        summary.tail = ring;
        agrees(&summary);
    }

    #[test]
    fn the_rigid_window_is_the_last_lap_or_the_whole_of_a_shorter_run() {
        // Experiment 1's lap is 20 s: a 60 s run's window is it, a 10 s run's the 10 s it has.
        let mut s = crate::Scenario::load("experiment1").expect("built in");
        let long = Summary::of(&crate::simulate(&s, 0));
        assert_eq!(long.window_secs, Some(20.0));
        s.duration_secs = 10.0;
        let short = Summary::of(&crate::simulate(&s, 0));
        assert_eq!(short.window_secs, Some(short.end_secs));
        assert!(
            short.end_secs < 10.0 && short.end_secs > 9.8,
            "{}",
            short.end_secs
        );
    }

    #[test]
    fn the_closest_approach_is_every_samples_every_pair_with_the_motion_bound() {
        for (name, s) in [
            (
                "lattice 9 x 9",
                crate::formations::lattice(9, 9, 0.4).and_then(|f| f.validate()),
            ),
            ("wedge5", crate::Scenario::load("wedge5")),
            ("experiment2", crate::Scenario::load("experiment2")),
        ] {
            let s = s.expect("a valid scenario");
            let run = crate::simulate(&s, 5);
            let mut want: Option<(f64, (usize, usize), f64)> = None;
            for f in run.samples() {
                for i in 0..f.truth.len() {
                    for j in i + 1..f.truth.len() {
                        let (a, b) = (f.truth[i], f.truth[j]);
                        let d = (a.x - b.x).hypot(a.y - b.y);
                        if want.is_none_or(|w| d < w.0) {
                            want = Some((d, (i, j), f.t));
                        }
                    }
                }
            }
            let got = Summary::of(&run).closest.map(|c| (c.distance, c.pair, c.t));
            assert_eq!(got, want, "{name}");
        }
    }

    const TRUTH: [Pose<f64>; 2] = [Pose::new(0.35, 0.0, 0.0), Pose::new(0.0, 0.0, 0.0)];

    fn sample_parts(t: f64, e_d: f64) -> ([Saturated<f64>; 2], [EdgeState<f64>; 1]) {
        let still = |wheels: [f64; 4], acted| Saturated {
            twist: Twist::default(),
            wheels,
            scale: 1.0,
            acted,
        };
        (
            [
                still([1.0, -3.0, 2.0, 0.0], t > 1.5),
                still([0.0; 4], false),
            ],
            [EdgeState {
                error: Relative::new(e_d, 0.0, 0.0),
                ..EdgeState::default()
            }],
        )
    }

    #[test]
    fn settling_is_the_start_of_the_final_stretch_within_tolerance() {
        let scenario = Scenario::builtin("experiment1").unwrap().unwrap();
        let run = |errors: &[f64]| {
            let mut s = Summarizer::new(&scenario);
            for (k, e) in errors.iter().enumerate() {
                let (commands, edges) = sample_parts(k as f64, *e);
                s.push(&Sample {
                    t: k as f64,
                    truth: &TRUTH,
                    measured: &TRUTH,
                    target: Pose::default(),
                    commands: &commands,
                    edges: &edges,
                    safety: Default::default(),
                });
            }
            s.finish(None)
        };
        // The measured error settles where the samples say; the true one (the follower sits
        // exactly at its place) from the first sample.
        let settling = |s: Summary| {
            assert_eq!(s.edges[0].settling_secs, [Some(0.0); 3]);
            s.edges[0].measured_settling_secs[0]
        };
        // Within 1 cm from t = 0 on: settled at the first sample.
        assert_eq!(settling(run(&[0.0, 0.001, 0.0])), Some(0.0));
        // Out, in, out, in, in: settled at t = 3, the start of the final stretch.
        assert_eq!(settling(run(&[0.5, 0.0, 0.02, 0.0, 0.0])), Some(3.0));
        // Out at the end: not settled.
        assert_eq!(settling(run(&[0.0, 0.0, 0.02])), None);
        let s = run(&[0.0, 0.0, 0.0]);
        assert_eq!((s.peak_wheel[0], s.saturated[0], s.samples), (3.0, 1, 3));
        // The follower sits 0.35 m behind the leader on its x axis: Theorem 2's ᾱ = 0 target.
        let e = &s.edges[0];
        assert!(
            e.rigid_body_offset_error_mm.unwrap() < 1e-9 && e.rigid_body_spread_mm.unwrap() < 1e-9
        );
        let c = s.closest.unwrap();
        assert_eq!((c.distance, c.pair, c.t), (0.35, (0, 1), 0.0));
    }
}
