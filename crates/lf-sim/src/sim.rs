//! The sampled-data loop of SPEC §3: measure at `t_k`, leader law, follower law, hold both
//! twists over `[t_k, t_{k+1})` and integrate eq. (1) exactly.

use crate::noise::MotionCapture;
use crate::scenario::Scenario;
use lf_core::{Leader, Pose, Relative, Saturated, Trajectory, Twist, WheelSpeeds};

/// Everything known about one sample `k`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// `t_k = k T`, s.
    pub t: f64,
    /// True leader pose at `t_k` (before the step).
    pub leader: Pose<f64>,
    /// True follower pose at `t_k`.
    pub follower: Pose<f64>,
    /// Measured leader pose.
    pub measured_leader: Pose<f64>,
    /// Measured follower pose.
    pub measured_follower: Pose<f64>,
    /// The leader's reference `ξ_L*(t_k)`.
    pub leader_target: Pose<f64>,
    /// `η` from the measured poses.
    pub eta: Relative<f64>,
    /// `η*`.
    pub eta_ref: Relative<f64>,
    /// `e = η − η*`, angles wrapped.
    pub error: Relative<f64>,
    /// Leader twist held over `[t_k, t_{k+1})` (after saturation).
    pub u_leader: Twist<f64>,
    /// Follower twist held over `[t_k, t_{k+1})` (after saturation).
    pub u_follower: Twist<f64>,
    /// Leader wheel speeds, rad/s.
    pub wheels_leader: WheelSpeeds<f64>,
    /// Follower wheel speeds, rad/s.
    pub wheels_follower: WheelSpeeds<f64>,
    /// Whether the wheel limit scaled the leader's twist.
    pub saturated_leader: bool,
    /// Whether the wheel limit scaled the follower's twist.
    pub saturated_follower: bool,
}

/// Why a run ended before its duration: the controller refused at `t`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stop {
    /// Sample time at which the law refused, s.
    pub t: f64,
    /// The law's reason.
    pub reason: lf_core::Error,
}

impl std::fmt::Display for Stop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "controller refused at t = {:.3} s: {}",
            self.t, self.reason
        )
    }
}

/// A finished run: the samples recorded and, if it ended early, why.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// The scenario it ran (after overrides).
    pub scenario: Scenario,
    /// The seed of the measurement noise.
    pub seed: u64,
    /// One per sample, in order.
    pub samples: Vec<Sample>,
    /// `Some` when the controller refused before the end.
    pub stop: Option<Stop>,
}

/// A simulation in progress; each [`Simulator::step`] is one sample and allocates nothing.
#[derive(Debug, Clone)]
pub struct Simulator<'a> {
    scenario: &'a Scenario,
    leader_law: Leader<f64>,
    capture: MotionCapture,
    k: usize,
    count: usize,
    truth: [Pose<f64>; 2],
    stopped: bool,
}

impl<'a> Simulator<'a> {
    /// Ready to run `scenario` with noise from `seed`.
    pub fn new(scenario: &'a Scenario, seed: u64) -> Self {
        Self {
            scenario,
            leader_law: Leader::new(scenario.leader_gains),
            capture: MotionCapture::new(scenario.noise, seed),
            k: 0,
            count: scenario.sample_count(),
            truth: [scenario.leader_start, scenario.follower_start],
            stopped: false,
        }
    }

    /// Samples this run will have if nothing stops it.
    pub fn sample_count(&self) -> usize {
        self.count
    }

    fn saturate(&self, u: &Twist<f64>) -> Result<Saturated<f64>, lf_core::Error> {
        let base = &self.scenario.base;
        match self.scenario.wheel_limit {
            Some(limit) => base.saturate(u, limit),
            None => Ok(Saturated {
                twist: u.check_finite("twist")?,
                wheels: base.wheel_speeds(u),
                scale: 1.0,
                acted: false,
            }),
        }
    }

    /// Runs sample `k` and advances to `k + 1`: `None` after the last sample or a stop.
    pub fn step(&mut self) -> Option<Result<Sample, Stop>> {
        if self.stopped || self.k >= self.count {
            return None;
        }
        let s = self.scenario;
        let t = self.k as f64 * s.period_secs;
        let result = self.sample_at(t);
        match result {
            Ok(sample) => {
                let [leader, follower] = self.truth;
                self.truth = [
                    leader.advance(&sample.u_leader, s.period_secs),
                    follower.advance(&sample.u_follower, s.period_secs),
                ];
                self.k += 1;
                Some(Ok(sample))
            }
            Err(reason) => {
                self.stopped = true;
                Some(Err(Stop { t, reason }))
            }
        }
    }

    fn sample_at(&mut self, t: f64) -> Result<Sample, lf_core::Error> {
        let s = self.scenario;
        let [leader, follower] = self.truth;
        let [measured_leader, measured_follower] = self.capture.measure(self.truth);
        let target = s.path.sample(t);
        let u_leader = self.saturate(&self.leader_law.control(&measured_leader, &target)?)?;
        let reference = s
            .formation
            .reference(t, measured_leader.theta, u_leader.twist.omega);
        let step = s.follower.step(
            &measured_leader,
            &measured_follower,
            &u_leader.twist,
            &reference,
        )?;
        let u_follower = self.saturate(&step.twist)?;
        Ok(Sample {
            t,
            leader,
            follower,
            measured_leader,
            measured_follower,
            leader_target: target.pose,
            eta: step.relative,
            eta_ref: reference.eta,
            error: step.error,
            u_leader: u_leader.twist,
            u_follower: u_follower.twist,
            wheels_leader: u_leader.wheels,
            wheels_follower: u_follower.wheels,
            saturated_leader: u_leader.acted,
            saturated_follower: u_follower.acted,
        })
    }
}

/// Runs a whole scenario: every sample, or up to the one where the controller refused.
pub fn simulate(scenario: &Scenario, seed: u64) -> Run {
    let mut sim = Simulator::new(scenario, seed);
    let mut samples = Vec::with_capacity(sim.sample_count());
    let mut stop = None;
    while let Some(r) = sim.step() {
        match r {
            Ok(sample) => samples.push(sample),
            Err(s) => stop = Some(s),
        }
    }
    Run {
        scenario: scenario.clone(),
        seed,
        samples,
        stop,
    }
}

/// Runs one scenario once per seed, in parallel on all cores (rayon); the runs are in the
/// order of `seeds` and each equals `simulate(scenario, seed)`.
pub fn simulate_many(scenario: &Scenario, seeds: &[u64]) -> Vec<Run> {
    use rayon::prelude::*;
    seeds
        .par_iter()
        .map(|&seed| simulate(scenario, seed))
        .collect()
}
