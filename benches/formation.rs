//! The formation loop per robot and sample: the rigid lattice of `formations::lattice` at
//! N = 10, 100 and 1,000, noise on, 513 samples, against the paper's pair (N = 2) in the same
//! group, so the per-robot ratio reads off one run (`Throughput` is robot-samples).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use leader_follower::sim::{Simulator, formations::lattice};
use std::hint::black_box;
use std::time::Duration;

fn per_robot(c: &mut Criterion) {
    let mut group = c.benchmark_group("formation");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    for (rows, cols) in [(1, 2), (2, 5), (10, 10), (25, 40)] {
        let s = lattice(rows, cols, 0.4).unwrap().validate().unwrap();
        let n = s.robots();
        group.throughput(Throughput::Elements((n * s.sample_count()) as u64));
        group.bench_function(format!("lattice_n{n}"), |b| {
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

criterion_group!(benches, per_robot);
criterion_main!(benches);
