//! The follower law's baselines, shared by `benches/control_step.rs` and
//! `examples/control_cost.rs`: what the closed-form design is measured against.
#![allow(dead_code)]

use leader_follower::core::{Geometry, Pose, Reference, Twist, wrap_angle};
use nalgebra::{Matrix3, Vector3};

/// Experiment 1's initial state with the leader's first command (from the simulator), the
/// leader's x nudged by `nudge` m so that a loop cannot hoist the law out.
pub fn inputs(nudge: f64) -> (Pose<f64>, Pose<f64>, Twist<f64>, Reference<f64>) {
    let leader = Pose::new(0.460 + nudge, -0.027, -0.3909);
    let follower = Pose::new(0.349, -0.297, -0.7115);
    let u_l = Twist::new(0.1328, 0.1337, -0.3377);
    (
        leader,
        follower,
        u_l,
        Reference::rigid_body(0.35, 0.0, leader.theta, u_l.omega),
    )
}

/// Baseline 1: eq. (2), (5)-(7) transcribed directly: `α` from `atan2`, `γ` from it, each
/// sine and cosine on its own, `A` and `B` built as matrices, `B` inverted in general.
pub fn direct_transcription(
    leader: &Pose<f64>,
    follower: &Pose<f64>,
    u_l: &Twist<f64>,
    r: &Reference<f64>,
    k: [f64; 3],
) -> Option<Twist<f64>> {
    let (dx, dy) = (leader.x - follower.x, leader.y - follower.y);
    let d = (dx * dx + dy * dy).sqrt();
    let alpha = follower.theta - dy.atan2(dx);
    let gamma = leader.theta - follower.theta + alpha;
    #[rustfmt::skip]
    let a = Matrix3::new(
        gamma.cos(),      -gamma.sin(),     0.0,
        -gamma.sin() / d, -gamma.cos() / d, 0.0,
        0.0,              0.0,              0.0,
    );
    #[rustfmt::skip]
    let b = Matrix3::new(
        alpha.cos(),      -alpha.sin(),     0.0,
        -alpha.sin() / d, -alpha.cos() / d, -1.0,
        0.0,              0.0,              -1.0,
    );
    let e = [
        d - r.eta.distance,
        wrap_angle(alpha - r.eta.alpha),
        wrap_angle(follower.theta - r.eta.theta_f),
    ];
    let p = Vector3::new(
        r.eta_rate.distance - k[0] * e[0],
        r.eta_rate.alpha - k[1] * e[1],
        r.eta_rate.theta_f - k[2] * e[2],
    );
    let u = b.try_inverse()? * (a * u_l.to_vector() - p);
    Some(Twist::from_vector(&u))
}

/// Baseline 2: the shared trigonometry of [`Geometry`] but `B` inverted in general; isolates
/// what the closed-form `B⁻¹` alone buys.
pub fn shared_trig_general_inverse(
    leader: &Pose<f64>,
    follower: &Pose<f64>,
    u_l: &Twist<f64>,
    r: &Reference<f64>,
    k: [f64; 3],
) -> Option<Twist<f64>> {
    let g = Geometry::new(leader, follower, 0.05).ok()?;
    let eta = g.relative;
    let p = Vector3::new(
        r.eta_rate.distance - k[0] * (eta.distance - r.eta.distance),
        r.eta_rate.alpha - k[1] * wrap_angle(eta.alpha - r.eta.alpha),
        r.eta_rate.theta_f - k[2] * wrap_angle(eta.theta_f - r.eta.theta_f),
    );
    let u = g.b().try_inverse()? * (g.a() * u_l.to_vector() - p);
    Some(Twist::from_vector(&u))
}
