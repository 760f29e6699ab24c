//! Vicon Tracker's stream in: the datagram format is `lf-vicon`'s (re-exported here); the
//! receiver's thread parses each datagram whole, drops those of other senders
//! (`--vicon-from`), follows Tracker's restarts of its frame numbers and fills a
//! [`PoseSlot`] with the frames (docs/real-robots.md, "The Vicon stream").
//!
//! A jump back of more than [`RESTART_JUMP`] frames is taken as Tracker restarting (its frame
//! numbers start again): it is counted and the new numbering followed; a smaller jump back is
//! an old frame, which the slot drops.

pub use lf_vicon::*;

use crate::poses::{Counter, Counts, PoseSlot, PoseSource, Used};
use lf_core::Pose;
use std::collections::HashMap;
use std::io;
use std::net::{IpAddr, SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A jump back in frame numbers larger than this is a Tracker restart, not an old frame
/// (10 s at Tracker's 100 Hz).
pub const RESTART_JUMP: u32 = 1_000;

/// Where the Vicon stream is received, and from whom.
#[derive(Debug, Clone, PartialEq)]
pub struct ViconOptions {
    /// The address to bind: the lab network's interface and Tracker's port.
    pub bind: SocketAddr,
    /// Accept datagrams from this source address only.
    pub from: Option<IpAddr>,
    /// Vicon object names of the robots, in robot index order.
    pub names: Vec<String>,
}

impl ViconOptions {
    /// Whether every name fits Tracker's 24-byte name field; the error names the first that
    /// does not.
    pub fn check_names(names: &[String]) -> Result<(), String> {
        match names.iter().find(|n| n.is_empty() || n.len() > NAME_LEN) {
            Some(n) => Err(format!(
                "'{n}' cannot be a Vicon object's name (1 to {} bytes): map it in the scenario's [vicon] names",
                NAME_LEN
            )),
            None => Ok(()),
        }
    }

    /// Parses `[HOST:]PORT` (HOST default 0.0.0.0; a bare PORT or `HOST:PORT`).
    pub fn parse_bind(text: &str) -> Result<SocketAddr, String> {
        let with_host = if text.contains(':') {
            text.to_string()
        } else {
            format!("0.0.0.0:{text}")
        };
        with_host.parse().map_err(|_| {
            format!(
                "--vicon {text}: expected [HOST:]PORT with HOST an IP address (Tracker's port is {DEFAULT_PORT})"
            )
        })
    }
}

/// The receiving thread of the Vicon stream: it fills a [`PoseSlot`] until dropped, and is
/// the loop's [`PoseSource`] (the slot's frames, the counts of both).
#[derive(Debug)]
pub struct ViconReceiver {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    local: SocketAddr,
    slot: Arc<PoseSlot>,
    counters: Arc<Counters>,
}

/// What the receiver counted of its wire.
#[derive(Debug, Default)]
struct Counters {
    received: Counter,
    malformed: Counter,
    foreign: Counter,
    restarts: Counter,
}

/// Tracker's frame numbers as the slot's stamps: the number in the low 32 bits, the restarts
/// seen so far above it, so that the stamps of a new numbering are newer than every old one.
#[derive(Debug, Default)]
struct Numbering {
    restarts: u64,
}

impl Numbering {
    /// The stamp of frame number `frame`, given the slot's newest stamp; `true` with it when
    /// this frame restarts the numbering (a jump back of more than [`RESTART_JUMP`] frames
    /// from the newest frame used of the current numbering).
    fn stamp(&mut self, frame: u32, newest: Option<u64>) -> (u64, bool) {
        let current = newest
            .filter(|n| n >> 32 == self.restarts)
            .map(|n| n as u32);
        let restart = current.is_some_and(|n| frame <= n && n - frame > RESTART_JUMP);
        if restart {
            self.restarts += 1;
        }
        ((self.restarts << 32) | u64::from(frame), restart)
    }
}

impl ViconReceiver {
    /// Binds the socket (an error names the address) and starts receiving into `slot`.
    pub fn start(options: &ViconOptions, slot: Arc<PoseSlot>) -> io::Result<Self> {
        let socket = UdpSocket::bind(options.bind)?;
        socket.set_read_timeout(Some(Duration::from_millis(50)))?;
        let local = socket.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let index: HashMap<Vec<u8>, usize> = options
            .names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.as_bytes().to_vec(), i))
            .collect();
        let from = options.from;
        let flag = Arc::clone(&stop);
        let counters = Arc::new(Counters::default());
        let (into, counts) = (Arc::clone(&slot), Arc::clone(&counters));
        let thread = std::thread::Builder::new()
            .name("lf-vicon".into())
            .spawn(move || receive(&socket, &into, &counts, &index, from, &flag))?;
        Ok(Self {
            stop,
            thread: Some(thread),
            local,
            slot,
            counters,
        })
    }

    /// The bound address (the port, if 0 was asked).
    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }
}

impl PoseSource for ViconReceiver {
    fn newest(&self, out: &mut [Pose<f64>]) -> Option<Used> {
        self.slot.newest(out)
    }

    fn counts(&self) -> Counts {
        let c = &self.counters;
        Counts {
            received: c.received.get(),
            malformed: c.malformed.get(),
            foreign: c.foreign.get(),
            restarts: c.restarts.get(),
            ..self.slot.counts()
        }
    }
}

impl Drop for ViconReceiver {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn receive(
    socket: &UdpSocket,
    slot: &PoseSlot,
    counters: &Counters,
    index: &HashMap<Vec<u8>, usize>,
    from: Option<IpAddr>,
    stop: &AtomicBool,
) {
    let mut buf = vec![0u8; 65_536];
    let mut numbering = Numbering::default();
    while !stop.load(Ordering::Relaxed) {
        let Ok((len, source)) = socket.recv_from(&mut buf) else {
            continue;
        };
        let arrival = Instant::now();
        counters.received.bump();
        if from.is_some_and(|ip| ip != source.ip()) {
            counters.foreign.bump();
            continue;
        }
        let bytes = buf.get(..len).unwrap_or_default();
        match Datagram::parse(bytes, |name| index.contains_key(name)) {
            Ok(d) => {
                let poses = d.objects().filter_map(|o| {
                    index
                        .get(o.name)
                        .map(|&i| (i, Pose::new(o.x, o.y, o.theta)))
                });
                let (stamp, restart) = numbering.stamp(d.frame, slot.newest_stamp());
                if restart {
                    counters.restarts.bump();
                }
                slot.offer(stamp, poses, arrival);
            }
            Err(_) => counters.malformed.bump(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_restart_is_followed_and_old_frames_are_not() {
        let slot = PoseSlot::new(1);
        let mut numbering = Numbering::default();
        let now = Instant::now();
        let mut offer = |frame: u32, x: f64| {
            let (stamp, restart) = numbering.stamp(frame, slot.newest_stamp());
            (
                slot.offer(stamp, [(0, Pose::new(x, 0.0, 0.0))].into_iter(), now),
                restart,
            )
        };
        assert_eq!(offer(5_000, 1.0), (true, false));
        // Within RESTART_JUMP back: old frames, dropped by the slot.
        assert_eq!(offer(4_999, 9.0), (false, false));
        assert_eq!(offer(5_000, 9.0), (false, false));
        // Tracker restarted: frame numbers begin again near 0, and are followed.
        assert_eq!(offer(3, 2.0), (true, true));
        assert_eq!(offer(4, 3.0), (true, false));
        let mut out = [Pose::default(); 1];
        let used = slot.newest(&mut out).map(|u| u.stamp);
        assert_eq!(used, Some((1 << 32) | 4));
        assert_eq!(out[0], Pose::new(3.0, 0.0, 0.0));
        assert_eq!(slot.counts().old, 2);
    }
}
