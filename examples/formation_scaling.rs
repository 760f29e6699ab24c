//! How the control loop scales with the number of robots: a rigid lattice
//! (`lf_sim::formations::lattice`) at N = 2, 10, 100, 1,000, 10,000, noise on, 60 s of
//! simulated time at T = 0.117 s (513 samples). Three figures per N, in the same run: the
//! `Simulator` alone (measure every robot, both laws on every edge, saturate, integrate: a
//! part); the step with the summary's `Summarizer` on the same thread (closest pair
//! included); and the whole of what `lf run --no-mcap` does per sample, which from
//! `lf_sim::PIPELINE_ROBOTS` robots hands each frame to the summary on a second thread
//! (`lf_sim::simulate_pipelined`), and their ratios to the step. One JSON line per N, medians of
//! `repeats` runs (more for small N, where one run is short).
//!
//!     cargo run --release --example formation_scaling [max_n]
use leader_follower::sim::{
    PIPELINE_ROBOTS, Scenario, Simulator, Summarizer, formations::lattice, simulate_pipelined,
};
use std::time::Instant;

fn scenario(n: usize) -> Scenario {
    // The most nearly square grid with exactly n robots: rows × cols = n.
    let rows = (1..=n)
        .filter(|r| n.is_multiple_of(*r) && r * r <= n)
        .max()
        .unwrap_or(1);
    lattice(rows, n / rows, 0.4)
        .and_then(|f| f.validate())
        .expect("a valid lattice")
}

fn main() {
    let max_n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10_000);
    for n in [2, 10, 100, 1_000, 10_000]
        .into_iter()
        .filter(|&n| n <= max_n)
    {
        let s = scenario(n);
        assert_eq!(s.robots(), n);
        let repeats = (5_000_000 / (n * 513)).clamp(7, 201);
        #[derive(Clone, Copy, PartialEq)]
        enum Mode {
            Step,
            OneThread,
            Whole,
        }
        let median = |mode: Mode| {
            let mut times: Vec<f64> = (0..repeats)
                .map(|seed| {
                    let start = Instant::now();
                    let mut samples = 0;
                    let mut summary = Summarizer::new(&s);
                    if mode == Mode::Whole && n >= PIPELINE_ROBOTS {
                        let consume = |f: &leader_follower::sim::Sample<'_>| {
                            summary.push(f);
                            samples += 1;
                            Ok::<(), ()>(())
                        };
                        let ended = simulate_pipelined(&s, seed as u64, consume, || true);
                        assert!(ended.stop.is_none() && !ended.panicked, "n = {n}");
                    } else {
                        let mut sim = Simulator::new(&s, seed as u64).expect("a valid tree");
                        while let Some(step) = sim.step() {
                            let frame = step.unwrap_or_else(|e| panic!("n = {n}: {e:?}"));
                            if mode != Mode::Step {
                                summary.push(&frame);
                            }
                            samples += 1;
                        }
                    }
                    if mode != Mode::Step {
                        std::hint::black_box(summary.finish(None));
                    }
                    assert_eq!(samples, 513);
                    start.elapsed().as_secs_f64()
                })
                .collect();
            times.sort_by(f64::total_cmp);
            times[times.len() / 2]
        };
        let (step, one_thread, whole) = (
            median(Mode::Step),
            median(Mode::OneThread),
            median(Mode::Whole),
        );
        let rate = |t: f64| (n * 513) as f64 / t;
        println!(
            "{{\"n\": {n}, \"step_robot_samples_per_s\": {:.4e}, \"one_thread_robot_samples_per_s\": {:.4e}, \"whole_robot_samples_per_s\": {:.4e}, \"one_thread_over_step\": {:.3}, \"whole_over_step\": {:.3}, \"ns_per_robot_sample\": {:.1}, \"repeats\": {repeats}}}",
            rate(step),
            rate(one_thread),
            rate(whole),
            step / one_thread,
            step / whole,
            step * 1e9 / (n * 513) as f64
        );
    }
}
