//! What every tick measured (docs/real-robots.md, "Timing"): lateness (wake − planned),
//! latency (wake → the last command byte handed to the OS), pose age (wake − arrival of the
//! frame used), misses, kept in HDR histograms sized at the start so that recording
//! allocates nothing.

use hdrhistogram::Histogram;
pub use lf_control::TickTiming;
use std::time::Duration;

/// The run's timing.
#[derive(Debug, Clone)]
pub struct Timing {
    lateness_us: Histogram<u64>,
    latency_us: Histogram<u64>,
    pose_age_us: Histogram<u64>,
    /// Ticks run.
    pub ticks: u64,
    /// Ticks whose work ended after the next tick's planned time.
    pub missed: u64,
    /// Times the robots were stopped for stale motion capture.
    pub stale_stops: u64,
}

fn histogram() -> Histogram<u64> {
    // 1 µs to 1 h at 3 significant digits: about 30 KB, allocated here once. These bounds
    // are valid (low ≥ 1, high ≥ 2 low, sigfig ≤ 5), so the constructor cannot refuse them.
    Histogram::new_with_bounds(1, 3_600_000_000, 3).expect("valid histogram bounds")
}

impl Default for Timing {
    fn default() -> Self {
        Self {
            lateness_us: histogram(),
            latency_us: histogram(),
            pose_age_us: histogram(),
            ticks: 0,
            missed: 0,
            stale_stops: 0,
        }
    }
}

fn micros(d: Duration) -> u64 {
    u64::try_from(d.as_micros()).unwrap_or(u64::MAX).max(1)
}

impl Timing {
    /// Records one tick (allocation-free).
    pub fn record(&mut self, t: &TickTiming) {
        self.ticks += 1;
        self.missed += u64::from(t.missed);
        self.lateness_us.saturating_record(micros(t.lateness));
        self.latency_us.saturating_record(micros(t.latency));
        if !t.pose_age.is_zero() {
            self.pose_age_us.saturating_record(micros(t.pose_age));
        }
    }

    /// The one line of the summary:
    /// `timing: ticks=N missed=M lateness_p99_us=A latency_p50_us=B latency_p99_us=C latency_max_us=D pose_age_p50_ms=E stale_stops=F`.
    pub fn line(&self) -> String {
        let q = |h: &Histogram<u64>, p: f64| {
            if h.is_empty() {
                0
            } else {
                h.value_at_quantile(p)
            }
        };
        format!(
            "timing: ticks={} missed={} lateness_p99_us={} latency_p50_us={} latency_p99_us={} latency_max_us={} pose_age_p50_ms={:.1} stale_stops={}",
            self.ticks,
            self.missed,
            q(&self.lateness_us, 0.99),
            q(&self.latency_us, 0.5),
            q(&self.latency_us, 0.99),
            if self.latency_us.is_empty() {
                0
            } else {
                self.latency_us.max()
            },
            q(&self.pose_age_us, 0.5) as f64 / 1000.0,
            self.stale_stops
        )
    }

    /// Lateness, latency and pose age quantiles in µs: `(p50, p99, max)` each.
    pub fn quantiles(&self) -> [(u64, u64, u64); 3] {
        let q = |h: &Histogram<u64>| {
            if h.is_empty() {
                (0, 0, 0)
            } else {
                (h.value_at_quantile(0.5), h.value_at_quantile(0.99), h.max())
            }
        };
        [
            q(&self.lateness_us),
            q(&self.latency_us),
            q(&self.pose_age_us),
        ]
    }
}
