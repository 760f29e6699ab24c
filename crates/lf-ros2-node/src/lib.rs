//! `lf-ros2-node`: leader-follower on the ROS 2 graph, over DDS (`ros2-client` on RustDDS:
//! pure Rust, no ROS installation, no C DDS). It plugs into `lf-drive`'s loop through its two
//! seams, so `lf drive --ros2` runs the same loop and the same `Controller` as the Vicon path:
//!
//! - [`graph`]: the node (`lf_drive`, or `lf_drive_<robot>` with `--only`), its domain
//!   (`ROS_DOMAIN_ID`, `--ros2-domain`) and localhost-only discovery;
//! - where poses come from (`pose:`, `tf:`, `named:`) and where commands go (`twist:`,
//!   `twist_stamped:`), with `{robot}` in a topic: `lf_ros2::topics`, which needs no DDS;
//! - [`poses`]: the mocap topics received into a [`lf_drive::PoseSource`];
//! - [`cmd`]: a robot's `cmd_vel` as a [`lf_drive::CommandSink`];
//! - [`report`]: `/diagnostics` once a second and each follower's `desired_pose`;
//! - [`peers`] and [`start`]: one process a robot (`--only`): the parents' twists heard on
//!   their cmd_vel, and one start for every process on `/lf/start`;
//! - [`lab`]: the emulated ROS 2 lab of `lf plant --ros2` (bases taking `cmd_vel`, mocap
//!   poses out).
//!
//! DDS names: the ROS topic `/a/b` is the DDS topic `rt/a/b`, the type `pkg/msg/T` is
//! `pkg::msg::dds_::T_`, payloads plain CDR. `docs/ros2.md` has the topics, types, QoS and
//! frames.

pub mod cmd;
pub mod graph;
pub mod lab;
pub mod peers;
pub mod poses;
pub mod report;
pub mod start;

pub use cmd::TwistSink;
pub use graph::{Graph, Ros2Error};
pub use lab::Ros2Lab;
pub use lf_ros2::topics::{CmdSpec, PoseSpec};
pub use peers::HeardTwists;
pub use poses::{PoseWatch, Ros2Poses};
pub use report::Report;
