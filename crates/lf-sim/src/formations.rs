//! Formations built in code rather than written by hand: a general tree from a list of
//! edges, and the chain, wedge and lattice shapes on top of it. Every follower starts at its
//! place in the formation (the sum of the edge offsets from the leader's starting pose) plus
//! a fixed, deterministic error pattern, so the law has something to correct.

use crate::scenario::{
    FollowerEntry, FormationFile, GainsFile, LEADER_NAME, LeaderFile, NoiseFile, ParentTwistFile,
    RobotFile, ScenarioFile, TrajectoryFile,
};
use lf_control::ScenarioError;
use lf_core::{Pose, Trajectory, rigid_body_offset};
use std::collections::HashMap;
use std::f64::consts::FRAC_PI_2;

/// One follower of a formation built in code.
#[derive(Debug, Clone, PartialEq)]
pub struct EdgeSpec {
    /// Its name (unique, not `leader`).
    pub name: String,
    /// Its parent's name (`leader` for robot 0).
    pub follows: String,
    /// The reference it holds to its parent.
    pub formation: FormationFile,
    /// Its gains.
    pub gains: GainsFile,
}

/// How far from its place each follower starts: up to `[metres, radians]`, in a fixed
/// pattern (a sine of the robot's index), the same on every call.
pub const DEFAULT_START_ERROR: [f64; 2] = [0.03, 0.1];

/// Where an edge's reference puts a robot, given its parent's pose: Theorem 2 at
/// `R(θ_p) [−d̄ cos ᾱ, d̄ sin ᾱ]` with the parent's heading, Corollary 4 at
/// `(x_p − d̄, y_p)`, a time-varying one at its mean distance and angle.
fn place(parent: &Pose<f64>, f: &FormationFile) -> Pose<f64> {
    let (distance, angle, heading) = match f {
        FormationFile::Marching { distance } => {
            return Pose::new(parent.x - distance, parent.y, parent.theta);
        }
        FormationFile::RigidBody { distance, angle } => (*distance, *angle, 0.0),
        FormationFile::TimeVarying {
            distance,
            angle,
            heading_offset,
        } => (distance.mean, angle.mean, heading_offset.mean),
    };
    let [ox, oy] = rigid_body_offset(distance, angle);
    let (s, c) = parent.theta.sin_cos();
    Pose::new(
        parent.x + c * ox - s * oy,
        parent.y + s * ox + c * oy,
        parent.theta + heading,
    )
}

/// A formation of the leader (starting at `leader.initial_pose`, or where its trajectory
/// starts if that is `None`) and `edges`, as a scenario file of the N-robot form. Parents may
/// come after their children in `edges`; an edge whose parent never appears is kept at the
/// leader's pose so that [`ScenarioFile::validate`] names the problem with the field.
pub fn from_edges(
    name: &str,
    trajectory: TrajectoryFile,
    leader_pose: Option<[f64; 3]>,
    edges: &[EdgeSpec],
    start_error: [f64; 2],
) -> Result<ScenarioFile, ScenarioError> {
    let start = match leader_pose {
        Some(p) => p,
        None => trajectory.path()?.sample(0.0).pose.to_array(),
    };
    let mut placed: HashMap<&str, Pose<f64>> =
        HashMap::from([(LEADER_NAME, Pose::new(start[0], start[1], start[2]))]);
    let mut poses: Vec<Option<Pose<f64>>> = vec![None; edges.len()];
    // Parents first: sweep until nothing more can be placed (a tree of depth D takes D sweeps
    // in the worst order; `validate` reports what is left, such as a cycle).
    loop {
        let mut progress = false;
        for (slot, e) in poses.iter_mut().zip(edges) {
            if slot.is_none()
                && let Some(parent) = placed.get(e.follows.as_str()).copied()
            {
                let p = place(&parent, &e.formation);
                *slot = Some(p);
                placed.insert(e.name.as_str(), p);
                progress = true;
            }
        }
        if !progress {
            break;
        }
    }
    let leader_start = Pose::new(start[0], start[1], start[2]);
    let followers = edges
        .iter()
        .zip(&poses)
        .enumerate()
        .map(|(k, (e, p))| {
            let p = p.unwrap_or(leader_start);
            let wobble = |phase: f64| ((k + 1) as f64 * 1.7 + phase).sin();
            FollowerEntry {
                name: e.name.clone(),
                follows: e.follows.clone(),
                initial_pose: [
                    p.x + start_error[0] * wobble(0.0),
                    p.y + start_error[0] * wobble(1.0),
                    p.theta + start_error[1] * wobble(2.0),
                ],
                gains: e.gains,
                formation: e.formation.clone(),
                min_distance: lf_core::Follower::<f64>::default_min_distance(),
            }
        })
        .collect();
    Ok(ScenarioFile {
        name: name.to_string(),
        description: format!("{} robots built in code", edges.len() + 1),
        period_secs: 0.117,
        duration_secs: 60.0,
        parent_twist: ParentTwistFile::Commanded,
        leader: LeaderFile {
            initial_pose: start,
            gains: [0.1, 0.1, 0.02],
            trajectory,
        },
        follower: None,
        formation: None,
        noise: NoiseFile::default(),
        robot: RobotFile::default(),
        followers,
        mocap: None,
        safety: None,
    })
}

/// The paper's experiment 1 gains, `k_d = 0.4`, `k_α = k_θ = 0.07`.
pub const RIGID_GAINS: GainsFile = GainsFile {
    k_d: 0.4,
    k_alpha: 0.07,
    k_theta: 0.07,
};

/// The paper's experiment 2 gains, `k_d = 0.25`, `k_α = k_θ = 0.07`.
pub const MARCHING_GAINS: GainsFile = GainsFile {
    k_d: 0.25,
    k_alpha: 0.07,
    k_theta: 0.07,
};

/// `n` robots in a line, each following the one before it at `spacing` m: `marching`
/// (Corollary 4, trailing along world −x) or, if false, a rigid body (Theorem 2, `ᾱ = 0`:
/// behind along each parent's body x axis).
pub fn chain(n: usize, spacing: f64, marching: bool, gains: GainsFile) -> Vec<EdgeSpec> {
    (1..n)
        .map(|i| EdgeSpec {
            name: format!("m{i}"),
            follows: if i == 1 {
                LEADER_NAME.into()
            } else {
                format!("m{}", i - 1)
            },
            formation: if marching {
                FormationFile::Marching { distance: spacing }
            } else {
                FormationFile::RigidBody {
                    distance: spacing,
                    angle: 0.0,
                }
            },
            gains,
        })
        .collect()
}

/// A V of `n` robots: two wings, `left1`, `right1`, `left2`, … , each robot following the one
/// before it on its wing (the first the leader) with Theorem 2 at `spacing` m and
/// `ᾱ = +angle` on the left, `−angle` on the right.
pub fn wedge(n: usize, spacing: f64, angle: f64, gains: GainsFile) -> Vec<EdgeSpec> {
    (1..n)
        .map(|i| {
            let (side, sign, depth) = if i % 2 == 1 {
                ("left", 1.0, i.div_ceil(2))
            } else {
                ("right", -1.0, i / 2)
            };
            EdgeSpec {
                name: format!("{side}{depth}"),
                follows: if depth == 1 {
                    LEADER_NAME.into()
                } else {
                    format!("{side}{}", depth - 1)
                },
                formation: FormationFile::RigidBody {
                    distance: spacing,
                    angle: sign * angle,
                },
                gains,
            }
        })
        .collect()
}

/// A `rows × cols` rigid lattice at `spacing` m, Theorem 2 on every edge: the leader is the
/// corner `(0, 0)`; down the first column each robot follows the one before it at
/// `ᾱ = −π/2` (`spacing` to its right), along each row at `ᾱ = 0` (`spacing` behind).
pub fn lattice_edges(rows: usize, cols: usize, spacing: f64, gains: GainsFile) -> Vec<EdgeSpec> {
    let name = |r: usize, c: usize| {
        if (r, c) == (0, 0) {
            LEADER_NAME.to_string()
        } else {
            format!("r{r}c{c}")
        }
    };
    let mut edges = Vec::with_capacity(rows * cols);
    for r in 0..rows {
        for c in 0..cols {
            if (r, c) == (0, 0) {
                continue;
            }
            let (follows, angle) = if c > 0 {
                (name(r, c - 1), 0.0)
            } else {
                (name(r - 1, 0), -FRAC_PI_2)
            };
            edges.push(EdgeSpec {
                name: name(r, c),
                follows,
                formation: FormationFile::RigidBody {
                    distance: spacing,
                    angle,
                },
                gains,
            });
        }
    }
    edges
}

/// The scaling benchmark's formation: [`lattice_edges`] with `k_d = 0.5`, `k_α = k_θ = 0.15`,
/// the leader driving a straight line at 0.1 m/s (along its own y axis, the paper's heading
/// offset) from the origin, so that the lattice translates as one rigid body and no wheel
/// comes near the AX-12W limit, however many robots.
pub fn lattice(rows: usize, cols: usize, spacing: f64) -> Result<ScenarioFile, ScenarioError> {
    let gains = GainsFile {
        k_d: 0.5,
        k_alpha: 0.15,
        k_theta: 0.15,
    };
    let line = TrajectoryFile::Line {
        start: [0.0, 0.0],
        velocity: [0.0, 0.1],
        heading_offset: -FRAC_PI_2,
    };
    from_edges(
        &format!("lattice{rows}x{cols}"),
        line,
        Some([0.0, 0.0, 0.0]),
        &lattice_edges(rows, cols, spacing, gains),
        DEFAULT_START_ERROR,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lattice_validates_and_holds_together() {
        let s = lattice(4, 5, 0.4).unwrap().validate().unwrap();
        assert_eq!(s.robots(), 20);
        let run = crate::simulate(&s, 1);
        assert!(run.stop.is_none(), "{:?}", run.stop);
        let summary = crate::Summary::of(&run);
        let (spread, _) = summary.formation_spread_mm.unwrap();
        // Noise on (5 mm grid): the lattice still holds within a couple of centimetres.
        assert!(spread < 30.0, "{spread} mm");
        assert!(summary.saturated.iter().all(|c| *c == 0));
    }

    #[test]
    fn robots_start_at_their_places_plus_the_error_pattern() {
        let edges = wedge(5, 0.4, 0.6, RIGID_GAINS);
        let names: Vec<&str> = edges.iter().map(|e| e.name.as_str()).collect();
        assert_eq!(names, ["left1", "right1", "left2", "right2"]);
        assert_eq!(edges[2].follows, "left1");
        let f = from_edges("w", TrajectoryFile::default(), None, &edges, [0.0, 0.0]).unwrap();
        // The paper's circle starts at (0, 0.7) heading −π/2; left1 sits at
        // R(−π/2) [−0.4 cos 0.6, 0.4 sin 0.6] from it.
        let [x, y, t] = f.leader.initial_pose;
        assert!(
            (x - 0.0).abs() < 1e-12 && (y - 0.7).abs() < 1e-12 && (t + FRAC_PI_2).abs() < 1e-12
        );
        let [ox, oy] = rigid_body_offset(0.4, 0.6);
        let p = f.followers[0].initial_pose;
        assert!(
            (p[0] - oy).abs() < 1e-12 && (p[1] - (0.7 - ox)).abs() < 1e-12,
            "{p:?}"
        );
        // Exactly in place, the run (noise off) starts with zero error on every edge.
        let mut quiet = f.clone();
        quiet.noise.enabled = false;
        let run = crate::simulate(&quiet.validate().unwrap(), 0);
        let first = run.sample(0).unwrap();
        assert!(first.edges.iter().all(|e| e.error.distance.abs() < 1e-12));
        // Marching: straight behind along world −x.
        let c = from_edges(
            "c",
            TrajectoryFile::default(),
            None,
            &chain(3, 0.3, true, MARCHING_GAINS),
            [0.0, 0.0],
        )
        .unwrap();
        assert!((c.followers[1].initial_pose[0] + 0.6).abs() < 1e-12);
    }
}
