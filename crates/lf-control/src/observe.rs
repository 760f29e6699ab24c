//! What a real-time loop tells whoever logs and summarizes it: each tick's timing and, for
//! the ticks the law ran, the control sample's [`Frame`]; with each robot's record (what its
//! command sink put on the wire).

use crate::frame::Frame;
use std::time::Duration;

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
}

/// What a real-time loop tells whoever logs and summarizes. `records[i]` is what robot `i`'s
/// command sink put on its wire this tick (a servo link's SYNC WRITE, a chip's servos' packet).
pub trait Observer {
    /// After a tick whose commands are the law's: the frame (the measured poses are the only
    /// poses), its timing, and each robot's record.
    fn control(&mut self, frame: &Frame<'_>, timing: &TickTiming, records: &[Vec<u8>]);
    /// After every tick (the law's or a stop's), with each robot's record.
    fn tick(&mut self, timing: &TickTiming, records: &[Vec<u8>]);
}
