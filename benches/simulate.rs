//! Whole runs: experiment 1 (60 s at 117 ms, 513 samples) noise-free, with noise, and with the
//! MCAP writer into memory; and 1,000 seeds in parallel against the same 1,000 in sequence.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use leader_follower::sim::{Scenario, simulate, simulate_many};
use lf_foxglove::write_mcap;
use std::hint::black_box;
use std::io::Cursor;
use std::time::Duration;

fn experiment1(noise: bool) -> Scenario {
    Scenario::builtin("experiment1")
        .unwrap()
        .unwrap()
        .with(|f| {
            f.noise.enabled = noise;
            Ok(())
        })
        .unwrap()
}

fn whole_run(c: &mut Criterion) {
    let (quiet, noisy) = (experiment1(false), experiment1(true));
    assert_eq!(quiet.sample_count(), 513);
    let mut group = c.benchmark_group("simulate");
    group
        .sample_size(50)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    group.throughput(Throughput::Elements(513));
    group.bench_function("experiment1_noise_free", |b| {
        b.iter(|| simulate(black_box(&quiet), 0))
    });
    group.bench_function("experiment1_noisy", |b| {
        b.iter(|| simulate(black_box(&noisy), 0))
    });
    group.bench_function("experiment1_noisy_with_mcap", |b| {
        b.iter(|| {
            let run = simulate(black_box(&noisy), 0);
            write_mcap(Cursor::new(Vec::with_capacity(1 << 20)), &run)
                .unwrap()
                .into_inner()
                .len()
        })
    });
    group.finish();
}

fn many_seeds(c: &mut Criterion) {
    let noisy = experiment1(true);
    let seeds: Vec<u64> = (0..1000).collect();
    let mut group = c.benchmark_group("simulate_many");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5));
    group.throughput(Throughput::Elements(seeds.len() as u64));
    group.bench_function("1000_seeds_parallel", |b| {
        b.iter(|| simulate_many(black_box(&noisy), &seeds))
    });
    group.bench_function("baseline_1000_seeds_sequential", |b| {
        b.iter(|| {
            seeds
                .iter()
                .map(|&s| simulate(black_box(&noisy), s))
                .collect::<Vec<_>>()
        })
    });
    group.finish();
}

criterion_group!(benches, whole_run, many_seeds);
criterion_main!(benches);
