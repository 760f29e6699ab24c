//! The control step: the follower law against two baselines in one group, so that the gain of
//! the design is read off one run (docs/simulation.md: shared trig and the closed-form `B⁻¹`); the f32
//! build; the leader law; wheel speeds with saturation; one full closed-loop sample.

use criterion::{
    BenchmarkGroup, Criterion, criterion_group, criterion_main, measurement::WallTime,
};
use leader_follower::core::{
    AX12W_NO_LOAD_SPEED, Circle, Follower, Formation, Gains, Leader, LeaderGains, Mecanum, Pose,
    Reference, Trajectory, Twist,
};
use std::hint::black_box;
use std::time::Duration;

#[path = "support/baselines.rs"]
mod baselines;
use baselines::{direct_transcription, inputs, shared_trig_general_inverse};

fn configure(group: &mut BenchmarkGroup<'_, WallTime>) {
    group
        .sample_size(60)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
}

fn follower_law(c: &mut Criterion) {
    let (leader, follower, u_l, r) = inputs(0.0);
    let k = [0.4, 0.07, 0.07];
    let law = Follower::new(Gains::new(k[0], k[1], k[2]).unwrap(), 0.05).unwrap();
    // The three compute the same command (1e-12), or the comparison means nothing.
    let ours = law.control(&leader, &follower, &u_l, &r).unwrap();
    for other in [
        direct_transcription(&leader, &follower, &u_l, &r, k),
        shared_trig_general_inverse(&leader, &follower, &u_l, &r, k),
    ] {
        let other = other.unwrap();
        assert!((ours.to_vector() - other.to_vector()).norm() < 1e-12);
    }
    let mut group = c.benchmark_group("follower_law");
    configure(&mut group);
    group.bench_function("closed_form_f64", |b| {
        b.iter(|| {
            law.control(
                black_box(&leader),
                black_box(&follower),
                black_box(&u_l),
                black_box(&r),
            )
        })
    });
    group.bench_function("baseline_direct_transcription", |b| {
        b.iter(|| {
            direct_transcription(
                black_box(&leader),
                black_box(&follower),
                black_box(&u_l),
                black_box(&r),
                k,
            )
        })
    });
    group.bench_function("baseline_shared_trig_general_inverse", |b| {
        b.iter(|| {
            shared_trig_general_inverse(
                black_box(&leader),
                black_box(&follower),
                black_box(&u_l),
                black_box(&r),
                k,
            )
        })
    });
    let law32 = Follower::new(Gains::<f32>::paper(), 0.05).unwrap();
    let (l32, f32p) = (
        Pose::new(0.460_f32, -0.027, -0.3909),
        Pose::new(0.349_f32, -0.297, -0.7115),
    );
    let u32 = Twist::new(0.1328_f32, 0.1337, -0.3377);
    let r32 = Reference::rigid_body(0.35_f32, 0.0, l32.theta, u32.omega);
    group.bench_function("closed_form_f32", |b| {
        b.iter(|| {
            law32.control(
                black_box(&l32),
                black_box(&f32p),
                black_box(&u32),
                black_box(&r32),
            )
        })
    });
    group.finish();
}

fn other_laws(c: &mut Criterion) {
    let (leader, follower, u_l, _) = inputs(0.0);
    let leader_law = Leader::new(LeaderGains::paper());
    let follower_law = Follower::new(Gains::paper(), 0.05).unwrap();
    let formation = Formation::rigid_body(0.35, 0.0).unwrap();
    let path = Circle::paper();
    let base = Mecanum::paper();
    let target = path.sample(3.0);
    let mut group = c.benchmark_group("control_step");
    configure(&mut group);
    group.bench_function("leader_law", |b| {
        b.iter(|| leader_law.control(black_box(&leader), black_box(&target)))
    });
    group.bench_function("wheels_with_saturation", |b| {
        b.iter(|| base.saturate(black_box(&u_l), black_box(AX12W_NO_LOAD_SPEED)))
    });
    group.bench_function("closed_loop_sample", |b| {
        b.iter(|| {
            let t = black_box(3.0);
            let (l, f) = (black_box(leader), black_box(follower));
            let u_l = base
                .saturate(
                    &leader_law.control(&l, &path.sample(t)).unwrap(),
                    AX12W_NO_LOAD_SPEED,
                )
                .unwrap()
                .twist;
            let r = formation.reference(t, l.theta, u_l.omega);
            let u_f = base
                .saturate(
                    &follower_law.control(&l, &f, &u_l, &r).unwrap(),
                    AX12W_NO_LOAD_SPEED,
                )
                .unwrap()
                .twist;
            (l.advance(&u_l, 0.117), f.advance(&u_f, 0.117))
        })
    });
    group.finish();
}

criterion_group!(benches, follower_law, other_laws);
criterion_main!(benches);
