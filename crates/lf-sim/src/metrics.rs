//! The run summary: final errors, settling times, the Theorem 2 and Corollary 4 residuals,
//! and wheel-speed peaks against the limit.

use crate::sim::{Run, Sample, Stop};
use lf_core::{FormationKind, Relative, rigid_body_offset};

/// Settling tolerances for `[e_d, e_α, e_θ]` (m, rad, rad): 1 cm and about 2.9°.
pub const SETTLING_TOLERANCE: [f64; 3] = [0.01, 0.05, 0.05];

/// Window for the rigid-body spread when the path has no lap time (a line), s.
const DEFAULT_WINDOW_SECS: f64 = 20.0;

/// What `lf run` prints, and what Python's run object carries.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Samples recorded.
    pub samples: usize,
    /// Time of the last sample, s.
    pub end_secs: f64,
    /// `e` at the last sample.
    pub final_error: Relative<f64>,
    /// Per component, the first time after which `|e|` stays within [`SETTLING_TOLERANCE`];
    /// `None` if it is outside at the end.
    pub settling_secs: [Option<f64>; 3],
    /// Rigid body: the window of the two statistics below, s (the last lap).
    pub window_secs: Option<f64>,
    /// Rigid body: largest distance of the follower's position in the leader's frame from its
    /// mean over the window, mm (the Theorem 2 residual).
    pub rigid_body_spread_mm: Option<f64>,
    /// Rigid body: distance of that mean from `[−d̄ cos ᾱ, d̄ sin ᾱ]`, mm.
    pub rigid_body_offset_error_mm: Option<f64>,
    /// Marching: distance of the follower from `(x_L − d̄, y_L)` at the end, mm.
    pub marching_residual_mm: Option<f64>,
    /// Largest wheel speed of the leader, rad/s.
    pub peak_wheel_leader: f64,
    /// Largest wheel speed of the follower, rad/s.
    pub peak_wheel_follower: f64,
    /// The limit, rad/s, if saturation is on.
    pub wheel_limit: Option<f64>,
    /// Samples in which the leader's twist was scaled.
    pub saturated_leader: usize,
    /// Samples in which the follower's twist was scaled.
    pub saturated_follower: usize,
    /// Why the run ended early, if it did.
    pub stop: Option<Stop>,
}

/// The follower's position in the leader's frame, `R(θ_L)ᵀ (p_F − p_L)`, true poses, m.
pub fn follower_in_leader_frame(s: &Sample) -> [f64; 2] {
    let (dx, dy) = (s.follower.x - s.leader.x, s.follower.y - s.leader.y);
    let (sin, cos) = s.leader.theta.sin_cos();
    [cos * dx + sin * dy, -sin * dx + cos * dy]
}

/// Per component, the first sample time after which `|e| ≤ tolerance` holds to the end.
pub fn settling_times(samples: &[Sample], tolerance: [f64; 3]) -> [Option<f64>; 3] {
    let mut out = [None; 3];
    for (i, slot) in out.iter_mut().enumerate() {
        let outside = |s: &Sample| {
            s.error
                .to_array()
                .get(i)
                .is_none_or(|e| e.abs() > tolerance[i])
        };
        *slot = match samples.iter().rposition(outside) {
            None => samples.first().map(|s| s.t),
            Some(last) => samples.get(last + 1).map(|s| s.t),
        };
    }
    out
}

fn peak(samples: &[Sample], wheels: impl Fn(&Sample) -> [f64; 4]) -> f64 {
    samples
        .iter()
        .flat_map(wheels)
        .fold(0.0, |m, w| m.max(w.abs()))
}

impl Summary {
    /// Summarizes a run.
    pub fn of(run: &Run) -> Summary {
        let samples = &run.samples;
        let last = samples.last();
        let scenario = &run.scenario;
        let mut summary = Summary {
            samples: samples.len(),
            end_secs: last.map_or(0.0, |s| s.t),
            final_error: last.map_or_else(Relative::default, |s| s.error),
            settling_secs: settling_times(samples, SETTLING_TOLERANCE),
            window_secs: None,
            rigid_body_spread_mm: None,
            rigid_body_offset_error_mm: None,
            marching_residual_mm: None,
            peak_wheel_leader: peak(samples, |s| s.wheels_leader),
            peak_wheel_follower: peak(samples, |s| s.wheels_follower),
            wheel_limit: scenario.wheel_limit,
            saturated_leader: samples.iter().filter(|s| s.saturated_leader).count(),
            saturated_follower: samples.iter().filter(|s| s.saturated_follower).count(),
            stop: run.stop,
        };
        let Some(last) = last else { return summary };
        match *scenario.formation.kind() {
            FormationKind::RigidBody { distance, angle } => {
                let window = scenario.path.lap_secs().unwrap_or(DEFAULT_WINDOW_SECS);
                let tail: Vec<[f64; 2]> = samples
                    .iter()
                    .filter(|s| s.t >= last.t - window)
                    .map(follower_in_leader_frame)
                    .collect();
                let n = tail.len() as f64;
                let mean = tail
                    .iter()
                    .fold([0.0, 0.0], |m, p| [m[0] + p[0] / n, m[1] + p[1] / n]);
                let spread = tail
                    .iter()
                    .map(|p| (p[0] - mean[0]).hypot(p[1] - mean[1]))
                    .fold(0.0, f64::max);
                let [ox, oy] = rigid_body_offset(distance, angle);
                summary.window_secs = Some(window);
                summary.rigid_body_spread_mm = Some(spread * 1e3);
                summary.rigid_body_offset_error_mm = Some((mean[0] - ox).hypot(mean[1] - oy) * 1e3);
            }
            FormationKind::Marching { distance } => {
                let residual = (last.follower.x - (last.leader.x - distance))
                    .hypot(last.follower.y - last.leader.y);
                summary.marching_residual_mm = Some(residual * 1e3);
            }
            FormationKind::Flexible { .. } => {}
        }
        summary
    }
}

impl Summary {
    /// The summary as JSON (the MCAP's `summary` metadata and Python's `Run.summary`).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "samples": self.samples,
            "end_secs": self.end_secs,
            "final_error": self.final_error.to_array(),
            "settling_secs": self.settling_secs,
            "settling_tolerance": SETTLING_TOLERANCE,
            "window_secs": self.window_secs,
            "rigid_body_spread_mm": self.rigid_body_spread_mm,
            "rigid_body_offset_error_mm": self.rigid_body_offset_error_mm,
            "marching_residual_mm": self.marching_residual_mm,
            "peak_wheel_leader": self.peak_wheel_leader,
            "peak_wheel_follower": self.peak_wheel_follower,
            "wheel_limit": self.wheel_limit,
            "saturated_leader": self.saturated_leader,
            "saturated_follower": self.saturated_follower,
            "stop": self.stop.map(|s| s.to_string()),
        })
    }
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let e = self.final_error;
        writeln!(
            f,
            "samples           {} (t = 0 … {:.3} s)",
            self.samples, self.end_secs
        )?;
        writeln!(
            f,
            "final error       e_d = {:+.6} m, e_alpha = {:+.6} rad, e_theta = {:+.6} rad",
            e.distance, e.alpha, e.theta_f
        )?;
        let settle = |v: Option<f64>| v.map_or("not settled".to_string(), |t| format!("{t:.2} s"));
        writeln!(
            f,
            "settling          e_d {} (|e| ≤ {} m), e_alpha {} (≤ {} rad), e_theta {} (≤ {} rad)",
            settle(self.settling_secs[0]),
            SETTLING_TOLERANCE[0],
            settle(self.settling_secs[1]),
            SETTLING_TOLERANCE[1],
            settle(self.settling_secs[2]),
            SETTLING_TOLERANCE[2]
        )?;
        if let (Some(spread), Some(offset), Some(w)) = (
            self.rigid_body_spread_mm,
            self.rigid_body_offset_error_mm,
            self.window_secs,
        ) {
            writeln!(
                f,
                "theorem 2         follower in leader frame over the last {w:.1} s: spread {spread:.4} mm, mean off target {offset:.4} mm"
            )?;
        }
        if let Some(r) = self.marching_residual_mm {
            writeln!(
                f,
                "corollary 4       follower from (x_L − d̄, y_L) at the end: {r:.4} mm"
            )?;
        }
        let limit = self
            .wheel_limit
            .map_or("no limit".to_string(), |l| format!("limit {l:.2} rad/s"));
        writeln!(
            f,
            "wheels            peak leader {:.2} rad/s, follower {:.2} rad/s ({limit}); saturated samples: leader {}, follower {}",
            self.peak_wheel_leader,
            self.peak_wheel_follower,
            self.saturated_leader,
            self.saturated_follower
        )?;
        if let Some(stop) = &self.stop {
            writeln!(f, "stopped early     {stop}")?;
        }
        Ok(())
    }
}
