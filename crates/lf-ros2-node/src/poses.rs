//! Poses from ROS 2 topics into the loop: one receiving thread takes every message the
//! subscriptions get and keeps each robot's newest pose; the loop copies them out at a tick
//! through [`PoseSource`].
//!
//! Robots' poses arrive on their own (a topic each, or in one message), so a frame is every
//! robot's newest pose once each has one, its arrival the *oldest* of theirs: a robot whose
//! poses stop makes the frame stale, and the loop's stale stop acts on it as on a silent
//! Vicon. A pose is dropped (and counted) if it is not newer than the newest taken for its
//! robot (by its header's stamp), stamped ahead of this machine's clock beyond
//! [`FUTURE_TOLERANCE`], not finite, in another frame than the world frame asked for, or
//! farther from its robot's newest than the robot can move between their stamps
//! ([`lf_drive::plausible`]); a robot's first pose is held until a next one agrees with it
//! ([`lf_drive::judge`]), and a frame waits for every robot's; nothing a topic carries is
//! fatal.

use crate::graph::{Graph, Ros2Error, SENSOR};
use lf_control::MotionLimits;
use lf_drive::poses::Counter;
use lf_drive::{Counts, PoseSource, Track, Used, Verdict};
use lf_ros2::msg::{self, NamedPoseArray, PoseStamped, TFMessage};
use lf_ros2::topics::{PoseKind, PoseSpec};
use mio::{Events, Interest, Poll, Token};
use ros2_client::Subscription;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// How often the receiving thread looks whether it should end.
const WAKE: Duration = Duration::from_millis(50);

/// One robot's newest pose.
#[derive(Debug, Clone, Copy)]
struct Newest {
    /// The pose, its header's stamp (ns since the epoch, signed: a stamp before 1970 is still
    /// ordered), and whether a pose after the robot's first has agreed with it.
    track: Track<i64>,
    arrival: Instant,
}

/// How far ahead of this machine's clock a pose's stamp may be, for the mocap computer's
/// clock to differ from this one's (NTP keeps them within milliseconds). A pose stamped
/// later is dropped: kept, it would make every real pose after it "not newer" until the
/// clock caught up with it.
pub const FUTURE_TOLERANCE: Duration = Duration::from_millis(500);

/// What the thread and the loop share.
#[derive(Debug)]
struct Shared {
    newest: Mutex<(Vec<Option<Newest>>, u64)>,
    received: Counter,
    taken: Counter,
    malformed: Counter,
    foreign: Counter,
    old: Counter,
    implausible: Counter,
    future: Counter,
    /// A pose its robot cannot have reached since its newest is dropped; `None`: none is.
    motion: Option<MotionLimits>,
}

impl Shared {
    fn new(robots: usize, motion: Option<MotionLimits>) -> Self {
        Self {
            newest: Mutex::new((vec![None; robots], 0)),
            received: Counter::default(),
            taken: Counter::default(),
            malformed: Counter::default(),
            foreign: Counter::default(),
            old: Counter::default(),
            implausible: Counter::default(),
            future: Counter::default(),
            motion,
        }
    }

    /// Takes robot `robot`'s pose `pose` stamped `stamp` in frame `frame`, arrived `now`.
    fn offer(
        &self,
        robot: usize,
        stamp: msg::Time,
        pose: &msg::Pose,
        frame_ok: bool,
        now: Instant,
    ) {
        self.received.bump();
        if !frame_ok {
            self.foreign.bump();
            return;
        }
        let Some(planar) = planar(pose) else {
            self.malformed.bump();
            return;
        };
        let stamp = i64::from(stamp.sec) * 1_000_000_000 + i64::from(stamp.nanosec);
        let wall = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX));
        let ahead = i64::try_from(FUTURE_TOLERANCE.as_nanos()).unwrap_or(i64::MAX);
        if stamp > wall.saturating_add(ahead) {
            self.future.bump();
            return;
        }
        let mut guard = self.newest.lock().unwrap_or_else(PoisonError::into_inner);
        let (robots, sequence) = &mut *guard;
        let Some(slot) = robots.get_mut(robot) else {
            return;
        };
        if slot.is_some_and(|n| stamp <= n.track.at) {
            self.old.bump();
            return;
        }
        // The time between the two measurements is their stamps' difference (positive: older
        // stamps were dropped above), not their arrivals': a pose held up on the way (a
        // listener's thread behind on a loaded machine) and the next one on time would
        // otherwise be judged over a few milliseconds for a move of many.
        let mut track = slot.map(|n| n.track);
        let since = track.map_or(Duration::ZERO, |t| {
            Duration::from_nanos(u64::try_from(stamp - t.at).unwrap_or(0))
        });
        let verdict = lf_drive::follow(self.motion.as_ref(), &mut track, since, planar, stamp);
        if verdict.disagrees() {
            self.implausible.bump();
        }
        if verdict == Verdict::Drop {
            return;
        }
        *slot = track.map(|track| Newest {
            track,
            arrival: now,
        });
        if verdict == Verdict::Use {
            *sequence += 1;
            self.taken.bump();
        }
    }
}

/// The planar pose `(x, y, θ)` of a ROS pose, θ the heading of its quaternion; `None` if a
/// value is not finite or the quaternion is zero.
pub fn planar(p: &msg::Pose) -> Option<lf_core::Pose<f64>> {
    let q = p.orientation;
    let values = [p.position.x, p.position.y, q.x, q.y, q.z, q.w];
    let norm = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
    if !values.iter().all(|v| v.is_finite()) || norm < 1e-12 {
        return None;
    }
    let theta = q.heading();
    theta
        .is_finite()
        .then(|| lf_core::Pose::new(p.position.x, p.position.y, theta))
}

/// A subscription of the source and whose poses it carries.
enum Reader {
    /// One robot's `PoseStamped`.
    Pose(Subscription<PoseStamped>, usize),
    /// Transforms to the robots.
    Tf(Subscription<TFMessage>),
    /// Named poses of the robots.
    Named(Subscription<NamedPoseArray>),
}

/// The robots' poses from ROS 2 topics.
pub struct Ros2Poses {
    shared: Arc<Shared>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    topics: Vec<String>,
}

impl Ros2Poses {
    /// Subscribes `graph`'s node to `spec`'s topics for robots of mocap names `names` (robot
    /// index order), their poses in frame `frame`, and starts receiving.
    pub fn start(
        graph: &mut Graph,
        spec: &PoseSpec,
        names: &[String],
        frame: &str,
        motion: Option<MotionLimits>,
    ) -> Result<Self, Ros2Error> {
        let topics = spec.topics(names).map_err(Ros2Error)?;
        let mut readers = Vec::with_capacity(topics.len());
        for (k, name) in topics.iter().enumerate() {
            let topic = graph.topic(name, spec.ros_type(), &SENSOR)?;
            let made = |e| Ros2Error(format!("{name}: cannot subscribe: {e:?}"));
            let node = &mut graph.node;
            readers.push(match spec.kind {
                PoseKind::Pose => {
                    Reader::Pose(node.create_subscription(&topic, None).map_err(made)?, k)
                }
                PoseKind::Tf => Reader::Tf(node.create_subscription(&topic, None).map_err(made)?),
                PoseKind::Named => {
                    Reader::Named(node.create_subscription(&topic, None).map_err(made)?)
                }
            });
        }
        let shared = Arc::new(Shared::new(names.len(), motion));
        let stop = Arc::new(AtomicBool::new(false));
        let poll = Poll::new().map_err(|e| Ros2Error(format!("cannot poll the readers: {e}")))?;
        for (k, reader) in readers.iter_mut().enumerate() {
            let registry = poll.registry();
            let (token, interest) = (Token(k), Interest::READABLE);
            let done = match reader {
                Reader::Pose(s, _) => registry.register(s, token, interest),
                Reader::Tf(s) => registry.register(s, token, interest),
                Reader::Named(s) => registry.register(s, token, interest),
            };
            done.map_err(|e| Ros2Error(format!("cannot poll the readers: {e}")))?;
        }
        let receiving = Receiving {
            shared: shared.clone(),
            stop: stop.clone(),
            names: names.to_vec(),
            frame: frame.to_string(),
        };
        let thread = std::thread::Builder::new()
            .name("lf-ros2-poses".into())
            .spawn(move || receiving.run(poll, readers))
            .map_err(|e| Ros2Error(format!("cannot start the pose thread: {e}")))?;
        Ok(Self {
            shared,
            stop,
            thread: Some(thread),
            topics,
        })
    }

    /// The topics it reads.
    pub fn topics(&self) -> &[String] {
        &self.topics
    }

    /// A handle on each robot's newest pose, for a report.
    pub fn watch(&self) -> PoseWatch {
        PoseWatch(self.shared.clone())
    }
}

/// Each robot's newest pose, seen from outside the loop.
#[derive(Clone)]
pub struct PoseWatch(Arc<Shared>);

impl PoseWatch {
    /// Each robot's newest pose's age at `now` (`None`: none yet), robot index order.
    pub fn ages(&self, now: Instant) -> Vec<Option<Duration>> {
        let guard = self.0.newest.lock().unwrap_or_else(PoisonError::into_inner);
        guard
            .0
            .iter()
            .map(|n| n.map(|n| now.saturating_duration_since(n.arrival)))
            .collect()
    }
}

impl Drop for Ros2Poses {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl PoseSource for Ros2Poses {
    fn newest(&self, out: &mut [lf_core::Pose<f64>]) -> Option<Used> {
        let guard = self
            .shared
            .newest
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        let (robots, sequence) = &*guard;
        let mut oldest: Option<Instant> = None;
        for (o, n) in out.iter_mut().zip(robots) {
            // Every robot's pose, none of them a first still held.
            let n = n.filter(|n| n.track.confirmed)?;
            *o = n.track.pose;
            oldest = Some(oldest.map_or(n.arrival, |a| a.min(n.arrival)));
        }
        Some(Used {
            stamp: *sequence,
            arrival: oldest?,
        })
    }

    fn counts(&self) -> Counts {
        let s = &self.shared;
        Counts {
            received: s.received.get(),
            complete: s.taken.get(),
            malformed: s.malformed.get(),
            foreign: s.foreign.get(),
            old: s.old.get(),
            implausible: s.implausible.get(),
            future: s.future.get(),
            ..Counts::default()
        }
    }
}

/// The receiving thread's state.
struct Receiving {
    shared: Arc<Shared>,
    stop: Arc<AtomicBool>,
    /// Mocap names, robot index order.
    names: Vec<String>,
    frame: String,
}

impl Receiving {
    fn run(self, mut poll: Poll, readers: Vec<Reader>) {
        let mut events = Events::with_capacity(readers.len().max(1) * 2);
        while !self.stop.load(Ordering::Relaxed) {
            if poll.poll(&mut events, Some(WAKE)).is_err() {
                std::thread::sleep(WAKE);
            }
            // Readiness is edge-triggered: at every wake (a reader's event, or WAKE), take
            // everything from every reader, so that a readiness missed (a sample that came
            // between a reader's last take and its re-arming) costs at most one wake, never
            // the rest of the run. A take of an empty reader is a lock and a look.
            readers.iter().for_each(|r| self.drain(r));
        }
    }

    fn robot(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    fn drain(&self, reader: &Reader) {
        let s = &self.shared;
        match reader {
            Reader::Pose(sub, robot) => {
                while let Some(m) = take(sub, s) {
                    let ok = m.header.frame_id == self.frame;
                    s.offer(*robot, m.header.stamp, &m.pose, ok, Instant::now());
                }
            }
            Reader::Tf(sub) => {
                while let Some(m) = take(sub, s) {
                    let now = Instant::now();
                    for t in &m.transforms {
                        // Transforms to other children (a base's odom, a sensor) are not ours.
                        if let Some(robot) = self.robot(&t.child_frame_id) {
                            let pose = msg::Pose {
                                position: t.transform.translation,
                                orientation: t.transform.rotation,
                            };
                            let ok = t.header.frame_id == self.frame;
                            s.offer(robot, t.header.stamp, &pose, ok, now);
                        }
                    }
                }
            }
            Reader::Named(sub) => {
                while let Some(m) = take(sub, s) {
                    let now = Instant::now();
                    let ok = m.header.frame_id == self.frame;
                    for p in &m.poses {
                        if let Some(robot) = self.robot(&p.name) {
                            s.offer(robot, m.header.stamp, &p.pose, ok, now);
                        }
                    }
                }
            }
        }
    }
}

/// The next message of `sub`; one that does not decode is counted malformed and skipped.
fn take<M: serde::de::DeserializeOwned + 'static>(
    sub: &Subscription<M>,
    shared: &Shared,
) -> Option<M> {
    loop {
        match sub.take() {
            Ok(Some((m, _))) => return Some(m),
            Ok(None) => return None,
            Err(_) => {
                shared.received.bump();
                shared.malformed.bump();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shared(n: usize) -> Shared {
        Shared::new(n, None)
    }

    /// The source over `s`, with no thread.
    fn source_of(s: &Arc<Shared>) -> Ros2Poses {
        Ros2Poses {
            shared: s.clone(),
            stop: Arc::new(AtomicBool::new(false)),
            thread: None,
            topics: Vec::new(),
        }
    }

    fn at(x: f64, theta: f64) -> msg::Pose {
        msg::Pose::planar(&lf_core::Pose::new(x, 0.0, theta))
    }

    fn time(sec: i32) -> msg::Time {
        msg::Time { sec, nanosec: 0 }
    }

    #[test]
    fn only_newer_finite_poses_in_the_world_frame_are_taken() {
        let s = shared(1);
        let now = Instant::now();
        s.offer(0, time(5), &at(1.0, 0.5), true, now);
        s.offer(0, time(5), &at(2.0, 0.0), true, now); // not newer
        s.offer(0, time(4), &at(2.0, 0.0), true, now); // older
        s.offer(0, time(6), &at(f64::NAN, 0.0), true, now); // not finite
        s.offer(0, time(7), &at(2.0, 0.0), false, now); // another frame
        let mut zero = at(2.0, 0.0);
        zero.orientation = msg::Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        };
        s.offer(0, time(8), &zero, true, now); // no rotation
        let (robots, sequence) = &*s.newest.lock().unwrap();
        let n = robots[0].unwrap();
        assert_eq!(
            (n.track.pose.x, n.track.at, *sequence),
            (1.0, 5_000_000_000, 1)
        );
        assert!((n.track.pose.theta - 0.5).abs() < 1e-15);
        let counts = [&s.received, &s.taken, &s.old, &s.malformed, &s.foreign].map(Counter::get);
        assert_eq!(counts, [6, 1, 2, 2, 1]);
    }

    #[test]
    fn a_frame_waits_for_every_robot_and_is_as_old_as_its_oldest_pose() {
        let s = Arc::new(shared(2));
        let source = source_of(&s);
        let mut out = [lf_core::Pose::default(); 2];
        let early = Instant::now();
        s.offer(0, time(1), &at(1.0, 0.0), true, early);
        assert_eq!(source.newest(&mut out), None);
        let late = early + Duration::from_millis(30);
        s.offer(1, time(1), &at(2.0, 0.0), true, late);
        s.offer(1, time(2), &at(3.0, 0.0), true, late);
        let used = source.newest(&mut out).unwrap();
        assert_eq!((used.stamp, used.arrival), (3, early));
        assert_eq!((out[0].x, out[1].x), (1.0, 3.0));
    }

    #[test]
    fn reach_is_judged_between_the_stamps_not_the_arrivals() {
        let s = Shared::new(
            1,
            Some(MotionLimits {
                max_speed: 2.0,
                max_turn_rate: 10.0,
            }),
        );
        let now = Instant::now();
        // Measured half a second apart, 0.5 m apart: within 2 m/s, though the second arrived
        // 5 ms after the first (the first held up on the way). The first is held, the second
        // agrees with it and is taken.
        s.offer(0, time(10), &at(1.0, 0.0), true, now);
        let t = msg::Time::from_nanos(10_500_000_000);
        s.offer(0, t, &at(1.5, 0.0), true, now + Duration::from_millis(5));
        // Measured 1 ms later, 0.5 m farther: out of reach, whenever it arrives.
        let t = msg::Time::from_nanos(10_501_000_000);
        s.offer(0, t, &at(2.0, 0.0), true, now + Duration::from_secs(1));
        let (robots, _) = &*s.newest.lock().unwrap();
        assert_eq!(robots[0].unwrap().track.pose.x, 1.5);
        assert_eq!((s.taken.get(), s.implausible.get()), (1, 1));
    }

    #[test]
    fn poses_stamped_ahead_of_this_clock_or_out_of_reach_are_dropped_and_counted() {
        let s = Shared::new(
            1,
            Some(MotionLimits {
                max_speed: 2.0,
                max_turn_rate: 10.0,
            }),
        );
        let wall = |ahead: Duration| {
            let t = SystemTime::now().duration_since(UNIX_EPOCH).unwrap() + ahead;
            msg::Time::from_nanos(t.as_nanos() as u64)
        };
        let now = Instant::now();
        // A first pose, and one that agrees with it (taken).
        s.offer(0, wall(Duration::ZERO), &at(1.0, 0.0), true, now);
        s.offer(0, wall(Duration::from_millis(1)), &at(1.0, 0.0), true, now);
        // Stamped an hour ahead: kept, it would make every real pose after it "not newer".
        s.offer(0, wall(Duration::from_secs(3600)), &at(1.0, 0.0), true, now);
        // 10 ms later, 3 m away: no robot of these limits; then 1 cm away: taken.
        let later = now + Duration::from_millis(10);
        s.offer(
            0,
            wall(Duration::from_millis(10)),
            &at(4.0, 0.0),
            true,
            later,
        );
        s.offer(
            0,
            wall(Duration::from_millis(11)),
            &at(1.01, 0.0),
            true,
            later,
        );
        let (robots, _) = &*s.newest.lock().unwrap();
        assert_eq!(robots[0].unwrap().track.pose.x, 1.01);
        let counts = [&s.taken, &s.future, &s.implausible].map(Counter::get);
        assert_eq!(counts, [2, 1, 1]);
    }

    #[test]
    fn a_stray_first_pose_never_reaches_the_frame() {
        let limits = MotionLimits {
            max_speed: 2.0,
            max_turn_rate: 10.0,
        };
        let s = Arc::new(Shared::new(1, Some(limits)));
        let source = source_of(&s);
        let mut out = [lf_core::Pose::default(); 1];
        let now = Instant::now();
        let ms = |k: u64| msg::Time::from_nanos(20_000_000_000 + k * 1_000_000);
        // A stray 5 m off first, then the robot itself: each held in turn, neither used.
        s.offer(0, ms(0), &at(5.0, 0.0), true, now);
        assert_eq!(source.newest(&mut out), None);
        s.offer(0, ms(10), &at(0.0, 0.0), true, now);
        assert_eq!(source.newest(&mut out), None);
        // The robot again, 5 mm on: it agrees with the pose before, and the frame is its.
        s.offer(0, ms(20), &at(0.005, 0.0), true, now);
        assert!(source.newest(&mut out).is_some());
        assert_eq!(out[0].x, 0.005);
        let counts = [&s.taken, &s.implausible].map(Counter::get);
        assert_eq!(counts, [1, 1]);
    }
}
