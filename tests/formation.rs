//! The paper's claims for N robots (docs/formations.md), checked on the simulator with numbers and named
//! tolerances: every edge of a tree obeys eq. (9), the whole tree moves as one rigid body
//! (Theorem 2 on every edge) or marches (Corollary 4 on every edge), and the two-robot pair
//! through the N-robot code is today's experiments bit for bit.

use leader_follower::core::{FormationKind, rigid_body_offset};
use leader_follower::sim::{Run, Scenario, Summary, simulate, write_csv};

/// Eq. (9) in continuous time: |e(t) − e(0) exp(−k t)| below this at `T = 1 ms` (m or rad).
const EXPONENTIAL_TOL: f64 = 1e-4;
/// Steady-state residuals after 180 s, noise off (mm).
const STEADY_STATE_TOL_MM: f64 = 0.1;

fn run(name: &str, duration: f64, period: Option<f64>) -> Run {
    let s = Scenario::builtin(name)
        .expect("built-in")
        .expect("valid")
        .with(|f| {
            f.noise.enabled = false;
            f.duration_secs = duration;
            if let Some(p) = period {
                f.period_secs = p;
            }
            Ok(())
        })
        .expect("valid overrides");
    let r = simulate(&s, 0);
    assert!(r.stop.is_none(), "{name} stopped: {:?}", r.stop);
    r
}

#[test]
fn every_edge_decays_exponentially_in_continuous_time() {
    for name in ["wedge5", "chain10"] {
        let r = run(name, 20.0, Some(0.001));
        let m = r.robots() - 1;
        let e0: Vec<[f64; 3]> = r
            .sample(0)
            .unwrap()
            .edges
            .iter()
            .map(|e| e.error.to_array())
            .collect();
        let mut worst = 0.0_f64;
        for f in r.samples() {
            for ((edge, e0), def) in f.edges.iter().zip(&e0).zip(&r.scenario.edges) {
                let g = def.follower().gains();
                let k = [g.k_distance(), g.k_alpha(), g.k_theta()];
                for i in 0..3 {
                    let expected = e0[i] * (-k[i] * f.t).exp();
                    worst = worst.max((edge.error.to_array()[i] - expected).abs());
                }
            }
        }
        eprintln!("{name}: {m} edges, worst |e - e0 exp(-kt)| over 20 s = {worst:e}");
        assert!(
            worst < EXPONENTIAL_TOL,
            "{name}: an edge departs by {worst:e}"
        );
        // The start is really away from the formation, so the check has something to decay.
        assert!(e0.iter().any(|e| e[2].abs() > 0.1), "{name}: {e0:?}");
    }
}

#[test]
fn a_rigid_tree_moves_as_one_rigid_body() {
    for name in ["wedge5", "lattice3x3"] {
        let r = run(name, 180.0, None);
        let s = Summary::of(&r);
        let (spread, robot) = s.formation_spread_mm.expect("every edge is rigid");
        eprintln!(
            "{name}: every robot in the leader's frame over the last lap: worst spread {spread:.5} mm ({})",
            r.scenario.names[robot]
        );
        assert!(spread < STEADY_STATE_TOL_MM, "{name}: spread {spread} mm");
        // And each robot sits at the sum of the offsets on its path to the leader.
        let last = r.sample(r.len() - 1).unwrap();
        let leader = last.truth[0];
        for robot in 1..r.robots() {
            let (mut want, mut at) = ([0.0, 0.0], robot);
            while let Some(p) = r.scenario.parent(at) {
                let FormationKind::RigidBody { distance, angle } =
                    *r.scenario.edges[at - 1].formation().kind()
                else {
                    panic!("{name}: not rigid");
                };
                let [ox, oy] = rigid_body_offset(distance, angle);
                want = [want[0] + ox, want[1] + oy];
                at = p;
            }
            let p = last.truth[robot];
            let (dx, dy) = (p.x - leader.x, p.y - leader.y);
            let (sn, c) = leader.theta.sin_cos();
            let got = [c * dx + sn * dy, -sn * dx + c * dy];
            let off_mm = (got[0] - want[0]).hypot(got[1] - want[1]) * 1e3;
            assert!(
                off_mm < 1.0,
                "{name}: robot {robot} is {off_mm} mm off its place"
            );
        }
    }
}

#[test]
fn a_marching_chain_trails_its_parents() {
    let r = run("chain10", 180.0, None);
    let last = r.sample(r.len() - 1).unwrap();
    let mut worst = 0.0_f64;
    for (robot, p) in last.truth.iter().enumerate().skip(1) {
        let parent = last.truth[r.scenario.parent(robot).unwrap()];
        let FormationKind::Marching { distance } = *r.scenario.edges[robot - 1].formation().kind()
        else {
            panic!("not marching");
        };
        worst = worst.max((p.x - (parent.x - distance)).hypot(p.y - parent.y) * 1e3);
    }
    eprintln!("chain10: worst distance from (x_p - d, y_p) after 180 s = {worst:.5} mm");
    assert!(worst < STEADY_STATE_TOL_MM, "chain10: {worst} mm");
    let s = Summary::of(&r);
    assert!(
        s.edges
            .iter()
            .all(|e| e.marching_residual_mm.unwrap() < STEADY_STATE_TOL_MM)
    );
}

fn csv_of(name: &str, source: Option<&str>) -> String {
    let s = match source {
        Some(text) => Scenario::from_toml(text, name).unwrap(),
        None => Scenario::builtin(name).unwrap().unwrap(),
    };
    let mut out = Vec::new();
    write_csv(&mut out, &simulate(&s, 0).pair_samples()).unwrap();
    String::from_utf8(out).unwrap()
}

#[test]
fn the_pair_is_the_n_equals_2_formation_bit_for_bit() {
    // The CSVs of the two-robot simulator before formations existed, noise on, seed 0, 60 s
    // (tests/golden/README.md): the N-robot code reproduces them byte for byte.
    assert_eq!(
        csv_of("experiment1", None),
        include_str!("golden/experiment1_seed0_60s.csv")
    );
    assert_eq!(
        csv_of("experiment2", None),
        include_str!("golden/experiment2_seed0_60s.csv")
    );
    // The same pair written in the N-robot form runs the same numbers.
    let two = include_str!("../scenarios/experiment1.toml");
    let n_form = two
        .replace(
            "[follower]\ninitial_pose = [0.349, -0.297, -0.7115]\ngains = { k_d = 0.4, k_alpha = 0.07, k_theta = 0.07 }\n\n[formation]\nmode = \"rigid_body\"\ndistance = 0.35\nangle = 0.0\n",
            "",
        )
        + "\n[[followers]]\nname = \"follower\"\nfollows = \"leader\"\ninitial_pose = [0.349, -0.297, -0.7115]\ngains = { k_d = 0.4, k_alpha = 0.07, k_theta = 0.07 }\nformation = { mode = \"rigid_body\", distance = 0.35, angle = 0.0 }\n";
    assert!(
        !n_form.contains("[follower]"),
        "the two-robot tables were not removed"
    );
    assert_eq!(
        csv_of("experiment1-as-followers.toml", Some(&n_form)),
        include_str!("golden/experiment1_seed0_60s.csv")
    );
}
