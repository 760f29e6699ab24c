//! The emulated ROS 2 lab of `lf plant --ros2`: each robot a base taking its `cmd_vel` (body
//! frame, held until the next message), driven through the scenario's wheel model (saturated
//! as its wheels would be), its poses published as the pose source says: a `PoseStamped` a
//! robot, one `TFMessage`, or one `NamedPoseArray` a frame, stamped with wall time, in the
//! world frame. The integration and the noise are `lf-plant`'s ([`lf_plant::emulate`]).

use crate::cmd::now;
use crate::graph::{Graph, RELIABLE, Ros2Error};
use lf_core::{Drive, Pose, Saturated};
use lf_plant::Lab;
use lf_ros2::msg::{
    self, Header, NamedPose, NamedPoseArray, PoseStamped, TFMessage, Transform, TransformStamped,
    Twist, TwistStamped,
};
use lf_ros2::topics::{CmdKind, CmdSpec, PoseKind, PoseSpec};
use ros2_client::qos::{Durability, History};
use ros2_client::{Publisher, QosProfile, Subscription};
use std::time::Duration;

/// The QoS of the lab's pose writers: best effort, as vrpn_mocap publishes (sensor data).
pub const MOCAP: QosProfile = QosProfile::publisher_default()
    .reliability_best_effort()
    .durability(Durability::Volatile)
    .history(History::KeepLast { depth: 5 });

enum Commands {
    Twist(Subscription<Twist>),
    Stamped(Subscription<TwistStamped>),
}

enum Poses {
    /// One writer a robot.
    Pose(Vec<Publisher<PoseStamped>>),
    Tf(Publisher<TFMessage>),
    Named(Publisher<NamedPoseArray>),
}

/// The lab on the ROS 2 graph.
pub struct Ros2Lab {
    commands: Vec<Commands>,
    poses: Poses,
    drive: Drive<f64>,
    /// Mocap names, robot index order.
    names: Vec<String>,
    frame: String,
    /// cmd_vel messages taken, and those dropped (not finite).
    pub taken: u64,
    /// cmd_vel messages dropped: a value not finite.
    pub dropped: u64,
}

impl Ros2Lab {
    /// The lab of robots named `robots` (their cmd_vel topics, `cmd`) seen under mocap names
    /// `mocap` (`poses`), in frame `frame`, driven by `drive`.
    pub fn open(
        graph: &mut Graph,
        poses: &PoseSpec,
        cmd: &CmdSpec,
        robots: &[String],
        mocap: &[String],
        frame: &str,
        drive: Drive<f64>,
    ) -> Result<Self, Ros2Error> {
        let mut commands = Vec::with_capacity(robots.len());
        for topic in cmd.topics(robots).map_err(Ros2Error)? {
            let t = graph.topic(&topic, cmd.ros_type(), &RELIABLE)?;
            let failed = |e| Ros2Error(format!("{topic}: cannot subscribe: {e:?}"));
            let node = &mut graph.node;
            commands.push(match cmd.kind {
                CmdKind::Twist => {
                    Commands::Twist(node.create_subscription(&t, None).map_err(failed)?)
                }
                CmdKind::Stamped => {
                    Commands::Stamped(node.create_subscription(&t, None).map_err(failed)?)
                }
            });
        }
        let topics = poses.topics(mocap).map_err(Ros2Error)?;
        let mut writers = Vec::with_capacity(topics.len());
        for topic in &topics {
            writers.push(graph.topic(topic, poses.ros_type(), &MOCAP)?);
        }
        let failed = |e| Ros2Error(format!("cannot publish poses: {e:?}"));
        let node = &mut graph.node;
        let poses = match poses.kind {
            PoseKind::Pose => Poses::Pose(
                writers
                    .iter()
                    .map(|t| node.create_publisher(t, None))
                    .collect::<Result<_, _>>()
                    .map_err(failed)?,
            ),
            PoseKind::Tf => Poses::Tf(node.create_publisher(&writers[0], None).map_err(failed)?),
            PoseKind::Named => {
                Poses::Named(node.create_publisher(&writers[0], None).map_err(failed)?)
            }
        };
        Ok(Self {
            commands,
            poses,
            drive,
            names: mocap.to_vec(),
            frame: frame.to_string(),
            taken: 0,
            dropped: 0,
        })
    }

    /// The newest twist of a robot's cmd_vel, if any came since the last call.
    fn newest(&mut self, robot: usize) -> Option<Twist> {
        let mut newest = None;
        match self.commands.get(robot)? {
            Commands::Twist(s) => {
                while let Ok(Some((m, _))) = s.take() {
                    newest = Some(m);
                }
            }
            Commands::Stamped(s) => {
                while let Ok(Some((m, _))) = s.take() {
                    newest = Some(m.twist);
                }
            }
        }
        newest
    }
}

impl Lab for Ros2Lab {
    fn held(&mut self, _elapsed: Duration, held: &mut [Saturated<f64>]) {
        for robot in 0..held.len() {
            let Some(m) = self.newest(robot) else {
                continue;
            };
            let twist = lf_core::Twist::new(m.linear.x, m.linear.y, m.angular.z);
            match self.drive.apply(&twist) {
                Ok(u) => {
                    self.taken += 1;
                    if let Some(h) = held.get_mut(robot) {
                        *h = u;
                    }
                }
                Err(_) => self.dropped += 1,
            }
        }
    }

    fn publish(&mut self, _frame: u32, measured: &[Pose<f64>]) {
        let header = Header {
            stamp: now(),
            frame_id: self.frame.clone(),
        };
        // Best effort, as a mocap publishes: a refused write is a lost frame.
        match &self.poses {
            Poses::Pose(writers) => {
                for (w, p) in writers.iter().zip(measured) {
                    let _ = w.publish(PoseStamped {
                        header: header.clone(),
                        pose: msg::Pose::planar(p),
                    });
                }
            }
            Poses::Tf(w) => {
                let transforms = self
                    .names
                    .iter()
                    .zip(measured)
                    .map(|(name, p)| {
                        let pose = msg::Pose::planar(p);
                        TransformStamped {
                            header: header.clone(),
                            child_frame_id: name.clone(),
                            transform: Transform {
                                translation: pose.position,
                                rotation: pose.orientation,
                            },
                        }
                    })
                    .collect();
                let _ = w.publish(TFMessage { transforms });
            }
            Poses::Named(w) => {
                let poses = self
                    .names
                    .iter()
                    .zip(measured)
                    .map(|(name, p)| NamedPose {
                        name: name.clone(),
                        pose: msg::Pose::planar(p),
                    })
                    .collect();
                let _ = w.publish(NamedPoseArray { header, poses });
            }
        }
    }
}
