//! N robots in a formation tree (docs/formations.md), the paper's "generalization for the case of n
//! agents": robot 0 tracks the trajectory with the leader law, every other robot `i` runs the
//! follower law (6)-(7) with its parent `p(i) < i` in the role of the leader. The two-robot
//! pair of the paper is the tree with one edge.

use crate::error::{Error, positive};
use crate::follower::Follower;
use crate::lanes::Lanes;
use crate::leader::Leader;
use crate::mecanum::{Drive, Saturated};
use crate::model::sinc;
use crate::reference::{Formation, Reference};
use crate::trajectory::TrajectorySample;
use crate::types::{Pose, Real, Relative, Twist, WorldVelocity, lit};
use crate::wrap_angle;

/// One follower's edge of the tree: the robot it follows, its law (gains and minimum
/// distance) and the reference it holds to that parent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge<T> {
    parent: usize,
    follower: Follower<T>,
    formation: Formation<T>,
}

impl<T: Real> Edge<T> {
    /// An edge to robot `parent`. Its law and reference are validated by their own
    /// constructors; [`FormationTree::new`] checks that the parent comes before the robot.
    pub fn new(parent: usize, follower: Follower<T>, formation: Formation<T>) -> Self {
        Self {
            parent,
            follower,
            formation,
        }
    }

    /// The parent's index `p(i)`.
    pub fn parent(&self) -> usize {
        self.parent
    }

    /// The follower law of this edge.
    pub fn follower(&self) -> &Follower<T> {
        &self.follower
    }

    /// The reference this edge holds (Theorem 2, Corollary 4 or time-varying).
    pub fn formation(&self) -> &Formation<T> {
        &self.formation
    }
}

/// What one edge's law computed in a sample, for diagnostics and logs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EdgeState<T> {
    /// `η` of the parent and the follower, from the measured poses, eq. (2).
    pub relative: Relative<T>,
    /// The reference `η*`, `η̇*` the law was given.
    pub reference: Reference<T>,
    /// `e = η − η*`, angles wrapped to `(−π, π]`.
    pub error: Relative<T>,
}

/// Which twist of its parent a follower feeds forward through `A u_{p(i)}` in eq. (6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParentTwist<'a, T> {
    /// The parent's saturated command of this sample (docs/formations.md): robots share commands, and
    /// the closed loop of every edge is exactly `ė = −K e`, eq. (9).
    Commanded,
    /// Robots that do not share commands: the parent's twist estimated from its last two
    /// measured poses by [`twist_estimate`], zero at the first sample (`previous: None`).
    /// The linearization is then only approximate: the estimate lags one sample and carries
    /// the measurement noise divided by the period.
    Estimated {
        /// The measured poses of the previous sample, all robots, or `None` at the first.
        previous: Option<&'a [Pose<T>]>,
        /// The sampling period, s (`> 0`).
        period_secs: T,
    },
}

/// The control law refused a sample of robot `robot`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotError {
    /// Index of the robot whose law refused (0 is the leader).
    pub robot: usize,
    /// Why.
    pub error: Error,
}

impl core::fmt::Display for RobotError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "robot {}: {}", self.robot, self.error)
    }
}

impl core::error::Error for RobotError {}

/// The body twist that carried a robot from `previous` to `current` in `period_secs`, if it
/// was held constant: `advance` of eq. (1) inverted. With `Δθ = wrap(θ₁ − θ₀)`, the
/// displacement is the body velocity rotated to the mid-heading `θ₀ + Δθ/2` and scaled by
/// `h · sinc(Δθ/2)`, so `u = R(θ₀ + Δθ/2)ᵀ Δp / (h sinc(Δθ/2))`, `ω = Δθ / h`.
#[inline]
pub fn twist_estimate<T: Real>(previous: &Pose<T>, current: &Pose<T>, period_secs: T) -> Twist<T> {
    let turn = wrap_angle(current.theta - previous.theta);
    let k = period_secs * sinc(turn * lit(0.5));
    WorldVelocity::new(
        (current.x - previous.x) / k,
        (current.y - previous.y) / k,
        turn / period_secs,
    )
    .to_body(previous.theta + turn * lit(0.5))
}

/// A validated formation tree over caller-owned edges: `edges[i − 1]` is robot `i`'s edge,
/// robot 0 is the leader. Holds a borrow only; no allocation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FormationTree<'a, T> {
    edges: &'a [Edge<T>],
}

/// The leader's command of a sample: its law, `shape`d (as robot 0) and saturated, from its
/// measured pose and heading trig. One function for the walk robot after robot and the walk
/// level by level.
#[inline(always)]
pub(crate) fn leader_command<T: Real>(
    input: &SampleInput<'_, T>,
    pose: &Pose<T>,
    trig: (T, T),
    mut shape: impl FnMut(usize, &Pose<T>, (T, T), Twist<T>) -> Result<Twist<T>, Error>,
) -> Result<Saturated<T>, Error> {
    input
        .leader
        .control_trig(pose, trig, input.target)
        .and_then(|u| shape(0, pose, trig, u))
        .and_then(|u| input.drive.apply(&u))
}

fn at<'s, U>(slice: &'s [U], i: usize, what: &'static str, n: usize) -> Result<&'s U, Error> {
    slice.get(i).ok_or(Error::WrongLength {
        what,
        expected: n,
        got: slice.len(),
    })
}

fn length<U>(slice: &[U], what: &'static str, expected: usize) -> Result<(), Error> {
    if slice.len() == expected {
        Ok(())
    } else {
        Err(Error::WrongLength {
            what,
            expected,
            got: slice.len(),
        })
    }
}

impl<'a, T: Real> FormationTree<'a, T> {
    /// Validates the tree once: every robot's parent comes before it (`p(i) < i`), which
    /// also rules out self-loops and cycles.
    pub fn new(edges: &'a [Edge<T>]) -> Result<Self, Error> {
        for (i, e) in edges.iter().enumerate() {
            if e.parent > i {
                return Err(Error::ParentNotBefore {
                    robot: i + 1,
                    parent: e.parent,
                });
            }
        }
        Ok(Self { edges })
    }

    /// Number of robots `N` (the leader and one per edge).
    pub fn robots(&self) -> usize {
        self.edges.len() + 1
    }

    /// The edges, `edges()[i − 1]` for robot `i`.
    pub fn edges(&self) -> &'a [Edge<T>] {
        self.edges
    }

    /// The parent of robot `robot`, `None` for the leader (or an index out of range).
    pub fn parent(&self, robot: usize) -> Option<usize> {
        robot
            .checked_sub(1)
            .and_then(|i| self.edges.get(i))
            .map(|e| e.parent)
    }

    /// One control sample of the whole formation, steps 2-3 of the loop in docs/formations.md:
    /// `u_0` from the leader law on the measured pose of robot 0, then for `i = 1 … N−1` in
    /// index order the edge reference from the measured heading of `p(i)` and the `ω` of its
    /// twist, and `u_i` by eq. (6)-(7) from the measured poses of `p(i)` and `i`; every command
    /// driven through `input.drive` (saturated). Writes the N commands and the N − 1 edge
    /// states into the caller's slices; the first refusal stops the sample and names the robot.
    #[inline]
    pub fn step(
        &self,
        input: &SampleInput<'_, T>,
        output: SampleOutput<'_, T>,
    ) -> Result<(), RobotError> {
        self.step_shaped(input, output, |_, _, _, u| Ok(u))
    }

    /// [`FormationTree::step`] with `shape(robot, measured pose, (sin θ, cos θ), twist)` applied
    /// to each robot's law's twist before it is saturated (the safety filter between robots,
    /// docs/safety.md); its children then feed forward the shaped, saturated command. `step`
    /// is this with the identity.
    #[inline]
    pub fn step_shaped(
        &self,
        input: &SampleInput<'_, T>,
        output: SampleOutput<'_, T>,
        shape: impl FnMut(usize, &Pose<T>, (T, T), Twist<T>) -> Result<Twist<T>, Error>,
    ) -> Result<(), RobotError> {
        self.walk(input, None, output, shape)
    }

    /// The sample, over the heading trigs of `prepared` where given.
    #[inline(always)]
    fn walk(
        &self,
        input: &SampleInput<'_, T>,
        prepared: Option<Prepared<'_, T>>,
        output: SampleOutput<'_, T>,
        mut shape: impl FnMut(usize, &Pose<T>, (T, T), Twist<T>) -> Result<Twist<T>, Error>,
    ) -> Result<(), RobotError> {
        let SampleOutput { commands, states } = output;
        let n = self.robots();
        let on = |robot: usize| move |error: Error| RobotError { robot, error };
        check(input, n, commands, states).map_err(on(0))?;
        let leader_pose = at(input.measured, 0, "measured poses", n).map_err(on(0))?;
        // Each robot's heading trig is needed by its own edge and by its children's: kept for
        // the leader and for the robot just done (a chain's or a row's next parent), so the
        // pair computes two sincos a sample instead of three. The same calls, the same bits.
        let leader_trig = match prepared.and_then(|p| p.trig.first()) {
            Some(&trig) => trig,
            None => leader_pose.theta.sincos(),
        };
        let u0 = leader_command(input, leader_pose, leader_trig, &mut shape).map_err(on(0))?;
        if let Some(slot) = commands.first_mut() {
            *slot = u0;
        }
        let mut walk = Walk {
            input,
            n,
            leader_trig,
            last: (0, leader_trig),
            prepared,
        };
        for (i, (edge, state)) in self.edges.iter().zip(states.iter_mut()).enumerate() {
            let robot = i + 1;
            walk.edge(robot, edge, commands, state, &mut shape)
                .map_err(on(robot))?;
        }
        Ok(())
    }
}

/// What [`FormationTree::step_lanes`] computes before the walk: every measured heading's
/// `(sin θ, cos θ)`.
#[derive(Debug, Clone, Copy)]
struct Prepared<'s, T> {
    trig: &'s [(T, T)],
}

/// The caller's room for what [`FormationTree::step_lanes`] computes before the walk.
#[derive(Debug)]
pub struct LaneRoom<'a> {
    /// N entries: each measured heading's `(sin θ, cos θ)`.
    pub trig: &'a mut [(f64, f64)],
    /// [`level_room`](crate::level_room)`(N)` entries of scratch for the walk level by level,
    /// each depth's followers in lanes. `None`: the walk goes robot after robot (faster in
    /// two-lane registers: BENCHMARKS.md, "Level by level").
    pub levels: Option<&'a mut [u32]>,
}

impl FormationTree<'_, f64> {
    /// [`FormationTree::step_shaped`] with every measured heading's `(sin θ, cos θ)` computed
    /// first, `L::WIDTH` robots at a time ([`crate::batch::heading_trig`]) into the caller's
    /// `room`, then the walk down the tree over them: with room for `levels`, level by level,
    /// `L::WIDTH` followers of one depth at a time in lanes (their geometry, reference, law
    /// and saturation), else robot after robot. The same refusals as `step_shaped`, and for an
    /// accepted sample the same bits, at every width: a sample the lanes would refuse anywhere
    /// is walked again robot after robot, which names the refusal (a refused sample's outputs
    /// are partly written, and not the same robots' on every path). A caller that compiles
    /// this for a wider instruction set (AVX2, chosen at run time) gets wider registers.
    /// `shape` is a `Fn`: the level walk calls it in level order, and a sample walked again
    /// calls it again.
    #[inline(always)]
    pub fn step_lanes<L: Lanes>(
        &self,
        input: &SampleInput<'_, f64>,
        room: LaneRoom<'_>,
        output: SampleOutput<'_, f64>,
        shape: impl Fn(usize, &Pose<f64>, (f64, f64), Twist<f64>) -> Result<Twist<f64>, Error>,
    ) -> Result<(), RobotError> {
        let on_0 = |error| RobotError { robot: 0, error };
        let LaneRoom { trig, levels } = room;
        let n = self.robots();
        length(trig, "heading trigs", n).map_err(on_0)?;
        if let Some(levels) = &levels {
            length(levels, "level room", crate::level_room(n)).map_err(on_0)?;
        }
        crate::batch::heading_trig::<L>(input.measured, trig);
        let SampleOutput { commands, states } = output;
        if let Some(levels) = levels {
            let done = crate::levels::walk_levels::<L>(
                self, input, trig, levels, commands, states, &shape,
            );
            if done.is_some() {
                return Ok(());
            }
        }
        let prepared = Prepared { trig };
        self.walk_over(input, prepared, SampleOutput { commands, states }, &shape)
    }

    /// The walk over computed heading trigs. Not inlined: once a sample, and so a caller that
    /// compiles `step_lanes` for AVX2 (in a function with that target feature) does not carry
    /// the walk with it, which ran slower so compiled.
    #[inline(never)]
    fn walk_over(
        &self,
        input: &SampleInput<'_, f64>,
        prepared: Prepared<'_, f64>,
        output: SampleOutput<'_, f64>,
        shape: impl FnMut(usize, &Pose<f64>, (f64, f64), Twist<f64>) -> Result<Twist<f64>, Error>,
    ) -> Result<(), RobotError> {
        self.walk(input, Some(prepared), output, shape)
    }
}

/// What one sample of a formation tree reads.
#[derive(Debug, Clone, Copy)]
pub struct SampleInput<'a, T> {
    /// The leader's law.
    pub leader: &'a Leader<T>,
    /// Every robot's base and wheel limit (the saturation).
    pub drive: &'a Drive<T>,
    /// Trajectory time `t`, s.
    pub t: T,
    /// The leader's reference `ξ_0*(t)`.
    pub target: &'a TrajectorySample<T>,
    /// The N measured poses, robot index order.
    pub measured: &'a [Pose<T>],
    /// Where each follower's parent twist comes from.
    pub parent_twist: ParentTwist<'a, T>,
}

/// What one sample of a formation tree writes.
#[derive(Debug)]
pub struct SampleOutput<'a, T> {
    /// The N saturated commands, robot index order.
    pub commands: &'a mut [Saturated<T>],
    /// The N − 1 edge states (`states[i − 1]` for robot `i`).
    pub states: &'a mut [EdgeState<T>],
}

/// The lengths and values a sample of `n` robots needs before anything is computed.
fn check<T: Real>(
    input: &SampleInput<'_, T>,
    n: usize,
    commands: &[Saturated<T>],
    states: &[EdgeState<T>],
) -> Result<(), Error> {
    crate::error::finite(input.t, "time")?;
    length(input.measured, "measured poses", n)?;
    length(commands, "commands", n)?;
    length(states, "edge states", n - 1)?;
    if let ParentTwist::Estimated {
        previous,
        period_secs,
    } = input.parent_twist
    {
        positive(period_secs, "period")?;
        if let Some(p) = previous {
            length(p, "previous measured poses", n)?;
        }
    }
    Ok(())
}

/// One sample's walk down the tree: its inputs, and the heading trig kept for the leader and
/// for the robot just done.
struct Walk<'s, 'a, T> {
    input: &'s SampleInput<'a, T>,
    n: usize,
    leader_trig: (T, T),
    last: (usize, (T, T)),
    /// What [`FormationTree::step_lanes`] computed first.
    prepared: Option<Prepared<'s, T>>,
}

impl<T: Real> Walk<'_, '_, T> {
    /// Robot `robot`'s edge: the reference, the law's twist shaped and driven (written to
    /// `commands[robot]`), the edge state (to `state`). Always inlined: with a walk for one
    /// robot at a time and one over computed trigs, the compiler stopped inlining it into the
    /// pair's sample (+2 % instructions). Written in place, not returned: a returned
    /// `Result<(Saturated, EdgeState), Error>` is laid out around `Saturated::acted`'s niche at
    /// odd offsets, and its copies read 16 bytes across two stores, which the store buffer
    /// cannot forward (a tenth of experiment 1's control step under perf).
    #[inline(always)]
    fn edge(
        &mut self,
        robot: usize,
        edge: &Edge<T>,
        commands: &mut [Saturated<T>],
        state: &mut EdgeState<T>,
        shape: &mut impl FnMut(usize, &Pose<T>, (T, T), Twist<T>) -> Result<Twist<T>, Error>,
    ) -> Result<(), Error> {
        let (input, n) = (self.input, self.n);
        let p = edge.parent;
        let parent_pose = at(input.measured, p, "measured poses", n)?;
        let own = at(input.measured, robot, "measured poses", n)?;
        let u_parent = match input.parent_twist {
            ParentTwist::Commanded => at(commands, p, "commands", n)?.twist,
            ParentTwist::Estimated {
                previous: Some(prev),
                period_secs,
            } => twist_estimate(
                at(prev, p, "previous measured poses", n)?,
                parent_pose,
                period_secs,
            ),
            ParentTwist::Estimated { previous: None, .. } => {
                Twist::new(T::zero(), T::zero(), T::zero())
            }
        };
        let reference = edge
            .formation
            .reference(input.t, parent_pose.theta, u_parent.omega);
        // One test of `prepared` an edge: the firmware's walk (without) compiles as before.
        let prepared = self
            .prepared
            .and_then(|prepared| Some((*prepared.trig.get(p)?, *prepared.trig.get(robot)?)));
        let (parent_trig, own_trig) = match prepared {
            Some(both) => both,
            None => {
                let parent_trig = match p {
                    0 => self.leader_trig,
                    _ if p == self.last.0 => self.last.1,
                    _ => parent_pose.theta.sincos(),
                };
                let own_trig = own.theta.sincos();
                self.last = (robot, own_trig);
                (parent_trig, own_trig)
            }
        };
        let step = edge.follower.step_trig(
            parent_pose,
            parent_trig,
            own,
            own_trig,
            &u_parent,
            &reference,
        )?;
        let u = input
            .drive
            .apply(&shape(robot, own, own_trig, step.twist)?)?;
        *state = EdgeState {
            relative: step.relative,
            reference,
            error: step.error,
        };
        if let Some(slot) = commands.get_mut(robot) {
            *slot = u;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::follower::Gains;
    use crate::leader::LeaderGains;
    use crate::mecanum::{AX12W_NO_LOAD_SPEED, Mecanum};
    use crate::trajectory::{Circle, Trajectory};
    use approx::assert_abs_diff_eq;

    const TOL: f64 = 1e-12;

    fn edge(parent: usize) -> Edge<f64> {
        Edge::new(
            parent,
            Follower::new(Gains::paper(), 0.05).unwrap(),
            Formation::rigid_body(0.35, 0.0).unwrap(),
        )
    }

    fn drive() -> Drive<f64> {
        Drive::new(Mecanum::paper(), Some(AX12W_NO_LOAD_SPEED)).unwrap()
    }

    #[test]
    fn parents_must_come_first() {
        let good = [edge(0), edge(0), edge(1)];
        let tree = FormationTree::new(&good).unwrap();
        assert_eq!(
            (tree.robots(), tree.parent(3), tree.parent(0)),
            (4, Some(1), None)
        );
        // Robot 2 following itself, and robot 1 following robot 2.
        assert_eq!(
            FormationTree::new(&[edge(0), edge(2)]),
            Err(Error::ParentNotBefore {
                robot: 2,
                parent: 2
            })
        );
        assert_eq!(
            FormationTree::new(&[edge(2), edge(0)]),
            Err(Error::ParentNotBefore {
                robot: 1,
                parent: 2
            })
        );
    }

    #[test]
    fn one_edge_is_the_paper_pair() {
        // The tree with one edge computes exactly what the leader law and `Follower::step`
        // give by hand, in the same order (docs/simulation.md), bit for bit.
        let edges = [edge(0)];
        let tree = FormationTree::new(&edges).unwrap();
        let leader = Leader::new(LeaderGains::paper());
        let target = Circle::paper().sample(1.3);
        let measured = [
            Pose::new(0.46, -0.027, -0.3909),
            Pose::new(0.349, -0.297, -0.7115),
        ];
        let mut commands = [Saturated {
            twist: Twist::default(),
            wheels: [0.0; 4],
            scale: 1.0,
            acted: false,
        }; 2];
        let mut states = [EdgeState::default()];
        tree.step(
            &SampleInput {
                leader: &leader,
                drive: &drive(),
                t: 1.3,
                target: &target,
                measured: &measured,
                parent_twist: ParentTwist::Commanded,
            },
            SampleOutput {
                commands: &mut commands,
                states: &mut states,
            },
        )
        .unwrap();
        let u_l = drive()
            .apply(&leader.control(&measured[0], &target).unwrap())
            .unwrap();
        let r = Formation::rigid_body(0.35, 0.0).unwrap().reference(
            1.3,
            measured[0].theta,
            u_l.twist.omega,
        );
        let s = edges[0]
            .follower()
            .step(&measured[0], &measured[1], &u_l.twist, &r)
            .unwrap();
        assert_eq!(commands[0], u_l);
        assert_eq!(commands[1], drive().apply(&s.twist).unwrap());
        assert_eq!(states[0].error, s.error);
        assert_eq!(states[0].reference, r);
    }

    #[test]
    fn a_refusal_names_the_robot_and_lengths_are_checked() {
        let edges = [edge(0), edge(1)];
        let tree = FormationTree::new(&edges).unwrap();
        let leader = Leader::new(LeaderGains::paper());
        let target = Circle::paper().sample(0.0);
        // Robot 2 sits 1 cm from robot 1: its law refuses.
        let measured = [
            Pose::new(0.0, 0.7, 0.0),
            Pose::new(-0.35, 0.7, 0.0),
            Pose::new(-0.36, 0.7, 0.0),
        ];
        let mut commands = [Saturated {
            twist: Twist::default(),
            wheels: [0.0; 4],
            scale: 1.0,
            acted: false,
        }; 3];
        let mut states = [EdgeState::default(); 2];
        let err = tree
            .step(
                &SampleInput {
                    leader: &leader,
                    drive: &drive(),
                    t: 0.0,
                    target: &target,
                    measured: &measured,
                    parent_twist: ParentTwist::Commanded,
                },
                SampleOutput {
                    commands: &mut commands,
                    states: &mut states,
                },
            )
            .unwrap_err();
        assert_eq!(err.robot, 2);
        assert!(matches!(err.error, Error::TooClose { .. }));
        let short = tree.step(
            &SampleInput {
                leader: &leader,
                drive: &drive(),
                t: 0.0,
                target: &target,
                measured: &measured[..2],
                parent_twist: ParentTwist::Commanded,
            },
            SampleOutput {
                commands: &mut commands,
                states: &mut states,
            },
        );
        assert_eq!(
            short.unwrap_err().error,
            Error::WrongLength {
                what: "measured poses",
                expected: 3,
                got: 2
            }
        );
    }

    #[test]
    fn the_estimate_inverts_a_held_twist() {
        // `advance` then `twist_estimate` gives the held twist back, turning or not.
        for u in [
            Twist::new(0.2, -0.1, 0.0),
            Twist::new(0.2, -0.1, 0.8),
            Twist::new(0.0, 0.0, -3.0),
        ] {
            let p0 = Pose::new(0.3, -0.2, 2.9);
            let p1 = p0.advance(&u, 0.117);
            let e = twist_estimate(&p0, &p1, 0.117);
            assert_abs_diff_eq!(e.to_vector(), u.to_vector(), epsilon = TOL);
        }
    }
}
