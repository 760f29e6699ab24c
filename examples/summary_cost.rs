//! What the run summary costs a sample (`Summarizer::push` and `finish`, what `lf run` runs on
//! its second thread), apart from the step: one noisy run of the scenario is recorded first,
//! then summarized `repeats` times from its frames. Experiment 1 (two robots) and rigid
//! lattices of 1,000 and 10,000 robots; one JSON line each, medians in nanoseconds an
//! edge-sample (the N − 1 edges of a sample; experiment 1 has one).
//!
//!     cargo run --release --example summary_cost [repeats]
use leader_follower::sim::{OwnedSample, Scenario, Simulator, Summarizer, formations::lattice};
use std::time::Instant;

fn main() {
    let repeats: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(5)
        .max(1);
    let grid = |rows, cols| {
        lattice(rows, cols, 0.4)
            .and_then(|f| f.validate())
            .expect("a valid lattice")
    };
    let cases = [
        (
            "experiment1",
            Scenario::load("experiment1").expect("a built-in"),
        ),
        ("lattice 1,000", grid(25, 40)),
        ("lattice 10,000", grid(100, 100)),
    ];
    for (name, s) in cases {
        let mut frames = Vec::new();
        let mut sim = Simulator::new(&s, 0).expect("a valid tree");
        let mut out = OwnedSample::default();
        while let Some(step) = sim.step_into(&mut out) {
            step.expect("the run goes to its end");
            frames.push(out.clone());
        }
        // Experiment 1 is short: more passes, so that each timing is of milliseconds.
        let passes = (2_000_000 / (frames.len() * s.robots())).max(1);
        let mut times: Vec<f64> = (0..repeats)
            .map(|_| {
                let start = Instant::now();
                for _ in 0..passes {
                    let mut summary = Summarizer::new(&s);
                    for f in &frames {
                        summary.push(&f.sample());
                    }
                    std::hint::black_box(summary.finish(None));
                }
                start.elapsed().as_secs_f64()
            })
            .collect();
        times.sort_by(f64::total_cmp);
        let per = (passes * frames.len() * (s.robots() - 1).max(1)) as f64;
        println!(
            "{{\"scenario\": \"{name}\", \"robots\": {}, \"samples\": {}, \"ns_per_edge_sample\": {:.1}, \"repeats\": {repeats}}}",
            s.robots(),
            frames.len(),
            times[times.len() / 2] * 1e9 / per
        );
    }
}
