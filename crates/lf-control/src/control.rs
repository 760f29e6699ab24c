//! One control sample of a scenario's formation from measured poses: the leader law on the
//! trajectory at `t`, then every follower's law in index order, all through
//! `lf_core::FormationTree` (from `crate::simd::LANES_FROM` robots `step_lanes`, every
//! heading's trig first at `crate::simd`'s level, and at AVX2 each depth's followers together
//! in lanes, the same bits), and with `[safety]` each robot's law's
//! twist through the safety filter between robots before it is saturated (docs/safety.md). The simulator calls
//! it on its simulated measurements; a real-time loop calls it on the motion capture's. One
//! code path, two clocks.

use crate::filter::{Filter, SafetySample};
use crate::sample::Sample;
use crate::scenario::{ParentTwistFile, Scenario};
use crate::simd;
use lf_core::{
    EdgeState, FormationTree, LaneRoom, Leader, ParentTwist, Pose, RobotError, SampleInput,
    SampleOutput, Saturated, Trajectory, TrajectorySample, Twist,
};

pub use crate::filter::{Constraint, SafetyRecord};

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
    tree: FormationTree<'a, f64>,
    leader_law: Leader<f64>,
    /// The last sample's measurements, for the estimated parent twist (empty before it).
    previous: Vec<Pose<f64>>,
    commands: Vec<Saturated<f64>>,
    edges: Vec<EdgeState<f64>>,
    target: Pose<f64>,
    safety: Option<Filter>,
    /// Room for each sample's heading trigs, computed first in lanes, and for its walk level
    /// by level (`crate::simd`).
    trig: Vec<(f64, f64)>,
    levels: Vec<u32>,
}

impl<'a> Controller<'a> {
    /// Ready for `scenario`'s first sample; refuses a tree in which a robot's parent does not
    /// come before it (a scenario validated by `ScenarioFile::validate` never has one).
    pub fn new(scenario: &'a Scenario) -> Result<Self, RobotError> {
        let n = scenario.robots();
        let tree = FormationTree::new(&scenario.edges).map_err(|error| RobotError {
            robot: match error {
                lf_core::Error::ParentNotBefore { robot, .. } => robot,
                _ => 0,
            },
            error,
        })?;
        Ok(Self {
            scenario,
            tree,
            leader_law: Leader::new(scenario.leader_gains),
            previous: Vec::with_capacity(n),
            commands: vec![STILL; n],
            edges: vec![EdgeState::default(); n.saturating_sub(1)],
            target: Pose::default(),
            safety: scenario
                .safety
                .map(|safety| Filter::new(safety, scenario.period_secs, n)),
            trig: vec![(0.0, 1.0); n],
            levels: vec![0; lf_core::level_room(n)],
        })
    }

    /// What the safety filter did in the last sample (empty without `[safety]`).
    pub fn safety(&self) -> SafetySample<'_> {
        self.safety
            .as_ref()
            .map_or_else(SafetySample::default, Filter::seen)
    }

    /// One sample at trajectory time `t` (s) from the N measured poses in index order: writes
    /// every robot's saturated command and every edge's state. A refusal names the robot (its
    /// index) and why; the commands and edge states are then partly this sample's and partly
    /// the one's before (which robots' depends on the path the sample took), not to be sent:
    /// the simulator stops there, the real-time loop stops its robots.
    pub fn step(&mut self, t: f64, measured: &[Pose<f64>]) -> Result<(), RobotError> {
        let target = self.scenario.path.sample(t);
        self.step_with(t, &target, measured)
    }

    /// [`Controller::step`] with the leader's reference at `t` given: `target` is what
    /// `scenario.path.sample(t)` returns, computed once for many runs of one scenario (a
    /// sweep's runs share their path's samples).
    pub fn step_toward(
        &mut self,
        t: f64,
        target: &TrajectorySample<f64>,
        measured: &[Pose<f64>],
    ) -> Result<(), RobotError> {
        self.step_with(t, target, measured)
    }

    /// The body of [`Controller::step`] and [`Controller::step_toward`], inlined into each
    /// with `simd::step`: one out-of-line body called from both cost a single run 1.5 % more
    /// instructions (callgrind), `simd::step` no longer inlined and the reference passed
    /// through memory.
    #[inline(always)]
    fn step_with(
        &mut self,
        t: f64,
        target: &TrajectorySample<f64>,
        measured: &[Pose<f64>],
    ) -> Result<(), RobotError> {
        let s = self.scenario;
        self.target = target.pose;
        let estimated = s.parent_twist == ParentTwistFile::Estimated;
        let input = SampleInput {
            leader: &self.leader_law,
            drive: &s.drive,
            t,
            target,
            measured,
            parent_twist: if estimated {
                ParentTwist::Estimated {
                    previous: (!self.previous.is_empty()).then_some(self.previous.as_slice()),
                    period_secs: s.period_secs,
                }
            } else {
                ParentTwist::Commanded
            },
        };
        let (commands, states) = (&mut self.commands, &mut self.edges);
        let result = match &mut self.safety {
            None => simd::step(
                &self.tree,
                &input,
                LaneRoom {
                    trig: &mut self.trig,
                    levels: Some(&mut self.levels),
                },
                SampleOutput { commands, states },
                |_, _, _, u| Ok(u),
            ),
            Some(filter) => filter.step(&self.tree, &input, commands, states),
        };
        if estimated {
            self.previous.clear();
            self.previous.extend_from_slice(measured);
        }
        result
    }

    /// [`Controller::step`] where `given[i] = Some(u)` replaces robot `i`'s law's twist by `u`
    /// (before it is saturated): a robot driven by another process, its twist as that process
    /// sent it, which its children then feed forward. With `[safety]` (the filter's own
    /// problems shape every twist) or an estimated parent twist (children do not feed forward
    /// commands), `given` is not used.
    pub fn step_given(
        &mut self,
        t: f64,
        measured: &[Pose<f64>],
        given: &[Option<Twist<f64>>],
    ) -> Result<(), RobotError> {
        let estimated = self.scenario.parent_twist == ParentTwistFile::Estimated;
        if self.safety.is_some() || estimated || given.iter().all(Option::is_none) {
            return self.step(t, measured);
        }
        let s = self.scenario;
        let target = s.path.sample(t);
        self.target = target.pose;
        let input = SampleInput {
            leader: &self.leader_law,
            drive: &s.drive,
            t,
            target: &target,
            measured,
            parent_twist: ParentTwist::Commanded,
        };
        let output = SampleOutput {
            commands: &mut self.commands,
            states: &mut self.edges,
        };
        simd::step(
            &self.tree,
            &input,
            LaneRoom {
                trig: &mut self.trig,
                levels: Some(&mut self.levels),
            },
            output,
            |robot, _, _, law| Ok(given.get(robot).copied().flatten().unwrap_or(law)),
        )
    }

    /// Swaps the last sample's commands and edge states with `commands` and `edges` (resized
    /// to N and N − 1 first): the controller's are then stale until its next sample writes
    /// them whole. For handing a sample to another thread without copying it.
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

    /// The last sample at `t`, with `truth` and `measured` the N poses the caller
    /// holds (a real-time loop, knowing no truth, passes its measured poses as both).
    pub fn sample<'f>(
        &'f self,
        t: f64,
        truth: &'f [Pose<f64>],
        measured: &'f [Pose<f64>],
    ) -> Sample<'f> {
        Sample {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn experiment1() -> Scenario {
        Scenario::builtin("experiment1")
            .expect("built in")
            .expect("valid")
    }

    #[test]
    fn a_robot_given_its_own_command_changes_nothing_bit_for_bit() {
        let s = experiment1();
        let mut alone = Controller::new(&s).expect("controller");
        alone.step(0.5, &s.starts).expect("step");
        let own = alone.commands()[0];
        assert!(!own.acted, "an unsaturated command saturates to itself");
        let mut given = Controller::new(&s).expect("controller");
        given
            .step_given(0.5, &s.starts, &[Some(own.twist), None])
            .expect("step");
        assert_eq!(given.commands(), alone.commands());
        assert_eq!(given.edges(), alone.edges());
    }

    #[test]
    fn a_followers_feed_forward_is_the_given_twist_of_its_parent() {
        let s = experiment1();
        let mut alone = Controller::new(&s).expect("controller");
        alone.step(0.5, &s.starts).expect("step");
        let mut given = Controller::new(&s).expect("controller");
        let still = Twist::new(0.0, 0.0, 0.0);
        given
            .step_given(0.5, &s.starts, &[Some(still), None])
            .expect("step");
        assert_eq!(given.commands()[0].twist, still);
        // The follower's η and e are the same (same poses); the parent's twist it feeds forward
        // is the given one: a rigid body turns with its parent, η̇*'s θ rate is the parent's ω.
        let (g, a) = (given.edges()[0], alone.edges()[0]);
        assert_eq!((g.relative, g.error), (a.relative, a.error));
        assert_eq!(g.reference.eta_rate.theta_f, still.omega);
        assert_ne!(a.reference.eta_rate.theta_f, 0.0);
        assert_ne!(given.commands()[1].twist, alone.commands()[1].twist);
    }
}
