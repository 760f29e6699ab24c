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

    /// Tick 0 at `at`, past or future (a run's start shared by several processes).
    pub fn start_at(at: Instant, period: Duration) -> Self {
        let (mono, now) = (monotonic(), Instant::now());
        let start = if at >= now {
            mono + (at - now)
        } else {
            mono.saturating_sub(now - at)
        };
        Self {
            start,
            start_instant: at,
            period,
        }
    }

    /// The first tick not yet past at `now`: 0 before tick 0, else the next one planned.
    pub fn first_from(&self, now: Instant) -> u64 {
        if now <= self.start_instant {
            0
        } else {
            self.next_after(now)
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

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD: Duration = Duration::from_millis(10);

    #[test]
    fn a_start_ahead_is_slept_to() {
        let at = Instant::now() + Duration::from_millis(30);
        let ticks = Ticks::start_at(at, PERIOD);
        assert_eq!(ticks.first_from(Instant::now()), 0);
        let woke = ticks.sleep_until(0, &|| false);
        assert!(Instant::now() >= at && woke >= at);
    }

    #[test]
    fn a_start_behind_skips_the_ticks_already_past() {
        let now = Instant::now();
        let Some(at) = now.checked_sub(Duration::from_millis(105)) else {
            return; // a monotonic clock younger than the test's past (a fresh boot)
        };
        let ticks = Ticks::start_at(at, PERIOD);
        // Ticks 0 to 10 (0 … 100 ms after the start) are past.
        let k = ticks.first_from(now);
        assert_eq!(k, 11);
        ticks.sleep_until(k, &|| false);
        assert!(Instant::now() >= at + PERIOD * 11);
    }
}
