//! Instruction counts of the follower law against its baselines, for a comparison that the
//! shared, noisy machine cannot disturb: run it under callgrind and read each `run_*`
//! function's inclusive count (`benches/callgrind.sh` does both). Run natively, it prints the
//! best wall time of each, with inputs that change from call to call.
//!
//!     valgrind --tool=callgrind target/release/examples/control_cost

#[path = "../benches/support/baselines.rs"]
mod baselines;

use leader_follower::core::{Follower, Gains, Pose, Reference, Twist};
use std::hint::black_box;

/// Calls of each variant per repeat.
pub const CALLS: u32 = 100_000;
/// Repeats of each variant (the best wall time is printed; callgrind counts all of them).
pub const REPEATS: u32 = 5;

fn inputs(k: u32) -> (Pose<f64>, Pose<f64>, Twist<f64>, Reference<f64>) {
    baselines::inputs(f64::from(k % 97) * 1e-4)
}

/// One `#[inline(never)]` loop of `CALLS` calls per variant, so that callgrind names each.
macro_rules! harness {
    ($name:ident($($arg:ident: $ty:ty),*), |$l:ident, $f:ident, $u:ident, $r:ident| $call:expr) => {
        #[inline(never)]
        fn $name($($arg: $ty),*) -> f64 {
            (0..CALLS)
                .map(|k| {
                    let ($l, $f, $u, $r) = inputs(k);
                    let ($l, $f, $u, $r) = (black_box(&$l), black_box(&$f), black_box(&$u), black_box(&$r));
                    $call.map_or(0.0, |t: Twist<f64>| t.vx)
                })
                .sum()
        }
    };
}

harness!(run_closed_form(law: &Follower<f64>), |l, f, u, r| law.control(l, f, u, r).ok());
harness!(run_baseline_direct_transcription(k: [f64; 3]), |l, f, u, r| {
    baselines::direct_transcription(l, f, u, r, k)
});
harness!(run_baseline_shared_trig_general_inverse(k: [f64; 3]), |l, f, u, r| {
    baselines::shared_trig_general_inverse(l, f, u, r, k)
});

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
    // Under callgrind the counts are what to read; natively, the best of five wall times.
    let time = |f: &dyn Fn() -> f64| {
        (0..REPEATS)
            .map(|_| {
                let start = std::time::Instant::now();
                black_box(f());
                start.elapsed().as_secs_f64() * 1e9 / f64::from(CALLS)
            })
            .fold(f64::INFINITY, f64::min)
    };
    let rows: [(&str, &dyn Fn() -> f64); 4] = [
        ("closed_form", &|| run_closed_form(&law)),
        ("baseline_direct_transcription", &|| {
            run_baseline_direct_transcription(k)
        }),
        ("baseline_shared_trig_general_inverse", &|| {
            run_baseline_shared_trig_general_inverse(k)
        }),
        ("inputs_only", &run_inputs_only),
    ];
    for (name, f) in rows {
        println!(
            "{name:<40} {:6.1} ns/call (best of {REPEATS} × {CALLS})",
            time(f)
        );
    }
}
