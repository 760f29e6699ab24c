//! The loop: at each tick the newest complete motion-capture frame, one
//! [`lf_control::Controller::step`] (the simulator's), each robot's SYNC WRITE on its link; the
//! stops that keep a lab safe (docs/real-robots.md, "Safe stops").

use crate::chip::{ChipLink, Wire};
use crate::clock::Ticks;
use crate::link::{Link, torque_off_packet, zero_packet};
use crate::mocap::{Counts, MocapSlot};
use crate::timing::{TickTiming, Timing};
use lf_core::{Pose, Twist};
use lf_dynamixel::{WHEEL_PACKET_LEN, WheelServos};
use lf_link::Message;
use lf_control::{Controller, Frame, Scenario, Stop};
use std::io;
use std::time::{Duration, Instant};

/// One robot on the bus: its link and its four servos.
pub struct Robot {
    /// Its name (the scenario's).
    pub name: String,
    /// Its link.
    pub link: Box<dyn Link>,
    /// Its servos' IDs, mounts and calibration.
    pub servos: WheelServos<f64>,
    /// Its chip, when the link reaches the servos through one (`mcu:` / `mcu-edge:`).
    pub chip: Option<ChipLink>,
}

impl Robot {
    /// Torque off, best effort: `Halt` with torque off to its chip (its answer awaited up to
    /// `ack_within`), or `zero` (a zero-speed packet, if any) then the servos' torque-off packet.
    fn torque_off(&mut self, zero: Option<&[u8]>, ack_within: Option<Duration>) {
        if let Some(chip) = &mut self.chip {
            let halt = Message::Halt {
                seq: 0,
                torque_off: true,
            };
            let _ = chip.send(self.link.as_mut(), halt);
            if let Some(within) = ack_within {
                let _ = chip.read_for(self.link.as_mut(), within);
            }
            return;
        }
        let mut off = [0u8; 32];
        let n = torque_off_packet(&self.servos, &mut off);
        if let Some(zero) = zero {
            let _ = self.link.send(zero);
        }
        let _ = self.link.send(off.get(..n).unwrap_or_default());
    }
}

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
}

impl DriveOptions {
    /// The defaults for a period: stale after 3 periods (at least 50 ms), ending 2 s later.
    pub fn for_period(period: Duration) -> Self {
        Self {
            stale: (3 * period).max(Duration::from_millis(50)),
            stale_exit: Duration::from_secs(2),
            resume: false,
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
        /// The age of the newest frame when the run ended (`None`: there was none).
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

/// What the loop tells whoever logs and summarizes.
pub trait Observer {
    /// After a tick whose commands are the law's: the frame (the measured poses are the only
    /// poses), its timing, and the packet each robot was sent.
    fn control(&mut self, frame: &Frame<'_>, timing: &TickTiming, sent: &[[u8; WHEEL_PACKET_LEN]]);
    /// After every tick (the law's or a stop's), with what was sent.
    fn tick(&mut self, timing: &TickTiming, sent: &[[u8; WHEEL_PACKET_LEN]]);
}

/// The run's end, its timing and what the motion capture counted.
#[derive(Debug)]
pub struct Report {
    /// The chips' line for the summary, if any robot has one.
    pub chips: Option<String>,
    /// How it ended.
    pub ending: Ending,
    /// Every tick's timing.
    pub timing: Timing,
    /// The motion capture's counters at the end.
    pub counts: Counts,
}

struct Bus<'a> {
    robots: &'a mut [Robot],
    /// Each robot's SYNC WRITE of this tick: what the PC sends a servo link, and what it
    /// logs for a chip (whose own packet comes from the same registers, in f32).
    packets: Vec<[u8; WHEEL_PACKET_LEN]>,
    /// Each chip's frame of this tick (`None`: zero speed, a `Halt`).
    messages: Vec<Option<Message>>,
}

impl Bus<'_> {
    /// Sends every robot its packet (or its chip its frame); the first failure is returned
    /// with the robot's index.
    fn send(&mut self) -> Result<(), (usize, io::Error)> {
        for (i, ((r, p), m)) in self
            .robots
            .iter_mut()
            .zip(&self.packets)
            .zip(&self.messages)
            .enumerate()
        {
            match &mut r.chip {
                None => r.link.send(p).map_err(|e| (i, e))?,
                Some(chip) => {
                    let m = m.unwrap_or(Message::Halt {
                        seq: 0,
                        torque_off: false,
                    });
                    chip.send(r.link.as_mut(), m).map_err(|e| (i, e))?;
                    chip.drain(r.link.as_mut()).map_err(|e| (i, e))?;
                }
            }
        }
        Ok(())
    }

    fn zero_packets(&mut self) {
        for ((r, p), m) in self
            .robots
            .iter()
            .zip(self.packets.iter_mut())
            .zip(self.messages.iter_mut())
        {
            zero_packet(&r.servos, p);
            *m = None;
        }
    }

    /// Zero speed then torque off on every robot but `except`, best effort: a robot whose
    /// link fails here is past reach.
    fn park(&mut self, except: Option<usize>) {
        self.zero_packets();
        for (i, (r, p)) in self.robots.iter_mut().zip(&self.packets).enumerate() {
            if Some(i) != except {
                r.torque_off(Some(p), Some(Duration::from_millis(50)));
            }
        }
    }
}

/// Waits for the first complete frame into `measured`, up to `within`.
fn first_frame(
    slot: &MocapSlot,
    measured: &mut [Pose<f64>],
    within: Duration,
    stop: &dyn Fn() -> bool,
) -> Option<Result<(), ()>> {
    let deadline = Instant::now() + within;
    loop {
        if stop() {
            return None;
        }
        if slot.copy_newest(measured).is_some() {
            return Some(Ok(()));
        }
        if Instant::now() > deadline {
            return Some(Err(()));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Runs `scenario` on `robots` (in robot index order, their servos brought up) from the frames
/// in `slot`, tick k at `t0 + k T` with `T` the scenario's period, until its duration ends, a
/// stop, or `stop()`. Every robot is sent zero speed and torque off at the end. After the start,
/// a tick allocates nothing (the observer aside).
pub fn run(
    scenario: &Scenario,
    slot: &MocapSlot,
    robots: &mut [Robot],
    options: &DriveOptions,
    observer: &mut dyn Observer,
    stop: &dyn Fn() -> bool,
) -> Report {
    let n = scenario.robots();
    let mut timing = Timing::default();
    let mut measured = vec![Pose::default(); n];
    let mut bus = Bus {
        packets: vec![[0u8; WHEEL_PACKET_LEN]; robots.len()],
        messages: vec![None; robots.len()],
        robots,
    };
    let ending = match first_frame(slot, &mut measured, options.stale_exit, stop) {
        None => Ending::Stopped,
        Some(Err(())) => Ending::NoFrame,
        Some(Ok(())) => ticks(
            scenario,
            slot,
            &mut bus,
            options,
            observer,
            stop,
            &mut measured,
            &mut timing,
        ),
    };
    let failed = match &ending {
        Ending::LinkFailed { robot, .. } => Some(*robot),
        _ => None,
    };
    bus.park(failed);
    let chips: Vec<&ChipLink> = bus.robots.iter().filter_map(|r| r.chip.as_ref()).collect();
    Report {
        chips: crate::chip::summary_line(&chips),
        ending,
        timing,
        counts: slot.counters.counts(),
    }
}

#[allow(clippy::too_many_arguments)]
fn ticks(
    scenario: &Scenario,
    slot: &MocapSlot,
    bus: &mut Bus<'_>,
    options: &DriveOptions,
    observer: &mut dyn Observer,
    stop: &dyn Fn() -> bool,
    measured: &mut [Pose<f64>],
    timing: &mut Timing,
) -> Ending {
    let period = Duration::from_secs_f64(scenario.period_secs);
    let count = scenario.sample_count() as u64;
    // Wake at the deadline, not up to the default 50 µs of timer slack after it (Linux
    // coalesces the sleeps of normal threads); refused only outside Linux, where it is moot.
    let _ = nix::sys::prctl::set_timerslack(1);
    let mut controller = Controller::new(scenario);
    let mut twists = vec![Twist::default(); scenario.robots()];
    let clock = Ticks::start(period);
    let mut stale_since: Option<Instant> = None;
    let mut k = 0_u64;
    while k < count {
        let wake = clock.sleep_until(k, stop);
        if stop() {
            return Ending::Stopped;
        }
        let used = slot.copy_newest(measured);
        let age = used.map(|u| wake.saturating_duration_since(u.arrival));
        let fresh = age.is_some_and(|a| a <= options.stale);
        let mut tick = TickTiming {
            k,
            lateness: wake.saturating_duration_since(clock.planned(k)),
            pose_age: age.unwrap_or_default(),
            frame: used.map_or(0, |u| u.frame),
            ..TickTiming::default()
        };
        let law = fresh && (stale_since.is_none() || options.resume);
        if law {
            stale_since = None;
            let t = k as f64 * scenario.period_secs;
            if let Err((robot, reason)) = controller.step(t, measured) {
                return Ending::Refused(Stop::at(scenario, t, robot, reason));
            }
            let twists = &mut twists[..];
            for (t, u) in twists.iter_mut().zip(controller.commands()) {
                *t = u.twist;
            }
            for (i, ((r, p), u)) in bus
                .robots
                .iter()
                .zip(bus.packets.iter_mut())
                .zip(controller.commands())
                .enumerate()
            {
                // Saturated wheel speeds are finite and within the limit: this cannot refuse.
                if r.servos.sync_write(&u.wheels, p).is_err() {
                    zero_packet(&r.servos, p);
                }
                if let (Some(chip), Some(m)) = (&r.chip, bus.messages.get_mut(i)) {
                    *m = chip.message(scenario, i, t, measured, twists);
                }
            }
        } else {
            if stale_since.is_none() {
                stale_since = Some(wake);
                timing.stale_stops += 1;
            }
            bus.zero_packets();
            tick.stale = true;
        }
        if let Err((robot, error)) = bus.send() {
            return Ending::LinkFailed { robot, error };
        }
        let done = Instant::now();
        tick.latency = done.saturating_duration_since(wake);
        tick.missed = done > clock.planned(k + 1);
        timing.record(&tick);
        if law {
            let frame = controller.frame(k as f64 * scenario.period_secs, measured, measured);
            observer.control(&frame, &tick, &bus.packets);
        }
        observer.tick(&tick, &bus.packets);
        if let Some(since) = stale_since
            && !options.resume
            && wake.saturating_duration_since(since) > options.stale_exit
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

/// Opens every robot's link (`paths` in robot index order, each a serial port, or
/// `mcu:PORT` / `mcu-edge:PORT` for a robot reached through its chip) at `baud` and brings it
/// up: a servo link's servos (PING each, wheel mode, torque on), a chip its configuration. On a
/// failure the robots already up are sent torque off, and the error names the robot, its port
/// and what failed; no wheel has been commanded.
pub fn open_robots(scenario: &Scenario, paths: &[String], baud: u32) -> Result<Vec<Robot>, String> {
    let servos = WheelServos::<f64>::paper();
    let mut robots: Vec<Robot> = Vec::with_capacity(paths.len());
    for (i, (name, path)) in scenario.names.iter().zip(paths).enumerate() {
        let (wire, port) = Wire::parse(path);
        let failed = match crate::link::SerialLink::open(port, baud) {
            Ok(mut link) => {
                let up = if wire == Wire::Servos {
                    crate::link::bring_up(&mut link, &servos)
                        .map(|()| None)
                        .map_err(|e| e.to_string())
                } else {
                    let mut chip = ChipLink::new(wire, scenario.sample_count());
                    chip.bring_up(&mut link, scenario, i).map(|()| Some(chip))
                };
                match up {
                    Ok(chip) => {
                        robots.push(Robot {
                            name: name.clone(),
                            link: Box::new(link),
                            servos,
                            chip,
                        });
                        continue;
                    }
                    Err(e) => format!("robot '{name}' on {port}: {e}; no wheel was commanded"),
                }
            }
            Err(e) => {
                format!("robot '{name}': cannot open its link {port}: {e}; no wheel was commanded")
            }
        };
        for r in &mut robots {
            r.torque_off(None, None);
        }
        return Err(failed);
    }
    Ok(robots)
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
