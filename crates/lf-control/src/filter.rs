//! The safety filter between robots inside one control sample (docs/safety.md): each
//! robot's law's twist turned to world velocity, filtered (robot by robot in the
//! decentralized problem, all robots in one QP in the centralized one), turned back before it
//! is saturated; the deadlock rule (`lf_core::safety::Deadlock`) kept for every robot; what
//! the filter did recorded for the sample.

use crate::safety::{Mode, Neighbours, Pair, centralized_qp, is_active, pairs};
use crate::scenario::Safety;
use lf_core::safety::{Deadlock, HalfPlane, Stuck, filter};
use lf_core::{
    EdgeState, FormationTree, RobotError, SampleInput, SampleOutput, Saturated, Twist,
    WorldVelocity,
};

/// One constraint of the safety filter active in a sample: in the decentralized filter robot
/// `robot`'s own half-plane from `neighbour`; in the centralized one the pair's constraint
/// (`robot < neighbour`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Constraint {
    /// Index of the robot.
    pub robot: u32,
    /// Index of the neighbour.
    pub neighbour: u32,
}

/// What the safety filter did in one sample, borrowed (empty without `[safety]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SafetySample<'a> {
    /// Robots whose twist the filter changed.
    pub filtered: usize,
    /// Deadlocks declared in this sample (robots stuck for a second).
    pub deadlocks: usize,
    /// The constraints active at the filtered velocities.
    pub constraints: &'a [Constraint],
    /// Robots keeping right to break a deadlock.
    pub breaking: &'a [u32],
}

/// A [`SafetySample`] owned: one a sample in a run with `[safety]`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SafetyRecord {
    /// Robots whose twist the filter changed.
    pub filtered: u32,
    /// Deadlocks declared in the sample.
    pub deadlocks: u32,
    /// The constraints active at the filtered velocities.
    pub constraints: Vec<Constraint>,
    /// Robots keeping right.
    pub breaking: Vec<u32>,
}

impl SafetyRecord {
    /// Becomes a copy of `f`, reusing its buffers.
    pub fn copy_from(&mut self, f: &SafetySample<'_>) {
        self.filtered = f.filtered as u32;
        self.deadlocks = f.deadlocks as u32;
        self.constraints.clear();
        self.constraints.extend_from_slice(f.constraints);
        self.breaking.clear();
        self.breaking.extend_from_slice(f.breaking);
    }

    /// Borrowed.
    pub fn sample(&self) -> SafetySample<'_> {
        SafetySample {
            filtered: self.filtered as usize,
            deadlocks: self.deadlocks as usize,
            constraints: &self.constraints,
            breaking: &self.breaking,
        }
    }

    fn clear(&mut self) {
        self.filtered = 0;
        self.deadlocks = 0;
        self.constraints.clear();
        self.breaking.clear();
    }

    /// Robot `i`'s deadlock state after a sample in which its law asked for `law` and the
    /// filter let through `v` (`changed`: the filter acted), both world velocities.
    fn deadlock(
        &mut self,
        rule: &Deadlock,
        i: usize,
        st: &mut Stuck,
        (law, v): ([f64; 2], [f64; 2]),
        changed: bool,
    ) {
        if st.is_breaking() {
            self.breaking.push(i as u32);
        }
        self.deadlocks += u32::from(rule.update(st, law, v, changed));
    }
}

/// The planar part of a body twist in the world frame, for a heading's `(sin, cos)`.
fn to_world(u: &Twist<f64>, trig: (f64, f64)) -> [f64; 2] {
    let w = u.to_world_trig(trig);
    [w.vx, w.vy]
}

/// A world velocity back in the body frame, `ω` kept.
fn to_body(v: [f64; 2], trig: (f64, f64), omega: f64) -> Twist<f64> {
    WorldVelocity::new(v[0], v[1], omega).to_body_trig(trig)
}

/// The safety filter's buffers, made once for a run.
#[derive(Debug, Clone)]
pub(crate) struct Filter {
    safety: Safety,
    deadlock: Deadlock,
    near: Neighbours,
    positions: Vec<[f64; 2]>,
    planes: Vec<HalfPlane<f64>>,
    /// The neighbour each of `planes` came from.
    from: Vec<u32>,
    /// Each robot's deadlock state.
    stuck: Vec<Stuck>,
    /// The centralized filter's pairs, nominal (the laws', then turned) and answer, world
    /// frame, one a robot.
    pairs: Vec<Pair>,
    law: Vec<[f64; 2]>,
    solved: Vec<[f64; 2]>,
    /// What it did in the last sample.
    seen: SafetyRecord,
}

impl Filter {
    /// For `n` robots sampled every `period_secs`.
    pub(crate) fn new(safety: Safety, period_secs: f64, n: usize) -> Self {
        Self {
            safety,
            deadlock: Deadlock::new(period_secs, safety.breaking),
            near: Neighbours::default(),
            positions: vec![[0.0; 2]; n],
            planes: vec![HalfPlane::default(); n.saturating_sub(1)],
            from: vec![0; n.saturating_sub(1)],
            stuck: vec![Stuck::default(); n],
            pairs: Vec::new(),
            law: vec![[0.0; 2]; n],
            solved: vec![[0.0; 2]; n],
            seen: SafetyRecord::default(),
        }
    }

    /// What it did in the last sample.
    pub(crate) fn seen(&self) -> SafetySample<'_> {
        self.seen.sample()
    }

    /// One sample of `tree` on `input` with every robot's twist filtered before it is
    /// saturated, into `commands` and `edges`.
    pub(crate) fn step(
        &mut self,
        tree: &FormationTree<'_, f64>,
        input: &SampleInput<'_, f64>,
        commands: &mut [Saturated<f64>],
        edges: &mut [EdgeState<f64>],
    ) -> Result<(), RobotError> {
        for (q, p) in self.positions.iter_mut().zip(input.measured) {
            *q = [p.x, p.y];
        }
        self.seen.clear();
        self.near.update(&self.safety.barrier, &self.positions)?;
        match self.safety.mode {
            Mode::Centralized => self.centralized(tree, input, commands, edges),
            Mode::Decentralized => self.decentralized(tree, input, commands, edges),
        }
    }

    /// The nominal commands of the whole formation first, then one QP of all robots, then the
    /// sample again with each robot's twist the QP's.
    fn centralized(
        &mut self,
        tree: &FormationTree<'_, f64>,
        input: &SampleInput<'_, f64>,
        commands: &mut [Saturated<f64>],
        edges: &mut [EdgeState<f64>],
    ) -> Result<(), RobotError> {
        tree.step(
            input,
            SampleOutput {
                commands,
                states: edges,
            },
        )?;
        for (i, ((law, u), p)) in self
            .law
            .iter_mut()
            .zip(&*commands)
            .zip(input.measured)
            .enumerate()
        {
            *law = to_world(&u.twist, lf_core::Real::sincos(p.theta));
            let turned = self
                .stuck
                .get(i)
                .map_or(*law, |st| self.deadlock.nominal(st, *law));
            if let Some(v) = self.solved.get_mut(i) {
                *v = turned;
            }
        }
        // The pairs within sensing once, for the QP and for which of them bind.
        pairs(
            &self.safety.barrier,
            &self.near,
            &self.positions,
            &mut self.pairs,
        );
        let out = centralized_qp(&self.pairs, &self.solved).map_err(|_| RobotError {
            robot: 0,
            error: lf_core::Error::Invalid("the centralized safety filter failed"),
        })?;
        self.seen.filtered = out.changed as u32;
        if out.changed > 0 {
            for pair in &self.pairs {
                if is_active(pair, &out.velocities) {
                    self.seen.constraints.push(Constraint {
                        robot: pair.0 as u32,
                        neighbour: pair.1 as u32,
                    });
                }
            }
        }
        for (i, st) in self.stuck.iter_mut().enumerate() {
            let (law, v, asked) = (self.law[i], out.velocities[i], self.solved[i]);
            let changed = (v[0] - asked[0]).abs() + (v[1] - asked[1]).abs() > 1e-9;
            self.seen.deadlock(&self.deadlock, i, st, (law, v), changed);
        }
        self.solved = out.velocities;
        if out.changed == 0 && self.seen.breaking.is_empty() {
            // Nothing filtered or turned: the nominal pass is the sample (`step` is
            // `step_shaped` with the identity), bit for bit.
            return Ok(());
        }
        let solved = &self.solved;
        tree.step_shaped(
            input,
            SampleOutput {
                commands,
                states: edges,
            },
            |i, _, trig, u| Ok(solved.get(i).map_or(u, |v| to_body(*v, trig, u.omega))),
        )
    }

    /// Each robot's twist through its own half-planes, in index order as the tree walks.
    fn decentralized(
        &mut self,
        tree: &FormationTree<'_, f64>,
        input: &SampleInput<'_, f64>,
        commands: &mut [Saturated<f64>],
        edges: &mut [EdgeState<f64>],
    ) -> Result<(), RobotError> {
        let Self {
            safety,
            deadlock,
            near,
            positions,
            planes,
            from,
            stuck,
            seen,
            ..
        } = self;
        let barrier = safety.barrier;
        tree.step_shaped(
            input,
            SampleOutput {
                commands,
                states: edges,
            },
            |i, _, trig, u| {
                let k = near.planes(&barrier, positions, i, planes, from)?;
                let planes = planes.get(..k).unwrap_or_default();
                let law = to_world(&u, trig);
                let state = stuck.get_mut(i);
                let turned = state.as_deref().map_or(law, |st| deadlock.nominal(st, law));
                let out = filter(turned, planes);
                if out.active > 0 {
                    seen.filtered += 1;
                    for (c, &j) in planes.iter().zip(from.iter()) {
                        if c.is_tight(out.velocity) {
                            seen.constraints.push(Constraint {
                                robot: i as u32,
                                neighbour: j,
                            });
                        }
                    }
                }
                if let Some(st) = state {
                    seen.deadlock(deadlock, i, st, (law, out.velocity), out.active > 0);
                }
                if out.active == 0 && turned == law {
                    return Ok(u);
                }
                Ok(to_body(out.velocity, trig, u.omega))
            },
        )
    }
}
