//! The ROS 2 flags `lf drive --ros2` and `lf plant --ros2` share: the domain, where poses come
//! from, where commands go, the world frame (docs/ros2.md).

use crate::session::Failure;
use lf_ros2_node::{CmdSpec, Graph, PoseSpec};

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

impl Ros2 {
    /// Joins the graph as node `name`; a domain out of range is bad input.
    pub fn join(&self, name: &str) -> Result<Graph, Failure> {
        let (domain, localhost) = lf_ros2_node::graph::from_env(self.domain)
            .map_err(|e| Failure::Input(e.to_string()))?;
        Graph::join(name, domain, localhost).map_err(|e| Failure::Run(e.to_string()))
    }

    /// The line that says where the node is: `ros2 domain=N poses=SOURCE cmd=SINK`.
    pub fn line(&self, graph: &Graph) -> String {
        format!(
            "ros2 domain={} poses={} cmd={}",
            graph.domain, self.poses, self.cmd
        )
    }
}
