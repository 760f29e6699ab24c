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

mod vicon {
    //! The same through the Vicon receiver's rules (`ViconStream`, its socket aside): a valid
    //! stream of Tracker's datagrams interleaved with junk, old frames, bursts of another
    //! numbering (each shorter than a restart's confirmation), next frames metres off,
    //! datagrams naming another body and datagrams from another sender.

    use super::*;
    use lf_drive::ViconOptions;
    use lf_drive::ViconStream;
    use lf_drive::vicon::{RESTART_CONFIRM, encode};
    use std::net::{IpAddr, Ipv4Addr};
    use std::sync::Arc;

    const NAMES: [&str; 2] = ["leader", "follower"];
    const TRACKER: IpAddr = IpAddr::V4(Ipv4Addr::LOCALHOST);
    const ELSEWHERE: IpAddr = IpAddr::V4(Ipv4Addr::new(10, 0, 0, 1));

    fn datagram(frame: u32, names: [&str; 2], poses: &[Pose<f64>]) -> Vec<u8> {
        let mut out = Vec::new();
        // Tracker sends millimetres and radians: the receiver's poses are these to the bit
        // only for round millimetres, so the valid stream moves in whole millimetres.
        encode(
            &mut out,
            frame,
            names
                .iter()
                .zip(poses)
                .map(|(n, p)| (*n, p.x, p.y, p.theta)),
        );
        out
    }

    #[derive(Debug, Clone)]
    enum Stray {
        Junk(Vec<u8>),
        Old { back: u32, x: f64 },
        Burst { start: u32, count: u32, x: f64 },
        Teleported { ahead: u32, off: f64 },
        OtherBody,
        OtherSender { x: f64 },
    }

    fn stray() -> impl Strategy<Value = Stray> {
        prop_oneof![
            proptest::collection::vec(any::<u8>(), 0..120).prop_map(Stray::Junk),
            (0..5_000_u32, -10.0..10.0_f64).prop_map(|(back, x)| Stray::Old { back, x }),
            (0..20_u32, 1..RESTART_CONFIRM, -10.0..10.0_f64)
                .prop_map(|(start, count, x)| Stray::Burst { start, count, x }),
            (1..50_u32, 1.0..20.0_f64).prop_map(|(ahead, off)| Stray::Teleported { ahead, off }),
            Just(Stray::OtherBody),
            (-10.0..10.0_f64).prop_map(|x| Stray::OtherSender { x }),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn the_receiver_gives_the_law_only_the_valid_streams_frames_in_order(
            steps in proptest::collection::vec(proptest::collection::vec((-10..=10_i32, -10..=10_i32, -40..=40_i32), 2), 1..100),
            strays in proptest::collection::vec(proptest::collection::vec(stray(), 0..3), 100),
        ) {
            let slot = Arc::new(PoseSlot::new(2).with_motion(LIMITS));
            let options = ViconOptions {
                bind: "127.0.0.1:0".parse().unwrap(),
                from: Some(TRACKER),
                names: NAMES.map(String::from).to_vec(),
            };
            let mut stream = ViconStream::new(&options, Arc::clone(&slot));
            let t0 = Instant::now();
            // Millimetres and milliradians, the robots 1 m apart.
            let mut truth = [(0_i32, 0_i32, 0_i32), (-1_000, 0, 0)];
            let mut out = [Pose::default(); 2];
            let pose = |(x, y, th): (i32, i32, i32)| {
                Pose::new(f64::from(x) / 1e3, f64::from(y) / 1e3, f64::from(th) / 1e3)
            };
            for (k, (moves, between)) in steps.iter().zip(&strays).enumerate() {
                let frame = 20_000 + k as u32;
                let arrival = t0 + FRAME * k as u32;
                for (t, (dx, dy, dth)) in truth.iter_mut().zip(moves) {
                    *t = (t.0 + dx, t.1 + dy, (t.2 + dth).clamp(-3_000, 3_000));
                }
                let seen = truth.map(pose);
                stream.take(&datagram(frame, NAMES, &seen), TRACKER, arrival);
                let used = stream.newest(&mut out).expect("a frame");
                prop_assert_eq!(used.stamp as u32, frame);
                prop_assert!((out[0].x - seen[0].x).abs() < 1e-9 && (out[1].y - seen[1].y).abs() < 1e-9);
                let at = arrival + FRAME / 2;
                for s in between {
                    let far = |off: f64| seen.map(|p| Pose::new(p.x + off, p.y, p.theta));
                    let anywhere = |x: f64| [Pose::new(x, x, 0.0); 2];
                    match s {
                        Stray::Junk(bytes) => stream.take(bytes, TRACKER, at),
                        Stray::Old { back, x } => {
                            stream.take(&datagram(frame.saturating_sub(*back), NAMES, &anywhere(*x)), TRACKER, at)
                        }
                        Stray::Burst { start, count, x } => {
                            for i in 0..*count {
                                stream.take(&datagram(start + i, NAMES, &anywhere(*x)), TRACKER, at);
                            }
                        }
                        Stray::Teleported { ahead, off } => {
                            stream.take(&datagram(frame + ahead, NAMES, &far(*off)), TRACKER, at)
                        }
                        Stray::OtherBody => {
                            stream.take(&datagram(frame + 1, ["leader", "intruder"], &far(0.0)), TRACKER, at)
                        }
                        Stray::OtherSender { x } => {
                            stream.take(&datagram(frame + 1, NAMES, &anywhere(*x)), ELSEWHERE, at)
                        }
                    }
                    let still = stream.newest(&mut out).expect("a frame");
                    prop_assert_eq!(still.stamp as u32, frame, "{:?}", s);
                    prop_assert!((out[0].x - seen[0].x).abs() < 1e-9, "{:?}", s);
                }
            }
            // Bursts between two frames may add up to a restart's confirmation (the rules follow
            // it); its frames' poses, metres from the robots, still never reached the law.
        }
    }
}
