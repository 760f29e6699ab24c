//! A robot's `cmd_vel` as the loop's [`CommandSink`]: each tick's saturated twist in the
//! robot's body frame (REP 103: x forward, y left, angular.z counter-clockwise; the paper's
//! `(v_x, v_y, ω)`), on a reliable writer. A stop stages a zero twist; the end of every run
//! writes one more and waits (at most [`PARK_ACK_WAIT`]) for every matched subscriber to
//! acknowledge it, so a zero twist is the last message of every run on every `cmd_vel`.
//!
//! The writers are RustDDS's own on the node's participant (the topic made by the node, so
//! its DDS name and type are ROS 2's): `ros2-client` 0.12's publisher does not expose
//! the writer's acknowledgements, which the stop needs. Unlike the Vicon path's serial sinks,
//! a DDS write allocates (RustDDS serializes into a new buffer).

use crate::graph::{Graph, RELIABLE, Ros2Error};
use lf_drive::{Command, CommandSink};
use lf_ros2::msg::{Header, Time, Twist, TwistStamped};
use lf_ros2::topics::{CmdKind, CmdSpec};
use rustdds::QosPolicies;
use rustdds::no_key::DataWriterCdr;
use std::io;
use std::time::{Duration, SystemTime};

/// How long the end of a run waits for the subscribers' acknowledgement of the zero twist.
pub const PARK_ACK_WAIT: Duration = Duration::from_millis(500);

enum Writer {
    Twist(DataWriterCdr<Twist>),
    Stamped(DataWriterCdr<TwistStamped>),
}

/// One robot's `cmd_vel`.
pub struct TwistSink {
    writer: Writer,
    /// `frame_id` of a stamped twist: the robot's name.
    frame_id: String,
    staged: Twist,
    /// The CDR payload last written, for the log.
    sent: Vec<u8>,
    /// Whether the last zero twist was acknowledged by every subscriber in time.
    acknowledged: Option<bool>,
}

/// Wall time now as a ROS time.
pub fn now() -> Time {
    crate::start::to_time(SystemTime::now())
}

impl TwistSink {
    /// A reliable writer of `spec`'s message on `topic`, for the robot named `robot`.
    pub fn open(
        graph: &Graph,
        spec: &CmdSpec,
        topic: &str,
        robot: &str,
    ) -> Result<Self, Ros2Error> {
        let t = graph.topic(topic, spec.ros_type(), &RELIABLE)?;
        let qos = QosPolicies::from(&RELIABLE);
        let failed = |e| Ros2Error(format!("{topic}: cannot write: {e:?}"));
        let publisher = graph
            .context
            .domain_participant()
            .create_publisher(&qos)
            .map_err(failed)?;
        let writer = match spec.kind {
            CmdKind::Twist => Writer::Twist(
                publisher
                    .create_datawriter_no_key_cdr(&t, None)
                    .map_err(failed)?,
            ),
            CmdKind::Stamped => Writer::Stamped(
                publisher
                    .create_datawriter_no_key_cdr(&t, None)
                    .map_err(failed)?,
            ),
        };
        Ok(Self {
            writer,
            frame_id: robot.to_string(),
            staged: Twist::default(),
            sent: Vec::with_capacity(96),
            acknowledged: None,
        })
    }

    /// Writes what is staged; keeps its payload for the log.
    fn write(&mut self) -> io::Result<()> {
        let failed = |e: String| io::Error::other(format!("DDS write refused: {e}"));
        match &self.writer {
            Writer::Twist(w) => {
                let m = self.staged;
                let _ = lf_ros2::cdr::encode(&m, &mut self.sent);
                w.write(m, None).map_err(|e| failed(format!("{e:?}")))
            }
            Writer::Stamped(w) => {
                let m = TwistStamped {
                    header: Header {
                        stamp: now(),
                        frame_id: self.frame_id.clone(),
                    },
                    twist: self.staged,
                };
                let _ = lf_ros2::cdr::encode(&m, &mut self.sent);
                w.write(m, None).map_err(|e| failed(format!("{e:?}")))
            }
        }
    }

    /// Waits up to `wait` for every matched subscriber to acknowledge what was written.
    fn acknowledge(&mut self, wait: Duration) -> bool {
        let done = match &self.writer {
            Writer::Twist(w) => w.wait_for_acknowledgments(wait),
            Writer::Stamped(w) => w.wait_for_acknowledgments(wait),
        };
        let ok = done.unwrap_or(false);
        self.acknowledged = Some(ok);
        ok
    }

    /// After the end of a run: whether the last zero twist was acknowledged in time.
    pub fn acknowledged(&self) -> Option<bool> {
        self.acknowledged
    }
}

impl CommandSink for TwistSink {
    fn command(&mut self, command: &Command<'_>) {
        self.staged = Twist::body(&command.own().twist);
    }

    fn zero(&mut self) {
        self.staged = Twist::default();
    }

    fn send(&mut self) -> io::Result<()> {
        self.write()
    }

    fn park(&mut self) {
        self.zero();
        if self.write().is_ok() {
            self.acknowledge(PARK_ACK_WAIT);
        } else {
            self.acknowledged = Some(false);
        }
    }

    fn release(&mut self) {
        self.zero();
        let _ = self.write();
    }

    fn record(&self, out: &mut Vec<u8>) {
        out.clear();
        out.extend_from_slice(&self.sent);
    }

    fn describe(&self) -> &'static str {
        match self.writer {
            Writer::Twist(_) => "geometry_msgs/Twist, reliable",
            Writer::Stamped(_) => "geometry_msgs/TwistStamped, reliable",
        }
    }
}
