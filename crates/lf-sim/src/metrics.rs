//! The run summary: final errors, settling times, the Theorem 2 and Corollary 4 residuals,
//! and wheel-speed peaks against the limit.

use crate::scenario::Scenario;
use crate::sim::{Run, Sample, Stop};
use lf_core::{FormationKind, Relative, rigid_body_offset};
use std::collections::VecDeque;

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
    /// Per component, the first sample time after which `|e|` stays within
    /// [`SETTLING_TOLERANCE`] to the end; `None` if it is outside at the end.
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

/// Builds a [`Summary`] one sample at a time, in memory bounded by one lap (the CLI streams
/// long runs through it; [`Summary::of`] feeds it a finished run).
#[derive(Debug, Clone)]
pub struct Summarizer {
    kind: FormationKind<f64>,
    window_secs: f64,
    wheel_limit: Option<f64>,
    samples: usize,
    last: Option<Sample>,
    settling: [Option<f64>; 3],
    peaks: [f64; 2],
    saturated: [usize; 2],
    /// `(t, follower in leader frame)` over the last window, rigid body only.
    tail: VecDeque<(f64, [f64; 2])>,
}

impl Summarizer {
    /// Ready for the samples of a run of `scenario`.
    pub fn new(scenario: &Scenario) -> Self {
        let window_secs = scenario.path.lap_secs().unwrap_or(DEFAULT_WINDOW_SECS);
        let rigid = matches!(scenario.formation.kind(), FormationKind::RigidBody { .. });
        let capacity = if rigid {
            (window_secs / scenario.period_secs) as usize + 2
        } else {
            0
        };
        Self {
            kind: *scenario.formation.kind(),
            window_secs,
            wheel_limit: scenario.wheel_limit,
            samples: 0,
            last: None,
            settling: [None; 3],
            peaks: [0.0; 2],
            saturated: [0; 2],
            tail: VecDeque::with_capacity(capacity.min(1 << 20)),
        }
    }

    /// Takes the next sample.
    pub fn push(&mut self, s: &Sample) {
        self.samples += 1;
        // Settled from the first sample of the final run of samples within tolerance.
        for (i, e) in s.error.to_array().iter().enumerate() {
            if let (Some(slot), Some(tol)) = (self.settling.get_mut(i), SETTLING_TOLERANCE.get(i)) {
                if e.abs() > *tol {
                    *slot = None;
                } else if slot.is_none() {
                    *slot = Some(s.t);
                }
            }
        }
        let peak = |w: &[f64; 4]| w.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        self.peaks = [
            self.peaks[0].max(peak(&s.wheels_leader)),
            self.peaks[1].max(peak(&s.wheels_follower)),
        ];
        self.saturated[0] += usize::from(s.saturated_leader);
        self.saturated[1] += usize::from(s.saturated_follower);
        if matches!(self.kind, FormationKind::RigidBody { .. }) {
            self.tail.push_back((s.t, follower_in_leader_frame(s)));
            while self
                .tail
                .front()
                .is_some_and(|(t, _)| *t < s.t - self.window_secs)
            {
                self.tail.pop_front();
            }
        }
        self.last = Some(*s);
    }

    /// The summary of the samples so far; `stop` is why the run ended early, if it did.
    pub fn finish(&self, stop: Option<Stop>) -> Summary {
        let mut summary = Summary {
            samples: self.samples,
            end_secs: self.last.map_or(0.0, |s| s.t),
            final_error: self.last.map_or_else(Relative::default, |s| s.error),
            settling_secs: self.settling,
            window_secs: None,
            rigid_body_spread_mm: None,
            rigid_body_offset_error_mm: None,
            marching_residual_mm: None,
            peak_wheel_leader: self.peaks[0],
            peak_wheel_follower: self.peaks[1],
            wheel_limit: self.wheel_limit,
            saturated_leader: self.saturated[0],
            saturated_follower: self.saturated[1],
            stop,
        };
        let Some(last) = self.last else {
            return summary;
        };
        match self.kind {
            FormationKind::RigidBody { distance, angle } => {
                let n = self.tail.len() as f64;
                let mean = self
                    .tail
                    .iter()
                    .fold([0.0, 0.0], |m, (_, p)| [m[0] + p[0] / n, m[1] + p[1] / n]);
                let spread = self
                    .tail
                    .iter()
                    .map(|(_, p)| (p[0] - mean[0]).hypot(p[1] - mean[1]))
                    .fold(0.0, f64::max);
                let [ox, oy] = rigid_body_offset(distance, angle);
                summary.window_secs = Some(self.window_secs);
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
    /// Summarizes a finished run.
    pub fn of(run: &Run) -> Summary {
        let mut summarizer = Summarizer::new(&run.scenario);
        for s in &run.samples {
            summarizer.push(s);
        }
        summarizer.finish(run.stop)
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

#[cfg(test)]
mod tests {
    use super::*;
    use lf_core::{Pose, Twist};

    fn sample(t: f64, e_d: f64) -> Sample {
        let p = Pose::default();
        Sample {
            t,
            leader: Pose::new(0.35, 0.0, 0.0),
            follower: p,
            measured_leader: p,
            measured_follower: p,
            leader_target: p,
            eta: Relative::default(),
            eta_ref: Relative::default(),
            error: Relative::new(e_d, 0.0, 0.0),
            u_leader: Twist::default(),
            u_follower: Twist::default(),
            wheels_leader: [1.0, -3.0, 2.0, 0.0],
            wheels_follower: [0.0; 4],
            saturated_leader: t > 1.5,
            saturated_follower: false,
        }
    }

    #[test]
    fn settling_is_the_start_of_the_final_stretch_within_tolerance() {
        let scenario = Scenario::builtin("experiment1").unwrap().unwrap();
        let run = |errors: &[f64]| {
            let mut s = Summarizer::new(&scenario);
            for (k, e) in errors.iter().enumerate() {
                s.push(&sample(k as f64, *e));
            }
            s.finish(None)
        };
        // Within 1 cm from t = 0 on: settled at the first sample.
        assert_eq!(run(&[0.0, 0.001, 0.0]).settling_secs[0], Some(0.0));
        // Out, in, out, in, in: settled at t = 3, the start of the final stretch.
        assert_eq!(run(&[0.5, 0.0, 0.02, 0.0, 0.0]).settling_secs[0], Some(3.0));
        // Out at the end: not settled.
        assert_eq!(run(&[0.0, 0.0, 0.02]).settling_secs[0], None);
        let s = run(&[0.0, 0.0, 0.0]);
        assert_eq!(
            (s.peak_wheel_leader, s.saturated_leader, s.samples),
            (3.0, 1, 3)
        );
        // The follower sits 0.35 m behind the leader on its x axis: Theorem 2's ᾱ = 0 target.
        assert!(
            s.rigid_body_offset_error_mm.unwrap() < 1e-9 && s.rigid_body_spread_mm.unwrap() < 1e-9
        );
    }
}
