//! Tail latency of the closed loop: 10⁶ samples (leader law, reference, follower law, both
//! saturations, both exact pose updates) timed one by one with `Instant`, reporting p50, p99,
//! p99.9 and max in ns and as a fraction of the paper's 117 ms period, and counting heap
//! allocations during the timed loop (there must be none).
//!
//!     cargo run --release --example latency [-- SAMPLES]
use leader_follower::core::{
    AX12W_NO_LOAD_SPEED, Circle, Follower, Formation, Gains, Leader, LeaderGains, Mecanum, Pose,
    Trajectory,
};
use std::hint::black_box;
use std::process::ExitCode;
use std::time::Instant;

#[global_allocator]
static GLOBAL: lf_testkit::Counting = lf_testkit::Counting;

const PERIOD_SECS: f64 = 0.117;

fn main() -> ExitCode {
    let samples: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1_000_000);
    let leader_law = Leader::new(LeaderGains::paper());
    let Ok(follower_law) = Follower::new(Gains::paper(), 0.05) else {
        return ExitCode::FAILURE;
    };
    let Ok(formation) = Formation::rigid_body(0.35, 0.0) else {
        return ExitCode::FAILURE;
    };
    let (path, base) = (Circle::paper(), Mecanum::paper());
    let mut leader = Pose::new(0.460, -0.027, -0.3909);
    let mut follower = Pose::new(0.349, -0.297, -0.7115);
    let mut nanos: Vec<u32> = Vec::with_capacity(samples);

    let before = lf_testkit::allocations();
    for k in 0..samples {
        let start = Instant::now();
        let t = k as f64 * PERIOD_SECS;
        let step = (|| {
            let u_l = base
                .saturate(
                    &leader_law.control(&leader, &path.sample(t))?,
                    AX12W_NO_LOAD_SPEED,
                )?
                .twist;
            let r = formation.reference(t, leader.theta, u_l.omega);
            let u_f = base
                .saturate(
                    &follower_law.control(&leader, &follower, &u_l, &r)?,
                    AX12W_NO_LOAD_SPEED,
                )?
                .twist;
            Ok::<_, leader_follower::core::Error>((
                leader.advance(&u_l, PERIOD_SECS),
                follower.advance(&u_f, PERIOD_SECS),
            ))
        })();
        let elapsed = start.elapsed();
        match black_box(step) {
            Ok((l, f)) => (leader, follower) = (l, f),
            Err(e) => {
                eprintln!("latency: the loop stopped at sample {k}: {e}");
                return ExitCode::FAILURE;
            }
        }
        nanos.push(u32::try_from(elapsed.as_nanos()).unwrap_or(u32::MAX));
    }
    let allocations = lf_testkit::allocations() - before;

    nanos.sort_unstable();
    let pick = |q: f64| nanos[((nanos.len() as f64 - 1.0) * q).round() as usize];
    let period_ns = PERIOD_SECS * 1e9;
    println!("closed-loop samples timed one by one: {samples}");
    println!("{:>8} {:>10} {:>16}", "", "ns", "of 117 ms period");
    for (name, v) in [
        ("p50", pick(0.5)),
        ("p99", pick(0.99)),
        ("p99.9", pick(0.999)),
        ("max", pick(1.0)),
    ] {
        println!("{name:>8} {v:>10} {:>16.3e}", f64::from(v) / period_ns);
    }
    println!("heap allocations in the timed loop: {allocations}");
    let d = (leader.x - follower.x).hypot(leader.y - follower.y);
    println!("final distance {d:.6} m (d* = 0.35 m)");
    if allocations == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
