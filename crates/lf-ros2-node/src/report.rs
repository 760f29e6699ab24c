//! What the node tells the graph while it drives: `/diagnostics` once a second (the loop's
//! timing, stale robots, the stop state; OK, WARN or ERROR) and each follower's desired pose
//! (where its edge wants it, from its parent's measured pose) on `/<robot>/desired_pose`, so
//! RViz or Foxglove on the ROS graph show the formation's targets beside the robots.

use crate::cmd::now;
use crate::graph::{Graph, RELIABLE, Ros2Error};
use crate::poses::PoseWatch;
use lf_control::{Observer, Sample, Scenario, TickTiming, desired_pose};
use lf_ros2::msg::{self, DiagnosticArray, DiagnosticStatus, Header, KeyValue, PoseStamped};
use ros2_client::Publisher;
use std::time::{Duration, Instant};

/// How often `/diagnostics` is published.
pub const EVERY: Duration = Duration::from_secs(1);

/// The ticks of the current second.
#[derive(Debug, Default)]
struct Window {
    ticks: u64,
    missed: u64,
    stale: u64,
    lateness: Duration,
    pose_age: Duration,
    latencies: Vec<Duration>,
}

/// The node's report on the graph.
pub struct Report {
    node: String,
    diagnostics: Publisher<DiagnosticArray>,
    /// `(robot, parent, writer)` of every follower this node drives.
    desired: Vec<(usize, usize, Publisher<PoseStamped>)>,
    poses: PoseWatch,
    names: Vec<String>,
    stale_after: Duration,
    window: Window,
    since: Instant,
    ticks: u64,
    stale_stops: u64,
    stopped: bool,
}

/// `p` at the `q`-quantile of sorted durations, µs.
fn micros(sorted: &[Duration], q: f64) -> u128 {
    if sorted.is_empty() {
        return 0;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted.get(i).map_or(0, Duration::as_micros)
}

impl Report {
    /// The report of node `node` driving `scenario`'s robots `driven` (robot indices), its
    /// poses watched through `poses`, a pose older than `stale_after` counted stale.
    pub fn open(
        graph: &mut Graph,
        node: &str,
        scenario: &Scenario,
        driven: &[usize],
        poses: PoseWatch,
        stale_after: Duration,
    ) -> Result<Self, Ros2Error> {
        let failed = |e| Ros2Error(format!("cannot publish the report: {e:?}"));
        let t = graph.topic(
            "/diagnostics",
            "diagnostic_msgs/msg/DiagnosticArray",
            &RELIABLE,
        )?;
        let diagnostics = graph.node.create_publisher(&t, None).map_err(failed)?;
        let mut desired = Vec::new();
        for &robot in driven {
            let (Some(parent), Some(name)) = (scenario.parent(robot), scenario.names.get(robot))
            else {
                continue;
            };
            let topic = format!("/{name}/desired_pose");
            let t = graph.topic(&topic, "geometry_msgs/msg/PoseStamped", &RELIABLE)?;
            desired.push((
                robot,
                parent,
                graph.node.create_publisher(&t, None).map_err(failed)?,
            ));
        }
        Ok(Self {
            node: node.to_string(),
            diagnostics,
            desired,
            poses,
            names: scenario.names.clone(),
            stale_after,
            window: Window::default(),
            since: Instant::now(),
            ticks: 0,
            stale_stops: 0,
            stopped: false,
        })
    }

    /// The loop's status now: its level, its line, its figures.
    fn status(&mut self, ending: Option<(u8, &str)>) -> DiagnosticStatus {
        let w = &mut self.window;
        w.latencies.sort_unstable();
        let stale: Vec<&str> = self
            .poses
            .ages(Instant::now())
            .iter()
            .zip(&self.names)
            .filter(|(age, _)| age.is_none_or(|a| a > self.stale_after))
            .map(|(_, n)| n.as_str())
            .collect();
        let (level, message) = match ending {
            Some((level, how)) => (level, format!("ended: {how}")),
            None if self.stopped => (
                DiagnosticStatus::ERROR,
                "stopped: stale motion capture, every robot held at zero".to_string(),
            ),
            None if w.missed > 0 || !stale.is_empty() => (
                DiagnosticStatus::WARN,
                format!(
                    "running; {} ticks missed their deadline this second",
                    w.missed
                ),
            ),
            None => (DiagnosticStatus::OK, "running".to_string()),
        };
        let value = |key: &str, value: String| KeyValue {
            key: key.to_string(),
            value,
        };
        let values = vec![
            value("ticks", self.ticks.to_string()),
            value("ticks_this_second", w.ticks.to_string()),
            value("missed_this_second", w.missed.to_string()),
            value("stale_ticks_this_second", w.stale.to_string()),
            value("lateness_max_us", w.lateness.as_micros().to_string()),
            value("latency_p50_us", micros(&w.latencies, 0.5).to_string()),
            value("latency_p99_us", micros(&w.latencies, 0.99).to_string()),
            value(
                "pose_age_max_ms",
                format!("{:.1}", w.pose_age.as_secs_f64() * 1e3),
            ),
            value("stale_stops", self.stale_stops.to_string()),
            value("stale_robots", stale.join(",")),
        ];
        DiagnosticStatus {
            level,
            name: format!("{}: loop", self.node),
            message,
            hardware_id: self.names.join(","),
            values,
        }
    }

    /// Publishes the status and starts a new second.
    fn publish(&mut self, ending: Option<(u8, &str)>) {
        let status = self.status(ending);
        let _ = self.diagnostics.publish(DiagnosticArray {
            header: Header {
                stamp: now(),
                frame_id: String::new(),
            },
            status: vec![status],
        });
        self.window = Window::default();
        self.since = Instant::now();
    }

    /// The last status, at the end of the run: how it ended (`ok`: the duration ran).
    pub fn finish(&mut self, ending: &str, ok: bool) {
        let level = if ok {
            DiagnosticStatus::OK
        } else {
            DiagnosticStatus::ERROR
        };
        self.publish(Some((level, ending)));
    }
}

impl Observer for Report {
    fn control(&mut self, sample: &Sample<'_>, _timing: &TickTiming, _records: &[Vec<u8>]) {
        let stamp = now();
        for (robot, parent, writer) in &self.desired {
            let (Some(edge), Some(parent)) = (
                robot.checked_sub(1).and_then(|e| sample.edges.get(e)),
                sample.measured.get(*parent),
            ) else {
                continue;
            };
            let want = desired_pose(parent, &edge.reference.eta);
            let _ = writer.publish(PoseStamped {
                header: Header {
                    stamp,
                    frame_id: lf_ros2::WORLD.to_string(),
                },
                pose: msg::Pose::planar(&want),
            });
        }
    }

    fn tick(&mut self, timing: &TickTiming, _records: &[Vec<u8>]) {
        let w = &mut self.window;
        w.ticks += 1;
        w.missed += u64::from(timing.missed);
        w.stale += u64::from(timing.stale);
        w.lateness = w.lateness.max(timing.lateness);
        w.pose_age = w.pose_age.max(timing.pose_age);
        w.latencies.push(timing.latency);
        self.ticks += 1;
        if timing.stale && !self.stopped {
            self.stale_stops += 1;
        }
        self.stopped = timing.stale;
        if self.since.elapsed() >= EVERY {
            self.publish(None);
        }
    }
}
