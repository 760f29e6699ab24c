//! Instruction counts of the follower law against its baselines, for a comparison that the
//! shared, noisy machine cannot disturb: run it under callgrind and read each `run_*`
//! function's inclusive count (`benches/callgrind.sh` does both).
//!
//!     valgrind --tool=callgrind target/release/examples/control_cost

#[path = "../benches/support/baselines.rs"]
mod baselines;

use leader_follower::core::{Follower, Gains, Pose, Reference, Twist};
use std::hint::black_box;

/// Calls of each variant.
pub const CALLS: u32 = 100_000;

fn inputs(k: u32) -> (Pose<f64>, Pose<f64>, Twist<f64>, Reference<f64>) {
    baselines::inputs(f64::from(k % 97) * 1e-4)
}

#[inline(never)]
fn run_closed_form(law: &Follower<f64>) -> f64 {
    (0..CALLS)
        .map(|k| {
            let (l, f, u, r) = inputs(k);
            law.control(black_box(&l), black_box(&f), black_box(&u), black_box(&r))
                .map_or(0.0, |t| t.vx)
        })
        .sum()
}

#[inline(never)]
fn run_baseline_direct_transcription(k: [f64; 3]) -> f64 {
    (0..CALLS)
        .map(|i| {
            let (l, f, u, r) = inputs(i);
            baselines::direct_transcription(
                black_box(&l),
                black_box(&f),
                black_box(&u),
                black_box(&r),
                k,
            )
            .map_or(0.0, |t| t.vx)
        })
        .sum()
}

#[inline(never)]
fn run_baseline_shared_trig_general_inverse(k: [f64; 3]) -> f64 {
    (0..CALLS)
        .map(|i| {
            let (l, f, u, r) = inputs(i);
            baselines::shared_trig_general_inverse(
                black_box(&l),
                black_box(&f),
                black_box(&u),
                black_box(&r),
                k,
            )
            .map_or(0.0, |t| t.vx)
        })
        .sum()
}

#[inline(never)]
fn run_inputs_only() -> f64 {
    (0..CALLS)
        .map(|k| {
            let (l, f, u, r) = inputs(k);
            black_box((l, f, u, r)).0.x
        })
        .sum()
}

fn main() {
    let k = [0.4, 0.07, 0.07];
    let Ok(law) = Gains::new(k[0], k[1], k[2]).and_then(|g| Follower::new(g, 0.05)) else {
        return;
    };
    let sums = [
        run_closed_form(&law),
        run_baseline_direct_transcription(k),
        run_baseline_shared_trig_general_inverse(k),
        run_inputs_only(),
    ];
    println!("{CALLS} calls each; checksums {sums:?}");
}
