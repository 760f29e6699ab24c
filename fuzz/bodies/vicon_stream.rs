//! The Vicon receiver's whole state machine (`ViconStream`: senders, parsing, Tracker's
//! restarts, frame assembly, the motion limits) on any sequence of datagrams: never a panic;
//! the frame the loop would read only ever moves to a newer stamp, its poses finite, and every
//! datagram is counted received (those of another sender or malformed among them).
//!
//! The input is a sequence of datagrams, each `[flags, length, bytes…]`: bit 0 of `flags`
//! sends it from another address, bits 1–7 are the milliseconds since the one before.
use lf_drive::{PoseSlot, PoseSource, ViconOptions, ViconStream};
use std::net::{IpAddr, Ipv4Addr};
use std::sync::Arc;
use std::time::{Duration, Instant};

const TRACKER: IpAddr = IpAddr::V4(Ipv4Addr::LOCALHOST);
const ELSEWHERE: IpAddr = IpAddr::V4(Ipv4Addr::new(10, 0, 0, 1));

/// One input: what this target holds, checked on `data` (panics where it does not hold).
pub fn run(data: &[u8]) {
    let limits = lf_sim::MotionLimits {
        max_speed: 2.0,
        max_turn_rate: 10.0,
    };
    let slot = Arc::new(PoseSlot::new(2).with_motion(limits));
    let options = ViconOptions {
        bind: "127.0.0.1:0".parse().unwrap(),
        from: Some(TRACKER),
        names: vec!["leader".into(), "follower".into()],
    };
    let mut stream = ViconStream::new(&options, Arc::clone(&slot));
    let mut at = Instant::now();
    let mut rest = data;
    let mut newest: Option<u64> = None;
    let mut out = [lf_core::Pose::default(); 2];
    let mut sent = 0;
    while let [flags, len, tail @ ..] = rest {
        let n = usize::from(*len).min(tail.len());
        let (datagram, next) = tail.split_at(n);
        rest = next;
        at += Duration::from_millis(u64::from(flags >> 1));
        let source = if flags & 1 == 1 { ELSEWHERE } else { TRACKER };
        stream.take(datagram, source, at);
        sent += 1;
        if let Some(used) = stream.newest(&mut out) {
            assert!(
                newest.is_none_or(|n| used.stamp >= n),
                "the frame went back"
            );
            newest = Some(used.stamp);
            assert!(
                out.iter()
                    .all(|p| p.x.is_finite() && p.y.is_finite() && p.theta.is_finite())
            );
        }
    }
    let c = stream.counts();
    assert_eq!(c.received, sent);
    assert!(c.foreign + c.malformed <= c.received);
}
