//! Property tests of the paper's invariants over random states (`d` in [0.01, 10] m, any
//! angles): `B·B⁻¹ = I`, the law's products against the matrices of eq. (5), eq. (5) against
//! the derivative of eq. (2) along eq. (1), the closed loop `ė = −K e` of eq. (9), the
//! rigid-body identity (11) = (13), Corollary 4's marching, and the wheel kinematics of
//! eq. (14) (the drive's sums against the matrix) with its saturation.

use approx::assert_abs_diff_eq;
use lf_core::{
    Follower, Gains, Geometry, Mecanum, Pose, Reference, Relative, Twist, b_inverse, b_matrix,
    relative, relative_rate, rigid_body_offset, wrap_angle,
};
use nalgebra::Matrix3;
use proptest::prelude::*;

/// `B·B⁻¹ = I` to this absolute tolerance.
const INVERSE_TOL: f64 = 1e-12;
/// `η̇ − η̇* = −K e` to this absolute tolerance (rad/s, m/s).
const CLOSED_LOOP_TOL: f64 = 1e-9;
/// The law's `A u` and `B⁻¹ v` against the matrices', relative to the size of their terms:
/// a few roundings of each.
const PRODUCT_TOL: f64 = 1e-15;
/// Velocity identities at `e = 0`, m/s and rad/s.
const VELOCITY_TOL: f64 = 1e-12;

fn angle() -> impl Strategy<Value = f64> {
    -10.0..10.0_f64
}

fn distance() -> impl Strategy<Value = f64> {
    0.01..10.0_f64
}

fn twist() -> impl Strategy<Value = Twist<f64>> {
    (-1.0..1.0_f64, -1.0..1.0_f64, -2.0..2.0_f64).prop_map(|(a, b, c)| Twist::new(a, b, c))
}

/// A leader pose and a follower placed at distance `d` and bearing `phi` from it.
fn pair() -> impl Strategy<Value = (Pose<f64>, Pose<f64>)> {
    (
        -5.0..5.0_f64,
        -5.0..5.0_f64,
        angle(),
        distance(),
        angle(),
        angle(),
    )
        .prop_map(|(x, y, th_l, d, phi, th_f)| {
            let leader = Pose::new(x, y, th_l);
            let follower = Pose::new(x - d * phi.cos(), y - d * phi.sin(), th_f);
            (leader, follower)
        })
}

proptest! {
    #[test]
    fn b_times_its_closed_form_inverse_is_identity(alpha in angle(), d in distance()) {
        let (s, c) = alpha.sin_cos();
        let product = b_matrix(c, s, d) * b_inverse(c, s, d);
        assert_abs_diff_eq!(product, Matrix3::identity(), epsilon = INVERSE_TOL);
        let product = b_inverse(c, s, d) * b_matrix(c, s, d);
        assert_abs_diff_eq!(product, Matrix3::identity(), epsilon = INVERSE_TOL);
    }

    #[test]
    fn the_laws_products_are_the_matrices_of_eq_5((leader, follower) in pair(), u in twist(), v in twist()) {
        // `A u` and `B⁻¹ v` as the law computes them (no matrix, one reciprocal of d) against
        // the matrices of eq. (5) and the closed-form inverse, relative to the terms' size.
        let g = Geometry::new(&leader, &follower, 0.0).unwrap();
        let d = g.relative.distance;
        let want = g.a() * u.to_vector();
        let got = g.a_times(&u).to_vector();
        let scale = (u.vx.abs() + u.vy.abs()) * (1.0 + 1.0 / d);
        assert_abs_diff_eq!(got, want, epsilon = PRODUCT_TOL * scale);
        let v = Relative::new(v.vx, v.vy, v.omega);
        let want = g.b_inverse() * v.to_vector();
        let got = g.b_inverse_times(&v).to_vector();
        let scale = (v.distance.abs() + v.alpha.abs() + v.theta_f.abs()) * (1.0 + d);
        assert_abs_diff_eq!(got, want, epsilon = PRODUCT_TOL * scale);
    }

    #[test]
    fn relative_model_is_the_derivative_of_relative_coordinates((leader, follower) in pair(), u_l in twist(), u_f in twist()) {
        // Central difference of eq. (2) along the exact flow of eq. (1); the step scales with
        // d so that the truncation error (∝ (h/d)²) and the round-off (∝ 1/h) stay small.
        let g = Geometry::new(&leader, &follower, 0.0).unwrap();
        let d = g.relative.distance;
        let h = 1e-5 * d;
        let plus = relative(&leader.advance(&u_l, h), &follower.advance(&u_f, h)).unwrap();
        let minus = relative(&leader.advance(&u_l, -h), &follower.advance(&u_f, -h)).unwrap();
        let numeric = Relative::new(
            (plus.distance - minus.distance) / (2.0 * h),
            wrap_angle(plus.alpha - minus.alpha) / (2.0 * h),
            (plus.theta_f - minus.theta_f) / (2.0 * h),
        );
        let model = relative_rate(&g, &u_l, &u_f);
        let tol = 1e-7 * (1.0 + 1.0 / d);
        assert_abs_diff_eq!(model.to_vector(), numeric.to_vector(), epsilon = tol);
    }

    #[test]
    fn follower_law_gives_the_linear_closed_loop(
        (leader, follower) in pair(),
        u_l in twist(),
        k in (0.01..5.0_f64, 0.01..5.0_f64, 0.01..5.0_f64),
        eta_star in (0.05..5.0_f64, angle(), angle()),
        eta_star_rate in (-1.0..1.0_f64, -1.0..1.0_f64, -1.0..1.0_f64),
    ) {
        let gains = Gains::new(k.0, k.1, k.2).unwrap();
        let law = Follower::new(gains, 0.005).unwrap();
        let reference = Reference::new(
            Relative::new(eta_star.0, eta_star.1, eta_star.2),
            Relative::new(eta_star_rate.0, eta_star_rate.1, eta_star_rate.2),
        );
        let step = law.step(&leader, &follower, &u_l, &reference).unwrap();
        let g = Geometry::new(&leader, &follower, 0.0).unwrap();
        let eta_dot = relative_rate(&g, &u_l, &step.twist);
        let e = step.error;
        assert_abs_diff_eq!(eta_dot.distance - reference.eta_rate.distance, -k.0 * e.distance, epsilon = CLOSED_LOOP_TOL);
        assert_abs_diff_eq!(eta_dot.alpha - reference.eta_rate.alpha, -k.1 * e.alpha, epsilon = CLOSED_LOOP_TOL);
        assert_abs_diff_eq!(eta_dot.theta_f - reference.eta_rate.theta_f, -k.2 * e.theta_f, epsilon = CLOSED_LOOP_TOL);
        // The errors the law used are wrapped.
        prop_assert!(e.alpha.abs() <= core::f64::consts::PI && e.theta_f.abs() <= core::f64::consts::PI);
    }

    #[test]
    fn theorem_2_steady_state_moves_as_a_rigid_body(
        x in -5.0..5.0_f64, y in -5.0..5.0_f64, th in angle(), d_bar in distance(), a_bar in angle(), u_l in twist(),
    ) {
        // Follower placed where Theorem 2 puts it: p_F = p_L + R(θ_L)[−d̄ cos ᾱ, d̄ sin ᾱ], θ_F = θ_L.
        let leader = Pose::new(x, y, th);
        let [ox, oy] = rigid_body_offset(d_bar, a_bar);
        let (s, c) = th.sin_cos();
        let r = [c * ox - s * oy, s * ox + c * oy];
        let follower = Pose::new(x + r[0], y + r[1], th);
        let law = Follower::new(Gains::paper(), 0.005).unwrap();
        let reference = Reference::rigid_body(d_bar, a_bar, th, u_l.omega);
        let step = law.step(&leader, &follower, &u_l, &reference).unwrap();
        assert_abs_diff_eq!(step.error.to_vector(), nalgebra::Vector3::zeros(), epsilon = 1e-9);
        // Eq. (12): v_F = v_L + ω × r_{F/L}, and ω_F = ω_L (11c).
        let v_l = u_l.to_world(th);
        let v_f = step.twist.to_world(th);
        assert_abs_diff_eq!(v_f.vx, v_l.vx - u_l.omega * r[1], epsilon = VELOCITY_TOL * (1.0 + d_bar));
        assert_abs_diff_eq!(v_f.vy, v_l.vy + u_l.omega * r[0], epsilon = VELOCITY_TOL * (1.0 + d_bar));
        assert_abs_diff_eq!(v_f.omega, u_l.omega, epsilon = VELOCITY_TOL);
        // Eq. (11a)-(11b) as printed: ẋ_F = ẋ_L + d̄ ω_L sin(θ_L − ᾱ), ẏ_F = ẏ_L − d̄ ω_L cos(θ_L − ᾱ).
        assert_abs_diff_eq!(v_f.vx, v_l.vx + d_bar * u_l.omega * (th - a_bar).sin(), epsilon = VELOCITY_TOL * (1.0 + d_bar));
        assert_abs_diff_eq!(v_f.vy, v_l.vy - d_bar * u_l.omega * (th - a_bar).cos(), epsilon = VELOCITY_TOL * (1.0 + d_bar));
    }

    #[test]
    fn corollary_4_steady_state_copies_the_leader(
        x in -5.0..5.0_f64, y in -5.0..5.0_f64, th in angle(), d_bar in distance(), u_l in twist(),
    ) {
        // Follower at (x_L − d̄, y_L) with θ_F = θ_L: then α = θ_L, so e = 0.
        let leader = Pose::new(x, y, th);
        let follower = Pose::new(x - d_bar, y, th);
        let law = Follower::new(Gains::new(0.25, 0.07, 0.07).unwrap(), 0.005).unwrap();
        let reference = Reference::marching(d_bar, th, u_l.omega);
        let step = law.step(&leader, &follower, &u_l, &reference).unwrap();
        assert_abs_diff_eq!(step.error.to_vector(), nalgebra::Vector3::zeros(), epsilon = 1e-9);
        let v_l = u_l.to_world(th);
        let v_f = step.twist.to_world(th);
        assert_abs_diff_eq!(v_f.to_vector(), v_l.to_vector(), epsilon = VELOCITY_TOL * (1.0 + d_bar));
    }

    #[test]
    fn wheel_speeds_are_eq_14_and_round_trip(u in twist(), big_l in 0.01..1.0_f64, small_l in 0.01..1.0_f64, r in 0.005..0.2_f64) {
        let m = Mecanum::new(big_l, small_l, r).unwrap();
        let wheels = m.wheel_speeds(&u);
        let back = m.twist(&wheels);
        assert_abs_diff_eq!(back.to_vector(), u.to_vector(), epsilon = 1e-12);
        // The sums the drive computes are eq. (14)'s matrix, (1/r) M u.
        let by_matrix = m.matrix() * u.to_vector() / r;
        let size = (u.vx.abs() + u.vy.abs() + (big_l + small_l) * u.omega.abs()) / r;
        for (got, want) in wheels.iter().zip(by_matrix.iter()) {
            assert_abs_diff_eq!(*got, *want, epsilon = PRODUCT_TOL * size);
        }
    }

    #[test]
    fn saturation_respects_the_limit_and_keeps_direction(
        u in (-5.0..5.0_f64, -5.0..5.0_f64, -20.0..20.0_f64), limit in 1.0..100.0_f64,
    ) {
        let u = Twist::new(u.0, u.1, u.2);
        let m = Mecanum::paper();
        let s = m.saturate(&u, limit).unwrap();
        let peak = s.wheels.iter().fold(0.0_f64, |a, w| a.max(w.abs()));
        prop_assert!(peak <= limit * (1.0 + 1e-12));
        prop_assert!(s.scale > 0.0 && s.scale <= 1.0);
        prop_assert_eq!(s.acted, s.scale < 1.0);
        // Same direction: the scaled twist is a positive multiple of the original.
        assert_abs_diff_eq!(s.twist.to_vector(), u.to_vector() * s.scale, epsilon = 1e-12);
        if !s.acted {
            prop_assert!(m.wheel_speeds(&u).iter().all(|w| w.abs() <= limit));
        }
    }
}

#[test]
fn f32_follower_agrees_with_f64() {
    // The microcontroller build runs f32; on experiment 1's initial state it agrees with f64
    // to single precision (1e-5 m/s, rad/s).
    let l64 = Pose::new(0.460, -0.027, -0.3909);
    let f64p = Pose::new(0.349, -0.297, -0.7115);
    let u64 = Twist::new(0.2, 0.05, -0.3);
    let law64 = Follower::new(Gains::paper(), 0.05).unwrap();
    let out64 = law64
        .control(
            &l64,
            &f64p,
            &u64,
            &Reference::rigid_body(0.35, 0.0, l64.theta, u64.omega),
        )
        .unwrap();

    let l32 = Pose::new(0.460_f32, -0.027, -0.3909);
    let f32p = Pose::new(0.349_f32, -0.297, -0.7115);
    let u32 = Twist::new(0.2_f32, 0.05, -0.3);
    let law32 = Follower::new(Gains::<f32>::paper(), 0.05).unwrap();
    let out32 = law32
        .control(
            &l32,
            &f32p,
            &u32,
            &Reference::rigid_body(0.35, 0.0, l32.theta, u32.omega),
        )
        .unwrap();
    for (a, b) in out64.to_array().iter().zip(out32.to_array()) {
        assert_abs_diff_eq!(*a, f64::from(b), epsilon = 1e-5);
    }
}

/// `h ≥ 0` stays `≥ 0` in the closed loop of single integrators `ṗ_i = v_i` under the
/// decentralized filter (each robot's `v_i` the filtered velocity toward its goal), integrated
/// with a step of 1 ms (γ T ≤ 0.02: the continuous-time loop to first order) for 4 s, γ from 2 to 20 1/s, for
/// 2 to 6 robots started at least the separation apart on a ring, each with its goal across
/// it: every pair's `h` at every step at least −1e-12 (rounding); and, head on, the filter acts.
mod barrier {
    use lf_core::safety::{Barrier, HalfPlane, filter};
    use proptest::prelude::*;

    fn robots() -> impl Strategy<Value = (Vec<[f64; 2]>, Vec<[f64; 2]>)> {
        (2..=6_usize).prop_flat_map(|n| {
            (
                proptest::collection::vec((-0.1..0.1_f64, -0.1..0.1_f64), n),
                proptest::collection::vec((-0.3..0.3_f64, -0.3..0.3_f64), n),
            )
                .prop_map(move |(jitter, goals)| {
                    // On a ring of radius 0.8 m (neighbours ≥ 0.8 m apart for 6), jittered by
                    // at most 0.14 m: every pair starts ≥ 0.5 m apart, above D = 0.3 m.
                    let starts: Vec<[f64; 2]> = jitter
                        .iter()
                        .enumerate()
                        .map(|(k, (dx, dy))| {
                            let a = k as f64 * std::f64::consts::TAU / n as f64;
                            [0.8 * a.cos() + dx, 0.8 * a.sin() + dy]
                        })
                        .collect();
                    // Goals across the ring, so that every robot heads through the middle.
                    let goals = starts
                        .iter()
                        .zip(goals)
                        .map(|(s, (x, y)): (&[f64; 2], _)| [-s[0] + x, -s[1] + y])
                        .collect();
                    (starts, goals)
                })
        })
    }

    /// The closed loop of `p` toward `goals` for 4 s at 1 ms: the smallest `h` of any pair at
    /// any step, and the robot-steps in which the filter acted.
    fn closed_loop(mut p: Vec<[f64; 2]>, goals: &[[f64; 2]], rate: f64) -> (f64, usize) {
        let b = Barrier::new(0.3, rate, f64::INFINITY).unwrap();
        let dt = 1e-3;
        let n = p.len();
        let mut planes = vec![HalfPlane::default(); n];
        let (mut lowest, mut acted) = (f64::INFINITY, 0_usize);
        for _ in 0..4000 {
            let mut v = vec![[0.0; 2]; n];
            for i in 0..n {
                let nominal = [
                    (goals[i][0] - p[i][0]).clamp(-0.5, 0.5),
                    (goals[i][1] - p[i][1]).clamp(-0.5, 0.5),
                ];
                let others = p
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, q)| *q);
                let k = b.constraints(p[i], others, &mut planes).unwrap();
                let f = filter(nominal, &planes[..k]);
                acted += usize::from(f.active > 0);
                v[i] = f.velocity;
            }
            for (q, w) in p.iter_mut().zip(&v) {
                q[0] += dt * w[0];
                q[1] += dt * w[1];
            }
            for i in 0..n {
                for j in i + 1..n {
                    lowest = lowest.min(b.h(p[i], p[j]));
                }
            }
        }
        (lowest, acted)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        #[test]
        fn h_stays_nonnegative_in_the_continuous_time_loop((p, goals) in robots(), rate in 2.0..20.0_f64) {
            let (lowest, _) = closed_loop(p, &goals, rate);
            prop_assert!(lowest >= -1e-12, "h = {}", lowest);
        }
    }

    /// Not vacuous: two robots head on at the smallest rate are held apart by the filter.
    #[test]
    fn the_loop_above_does_meet_the_barrier() {
        let (lowest, acted) = closed_loop(
            vec![[0.8, 0.0], [-0.8, 0.0]],
            &[[-0.8, 0.0], [0.8, 0.0]],
            2.0,
        );
        assert!(
            acted > 100 && (0.0..0.05).contains(&lowest),
            "{acted} steps, h ≥ {lowest}"
        );
    }
}
