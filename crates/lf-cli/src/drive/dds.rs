//! `lf drive --ros2` over DDS (built with the `ros2` feature, as the `lf-ros2` binary is): the
//! node, its mocap topics as the drive's pose source, each robot's cmd_vel as its sink, the
//! node's report and, with `--only`, the parents' twists and the one start.

use super::{DriveArgs, NodeReport};
use crate::ros2::Ros2;
use crate::session::{Failure, span};
use lf_drive::{CommandSink, DriveOptions};
use lf_ros2_node::start;
use lf_sim::Scenario;

/// The node on the graph: the mocap topics it receives and, with `--only` in the leader's
/// process, the writer of `/lf/start`, alive for the run.
pub(super) struct Node {
    graph: Box<lf_ros2_node::Graph>,
    poses: lf_ros2_node::Ros2Poses,
    flags: Ros2,
    announcer: Option<start::Announcer>,
}

impl NodeReport for lf_ros2_node::Report {
    fn finish(&mut self, ending: &str, ok: bool) {
        lf_ros2_node::Report::finish(self, ending, ok);
    }
}

impl Node {
    /// Joins the graph as `node` and receives the scenario's mocap topics; says where.
    pub(super) fn start(node: &str, scenario: &Scenario, flags: Ros2) -> Result<Self, Failure> {
        let mut graph = Box::new(flags.join(node)?);
        let poses = lf_ros2_node::Ros2Poses::start(
            &mut graph,
            &flags.poses,
            &scenario.mocap_names,
            &flags.frame,
            Some(scenario.motion),
        )
        .map_err(|e| Failure::Input(e.to_string()))?;
        println!("{}", flags.line(&graph));
        Ok(Self {
            graph,
            poses,
            flags,
            announcer: None,
        })
    }

    /// The node's report of the robots it drives.
    pub(super) fn report(
        &mut self,
        args: &DriveArgs,
        scenario: &Scenario,
        guards: &DriveOptions,
        driven: &[bool],
    ) -> Result<Box<dyn NodeReport>, Failure> {
        let driven: Vec<usize> = (0..scenario.robots()).filter(|&i| driven[i]).collect();
        let node = node_name(&args.only);
        lf_ros2_node::Report::open(
            &mut self.graph,
            &node,
            scenario,
            &driven,
            self.poses.watch(),
            guards.stale,
        )
        .map(|r| Box::new(r) as Box<dyn NodeReport>)
        .map_err(|e| Failure::Input(e.to_string()))
    }

    /// With `--only`: the parents' twists heard, and one start for every process (announced
    /// by the leader's, awaited by the others' up to `--start-timeout`) in `guards`.
    pub(super) fn together(
        &mut self,
        args: &DriveArgs,
        scenario: &Scenario,
        driven: &[bool],
        guards: &mut DriveOptions,
        stop: &dyn Fn() -> bool,
    ) -> Result<Box<dyn lf_drive::Peers>, Failure> {
        let graph = &mut self.graph;
        let parents: Vec<Option<usize>> =
            (0..scenario.robots()).map(|i| scenario.parent(i)).collect();
        let heard = lf_ros2_node::HeardTwists::open(
            graph,
            &self.flags.cmd,
            &scenario.names,
            &parents,
            driven,
            guards.stale,
        )
        .map_err(|e| Failure::Run(e.to_string()))?;
        for topic in heard.topics() {
            println!("ros2 feed-forward {topic}");
        }
        let at = if driven.first().copied().unwrap_or(false) {
            let at = std::time::SystemTime::now() + start::AHEAD;
            self.announcer =
                Some(start::announce(graph, at).map_err(|e| Failure::Run(e.to_string()))?);
            at
        } else {
            let within = span("--start-timeout", args.start_timeout)?;
            match start::await_start(graph, within, stop)
                .map_err(|e| Failure::Run(e.to_string()))?
            {
                Some(at) => at,
                None if stop() => {
                    return Err(Failure::Run(
                        "interrupted while waiting for /lf/start; nothing was commanded".into(),
                    ));
                }
                None => {
                    return Err(Failure::Run(format!(
                        "no run start on {} within {within:?}: is the process driving {} running (lf drive --ros2 --only {})? nothing was commanded",
                        start::TOPIC,
                        scenario.names[0],
                        scenario.names[0]
                    )));
                }
            }
        };
        println!(
            "ros2 start        {:?} on {}",
            at.duration_since(std::time::UNIX_EPOCH).unwrap_or_default(),
            start::TOPIC
        );
        guards.start = Some(start::instant_of(at));
        Ok(Box::new(heard))
    }

    pub(super) fn source(&self) -> &dyn lf_drive::PoseSource {
        &self.poses
    }

    /// The question to ask when no frame came.
    pub(super) fn awaited(&self, scenario: &Scenario) -> String {
        format!(
            "is the motion capture publishing {} in frame {}, with bodies named {}?",
            self.poses.topics().join(", "),
            self.flags.frame,
            scenario.mocap_names.join(", ")
        )
    }

    /// The summary's line of what the mocap topics counted.
    pub(super) fn line(c: &lf_drive::Counts) -> String {
        format!(
            "ros2 poses        {} received, {} taken; dropped: {} malformed, {} in another frame, {} not newer than the robot's newest, {} stamped ahead of this clock, {} too far from the robot's newest",
            c.received, c.complete, c.malformed, c.foreign, c.old, c.future, c.implausible
        )
    }

    /// Robot `name`'s cmd_vel topic (bad input if the flag gives it none).
    pub(super) fn cmd_topic(&self, name: &str) -> Result<String, String> {
        let topic = self.flags.cmd.topics(&[name.to_string()])?;
        Ok(topic.into_iter().next().unwrap_or_default())
    }

    /// Robot `name`'s cmd_vel on `topic` as its sink; says where.
    pub(super) fn sink(&self, name: &str, topic: &str) -> Result<Box<dyn CommandSink>, String> {
        lf_ros2_node::TwistSink::open(&self.graph, &self.flags.cmd, topic, name)
            .map(|sink| {
                println!("ros2 cmd          {name} on {topic}: {}", sink.describe());
                Box::new(sink) as Box<dyn CommandSink>
            })
            .map_err(|e| format!("robot '{name}': {e}; no wheel was commanded"))
    }
}

/// The node's name: `lf_drive`, or with `--only` `lf_drive_<robot>` (each robot, `_` between).
pub(super) fn node_name(only: &[String]) -> String {
    let mut name = String::from("lf_drive");
    for robot in only {
        name.push('_');
        name.extend(
            robot
                .chars()
                .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }),
        );
    }
    name
}
