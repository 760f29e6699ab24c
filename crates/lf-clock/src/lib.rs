//! `lf-clock`: the tick clock of a periodic loop, the real-time loop's and the emulated lab's.
//! Tick k is planned at `t0 + k T` on the monotonic clock, and the loop sleeps to it with
//! `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`, so that no error builds up over a run (a
//! relative sleep would add each tick's lateness to every tick after it).

use nix::sys::time::TimeSpec;
use nix::time::{ClockId, ClockNanosleepFlags, clock_gettime, clock_nanosleep};
use std::time::{Duration, Instant};

/// Absolute deadlines of a periodic loop.
#[derive(Debug, Clone, Copy)]
pub struct Ticks {
    /// `t0` on the monotonic clock, as `clock_nanosleep` wants it.
    start: Duration,
    /// `t0` as an `Instant` (the same clock on Linux), for measuring.
    start_instant: Instant,
    period: Duration,
}

fn monotonic() -> Duration {
    clock_gettime(ClockId::CLOCK_MONOTONIC).map_or(Duration::ZERO, Duration::from)
}

impl Ticks {
    /// Tick 0 is now.
    pub fn start(period: Duration) -> Self {
        Self {
            start: monotonic(),
            start_instant: Instant::now(),
            period,
        }
    }

    /// The period.
    pub fn period(&self) -> Duration {
        self.period
    }

    /// When tick `k` is planned.
    pub fn planned(&self, k: u64) -> Instant {
        self.start_instant + self.offset(k)
    }

    fn offset(&self, k: u64) -> Duration {
        // k · T in nanoseconds, exact for any run shorter than 584 years.
        Duration::from_nanos((self.period.as_nanos() as u64).saturating_mul(k))
    }

    /// Sleeps until tick `k` is due (at once if it is past), unless `stop()` says to end: a
    /// signal interrupts the sleep and `stop` is asked again. Returns the wake time.
    pub fn sleep_until(&self, k: u64, stop: &dyn Fn() -> bool) -> Instant {
        let deadline = TimeSpec::from_duration(self.start + self.offset(k));
        while !stop() {
            match clock_nanosleep(
                ClockId::CLOCK_MONOTONIC,
                ClockNanosleepFlags::TIMER_ABSTIME,
                &deadline,
            ) {
                Err(nix::errno::Errno::EINTR) => continue,
                _ => break,
            }
        }
        Instant::now()
    }

    /// The first tick planned after `now`.
    pub fn next_after(&self, now: Instant) -> u64 {
        let since = now.saturating_duration_since(self.start_instant);
        (since.as_nanos() / self.period.as_nanos().max(1)) as u64 + 1
    }
}
