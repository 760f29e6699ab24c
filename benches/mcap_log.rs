//! Writing a run's log: the Foxglove SDK's protobuf MCAP (`lf_sim::McapLog`) against the JSON
//! writer it replaced (`benches/baseline/json_log.rs`, the old code kept verbatim), the same
//! frames into memory, in one run, for experiment 1 and for a 100-robot lattice. Prints both
//! files' sizes first. `python3 benches/report.py` gives the ratios.

use criterion::{Criterion, criterion_group, criterion_main};
use leader_follower::sim::{Run, Scenario, formations, simulate, write_mcap};
use std::hint::black_box;
use std::io::Cursor;
use std::time::Duration;

#[path = "baseline/json_log.rs"]
#[allow(dead_code, missing_docs)]
mod json_log;

fn experiment1() -> Scenario {
    Scenario::builtin("experiment1").unwrap().unwrap()
}

/// 100 robots, a 10 × 10 lattice at 0.4 m, for 30 s (257 samples at 117 ms).
fn lattice100() -> Scenario {
    formations::lattice(10, 10, 0.4)
        .unwrap()
        .validate()
        .unwrap()
        .with(|f| {
            f.duration_secs = 30.0;
            Ok(())
        })
        .unwrap()
}

fn sdk(run: &Run) -> usize {
    write_mcap(Cursor::new(Vec::with_capacity(1 << 22)), run)
        .unwrap()
        .into_inner()
        .len()
}

fn json(run: &Run) -> usize {
    let mut out = Cursor::new(Vec::with_capacity(1 << 22));
    json_log::write_mcap(&mut out, run).unwrap();
    out.into_inner().len()
}

fn logs(c: &mut Criterion) {
    for (group, scenario, secs) in [
        ("mcap_experiment1", experiment1(), 3),
        ("mcap_lattice100", lattice100(), 10),
    ] {
        let run = simulate(&scenario, 0);
        let (new, old) = (sdk(&run), json(&run));
        eprintln!(
            "{group}: {} robots, {} samples; SDK protobuf {new} bytes, JSON {old} bytes ({:.2}×)",
            run.robots(),
            run.len(),
            new as f64 / old as f64
        );
        let mut g = c.benchmark_group(group);
        g.sample_size(10)
            .warm_up_time(Duration::from_secs(1))
            .measurement_time(Duration::from_secs(secs));
        g.bench_function("baseline_json", |b| b.iter(|| json(black_box(&run))));
        g.bench_function("sdk_protobuf", |b| b.iter(|| sdk(black_box(&run))));
        g.finish();
    }
}

/// Sizes and one timing each for a minute of the 1,000-robot lattice (25 × 40): too slow for
/// criterion here.
fn sizes_1000(_: &mut Criterion) {
    let s = formations::lattice(25, 40, 0.4)
        .unwrap()
        .validate()
        .unwrap()
        .with(|f| {
            f.duration_secs = 60.0;
            Ok(())
        })
        .unwrap();
    let run = simulate(&s, 0);
    let timed = |write: fn(&Run) -> usize| {
        let start = std::time::Instant::now();
        let bytes = write(&run);
        (bytes, start.elapsed().as_secs_f64())
    };
    let ((new, t_new), (old, t_old)) = (timed(sdk), timed(json));
    eprintln!(
        "lattice1000, 60 s: SDK protobuf {new} bytes in {t_new:.2} s, JSON {old} bytes in {t_old:.2} s (size {:.2}×, {:.2}× faster, one run each)",
        new as f64 / old as f64,
        t_old / t_new
    );
}

criterion_group!(benches, logs, sizes_1000);
criterion_main!(benches);
