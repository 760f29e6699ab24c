//! The Rust side of `benches/python/bench_simulate.py`: `lf_sim::simulate` of experiment 1
//! (noise on and off), the run that `lf.simulate` wraps, timed in this process; one JSON line
//! of medians in microseconds, for the script to print beside its own figures and the ratio.
//!
//!     cargo run --release --example simulate_timing [repeats]
use leader_follower::sim::{RunOptions, Scenario, simulate};
use std::time::Instant;

fn median_us(repeats: usize, mut f: impl FnMut()) -> f64 {
    f(); // warm up
    let mut times: Vec<f64> = (0..repeats)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn main() {
    let repeats: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(300)
        .max(1);
    let noisy = Scenario::load("experiment1").expect("a built-in");
    let quiet = noisy
        .configured(&RunOptions {
            noise: false,
            ..RunOptions::default()
        })
        .expect("noise off is valid");
    let on = median_us(repeats, || {
        std::hint::black_box(simulate(&noisy, 0));
    });
    let off = median_us(repeats, || {
        std::hint::black_box(simulate(&quiet, 0));
    });
    println!("{{\"noise_on_us\": {on:.2}, \"noise_off_us\": {off:.2}, \"repeats\": {repeats}}}");
}
