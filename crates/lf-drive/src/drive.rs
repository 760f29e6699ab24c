//! The loop: at each tick the newest complete frame of the [`PoseSource`], one
//! [`lf_control::Controller::step`] (the simulator's), each robot's command through its
//! [`CommandSink`]; the stops that keep a lab safe (docs/real-robots.md, "Safe stops").

use crate::chip::{ChipLink, ChipSink, Wire};
use crate::peers::{Heard, Peers};
use crate::poses::{Counts, PoseSource};
use crate::sink::{Command, CommandSink, ServoSink};
use crate::timing::{TickTiming, Timing};
use lf_clock::Ticks;
use lf_control::{Controller, Observer, Scenario, Stop};
use lf_core::Pose;
use lf_dynamixel::WheelServos;
use std::io;
use std::time::{Duration, Instant};

/// How the loop guards the robots.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveOptions {
    /// A frame older than this at a tick stops every robot.
    pub stale: Duration,
    /// Stopped for stale motion capture this long (and without `resume`), the run ends; also
    /// the wait for the first frame.
    pub stale_exit: Duration,
    /// After a stale stop, go on when fresh frames come back.
    pub resume: bool,
    /// When tick 0 is (a start shared by several processes; a tick already past is skipped,
    /// so the trajectory time is the clock's); `None`: once the first frame is in.
    pub start: Option<Instant>,
}

impl DriveOptions {
    /// The defaults for a period: stale after 3 periods (at least 50 ms), ending 2 s later.
    pub fn for_period(period: Duration) -> Self {
        Self {
            stale: (3 * period).max(Duration::from_millis(50)),
            stale_exit: Duration::from_secs(2),
            resume: false,
            start: None,
        }
    }
}

/// How a drive ended.
#[derive(Debug)]
pub enum Ending {
    /// The scenario's duration ran.
    Done,
    /// Asked to stop (a signal).
    Stopped,
    /// No complete frame before the first tick, within `stale_exit`.
    NoFrame,
    /// Stopped for stale motion capture longer than `stale_exit`.
    Stale {
        /// The age of the newest frame at the first stale tick, what stopped the robots
        /// (`None`: there was none).
        age: Option<Duration>,
    },
    /// A link failed.
    LinkFailed {
        /// The robot's index.
        robot: usize,
        /// What failed.
        error: io::Error,
    },
    /// The controller refused a sample (the law's too-close stop, a non-finite pose).
    Refused(Stop),
}

/// Exit status of a process interrupted by SIGINT (the shell's 128 + 2).
pub const EXIT_SIGINT: u8 = 130;
/// Exit status of a process interrupted by SIGTERM (128 + 15).
pub const EXIT_SIGTERM: u8 = 143;

/// The exit status of a run interrupted by `signal` (`"SIGINT"` or `"SIGTERM"`).
pub fn exit_code_of(signal: &str) -> u8 {
    if signal == "SIGINT" {
        EXIT_SIGINT
    } else {
        EXIT_SIGTERM
    }
}

/// What a drive's ending says, beyond the ending itself.
#[derive(Debug, Clone, Copy)]
pub struct EndingContext<'a> {
    /// The scenario run.
    pub scenario: &'a Scenario,
    /// Each robot's link, robot index order.
    pub links: &'a [String],
    /// The question to ask when no frame came, e.g. `is Tracker streaming to 0.0.0.0:51001,
    /// with objects named leader, follower?`.
    pub awaited: &'a str,
    /// How long the loop waited for a frame, and stayed stopped on stale poses.
    pub stale_exit: Duration,
    /// The signal that stopped the run, if one did.
    pub signal: Option<&'static str>,
    /// What the end of a run sends every robot: [`PARKED_SERVOS`] on servo links and chips,
    /// a zero twist on ROS 2.
    pub parked: &'a str,
}

/// What the end of a run sends a robot on a servo link or a chip.
pub const PARKED_SERVOS: &str = "zero speed and torque off";

impl Ending {
    /// Its name, as `lf.drive` reports it.
    pub fn name(&self) -> &'static str {
        match self {
            Ending::Done => "done",
            Ending::Stopped => "stopped",
            Ending::NoFrame => "no_frame",
            Ending::Stale { .. } => "stale",
            Ending::LinkFailed { .. } => "link_failed",
            Ending::Refused(_) => "refused",
        }
    }

    /// `lf drive`'s exit status: 0 when the duration ran, 130 / 143 for SIGINT / SIGTERM, 1
    /// for every other stop.
    pub fn exit_code(&self, signal: Option<&str>) -> u8 {
        match self {
            Ending::Done => 0,
            Ending::Stopped => exit_code_of(signal.unwrap_or("SIGINT")),
            _ => 1,
        }
    }

    /// What happened and what the robots were sent, one line (`None` when the duration ran).
    pub fn message(&self, context: &EndingContext<'_>) -> Option<String> {
        let c = context;
        Some(match self {
            Ending::Done => return None,
            Ending::Stopped => format!(
                "interrupted by {}: every robot sent {}",
                c.signal.unwrap_or("SIGINT"),
                c.parked
            ),
            Ending::NoFrame => format!(
                "no complete motion-capture frame of every robot within {:?} ({}); nothing was commanded",
                c.stale_exit, c.awaited
            ),
            Ending::Stale { age } => format!(
                "stale motion capture: {}; every robot was stopped then and the run ended {:?} later (--resume goes on when fresh frames return), and {}",
                age.map_or("no frame at the first stale tick".to_string(), |a| format!(
                    "the newest frame was {a:?} old at the first stale tick"
                )),
                c.stale_exit,
                if c.parked == PARKED_SERVOS {
                    "is now at zero speed, torque off".to_string()
                } else {
                    format!("was sent {}", c.parked)
                }
            ),
            Ending::LinkFailed { robot, error } => format!(
                "robot '{}': its link {} failed ({error}); every other robot sent {}",
                c.scenario.names.get(*robot).map_or("", String::as_str),
                c.links.get(*robot).map_or("", String::as_str),
                c.parked
            ),
            Ending::Refused(stop) => {
                format!("{stop}; every robot sent {}", c.parked)
            }
        })
    }
}

/// The run's end, its timing and what the pose source counted.
#[derive(Debug)]
pub struct Report {
    /// The chips' line for the summary, if any robot has one.
    pub chips: Option<String>,
    /// How it ended.
    pub ending: Ending,
    /// Every tick's timing.
    pub timing: Timing,
    /// The pose source's counters at the end.
    pub counts: Counts,
}

/// Robot `i`'s twist estimated from its pose in `previous` (the last tick the law ran) and
/// in `measured` (`lf_core::twist_estimate`, as eq. (6)'s estimated parent twist); zero
/// before there is a previous tick.
fn estimated(
    previous: &[Pose<f64>],
    measured: &[Pose<f64>],
    i: usize,
    period: f64,
) -> lf_core::Twist<f64> {
    match (previous.get(i), measured.get(i)) {
        (Some(before), Some(now)) => lf_core::twist_estimate(before, now, period),
        _ => lf_core::Twist::new(0.0, 0.0, 0.0),
    }
}

/// How the wait for the first frame ended.
enum First {
    /// A complete frame came.
    Frame,
    /// None came in time.
    Late,
    /// Asked to stop while waiting.
    Stopped,
}

/// Waits for the first complete frame into `measured`, up to `within`.
fn first_frame(
    source: &dyn PoseSource,
    measured: &mut [Pose<f64>],
    within: Duration,
    stop: &dyn Fn() -> bool,
) -> First {
    let deadline = Instant::now() + within;
    loop {
        if stop() {
            return First::Stopped;
        }
        if source.newest(measured).is_some() {
            return First::Frame;
        }
        if Instant::now() > deadline {
            return First::Late;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Runs `scenario` on `sinks` (one a robot, in robot index order, their robots brought up)
/// from the frames of `source`, tick k at `t0 + k T` with `T` the scenario's period, until
/// its duration ends, a stop, or `stop()`. Every robot is parked (zero speed, torque off) at
/// the end but one whose link failed. After the start, a tick allocates nothing (the
/// observer aside).
pub fn run(
    scenario: &Scenario,
    source: &dyn PoseSource,
    sinks: &mut [Box<dyn CommandSink>],
    options: &DriveOptions,
    observer: &mut dyn Observer,
    stop: &dyn Fn() -> bool,
) -> Report {
    run_with_peers(scenario, source, sinks, options, observer, stop, None)
}

/// [`run`] where some robots are driven by other processes: `peers` says, each tick, whose
/// twist was heard ([`Heard`]); their sinks here send nothing of their own.
pub fn run_with_peers(
    scenario: &Scenario,
    source: &dyn PoseSource,
    sinks: &mut [Box<dyn CommandSink>],
    options: &DriveOptions,
    observer: &mut dyn Observer,
    stop: &dyn Fn() -> bool,
    peers: Option<&dyn Peers>,
) -> Report {
    let n = scenario.robots();
    let mut drive = Drive {
        peers,
        heard: vec![Heard::Here; n],
        given: vec![None; n],
        previous: Vec::with_capacity(n),
        scenario,
        source,
        records: vec![Vec::with_capacity(64); sinks.len()],
        sinks,
        options,
        observer,
        stop,
        measured: vec![Pose::default(); scenario.robots()],
        timing: Timing::default(),
    };
    let ending = match first_frame(source, &mut drive.measured, options.stale_exit, stop) {
        First::Stopped => Ending::Stopped,
        First::Late => Ending::NoFrame,
        First::Frame => drive.ticks(),
    };
    let failed = match &ending {
        Ending::LinkFailed { robot, .. } => Some(*robot),
        _ => None,
    };
    for (i, sink) in drive.sinks.iter_mut().enumerate() {
        if Some(i) != failed {
            sink.park();
        }
    }
    let chips: Vec<&ChipLink> = drive.sinks.iter().filter_map(|s| s.chip()).collect();
    Report {
        chips: crate::chip::summary_line(&chips),
        ending,
        timing: drive.timing,
        counts: source.counts(),
    }
}

/// A run in progress: what every tick reads and writes.
struct Drive<'a> {
    scenario: &'a Scenario,
    source: &'a dyn PoseSource,
    sinks: &'a mut [Box<dyn CommandSink>],
    /// Each robot's record of the tick, for the observer (buffers reused).
    records: Vec<Vec<u8>>,
    options: &'a DriveOptions,
    observer: &'a mut dyn Observer,
    stop: &'a dyn Fn() -> bool,
    measured: Vec<Pose<f64>>,
    timing: Timing,
    peers: Option<&'a dyn Peers>,
    /// Each robot's source this tick, and the twists given the law (buffers reused).
    heard: Vec<Heard>,
    given: Vec<Option<lf_core::Twist<f64>>>,
    /// The measured poses of the last tick the law ran (empty before the first), for a silent
    /// peer's estimate.
    previous: Vec<Pose<f64>>,
}

impl Drive<'_> {
    /// Every tick until the duration ends or a stop.
    fn ticks(&mut self) -> Ending {
        let s = self.scenario;
        // A period no clock holds (the CLI and Python refuse one over 2³² s first).
        let period = Duration::try_from_secs_f64(s.period_secs)
            .unwrap_or(Duration::from_secs(1 << 32))
            .min(Duration::from_secs(1 << 32));
        let count = s.sample_count() as u64;
        // Wake at the deadline, not up to the default 50 µs of timer slack after it (Linux
        // coalesces the sleeps of normal threads); refused only outside Linux, where it is moot.
        let _ = nix::sys::prctl::set_timerslack(1);
        let mut controller = match Controller::new(s) {
            Ok(c) => c,
            Err(refusal) => return Ending::Refused(Stop::at(s, 0.0, refusal)),
        };
        // Tick 0 now, or at a start shared with other processes (the ticks already past of
        // it skipped, so that trajectory time is every process's).
        let (clock, mut k) = match self.options.start {
            Some(at) => {
                let clock = Ticks::start_at(at, period);
                (clock, clock.first_from(Instant::now()))
            }
            None => (Ticks::start(period), 0),
        };
        // The first stale tick's wake and its newest frame's age, until fresh poses resume.
        let mut stale_since: Option<(Instant, Option<Duration>)> = None;
        while k < count {
            let wake = clock.sleep_until(k, self.stop);
            if (self.stop)() {
                return Ending::Stopped;
            }
            let used = self.source.newest(&mut self.measured);
            let age = used.map(|u| wake.saturating_duration_since(u.arrival));
            let fresh = age.is_some_and(|a| a <= self.options.stale);
            let mut tick = TickTiming {
                k,
                lateness: wake.saturating_duration_since(clock.planned(k)),
                pose_age: age.unwrap_or_default(),
                stamp: used.map_or(0, |u| u.stamp),
                counts: self.source.counts(),
                ..TickTiming::default()
            };
            let law = fresh && (stale_since.is_none() || self.options.resume);
            let t = k as f64 * s.period_secs;
            if law {
                stale_since = None;
                if let Err(refusal) = self.command(&mut controller, t, wake) {
                    return Ending::Refused(Stop::at(s, t, refusal));
                }
            } else {
                if stale_since.is_none() {
                    stale_since = Some((wake, age));
                    self.timing.stale_stops += 1;
                }
                self.sinks.iter_mut().for_each(|sink| sink.zero());
                tick.stale = true;
            }
            for (robot, sink) in self.sinks.iter_mut().enumerate() {
                if let Err(error) = sink.send() {
                    return Ending::LinkFailed { robot, error };
                }
            }
            let done = Instant::now();
            tick.latency = done.saturating_duration_since(wake);
            tick.missed = done > clock.planned(k + 1);
            self.timing.record(&tick);
            for (record, sink) in self.records.iter_mut().zip(self.sinks.iter()) {
                sink.record(record);
            }
            if law {
                let sample = controller.sample(t, &self.measured, &self.measured);
                self.observer.control(&sample, &tick, &self.records);
            }
            self.observer.tick(&tick, &self.records);
            if let Some((since, age)) = stale_since
                && !self.options.resume
                && wake.saturating_duration_since(since) > self.options.stale_exit
            {
                return Ending::Stale { age };
            }
            k = if tick.missed {
                clock.next_after(Instant::now()).max(k + 1)
            } else {
                k + 1
            };
        }
        Ending::Done
    }

    /// The law's sample at `t` from the measured poses, staged in every robot's sink.
    fn command(
        &mut self,
        controller: &mut Controller<'_>,
        t: f64,
        now: Instant,
    ) -> Result<(), lf_core::RobotError> {
        match self.peers {
            None => controller.step(t, &self.measured)?,
            Some(peers) => {
                peers.heard(now, &mut self.heard);
                let period = self.scenario.period_secs;
                for (i, (given, heard)) in self.given.iter_mut().zip(&self.heard).enumerate() {
                    *given = match heard {
                        Heard::Here => None,
                        Heard::Twist(u) => Some(*u),
                        Heard::Silent => Some(estimated(&self.previous, &self.measured, i, period)),
                    };
                }
                let stepped = controller.step_given(t, &self.measured, &self.given);
                self.previous.clone_from(&self.measured);
                stepped?;
            }
        }
        for (robot, sink) in self.sinks.iter_mut().enumerate() {
            sink.command(&Command {
                t,
                robot,
                commands: controller.commands(),
                measured: &self.measured,
            });
        }
        Ok(())
    }
}

/// Why the links given do not make one link per robot.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinkPathError {
    /// A link for a robot the scenario does not have (its index in the pairs given).
    Unknown(usize),
    /// A robot given two links.
    Twice(String),
    /// Robots without a link.
    Missing(Vec<String>),
}

/// The link of every robot in robot index order, from `(robot, path)` pairs.
pub fn link_paths(
    pairs: &[(String, String)],
    names: &[String],
) -> Result<Vec<String>, LinkPathError> {
    let paths = some_link_paths(pairs, names)?;
    let missing: Vec<String> = names
        .iter()
        .zip(&paths)
        .filter(|(_, p)| p.is_none())
        .map(|(n, _)| n.clone())
        .collect();
    if !missing.is_empty() {
        return Err(LinkPathError::Missing(missing));
    }
    Ok(paths.into_iter().flatten().collect())
}

/// Each robot's link in robot index order, if it has one, from `(robot, path)` pairs (the
/// others reached another way).
pub fn some_link_paths(
    pairs: &[(String, String)],
    names: &[String],
) -> Result<Vec<Option<String>>, LinkPathError> {
    let mut paths: Vec<Option<String>> = vec![None; names.len()];
    for (k, (robot, path)) in pairs.iter().enumerate() {
        let i = names
            .iter()
            .position(|n| n == robot)
            .ok_or(LinkPathError::Unknown(k))?;
        if let Some(slot) = paths.get_mut(i)
            && slot.replace(path.clone()).is_some()
        {
            return Err(LinkPathError::Twice(robot.clone()));
        }
    }
    Ok(paths)
}

/// Opens every robot's link (`paths` in robot index order, each a serial port, or
/// `mcu:PORT` / `mcu-edge:PORT` for a robot reached through its chip) at `baud` and brings it
/// up: a servo link's servos (PING each, wheel mode, torque on), a chip its configuration. On a
/// failure the robots already up are sent torque off, and the error names the robot, its port
/// and what failed; no wheel has been commanded.
pub fn open_robots(
    scenario: &Scenario,
    paths: &[String],
    baud: u32,
) -> Result<Vec<Box<dyn CommandSink>>, String> {
    let mut sinks: Vec<Box<dyn CommandSink>> = Vec::with_capacity(paths.len());
    for (i, path) in paths.iter().enumerate() {
        match open_robot(scenario, i, path, baud) {
            Ok(sink) => sinks.push(sink),
            Err(failed) => {
                for sink in &mut sinks {
                    sink.release();
                }
                return Err(failed);
            }
        }
    }
    Ok(sinks)
}

/// Opens robot `i`'s link `path` (as [`open_robots`] says) and brings it up; the error names
/// the robot, its port and what failed.
pub fn open_robot(
    scenario: &Scenario,
    i: usize,
    path: &str,
    baud: u32,
) -> Result<Box<dyn CommandSink>, String> {
    let servos = WheelServos::<f64>::paper();
    let name = scenario.names.get(i).map_or("?", String::as_str);
    let (wire, port) = Wire::parse(path);
    match crate::link::SerialLink::open(port, baud) {
        Ok(mut link) => {
            let up: Result<Box<dyn CommandSink>, String> = if wire == Wire::Servos {
                crate::link::bring_up(&mut link, &servos)
                    .map(|()| Box::new(ServoSink::new(Box::new(link), servos)) as _)
                    .map_err(|e| e.to_string())
            } else {
                let mut chip = ChipLink::new(wire, scenario.sample_count());
                chip.bring_up(&mut link, scenario, i).map(|()| {
                    Box::new(ChipSink::new(Box::new(link), chip, servos, scenario, i)) as _
                })
            };
            up.map_err(|e| format!("robot '{name}' on {port}: {e}; no wheel was commanded"))
        }
        Err(e) => Err(format!(
            "robot '{name}': cannot open its link {port}: {e}; no wheel was commanded"
        )),
    }
}

/// Asks for real-time scheduling of the calling thread (SCHED_FIFO) and memory locked in RAM
/// (mlockall); returns one line for each that was refused (the loop goes on without it).
pub fn ask_realtime() -> Vec<String> {
    use nix::sys::mman::{MlockAllFlags, mlockall};
    use thread_priority::{
        RealtimeThreadSchedulePolicy, ThreadPriority, ThreadSchedulePolicy,
        set_thread_priority_and_policy, thread_native_id,
    };
    let mut refused = Vec::new();
    if let Err(e) = mlockall(MlockAllFlags::MCL_CURRENT | MlockAllFlags::MCL_FUTURE) {
        refused.push(format!("mlockall refused ({e}): memory may be paged out"));
    }
    let policy = ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo);
    let priority = ThreadPriority::Crossplatform(50u8.try_into().unwrap_or_default());
    if let Err(e) = set_thread_priority_and_policy(thread_native_id(), priority, policy) {
        refused.push(format!(
            "SCHED_FIFO refused ({e:?}): the loop runs at normal priority"
        ));
    }
    refused
}
