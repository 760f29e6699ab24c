//! `lf-sim`: the deterministic sampled-data simulator of SPEC §3-§4, the paper's experiments
//! as scenario files, CSV and MCAP (Foxglove) logs, and the run summary. The `lf` binary is
//! its command-line front end.

mod closest;
mod csv;
mod error;
pub mod formations;
pub mod live;
mod mcap_log;
mod metrics;
mod noise;
mod scenario;
mod sim;
pub mod sweep;
mod topology;

pub use crate::csv::{COLUMNS, CsvWriter, LONG_COLUMNS, LongCsvWriter, row, write_csv};
pub use closest::Closest;
pub use error::SimError;
pub use live::{Live, LiveOptions};
pub use mcap_log::{
    CHANNELS, Eta, EtaError, FLUSH_INTERVAL_SECS, FollowerFormation, FormationEdge, FormationEdges,
    FormationSummary, McapLog, PLOT_CHANNEL_ROBOTS, Pose2D, Twist2D, Wheels, chunk_size,
    desired_follower, desired_pose, expected_message_count, flush_stride, nanos, robot_channels,
    scene_stride, write_mcap,
};
pub use metrics::{
    Approach, EdgeSummary, NOISE_RESERVOIR, NoiseSeen, SETTLING_TOLERANCE, Summarizer, Summary,
    follower_in_leader_frame, true_error, true_errors,
};
pub use noise::MotionCapture;
pub use scenario::{
    BUILTIN, FOLLOWER_NAME, FollowerEntry, FollowerFile, FormationFile, GainsFile, LEADER_NAME,
    LeaderFile, MAX_ROBOTS, Noise, NoiseFile, OVERRIDES, ParentTwistFile, ProfileFile, RobotFile,
    RunOptions, Scenario, ScenarioFile, TrajectoryFile,
};
pub use sim::{Frame, Run, Sample, Simulator, Stop, simulate, simulate_many};
