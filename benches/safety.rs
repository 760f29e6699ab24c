//! The safety filter's cost (docs/safety.md). `in_the_loop`: the whole sample of the 10 × 10
//! lattice of `formations::lattice` (spacing 0.4 m, noise on, 513 samples) without `[safety]`
//! and with it (separation 0.3 m, sensing 0.6 m: the four robots at 0.4 m and the four at
//! 0.57 m, 6.84 neighbours a robot on average), decentralized and centralized, in one group:
//! the ratio of the robot-sample costs is the filter's price where a formation holds its
//! shape (every constraint checked, none active). `binding`: `lf_control::safety::filter_all` on
//! random robots at least 0.3 m apart with ~6 neighbours within 0.6 m and random velocities
//! of up to 1 m/s, so that most robots have active constraints, against N: the decentralized
//! filter's per-robot cost and the centralized QP's growth.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use leader_follower::core::safety::Barrier;
use leader_follower::sim::safety::{Mode, filter_all};
use leader_follower::sim::{SafetyFile, Simulator, formations::lattice};
use rand::{RngExt, SeedableRng};
use std::hint::black_box;
use std::time::Duration;

fn in_the_loop(c: &mut Criterion) {
    let mut group = c.benchmark_group("safety_in_the_loop");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(3));
    for mode in [None, Some("decentralized"), Some("centralized")] {
        let mut file = lattice(10, 10, 0.4).unwrap();
        file.safety = mode.map(|m| SafetyFile {
            separation: 0.3,
            rate: 4.0,
            sensing: Some(0.6),
            mode: Some(m.into()),
            margin: None,
            deadlock: None,
        });
        let s = file.validate().unwrap();
        group.throughput(Throughput::Elements((s.robots() * s.sample_count()) as u64));
        group.bench_function(format!("lattice_n100_{}", mode.unwrap_or("none")), |b| {
            b.iter(|| {
                let mut sim = Simulator::new(black_box(&s), 7).unwrap();
                while let Some(step) = sim.step() {
                    black_box(step.is_ok());
                }
            })
        });
    }
    group.finish();
}

/// `n` robots at least `d` apart at about six a 0.6 m disc, and velocities in [−1, 1]².
fn instance(n: usize, d: f64, seed: u64) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let side = (n as f64 * std::f64::consts::PI * 0.36 / 6.0).sqrt();
    let mut p: Vec<[f64; 2]> = Vec::with_capacity(n);
    while p.len() < n {
        let q = [rng.random::<f64>() * side, rng.random::<f64>() * side];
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

fn binding(c: &mut Criterion) {
    let mut group = c.benchmark_group("safety_binding");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    let barrier = Barrier::new(0.3, 4.0, 0.6).unwrap();
    for n in [10, 30, 100, 300] {
        let (p, v) = instance(n, 0.3, n as u64);
        group.throughput(Throughput::Elements(n as u64));
        for (name, mode) in [
            ("decentralized", Mode::Decentralized),
            ("centralized", Mode::Centralized),
        ] {
            group.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
                b.iter(|| black_box(filter_all(&barrier, mode, black_box(&p), black_box(&v))))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, in_the_loop, binding);
criterion_main!(benches);
