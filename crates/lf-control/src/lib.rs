//! `lf-control`: one control sample of a scenario's formation from measured poses, the same
//! under the simulator's clock (`lf-sim`) and the real-time loop's (`lf-drive`). The scenario
//! (file, tree, validation), the [`Controller`] (the leader law, every follower through
//! `lf_core::FormationTree::step`, the safety filter between robots), and what a sample
//! produced ([`Sample`], [`Stop`]). The kinematics and the laws are `lf-core`'s; this crate
//! knows no clock, no noise and no I/O.

pub mod control;
mod error;
mod filter;
pub mod grid;
mod observe;
pub mod safety;
mod sample;
pub mod scenario;
pub mod simd;

pub use control::{Controller, STILL};
pub use error::ScenarioError;
pub use filter::{Constraint, SafetyRecord, SafetySample};
pub use observe::{Counts, Observer, TickTiming};
pub use sample::{PairSample, Sample, Stop, desired_pose};
pub use scenario::{
    BUILTIN, FOLLOWER_NAME, FollowerEntry, FollowerFile, FormationFile, GainsFile, LEADER_NAME,
    LeaderFile, MAX_ROBOTS, MAX_SAMPLES, MOTION_MARGIN, MocapFile, MotionLimits, Noise, NoiseFile,
    OVERRIDES, ParentTwistFile, ProfileFile, RobotFile, RunOptions, Safety, SafetyFile, Scenario,
    ScenarioFile, TrajectoryFile,
};
