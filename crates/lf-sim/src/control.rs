//! One control sample of a scenario's formation from measured poses: the leader law on the
//! trajectory at `t`, then every follower's law in index order, all through
//! `lf_core::FormationTree::step`, and with `[safety]` each robot's law's twist through the
//! safety filter between robots before it is saturated (docs/safety.md). The simulator calls
//! it on its simulated measurements; a real-time loop calls it on the motion capture's. One
//! code path, two clocks.

use crate::safety::Mode;
use crate::scenario::{ParentTwistFile, Safety, Scenario};
use lf_core::safety::{HalfPlane, filter};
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
    positions: Vec<[f64; 2]>,
    planes: Vec<HalfPlane<f64>>,
    /// The centralized filter's answer, world frame, one a robot.
    solved: Vec<[f64; 2]>,
    /// Robots whose twist the filter changed in the last sample.
    filtered: usize,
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
                positions: vec![[0.0; 2]; n],
                planes: vec![HalfPlane::default(); n.saturating_sub(1)],
                solved: vec![[0.0; 2]; n],
                filtered: 0,
            }),
        }
    }

    /// Robots whose twist the safety filter changed in the last sample (0 without `[safety]`).
    pub fn filtered(&self) -> usize {
        self.safety.as_ref().map_or(0, |f| f.filtered)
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
                f.filtered = 0;
                if f.safety.mode == Mode::Centralized {
                    // The nominal commands of the whole formation first, then one QP of all.
                    plain(&mut self.commands, &mut self.edges).map_err(|e| (e.robot, e.error))?;
                    let nominal: Vec<[f64; 2]> = self
                        .commands
                        .iter()
                        .zip(measured)
                        .map(|(u, p)| to_world(&u.twist, lf_core::Real::sincos(p.theta)))
                        .collect();
                    let out = crate::safety::filter_all(
                        &f.safety.barrier,
                        Mode::Centralized,
                        &f.positions,
                        &nominal,
                    )
                    .map_err(|_| {
                        (
                            0,
                            lf_core::Error::Invalid("the centralized safety filter failed"),
                        )
                    })?;
                    f.filtered = out.changed;
                    f.solved = out.velocities;
                }
                let (barrier, mode) = (f.safety.barrier, f.safety.mode);
                let (positions, planes, solved) = (&f.positions, &mut f.planes, &f.solved);
                let mut filtered = 0;
                let shaped = tree.step_shaped(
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
                        let own = positions.get(i).copied().unwrap_or_default();
                        let others = positions
                            .iter()
                            .enumerate()
                            .filter(|(j, _)| *j != i)
                            .map(|(_, q)| *q);
                        let k = barrier.constraints(own, others, planes)?;
                        let out = filter(to_world(&u, trig), planes.get(..k).unwrap_or_default());
                        if out.active == 0 {
                            return Ok(u);
                        }
                        filtered += 1;
                        Ok(to_body(out.velocity, trig, u.omega))
                    },
                );
                if mode == Mode::Decentralized {
                    f.filtered = filtered;
                }
                shaped
            }
        };
        if estimated {
            self.previous.clear();
            self.previous.extend_from_slice(measured);
        }
        result.map_err(|e| (e.robot, e.error))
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
