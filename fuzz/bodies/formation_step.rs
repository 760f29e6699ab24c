//! One control sample of a three-robot tree (a rigid and a marching edge) on any measured
//! poses, target, time and previous poses, commanded or estimated parent twists: never a
//! panic; `Ok` only for finite inputs, with every command within the wheel limit and every edge
//! state finite.
use crate::common::{check_saturated, f, finite};
use lf_core::{
    AX12W_NO_LOAD_SPEED, Drive, Edge, EdgeState, Follower, Formation, FormationTree, Gains, Leader,
    LeaderGains, Mecanum, ParentTwist, Pose, SampleInput, SampleOutput, Saturated,
    TrajectorySample, Twist, WorldVelocity,
};

/// One input: what this target holds, checked on `data` (panics where it does not hold).
pub fn run(data: &[u8]) {
    let v: Vec<f64> = (0..25).map(|i| f(data, i)).collect();
    let (Ok(rigid), Ok(marching)) = (Formation::rigid_body(0.35, 0.0), Formation::marching(0.3))
    else {
        return;
    };
    let Ok(law) = Follower::new(Gains::paper(), 0.05) else {
        return;
    };
    let edges = [Edge::new(0, law, rigid), Edge::new(1, law, marching)];
    let Ok(tree) = FormationTree::new(&edges) else {
        return;
    };
    let Ok(drive) = Drive::new(Mecanum::paper(), Some(AX12W_NO_LOAD_SPEED)) else {
        return;
    };
    let measured = [0, 3, 6].map(|i| Pose::new(v[i], v[i + 1], v[i + 2]));
    let previous = [9, 12, 15].map(|i| Pose::new(v[i], v[i + 1], v[i + 2]));
    let target = TrajectorySample {
        pose: Pose::new(v[18], v[19], v[20]),
        velocity: WorldVelocity::new(v[21], v[22], v[23]),
    };
    let t = v[24];
    let estimated = data.first().is_some_and(|b| b & 1 == 1);
    let twist = if estimated {
        ParentTwist::Estimated {
            previous: Some(&previous),
            period_secs: 0.117,
        }
    } else {
        ParentTwist::Commanded
    };
    let still = Saturated {
        twist: Twist::default(),
        wheels: [0.0; 4],
        scale: 1.0,
        acted: false,
    };
    let (mut commands, mut states) = ([still; 3], [EdgeState::default(); 2]);
    let leader = Leader::new(LeaderGains::paper());
    let input = SampleInput {
        leader: &leader,
        drive: &drive,
        t,
        target: &target,
        measured: &measured,
        parent_twist: twist,
    };
    let output = SampleOutput {
        commands: &mut commands,
        states: &mut states,
    };
    if tree.step(&input, output).is_ok() {
        // The inputs read: the poses, the target, t, and with estimated twists the previous
        // poses of the two parents (robots 0 and 1).
        let mut used = [&v[..9], &v[18..25]].concat();
        if estimated {
            used.extend_from_slice(&v[9..15]);
        }
        assert!(finite(&used), "accepted {used:?}");
        for u in &commands {
            check_saturated(u, None, AX12W_NO_LOAD_SPEED);
        }
        for e in &states {
            assert!(finite(
                &[
                    e.relative.to_array(),
                    e.error.to_array(),
                    e.reference.eta.to_array(),
                    e.reference.eta_rate.to_array()
                ]
                .concat()
            ));
        }
    }
}
