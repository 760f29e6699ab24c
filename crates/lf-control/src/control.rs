//! One control sample of a scenario's formation from measured poses: the leader law on the
//! trajectory at `t`, then every follower's law in index order, all through
//! `lf_core::FormationTree::step`, and with `[safety]` each robot's law's twist through the
//! safety filter between robots before it is saturated (docs/safety.md). The simulator calls
//! it on its simulated measurements; a real-time loop calls it on the motion capture's. One
//! code path, two clocks.

use crate::frame::Frame;
use crate::safety::{Mode, Neighbours, Pair};
use crate::scenario::{ParentTwistFile, Safety, Scenario};
use lf_core::safety::{Deadlock, HalfPlane, Stuck, filter};
use lf_core::{EdgeState, FormationTree, Leader, ParentTwist, Pose, Saturated, Trajectory, Twist};

/// A command of zero twist and zero wheel speeds.
pub const STILL: Saturated<f64> = Saturated {
    twist: Twist::new(0.0, 0.0, 0.0),
    wheels: [0.0; 4],
    scale: 1.0,
    acted: false,
};

/// The controller of a scenario's formation; each [`Controller::step`] allocates nothing,
/// unless the scenario asks for the centralized safety filter (its QP is built each sample).
#[derive(Debug, Clone)]
pub struct Controller<'a> {
    scenario: &'a Scenario,
    tree: Result<FormationTree<'a, f64>, lf_core::Error>,
    leader_law: Leader<f64>,
    /// The last sample's measurements, for the estimated parent twist (empty before it).
    previous: Vec<Pose<f64>>,
    commands: Vec<Saturated<f64>>,
    edges: Vec<EdgeState<f64>>,
    target: Pose<f64>,
    safety: Option<Filter>,
}

/// The safety filter's buffers, made once.
#[derive(Debug, Clone)]
struct Filter {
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
pub struct SafetyFrame<'a> {
    /// Robots whose twist the filter changed.
    pub filtered: usize,
    /// Deadlocks declared in this sample (robots stuck for a second).
    pub deadlocks: usize,
    /// The constraints active at the filtered velocities.
    pub constraints: &'a [Constraint],
    /// Robots keeping right to break a deadlock.
    pub breaking: &'a [u32],
}

/// A [`SafetyFrame`] owned: one a sample in a run with `[safety]`.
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
    pub fn copy_from(&mut self, f: &SafetyFrame<'_>) {
        self.filtered = f.filtered as u32;
        self.deadlocks = f.deadlocks as u32;
        self.constraints.clear();
        self.constraints.extend_from_slice(f.constraints);
        self.breaking.clear();
        self.breaking.extend_from_slice(f.breaking);
    }

    /// Borrowed.
    pub fn frame(&self) -> SafetyFrame<'_> {
        SafetyFrame {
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
}

/// The planar part of a body twist in the world frame, for a heading's `(sin, cos)`.
fn to_world(u: &Twist<f64>, (sin, cos): (f64, f64)) -> [f64; 2] {
    [cos * u.vx - sin * u.vy, sin * u.vx + cos * u.vy]
}

/// A world velocity back in the body frame, `ω` kept.
fn to_body(v: [f64; 2], (sin, cos): (f64, f64), omega: f64) -> Twist<f64> {
    Twist::new(cos * v[0] + sin * v[1], -sin * v[0] + cos * v[1], omega)
}

impl<'a> Controller<'a> {
    /// Ready for `scenario`'s first sample.
    pub fn new(scenario: &'a Scenario) -> Self {
        let n = scenario.robots();
        Self {
            scenario,
            tree: FormationTree::new(&scenario.edges),
            leader_law: Leader::new(scenario.leader_gains),
            previous: Vec::with_capacity(n),
            commands: vec![STILL; n],
            edges: vec![EdgeState::default(); n.saturating_sub(1)],
            target: Pose::default(),
            safety: scenario.safety.map(|safety| Filter {
                safety,
                deadlock: Deadlock::new(scenario.period_secs, safety.breaking),
                near: Neighbours::default(),
                positions: vec![[0.0; 2]; n],
                planes: vec![HalfPlane::default(); n.saturating_sub(1)],
                from: vec![0; n.saturating_sub(1)],
                stuck: vec![Stuck::default(); n],
                pairs: Vec::new(),
                law: vec![[0.0; 2]; n],
                solved: vec![[0.0; 2]; n],
                seen: SafetyRecord::default(),
            }),
        }
    }

    /// What the safety filter did in the last sample (empty without `[safety]`).
    pub fn safety(&self) -> SafetyFrame<'_> {
        self.safety
            .as_ref()
            .map_or_else(SafetyFrame::default, |f| f.seen.frame())
    }

    /// One sample at trajectory time `t` (s) from the N measured poses in index order: writes
    /// every robot's saturated command and every edge's state. A refusal names the robot (its
    /// index) and why; the commands are then those of the sample before.
    pub fn step(&mut self, t: f64, measured: &[Pose<f64>]) -> Result<(), (usize, lf_core::Error)> {
        let s = self.scenario;
        let tree = self.tree.map_err(|e| (0, e))?;
        let target = s.path.sample(t);
        self.target = target.pose;
        let estimated = s.parent_twist == ParentTwistFile::Estimated;
        let parent_twist = if estimated {
            ParentTwist::Estimated {
                previous: (!self.previous.is_empty()).then_some(self.previous.as_slice()),
                period_secs: s.period_secs,
            }
        } else {
            ParentTwist::Commanded
        };
        let leader_law = &self.leader_law;
        // The formation's sample without the safety filter: the whole of it without `[safety]`,
        // the nominal commands for the centralized filter.
        let plain = |commands: &mut [Saturated<f64>], edges: &mut [EdgeState<f64>]| {
            tree.step(
                leader_law,
                &s.drive,
                t,
                &target,
                measured,
                parent_twist,
                commands,
                edges,
            )
        };
        let result = match &mut self.safety {
            None => plain(&mut self.commands, &mut self.edges),
            Some(f) => {
                for (q, p) in f.positions.iter_mut().zip(measured) {
                    *q = [p.x, p.y];
                }
                f.seen.clear();
                f.near.update(&f.safety.barrier, &f.positions)?;
                if f.safety.mode == Mode::Centralized {
                    // The nominal commands of the whole formation first, then one QP of all.
                    plain(&mut self.commands, &mut self.edges).map_err(|e| (e.robot, e.error))?;
                    for (i, ((law, u), p)) in f
                        .law
                        .iter_mut()
                        .zip(&self.commands)
                        .zip(measured)
                        .enumerate()
                    {
                        *law = to_world(&u.twist, lf_core::Real::sincos(p.theta));
                        let turned = f
                            .stuck
                            .get(i)
                            .map_or(*law, |st| f.deadlock.nominal(st, *law));
                        if let Some(v) = f.solved.get_mut(i) {
                            *v = turned;
                        }
                    }
                    // The pairs within sensing once, for the QP and for which of them bind.
                    crate::safety::pairs(&f.safety.barrier, &f.near, &f.positions, &mut f.pairs);
                    let out = crate::safety::centralized_qp(&f.pairs, &f.solved).map_err(|_| {
                        (
                            0,
                            lf_core::Error::Invalid("the centralized safety filter failed"),
                        )
                    })?;
                    f.seen.filtered = out.changed as u32;
                    if out.changed > 0 {
                        for pair in &f.pairs {
                            if crate::safety::is_active(pair, &out.velocities) {
                                f.seen.constraints.push(Constraint {
                                    robot: pair.0 as u32,
                                    neighbour: pair.1 as u32,
                                });
                            }
                        }
                    }
                    for (i, st) in f.stuck.iter_mut().enumerate() {
                        let (law, v, asked) = (f.law[i], out.velocities[i], f.solved[i]);
                        let changed = (v[0] - asked[0]).abs() + (v[1] - asked[1]).abs() > 1e-9;
                        if st.is_breaking() {
                            f.seen.breaking.push(i as u32);
                        }
                        f.seen.deadlocks += u32::from(f.deadlock.update(st, law, v, changed));
                    }
                    f.solved = out.velocities;
                    if out.changed == 0 && f.seen.breaking.is_empty() {
                        // Nothing filtered or turned: the nominal pass is the sample (`step` is
                        // `step_shaped` with the identity), bit for bit.
                        return self.finish(estimated, measured, Ok(()));
                    }
                }
                let (barrier, mode, deadlock) = (f.safety.barrier, f.safety.mode, f.deadlock);
                let near = &f.near;
                let (positions, planes, from) = (&f.positions, &mut f.planes, &mut f.from);
                let (solved, stuck, seen) = (&f.solved, &mut f.stuck, &mut f.seen);
                tree.step_shaped(
                    leader_law,
                    &s.drive,
                    t,
                    &target,
                    measured,
                    parent_twist,
                    &mut self.commands,
                    &mut self.edges,
                    |i, _, trig, u| {
                        if mode == Mode::Centralized {
                            return Ok(solved.get(i).map_or(u, |v| to_body(*v, trig, u.omega)));
                        }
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
                            if st.is_breaking() {
                                seen.breaking.push(i as u32);
                            }
                            seen.deadlocks +=
                                u32::from(deadlock.update(st, law, out.velocity, out.active > 0));
                        }
                        if out.active == 0 && turned == law {
                            return Ok(u);
                        }
                        Ok(to_body(out.velocity, trig, u.omega))
                    },
                )
            }
        };
        self.finish(estimated, measured, result.map_err(|e| (e.robot, e.error)))
    }

    /// The end of a sample: the measurements kept for the next one's estimated twist.
    fn finish(
        &mut self,
        estimated: bool,
        measured: &[Pose<f64>],
        result: Result<(), (usize, lf_core::Error)>,
    ) -> Result<(), (usize, lf_core::Error)> {
        if estimated {
            self.previous.clear();
            self.previous.extend_from_slice(measured);
        }
        result
    }

    /// Swaps the last sample's commands and edge states with `commands` and `edges` (resized
    /// to N and N − 1 first): the controller's are then stale until its next sample writes
    /// them whole. For handing a frame to another thread without copying it.
    pub fn swap_outputs(
        &mut self,
        commands: &mut Vec<Saturated<f64>>,
        edges: &mut Vec<EdgeState<f64>>,
    ) {
        commands.resize(self.commands.len(), STILL);
        edges.resize(self.edges.len(), EdgeState::default());
        std::mem::swap(commands, &mut self.commands);
        std::mem::swap(edges, &mut self.edges);
    }

    /// The last sample as a frame at `t`, with `truth` and `measured` the N poses the caller
    /// holds (a real-time loop, knowing no truth, passes its measured poses as both).
    pub fn frame<'f>(
        &'f self,
        t: f64,
        truth: &'f [Pose<f64>],
        measured: &'f [Pose<f64>],
    ) -> Frame<'f> {
        Frame {
            t,
            truth,
            measured,
            target: self.target,
            commands: &self.commands,
            edges: &self.edges,
            safety: self.safety(),
        }
    }

    /// The commands of the last sample, N.
    pub fn commands(&self) -> &[Saturated<f64>] {
        &self.commands
    }

    /// The edge states of the last sample, N − 1.
    pub fn edges(&self) -> &[EdgeState<f64>] {
        &self.edges
    }

    /// The leader's reference at the last sample.
    pub fn target(&self) -> Pose<f64> {
        self.target
    }
}
