//! `lf drive`: a scenario's formation on real robots, in real time, from the Vicon stream to
//! each robot's servo link (docs/real-robots.md). Everything that can be checked is checked
//! before a byte is sent: the scenario, the flags, one link per robot, every servo's PING.

use crate::session::{Failure, Signals, create, exit_code_of, positive_flag};
use lf_drive::{
    DriveOptions, Ending, MocapSlot, Observer, Robot, SerialLink, TickTiming, ViconOptions,
    ViconReceiver, ask_realtime, bring_up,
};
use lf_dynamixel::{WHEEL_PACKET_LEN, WheelServos};
use lf_foxglove::{DriveControl, DriveLinks, DriveTiming, Extra, LinkBytes, LiveOptions, McapLog};
use lf_sim::{Frame, RunOptions, Scenario, Summarizer};
use std::fs::File;
use std::io::BufWriter;
use std::net::IpAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

#[derive(clap::Args)]
pub struct DriveArgs {
    /// Built-in scenario name or path to a scenario .toml file: the formation, its gains, its
    /// period and its duration.
    scenario: String,
    /// Where Tracker's UDP Object Stream arrives: `[HOST:]PORT` to bind (HOST the lab
    /// network's interface; Tracker's default port is 51001).
    #[arg(long, value_name = "[HOST:]PORT")]
    vicon: String,
    /// Accept Vicon datagrams from this source address only (anyone who can send one to the
    /// port can move the robots: use it).
    #[arg(long, value_name = "HOST")]
    vicon_from: Option<String>,
    /// A robot's servo link, `ROBOT=PATH` (a U2D2, or the robot's Bluetooth serial port):
    /// one for every robot.
    #[arg(long = "bus", value_name = "ROBOT=PATH")]
    bus: Vec<String>,
    /// The links' baud rate (the AX-12W's default is 1,000,000).
    #[arg(long, value_name = "N", default_value_t = 1_000_000)]
    baud: u32,
    /// Control period T, s (default: the scenario's).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    period: Option<f64>,
    /// How long to run, s (default: the scenario's duration).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    duration: Option<f64>,
    /// A pose older than this at a tick stops every robot, s (default 3 periods, at least
    /// 0.05 s).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    stale: Option<f64>,
    /// Stopped for stale poses this long, the run ends with exit 1, s; also the wait for the
    /// first frame.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 2.0,
        allow_negative_numbers = true
    )]
    stale_exit: f64,
    /// After a stale stop, go on when fresh frames come back (instead of ending).
    #[arg(long)]
    resume: bool,
    /// Ask for SCHED_FIFO and memory locked in RAM (says so once if refused, and goes on).
    #[arg(long)]
    realtime: bool,
    /// Write the run's log: the channels of `lf run` from the measured poses, the timing of
    /// every tick and the bytes sent on every link (`lf replay` recomputes it).
    #[arg(long, value_name = "PATH")]
    mcap: Option<PathBuf>,
    /// Show the run live in Foxglove on a WebSocket at ADDR (as `lf run --live`, unpaced:
    /// the run is in real time already).
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = lf_foxglove::live::DEFAULT_ADDR)]
    live: Option<String>,
    /// List every edge in the summary.
    #[arg(long)]
    verbose: bool,
}

/// Each robot's link path in robot index order, from `--bus ROBOT=PATH`.
fn buses(flags: &[String], scenario: &Scenario) -> Result<Vec<String>, Failure> {
    let mut paths: Vec<Option<String>> = vec![None; scenario.robots()];
    for flag in flags {
        let Some((robot, path)) = flag.split_once('=') else {
            return Err(Failure::Input(format!("--bus {flag}: expected ROBOT=PATH")));
        };
        let Some(i) = scenario.names.iter().position(|n| n == robot) else {
            return Err(Failure::Input(format!(
                "--bus {flag}: '{robot}' is not a robot of {} ({})",
                scenario.name(),
                scenario.names.join(", ")
            )));
        };
        if paths[i].replace(path.to_string()).is_some() {
            return Err(Failure::Input(format!(
                "--bus: '{robot}' is given two links"
            )));
        }
    }
    let missing: Vec<&str> = scenario
        .names
        .iter()
        .zip(&paths)
        .filter(|(_, p)| p.is_none())
        .map(|(n, _)| n.as_str())
        .collect();
    if !missing.is_empty() {
        return Err(Failure::Input(format!(
            "--bus: no link for {} (every robot needs --bus ROBOT=PATH)",
            missing.join(", ")
        )));
    }
    Ok(paths.into_iter().flatten().collect())
}

/// The scenario as the flags configure it, and the loop's guards.
fn configure(args: &DriveArgs) -> Result<(Scenario, DriveOptions), Failure> {
    let options = RunOptions {
        duration: positive_flag("duration", args.duration, true)?,
        period: positive_flag("period", args.period, false)?,
        ..RunOptions::default()
    };
    let scenario = Scenario::load(&args.scenario)?.configured(&options)?;
    let mut guards = DriveOptions::for_period(Duration::from_secs_f64(scenario.period_secs));
    if let Some(s) = positive_flag("stale", args.stale, false)? {
        guards.stale = Duration::from_secs_f64(s);
    }
    let exit = positive_flag("stale-exit", Some(args.stale_exit), false)?.unwrap_or(2.0);
    guards.stale_exit = Duration::from_secs_f64(exit);
    guards.resume = args.resume;
    Ok((scenario, guards))
}

/// Where the run's frames go: the summary, the MCAP and the live view.
struct DriveLog {
    summarizer: Summarizer,
    log: Option<McapLog<BufWriter<File>>>,
    channels: Option<(Extra<DriveTiming>, Extra<DriveControl>, Extra<DriveLinks>)>,
    names: Vec<String>,
    period_secs: f64,
    failure: Option<String>,
}

impl Observer for DriveLog {
    fn control(&mut self, frame: &Frame<'_>, timing: &TickTiming, _: &[[u8; WHEEL_PACKET_LEN]]) {
        self.summarizer.push(frame);
        let (Some(log), Some((_, control, _))) = (self.log.as_mut(), self.channels.as_ref()) else {
            return;
        };
        if let Err(e) = log.write(frame) {
            self.failure.get_or_insert(e.to_string());
        }
        let message = DriveControl {
            k: timing.k,
            t: frame.t,
            measured: frame
                .measured
                .iter()
                .flat_map(|p| [p.x, p.y, p.theta])
                .collect(),
            commands: frame
                .commands
                .iter()
                .flat_map(|u| [u.twist.vx, u.twist.vy, u.twist.omega])
                .collect(),
        };
        log.log(control, &message, frame.t);
    }

    fn tick(&mut self, timing: &TickTiming, sent: &[[u8; WHEEL_PACKET_LEN]]) {
        let (Some(log), Some((time, _, links))) = (self.log.as_mut(), self.channels.as_ref())
        else {
            return;
        };
        let t = timing.k as f64 * self.period_secs;
        let us = |d: Duration| d.as_secs_f64() * 1e6;
        log.log(
            time,
            &DriveTiming {
                k: timing.k,
                frame: timing.frame,
                lateness_us: us(timing.lateness),
                latency_us: us(timing.latency),
                pose_age_ms: us(timing.pose_age) / 1e3,
                missed: timing.missed,
                stale: timing.stale,
            },
            t,
        );
        let message = DriveLinks {
            k: timing.k,
            links: self
                .names
                .iter()
                .zip(sent)
                .map(|(robot, bytes)| LinkBytes {
                    robot: robot.clone(),
                    bytes: bytes::Bytes::copy_from_slice(bytes),
                })
                .collect(),
        };
        log.log(links, &message, t);
    }
}

/// Opens and brings up every robot's link, in index order; on a failure the robots already
/// up are parked (zero speed, torque off) before the error returns.
fn robots(scenario: &Scenario, paths: &[String], baud: u32) -> Result<Vec<Robot>, Failure> {
    let servos = WheelServos::<f64>::paper();
    let mut robots: Vec<Robot> = Vec::with_capacity(paths.len());
    for (name, path) in scenario.names.iter().zip(paths) {
        let opened = SerialLink::open(path, baud);
        let mut link = match opened {
            Ok(l) => l,
            Err(e) => {
                park(&mut robots);
                return Err(Failure::Run(format!(
                    "robot '{name}': cannot open its link {path}: {e}; no wheel was commanded"
                )));
            }
        };
        if let Err(e) = bring_up(&mut link, &servos) {
            park(&mut robots);
            return Err(Failure::Run(format!(
                "robot '{name}' on {path}: {e}; no wheel was commanded"
            )));
        }
        robots.push(Robot {
            name: name.clone(),
            link: Box::new(link),
            servos,
        });
    }
    Ok(robots)
}

fn park(robots: &mut [Robot]) {
    let mut off = [0u8; 32];
    for r in robots {
        let n = lf_drive::link::torque_off_packet(&r.servos, &mut off);
        let _ = r.link.send(off.get(..n).unwrap_or_default());
    }
}

/// `lf drive`: exit 0 when the duration ran; 1 for a safety stop, a link or servo failure,
/// or the law's too-close stop; 2 for bad input (before anything is sent); 130 / 143 for
/// SIGINT / SIGTERM.
pub fn drive(args: &DriveArgs) -> Result<u8, Failure> {
    let (scenario, guards) = configure(args)?;
    let paths = buses(&args.bus, &scenario)?;
    let bind = ViconOptions::parse_bind(&args.vicon).map_err(Failure::Input)?;
    let from = match &args.vicon_from {
        Some(h) => Some(
            h.parse::<IpAddr>()
                .map_err(|_| Failure::Input(format!("--vicon-from {h}: expected an IP address")))?,
        ),
        None => None,
    };
    let live = match &args.live {
        Some(addr) => Some(LiveOptions::parse(addr, "max")?),
        None => None,
    };
    let file = match &args.mcap {
        Some(p) => Some(create(p)?),
        None => None,
    };
    let signals = Signals::register()?;
    if args.realtime {
        for refused in ask_realtime() {
            eprintln!("lf: --realtime: {refused}");
        }
    }
    let slot = Arc::new(MocapSlot::new(scenario.robots()));
    let vicon = ViconOptions {
        bind,
        from,
        names: scenario.vicon_names.clone(),
    };
    let receiver = ViconReceiver::start(&vicon, Arc::clone(&slot))
        .map_err(|e| Failure::Input(format!("--vicon {}: cannot listen there: {e}", args.vicon)))?;
    println!("vicon             listening on {}", receiver.local_addr());
    let mut robots = robots(&scenario, &paths, args.baud)?;
    for (r, p) in robots.iter().zip(&paths) {
        println!(
            "bus               {} on {p}: 4 servos answer, wheel mode, torque on",
            r.name
        );
    }
    let mcap_name = args
        .mcap
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    let log = if file.is_some() || live.is_some() {
        Some(
            McapLog::new(file, live.as_ref(), &scenario, 0)
                .map_err(|e| Failure::Run(format!("cannot write {mcap_name}: {e}")))?,
        )
    } else {
        None
    };
    let channels = log.as_ref().map(|l| {
        (
            l.channel("/drive/timing"),
            l.channel("/drive/control"),
            l.channel("/drive/links"),
        )
    });
    let mut out = DriveLog {
        summarizer: Summarizer::new(&scenario),
        log,
        channels,
        names: scenario.names.clone(),
        period_secs: scenario.period_secs,
        failure: None,
    };
    let report = lf_drive::run(&scenario, &slot, &mut robots, &guards, &mut out, &|| {
        signals.interrupted()
    });
    drop(receiver);
    let stop = match &report.ending {
        Ending::Refused(s) => Some(s.clone()),
        _ => None,
    };
    let mut summary = out.summarizer.finish(stop);
    summary.interrupted = signals.caught();
    summary.poses = "measured poses";
    summary.noise = None;
    if let Some(log) = out.log.take()
        && let Err(e) = log.finish(&summary)
    {
        out.failure.get_or_insert(e.to_string());
    }
    println!(
        "scenario          {} ({})",
        scenario.name(),
        scenario.file.description
    );
    println!(
        "drive             T = {} s, {} robots on {} links, poses from the motion capture (the only poses on a real run)",
        scenario.period_secs,
        scenario.robots(),
        robots.len()
    );
    let mut text = String::new();
    summary
        .write(&mut text, args.verbose)
        .map_err(|e| Failure::Run(e.to_string()))?;
    print!("{text}");
    let c = report.counts;
    println!(
        "vicon             {} datagrams, {} complete frames; dropped: {} malformed, {} from other sources, {} old, {} incomplete; {} Tracker restarts",
        c.received, c.complete, c.malformed, c.foreign, c.old, c.incomplete, c.restarts
    );
    if let Some(p) = &args.mcap {
        println!("mcap              {}", p.display());
    }
    println!("{}", report.timing.line());
    if let Some(e) = out.failure {
        eprintln!("lf: cannot write {mcap_name}: {e}");
    }
    Ok(match report.ending {
        Ending::Done => 0,
        Ending::Stopped => {
            let signal = summary.interrupted.unwrap_or("SIGINT");
            eprintln!("lf: interrupted by {signal}: every robot sent zero speed and torque off");
            exit_code_of(signal)
        }
        Ending::NoFrame => {
            eprintln!(
                "lf: no complete motion-capture frame of every robot within {:?} (is Tracker streaming to {}, with objects named {}?); nothing was commanded",
                guards.stale_exit,
                args.vicon,
                scenario.vicon_names.join(", ")
            );
            1
        }
        Ending::Stale { age } => {
            eprintln!(
                "lf: stale motion capture: {} for longer than {:?}; every robot was stopped at the first stale tick, and is now at zero speed, torque off",
                age.map_or("no frame".to_string(), |a| format!(
                    "the newest frame is {a:?} old"
                )),
                guards.stale_exit
            );
            1
        }
        Ending::LinkFailed { robot, error } => {
            let name = scenario.names.get(robot).cloned().unwrap_or_default();
            let port = paths.get(robot).cloned().unwrap_or_default();
            eprintln!(
                "lf: robot '{name}': its link {port} failed ({error}); every other robot sent zero speed and torque off"
            );
            1
        }
        Ending::Refused(stop) => {
            eprintln!("lf: {stop}; every robot sent zero speed and torque off");
            1
        }
    })
}
