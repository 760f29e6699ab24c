//! `FormationTree::step_lanes` (every heading's trig computed first, `L::WIDTH` robots at a
//! time, then the walk robot after robot or, with room for it, level by level in lanes) against
//! `FormationTree::step_shaped` (robot after robot): for generated trees, poses (raw bit
//! patterns, coincident robots, large headings among plausible ones), targets and both parent
//! twists, the same outcome and the same bits, at one lane, at four (`F64x4`) and in one AVX
//! register (`lf_core::avx2`, where this processor has AVX2); and `lf_core::batch::advance`
//! against `Pose::advance`, the same way.
#![allow(unsafe_code)] // the calls into lf_core::avx2, each after the processor's check
use lf_core::lanes::{F64x4, Kernel, Lanes};
use lf_core::{
    AX12W_NO_LOAD_SPEED, Drive, Edge, EdgeState, Follower, Formation, FormationTree, Gains,
    LaneRoom, Leader, LeaderGains, Mecanum, ParentTwist, Pose, Profile, Relative, SampleInput,
    SampleOutput, Saturated, TrajectorySample, WorldVelocity, true_error,
};

/// Which path computes a sample: robot after robot, or in lanes of one `f64`, of `F64x4`, or in
/// one AVX register (`lf_core::avx2`, 4 lanes as `F64x4` has, so not told apart by a width).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Path {
    RobotAfterRobot,
    OneLane,
    F64x4,
    Avx,
}

/// What room a sample in lanes is given: for the heading trigs alone (the walk robot after
/// robot), or for the walk level by level too.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Room {
    Trig,
    Levels,
}

/// Whether this processor runs `lf_core::avx2`.
fn avx2() -> bool {
    std::arch::is_x86_feature_detected!("avx2")
}

use proptest::prelude::*;

/// A coordinate: mostly plausible, sometimes a raw bit pattern or a heading far from zero.
fn value(scale: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        12 => -scale..scale,
        1 => any::<u64>().prop_map(f64::from_bits),
        1 => -1e7..1e7_f64,
        1 => Just(0.0),
    ]
}

fn pose() -> impl Strategy<Value = Pose<f64>> {
    (value(3.0), value(3.0), value(4.0)).prop_map(|(x, y, t)| Pose::new(x, y, t))
}

/// Parents (each before its robot), edge kinds, minimum distances and poses for N robots; one
/// robot in five placed on its parent's spot (too close) unless the case has none.
/// Each edge's parent, kind and minimum distance; the poses; which robots sit on their parent.
type Case = (Vec<(usize, u8, f64)>, Vec<Pose<f64>>, Vec<bool>);

fn case() -> impl Strategy<Value = Case> {
    (1_usize..14).prop_flat_map(|n| {
        let edges: Vec<_> = (1..n)
            .map(|i| (0..i, 0_u8..3, prop_oneof![Just(0.05), 0.001..0.5_f64]))
            .collect();
        (
            edges,
            proptest::collection::vec(pose(), n),
            proptest::collection::vec(proptest::bool::weighted(0.2), n),
        )
    })
}

fn edge((parent, kind, min): (usize, u8, f64)) -> Edge<f64> {
    let formation = match kind {
        0 => Formation::rigid_body(0.35, 0.3).unwrap(),
        1 => Formation::marching(0.3).unwrap(),
        _ => Formation::rigid_body(0.5, -2.0).unwrap(),
    };
    Edge::new(
        parent,
        Follower::new(Gains::paper(), min).unwrap(),
        formation,
    )
}

const STILL: Saturated<f64> = Saturated {
    twist: lf_core::Twist {
        vx: 0.0,
        vy: 0.0,
        omega: 0.0,
    },
    wheels: [0.0; 4],
    scale: 1.0,
    acted: false,
};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    #[test]
    fn every_width_advances_the_poses_to_pose_advances_bits(
        poses in proptest::collection::vec(pose(), 0..11),
        twists in proptest::collection::vec(
            (value(1.0), value(1.0), prop_oneof![value(2.0), -1e-3..1e-3_f64, Just(-0.0)]),
            11,
        ),
        h in prop_oneof![Just(0.117), 1e-4..0.5_f64],
    ) {
        let commands: Vec<_> = twists
            .iter()
            .map(|&(vx, vy, omega)| Saturated { twist: lf_core::Twist { vx, vy, omega }, ..STILL })
            .collect();
        let want: Vec<_> = poses
            .iter()
            .zip(&commands)
            .map(|(p, u)| format!("{:?}", p.advance(&u.twist, h)))
            .collect();
        for path in [Path::OneLane, Path::F64x4, Path::Avx] {
            let mut got = poses.clone();
            match path {
                Path::OneLane => lf_core::batch::advance::<f64>(&mut got, &commands, h),
                Path::F64x4 => lf_core::batch::advance::<F64x4>(&mut got, &commands, h),
                // SAFETY: AVX2 found by `avx2()`.
                Path::Avx if avx2() => unsafe { lf_core::avx2::advance(&mut got, &commands, h) },
                _ => continue,
            }
            let got: Vec<_> = got.iter().map(|p| format!("{p:?}")).collect();
            prop_assert_eq!(&got, &want, "{:?}", path);
        }
    }

    #[test]
    fn every_width_gives_the_robot_after_robot_bits(
        (spec, mut measured, on_parent) in case(),
        previous in proptest::collection::vec(pose(), 13),
        target in (pose(), value(5.0), value(5.0), value(3.0)),
        t in value(100.0),
        estimated in any::<bool>(),
    ) {
        for (i, &(parent, _, _)) in spec.iter().enumerate() {
            if on_parent[i + 1] {
                measured[i + 1] = measured[parent];
            }
        }
        let edges: Vec<_> = spec.iter().copied().map(edge).collect();
        let tree = FormationTree::new(&edges).unwrap();
        let n = tree.robots();
        let leader = Leader::new(LeaderGains::paper());
        let drive = Drive::new(Mecanum::paper(), Some(AX12W_NO_LOAD_SPEED)).unwrap();
        let (pose, vx, vy, omega) = target;
        let target = TrajectorySample { pose, velocity: WorldVelocity::new(vx, vy, omega) };
        let input = SampleInput {
            leader: &leader,
            drive: &drive,
            t,
            target: &target,
            measured: &measured,
            parent_twist: if estimated {
                ParentTwist::Estimated { previous: Some(&previous[..n]), period_secs: 0.117 }
            } else {
                ParentTwist::Commanded
            },
        };
        // One lane, `F64x4` and one AVX register, each robot after robot and level by level
        // (`lf_control::simd` runs `F64x4` the first way, the AVX register the second).
        let run = |path: Path, room: Room| {
            let (mut commands, mut states) = (vec![STILL; n], vec![EdgeState::default(); n - 1]);
            let mut trig = vec![(0.0, 0.0); n];
            let mut levels = vec![0; lf_core::level_room(n)];
            let room = LaneRoom {
                trig: &mut trig,
                levels: (room == Room::Levels).then_some(&mut levels[..]),
            };
            let output = SampleOutput { commands: &mut commands, states: &mut states };
            let identity = |_: usize, _: &Pose<f64>, _: (f64, f64), u| Ok(u);
            let result = match path {
                Path::RobotAfterRobot => tree.step_shaped(&input, output, identity),
                Path::OneLane => tree.step_lanes::<f64>(&input, room, output, identity),
                Path::F64x4 => tree.step_lanes::<F64x4>(&input, room, output, identity),
                // SAFETY: called only where `avx2()` found AVX2.
                Path::Avx => unsafe {
                    lf_core::avx2::step_lanes(&tree, &input, room, output, identity)
                },
            };
            // `{:?}` of an f64 is its shortest round trip: equal strings are equal bits (up to
            // a NaN's payload, and the commands of an accepted sample are finite). A refused
            // sample's outputs are partly written, differently level by level: the refusal
            // alone is compared.
            match result {
                Ok(()) => format!("Ok {commands:?} {states:?}"),
                Err(e) => format!("{e:?}"),
            }
        };
        let scalar = run(Path::RobotAfterRobot, Room::Trig);
        let paths = [
            (Path::OneLane, Room::Trig),
            (Path::OneLane, Room::Levels),
            (Path::F64x4, Room::Trig),
            (Path::F64x4, Room::Levels),
            (Path::Avx, Room::Trig),
            (Path::Avx, Room::Levels),
        ];
        for (path, room) in paths {
            if path == Path::Avx && !avx2() {
                continue;
            }
            prop_assert_eq!(&run(path, room), &scalar, "{:?} {:?}", path, room);
        }
    }
}

/// `lf_core::batch::true_errors` over lanes `L`, as a kernel (for `lf_core::avx2::run`).
struct TrueErrors<'a> {
    edges: &'a [Edge<f64>],
    truth: &'a [Pose<f64>],
    commands: &'a [Saturated<f64>],
    t: f64,
    out: &'a mut [Relative<f64>],
}

impl Kernel for TrueErrors<'_> {
    type Output = ();
    #[inline(always)]
    fn run<L: Lanes>(self) {
        lf_core::batch::true_errors::<L>(self.edges, self.truth, self.commands, self.t, self.out);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    /// The summary's true errors in lanes are `true_error`'s, edge by edge, at one lane, at
    /// four and in one AVX register: for generated trees of every formation kind (a flexible
    /// one's reference from its profiles), poses as `case` makes them (raw bit patterns,
    /// coincident robots, headings far beyond 3π) and parents' turn rates.
    #[test]
    fn every_width_gives_true_errors_bits(
        (spec, mut truth, on_parent) in case(),
        omegas in proptest::collection::vec(value(2.0), 13),
        t in value(100.0),
        flexible in any::<bool>(),
    ) {
        for (i, &(parent, _, _)) in spec.iter().enumerate() {
            if on_parent[i + 1] {
                truth[i + 1] = truth[parent];
            }
        }
        let wave = |mean, amplitude| Profile::new(mean, amplitude, 7.0, 0.4).unwrap();
        let edges: Vec<_> = spec
            .iter()
            .map(|&(parent, kind, min)| match (kind, flexible) {
                (2, true) => Edge::new(
                    parent,
                    Follower::new(Gains::paper(), min).unwrap(),
                    Formation::flexible(wave(0.4, 0.1), wave(0.3, 0.5), wave(0.0, 0.2)).unwrap(),
                ),
                _ => edge((parent, kind, min)),
            })
            .collect();
        let commands: Vec<_> = omegas
            .iter()
            .take(truth.len())
            .map(|&omega| Saturated { twist: lf_core::Twist { omega, ..STILL.twist }, ..STILL })
            .collect();
        let want: Vec<_> = edges
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let u = commands[e.parent()].twist.omega;
                format!("{:?}", true_error(e.formation(), &truth[e.parent()], &truth[i + 1], u, t))
            })
            .collect();
        for path in [Path::OneLane, Path::F64x4, Path::Avx] {
            let mut out = vec![Relative::default(); edges.len()];
            let kernel = TrueErrors { edges: &edges, truth: &truth, commands: &commands, t, out: &mut out };
            match path {
                Path::OneLane => kernel.run::<f64>(),
                Path::F64x4 => kernel.run::<F64x4>(),
                // SAFETY: AVX2 found by `avx2()`.
                Path::Avx if avx2() => unsafe { lf_core::avx2::run(kernel) },
                _ => continue,
            }
            // `{:?}` of an f64 is its shortest round trip: equal strings are equal bits (up to
            // a NaN's payload).
            let got: Vec<_> = out.iter().map(|e| format!("{e:?}")).collect();
            prop_assert_eq!(&got, &want, "{:?}", path);
        }
    }
}

#[test]
fn room_for_the_wrong_number_of_heading_trigs_or_levels_is_refused_by_name() {
    let edges = [edge((0, 0, 0.05))];
    let tree = FormationTree::new(&edges).unwrap();
    let leader = Leader::new(LeaderGains::paper());
    let drive = Drive::new(Mecanum::paper(), Some(AX12W_NO_LOAD_SPEED)).unwrap();
    let target = TrajectorySample {
        pose: Pose::default(),
        velocity: WorldVelocity::new(0.0, 0.0, 0.0),
    };
    let measured = [Pose::new(0.35, 0.0, 0.0), Pose::default()];
    let input = SampleInput {
        leader: &leader,
        drive: &drive,
        t: 0.0,
        target: &target,
        measured: &measured,
        parent_twist: ParentTwist::Commanded,
    };
    let (mut commands, mut states) = ([STILL; 2], [EdgeState::default()]);
    // Room for one heading of two, then for the levels of three robots.
    for (headings, levels, what) in [(1, 6, "heading trigs"), (2, 9, "level room")] {
        let mut trig = vec![(0.0, 0.0); headings];
        let mut levels = vec![0; levels];
        let room = LaneRoom {
            trig: &mut trig,
            levels: Some(&mut levels),
        };
        let output = SampleOutput {
            commands: &mut commands,
            states: &mut states,
        };
        let e = tree
            .step_lanes::<F64x4>(&input, room, output, |_, _, _, u| Ok(u))
            .unwrap_err();
        assert_eq!(e.robot, 0);
        assert!(e.to_string().contains(what), "{e}");
    }
}
