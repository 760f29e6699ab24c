//! The real-time loop's timing at 1 kHz for 2, 10 and 100 robots (a formation has a follower,
//! so 2 stands for the smallest), each robot's link a
//! pseudo-terminal drained by `lf plant`'s emulated servos: lateness (wake − planned), latency
//! (wake → the last byte handed to the OS), p50 / p99 / max, and the misses, over 60 s each
//! (`--secs S` for shorter). The poses are fresh frames of the robots' starts, 100 a second,
//! from another thread, as the Vicon receiver gives them. `--realtime` asks for SCHED_FIFO and
//! mlockall first. BENCHMARKS.md, "Real time".
//!
//!     cargo run --release --example drive_latency [-- --secs 60] [--realtime]

use lf_drive::{
    CommandSink, DriveOptions, Observer, PoseSlot, SerialLink, ServoSink, TickTiming, bring_up,
};
use lf_dynamixel::WheelServos;
use lf_plant::Bus;
use lf_sim::Sample;

#[path = "common/marching.rs"]
mod marching;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

struct Quiet;

impl Observer for Quiet {
    fn control(&mut self, _: &Sample<'_>, _: &TickTiming, _: &[Vec<u8>]) {}
    fn tick(&mut self, _: &TickTiming, _: &[Vec<u8>]) {}
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let secs = marching::secs_arg(60.0);
    if args.iter().any(|a| a == "--realtime") {
        for refused in lf_drive::ask_realtime() {
            eprintln!("--realtime: {refused}");
        }
    }
    println!(
        "| robots | ticks | missed | lateness p50 / p99 / max, µs | latency p50 / p99 / max, µs |"
    );
    println!("|---|---|---|---|---|");
    for n in [2_usize, 10, 100] {
        let scenario = marching::marching_chain("latency", n, 0.001, secs)?;
        let servos = WheelServos::<f64>::paper();
        let buses: Vec<Bus> = (0..n)
            .map(|_| Bus::open(&servos.ids(), None))
            .collect::<Result<_, _>>()?;
        let mut robots: Vec<Box<dyn CommandSink>> = Vec::with_capacity(n);
        for bus in &buses {
            let mut link = SerialLink::open(&bus.path().display().to_string(), 1_000_000)?;
            bring_up(&mut link, &servos).map_err(|e| e.to_string())?;
            robots.push(Box::new(ServoSink::new(Box::new(link), servos)));
        }
        let slot = Arc::new(PoseSlot::new(n));
        let done = Arc::new(AtomicBool::new(false));
        let (s, d, starts) = (
            Arc::clone(&slot),
            Arc::clone(&done),
            scenario.starts.clone(),
        );
        let tracker = std::thread::spawn(move || {
            let mut frame = 1_u64;
            while !d.load(Ordering::Relaxed) {
                s.offer(frame, starts.iter().copied().enumerate(), Instant::now());
                frame += 1;
                std::thread::sleep(Duration::from_millis(10));
            }
        });
        let report = lf_drive::run(
            &scenario,
            &*slot,
            &mut robots,
            &DriveOptions::for_period(Duration::from_millis(1)),
            &mut Quiet,
            &|| false,
        );
        done.store(true, Ordering::Relaxed);
        let _ = tracker.join();
        let [late, lat, _] = report.timing.quantiles();
        println!(
            "| {n} | {} | {} | {} / {} / {} | {} / {} / {} |",
            report.timing.ticks, report.timing.missed, late.0, late.1, late.2, lat.0, lat.1, lat.2
        );
    }
    Ok(())
}
