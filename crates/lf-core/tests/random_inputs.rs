//! Ten million random inputs to the follower law and a million to the closed-loop sample,
//! half of them raw bit patterns (NaN, ±inf, subnormals, 1e308 …), half plausible values:
//! the laws never panic, refuse every non-finite input, and whatever they accept gives
//! finite outputs, twists within the wheel limit, in the direction asked.
use lf_core::{
    AX12W_NO_LOAD_SPEED, Drive, Edge, EdgeState, Follower, Formation, FormationTree, Gains, Leader,
    LeaderGains, Mecanum, ParentTwist, Pose, Reference, Relative, SampleInput, SampleOutput,
    Saturated, TrajectorySample, Twist, WorldVelocity,
};

/// SplitMix64: a fixed, reproducible stream (the case count is what matters, not the RNG).
struct Stream(u64);

impl Stream {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A raw bit pattern one time in `raw_in`, else a value in ±`scale`.
    fn value(&mut self, raw_in: u64, scale: f64) -> f64 {
        let bits = self.next();
        if bits.is_multiple_of(raw_in) {
            f64::from_bits(self.next())
        } else {
            (self.next() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 * scale - scale
        }
    }

    fn triple(&mut self, raw_in: u64, scale: f64) -> [f64; 3] {
        [
            self.value(raw_in, scale),
            self.value(raw_in, scale),
            self.value(raw_in, scale),
        ]
    }
}

use lf_testkit::invariants::{check_saturated, finite};

#[test]
fn ten_million_follower_law_inputs() {
    let gains = Gains::paper();
    let follower = Follower::new(gains, 0.05).unwrap();
    let mut rng = Stream(1);
    let (mut accepted, mut refused_finite) = (0_u64, 0_u64);
    for _ in 0..10_000_000 {
        // A raw pattern in about one component in 8: most cases have one or none.
        let l = rng.triple(48, 2.0);
        let f = rng.triple(48, 2.0);
        let u = rng.triple(48, 1.0);
        let eta = rng.triple(48, 1.0);
        let rate = rng.triple(48, 1.0);
        let all: Vec<f64> = [l, f, u, eta, rate].concat();
        let result = follower.step(
            &Pose::new(l[0], l[1], l[2]),
            &Pose::new(f[0], f[1], f[2]),
            &Twist::new(u[0], u[1], u[2]),
            &Reference::new(
                Relative::new(eta[0], eta[1], eta[2]),
                Relative::new(rate[0], rate[1], rate[2]),
            ),
        );
        match result {
            Ok(s) => {
                assert!(finite(&all), "accepted a non-finite input {all:?}");
                let out = [
                    s.twist.to_array(),
                    s.relative.to_array(),
                    s.error.to_array(),
                ]
                .concat();
                assert!(finite(&out), "finite input {all:?} gave {out:?}");
                accepted += 1;
            }
            Err(_) => refused_finite += u64::from(finite(&all)),
        }
    }
    eprintln!(
        "follower law: {accepted} of 10,000,000 accepted, {refused_finite} finite inputs refused (too close, or out of range)"
    );
    assert!(
        accepted > 5_000_000,
        "the plausible half must mostly pass: {accepted}"
    );
}

#[test]
fn a_million_closed_loop_samples() {
    let follower = Follower::new(Gains::paper(), 0.05).unwrap();
    let edges = [
        Edge::new(0, follower, Formation::rigid_body(0.35, 0.0).unwrap()),
        Edge::new(1, follower, Formation::marching(0.3).unwrap()),
    ];
    let tree = FormationTree::new(&edges).unwrap();
    let leader = Leader::new(LeaderGains::paper());
    let drive = Drive::new(Mecanum::paper(), Some(AX12W_NO_LOAD_SPEED)).unwrap();
    let mut rng = Stream(2);
    let still = Saturated {
        twist: Twist::default(),
        wheels: [0.0; 4],
        scale: 1.0,
        acted: false,
    };
    let (mut accepted, mut saturated) = (0_u64, 0_u64);
    for k in 0..1_000_000 {
        let p = [
            rng.triple(64, 3.0),
            rng.triple(64, 3.0),
            rng.triple(64, 3.0),
        ];
        let target = TrajectorySample {
            pose: Pose::new(rng.value(64, 1.0), rng.value(64, 1.0), rng.value(64, 4.0)),
            velocity: WorldVelocity::new(
                rng.value(64, 30.0),
                rng.value(64, 30.0),
                rng.value(64, 10.0),
            ),
        };
        let t = rng.value(64, 1e4);
        let measured = p.map(|q| Pose::new(q[0], q[1], q[2]));
        let (mut commands, mut states) = ([still; 3], [EdgeState::default(); 2]);
        let previous = [
            rng.triple(64, 3.0),
            rng.triple(64, 3.0),
            rng.triple(64, 3.0),
        ]
        .map(|q| Pose::new(q[0], q[1], q[2]));
        let twist = if k % 2 == 0 {
            ParentTwist::Commanded
        } else {
            ParentTwist::Estimated {
                previous: Some(&previous),
                period_secs: 0.117,
            }
        };
        let all: Vec<f64> = [
            p.concat(),
            target.pose.to_array().to_vec(),
            target.velocity.to_array().to_vec(),
            vec![t],
            // The estimate reads the previous poses of the parents (robots 0 and 1) only.
            if k % 2 == 0 {
                vec![]
            } else {
                previous[..2].iter().flat_map(|q| q.to_array()).collect()
            },
        ]
        .concat();
        match tree.step(
            &SampleInput {
                leader: &leader,
                drive: &drive,
                t,
                target: &target,
                measured: &measured,
                parent_twist: twist,
            },
            SampleOutput {
                commands: &mut commands,
                states: &mut states,
            },
        ) {
            Ok(()) => {
                assert!(finite(&all), "accepted a non-finite input {all:?}");
                for u in &commands {
                    // The asked twist is not kept; its direction is, up to the scale.
                    let asked = u.twist.scaled(1.0 / u.scale);
                    check_saturated(u, Some(&asked), AX12W_NO_LOAD_SPEED);
                    saturated += u64::from(u.acted);
                }
                for e in &states {
                    assert!(finite(
                        &[
                            e.relative.to_array(),
                            e.error.to_array(),
                            e.reference.eta.to_array()
                        ]
                        .concat()
                    ));
                }
                accepted += 1;
            }
            Err(e) => assert!(e.robot < 3),
        }
    }
    eprintln!(
        "closed loop: {accepted} of 1,000,000 samples accepted, {saturated} commands saturated"
    );
    assert!(accepted > 300_000, "{accepted}");
    assert!(
        saturated > 1_000,
        "the limit must be exercised: {saturated}"
    );
}

#[test]
fn saturation_of_any_finite_twist() {
    let base = Mecanum::<f64>::paper();
    let mut rng = Stream(3);
    let mut acted = 0;
    for _ in 0..1_000_000 {
        let u = rng.triple(16, 50.0);
        let twist = Twist::new(u[0], u[1], u[2]);
        if let Ok(s) = base.saturate(&twist, AX12W_NO_LOAD_SPEED) {
            assert!(finite(&u));
            check_saturated(&s, Some(&twist), AX12W_NO_LOAD_SPEED);
            acted += usize::from(s.acted);
        }
    }
    assert!(acted > 100_000, "{acted}");
}
