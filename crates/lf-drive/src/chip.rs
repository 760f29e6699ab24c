//! A robot wired through its chip (the firmware's `chip` binary) instead of straight to its
//! servos: the link carries `lf-link` messages, the chip sends the SYNC WRITE. Two ways
//! (docs/real-robots.md, "Three ways to wire a lab"): `mcu:PATH`, the PC's law's twist, which
//! the chip saturates and turns into registers; `mcu-edge:PATH`, the poses its edge needs,
//! and the chip runs the robot's edge law itself.

use crate::link::Link;
use crate::sink::{Command, CommandSink, PARK_ACK_WAIT, wheel_packet, zero_packet};
use lf_control::Scenario;
use lf_core::FormationKind;
use lf_dynamixel::{WHEEL_PACKET_LEN, WheelServos};
use lf_link::{Decoder, MAX_FRAME, Message};
use std::io;
use std::time::{Duration, Instant};

/// How the PC reaches a robot's wheels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wire {
    /// Its servos, straight: the PC sends the SYNC WRITE.
    Servos,
    /// Its chip, sent the twist the PC's law computed (`mcu:PATH`).
    Chip,
    /// Its chip, sent the poses its edge needs; the chip runs the law (`mcu-edge:PATH`).
    ChipEdge,
}

impl Wire {
    /// A `--bus` path's wire and the port: `mcu:PATH`, `mcu-edge:PATH` or a plain `PATH`.
    pub fn parse(path: &str) -> (Wire, &str) {
        if let Some(p) = path.strip_prefix("mcu-edge:") {
            (Wire::ChipEdge, p)
        } else if let Some(p) = path.strip_prefix("mcu:") {
            (Wire::Chip, p)
        } else {
            (Wire::Servos, path)
        }
    }
}

/// How long the chip has to acknowledge its `Config` at bring-up, and how many tries.
pub const CONFIG_TIMEOUT: Duration = Duration::from_millis(200);
/// Tries of the `Config` before the chip is declared silent.
pub const CONFIG_TRIES: usize = 5;

/// The PC's side of one chip: the messages it sends and what the chip answered.
#[derive(Debug, Clone)]
pub struct ChipLink {
    /// Commands or poses.
    pub wire: Wire,
    decoder: Decoder,
    seq: u16,
    /// The message being sent, encoded for the link.
    encoded: [u8; MAX_FRAME],
    /// Instructions the chip reported for each message it acted on (room for the run's messages
    /// is made at the start: nothing is allocated a tick).
    pub instructions: Vec<u32>,
    /// The chip's watchdog stops, as it last reported them.
    pub watchdog_stops: u16,
    /// Messages the chip dropped, as it last reported them.
    pub dropped: u16,
    /// Acks received.
    pub acks: u64,
}

impl ChipLink {
    /// Ready for a run of `messages` messages.
    pub fn new(wire: Wire, messages: usize) -> Self {
        Self {
            wire,
            decoder: Decoder::default(),
            seq: 0,
            encoded: [0; MAX_FRAME],
            instructions: Vec::with_capacity(messages.min(1 << 22)),
            watchdog_stops: 0,
            dropped: 0,
            acks: 0,
        }
    }

    /// Sends `message` with the next sequence number (the one given is replaced).
    pub fn send(&mut self, link: &mut dyn Link, message: Message) -> io::Result<()> {
        self.seq = self.seq.wrapping_add(1);
        let m = message.with_seq(self.seq);
        let n = m.encode(&mut self.encoded);
        link.send(self.encoded.get(..n).unwrap_or_default())
    }

    /// Reads what the chip has answered so far, without waiting; returns the acks read.
    pub fn drain(&mut self, link: &mut dyn Link) -> io::Result<usize> {
        self.read(link, Duration::ZERO)
    }

    /// Reads the chip's answers for up to `wait` (the last ones, at the end of a run).
    pub fn read_for(&mut self, link: &mut dyn Link, wait: Duration) -> io::Result<usize> {
        self.read(link, wait)
    }

    fn read(&mut self, link: &mut dyn Link, wait: Duration) -> io::Result<usize> {
        let mut buf = [0u8; 256];
        let mut acks = 0;
        loop {
            let n = link.receive(&mut buf, wait)?;
            for &b in buf.get(..n).unwrap_or_default() {
                if let Some(Message::Ack {
                    instructions,
                    watchdog_stops,
                    dropped,
                    ..
                }) = self.decoder.push(b)
                {
                    acks += 1;
                    self.acks += 1;
                    self.watchdog_stops = watchdog_stops;
                    self.dropped = dropped;
                    if self.instructions.len() < self.instructions.capacity() {
                        self.instructions.push(instructions);
                    }
                }
            }
            if n < buf.len() {
                return Ok(acks);
            }
        }
    }

    /// Brings the chip up: its `Config` (the period, and robot `robot`'s edge for
    /// `mcu-edge`) until it is acknowledged, up to [`CONFIG_TRIES`] times.
    pub fn bring_up(
        &mut self,
        link: &mut dyn Link,
        scenario: &Scenario,
        robot: usize,
    ) -> Result<(), String> {
        let config = config(scenario, robot, self.wire)?;
        for _ in 0..CONFIG_TRIES {
            self.send(link, config).map_err(|e| e.to_string())?;
            let deadline = Instant::now() + CONFIG_TIMEOUT;
            while let Some(left) = deadline.checked_duration_since(Instant::now()) {
                if self
                    .read(link, left.min(Duration::from_millis(20)))
                    .map_err(|e| e.to_string())?
                    > 0
                {
                    // The Config's instructions are not a tick's.
                    self.instructions.clear();
                    return Ok(());
                }
            }
        }
        Err(format!(
            "its chip does not acknowledge its configuration ({CONFIG_TRIES} tries, {} ms each)",
            CONFIG_TIMEOUT.as_millis()
        ))
    }

    /// The message of a tick: the robot's twist (`mcu`), or its pose, its parent's
    /// (`parent`) and the parent's twist at `t` (`mcu-edge`); `None` for servos.
    pub fn message(&self, command: &Command<'_>, parent: Option<usize>) -> Option<Message> {
        let f = |v: f64| v as f32;
        let three = |a: [f64; 3]| a.map(f);
        let twist = |i: usize| command.commands.get(i).map(|u| three(u.twist.to_array()));
        match self.wire {
            Wire::Servos => None,
            Wire::Chip => twist(command.robot).map(|twist| Message::Twist { seq: 0, twist }),
            Wire::ChipEdge => {
                let p = parent?;
                Some(Message::Poses {
                    seq: 0,
                    t: f(command.t),
                    own: three(command.measured.get(command.robot)?.to_array()),
                    parent: three(command.measured.get(p)?.to_array()),
                    parent_twist: twist(p)?,
                })
            }
        }
    }
}

/// A robot reached through its chip: a tick's message on its link (`None`: zero speed, a
/// `Halt`), and the SYNC WRITE the chip will make of it kept for the log.
pub struct ChipSink {
    link: Box<dyn Link>,
    chip: ChipLink,
    servos: WheelServos<f64>,
    /// The robot's parent, for `mcu-edge`.
    parent: Option<usize>,
    message: Option<Message>,
    packet: [u8; WHEEL_PACKET_LEN],
}

impl ChipSink {
    /// Robot `robot` of `scenario` on `link`, its chip brought up already.
    pub fn new(
        link: Box<dyn Link>,
        chip: ChipLink,
        servos: WheelServos<f64>,
        scenario: &Scenario,
        robot: usize,
    ) -> Self {
        let mut packet = [0u8; WHEEL_PACKET_LEN];
        zero_packet(&servos, &mut packet);
        Self {
            link,
            chip,
            servos,
            parent: scenario.parent(robot),
            message: None,
            packet,
        }
    }

    fn halt(&mut self, torque_off: bool) -> io::Result<()> {
        let halt = Message::Halt { seq: 0, torque_off };
        self.chip.send(self.link.as_mut(), halt)
    }
}

impl CommandSink for ChipSink {
    fn command(&mut self, command: &Command<'_>) {
        wheel_packet(&self.servos, &command.own(), &mut self.packet);
        self.message = self.chip.message(command, self.parent);
    }

    fn zero(&mut self) {
        zero_packet(&self.servos, &mut self.packet);
        self.message = None;
    }

    fn send(&mut self) -> io::Result<()> {
        match self.message {
            Some(m) => self.chip.send(self.link.as_mut(), m)?,
            None => self.halt(false)?,
        }
        self.chip.drain(self.link.as_mut()).map(|_| ())
    }

    fn park(&mut self) {
        self.zero();
        let _ = self.halt(true);
        let _ = self.chip.read_for(self.link.as_mut(), PARK_ACK_WAIT);
    }

    fn release(&mut self) {
        let _ = self.halt(true);
    }

    fn record(&self, out: &mut Vec<u8>) {
        out.clear();
        out.extend_from_slice(&self.packet);
    }

    fn describe(&self) -> &'static str {
        match self.chip.wire {
            Wire::ChipEdge => "its chip answers; it runs its edge's law",
            _ => "its chip answers; it saturates and drives the servos",
        }
    }

    fn chip(&self) -> Option<&ChipLink> {
        Some(&self.chip)
    }
}

/// Robot `robot`'s `Config`: the period and, for `mcu-edge`, its edge, which must be a
/// rigid-body formation (what the chip's law knows).
fn config(scenario: &Scenario, robot: usize, wire: Wire) -> Result<Message, String> {
    let period_us = (scenario.period_secs * 1e6)
        .round()
        .clamp(1.0, f64::from(u32::MAX)) as u32;
    let edge = robot.checked_sub(1).and_then(|e| scenario.edges.get(e));
    let (gains, distance, angle, min_distance) = match (wire, edge) {
        (Wire::ChipEdge, None) => {
            return Err("mcu-edge: the leader has no edge for its chip to run (use mcu:)".into());
        }
        (Wire::ChipEdge, Some(e)) => match *e.formation().kind() {
            FormationKind::RigidBody { distance, angle } => {
                let g = e.follower().gains();
                (
                    [g.k_distance(), g.k_alpha(), g.k_theta()],
                    distance,
                    angle,
                    e.follower().min_distance(),
                )
            }
            _ => {
                return Err(
                    "mcu-edge: the chip runs rigid-body edges only (this one is not; use mcu:)"
                        .into(),
                );
            }
        },
        _ => ([0.0; 3], 0.0, 0.0, 0.0),
    };
    Ok(Message::Config {
        seq: 0,
        period_us,
        gains: gains.map(|g| g as f32),
        distance: distance as f32,
        angle: angle as f32,
        min_distance: min_distance as f32,
    })
}

/// The chips' figures for the summary: `chips: N, instructions a frame median M (max X), …`.
pub fn summary_line(chips: &[&ChipLink]) -> Option<String> {
    if chips.is_empty() {
        return None;
    }
    let mut all: Vec<u32> = chips
        .iter()
        .flat_map(|c| c.instructions.iter().copied())
        .collect();
    all.sort_unstable();
    let median = all.get(all.len() / 2).copied();
    let max = all.last().copied();
    let stops: u32 = chips.iter().map(|c| u32::from(c.watchdog_stops)).sum();
    let dropped: u32 = chips.iter().map(|c| u32::from(c.dropped)).sum();
    let acks: u64 = chips.iter().map(|c| c.acks).sum();
    Some(format!(
        "chips: {} robots, {acks} frames acknowledged, instructions a frame median {} (max {}), watchdog stops {stops}, frames dropped {dropped}",
        chips.len(),
        median.map_or("-".into(), |m| m.to_string()),
        max.map_or("-".into(), |m| m.to_string()),
    ))
}
