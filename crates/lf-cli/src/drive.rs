//! `lf drive`: a scenario's formation on real robots, in real time, from the Vicon stream to
//! each robot's servo link (docs/real-robots.md). Everything that can be checked is checked
//! before a byte is sent: the scenario, the flags, one link per robot, every servo's PING.

use crate::session::{Failure, Signals, create, positive_flag, span};
use lf_drive::{
    DriveOptions, Ending, EndingContext, LinkPathError, PoseSlot, ViconOptions, ViconReceiver,
    ask_realtime,
};
use lf_foxglove::{DriveLog, LiveOptions, McapLog};
use lf_sim::{RunOptions, Scenario};
use std::net::IpAddr;
use std::path::PathBuf;
use std::sync::Arc;

#[cfg(feature = "ros2")]
mod dds;

#[derive(clap::Args)]
pub struct DriveArgs {
    /// Built-in scenario name or path to a scenario .toml file: the formation, its gains, its
    /// period and its duration.
    scenario: String,
    /// Where Tracker's UDP Object Stream arrives: `[HOST:]PORT` to bind (HOST the lab
    /// network's interface; Tracker's default port is 51001).
    #[arg(
        long,
        value_name = "[HOST:]PORT",
        required_unless_present = "ros2",
        conflicts_with = "ros2"
    )]
    vicon: Option<String>,
    /// Accept Vicon datagrams from this source address only (anyone who can send one to the
    /// port can move the robots: use it).
    #[arg(long, value_name = "HOST", conflicts_with = "ros2")]
    vicon_from: Option<String>,
    /// On the ROS 2 graph (node lf_drive): poses from mocap topics (--ros2-poses), and every
    /// robot without a --bus commanded on its cmd_vel (--ros2-cmd). docs/ros2.md.
    #[arg(long)]
    pub(crate) ros2: bool,
    #[command(flatten)]
    ros2_args: crate::ros2::Ros2Args,
    /// With --ros2, drive only these robots (one process a robot, node lf_drive_ROBOT): the
    /// law runs on every robot's poses, a follower feeds forward its parent's twist from the
    /// parent's cmd_vel, and every process starts on the leader's process's /lf/start.
    #[arg(
        long,
        value_name = "ROBOT[,ROBOT…]",
        value_delimiter = ',',
        requires = "ros2"
    )]
    only: Vec<String>,
    /// With --only, how long a process not driving the leader waits for /lf/start, s.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 30.0,
        allow_negative_numbers = true
    )]
    start_timeout: f64,
    /// A robot's link, one for every robot: `ROBOT=PATH`, its servos straight (a U2D2, or the
    /// robot's Bluetooth serial port to its servo bus); `ROBOT=mcu:PATH`, its chip, sent the
    /// law's twist (it saturates and drives the servos); `ROBOT=mcu-edge:PATH`, its chip, sent
    /// the poses its edge needs (it runs the edge's law). docs/real-robots.md.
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
    /// Also record the run as a ROS 2 bag in the new directory DIR: `/tf` and each robot's
    /// `pose` (the measured poses) and `cmd_vel`, stamped with wall time (docs/ros2.md).
    #[arg(long, value_name = "DIR")]
    ros2_bag: Option<PathBuf>,
}

/// What observes a drive: its log and summary, and its ROS 2 bag if asked for.
struct Recorders {
    log: DriveLog<std::io::BufWriter<std::fs::File>>,
    bag: Option<lf_ros2::RunBag>,
    /// The wall clock's reading at tick 0 is set at the first tick the law ran.
    started: bool,
    bag_failure: Option<String>,
    /// On ROS 2: `/diagnostics` and the desired poses.
    report: Option<Box<dyn NodeReport>>,
}

impl Recorders {
    /// The drive's log, and its bag in the new directory `bag` if asked for (refused before
    /// any link opens).
    fn open(
        scenario: &Scenario,
        log: Option<McapLog<std::io::BufWriter<std::fs::File>>>,
        bag: Option<&std::path::Path>,
    ) -> Result<Self, Failure> {
        let bag = match bag {
            Some(dir) => Some(lf_ros2::RunBag::create(dir, scenario, lf_ros2::Clock::Run)?),
            None => None,
        };
        Ok(Self {
            log: DriveLog::new(scenario, log),
            bag,
            started: false,
            bag_failure: None,
            report: None,
        })
    }

    /// The summary, the log and the bag finished; the log's and the bag's first failures.
    fn finish(
        self,
        ending: &Ending,
        signal: Option<&'static str>,
    ) -> (lf_sim::Summary, Option<String>, Option<String>) {
        let Self {
            log,
            bag,
            mut bag_failure,
            report,
            ..
        } = self;
        if let Some(mut r) = report {
            r.finish(ending.name(), matches!(ending, Ending::Done));
        }
        let stop = match ending {
            Ending::Refused(s) => Some(s.clone()),
            _ => None,
        };
        let (summary, log_failure) = log.finish(stop, signal);
        if let Some(Err(e)) = bag.map(lf_ros2::RunBag::finish) {
            bag_failure.get_or_insert(e.to_string());
        }
        (summary, log_failure, bag_failure)
    }
}

impl lf_drive::Observer for Recorders {
    fn control(
        &mut self,
        frame: &lf_sim::Sample<'_>,
        timing: &lf_drive::TickTiming,
        records: &[Vec<u8>],
    ) {
        self.log.control(frame, timing, records);
        if let Some(r) = self.report.as_mut() {
            r.control(frame, timing, records);
        }
        if let Some(bag) = self.bag.as_mut()
            && self.bag_failure.is_none()
        {
            if !self.started {
                let now = std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX));
                let since = lf_ros2::nanos(frame.t);
                bag.set_clock(lf_ros2::Clock::Since(now.saturating_sub(since)));
                self.started = true;
            }
            if let Err(e) = bag.write(frame) {
                self.bag_failure = Some(e.to_string());
            }
        }
    }

    fn tick(&mut self, timing: &lf_drive::TickTiming, records: &[Vec<u8>]) {
        self.log.tick(timing, records);
        if let Some(r) = self.report.as_mut() {
            r.tick(timing, records);
        }
    }
}

/// Each robot's link path in robot index order, from `--bus ROBOT=PATH`; with `ros2`, a robot
/// without one is on ROS 2 (`None`).
fn buses(
    flags: &[String],
    scenario: &Scenario,
    ros2: bool,
) -> Result<Vec<Option<String>>, Failure> {
    let mut pairs = Vec::with_capacity(flags.len());
    for flag in flags {
        let Some((robot, path)) = flag.split_once('=') else {
            return Err(Failure::Input(format!("--bus {flag}: expected ROBOT=PATH")));
        };
        // A chip running its own edge law takes no twist from the PC, so the safety filter
        // between robots could not act on it: refused before any port is opened.
        if scenario.safety.is_some() && path.starts_with("mcu-edge:") {
            return Err(Failure::Input(format!(
                "--bus {flag}: a chip on mcu-edge runs its own law, outside the safety filter of {}'s [safety]; use mcu:{} (the PC filters every robot's twist)",
                scenario.name(),
                &path["mcu-edge:".len()..]
            )));
        }
        pairs.push((robot.to_string(), path.to_string()));
    }
    let paths = if ros2 {
        lf_drive::some_link_paths(&pairs, &scenario.names)
    } else {
        lf_drive::link_paths(&pairs, &scenario.names).map(|p| p.into_iter().map(Some).collect())
    };
    paths.map_err(|e| {
        Failure::Input(match e {
            LinkPathError::Unknown(k) => format!(
                "--bus {}: '{}' is not a robot of {} ({})",
                flags[k],
                pairs[k].0,
                scenario.name(),
                scenario.names.join(", ")
            ),
            LinkPathError::Twice(robot) => format!("--bus: '{robot}' is given two links"),
            LinkPathError::Missing(robots) => format!(
                "--bus: no link for {} (every robot needs --bus ROBOT=PATH)",
                robots.join(", ")
            ),
        })
    })
}

/// Which robots this process drives: all, or `--only`'s (each a robot, with no `--bus` for
/// another, and no `[safety]`: its filter shapes every robot's twist together).
fn only(
    args: &DriveArgs,
    scenario: &Scenario,
    paths: &[Option<String>],
) -> Result<Vec<bool>, Failure> {
    if args.only.is_empty() {
        return Ok(vec![true; scenario.robots()]);
    }
    if scenario.safety.is_some() {
        return Err(Failure::Input(format!(
            "--only: {}'s [safety] filters every robot's twist in one problem; drive its robots from one process",
            scenario.name()
        )));
    }
    positive_flag("start-timeout", Some(args.start_timeout), false)?;
    let mut driven = vec![false; scenario.robots()];
    for robot in &args.only {
        let i = scenario
            .names
            .iter()
            .position(|n| n == robot)
            .ok_or_else(|| {
                Failure::Input(format!(
                    "--only: '{robot}' is not a robot of {} ({})",
                    scenario.name(),
                    scenario.names.join(", ")
                ))
            })?;
        driven[i] = true;
    }
    if let Some((name, _)) = scenario
        .names
        .iter()
        .zip(paths)
        .zip(&driven)
        .find(|((_, p), d)| p.is_some() && !**d)
        .map(|(np, _)| np)
    {
        return Err(Failure::Input(format!(
            "--bus {name}=…: '{name}' is not driven here (--only)"
        )));
    }
    Ok(driven)
}

/// The scenario as the flags configure it, and the loop's guards.
fn configure(args: &DriveArgs) -> Result<(Scenario, DriveOptions), Failure> {
    let options = RunOptions {
        duration: positive_flag("duration", args.duration, true)?,
        period: positive_flag("period", args.period, false)?,
        ..RunOptions::default()
    };
    let scenario = Scenario::load(&args.scenario)?.configured(&options)?;
    let mut guards = DriveOptions::for_period(span("period_secs", scenario.period_secs)?);
    if let Some(s) = positive_flag("stale", args.stale, false)? {
        guards.stale = span("--stale", s)?;
    }
    let exit = positive_flag("stale-exit", Some(args.stale_exit), false)?.unwrap_or(2.0);
    guards.stale_exit = span("--stale-exit", exit)?;
    guards.resume = args.resume;
    Ok((scenario, guards))
}

/// Where the Vicon stream is received and from whom, from the flags.
fn vicon_options(args: &DriveArgs, scenario: &Scenario) -> Result<ViconOptions, Failure> {
    let bind = ViconOptions::parse_bind(args.vicon.as_deref().unwrap_or_default())
        .map_err(Failure::Input)?;
    ViconOptions::check_names(&scenario.mocap_names).map_err(Failure::Input)?;
    let from = match &args.vicon_from {
        Some(h) => Some(
            h.parse::<IpAddr>()
                .map_err(|_| Failure::Input(format!("--vicon-from {h}: expected an IP address")))?,
        ),
        None => None,
    };
    Ok(ViconOptions {
        bind,
        from,
        names: scenario.mocap_names.clone(),
    })
}

/// The run's log and live view, if either is asked for (a busy live port is bad input).
fn open_log(
    file: Option<std::io::BufWriter<std::fs::File>>,
    live: Option<&LiveOptions>,
    scenario: &Scenario,
    mcap_name: &str,
) -> Result<Option<McapLog<std::io::BufWriter<std::fs::File>>>, Failure> {
    if file.is_none() && live.is_none() {
        return Ok(None);
    }
    // A drive may run for hours: chunks closed every 10 s, not every MiB, keep the memory
    // of their index (until the summary at the end) to a few kB a minute.
    let log = McapLog::with_chunks(file, live, scenario, 0, lf_foxglove::Chunks::ByTime).map_err(
        |e| {
            if e.is_input() {
                Failure::Input(e.to_string())
            } else {
                Failure::Run(format!("cannot write {mcap_name}: {e}"))
            }
        },
    )?;
    if let Some(server) = log.live() {
        println!(
            "live              {} (Foxglove: Open connection > Foxglove WebSocket)",
            server.ws_url()
        );
        println!("open              {}", server.app_url());
    }
    Ok(Some(log))
}

/// Where the poses come from: the Vicon receiver, or the ROS 2 graph's mocap topics (and the
/// graph, which the cmd_vel writers join too).
enum Poses {
    Vicon(ViconReceiver),
    #[cfg(feature = "ros2")]
    Ros2(Box<dds::Node>),
}

/// What observes a drive beside its log and bag: on ROS 2, the node's report.
trait NodeReport: lf_drive::Observer {
    /// The run is over: how it ended, and whether that was its duration.
    fn finish(&mut self, ending: &str, ok: bool);
}

impl Poses {
    /// Starts the one the flags ask for (`ros2`: the ROS 2 flags, parsed), and says where it
    /// listens.
    fn start(
        args: &DriveArgs,
        scenario: &Scenario,
        ros2: Option<crate::ros2::Ros2>,
    ) -> Result<Self, Failure> {
        if let Some(flags) = ros2 {
            #[cfg(feature = "ros2")]
            return dds::Node::start(&dds::node_name(&args.only), scenario, flags)
                .map(|node| Self::Ros2(Box::new(node)));
            // Without DDS, main has handed the command to lf-ros2 before this.
            #[cfg(not(feature = "ros2"))]
            return {
                let _ = flags;
                Err(crate::ros2::hand_over())
            };
        }
        let vicon = vicon_options(args, scenario)?;
        let spoken = args.vicon.as_deref().unwrap_or_default();
        let slot = Arc::new(PoseSlot::new(scenario.robots()).with_motion(scenario.motion));
        let receiver = ViconReceiver::start(&vicon, slot)
            .map_err(|e| Failure::Input(format!("--vicon {spoken}: cannot listen there: {e}")))?;
        println!("vicon             listening on {}", receiver.local_addr());
        if args.vicon_from.is_none() {
            // Whoever can reach the port steers the robots: said once, before anything moves.
            eprintln!(
                "lf: --vicon {spoken}: datagrams from any sender on this port are taken as poses (--vicon-from HOST accepts Tracker's only)"
            );
        }
        Ok(Self::Vicon(receiver))
    }

    /// On ROS 2, the node's report of the robots it drives.
    #[cfg_attr(not(feature = "ros2"), allow(unused_variables))]
    fn report(
        &mut self,
        args: &DriveArgs,
        scenario: &Scenario,
        guards: &DriveOptions,
        driven: &[bool],
    ) -> Result<Option<Box<dyn NodeReport>>, Failure> {
        match self {
            Self::Vicon(_) => Ok(None),
            #[cfg(feature = "ros2")]
            Self::Ros2(node) => node.report(args, scenario, guards, driven).map(Some),
        }
    }

    /// With `--only`: the parents' twists heard, and one start for every process (announced
    /// by the leader's, awaited by the others' up to `--start-timeout`) in `guards`.
    #[cfg_attr(not(feature = "ros2"), allow(unused_variables))]
    fn together(
        &mut self,
        args: &DriveArgs,
        scenario: &Scenario,
        driven: &[bool],
        guards: &mut DriveOptions,
        stop: &dyn Fn() -> bool,
    ) -> Result<Option<Box<dyn lf_drive::Peers>>, Failure> {
        match self {
            Self::Vicon(_) => Ok(None),
            #[cfg(feature = "ros2")]
            Self::Ros2(node) if !args.only.is_empty() => node
                .together(args, scenario, driven, guards, stop)
                .map(Some),
            #[cfg(feature = "ros2")]
            Self::Ros2(_) => Ok(None),
        }
    }

    fn source(&self) -> &dyn lf_drive::PoseSource {
        match self {
            Self::Vicon(r) => r,
            #[cfg(feature = "ros2")]
            Self::Ros2(node) => node.source(),
        }
    }

    /// The question to ask when no frame came.
    fn awaited(&self, scenario: &Scenario, args: &DriveArgs) -> String {
        match self {
            Self::Vicon(_) => format!(
                "is Tracker streaming to {}, with objects named {}?",
                args.vicon.as_deref().unwrap_or_default(),
                scenario.mocap_names.join(", ")
            ),
            #[cfg(feature = "ros2")]
            Self::Ros2(node) => node.awaited(scenario),
        }
    }

    /// The summary's line of what the source counted.
    fn line(&self, c: &lf_drive::Counts) -> String {
        match self {
            Self::Vicon(_) => format!(
                "vicon             {} datagrams, {} complete frames; dropped: {} malformed, {} from other sources, {} old, {} incomplete, {} poses too far from their robot's last; {} Tracker restarts",
                c.received,
                c.complete,
                c.malformed,
                c.foreign,
                c.old,
                c.incomplete,
                c.implausible,
                c.restarts
            ),
            #[cfg(feature = "ros2")]
            Self::Ros2(_) => dds::Node::line(c),
        }
    }
}

/// Every robot's way to its wheels, robot index order.
type Sinks = Vec<Box<dyn lf_drive::CommandSink>>;

/// Every robot's sink, brought up: its serial link where it has a `--bus`, else (with
/// `--ros2`) its cmd_vel. Returns the sinks and each robot's link as the messages name it.
fn open_sinks(
    args: &DriveArgs,
    scenario: &Scenario,
    paths: &[Option<String>],
    poses: &Poses,
    driven: &[bool],
) -> Result<(Sinks, Vec<String>), Failure> {
    let mut sinks: Sinks = Vec::with_capacity(paths.len());
    let mut links = Vec::with_capacity(paths.len());
    for (i, (name, path)) in scenario.names.iter().zip(paths).enumerate() {
        if !driven[i] {
            sinks.push(Box::new(lf_drive::Elsewhere));
            links.push("another process".to_string());
            continue;
        }
        let opened = match (path, poses) {
            (Some(p), _) => lf_drive::open_robot(scenario, i, p, args.baud).inspect(|sink| {
                println!("bus               {name} on {p}: {}", sink.describe());
                links.push(p.clone());
            }),
            #[cfg(feature = "ros2")]
            (None, Poses::Ros2(node)) => {
                let topic = node.cmd_topic(name).map_err(Failure::Input)?;
                node.sink(name, &topic).inspect(|_| links.push(topic))
            }
            (None, Poses::Vicon(_)) => Err(format!("robot '{name}' has no link")),
        };
        match opened {
            Ok(sink) => sinks.push(sink),
            Err(e) => {
                sinks.iter_mut().for_each(|s| s.release());
                return Err(Failure::Run(e));
            }
        }
    }
    Ok((sinks, links))
}

/// The summary of a drive: the scenario, the drive, the run's summary, the motion capture's
/// counts, the log, the timing and the chips.
fn print_report(
    args: &DriveArgs,
    scenario: &Scenario,
    summary: &lf_sim::Summary,
    report: &lf_drive::Report,
    poses: &Poses,
    links: usize,
) -> Result<(), Failure> {
    println!(
        "scenario          {} ({})",
        scenario.name(),
        scenario.file.description
    );
    let robots = match scenario.robots() {
        n if n == links => format!("{n} robots on {links} links"),
        n => format!("{n} robots, {links} driven here (--only; the others by their own processes)"),
    };
    println!(
        "drive             T = {} s, {robots}, poses from the motion capture (the only poses on a real run)",
        scenario.period_secs,
    );
    let mut text = String::new();
    summary
        .write(&mut text, args.verbose)
        .map_err(|e| Failure::Run(e.to_string()))?;
    print!("{text}");
    println!("{}", poses.line(&report.counts));
    if let Some(p) = &args.mcap {
        println!("mcap              {}", p.display());
    }
    if let Some(dir) = &args.ros2_bag {
        println!("ros2 bag          {}", dir.display());
    }
    println!("{}", report.timing.line());
    if let Some(chips) = &report.chips {
        println!("{chips}");
    }
    Ok(())
}

/// `lf drive`: exit 0 when the duration ran; 1 for a safety stop, a link or servo failure,
/// or the law's too-close stop; 2 for bad input (before anything is sent); 130 / 143 for
/// SIGINT / SIGTERM.
pub fn drive(args: &DriveArgs) -> Result<u8, Failure> {
    let (scenario, mut guards) = configure(args)?;
    let paths = buses(&args.bus, &scenario, args.ros2)?;
    let driven = only(args, &scenario, &paths)?;
    let ros2 = if args.ros2 {
        let flags = args.ros2_args.parse()?;
        // Every robot on ROS 2 a cmd_vel topic of its own, checked before the graph is joined.
        let on_ros2: Vec<String> = scenario
            .names
            .iter()
            .zip(&paths)
            .zip(&driven)
            .filter(|((_, p), d)| p.is_none() && **d)
            .map(|((n, _), _)| n.clone())
            .collect();
        flags.cmd.topics(&on_ros2).map_err(Failure::Input)?;
        flags
            .poses
            .topics(&scenario.mocap_names)
            .map_err(Failure::Input)?;
        Some(flags)
    } else {
        None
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
    let mut poses = Poses::start(args, &scenario, ros2)?;
    // The log (and the live view) before any link: a busy live port is bad input, refused
    // before a servo is touched.
    let mcap_name = args
        .mcap
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    let log = open_log(file, live.as_ref(), &scenario, &mcap_name)?;
    let mut out = Recorders::open(&scenario, log, args.ros2_bag.as_deref())?;
    out.report = poses.report(args, &scenario, &guards, &driven)?;
    let (mut robots, links) = open_sinks(args, &scenario, &paths, &poses, &driven)?;
    let stop = || signals.interrupted();
    let heard = poses.together(args, &scenario, &driven, &mut guards, &stop)?;
    let report = lf_drive::run_with_peers(
        &scenario,
        poses.source(),
        &mut robots,
        &guards,
        &mut out,
        &stop,
        heard.as_deref(),
    );
    let (summary, failure, bag_failure) = out.finish(&report.ending, signals.caught());
    let driving = driven.iter().filter(|d| **d).count();
    print_report(args, &scenario, &summary, &report, &poses, driving)?;
    if let Some(e) = failure {
        eprintln!("lf: cannot write {mcap_name}: {e}");
    }
    if let Some(e) = bag_failure {
        eprintln!("lf: cannot write the ROS 2 bag {e}");
    }
    let serial = paths.iter().filter(|p| p.is_some()).count();
    let parked = match (serial, driving - serial) {
        (_, 0) => lf_drive::PARKED_SERVOS,
        (0, _) => "a zero twist on its cmd_vel",
        _ => "zero speed (torque off on a serial link, a zero twist on a cmd_vel)",
    };
    let context = EndingContext {
        scenario: &scenario,
        links: &links,
        awaited: &poses.awaited(&scenario, args),
        stale_exit: guards.stale_exit,
        signal: summary.interrupted,
        parked,
    };
    drop(poses);
    if let Some(message) = report.ending.message(&context) {
        eprintln!("lf: {message}");
    }
    Ok(report.ending.exit_code(summary.interrupted))
}
