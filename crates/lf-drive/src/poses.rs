//! Poses in: the newest complete frame (every robot's pose of one stamp), shared between
//! whoever receives poses (the Vicon socket's thread, a caller pushing frames as Python does
//! with libmotioncapture) and the real-time loop, which copies it out at each tick through
//! [`PoseSource`].
//!
//! A frame is keyed by a `u64` stamp that grows with time (Vicon's frame numbers, with its
//! restarts counted in the high bits by the receiver; a pushed frame's count). Frames are
//! complete or not used: a robot missing from a frame leaves the frame unused, so a blind
//! robot shows as a stale pose. A stamp not newer than the newest frame taken (used, or held
//! as below) is dropped, and so is a pose its robot could not have reached since its last
//! accepted one ([`plausible`]): a robot whose poses are all dropped goes stale, and the stale
//! stop acts. A robot's first pose has no last one to be judged by, so it is held until a
//! next pose agrees with it ([`judge`]): a stray that comes first (a reflection, another
//! object of the name) never reaches the law. What a source's own wire may do (Vicon's
//! restarts and foreign senders) its receiver handles.

use lf_control::MotionLimits;
use lf_core::Pose;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, PoisonError};
use std::time::{Duration, Instant};

/// How far a pose may be from its robot's last accepted one beyond what the motion limits
/// allow in the time between their arrivals, m: a pose's noise both ways (5 mm at Vicon's
/// worst) and frames that arrive together though taken a frame apart (at 2 m/s, 25 ms is
/// 5 cm). A stray pose metres off is dropped; one a few centimetres off, inside the slack,
/// is not told from noise.
pub const POSITION_SLACK_M: f64 = 0.05;

/// The same for the heading, rad (about 14°).
pub const HEADING_SLACK_RAD: f64 = 0.25;

/// Whether a robot at `from` can be at `to` `since` later, within `limits` and the slacks.
pub fn plausible(limits: &MotionLimits, from: &Pose<f64>, since: Duration, to: &Pose<f64>) -> bool {
    let dt = since.as_secs_f64();
    let moved = (to.x - from.x).hypot(to.y - from.y);
    let turned = lf_core::wrap_angle(to.theta - from.theta).abs();
    moved <= limits.max_speed * dt + POSITION_SLACK_M
        && turned <= limits.max_turn_rate * dt + HEADING_SLACK_RAD
}

/// A robot's last pose taken by a source, for judging its next ([`judge`]): the pose, when
/// it was taken (`A`: an arrival, or a stamp), and whether a pose after it has agreed with it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Track<A> {
    /// The pose.
    pub pose: Pose<f64>,
    /// When it was taken.
    pub at: A,
    /// Whether a later pose agreed with it (a first pose is held until one does).
    pub confirmed: bool,
}

/// What a source does with a robot's new pose ([`judge`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Use it: plausible from the robot's track (which it confirms if that was a first pose),
    /// or no motion limits to judge by.
    Use,
    /// Hold it as the robot's first pose, not used until a next pose agrees with it.
    Hold,
    /// Hold it in place of a first pose it disagrees with: either may be the stray, and the
    /// next pose decides. Counted implausible.
    Replace,
    /// Drop it: its robot cannot be there since its confirmed track. Counted implausible.
    Drop,
}

/// The verdict on a robot's new pose `to`, `since` after its track `track` (`None` before its
/// first pose), under `limits` (`None`: every pose is used, none judged).
pub fn judge<A>(
    limits: Option<&MotionLimits>,
    track: Option<&Track<A>>,
    since: Duration,
    to: &Pose<f64>,
) -> Verdict {
    let Some(limits) = limits else {
        return Verdict::Use;
    };
    match track {
        None => Verdict::Hold,
        Some(t) if plausible(limits, &t.pose, since, to) => Verdict::Use,
        Some(t) if t.confirmed => Verdict::Drop,
        Some(_) => Verdict::Replace,
    }
}

impl Verdict {
    /// Whether the pose disagreed with its robot's track (counted implausible).
    pub fn disagrees(self) -> bool {
        matches!(self, Verdict::Replace | Verdict::Drop)
    }
}

/// [`judge`]s a robot's new pose `to`, taken at `at`, and moves its `track` on: to `to`
/// (confirmed only if used) unless the pose is dropped. Every source's one step per pose.
pub fn follow<A: Copy>(
    limits: Option<&MotionLimits>,
    track: &mut Option<Track<A>>,
    since: Duration,
    to: Pose<f64>,
    at: A,
) -> Verdict {
    let verdict = judge(limits, track.as_ref(), since, &to);
    if verdict != Verdict::Drop {
        *track = Some(Track {
            pose: to,
            at,
            confirmed: verdict == Verdict::Use,
        });
    }
    verdict
}

/// Where the loop reads its poses: the newest complete frame.
pub trait PoseSource: Sync {
    /// Copies the newest complete frame into `out` (N poses, robot index order); `None`
    /// before the first. Allocation-free.
    fn newest(&self, out: &mut [Pose<f64>]) -> Option<Used>;
    /// What the source counted so far.
    fn counts(&self) -> Counts;
}

/// One frame copied out of a source.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Used {
    /// Its stamp (for Vicon, the frame number in the low 32 bits).
    pub stamp: u64,
    /// When its last pose arrived.
    pub arrival: Instant,
}

pub use lf_control::Counts;

/// A relaxed counter.
#[derive(Debug, Default)]
pub struct Counter(AtomicU64);

impl Counter {
    /// One more.
    pub fn bump(&self) {
        self.0.fetch_add(1, Ordering::Relaxed);
    }

    /// The count now.
    pub fn get(&self) -> u64 {
        self.0.load(Ordering::Relaxed)
    }
}

/// The newest complete frame.
#[derive(Debug, Clone)]
struct Latest {
    /// Stamp of the newest complete frame, `None` before the first.
    stamp: Option<u64>,
    poses: Vec<Pose<f64>>,
    arrival: Option<Instant>,
}

/// A frame being assembled from the poses of one stamp.
#[derive(Debug)]
struct Partial {
    stamp: Option<u64>,
    poses: Vec<Pose<f64>>,
    /// What became of each robot's pose of this stamp so far.
    seen: Vec<Seen>,
    /// Each robot's last pose taken (used or held) and its arrival.
    accepted: Vec<Option<Track<Instant>>>,
    /// The stamp of the newest frame whose every pose was taken, used or held as a robot's
    /// first: what a stamp must be newer than (a frame of first poses sets the stamps' order
    /// before any frame is used, as the first frame did when it was used at once).
    taken: Option<u64>,
}

/// A robot's pose in the frame being assembled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Seen {
    /// None yet, or one not taken (dropped, or held in place of a first pose it disagreed with).
    No,
    /// Held as the robot's first.
    Held,
    /// Used.
    Used,
}

/// The newest complete frame of N robots, in robot index order, and its counts.
#[derive(Debug)]
pub struct PoseSlot {
    latest: Mutex<Latest>,
    partial: Mutex<Partial>,
    complete: Counter,
    old: Counter,
    incomplete: Counter,
    implausible: Counter,
    /// Poses farther than this from their robot's last are dropped; `None`: none is.
    motion: Option<MotionLimits>,
}

impl PoseSlot {
    /// The slot, dropping poses its robots cannot reach in time ([`plausible`]).
    pub fn with_motion(mut self, limits: MotionLimits) -> Self {
        self.motion = Some(limits);
        self
    }

    /// An empty slot for `robots` robots, taking any pose (see [`PoseSlot::with_motion`]).
    pub fn new(robots: usize) -> Self {
        Self {
            latest: Mutex::new(Latest {
                stamp: None,
                poses: vec![Pose::default(); robots],
                arrival: None,
            }),
            partial: Mutex::new(Partial {
                stamp: None,
                poses: vec![Pose::default(); robots],
                seen: vec![Seen::No; robots],
                accepted: vec![None; robots],
                taken: None,
            }),
            complete: Counter::default(),
            old: Counter::default(),
            incomplete: Counter::default(),
            implausible: Counter::default(),
            motion: None,
        }
    }

    /// Robots in a frame.
    pub fn robots(&self) -> usize {
        self.latest
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .poses
            .len()
    }

    /// The stamp a frame must be newer than: the newest frame's whose every pose was taken
    /// (used, or held as its robot's first), `None` before the first.
    pub fn newest_stamp(&self) -> Option<u64> {
        self.partial
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .taken
    }

    /// Takes the poses `(robot index, pose)` of stamp `stamp`, arrived at `arrival`: they
    /// complete the frame (with those of earlier calls for the same stamp) or wait for the
    /// rest. Returns whether a complete frame was published.
    pub fn offer(
        &self,
        stamp: u64,
        poses: impl Iterator<Item = (usize, Pose<f64>)>,
        arrival: Instant,
    ) -> bool {
        let mut guard = self.partial.lock().unwrap_or_else(PoisonError::into_inner);
        let p = &mut *guard;
        if p.taken.is_some_and(|n| stamp <= n) {
            self.old.bump();
            return false;
        }
        if p.stamp != Some(stamp) {
            if p.stamp.is_some() && p.seen.iter().any(|&s| s != Seen::No) {
                self.incomplete.bump();
            }
            p.stamp = Some(stamp);
            p.seen.iter_mut().for_each(|s| *s = Seen::No);
        }
        for (i, pose) in poses {
            let (Some(slot), Some(seen), Some(last)) =
                (p.poses.get_mut(i), p.seen.get_mut(i), p.accepted.get_mut(i))
            else {
                continue;
            };
            let since = last.map_or(Duration::ZERO, |t| arrival.saturating_duration_since(t.at));
            let verdict = follow(self.motion.as_ref(), last, since, pose, arrival);
            if verdict.disagrees() {
                self.implausible.bump();
            }
            *seen = match verdict {
                Verdict::Drop => continue,
                Verdict::Replace => Seen::No,
                Verdict::Hold => Seen::Held,
                Verdict::Use => Seen::Used,
            };
            *slot = pose;
        }
        if p.seen.contains(&Seen::No) {
            return false;
        }
        // Every pose taken: the stamps' order moves on, and the frame is used if none of its
        // poses is a first still held.
        p.taken = Some(stamp);
        p.stamp = None;
        if p.seen.contains(&Seen::Held) {
            return false;
        }
        let mut l = self.latest.lock().unwrap_or_else(PoisonError::into_inner);
        l.poses.copy_from_slice(&p.poses);
        l.stamp = Some(stamp);
        l.arrival = Some(arrival);
        self.complete.bump();
        true
    }
}

impl PoseSource for PoseSlot {
    fn newest(&self, out: &mut [Pose<f64>]) -> Option<Used> {
        let l = self.latest.lock().unwrap_or_else(PoisonError::into_inner);
        let (stamp, arrival) = (l.stamp?, l.arrival?);
        for (o, p) in out.iter_mut().zip(&l.poses) {
            *o = *p;
        }
        Some(Used { stamp, arrival })
    }

    fn counts(&self) -> Counts {
        Counts {
            complete: self.complete.get(),
            old: self.old.get(),
            incomplete: self.incomplete.get(),
            implausible: self.implausible.get(),
            ..Counts::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(x: f64) -> Pose<f64> {
        Pose::new(x, 0.0, 0.0)
    }

    #[test]
    fn a_frame_is_used_only_once_complete() {
        let slot = PoseSlot::new(2);
        let now = Instant::now();
        let mut out = [Pose::default(); 2];
        assert!(!slot.offer(5, [(0, pose(1.0))].into_iter(), now));
        assert_eq!(slot.newest(&mut out), None);
        assert!(slot.offer(5, [(1, pose(2.0))].into_iter(), now));
        assert_eq!(slot.newest(&mut out).map(|u| u.stamp), Some(5));
        assert_eq!(out, [pose(1.0), pose(2.0)]);
        // A robot missing from stamp 6, then stamp 7 whole: 6 is counted incomplete.
        assert!(!slot.offer(6, [(0, pose(3.0))].into_iter(), now));
        assert!(slot.offer(7, [(0, pose(4.0)), (1, pose(5.0))].into_iter(), now));
        assert_eq!(slot.counts().incomplete, 1);
        assert_eq!(slot.newest(&mut out).map(|u| u.stamp), Some(7));
    }

    #[test]
    fn stamps_not_newer_than_the_newest_are_dropped() {
        let slot = PoseSlot::new(1);
        let now = Instant::now();
        let mut out = [Pose::default(); 1];
        assert!(slot.offer(5_000, [(0, pose(1.0))].into_iter(), now));
        assert!(!slot.offer(4_999, [(0, pose(9.0))].into_iter(), now));
        assert!(!slot.offer(5_000, [(0, pose(9.0))].into_iter(), now));
        assert!(!slot.offer(3, [(0, pose(9.0))].into_iter(), now));
        assert_eq!(slot.counts().old, 3);
        assert_eq!(slot.newest(&mut out).map(|u| u.stamp), Some(5_000));
        assert_eq!(out[0], pose(1.0));
    }
}

#[cfg(test)]
mod motion_tests {
    use super::*;

    /// 2 m/s and 10 rad/s.
    const LIMITS: MotionLimits = MotionLimits {
        max_speed: 2.0,
        max_turn_rate: 10.0,
    };

    /// Instants `k` ms after now.
    fn clock() -> impl Fn(u64) -> Instant {
        let t0 = Instant::now();
        move |k| t0 + Duration::from_millis(k)
    }

    #[test]
    fn a_pose_its_robot_cannot_reach_in_time_is_dropped_and_counted() {
        let slot = PoseSlot::new(1).with_motion(LIMITS);
        let ms = clock();
        let mut out = [Pose::default(); 1];
        // The first pose is held until the next agrees with it.
        assert!(!slot.offer(1, [(0, Pose::new(0.0, 0.0, 0.0))].into_iter(), ms(0)));
        assert_eq!(slot.newest(&mut out), None);
        assert!(slot.offer(2, [(0, Pose::new(0.0, 0.0, 0.0))].into_iter(), ms(5)));
        // 10 ms later: 3 m away (a stray), then 1 cm away and turned 0.05 rad (real).
        assert!(!slot.offer(3, [(0, Pose::new(3.0, 0.0, 0.0))].into_iter(), ms(15)));
        assert!(slot.offer(4, [(0, Pose::new(0.01, 0.0, 0.05))].into_iter(), ms(15)));
        // A turn of half a turn in 10 ms is not a robot's either.
        assert!(!slot.offer(5, [(0, Pose::new(0.01, 0.0, 3.2))].into_iter(), ms(25)));
        assert_eq!(slot.counts().implausible, 2);
        assert_eq!(slot.newest(&mut out).map(|u| u.stamp), Some(4));
        assert_eq!(out[0], Pose::new(0.01, 0.0, 0.05));
        // 1.5 s after its last accepted pose, the robot can be 3 m away (moved while unseen).
        assert!(slot.offer(6, [(0, Pose::new(3.0, 0.0, 0.05))].into_iter(), ms(1_515)));
    }

    #[test]
    fn a_stray_first_pose_is_held_and_never_used() {
        let slot = PoseSlot::new(2).with_motion(LIMITS);
        let ms = clock();
        let mut out = [Pose::default(); 2];
        let frame = |a: f64, b: f64| [(0, Pose::new(a, 0.0, 0.0)), (1, Pose::new(b, 1.0, 0.0))];
        // Robot 1's first pose is a stray 4 m off, robot 0's is its own: nothing is used.
        assert!(!slot.offer(1, frame(0.0, 4.0).into_iter(), ms(0)));
        // The next frame is right: robot 0's agrees and is used, robot 1's replaces the stray
        // it disagrees with (either could have been the stray), so the frame waits.
        assert!(!slot.offer(2, frame(0.0, 0.0).into_iter(), ms(10)));
        assert_eq!(slot.newest(&mut out), None);
        assert_eq!(slot.counts().implausible, 1);
        // The one after agrees on both robots: the first frame used, and it is the robots'.
        assert!(slot.offer(3, frame(0.005, 0.005).into_iter(), ms(20)));
        assert_eq!(slot.newest(&mut out).map(|u| u.stamp), Some(3));
        assert_eq!(
            out,
            [Pose::new(0.005, 0.0, 0.0), Pose::new(0.005, 1.0, 0.0)]
        );
    }

    #[test]
    fn the_verdicts() {
        let track = |confirmed| Track {
            pose: Pose::new(0.0, 0.0, 0.0),
            at: 0_u8,
            confirmed,
        };
        let (near, far) = (Pose::new(0.01, 0.0, 0.0), Pose::new(3.0, 0.0, 0.0));
        let since = Duration::from_millis(10);
        let v = |t: Option<&Track<u8>>, to| judge(Some(&LIMITS), t, since, to);
        assert_eq!(v(None, &far), Verdict::Hold);
        assert_eq!(v(Some(&track(false)), &near), Verdict::Use);
        assert_eq!(v(Some(&track(false)), &far), Verdict::Replace);
        assert_eq!(v(Some(&track(true)), &near), Verdict::Use);
        assert_eq!(v(Some(&track(true)), &far), Verdict::Drop);
        // No limits: every pose is used, the first too.
        assert_eq!(judge(None, None::<&Track<u8>>, since, &far), Verdict::Use);
    }

    #[test]
    fn the_limits_hold_exactly_at_their_bound_and_not_past_it() {
        let from = Pose::new(0.0, 0.0, 3.1);
        let since = Duration::from_millis(100);
        // 2 m/s · 0.1 s + 5 cm = 0.25 m; 10 rad/s · 0.1 s + 0.25 rad = 1.25 rad, across ±π.
        let reach = 0.25 - 1e-9;
        assert!(plausible(
            &LIMITS,
            &from,
            since,
            &Pose::new(0.6 * reach, 0.8 * reach, 3.1)
        ));
        assert!(!plausible(
            &LIMITS,
            &from,
            since,
            &Pose::new(0.26, 0.0, 3.1)
        ));
        let turned = lf_core::wrap_angle(3.1 + 1.2);
        assert!(plausible(
            &LIMITS,
            &from,
            since,
            &Pose::new(0.0, 0.0, turned)
        ));
        let too_far = lf_core::wrap_angle(3.1 + 1.3);
        assert!(!plausible(
            &LIMITS,
            &from,
            since,
            &Pose::new(0.0, 0.0, too_far)
        ));
    }

    #[test]
    fn a_slot_without_limits_takes_any_pose() {
        let slot = PoseSlot::new(1);
        let now = Instant::now();
        assert!(slot.offer(1, [(0, Pose::new(0.0, 0.0, 0.0))].into_iter(), now));
        assert!(slot.offer(2, [(0, Pose::new(100.0, 0.0, 3.0))].into_iter(), now));
        assert_eq!(slot.counts().implausible, 0);
    }
}
