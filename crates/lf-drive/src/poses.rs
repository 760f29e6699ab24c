//! Poses in: the newest complete frame (every robot's pose of one stamp), shared between
//! whoever receives poses (the Vicon socket's thread, a caller pushing frames as Python does
//! with libmotioncapture) and the real-time loop, which copies it out at each tick through
//! [`PoseSource`].
//!
//! A frame is keyed by a `u64` stamp that grows with time (Vicon's frame numbers, with its
//! restarts counted in the high bits by the receiver; a pushed frame's count). Frames are
//! complete or not used: a robot missing from a frame leaves the frame unused, so a blind
//! robot shows as a stale pose. A stamp not newer than the newest used is dropped. What a
//! source's own wire may do (Vicon's restarts and foreign senders) its receiver handles.

use lf_core::Pose;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, PoisonError};
use std::time::Instant;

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

/// What a source received and dropped, counted: the slot's counts (complete, old,
/// incomplete) and its receiver's (the rest: zero for a source without a wire of its own).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    /// Datagrams received.
    pub received: u64,
    /// Complete frames made available to the loop.
    pub complete: u64,
    /// Dropped whole: short, wrong sizes, non-finite values, unknown names.
    pub malformed: u64,
    /// Dropped: from a source other than `--vicon-from`.
    pub foreign: u64,
    /// Dropped: a stamp not newer than the newest used.
    pub old: u64,
    /// Frames left incomplete (a robot missing) when a newer frame began.
    pub incomplete: u64,
    /// Tracker restarts (a large jump back in frame numbers).
    pub restarts: u64,
}

impl Counts {
    /// Every count by its name, in the order of the fields.
    pub fn named(&self) -> [(&'static str, u64); 7] {
        [
            ("received", self.received),
            ("complete", self.complete),
            ("malformed", self.malformed),
            ("foreign", self.foreign),
            ("old", self.old),
            ("incomplete", self.incomplete),
            ("restarts", self.restarts),
        ]
    }
}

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
    seen: Vec<bool>,
}

/// The newest complete frame of N robots, in robot index order, and its counts.
#[derive(Debug)]
pub struct PoseSlot {
    latest: Mutex<Latest>,
    partial: Mutex<Partial>,
    complete: Counter,
    old: Counter,
    incomplete: Counter,
}

impl PoseSlot {
    /// An empty slot for `robots` robots.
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
                seen: vec![false; robots],
            }),
            complete: Counter::default(),
            old: Counter::default(),
            incomplete: Counter::default(),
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

    /// The stamp of the newest complete frame, `None` before the first.
    pub fn newest_stamp(&self) -> Option<u64> {
        self.latest
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .stamp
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
        if self.newest_stamp().is_some_and(|n| stamp <= n) {
            self.old.bump();
            return false;
        }
        let mut guard = self.partial.lock().unwrap_or_else(PoisonError::into_inner);
        let p = &mut *guard;
        if p.stamp != Some(stamp) {
            if p.stamp.is_some() && p.seen.iter().any(|&s| s) {
                self.incomplete.bump();
            }
            p.stamp = Some(stamp);
            p.seen.iter_mut().for_each(|s| *s = false);
        }
        for (i, pose) in poses {
            if let (Some(slot), Some(seen)) = (p.poses.get_mut(i), p.seen.get_mut(i)) {
                *slot = pose;
                *seen = true;
            }
        }
        if !p.seen.iter().all(|&s| s) {
            return false;
        }
        let mut l = self.latest.lock().unwrap_or_else(PoisonError::into_inner);
        l.poses.copy_from_slice(&p.poses);
        l.stamp = Some(stamp);
        l.arrival = Some(arrival);
        p.stamp = None;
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
