//! What the latency examples (`drive_latency.rs`, `ros2_latency.rs`) share: their `--secs S`
//! argument and the marching chain they drive.

use lf_sim::{Scenario, formations};

/// The value of `--secs S` on the command line, or `default`.
pub fn secs_arg(default: f64) -> f64 {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == "--secs")
        .and_then(|i| args.get(i + 1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// A marching chain of `n` robots 0.4 m apart, sampled every `period_secs` for
/// `duration_secs`.
pub fn marching_chain(
    name: &str,
    n: usize,
    period_secs: f64,
    duration_secs: f64,
) -> Result<Scenario, Box<dyn std::error::Error>> {
    let edges = formations::chain(n, 0.4, true, formations::MARCHING_GAINS);
    let scenario = formations::from_edges(
        name,
        lf_sim::TrajectoryFile::default(),
        None,
        &edges,
        [0.0, 0.0],
    )?
    .validate()?
    .with(|f| {
        f.period_secs = period_secs;
        f.duration_secs = duration_secs;
        Ok(())
    })?;
    Ok(scenario)
}
