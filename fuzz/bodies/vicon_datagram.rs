//! Vicon datagrams on any bytes: never a panic; a datagram accepted has every object's name a
//! robot's and every pose finite; and the frame slot, fed what was accepted, only ever holds
//! finite poses.
use lf_drive::vicon::Datagram;
use lf_drive::{PoseSlot, PoseSource};
use std::time::Instant;

const NAMES: [&[u8]; 2] = [b"leader", b"follower"];

/// One input: what this target holds, checked on `data` (panics where it does not hold).
pub fn run(data: &[u8]) {
    let known = |n: &[u8]| NAMES.contains(&n);
    if let Ok(d) = Datagram::parse(data, known) {
        let slot = PoseSlot::new(2);
        let poses = d.objects().map(|o| {
            assert!(known(o.name));
            assert!(o.x.is_finite() && o.y.is_finite() && o.theta.is_finite());
            let i = NAMES.iter().position(|n| *n == o.name).unwrap_or(0);
            (i, lf_core::Pose::new(o.x, o.y, o.theta))
        });
        slot.offer(u64::from(d.frame), poses, Instant::now());
        let mut out = [lf_core::Pose::default(); 2];
        if slot.newest(&mut out).is_some() {
            assert!(
                out.iter()
                    .all(|p| p.x.is_finite() && p.y.is_finite() && p.theta.is_finite())
            );
        }
    }
}
