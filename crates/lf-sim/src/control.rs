//! One control sample of a scenario's formation from measured poses: the leader law on the
//! trajectory at `t`, then every follower's law in index order, all through
//! `lf_core::FormationTree::step`. The simulator calls it on its simulated measurements; a
//! real-time loop calls it on the motion capture's. One code path, two clocks.

use crate::scenario::{ParentTwistFile, Scenario};
use lf_core::{EdgeState, FormationTree, Leader, ParentTwist, Pose, Saturated, Trajectory, Twist};

/// A command of zero twist and zero wheel speeds.
pub const STILL: Saturated<f64> = Saturated {
    twist: Twist::new(0.0, 0.0, 0.0),
    wheels: [0.0; 4],
    scale: 1.0,
    acted: false,
};

/// The controller of a scenario's formation; each [`Controller::step`] allocates nothing.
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
        }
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
        let result = tree.step(
            &self.leader_law,
            &s.drive,
            t,
            &target,
            measured,
            parent_twist,
            &mut self.commands,
            &mut self.edges,
        );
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
