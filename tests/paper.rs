//! The paper's claims, checked on the simulator with numbers and named tolerances.

use leader_follower::core::rigid_body_offset;
use leader_follower::sim::{
    PairSample, Run, Scenario, Summary, follower_in_leader_frame, simulate,
};
use std::f64::consts::FRAC_PI_4;

/// Eq. (9) in continuous time: |e(t) − e(0) exp(−k t)| below this at `T = 1 ms` (m or rad).
const EXPONENTIAL_TOL: f64 = 1e-4;
/// Experiment 1 at 117 ms, noise off: |e_d| below this after 30 s (m).
const SAMPLED_DISTANCE_TOL: f64 = 1e-3;
/// Steady-state residuals of Theorem 2 and Corollary 4 after 180 s (mm).
const STEADY_STATE_TOL_MM: f64 = 0.1;
/// With the motion-capture noise on: |e_d| below this after 30 s (m).
const NOISY_DISTANCE_TOL: f64 = 0.01;

fn scenario(name: &str, noise: bool, duration: f64, period: Option<f64>) -> Scenario {
    let base = Scenario::builtin(name).expect("built-in").expect("valid");
    base.with(|f| {
        f.noise.enabled = noise;
        f.duration_secs = duration;
        if let Some(p) = period {
            f.period_secs = p;
        }
        Ok(())
    })
    .expect("valid overrides")
}

fn run(name: &str, noise: bool, duration: f64, period: Option<f64>) -> Run {
    let r = simulate(&scenario(name, noise, duration, period), 0);
    assert!(r.stop.is_none(), "{name} stopped: {:?}", r.stop);
    r
}

fn gains(r: &Run) -> [f64; 3] {
    let g = r.scenario.edges[0].follower().gains();
    [g.k_distance(), g.k_alpha(), g.k_theta()]
}

fn max_after(samples: &[PairSample], t0: f64, f: impl Fn(&PairSample) -> f64) -> f64 {
    samples
        .iter()
        .filter(|s| s.t >= t0)
        .map(f)
        .fold(0.0, f64::max)
}

#[test]
fn errors_decay_exponentially_in_continuous_time() {
    // With T = 1 ms the sampled loop approaches eq. (9): e(t) = e(0) exp(−K t).
    // `flexible` (beyond the paper): with η̇* fed forward, a time-varying reference obeys the
    // same linear error dynamics.
    for name in ["experiment1", "experiment2", "flexible"] {
        let r = run(name, false, 20.0, Some(0.001));
        let k = gains(&r);
        let e0 = r.pair_samples()[0].error.to_array();
        let mut worst = [0.0_f64; 3];
        for s in &r.pair_samples() {
            for i in 0..3 {
                let expected = e0[i] * (-k[i] * s.t).exp();
                worst[i] = worst[i].max((s.error.to_array()[i] - expected).abs());
            }
        }
        eprintln!("{name}: worst |e - e0 exp(-kt)| = {worst:?}");
        for (i, w) in worst.iter().enumerate() {
            assert!(
                *w < EXPONENTIAL_TOL,
                "{name}: component {i} departs from e(0)exp(-kt) by {w:e}"
            );
        }
        assert_eq!(r.pair_samples().len(), 20_001);
    }
}

#[test]
fn experiment1_distance_converges_at_the_paper_period() {
    let r = run("experiment1", false, 60.0, None);
    let worst = max_after(&r.pair_samples(), 30.0, |s| s.error.distance.abs());
    eprintln!("experiment1: max |e_d| after 30 s = {worst:e} m");
    assert!(
        worst < SAMPLED_DISTANCE_TOL,
        "|e_d| after 30 s reaches {worst:e} m"
    );
    // It starts far from the formation: the test is not trivially satisfied.
    assert!(r.pair_samples()[0].error.distance.abs() > 0.05);
}

fn assert_rigid_body(r: &Run, d_bar: f64, a_bar: f64) {
    let summary = Summary::of(r);
    let spread = summary.edges[0].rigid_body_spread_mm.expect("rigid body");
    eprintln!("alpha = {a_bar}: Theorem 2 spread {spread:e} mm");
    assert!(spread < STEADY_STATE_TOL_MM, "Theorem 2 spread {spread} mm");
    // The mean over the last lap, computed here independently of the summary.
    let last = r.pair_samples().last().unwrap().t;
    let tail: Vec<[f64; 2]> = r
        .pair_samples()
        .iter()
        .filter(|s| s.t >= last - 20.0)
        .map(follower_in_leader_frame)
        .collect();
    let n = tail.len() as f64;
    let mean = [
        tail.iter().map(|p| p[0]).sum::<f64>() / n,
        tail.iter().map(|p| p[1]).sum::<f64>() / n,
    ];
    let [ox, oy] = rigid_body_offset(d_bar, a_bar);
    let off_mm = (mean[0] - ox).hypot(mean[1] - oy) * 1e3;
    eprintln!("alpha = {a_bar}: mean offset error {off_mm:e} mm");
    assert!(
        off_mm < STEADY_STATE_TOL_MM,
        "mean position in leader frame {off_mm} mm off [{ox}, {oy}]"
    );
    assert!((summary.edges[0].rigid_body_offset_error_mm.unwrap() - off_mm).abs() < 1e-9);
    // ω_F = ω_L (11c): at the last sample the commanded rates agree.
    let s = *r.pair_samples().last().unwrap();
    assert!((s.u_follower.omega - s.u_leader.omega).abs() < 1e-6);
}

#[test]
fn theorem_2_rigid_body_after_three_minutes() {
    let r = run("experiment1", false, 180.0, None);
    assert_rigid_body(&r, 0.35, 0.0);
}

#[test]
fn theorem_2_rigid_body_at_a_second_angle() {
    let s = scenario("experiment1", false, 180.0, None);
    let s = s
        .with(|f| f.set("formation.angle", toml::Value::Float(FRAC_PI_4)))
        .expect("valid angle");
    let r = simulate(&s, 0);
    assert!(r.stop.is_none());
    assert_rigid_body(&r, 0.35, FRAC_PI_4);
}

#[test]
fn corollary_4_marching_after_three_minutes() {
    let r = run("experiment2", false, 180.0, None);
    let s = *r.pair_samples().last().unwrap();
    let residual_mm = (s.follower.x - (s.leader.x - 0.35)).hypot(s.follower.y - s.leader.y) * 1e3;
    eprintln!("experiment2: marching residual {residual_mm:e} mm");
    assert!(
        residual_mm < STEADY_STATE_TOL_MM,
        "follower {residual_mm} mm from (x_L − 0.35, y_L)"
    );
    assert!((Summary::of(&r).edges[0].marching_residual_mm.unwrap() - residual_mm).abs() < 1e-9);
    // The follower copies the leader's world velocity (Corollary 4).
    let (vl, vf) = (
        s.u_leader.to_world(s.leader.theta),
        s.u_follower.to_world(s.follower.theta),
    );
    assert!((vl.vx - vf.vx).abs() < 1e-5 && (vl.vy - vf.vy).abs() < 1e-5);
}

#[test]
fn noisy_runs_still_converge() {
    for name in ["experiment1", "experiment2"] {
        let r = run(name, true, 60.0, None);
        let worst = max_after(&r.pair_samples(), 30.0, |s| s.error.distance.abs());
        eprintln!("{name}: noisy max |e_d| after 30 s = {worst:e} m");
        assert!(
            worst < NOISY_DISTANCE_TOL,
            "{name}: noisy |e_d| after 30 s reaches {worst} m"
        );
        // The noise is really there: measured and true poses differ.
        let moved = r
            .pair_samples()
            .iter()
            .filter(|s| s.measured_leader != s.leader)
            .count();
        assert!(
            moved > r.pair_samples().len() / 2,
            "{name}: only {moved} noisy samples"
        );
    }
}

#[test]
fn seeds_change_runs_and_noise_off_ignores_them() {
    let s = scenario("experiment1", true, 30.0, None);
    let (a, b, a2) = (simulate(&s, 1), simulate(&s, 2), simulate(&s, 1));
    assert_ne!(a.pair_samples(), b.pair_samples());
    assert_eq!(a.pair_samples(), a2.pair_samples());
    let quiet = scenario("experiment1", false, 30.0, None);
    let (q1, q2) = (simulate(&quiet, 1), simulate(&quiet, 99));
    assert_eq!(q1.pair_samples(), q2.pair_samples());
    assert!(
        q1.pair_samples()
            .iter()
            .all(|s| s.measured_leader == s.leader && s.measured_follower == s.follower)
    );
}

#[test]
fn golden_csv_of_experiment1_is_reproduced() {
    // Regenerate with the command in tests/golden/README.md; a change that moves these
    // numbers is a visible decision.
    let golden = include_str!("golden/experiment1_nonoise_10s.csv");
    let r = run("experiment1", false, 10.0, None);
    let mut ours = Vec::new();
    leader_follower::sim::write_csv(&mut ours, &r.pair_samples()).unwrap();
    let ours = String::from_utf8(ours).unwrap();
    let (g_lines, o_lines): (Vec<&str>, Vec<&str>) =
        (golden.lines().collect(), ours.lines().collect());
    assert_eq!(g_lines.len(), o_lines.len());
    assert_eq!(g_lines[0], o_lines[0]);
    for (g, o) in g_lines.iter().zip(&o_lines).skip(1) {
        for (a, b) in g.split(',').zip(o.split(',')) {
            let (a, b): (f64, f64) = (a.parse().unwrap(), b.parse().unwrap());
            // Bit-for-bit here; 1e-12 absorbs another platform's libm in the last bits.
            assert!((a - b).abs() <= 1e-12, "golden {a} vs {b}");
        }
    }
}

/// Flexible formation at the paper's period: the sample-and-hold lag of a moving reference,
/// `e ≈ (T / 2k) η̈*` per component (rad or m), bounded here with margin.
const FLEXIBLE_TRACKING_TOL: f64 = 0.01;

#[test]
fn flexible_formation_tracks_its_moving_reference() {
    let worst_after_60s = |period: f64| {
        let r = run("flexible", false, 120.0, Some(period));
        max_after(&r.pair_samples(), 60.0, |s| {
            s.error
                .distance
                .abs()
                .max(s.error.alpha.abs())
                .max(s.error.theta_f.abs())
        })
    };
    let r = run("flexible", false, 120.0, None);
    // The reference really moves: d* sweeps 0.30–0.50 m.
    let d_ref: Vec<f64> = r
        .pair_samples()
        .iter()
        .map(|s| s.eta_ref.distance)
        .collect();
    let (lo, hi) = d_ref
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &d| (a.min(d), b.max(d)));
    assert!(lo < 0.31 && hi > 0.49, "d* spans only {lo}..{hi}");
    let (at_t, at_half_t) = (worst_after_60s(0.117), worst_after_60s(0.0585));
    eprintln!("flexible: max |e| after 60 s = {at_t:e} at T, {at_half_t:e} at T/2");
    assert!(
        at_t < FLEXIBLE_TRACKING_TOL,
        "flexible: |e| after 60 s reaches {at_t:e}"
    );
    // The lag is first order in T: halving the period about halves it.
    let ratio = at_t / at_half_t;
    assert!(
        (1.6..2.4).contains(&ratio),
        "halving T divided the lag by {ratio}"
    );
}

/// Settling times of the true error at different periods, noise on (s): `e_d` within 1 s,
/// `e_α` and `e_θ` within 2 s, of each other and of the noise-free run at the paper's period.
const SETTLING_AGREEMENT_SECS: [f64; 3] = [1.0, 2.0, 2.0];

#[test]
fn settling_times_do_not_depend_on_the_sampling_period() {
    for name in ["experiment1", "experiment2"] {
        let settle = |noise: bool, period: f64| {
            let r = run(name, noise, 120.0, Some(period));
            Summary::of(&r).edges[0]
                .settling_secs
                .map(|s| s.expect("settled within 120 s"))
        };
        let reference = settle(false, 0.117);
        let runs: Vec<(f64, [f64; 3])> = [0.001, 0.01, 0.117]
            .into_iter()
            .map(|p| (p, settle(true, p)))
            .collect();
        eprintln!("{name}: noise-free {reference:?}, noisy {runs:?}");
        for (i, tol) in SETTLING_AGREEMENT_SECS.iter().enumerate() {
            let values: Vec<f64> = runs
                .iter()
                .map(|(_, s)| s[i])
                .chain([reference[i]])
                .collect();
            let (lo, hi) = values
                .iter()
                .fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
            assert!(
                hi - lo <= *tol,
                "{name}: component {i} settles between {lo} and {hi} s"
            );
        }
        // The measured error's settling time is what the noise makes of it at 1 ms: no use.
        let r = run(name, true, 120.0, Some(0.001));
        let measured = Summary::of(&r).edges[0].measured_settling_secs[0];
        assert!(
            measured.is_none_or(|m| m > 20.0),
            "{name}: measured e_d settles at {measured:?}"
        );
    }
}
