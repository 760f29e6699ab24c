//! Robots this loop computes but another process drives (one process a robot): the twist
//! each one's own process sent, heard from its command topic, which its followers here feed
//! forward (the paper's `u_p` in eq. (6)); where that goes silent, the twist estimated from
//! its last two measured poses (`lf_core::twist_estimate`).

use lf_core::Twist;
use std::time::Instant;

/// Where a robot's twist in a sample comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Heard {
    /// Its law, here (a robot this loop drives, or one no robot here follows).
    Here,
    /// What its own process sent, heard recently.
    Twist(Twist<f64>),
    /// Its process went silent: estimated from its poses.
    Silent,
}

/// The twists of robots driven elsewhere.
pub trait Peers: Sync {
    /// Each robot's source at `now`, into `out` (N, robot index order).
    fn heard(&self, now: Instant, out: &mut [Heard]);
}
