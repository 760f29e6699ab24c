//! `lf replay LOG.mcap`: every tick of an `lf drive` log recomputed from what it logged (the
//! scenario, each tick's index and measured poses) through the same controller, and compared
//! with the commands it logged and what each link was sent: the largest twist and register
//! differences, zero when the run is reproduced bit for bit. A servo bus's or a chip's record
//! is the SYNC WRITE packet of the robot's wheels (its registers compared); a `cmd_vel`'s
//! (`--ros2`) is the CDR payload of the Twist or TwistStamped written (its twist compared, bit
//! for bit, with the max twist difference). The log of a process of `lf drive --only` is
//! refused: its followers fed forward their parents' twists as heard from the other
//! processes, which it does not log.

use crate::session::Failure;
use lf_core::{Pose, Saturated};
use lf_dynamixel::{WHEEL_PACKET_LEN, WheelServos};
use lf_foxglove::{DriveControl, DriveLinks};
use lf_sim::{Controller, Scenario};
use prost::Message;
use std::collections::HashMap;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct ReplayArgs {
    /// The MCAP log of an `lf drive` run (`--mcap`).
    log: PathBuf,
}

/// The Moving Speed registers of a SYNC WRITE packet (`lf-dynamixel`'s parser: header,
/// length and checksum checked); none for anything else.
fn registers(packet: &[u8]) -> Vec<u16> {
    // The parameters: address, bytes a servo (2), then (ID, lo, hi) a servo.
    match lf_dynamixel::parse_packet(packet) {
        Ok((p, _)) if p.code == lf_dynamixel::Instruction::SyncWrite as u8 => p
            .params
            .get(2..)
            .unwrap_or_default()
            .chunks_exact(3)
            .map(|c| u16::from_le_bytes([c[1], c[2]]))
            .collect(),
        _ => Vec::new(),
    }
}

/// How a link's record differs from what the recomputed command `u` would have sent.
enum Sent {
    /// A servo packet: the largest Moving Speed register difference (1 when any other byte
    /// differs).
    Registers(u32),
    /// A `cmd_vel` payload: the largest difference of its twist (`f64::INFINITY` when it
    /// does not decode).
    Twist(f64),
}

/// 0 when `a` and `b` are the same bits, else their difference (at least the smallest normal).
fn bit_diff(a: f64, b: f64) -> f64 {
    if a.to_bits() == b.to_bits() {
        0.0
    } else {
        (a - b).abs().max(f64::MIN_POSITIVE)
    }
}

/// `record` (what a link was sent) against what `u` sends on it: a CDR payload (little-endian
/// encapsulation `00 01 00 00`) is a ROS 2 twist, 52 bytes a Twist and longer a TwistStamped;
/// anything else a servo packet.
fn compare(servos: &WheelServos<f64>, u: &Saturated<f64>, record: &[u8]) -> Sent {
    if record.starts_with(&[0x00, 0x01, 0x00, 0x00]) {
        let sent = if record.len() == 52 {
            lf_ros2::cdr::decode::<lf_ros2::msg::Twist>(record).ok()
        } else {
            lf_ros2::cdr::decode::<lf_ros2::msg::TwistStamped>(record)
                .ok()
                .map(|m| m.twist)
        };
        let Some(sent) = sent else {
            return Sent::Twist(f64::INFINITY);
        };
        let mine = lf_ros2::msg::Twist::body(&u.twist);
        let pairs = [
            (mine.linear.x, sent.linear.x),
            (mine.linear.y, sent.linear.y),
            (mine.linear.z, sent.linear.z),
            (mine.angular.x, sent.angular.x),
            (mine.angular.y, sent.angular.y),
            (mine.angular.z, sent.angular.z),
        ];
        return Sent::Twist(pairs.iter().fold(0.0, |d, &(a, b)| d.max(bit_diff(a, b))));
    }
    let mut packet = [0u8; WHEEL_PACKET_LEN];
    let mine = servos
        .sync_write(&u.wheels, &mut packet)
        .map(|(_, r)| r.to_vec())
        .unwrap_or_default();
    let mut diff = mine
        .iter()
        .zip(registers(record))
        .fold(0, |d, (a, b)| d.max(u32::from(a.abs_diff(b))));
    if packet.as_slice() != record {
        diff = diff.max(1);
    }
    Sent::Registers(diff)
}

fn bad(path: &str, why: impl std::fmt::Display) -> Failure {
    Failure::Input(format!("{path}: {why}"))
}

/// `lf replay`: exit 0 when every tick is reproduced exactly, 1 when any differs.
pub fn replay(args: &ReplayArgs) -> Result<u8, Failure> {
    let path = args.log.display().to_string();
    let bytes = std::fs::read(&args.log).map_err(|e| bad(&path, e))?;
    let summary = mcap::Summary::read(&bytes)
        .map_err(|e| bad(&path, e))?
        .ok_or_else(|| bad(&path, "no summary section (a log cut short?)"))?;
    let toml = summary
        .metadata_indexes
        .iter()
        .filter(|i| i.name == "scenario")
        .find_map(|i| mcap::read::metadata(&bytes, i).ok())
        .and_then(|m| m.metadata.get("toml").cloned())
        .ok_or_else(|| bad(&path, "no scenario metadata"))?;
    let scenario = Scenario::from_toml(&toml, &format!("{path} metadata"))?;
    let mut controls = Vec::new();
    let mut links: HashMap<u64, DriveLinks> = HashMap::new();
    for m in mcap::MessageStream::new(&bytes).map_err(|e| bad(&path, e))? {
        let m = m.map_err(|e| bad(&path, e))?;
        match m.channel.topic.as_str() {
            "/drive/control" => {
                controls.push(DriveControl::decode(&*m.data).map_err(|e| bad(&path, e))?)
            }
            "/drive/links" => {
                let l = DriveLinks::decode(&*m.data).map_err(|e| bad(&path, e))?;
                links.insert(l.k, l);
            }
            _ => {}
        }
    }
    if controls.is_empty() {
        return Err(bad(
            &path,
            "no /drive/control messages: not the log of an lf drive run",
        ));
    }
    if links
        .values()
        .any(|l| l.links.iter().any(|r| r.bytes.is_empty()))
    {
        return Err(bad(
            &path,
            "the log of one process of lf drive --only: the twists its followers fed forward were heard from the other processes and are not in the log, so its ticks cannot be recomputed",
        ));
    }
    let n = scenario.robots();
    let servos = WheelServos::<f64>::paper();
    let mut controller = Controller::new(&scenario)
        .map_err(|e| bad(&path, format!("its scenario's tree cannot run: {e}")))?;
    let mut measured = vec![Pose::default(); n];
    let (mut twist_diff, mut register_diff, mut compared) = (0.0_f64, 0_u32, 0_usize);
    for c in &controls {
        for (p, xyz) in measured.iter_mut().zip(c.measured.chunks_exact(3)) {
            *p = Pose::new(xyz[0], xyz[1], xyz[2]);
        }
        let t = c.k as f64 * scenario.period_secs;
        if t.to_bits() != c.t.to_bits() {
            twist_diff = f64::INFINITY;
        }
        if controller.step(t, &measured).is_err() {
            twist_diff = f64::INFINITY;
            continue;
        }
        for (u, logged) in controller.commands().iter().zip(c.commands.chunks_exact(3)) {
            for (a, b) in [u.twist.vx, u.twist.vy, u.twist.omega].iter().zip(logged) {
                twist_diff = twist_diff.max(bit_diff(*a, *b));
            }
        }
        if let Some(sent) = links.get(&c.k) {
            for (u, link) in controller.commands().iter().zip(&sent.links) {
                match compare(&servos, u, &link.bytes) {
                    Sent::Twist(d) => twist_diff = twist_diff.max(d),
                    Sent::Registers(d) => register_diff = register_diff.max(d),
                }
            }
            compared += 1;
        }
    }
    println!(
        "replay: ticks={} links_compared={} max_twist_diff={:e} max_register_diff={}",
        controls.len(),
        compared,
        twist_diff,
        register_diff
    );
    Ok(u8::from(
        twist_diff != 0.0 || register_diff != 0 || compared != controls.len(),
    ))
}
