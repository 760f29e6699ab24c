//! `lf-foxglove`: a run's log for Foxglove through the official Foxglove SDK, written to an
//! MCAP file, served live on a WebSocket to the Foxglove app, or both, with the same channels.
//!
//! - [`messages`]: the plot channels' message types and the list of channels;
//! - [`scene`]: the 3D panel's bodies, paths, trails and tree (`/tf`, `/scene`);
//! - [`log`]: [`McapLog`], one frame at a time, and [`write_mcap`] for a finished run;
//! - [`live`]: [`Live`], the WebSocket server and its pacing;
//! - [`drive`]: [`DriveLog`], the summary and the log of a real-time run;
//! - [`LogError`]: a live view refused as asked, or a file that could not be written.
//!
//! The channels, their schemas and what each message holds are described in `docs/foxglove.md`.

pub mod drive;
mod error;
pub mod live;
pub mod log;
pub mod messages;
mod scene;

pub use drive::DriveLog;
pub use error::LogError;
pub use live::{Live, LiveOptions};
pub use log::{
    Chunks, Extra, FLUSH_INTERVAL_SECS, McapLog, REAL_TIME_CHUNK_SIZE, chunk_size,
    expected_message_count, flush_stride, scene_stride, write_mcap,
};
pub use messages::{
    CHANNELS, DriveControl, DriveLinks, DriveTiming, Eta, EtaError, FollowerFormation,
    FormationEdge, FormationEdges, FormationSummary, LinkBytes, PLOT_CHANNEL_ROBOTS, Pose2D,
    SAFETY_CHANNEL, SafetyActive, SafetyConstraint, TOPICS, Twist2D, Wheels, nanos, robot_channels,
    topic,
};
