//! What a real-time loop tells whoever logs and summarizes it: each tick's timing and, for
//! the ticks the law ran, the control sample's [`Sample`]; with each robot's record (what its
//! command sink put on the wire).

use crate::sample::Sample;
use std::time::Duration;

/// What a source received and dropped, counted: a real-time loop's frame slot's counts
/// (complete, old, incomplete, implausible) and its receiver's (the rest: zero for a source
/// without a wire of its own).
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
    /// Poses dropped: farther from their robot's last accepted pose than it can move.
    pub implausible: u64,
    /// Poses dropped: stamped ahead of this machine's clock (a source with wall-time stamps).
    pub future: u64,
}

impl Counts {
    /// Every count by its name, in the order of the fields.
    pub fn named(&self) -> [(&'static str, u64); 9] {
        [
            ("received", self.received),
            ("complete", self.complete),
            ("malformed", self.malformed),
            ("foreign", self.foreign),
            ("old", self.old),
            ("incomplete", self.incomplete),
            ("restarts", self.restarts),
            ("implausible", self.implausible),
            ("future", self.future),
        ]
    }
}

/// One tick's timing.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TickTiming {
    /// The tick's index k.
    pub k: u64,
    /// Wake − planned.
    pub lateness: Duration,
    /// Wake → the last byte written.
    pub latency: Duration,
    /// Wake − arrival of the frame used (zero when none was used).
    pub pose_age: Duration,
    /// Its work ended after the next tick's planned time.
    pub missed: bool,
    /// The robots were held at zero speed (stale motion capture).
    pub stale: bool,
    /// The stamp of the frame used (for Vicon, its frame number in the low 32 bits).
    pub stamp: u64,
    /// What the pose source had counted by this tick (every kind of drop, so far).
    pub counts: Counts,
}

/// What a real-time loop tells whoever logs and summarizes. `records[i]` is what robot `i`'s
/// command sink put on its wire this tick (a servo link's SYNC WRITE, a chip's servos' packet).
pub trait Observer {
    /// After a tick whose commands are the law's: the sample (the measured poses are the only
    /// poses), its timing, and each robot's record.
    fn control(&mut self, sample: &Sample<'_>, timing: &TickTiming, records: &[Vec<u8>]);
    /// After every tick (the law's or a stop's), with each robot's record.
    fn tick(&mut self, timing: &TickTiming, records: &[Vec<u8>]);
}
