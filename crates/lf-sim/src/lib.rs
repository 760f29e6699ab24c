//! `lf-sim`: the deterministic sampled-data simulator of docs/simulation.md, the paper's experiments
//! as scenario files, CSV and MCAP (Foxglove) logs, and the run summary. The `lf` binary is
//! its command-line front end.

mod closest;
pub mod control;
mod csv;
mod error;
pub mod formations;
pub mod grid;
mod metrics;
mod noise;
pub mod safety;
mod scenario;
mod sim;
pub mod sweep;

pub use crate::csv::{COLUMNS, CsvWriter, LONG_COLUMNS, LongCsvWriter, row, write_csv};
pub use closest::Closest;
pub use control::{Constraint, Controller, STILL, SafetyFrame, SafetyRecord};
pub use error::SimError;
pub use metrics::{
    Approach, EdgeSummary, NOISE_RESERVOIR, NoiseSeen, SETTLING_TOLERANCE, Summarizer, Summary,
    desired_follower, desired_pose, follower_in_leader_frame, true_error, true_errors,
};
pub use noise::MotionCapture;
pub use scenario::{
    BUILTIN, FOLLOWER_NAME, FollowerEntry, FollowerFile, FormationFile, GainsFile, LEADER_NAME,
    LeaderFile, MAX_ROBOTS, MAX_SAMPLES, Noise, NoiseFile, OVERRIDES, ParentTwistFile, ProfileFile,
    RobotFile, RunOptions, Safety, SafetyFile, Scenario, ScenarioFile, TrajectoryFile,
    VICON_NAME_LEN, ViconFile,
};
pub use sim::{
    Frame, OwnedFrame, PIPELINE_ROBOTS, Pipelined, Run, Sample, Simulator, Stop, simulate,
    simulate_many, simulate_pipelined,
};
