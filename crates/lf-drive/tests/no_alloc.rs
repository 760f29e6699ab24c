//! After its start, a tick of the real-time loop allocates nothing: a run of 120 ticks makes
//! exactly as many allocations as a run of 20 (all of them before the first tick).

use lf_control::{Sample, Scenario};
use lf_drive::{
    ChipLink, ChipSink, CommandSink, DriveOptions, Link, Observer, PoseSlot, ServoSink, TickTiming,
    Wire,
};
use lf_dynamixel::WheelServos;
use std::io;
use std::time::{Duration, Instant};

#[global_allocator]
static GLOBAL: lf_testkit::Counting = lf_testkit::Counting;

/// A link that takes every byte.
struct Sink;

impl Link for Sink {
    fn send(&mut self, _: &[u8]) -> io::Result<()> {
        Ok(())
    }
    fn receive(&mut self, _: &mut [u8], _: Duration) -> io::Result<usize> {
        Ok(0)
    }
    fn port(&self) -> &str {
        "sink"
    }
}

/// Counts the ticks, allocating nothing.
struct Count(u64, u64);

impl Observer for Count {
    fn control(&mut self, _: &Sample<'_>, _: &TickTiming, _: &[Vec<u8>]) {
        self.0 += 1;
    }
    fn tick(&mut self, _: &TickTiming, _: &[Vec<u8>]) {
        self.1 += 1;
    }
}

/// Allocations of one run of `ticks` ticks at 5 ms, and the ticks the law ran.
fn allocations_of(ticks: usize) -> (usize, u64) {
    let scenario = Scenario::builtin("experiment1")
        .unwrap()
        .unwrap()
        .with(|f| {
            f.period_secs = 0.005;
            f.duration_secs = (ticks - 1) as f64 * 0.005;
            Ok(())
        })
        .unwrap();
    assert_eq!(scenario.sample_count(), ticks);
    let slot = PoseSlot::new(2);
    slot.offer(
        1,
        scenario.starts.iter().copied().enumerate(),
        Instant::now(),
    );
    let servos = WheelServos::paper();
    // The leader's servos straight, the follower through a chip: its frames are encoded and
    // its answers read in fixed buffers too.
    let chip = ChipLink::new(Wire::Chip, 1_000);
    let mut robots: Vec<Box<dyn CommandSink>> = vec![
        Box::new(ServoSink::new(Box::new(Sink), servos)),
        Box::new(ChipSink::new(Box::new(Sink), chip, servos, &scenario, 1)),
    ];
    let mut guards = DriveOptions::for_period(Duration::from_millis(5));
    guards.stale = Duration::from_secs(60);
    let mut seen = Count(0, 0);
    let before = lf_testkit::allocations();
    let report = lf_drive::run(&scenario, &slot, &mut robots, &guards, &mut seen, &|| false);
    let after = lf_testkit::allocations();
    assert!(
        matches!(report.ending, lf_drive::Ending::Done),
        "{:?}",
        report.ending
    );
    assert_eq!(seen.0, seen.1, "the law ran at every tick");
    (after - before, seen.0)
}

#[test]
fn a_tick_allocates_nothing() {
    let (short, law_short) = allocations_of(20);
    let (long, law_long) = allocations_of(120);
    assert!(
        law_long > law_short + 50,
        "{law_short} then {law_long} ticks of the law"
    );
    assert_eq!(
        long, short,
        "allocations: {short} for 20 ticks, {long} for 120"
    );
}
