//! `lf-ros2`: the controller on ROS 2's terms. The messages it reads and writes
//! ([`msg`]: `geometry_msgs`, `tf2_msgs`, their `.msg` definitions), plain CDR as ROS 2's
//! middlewares carry them ([`cdr`]), and rosbag2 bags with MCAP storage ([`bag`]; a run's,
//! [`RunBag`]) that `ros2 bag`, rosbags and Foxglove open, and the flags' names for where
//! poses come from and commands go ([`topics`]: `pose:`, `tf:`, `named:`; `twist:`,
//! `twist_stamped:`). `docs/ros2.md` has the topics, types and frames.

pub mod bag;
pub mod cdr;
pub mod msg;
mod run;
pub mod topics;

pub use bag::{Bag, BagError, Topic, is_topic_name};
pub use run::{Clock, RunBag, WORLD, nanos};
pub use topics::{CmdSpec, PoseSpec};
