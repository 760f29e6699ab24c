//! Scenarios: the file format ([`file`]), the tree of robots it describes ([`topology`]) and
//! its validation into the core's types ([`validated`]). Dependencies point one way:
//! `validated` → `topology` → `file`.

mod file;
mod topology;
mod validated;

pub use file::{
    BUILTIN, FOLLOWER_NAME, FollowerEntry, FollowerFile, FormationFile, GainsFile, LEADER_NAME,
    LeaderFile, MAX_ROBOTS, MAX_SAMPLES, MocapFile, NoiseFile, OVERRIDES, ParentTwistFile,
    ProfileFile, RobotFile, SafetyFile, ScenarioFile, TrajectoryFile,
};
pub use validated::{MOTION_MARGIN, MotionLimits, Noise, RunOptions, Safety, Scenario};
