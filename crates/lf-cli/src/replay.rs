//! `lf replay LOG.mcap`: every tick of an `lf drive` log recomputed from what it logged (the
//! scenario, each tick's index and measured poses) through the same controller, and compared
//! with the commands it logged and the bytes it sent: the largest twist and register
//! differences, zero when the run is reproduced bit for bit.

use crate::session::Failure;
use lf_core::Pose;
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
    let n = scenario.robots();
    let servos = WheelServos::<f64>::paper();
    let mut controller = Controller::new(&scenario)
        .map_err(|e| bad(&path, format!("its scenario's tree cannot run: {e}")))?;
    let mut measured = vec![Pose::default(); n];
    let (mut twist_diff, mut register_diff, mut compared) = (0.0_f64, 0_u32, 0_usize);
    let mut packet = [0u8; WHEEL_PACKET_LEN];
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
                let d = if a.to_bits() == b.to_bits() {
                    0.0
                } else {
                    (a - b).abs().max(f64::MIN_POSITIVE)
                };
                twist_diff = twist_diff.max(d);
            }
        }
        if let Some(sent) = links.get(&c.k) {
            for (u, link) in controller.commands().iter().zip(&sent.links) {
                let mine = servos
                    .sync_write(&u.wheels, &mut packet)
                    .map(|(_, r)| r.to_vec())
                    .unwrap_or_default();
                for (a, b) in mine.iter().zip(registers(&link.bytes)) {
                    register_diff = register_diff.max(u32::from(a.abs_diff(b)));
                }
                if packet.as_slice() != &link.bytes[..] {
                    register_diff = register_diff.max(1);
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
