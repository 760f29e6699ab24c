//! `lf-drive`: the real-time loop of the leader-follower controller. Tick k at `t0 + k T`
//! on absolute deadlines; at each tick the newest complete motion-capture frame, one control
//! sample of the formation through the simulator's own [`lf_control::Controller`] (so
//! `lf_core::FormationTree::step`), and each robot's command through its sink (its servo
//! link's SYNC WRITE, or its chip's frame). Safe stops
//! for stale motion capture, signals, failed links and the law's too-close refusal. What it
//! does, and how to wire a lab, is in `docs/real-robots.md`.
//!
//! - [`poses`]: poses in, the newest complete frame ([`PoseSource`], [`PoseSlot`]);
//! - [`peers`]: robots driven by other processes, their twists heard ([`Peers`]);
//! - [`vicon`]: Vicon Tracker's UDP Object Stream received into a slot (its restarts, its
//!   senders);
//! - [`sink`]: commands out, one [`CommandSink`] a robot; [`ServoSink`] its servos straight;
//! - [`chip`]: a robot reached through its chip (`lf-link` frames: twists or poses);
//! - [`link`]: serial links and the servo bring-up (PING, wheel mode, torque);
//! - [`clock`] (`lf-clock`): absolute deadlines; [`timing`]: what each tick measured;
//! - [`drive`]: the loop and its stops.

pub mod chip;
pub mod drive;
pub mod link;
pub mod peers;
pub mod poses;
pub mod sink;
pub mod timing;
pub mod vicon;

pub use chip::{ChipLink, ChipSink, Wire};
pub use drive::{
    DriveOptions, EXIT_SIGINT, EXIT_SIGTERM, Ending, EndingContext, LinkPathError, PARKED_SERVOS,
    Report, ask_realtime, exit_code_of, link_paths, open_robot, open_robots, run, run_with_peers,
    some_link_paths,
};
pub use lf_clock as clock;
pub use lf_control::Observer;
pub use link::{BringUpError, Link, SerialLink, bring_up};
pub use peers::{Heard, Peers};
pub use poses::{
    Counts, HEADING_SLACK_RAD, POSITION_SLACK_M, PoseSlot, PoseSource, Track, Used, Verdict,
    follow, judge, plausible,
};
pub use sink::{Command, CommandSink, Elsewhere, ServoSink};
pub use timing::{TickTiming, Timing};
pub use vicon::{ViconOptions, ViconReceiver, ViconStream};
