//! Writing a run's log: the Foxglove SDK's protobuf MCAP ([`write_mcap`]) against the long CSV
//! of the same samples (`LongCsvWriter`, the project's other log of a run, as the baseline), both
//! into memory, in one run, for experiment 1 and for a 100-robot lattice. Prints both sizes
//! first. `python3 benches/report.py` gives the ratios.

use criterion::{Criterion, criterion_group, criterion_main};
use lf_foxglove::write_mcap;
use lf_sim::{LongCsvWriter, Run, Scenario, formations, simulate};
use std::hint::black_box;
use std::io::Cursor;
use std::time::Duration;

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

fn mcap(run: &Run) -> usize {
    write_mcap(Cursor::new(Vec::with_capacity(1 << 22)), run)
        .unwrap()
        .into_inner()
        .len()
}

fn csv(run: &Run) -> usize {
    let mut out = Vec::with_capacity(1 << 22);
    let mut w = LongCsvWriter::new(&mut out, &run.scenario).unwrap();
    for sample in run.samples() {
        w.write(&sample).unwrap();
    }
    w.finish().unwrap();
    out.len()
}

fn logs(c: &mut Criterion) {
    for (group, scenario, secs) in [
        ("mcap_experiment1", experiment1(), 3),
        ("mcap_lattice100", lattice100(), 10),
    ] {
        let run = simulate(&scenario, 0);
        let (m, c_) = (mcap(&run), csv(&run));
        eprintln!(
            "{group}: {} robots, {} samples; MCAP {m} bytes, long CSV {c_} bytes ({:.2}×)",
            run.robots(),
            run.len(),
            m as f64 / c_ as f64
        );
        let mut g = c.benchmark_group(group);
        g.sample_size(10)
            .warm_up_time(Duration::from_secs(1))
            .measurement_time(Duration::from_secs(secs));
        g.bench_function("baseline_long_csv", |b| b.iter(|| csv(black_box(&run))));
        g.bench_function("sdk_protobuf", |b| b.iter(|| mcap(black_box(&run))));
        g.finish();
    }
}

criterion_group!(benches, logs);
criterion_main!(benches);
