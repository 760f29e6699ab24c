//! A summary's outputs: the text `lf run` prints and the JSON of the MCAP's metadata and of
//! Python's `Run.summary`.

use super::summary::{EdgeSummary, SETTLING_TOLERANCE, Summary};
use serde::Serialize;

/// The summary as its JSON says it (keys sorted by `serde_json`'s map, as before).
#[derive(Serialize)]
struct Json<'a> {
    samples: usize,
    end_secs: f64,
    final_error: Option<[f64; 3]>,
    settling_secs: Option<[Option<f64>; 3]>,
    measured_final_error: Option<[f64; 3]>,
    measured_settling_secs: Option<[Option<f64>; 3]>,
    noise: Option<NoiseJson>,
    settling_tolerance: [f64; 3],
    window_secs: Option<f64>,
    rigid_body_spread_mm: Option<f64>,
    rigid_body_offset_error_mm: Option<f64>,
    marching_residual_mm: Option<f64>,
    peak_wheel_leader: Option<f64>,
    peak_wheel_follower: Option<f64>,
    wheel_limit: Option<f64>,
    saturated_leader: Option<usize>,
    saturated_follower: Option<usize>,
    robots: &'a [String],
    edges: Vec<EdgeJson<'a>>,
    worst_final_error: [f64; 3],
    worst_settling_secs: [Option<f64>; 3],
    edges_settled: usize,
    worst_rigid_body_spread_mm: Option<f64>,
    worst_marching_residual_mm: Option<f64>,
    peak_wheel: &'a [f64],
    saturated: &'a [usize],
    formation_spread_mm: Option<f64>,
    formation_spread_robot: Option<&'a str>,
    closest_approach: Option<ApproachJson<'a>>,
    stop: Option<String>,
    interrupted: Option<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    safety: Option<SafetyJson>,
}

#[derive(Serialize)]
struct NoiseJson {
    rms: [f64; 3],
    p95: [f64; 3],
    count: usize,
}

#[derive(Serialize)]
struct EdgeJson<'a> {
    robot: &'a str,
    final_error: [f64; 3],
    settling_secs: [Option<f64>; 3],
    measured_final_error: [f64; 3],
    measured_settling_secs: [Option<f64>; 3],
    rigid_body_spread_mm: Option<f64>,
    rigid_body_offset_error_mm: Option<f64>,
    marching_residual_mm: Option<f64>,
}

#[derive(Serialize)]
struct ApproachJson<'a> {
    distance_m: f64,
    robots: [&'a str; 2],
    t: f64,
}

#[derive(Serialize)]
struct SafetyJson {
    active_samples: usize,
    separation_m: f64,
    margin_m: f64,
    closest_approach_m: Option<f64>,
    deadlocks: usize,
    breaking_samples: usize,
}

impl Summary {
    /// The summary as JSON (the MCAP's `summary` metadata and Python's `Run.summary`). The
    /// keys of the two-robot summary (`final_error`, `settling_secs`, …, `peak_wheel_leader`,
    /// `saturated_follower`) are the pair's, `null` for a formation of more robots; `robots`,
    /// `edges` (one object per follower), `worst_final_error`, `worst_settling_secs` (per
    /// component over the edges, `null` if one never settled), `edges_settled`,
    /// `worst_rigid_body_spread_mm`, `worst_marching_residual_mm`, `formation_spread_mm`,
    /// `closest_approach`, `peak_wheel` and `saturated` (per robot) describe any formation.
    pub fn to_json(&self) -> serde_json::Value {
        // A value that cannot fail to serialize: every field is a number, a string, a list or
        // an option of them (NaN becomes null, as `serde_json` writes it).
        serde_json::to_value(self.json()).unwrap_or(serde_json::Value::Null)
    }

    /// The JSON's view of the summary.
    fn json(&self) -> Json<'_> {
        // The pair's keys describe the paper's pair only; a formation's are its own.
        let pair = self.names.len() == 2;
        let first = self.first_edge().filter(|_| pair);
        let worst = self.worst();
        Json {
            samples: self.samples,
            end_secs: self.end_secs,
            final_error: first.map(|e| e.final_error.to_array()),
            settling_secs: first.map(|e| e.settling_secs),
            measured_final_error: first.map(|e| e.measured_final_error.to_array()),
            measured_settling_secs: first.map(|e| e.measured_settling_secs),
            noise: self.noise.map(|n| NoiseJson {
                rms: n.rms,
                p95: n.p95,
                count: n.count,
            }),
            settling_tolerance: SETTLING_TOLERANCE,
            window_secs: self.window_secs,
            rigid_body_spread_mm: first.and_then(|e| e.rigid_body_spread_mm),
            rigid_body_offset_error_mm: first.and_then(|e| e.rigid_body_offset_error_mm),
            marching_residual_mm: first.and_then(|e| e.marching_residual_mm),
            peak_wheel_leader: self.peak_wheel.first().copied().filter(|_| pair),
            peak_wheel_follower: self.peak_wheel.get(1).copied().filter(|_| pair),
            wheel_limit: self.wheel_limit,
            saturated_leader: self.saturated.first().copied().filter(|_| pair),
            saturated_follower: self.saturated.get(1).copied().filter(|_| pair),
            robots: &self.names,
            edges: self.edges.iter().map(|e| self.edge_json(e)).collect(),
            worst_final_error: worst.final_error,
            worst_settling_secs: worst.settling_secs,
            edges_settled: worst.edges_settled,
            worst_rigid_body_spread_mm: worst.rigid_body_spread_mm.map(|(s, _)| s),
            worst_marching_residual_mm: worst.marching_residual_mm.map(|(s, _)| s),
            peak_wheel: &self.peak_wheel,
            saturated: &self.saturated,
            formation_spread_mm: self.formation_spread_mm.map(|(s, _)| s),
            formation_spread_robot: self.formation_spread_mm.map(|(_, i)| self.name(i)),
            closest_approach: self.closest.map(|c| ApproachJson {
                distance_m: c.distance,
                robots: [self.name(c.pair.0), self.name(c.pair.1)],
                t: c.t,
            }),
            stop: self.stop.as_ref().map(|s| s.to_string()),
            interrupted: self.interrupted,
            // Only with `[safety]`: every other run's summary keeps its keys.
            safety: self.safety.map(|s| SafetyJson {
                active_samples: s.active_samples,
                separation_m: s.separation,
                margin_m: s.margin,
                closest_approach_m: self.closest.map(|c| c.distance),
                deadlocks: s.deadlocks,
                breaking_samples: s.breaking_samples,
            }),
        }
    }

    fn edge_json<'a>(&'a self, e: &'a EdgeSummary) -> EdgeJson<'a> {
        EdgeJson {
            robot: self.name(e.robot),
            final_error: e.final_error.to_array(),
            settling_secs: e.settling_secs,
            measured_final_error: e.measured_final_error.to_array(),
            measured_settling_secs: e.measured_settling_secs,
            rigid_body_spread_mm: e.rigid_body_spread_mm,
            rigid_body_offset_error_mm: e.rigid_body_offset_error_mm,
            marching_residual_mm: e.marching_residual_mm,
        }
    }

    /// Writes the summary; `verbose` lists every edge of a large formation.
    pub fn write(&self, f: &mut impl std::fmt::Write, verbose: bool) -> std::fmt::Result {
        writeln!(
            f,
            "samples           {} (t = 0 … {:.3} s)",
            self.samples, self.end_secs
        )?;
        if self.names.len() == 2 {
            if let Some(e) = self.first_edge() {
                self.write_pair(f, e)?;
            }
        } else {
            self.write_edges(f, verbose)?;
        }
        if let Some(n) = &self.noise
            // Noise off leaves the two formulas' last bits (below 1e-12): nothing to report.
            && n.rms.iter().any(|r| *r > 1e-12)
        {
            writeln!(
                f,
                "noise             measured − true error: e_d RMS {:.2} mm, p95 {:.2} mm; e_alpha RMS {:.2} mrad, p95 {:.2} mrad; e_theta RMS {:.2} mrad, p95 {:.2} mrad",
                n.rms[0] * 1e3,
                n.p95[0] * 1e3,
                n.rms[1] * 1e3,
                n.p95[1] * 1e3,
                n.rms[2] * 1e3,
                n.p95[2] * 1e3
            )?;
        }
        if let Some(c) = &self.closest {
            writeln!(
                f,
                "closest approach  {:.4} m between {} and {} at t = {:.2} s (any two robots, {})",
                c.distance,
                self.name(c.pair.0),
                self.name(c.pair.1),
                c.t,
                self.poses
            )?;
        }
        self.write_safety(f)?;
        self.write_wheels(f)?;
        if let Some(stop) = &self.stop {
            writeln!(f, "stopped early     {stop}")?;
        }
        if let Some(signal) = self.interrupted {
            writeln!(
                f,
                "interrupted       by {signal} after {} samples (t = {:.3} s); the logs hold them all",
                self.samples, self.end_secs
            )?;
        }
        Ok(())
    }

    /// The safety filter's lines, with `[safety]`.
    fn write_safety(&self, f: &mut impl std::fmt::Write) -> std::fmt::Result {
        if let Some(s) = &self.safety {
            writeln!(
                f,
                "safety: active in {} samples, closest approach {} m (separation {} m)",
                s.active_samples,
                self.closest
                    .map_or("-".to_string(), |c| format!("{:.4}", c.distance)),
                s.separation
            )?;
            if s.deadlocks > 0 {
                writeln!(
                    f,
                    "deadlocks         {} declared (a robot held still against its law for {} s); {}",
                    s.deadlocks,
                    lf_core::safety::Deadlock::DETECT_SECS,
                    if s.breaking_samples > 0 {
                        format!("broken by keeping right in {} samples", s.breaking_samples)
                    } else {
                        "waited (deadlock = \"wait\")".to_string()
                    }
                )?;
            }
        }
        Ok(())
    }

    /// The wheels' line: their peak speeds and saturated samples.
    fn write_wheels(&self, f: &mut impl std::fmt::Write) -> std::fmt::Result {
        let limit = self
            .wheel_limit
            .map_or("no limit".to_string(), |l| format!("limit {l:.2} rad/s"));
        if self.names.len() == 2 {
            writeln!(
                f,
                "wheels            peak leader {:.2} rad/s, follower {:.2} rad/s ({limit}); saturated samples: leader {}, follower {}",
                self.peak_wheel.first().unwrap_or(&0.0),
                self.peak_wheel.get(1).unwrap_or(&0.0),
                self.saturated.first().unwrap_or(&0),
                self.saturated.get(1).unwrap_or(&0)
            )?;
        } else {
            let (peak, who) = self
                .peak_wheel
                .iter()
                .enumerate()
                .fold((0.0_f64, 0), |m, (i, p)| if *p > m.0 { (*p, i) } else { m });
            let saturated: usize = self.saturated.iter().sum();
            let robots_saturated = self.saturated.iter().filter(|c| **c > 0).count();
            writeln!(
                f,
                "wheels            peak {peak:.2} rad/s ({}) ({limit}); saturated samples: {saturated} over {robots_saturated} of {} robots",
                self.name(who),
                self.names.len()
            )?;
        }
        Ok(())
    }

    fn write_pair(&self, f: &mut impl std::fmt::Write, e: &EdgeSummary) -> std::fmt::Result {
        let (r, m) = (e.final_error, e.measured_final_error);
        writeln!(
            f,
            "final error       {}: e_d = {:+.6} m, e_alpha = {:+.6} rad, e_theta = {:+.6} rad",
            self.poses, r.distance, r.alpha, r.theta_f
        )?;
        writeln!(
            f,
            "                  measured (what the law used): e_d = {:+.6} m, e_alpha = {:+.6} rad, e_theta = {:+.6} rad",
            m.distance, m.alpha, m.theta_f
        )?;
        let settle = |v: Option<f64>| v.map_or("not settled".to_string(), |t| format!("{t:.2} s"));
        writeln!(
            f,
            "settling          {}: e_d {} (|e| ≤ {} m), e_alpha {} (≤ {} rad), e_theta {} (≤ {} rad)",
            self.poses,
            settle(e.settling_secs[0]),
            SETTLING_TOLERANCE[0],
            settle(e.settling_secs[1]),
            SETTLING_TOLERANCE[1],
            settle(e.settling_secs[2]),
            SETTLING_TOLERANCE[2]
        )?;
        if let (Some(spread), Some(offset), Some(w)) = (
            e.rigid_body_spread_mm,
            e.rigid_body_offset_error_mm,
            self.window_secs,
        ) {
            writeln!(
                f,
                "theorem 2         {}: follower in leader frame over the last {w:.1} s: spread {spread:.4} mm, mean off target {offset:.4} mm",
                self.poses
            )?;
        }
        if let Some(r) = e.marching_residual_mm {
            writeln!(
                f,
                "corollary 4       {}: follower from (x_L − d̄, y_L) at the end: {r:.4} mm",
                self.poses
            )?;
        }
        Ok(())
    }

    fn write_edges(&self, f: &mut impl std::fmt::Write, verbose: bool) -> std::fmt::Result {
        const WORST: usize = 5;
        let settle = |v: Option<f64>| v.map_or("never".to_string(), |t| format!("{t:.2}"));
        let worst_settling = |e: &EdgeSummary| {
            e.settling_secs
                .iter()
                .map(|s| s.unwrap_or(f64::INFINITY))
                .fold(0.0, f64::max)
        };
        let mut order: Vec<&EdgeSummary> = self.edges.iter().collect();
        order.sort_by(|a, b| worst_settling(b).total_cmp(&worst_settling(a)));
        let shown = if verbose {
            order.len()
        } else {
            WORST.min(order.len())
        };
        writeln!(
            f,
            "formation         {} robots, {} edges; {}",
            self.names.len(),
            self.edges.len(),
            if shown < order.len() {
                format!("the {shown} slowest to settle (--verbose for all)")
            } else {
                "every edge".to_string()
            }
        )?;
        writeln!(
            f,
            "  {:<12} {:<12} {:>32}   {:>26}   residual",
            "",
            "",
            format!("final error ({})", self.poses),
            format!("settled at [s] ({})", self.poses.word())
        )?;
        writeln!(
            f,
            "  {:<12} {:<12} {:>10} {:>10} {:>10}   {:>8} {:>8} {:>8}   [mm]",
            "robot", "follows", "e_d [m]", "e_alpha", "e_theta", "e_d", "e_alpha", "e_theta"
        )?;
        for e in order.iter().take(shown) {
            let r = e.final_error;
            let residual = match (e.rigid_body_spread_mm, e.marching_residual_mm) {
                (Some(s), _) => format!("{s:.4} (thm 2)"),
                (_, Some(m)) => format!("{m:.4} (cor 4)"),
                _ => "-".to_string(),
            };
            writeln!(
                f,
                "  {:<12} {:<12} {:>+10.6} {:>+10.6} {:>+10.6}   {:>8} {:>8} {:>8}   {}",
                self.name(e.robot),
                self.parent_name(e.robot),
                r.distance,
                r.alpha,
                r.theta_f,
                settle(e.settling_secs[0]),
                settle(e.settling_secs[1]),
                settle(e.settling_secs[2]),
                residual
            )?;
        }
        let worst = self.worst();
        let settled = worst.edges_settled;
        writeln!(
            f,
            "edges settled     {settled} of {} (every |e| within {:?} to the end)",
            self.edges.len(),
            SETTLING_TOLERANCE
        )?;
        if let (Some((s, i)), Some(w)) = (worst.rigid_body_spread_mm, self.window_secs) {
            writeln!(
                f,
                "theorem 2         worst edge: {} in {}'s frame over the last {w:.1} s, spread {s:.4} mm",
                self.name(i),
                self.parent_name(i)
            )?;
        }
        if let Some((s, i)) = worst.marching_residual_mm {
            writeln!(
                f,
                "corollary 4       worst edge: {} from (x_p − d̄, y_p) of {} at the end, {s:.4} mm",
                self.name(i),
                self.parent_name(i)
            )?;
        }
        if let (Some((s, i)), Some(w)) = (self.formation_spread_mm, self.window_secs) {
            writeln!(
                f,
                "rigid body        every robot in {}'s frame over the last {w:.1} s: worst spread {s:.4} mm ({})",
                self.name(0),
                self.name(i)
            )?;
        }
        Ok(())
    }
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.write(f, false)
    }
}
