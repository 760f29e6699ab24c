//! `lf-sim`: the deterministic sampled-data simulator of SPEC §3-§4, the paper's experiments
//! as scenario files, CSV and MCAP (Foxglove) logs, and the run summary. The `lf` binary is
//! its command-line front end.

mod csv;
mod error;
pub mod foxglove;
mod mcap_log;
mod metrics;
mod noise;
mod scenario;
mod sim;

pub use crate::csv::{COLUMNS, CsvWriter, row, write_csv};
pub use error::SimError;
pub use mcap_log::{
    CHANNELS, ErrorMsg, EtaMsg, FormationMsg, McapLog, Pose2D, TwistMsg, WheelsMsg,
    desired_follower, expected_message_count, scene_stride, write_mcap,
};
pub use metrics::{SETTLING_TOLERANCE, Summarizer, Summary, follower_in_leader_frame};
pub use noise::MotionCapture;
pub use scenario::{
    BUILTIN, FollowerFile, FormationFile, GainsFile, LeaderFile, Noise, NoiseFile, OVERRIDES,
    ProfileFile, RobotFile, Scenario, ScenarioFile, TrajectoryFile,
};
pub use sim::{Run, Sample, Simulator, Stop, simulate, simulate_many};
