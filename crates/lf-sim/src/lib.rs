//! `lf-sim`: the deterministic sampled-data simulator of docs/simulation.md, the paper's experiments
//! as scenario files, CSV and MCAP (Foxglove) logs, and the run summary. The `lf` binary is
//! its command-line front end.

mod closest;
mod csv;
pub mod formations;
mod metrics;
mod noise;
mod normal;
mod sim;
mod stream;
pub mod sweep;

// The control sample and the scenario are lf-control's, shared with the real-time loop; they
// are re-exported here so that a user of the simulator needs one crate.
pub use lf_control::{control, grid, safety, scenario, simd};

pub use crate::csv::{COLUMNS, CsvWriter, LONG_COLUMNS, LongCsvWriter, row, write_csv};
pub use closest::Closest;
pub use lf_control::{
    BUILTIN, FOLLOWER_NAME, FollowerEntry, FollowerFile, FormationFile, GainsFile, LEADER_NAME,
    LeaderFile, MAX_ROBOTS, MAX_SAMPLES, MOTION_MARGIN, MocapFile, MotionLimits, Noise, NoiseFile,
    OVERRIDES, ParentTwistFile, ProfileFile, RobotFile, RunOptions, Safety, SafetyFile, Scenario,
    ScenarioFile, TrajectoryFile,
};
pub use lf_control::{
    Constraint, Controller, PairSample, STILL, SafetyRecord, SafetySample, Sample, ScenarioError,
    Stop,
};
pub use metrics::{
    Approach, EdgeSummary, NOISE_RESERVOIR, NoiseSeen, Poses, SETTLING_TOLERANCE, SafetySeen,
    Summarizer, Summary, Worst, desired_follower, desired_pose, follower_in_leader_frame,
    true_error, true_errors,
};
pub use noise::MotionCapture;
pub use normal::standard_normal;
pub use sim::{
    OwnedSample, PIPELINE_ROBOTS, Pipelined, Run, Simulator, simulate, simulate_many,
    simulate_pipelined,
};
pub use stream::CaptureStream;
