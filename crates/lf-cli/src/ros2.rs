//! The ROS 2 flags `lf drive --ros2` and `lf plant --ros2` share: the domain, where poses come
//! from, where commands go, the world frame (docs/ros2.md). They parse without DDS; joining
//! the graph needs it, so an `lf` built without the `ros2` feature (the README's first
//! command builds that one: DDS is a third of a cold build) hands a `--ros2` command to the
//! `lf-ros2` binary beside it, which is `lf` with DDS.

use crate::session::Failure;
use lf_ros2::{CmdSpec, PoseSpec};

#[derive(clap::Args, Debug, Clone)]
pub struct Ros2Args {
    /// The DDS domain (default: ROS_DOMAIN_ID, else 0). Discovery stays on this host when
    /// ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (or ROS_LOCALHOST_ONLY=1).
    #[arg(long, value_name = "N")]
    pub ros2_domain: Option<u16>,
    /// Where the robots' poses are: `pose:TOPIC` (a geometry_msgs/PoseStamped topic a robot,
    /// `{robot}` its mocap name), `tf:TOPIC` (tf2_msgs/TFMessage, world frame to each robot)
    /// or `named:TOPIC` (Crazyswarm2's NamedPoseArray).
    #[arg(long, value_name = "SOURCE", default_value = PoseSpec::DEFAULT)]
    pub ros2_poses: String,
    /// Where each robot's command goes: `twist:TOPIC` (geometry_msgs/Twist) or
    /// `twist_stamped:TOPIC` (TwistStamped), `{robot}` the robot's name; body frame (REP 103).
    #[arg(long, value_name = "SINK", default_value = CmdSpec::DEFAULT)]
    pub ros2_cmd: String,
    /// The world frame: poses in another frame are dropped.
    #[arg(long, value_name = "FRAME", default_value = lf_ros2::WORLD)]
    pub ros2_frame: String,
}

/// The flags parsed, the graph not yet joined.
#[cfg_attr(not(feature = "ros2"), allow(dead_code))]
pub struct Ros2 {
    pub poses: PoseSpec,
    pub cmd: CmdSpec,
    pub frame: String,
    pub domain: Option<u16>,
}

impl Ros2Args {
    /// Parses the sources; bad input names the flag.
    pub fn parse(&self) -> Result<Ros2, Failure> {
        if self.ros2_frame.is_empty() {
            return Err(Failure::Input("--ros2-frame: a frame has a name".into()));
        }
        Ok(Ros2 {
            poses: PoseSpec::parse(&self.ros2_poses).map_err(Failure::Input)?,
            cmd: CmdSpec::parse(&self.ros2_cmd).map_err(Failure::Input)?,
            frame: self.ros2_frame.clone(),
            domain: self.ros2_domain,
        })
    }
}

#[cfg(feature = "ros2")]
impl Ros2 {
    /// Joins the graph as node `name`; a domain out of range is bad input.
    pub fn join(&self, name: &str) -> Result<lf_ros2_node::Graph, Failure> {
        let (domain, localhost) = lf_ros2_node::graph::from_env(self.domain)
            .map_err(|e| Failure::Input(e.to_string()))?;
        lf_ros2_node::Graph::join(name, domain, localhost).map_err(|e| Failure::Run(e.to_string()))
    }

    /// The line that says where the node is: `ros2 domain=N poses=SOURCE cmd=SINK`.
    pub fn line(&self, graph: &lf_ros2_node::Graph) -> String {
        format!(
            "ros2 domain={} poses={} cmd={}",
            graph.domain, self.poses, self.cmd
        )
    }
}

/// The binary that is `lf` with DDS.
#[cfg(not(feature = "ros2"))]
const WITH_DDS: &str = "lf-ros2";

/// Without DDS in this binary: runs this command line as `lf-ros2` (beside this binary, else
/// on the PATH) in this process's place, so its signals, output and exit code are the
/// command's. Returns only if it could not be run, with why and how to build it.
#[cfg(not(feature = "ros2"))]
pub fn hand_over() -> Failure {
    use std::os::unix::process::CommandExt as _;
    let beside = std::env::current_exe()
        .ok()
        .map(|exe| exe.with_file_name(WITH_DDS))
        .filter(|p| p.is_file());
    let program = beside.unwrap_or_else(|| WITH_DDS.into());
    let e = std::process::Command::new(&program)
        .args(std::env::args_os().skip(1))
        .exec();
    Failure::Run(format!(
        "--ros2: this lf is built without DDS and {} could not be run ({e}); build it with \
         `cargo build --release -p lf-cli --features ros2` (or install it: `cargo install --path \
         crates/lf-cli --features ros2`)",
        program.display()
    ))
}
