//! The safety filter's two problems against independent solvers on random instances: the
//! decentralized one (`lf_core::safety`, by active-set enumeration) against Clarabel solving
//! each robot's QP, and the centralized one (Clarabel) against Hildreth's dual coordinate
//! ascent written out here; both to 1e-7.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT};
use lf_core::safety::{Barrier, HalfPlane, filter};
use lf_sim::safety::{Mode, filter_all};
use rand::{RngExt, SeedableRng};

const TOL: f64 = 1e-7;

/// Random robots no closer than the separation, and random nominal velocities.
fn instance(rng: &mut rand_chacha::ChaCha8Rng, n: usize, d: f64) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let mut p: Vec<[f64; 2]> = Vec::new();
    while p.len() < n {
        let q = [rng.random::<f64>() * 1.5, rng.random::<f64>() * 1.5];
        if p.iter().all(|r| (r[0] - q[0]).hypot(r[1] - q[1]) >= d) {
            p.push(q);
        }
    }
    let v = (0..n)
        .map(|_| {
            [
                rng.random::<f64>() * 2.0 - 1.0,
                rng.random::<f64>() * 2.0 - 1.0,
            ]
        })
        .collect();
    (p, v)
}

/// min |v − v̂|² s.t. a · v ≥ b for each plane, by Clarabel.
fn clarabel_2d(nominal: [f64; 2], planes: &[HalfPlane<f64>]) -> [f64; 2] {
    let p = CscMatrix::from(&[[2.0, 0.0], [0.0, 2.0]]);
    let q = [-2.0 * nominal[0], -2.0 * nominal[1]];
    let rows: Vec<[f64; 2]> = planes.iter().map(|c| [-c.a[0], -c.a[1]]).collect();
    let a = CscMatrix::from(&rows);
    let b: Vec<f64> = planes.iter().map(|c| -c.b).collect();
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .unwrap();
    let mut s =
        DefaultSolver::new(&p, &q, &a, &b, &[NonnegativeConeT(planes.len())], settings).unwrap();
    s.solve();
    assert_eq!(
        s.solution.status,
        clarabel::solver::SolverStatus::Solved,
        "{planes:?}"
    );
    [s.solution.x[0], s.solution.x[1]]
}

#[test]
fn the_decentralized_filter_is_clarabels_answer_on_random_instances() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(20);
    let mut active = 0;
    for trial in 0..300 {
        let n = 2 + trial % 10;
        let barrier = Barrier::new(0.3, 1.0 + rng.random::<f64>() * 4.0, f64::INFINITY).unwrap();
        let (p, v) = instance(&mut rng, n, 0.3);
        for i in 0..n {
            let others = p
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, q)| *q);
            let mut planes = vec![HalfPlane::default(); n];
            let k = barrier.constraints(p[i], others, &mut planes).unwrap();
            let ours = filter(v[i], &planes[..k]);
            active += usize::from(ours.active > 0);
            let theirs = clarabel_2d(v[i], &planes[..k]);
            let diff = (ours.velocity[0] - theirs[0])
                .abs()
                .max((ours.velocity[1] - theirs[1]).abs());
            assert!(
                diff <= TOL,
                "trial {trial}, robot {i}: ours {ours:?}, Clarabel {theirs:?}"
            );
        }
    }
    assert!(
        active > 100,
        "the instances must bind: {active} robots filtered"
    );
}

/// Hildreth's method: min |x − x̂|² s.t. g_r · x ≥ h_r, by coordinate ascent on the dual.
fn hildreth(nominal: &[f64], rows: &[(Vec<f64>, f64)]) -> Vec<f64> {
    let mut x = nominal.to_vec();
    let mut lambda = vec![0.0; rows.len()];
    for _ in 0..200_000 {
        let mut moved: f64 = 0.0;
        for (r, (g, h)) in rows.iter().enumerate() {
            let gx: f64 = g.iter().zip(&x).map(|(a, b)| a * b).sum();
            let gg: f64 = g.iter().map(|a| a * a).sum();
            let new = (lambda[r] + 2.0 * (h - gx) / gg).max(0.0);
            let step = new - lambda[r];
            if step != 0.0 {
                for (xi, gi) in x.iter_mut().zip(g) {
                    *xi += 0.5 * step * gi;
                }
                lambda[r] = new;
                moved = moved.max(step.abs());
            }
        }
        if moved < 1e-15 {
            break;
        }
    }
    x
}

#[test]
fn the_centralized_filter_is_the_qps_optimum_on_random_instances() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
    let mut changed = 0;
    for trial in 0..60 {
        let n = 2 + trial % 5;
        let rate = 1.0 + rng.random::<f64>() * 4.0;
        let barrier = Barrier::new(0.3, rate, f64::INFINITY).unwrap();
        let (p, v) = instance(&mut rng, n, 0.3);
        let ours = filter_all(&barrier, Mode::Centralized, &p, &v).unwrap();
        changed += ours.changed;
        let mut rows = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let (dx, dy) = (p[i][0] - p[j][0], p[i][1] - p[j][1]);
                let mut g = vec![0.0; 2 * n];
                (g[2 * i], g[2 * i + 1], g[2 * j], g[2 * j + 1]) =
                    (2.0 * dx, 2.0 * dy, -2.0 * dx, -2.0 * dy);
                rows.push((g, -rate * barrier.h(p[i], p[j])));
            }
        }
        let flat: Vec<f64> = v.iter().flatten().copied().collect();
        let theirs = hildreth(&flat, &rows);
        for (i, got) in ours.velocities.iter().enumerate() {
            let diff = (got[0] - theirs[2 * i])
                .abs()
                .max((got[1] - theirs[2 * i + 1]).abs());
            assert!(
                diff <= TOL,
                "trial {trial}, robot {i}: {got:?} vs Hildreth {:?}",
                &theirs[2 * i..2 * i + 2]
            );
        }
    }
    assert!(
        changed > 20,
        "the instances must bind: {changed} robots changed"
    );
}

#[test]
fn both_filters_leave_a_safe_nominal_alone_and_satisfy_every_pair_otherwise() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(22);
    let barrier = Barrier::new(0.3, 2.0, f64::INFINITY).unwrap();
    // Far apart and still: nothing to do, the nominal back bit for bit.
    let p = vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    let v = vec![[0.1, 0.0], [0.0, 0.2], [-0.3, 0.1]];
    for mode in [Mode::Decentralized, Mode::Centralized] {
        let f = filter_all(&barrier, mode, &p, &v).unwrap();
        assert_eq!(
            (f.velocities.clone(), f.changed),
            (v.clone(), 0),
            "{mode:?}"
        );
    }
    for _ in 0..50 {
        let (p, v) = instance(&mut rng, 6, 0.3);
        for mode in [Mode::Decentralized, Mode::Centralized] {
            let f = filter_all(&barrier, mode, &p, &v).unwrap().velocities;
            for i in 0..6 {
                for j in i + 1..6 {
                    let (dx, dy) = (p[i][0] - p[j][0], p[i][1] - p[j][1]);
                    let hdot = 2.0 * (dx * (f[i][0] - f[j][0]) + dy * (f[i][1] - f[j][1]));
                    assert!(
                        hdot >= -2.0 * barrier.h(p[i], p[j]) - 1e-7,
                        "{mode:?}: pair {i} {j}"
                    );
                }
            }
        }
    }
    assert!(filter_all(&barrier, Mode::Centralized, &p, &v[..2]).is_err());
}

fn cross(extra: &str, period: f64) -> lf_sim::Scenario {
    let path = format!("{}/tests/data/cross.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(path)
        .unwrap()
        .replace("period_secs = 0.117", &format!("period_secs = {period}"));
    lf_sim::Scenario::from_toml(&format!("{text}\n{extra}"), "cross.toml").unwrap()
}

/// The crossing of `tests/data/cross.toml`: two followers swap sides behind their leader.
/// Without the filter they pass 5 cm apart; with it the true poses never come closer than the
/// separation less 2 mm (the filter sees measured poses, and keeps its default margin for
/// them: √2 (q/2 + 3σ) a robot, twice), at the paper's 117 ms and at 20, 10 and 1 ms, noise on, for
/// several seeds and both problems; and both edges still settle.
#[test]
fn in_the_sampled_loop_the_filter_keeps_the_crossing_robots_apart_and_the_edges_settle() {
    let separation = 0.3;
    for period in [0.117, 0.02, 0.01, 0.001] {
        let bare = lf_sim::Summary::of(&lf_sim::simulate(&cross("", period), 0));
        let closest = bare.closest.unwrap().distance;
        assert!(closest < 0.1, "the crossing is real: {closest}");
        assert!(bare.safety.is_none());
        for mode in ["decentralized", "centralized"] {
            let s = cross(
                &format!("[safety]\nseparation = {separation}\nrate = 4.0\nmode = \"{mode}\"\n"),
                period,
            );
            for seed in 0..4 {
                let summary = lf_sim::Summary::of(&lf_sim::simulate(&s, seed));
                let closest = summary.closest.unwrap().distance;
                assert!(
                    closest >= separation - 0.002,
                    "T = {period}, {mode}, seed {seed}: closest approach {closest}"
                );
                let seen = summary.safety.unwrap();
                assert!(seen.active_samples > 0 && seen.margin > 0.01, "{seen:?}");
                assert!(
                    summary
                        .edges
                        .iter()
                        .all(|e| e.settling_secs.iter().all(Option::is_some)),
                    "T = {period}, {mode}, seed {seed}: an edge did not settle"
                );
                assert!(summary.stop.is_none());
            }
        }
    }
}

#[test]
fn a_bad_safety_table_is_refused_naming_its_field() {
    let path = format!("{}/tests/data/cross.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(path).unwrap();
    for (table, message) in [
        (
            "separation = 0.0\nrate = 1.0",
            "safety.separation: must be positive and finite",
        ),
        (
            "separation = 0.3\nrate = 9.0",
            "safety.rate: rate × period_secs must be at most 1",
        ),
        (
            "separation = 0.3\nrate = 1.0\nmode = \"pairwise\"",
            "safety.mode: 'decentralized' or 'centralized'",
        ),
        (
            "separation = 0.3\nrate = 1.0\nmargin = -0.1",
            "safety.margin: must be non-negative",
        ),
        (
            "separation = 0.3\nrate = 1.0\nsensing = 0.2",
            "safety.sensing: must be at least separation + margin",
        ),
        (
            "separation = 0.3\nrate = 1.0\nradius = 2.0",
            "unknown field `radius`",
        ),
    ] {
        let e = lf_sim::Scenario::from_toml(&format!("{text}\n[safety]\n{table}\n"), "cross.toml")
            .unwrap_err();
        assert!(e.to_string().contains(message), "{table}: {e}");
    }
}

#[test]
fn sweeps_get_the_safety_columns_only_when_the_scenario_has_safety() {
    let bare = lf_sim::Summary::of(&lf_sim::simulate(&cross("", 0.117), 0));
    let safe = lf_sim::Summary::of(&lf_sim::simulate(
        &cross("[safety]\nseparation = 0.3\nrate = 4.0\n", 0.117),
        0,
    ));
    let names = |s: &lf_sim::Summary| -> Vec<&'static str> {
        lf_sim::sweep::metric_columns(&[s], false)
            .into_iter()
            .map(|(n, _)| n)
            .collect()
    };
    assert!(!names(&bare).iter().any(|n| n.starts_with("safety_")));
    let cols = lf_sim::sweep::metric_columns(&[&safe], false);
    let value = |name: &str| {
        cols.iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| v[0])
            .unwrap()
    };
    assert_eq!(
        value("safety_active_samples"),
        safe.safety.unwrap().active_samples as f64
    );
    assert_eq!(value("safety_separation_m"), 0.3);
}

/// A built-in at `period`, with `overrides` (short names or `section__field`).
fn builtin(name: &str, period: f64, overrides: &[(&str, toml::Value)]) -> lf_sim::Scenario {
    configured(name, period, true, overrides)
}

fn configured(
    name: &str,
    period: f64,
    noise: bool,
    overrides: &[(&str, toml::Value)],
) -> lf_sim::Scenario {
    let options = lf_sim::RunOptions {
        period: Some(period),
        noise,
        overrides: overrides
            .iter()
            .map(|(k, v)| ((*k).to_string(), v.clone()))
            .collect(),
        ..lf_sim::RunOptions::default()
    };
    lf_sim::Scenario::load(name)
        .unwrap()
        .configured(&options)
        .unwrap()
}

fn settled(summary: &lf_sim::Summary) -> bool {
    summary
        .edges
        .iter()
        .all(|e| e.settling_secs.iter().all(Option::is_some))
}

/// `swap4` and `overtake` at the paper's 117 ms and at 10 ms, noise on, both problems, two
/// seeds each: without the filter two robots come within 3 cm of each other; with it the
/// true poses are never closer than the separation less 2 mm and every edge settles.
#[test]
fn the_built_ins_of_the_filter_cross_without_contact_and_settle() {
    use toml::Value::{Boolean, String as S};
    for name in ["swap4", "overtake"] {
        for period in [0.117, 0.01] {
            let bare = builtin(name, period, &[("safety", Boolean(false))]);
            let bare = lf_sim::Summary::of(&lf_sim::simulate(&bare, 0));
            let touching = bare.closest.unwrap().distance;
            assert!(
                touching < 0.03,
                "{name} at {period}: the crossing is real: {touching}"
            );
            for mode in ["decentralized", "centralized"] {
                let s = builtin(name, period, &[("safety__mode", S(mode.into()))]);
                let separation = s.safety.unwrap().separation;
                for seed in 0..2 {
                    let summary = lf_sim::Summary::of(&lf_sim::simulate(&s, seed));
                    let closest = summary.closest.unwrap().distance;
                    assert!(
                        closest >= separation - 0.002,
                        "{name} at {period}, {mode}, seed {seed}: closest approach {closest}"
                    );
                    assert!(
                        settled(&summary),
                        "{name} at {period}, {mode}, seed {seed}: an edge did not settle"
                    );
                }
            }
        }
    }
}

/// `overtake` without noise is a deadlock of the filter: with `deadlock = "wait"` both robots
/// stay pressed together at the separation to the end (declared once each, the formation
/// never settled), while keeping right breaks it and both edges settle.
#[test]
fn the_overtake_deadlock_is_declared_and_keeping_right_breaks_it() {
    use toml::Value::String as S;
    for mode in ["decentralized", "centralized"] {
        let run = |deadlock: &str| {
            let s = configured(
                "overtake",
                0.117,
                false,
                &[
                    ("safety__mode", S(mode.into())),
                    ("safety__deadlock", S(deadlock.into())),
                ],
            );
            let run = lf_sim::simulate(&s, 0);
            (lf_sim::Summary::of(&run), run)
        };
        let (waiting, waited) = run("wait");
        let seen = waiting.safety.unwrap();
        assert_eq!(seen.deadlocks, 2, "{mode}: {seen:?}");
        assert_eq!(seen.breaking_samples, 0);
        // Held pressed together to the end: the filter active in the last sample, the two
        // robots within 5 cm of the separation (D: no margin without noise) and one of them
        // (the one that met the other's back: the other reached its place) still more than
        // 20 cm from its own.
        assert!(!settled(&waiting), "{mode}: settled while waiting");
        let last = waited.sample(waited.len() - 1).unwrap();
        assert!(last.safety.filtered > 0 && !last.safety.constraints.is_empty());
        let (a, b) = (last.truth[1], last.truth[2]);
        let gap = (a.x - b.x).hypot(a.y - b.y);
        assert!((0.3 - 1e-6..0.35).contains(&gap), "{mode}: {gap}");
        assert!(
            last.edges.iter().any(|e| e.error.distance.abs() > 0.2),
            "{mode}: {:?}",
            last.edges
        );

        let (broken, _) = run("keep_right");
        let seen = broken.safety.unwrap();
        assert!(
            seen.deadlocks >= 1 && seen.breaking_samples > 0,
            "{mode}: {seen:?}"
        );
        assert!(settled(&broken), "{mode}: keeping right did not settle");
        assert!(broken.closest.unwrap().distance >= 0.3 - 1e-6);
    }
}

/// Sixty robots with a sensing radius: the decentralized filter through the neighbour grid
/// finds the same neighbours as comparing every pair, so the same velocities (to 1e-12: the
/// planes come in another order).
#[test]
fn the_neighbour_grid_gives_the_all_pairs_answer() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let d = 0.3;
    for trial in 0..20 {
        // 60 robots at least D apart in a 4 m square (instance()'s 1.5 m holds fewer).
        let (mut p, mut v) = (Vec::new(), Vec::new());
        while p.len() < 60 {
            let q = [rng.random::<f64>() * 4.0, rng.random::<f64>() * 4.0];
            if p.iter()
                .all(|r: &[f64; 2]| (r[0] - q[0]).hypot(r[1] - q[1]) >= d)
            {
                p.push(q);
                v.push([
                    rng.random::<f64>() * 2.0 - 1.0,
                    rng.random::<f64>() * 2.0 - 1.0,
                ]);
            }
        }
        let sensing = 0.4 + 0.05 * f64::from(trial % 5);
        let gridded = Barrier::new(d, 3.0, sensing).unwrap();
        let ours = filter_all(&gridded, Mode::Decentralized, &p, &v).unwrap();
        let mut bent = 0;
        for (i, (pi, vi)) in p.iter().zip(&v).enumerate() {
            let others = p
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, q)| *q);
            let mut planes = vec![HalfPlane::default(); 59];
            let k = gridded.constraints(*pi, others, &mut planes).unwrap();
            let f = filter(*vi, &planes[..k]);
            bent += usize::from(f.active > 0);
            let got = ours.velocities[i];
            assert!(
                (got[0] - f.velocity[0]).abs() < 1e-12 && (got[1] - f.velocity[1]).abs() < 1e-12,
                "trial {trial} robot {i}: {got:?} vs {:?}",
                f.velocity
            );
        }
        assert_eq!(bent, ours.changed);
        assert!(bent > 0, "vacuous");
    }
}

/// A formation that moves as one rigid body changes no pair's distance, so the centralized
/// filter (relative velocities) never acts on it: `lattice3x3` on its figure-eight with
/// `[safety]` (0.3 m, sensing 0.6 m) gives the run without it bit for bit. The decentralized
/// filter treats each neighbour as standing still and slows a robot that follows another in
/// its direction of travel faster than `γ (d² − D'²) / (4 d)` (0.15 m/s here, for the grid's
/// 0.27 m/s): the grid is distorted (documented in docs/safety.md, "Limits").
#[test]
fn a_rigid_formation_is_untouched_by_the_centralized_filter_bit_for_bit() {
    let run = |safety: &str| {
        let text = format!("{}\n{safety}", lf_sim::BUILTIN[5].1);
        assert_eq!(lf_sim::BUILTIN[5].0, "lattice3x3");
        lf_sim::simulate(&lf_sim::Scenario::from_toml(&text, "l.toml").unwrap(), 0)
    };
    let bare = run("");
    let table = "[safety]\nseparation = 0.3\nrate = 4.0\nsensing = 0.6\n";
    let central = run(&format!("{table}mode = \"centralized\"\n"));
    assert_eq!(central.truth, bare.truth);
    assert_eq!(central.commands, bare.commands);
    assert!(central.safety.iter().all(|s| s.filtered == 0));
    let local = run(table);
    let summary = lf_sim::Summary::of(&local);
    assert!(summary.safety.unwrap().active_samples > 100);
    assert!(
        !settled(&summary),
        "the decentralized limit is documented as seen"
    );
}
