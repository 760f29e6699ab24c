//! Commands out: each robot's [`CommandSink`], the one seam between the loop and whatever
//! moves a robot. A tick stages every robot's command (or zero), then sends them in robot
//! index order; at the end every sink parks its robot. Here: [`ServoSink`], the robot's
//! servos straight on its link (the PC sends the SYNC WRITE); `crate::chip::ChipSink`, the
//! robot's chip (`mcu:` / `mcu-edge:`).

use crate::chip::ChipLink;
use crate::link::Link;
use lf_core::{Pose, Saturated};
use lf_dynamixel::{WHEEL_PACKET_LEN, WheelServos};
use std::io;
use std::time::Duration;

/// What a tick gives robot `robot`'s sink: its command and what a sink running its own law
/// needs of the others.
#[derive(Debug, Clone, Copy)]
pub struct Command<'a> {
    /// Trajectory time of the sample, s.
    pub t: f64,
    /// The robot's index.
    pub robot: usize,
    /// Every robot's saturated command, N (this robot's is `commands[robot]`).
    pub commands: &'a [Saturated<f64>],
    /// Every robot's measured pose, N.
    pub measured: &'a [Pose<f64>],
}

impl Command<'_> {
    /// This robot's saturated command (zero if the index is out of range).
    pub fn own(&self) -> Saturated<f64> {
        self.commands
            .get(self.robot)
            .copied()
            .unwrap_or(lf_control::STILL)
    }
}

/// One robot's way to its wheels. A tick calls [`CommandSink::command`] or
/// [`CommandSink::zero`], then [`CommandSink::send`]; neither allocates.
pub trait CommandSink: Send {
    /// Stages this tick's command.
    fn command(&mut self, command: &Command<'_>);
    /// Stages zero speed (a stale stop).
    fn zero(&mut self);
    /// Sends what is staged.
    fn send(&mut self) -> io::Result<()>;
    /// Zero speed then torque off, best effort (the end of every run): a sink whose link
    /// fails here is past reach.
    fn park(&mut self);
    /// Torque off at once, best effort, nothing awaited: a bring-up that failed on another
    /// robot, before any wheel was commanded.
    fn release(&mut self);
    /// What this tick put on the wire, for the log (`/drive/links`): replaces `out`'s bytes.
    fn record(&self, out: &mut Vec<u8>);
    /// How it reached its robot, for the bring-up line.
    fn describe(&self) -> &'static str;
    /// Its chip's figures, when it reaches its robot through one.
    fn chip(&self) -> Option<&ChipLink> {
        None
    }
}

/// A robot's servos straight on its link: one SYNC WRITE of Moving Speed a tick.
pub struct ServoSink {
    link: Box<dyn Link>,
    servos: WheelServos<f64>,
    packet: [u8; WHEEL_PACKET_LEN],
}

impl ServoSink {
    /// On `link`, its servos brought up already.
    pub fn new(link: Box<dyn Link>, servos: WheelServos<f64>) -> Self {
        let mut packet = [0u8; WHEEL_PACKET_LEN];
        zero_packet(&servos, &mut packet);
        Self {
            link,
            servos,
            packet,
        }
    }

    fn torque_off(&mut self) {
        let mut off = [0u8; 32];
        let n = self.servos.torque_off(&mut off).unwrap_or(0);
        let _ = self.link.send(off.get(..n).unwrap_or_default());
    }
}

/// A SYNC WRITE of zero Moving Speed to the robot's four servos into `out`.
pub fn zero_packet(servos: &WheelServos<f64>, out: &mut [u8; WHEEL_PACKET_LEN]) -> usize {
    servos.sync_write(&[0.0; 4], out).map_or(0, |(n, _)| n)
}

/// The SYNC WRITE of `command`'s wheel speeds into `out`: what the PC sends a servo link,
/// and what it logs for a chip (whose own packet comes from the same registers, in f32).
pub fn wheel_packet(
    servos: &WheelServos<f64>,
    command: &Saturated<f64>,
    out: &mut [u8; WHEEL_PACKET_LEN],
) {
    // Saturated wheel speeds are finite and within the limit: this cannot refuse.
    if servos.sync_write(&command.wheels, out).is_err() {
        zero_packet(servos, out);
    }
}

impl CommandSink for ServoSink {
    fn command(&mut self, command: &Command<'_>) {
        wheel_packet(&self.servos, &command.own(), &mut self.packet);
    }

    fn zero(&mut self) {
        zero_packet(&self.servos, &mut self.packet);
    }

    fn send(&mut self) -> io::Result<()> {
        self.link.send(&self.packet)
    }

    fn park(&mut self) {
        self.zero();
        let _ = self.send();
        self.torque_off();
    }

    fn release(&mut self) {
        self.torque_off();
    }

    fn record(&self, out: &mut Vec<u8>) {
        out.clear();
        out.extend_from_slice(&self.packet);
    }

    fn describe(&self) -> &'static str {
        "4 servos answer, wheel mode, torque on"
    }
}

/// How long the end of a run waits for a chip's answer to its last `Halt`.
pub const PARK_ACK_WAIT: Duration = Duration::from_millis(50);

/// A robot another process drives: this loop computes its law (its followers here need its
/// twist) but sends it nothing.
pub struct Elsewhere;

impl CommandSink for Elsewhere {
    fn command(&mut self, _command: &Command<'_>) {}

    fn zero(&mut self) {}

    fn send(&mut self) -> io::Result<()> {
        Ok(())
    }

    fn park(&mut self) {}

    fn release(&mut self) {}

    fn record(&self, out: &mut Vec<u8>) {
        out.clear();
    }

    fn describe(&self) -> &'static str {
        "driven by another process"
    }
}
