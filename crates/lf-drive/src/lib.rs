//! `lf-drive`: the real-time loop of the leader-follower controller. Tick k at `t0 + k T`
//! on absolute deadlines; at each tick the newest complete motion-capture frame, one control
//! sample of the formation through the simulator's own [`lf_control::Controller`] (so
//! `lf_core::FormationTree::step`), and each robot's SYNC WRITE on its servo link. Safe stops
//! for stale motion capture, signals, failed links and the law's too-close refusal. What it
//! does, and how to wire a lab, is in `docs/real-robots.md`.
//!
//! - [`vicon`]: Vicon Tracker's UDP Object Stream, parsed whole or not at all;
//! - [`mocap`]: the newest complete frame, shared with the receiving thread;
//! - [`link`]: serial links and the servo bring-up (PING, wheel mode, torque);
//! - [`chip`]: a robot reached through its chip (`lf-link` frames: twists or poses);
//! - [`clock`]: absolute deadlines; [`timing`]: what each tick measured;
//! - [`drive`]: the loop and its stops.

pub mod chip;
pub mod clock;
pub mod drive;
pub mod link;
pub mod mocap;
pub mod timing;
pub mod vicon;

pub use chip::{ChipLink, Wire};
pub use drive::{
    DriveOptions, Ending, LinkPathError, Observer, Report, Robot, ask_realtime, link_paths,
    open_robots, run,
};
pub use link::{BringUpError, Link, SerialLink, bring_up};
pub use mocap::{Counts, MocapSlot, ViconOptions, ViconReceiver};
pub use timing::{TickTiming, Timing};
