//! Only real frames reach the law: any interleaving of a valid stream of frames (robots moving
//! within their limits, with a motion capture's noise) with stray ones (old stamps, newer
//! stamps, every pose metres off), strays first included, leaves in the slot after every
//! offer nothing until two valid frames agree, then exactly the newest valid frame, its
//! stamps only growing. The slot's rules, as a model the test follows: a stamp not newer than
//! the newest frame taken is dropped; a robot's first pose is held (the frame then taken, not
//! used); a pose that disagrees with a held one replaces it (the frame not taken); one that
//! agrees with the robot's last is used; a stray never agrees with anything.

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

/// What comes between two valid frames (or before the first): every robot's pose moved
/// towards `angle`, the `m`-th stray of the run `5 (m + 1)` metres from its robot's true pose.
/// So no stray agrees with a robot's pose or another stray's: over the run's 1.2 s a robot
/// reaches 2.45 m at most (its limits and slack), and moves 1.7 m at most.
#[derive(Debug, Clone)]
enum Stray {
    /// A stamp `back` older than the last valid frame's.
    Old { back: u64, angle: f64 },
    /// A stamp `ahead` newer than the next valid frame's would be.
    Teleported { ahead: u64, angle: f64 },
}

fn stray() -> impl Strategy<Value = Stray> {
    prop_oneof![
        (0..50_u64, -3.2..3.2_f64).prop_map(|(back, angle)| Stray::Old { back, angle }),
        (0..200_u64, -3.2..3.2_f64).prop_map(|(ahead, angle)| Stray::Teleported { ahead, angle }),
    ]
}

/// The model's state of every robot (strays move all robots alike, so all share it).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Modelled {
    None,
    HeldValid,
    HeldStray,
    Used,
}

/// The model: what the slot does with a frame of stamp `stamp`, valid or stray; whether it
/// is used.
fn model(taken: &mut Option<u64>, track: &mut Modelled, stamp: u64, valid: bool) -> bool {
    if taken.is_some_and(|t| stamp <= t) {
        return false; // old
    }
    let (next, take) = match (*track, valid) {
        (Modelled::None, true) => (Modelled::HeldValid, true),
        (Modelled::None, false) => (Modelled::HeldStray, true),
        (Modelled::HeldValid | Modelled::Used, true) => (Modelled::Used, true),
        (Modelled::Used, false) => (Modelled::Used, false), // dropped
        (Modelled::HeldValid | Modelled::HeldStray, false) | (Modelled::HeldStray, true) => (
            if valid {
                Modelled::HeldValid
            } else {
                Modelled::HeldStray
            },
            false,
        ),
    };
    let used = take && next == Modelled::Used;
    if take {
        *taken = Some(stamp);
    }
    *track = next;
    used
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn the_slot_holds_the_newest_valid_frame_whatever_strays_come_between(
        steps in proptest::collection::vec(proptest::collection::vec(step(), ROBOTS), 1..120),
        strays in proptest::collection::vec(proptest::collection::vec(stray(), 0..3), 121),
    ) {
        let slot = PoseSlot::new(ROBOTS).with_motion(LIMITS);
        let t0 = Instant::now();
        let mut truth: Vec<Pose<f64>> = (0..ROBOTS).map(|i| Pose::new(i as f64, 0.0, 0.0)).collect();
        let mut out = [Pose::default(); ROBOTS];
        let (mut taken, mut track) = (None, Modelled::None);
        // The valid frame the slot holds (its stamp and poses), and the strays sent so far.
        let mut held: Option<(u64, Vec<Pose<f64>>)> = None;
        let mut sent = 0;
        let mut last_stamp = 0;
        // Gap 0 comes before the first valid frame, gap k + 1 after frame k (stamped around
        // `stamp`, 999 before the first).
        for (k, gap) in strays.iter().enumerate().take(steps.len() + 1) {
            let stamp = 999 + k as u64;
            let arrival = t0 + FRAME * k as u32 + FRAME / 2;
            for s in gap {
                let (at, angle) = match *s {
                    Stray::Old { back, angle } => (stamp.saturating_sub(back), angle),
                    Stray::Teleported { ahead, angle } => (stamp + 1 + ahead, angle),
                };
                sent += 1;
                let off = 5.0 * sent as f64;
                let poses = truth
                    .iter()
                    .map(|p| Pose::new(p.x + off * angle.cos(), p.y + off * angle.sin(), p.theta));
                prop_assert!(!slot.offer(at, poses.enumerate(), arrival));
                prop_assert!(!model(&mut taken, &mut track, at, false));
                let now = slot.newest(&mut out);
                prop_assert_eq!(now.map(|u| u.stamp), held.as_ref().map(|h| h.0));
                if let Some((_, poses)) = &held {
                    prop_assert_eq!(&out[..], &poses[..]);
                }
            }
            let Some(moves) = steps.get(k) else { break };
            let stamp = 1_000 + k as u64;
            let arrival = t0 + FRAME * (k as u32 + 1);
            let seen: Vec<Pose<f64>> = truth
                .iter_mut()
                .zip(moves)
                .map(|(p, [dx, dy, dth, nxy, nth])| {
                    *p = Pose::new(p.x + dx, p.y + dy, lf_core::wrap_angle(p.theta + dth));
                    Pose::new(p.x + nxy, p.y - nxy, lf_core::wrap_angle(p.theta + nth))
                })
                .collect();
            let used = model(&mut taken, &mut track, stamp, true);
            prop_assert_eq!(slot.offer(stamp, seen.iter().copied().enumerate(), arrival), used);
            if used {
                held = Some((stamp, seen.clone()));
            }
            // Once a frame is used, every valid frame after it is.
            prop_assert!(used || held.is_none());
            match (slot.newest(&mut out), &held) {
                (None, None) => {}
                (Some(u), Some((stamp, poses))) => {
                    prop_assert_eq!(u.stamp, *stamp);
                    prop_assert_eq!(&out[..], &poses[..]);
                    prop_assert!(u.stamp >= last_stamp);
                    last_stamp = u.stamp;
                }
                (now, held) => prop_assert!(false, "{now:?} against {held:?}"),
            }
        }
        // Two valid frames with no stray before or between them are the first used.
        if steps.len() >= 2 && strays[0].is_empty() && strays[1].is_empty() {
            prop_assert!(held.is_some());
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
                if k == 0 {
                    // The first frame's poses are held until the next frame agrees with them
                    // (the slot's own test has strays before that; here the next comes first).
                    prop_assert_eq!(stream.newest(&mut out), None);
                    continue;
                }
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
