//! A run as a ROS 2 bag: every sample's `/tf` (world → each robot), each robot's measured pose
//! on `/<robot>/pose` and its command held over the sample on `/<robot>/cmd_vel`, as a ROS 2
//! lab would have recorded them (docs/ros2.md).

use crate::bag::{Bag, BagError, Topic};
use crate::msg::{
    Header, Pose, PoseStamped, TFMessage, Time, Transform, TransformStamped, Twist, TwistStamped,
};
use lf_control::{Sample, Scenario};
use std::path::{Path, PathBuf};

/// The fixed frame every pose is in.
pub const WORLD: &str = "world";

/// When a frame's messages are stamped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Clock {
    /// The run's time from 0 (a simulation): sample `k` at `k T`.
    Run,
    /// Wall time: nanoseconds since the epoch of the run's first sample (a drive), then `k T`
    /// after it.
    Since(u64),
}

/// A run's bag, written one frame at a time.
pub struct RunBag {
    bag: Bag,
    clock: Clock,
    names: Vec<String>,
    tf: Topic,
    poses: Vec<Topic>,
    commands: Vec<Topic>,
    transforms: TFMessage,
}

/// Run time `t` (s) as whole nanoseconds, a bag's time unit.
pub fn nanos(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

impl RunBag {
    /// The bag of a run of `scenario` in the new directory `dir`.
    pub fn create(dir: &Path, scenario: &Scenario, clock: Clock) -> Result<Self, BagError> {
        let mut bag = Bag::create(dir)?;
        let tf = bag.topic::<TFMessage>("/tf")?;
        let mut poses = Vec::with_capacity(scenario.robots());
        let mut commands = Vec::with_capacity(scenario.robots());
        for name in &scenario.names {
            poses.push(bag.topic::<PoseStamped>(&format!("/{name}/pose"))?);
            commands.push(bag.topic::<TwistStamped>(&format!("/{name}/cmd_vel"))?);
        }
        let transforms = TFMessage {
            transforms: scenario
                .names
                .iter()
                .map(|name| TransformStamped {
                    header: Header {
                        stamp: Time::default(),
                        frame_id: WORLD.into(),
                    },
                    child_frame_id: name.clone(),
                    transform: Transform::default(),
                })
                .collect(),
        };
        Ok(Self {
            bag,
            clock,
            names: scenario.names.clone(),
            tf,
            poses,
            commands,
            transforms,
        })
    }

    /// Stamps the frames from now on by `clock` (a drive sets it at its first tick).
    pub fn set_clock(&mut self, clock: Clock) {
        self.clock = clock;
    }

    /// One sample: `/tf` from the frame's true poses (a drive's measured ones), each robot's
    /// measured pose and its command.
    pub fn write(&mut self, f: &Sample<'_>) -> Result<(), BagError> {
        let ns = match self.clock {
            Clock::Run => nanos(f.t),
            Clock::Since(start) => start.saturating_add(nanos(f.t)),
        };
        let stamp = Time::from_nanos(ns);
        for (tr, p) in self.transforms.transforms.iter_mut().zip(f.truth) {
            tr.header.stamp = stamp;
            let pose = Pose::planar(p);
            tr.transform = Transform {
                translation: pose.position,
                rotation: pose.orientation,
            };
        }
        self.bag.write(self.tf, ns, &self.transforms)?;
        for (i, name) in self.names.iter().enumerate() {
            let (Some(measured), Some(u), Some(&pose_topic), Some(&cmd_topic)) = (
                f.measured.get(i),
                f.commands.get(i),
                self.poses.get(i),
                self.commands.get(i),
            ) else {
                continue;
            };
            let pose = PoseStamped {
                header: Header {
                    stamp,
                    frame_id: WORLD.into(),
                },
                pose: Pose::planar(measured),
            };
            self.bag.write(pose_topic, ns, &pose)?;
            let command = TwistStamped {
                header: Header {
                    stamp,
                    frame_id: name.clone(),
                },
                twist: Twist::body(&u.twist),
            };
            self.bag.write(cmd_topic, ns, &command)?;
        }
        Ok(())
    }

    /// Closes the bag; its directory.
    pub fn finish(self) -> Result<PathBuf, BagError> {
        self.bag.finish()
    }
}
