//! Only real frames reach the law: any interleaving of a valid stream of frames (robots moving
//! within their limits, with a motion capture's noise) with stray ones (old stamps with any
//! poses, newer stamps with poses metres off) leaves in the slot, after every offer, exactly
//! the newest valid frame, its stamps only growing.

use lf_control::MotionLimits;
use lf_core::Pose;
use lf_drive::{PoseSlot, PoseSource};
use proptest::prelude::*;
use std::time::{Duration, Instant};

const ROBOTS: usize = 3;
/// The slot's limits: 2 m/s, 10 rad/s.
const LIMITS: MotionLimits = MotionLimits {
    max_speed: 2.0,
    max_turn_rate: 10.0,
};
/// Frames of the valid stream are 10 ms apart (100 Hz).
const FRAME: Duration = Duration::from_millis(10);

/// One step of a robot: at most 1.4 m/s and 5 rad/s over a frame, and up to 5 mm / 10 mrad of
/// noise on the pose seen (all inside the limits and their slack).
fn step() -> impl Strategy<Value = [f64; 5]> {
    [
        -0.01..0.01_f64,
        -0.01..0.01_f64,
        -0.05..0.05_f64,
        -0.005..0.005_f64,
        -0.01..0.01_f64,
    ]
}

/// What comes between two valid frames.
#[derive(Debug, Clone)]
enum Stray {
    /// A stamp not newer than the newest valid one, any poses (Tracker's old numbering).
    Old { back: u64, x: f64 },
    /// A newer stamp (another numbering, or the next frame's), every pose metres off.
    Teleported { ahead: u64, off: f64, angle: f64 },
}

fn stray() -> impl Strategy<Value = Stray> {
    prop_oneof![
        (0..50_u64, -10.0..10.0_f64).prop_map(|(back, x)| Stray::Old { back, x }),
        (0..1_000_000_u64, 1.0..20.0_f64, -3.2..3.2_f64)
            .prop_map(|(ahead, off, angle)| Stray::Teleported { ahead, off, angle }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn the_slot_holds_the_newest_valid_frame_whatever_strays_come_between(
        steps in proptest::collection::vec(proptest::collection::vec(step(), ROBOTS), 1..120),
        strays in proptest::collection::vec(proptest::collection::vec(stray(), 0..3), 120),
    ) {
        let slot = PoseSlot::new(ROBOTS).with_motion(LIMITS);
        let t0 = Instant::now();
        let mut truth: Vec<Pose<f64>> = (0..ROBOTS).map(|i| Pose::new(i as f64, 0.0, 0.0)).collect();
        let mut out = [Pose::default(); ROBOTS];
        let mut last_stamp = 0;
        for (k, (moves, between)) in steps.iter().zip(&strays).enumerate() {
            let stamp = 1_000 + k as u64;
            let arrival = t0 + FRAME * k as u32;
            let seen: Vec<Pose<f64>> = truth
                .iter_mut()
                .zip(moves)
                .map(|(p, [dx, dy, dth, nxy, nth])| {
                    *p = Pose::new(p.x + dx, p.y + dy, lf_core::wrap_angle(p.theta + dth));
                    Pose::new(p.x + nxy, p.y - nxy, lf_core::wrap_angle(p.theta + nth))
                })
                .collect();
            prop_assert!(slot.offer(stamp, seen.iter().copied().enumerate(), arrival));
            let used = slot.newest(&mut out).expect("a frame");
            prop_assert_eq!(used.stamp, stamp);
            prop_assert_eq!(&out[..], &seen[..]);
            prop_assert!(used.stamp > last_stamp);
            last_stamp = used.stamp;
            // The strays before the next valid frame, arriving just after this one.
            for s in between {
                let (at, poses): (u64, Vec<Pose<f64>>) = match *s {
                    Stray::Old { back, x } => {
                        (stamp.saturating_sub(back), vec![Pose::new(x, x, 0.0); ROBOTS])
                    }
                    Stray::Teleported { ahead, off, angle } => (
                        stamp + 1 + ahead,
                        truth
                            .iter()
                            .map(|p| Pose::new(p.x + off * angle.cos(), p.y + off * angle.sin(), p.theta))
                            .collect(),
                    ),
                };
                prop_assert!(!slot.offer(at, poses.into_iter().enumerate(), arrival + FRAME / 2));
                let still = slot.newest(&mut out).expect("a frame");
                prop_assert_eq!(still.stamp, stamp);
                prop_assert_eq!(&out[..], &seen[..]);
            }
        }
    }
}
