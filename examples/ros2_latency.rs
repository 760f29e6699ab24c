//! Pose arrival → command out, for `lf drive`'s two lab paths in one run: 10 robots (a
//! marching chain) at 100 Hz, poses 100 times a second, over loopback.
//!
//! - Vicon: `lf plant`'s lab (emulated servos on pseudo-terminals, its Tracker's UDP stream)
//!   and the loop on the Vicon receiver, each robot's SYNC WRITE on its serial link;
//! - ROS 2: `lf plant --ros2`'s lab (its own DDS participant, a `PoseStamped` topic a robot,
//!   bases subscribed to `cmd_vel`) and the loop on `Ros2Poses`, each robot's `Twist` on its
//!   reliable `cmd_vel` writer.
//!
//! Each tick the law ran: the age of the frame it used (its arrival → the tick's wake) plus
//! the tick's latency (wake → the last robot's command handed to the OS or to DDS), then each
//! part alone, p50 / p99 / max in µs. The age is mostly the phase between the lab's 100 Hz and
//! the loop's (anything from 0 to one period, fixed for a run): the latency is the part the
//! path itself adds. The lab runs in the same process (threads), as `lf plant`
//! would beside `lf drive` on one machine. BENCHMARKS.md, "ROS 2".
//!
//!     cargo run --release --example ros2_latency [-- --secs 30]

use lf_drive::{
    CommandSink, DriveOptions, Observer, PoseSlot, PoseSource, SerialLink, ServoSink, TickTiming,
    ViconOptions, ViconReceiver, bring_up,
};
use lf_dynamixel::WheelServos;
use lf_plant::{Emulation, Plant, PlantOptions};
use lf_ros2_node::{CmdSpec, Graph, PoseSpec, Ros2Lab, Ros2Poses, TwistSink};
use lf_sim::{Sample, Scenario};

#[path = "common/marching.rs"]
mod marching;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Each control tick's pose age + latency, pose age and latency, µs.
#[derive(Default)]
struct Delays {
    arrival_to_out: Vec<u64>,
    age: Vec<u64>,
    latency: Vec<u64>,
}

impl Observer for Delays {
    fn control(&mut self, _: &Sample<'_>, t: &TickTiming, _: &[Vec<u8>]) {
        self.arrival_to_out
            .push((t.pose_age + t.latency).as_micros() as u64);
        self.age.push(t.pose_age.as_micros() as u64);
        self.latency.push(t.latency.as_micros() as u64);
    }
    fn tick(&mut self, _: &TickTiming, _: &[Vec<u8>]) {}
}

fn quantiles(v: &mut [u64]) -> String {
    v.sort_unstable();
    let at = |q: f64| {
        v.get(((v.len() as f64 - 1.0) * q).round() as usize)
            .copied()
    };
    match (at(0.5), at(0.99), v.last()) {
        (Some(a), Some(b), Some(c)) => format!("{a} / {b} / {c}"),
        _ => "none".to_string(),
    }
}

fn row(path: &str, report: &lf_drive::Report, mut d: Delays) {
    println!(
        "| {path} | {} | {} | {} | {} | {} |",
        report.timing.ticks,
        report.timing.missed,
        quantiles(&mut d.arrival_to_out),
        quantiles(&mut d.age),
        quantiles(&mut d.latency)
    );
}

fn vicon(scenario: &Scenario, secs: f64) -> Result<(), Box<dyn std::error::Error>> {
    let slot = Arc::new(PoseSlot::new(scenario.robots()).with_motion(scenario.motion));
    let receiver = ViconReceiver::start(
        &ViconOptions {
            bind: "127.0.0.1:0".parse()?,
            from: None,
            names: scenario.mocap_names.clone(),
        },
        Arc::clone(&slot),
    )?;
    let options = PlantOptions {
        vicon_to: receiver.local_addr(),
        rate_hz: 100.0,
        seed: 0,
        noise: false,
        duration: Some(Duration::from_secs_f64(secs + 5.0)),
        csv: None,
        capture: None,
        missing: Vec::new(),
        cut: Vec::new(),
    };
    let mut plant = Plant::open(scenario, options)?;
    let servos = WheelServos::<f64>::paper();
    let mut robots: Vec<Box<dyn CommandSink>> = Vec::new();
    for (_, path) in plant.buses() {
        let mut link = SerialLink::open(&path.display().to_string(), 1_000_000)?;
        bring_up(&mut link, &servos).map_err(|e| e.to_string())?;
        robots.push(Box::new(ServoSink::new(Box::new(link), servos)));
    }
    let done = AtomicBool::new(false);
    let mut delays = Delays::default();
    let report = std::thread::scope(|s| {
        s.spawn(|| plant.run(&|| done.load(Ordering::Relaxed)));
        let report = drive(scenario, &receiver, &mut robots, &mut delays);
        done.store(true, Ordering::Relaxed);
        report
    });
    row("Vicon UDP → SYNC WRITE on a serial link", &report, delays);
    Ok(())
}

fn ros2(scenario: &Scenario, secs: f64) -> Result<(), Box<dyn std::error::Error>> {
    // A domain of its own, apart from other runs on this machine.
    let domain = 200 + (std::process::id() % 30) as u16;
    let (poses, cmd) = (
        PoseSpec::parse(PoseSpec::DEFAULT)?,
        CmdSpec::parse(CmdSpec::DEFAULT)?,
    );
    let done = AtomicBool::new(false);
    let mut delays = Delays::default();
    let report = std::thread::scope(|s| -> Result<_, Box<dyn std::error::Error + Send + Sync>> {
        let lab = s.spawn(|| -> Result<(), String> {
            let mut graph = Graph::join("lf_plant", domain, true).map_err(|e| e.to_string())?;
            let mut lab = Ros2Lab::open(
                &mut graph,
                &poses,
                &cmd,
                &scenario.names,
                &scenario.mocap_names,
                "world",
                scenario.drive,
            )
            .map_err(|e| e.to_string())?;
            let emulation = Emulation {
                rate_hz: 100.0,
                seed: 0,
                noise: false,
                duration: Some(Duration::from_secs_f64(secs + 5.0)),
                csv: None,
            };
            lf_plant::emulate(scenario, &emulation, &mut lab, &|| {
                done.load(Ordering::Relaxed)
            })
            .map(|_| ())
            .map_err(|e| e.to_string())
        });
        let mut graph = Graph::join("lf_drive", domain, true)?;
        let source = Ros2Poses::start(
            &mut graph,
            &poses,
            &scenario.mocap_names,
            "world",
            Some(scenario.motion),
        )?;
        let mut robots: Vec<Box<dyn CommandSink>> = Vec::new();
        for (name, topic) in scenario.names.iter().zip(cmd.topics(&scenario.names)?) {
            robots.push(Box::new(TwistSink::open(&graph, &cmd, &topic, name)?));
        }
        let report = drive(scenario, &source, &mut robots, &mut delays);
        done.store(true, Ordering::Relaxed);
        lab.join().map_err(|_| "the lab's thread panicked")??;
        Ok(report)
    })
    .map_err(|e| e.to_string())?;
    row(
        "ROS 2 PoseStamped → Twist on cmd_vel (DDS)",
        &report,
        delays,
    );
    Ok(())
}

fn drive(
    scenario: &Scenario,
    source: &dyn PoseSource,
    robots: &mut [Box<dyn CommandSink>],
    delays: &mut Delays,
) -> lf_drive::Report {
    let mut options = DriveOptions::for_period(Duration::from_millis(10));
    // Discovery of the other participant may take a second or two before the first pose.
    options.stale_exit = Duration::from_secs(10);
    lf_drive::run(scenario, source, robots, &options, delays, &|| false)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let secs = marching::secs_arg(30.0);
    let scenario = marching::marching_chain("ros2_latency", 10, 0.01, secs)?;
    println!(
        "| path | ticks | missed | pose arrival → command out | of which the pose's wait for the tick | wake → command out |"
    );
    println!("|---|---|---|---|---|---|");
    vicon(&scenario, secs)?;
    ros2(&scenario, secs)?;
    Ok(())
}
