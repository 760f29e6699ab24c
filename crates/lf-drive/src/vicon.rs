//! Vicon Tracker's stream in: the datagram format is `lf-vicon`'s (re-exported here); the
//! receiver's thread parses each datagram whole, drops those of other senders
//! (`--vicon-from`), follows Tracker's restarts of its frame numbers and fills a
//! [`PoseSlot`] with the frames (docs/real-robots.md, "The Vicon stream").
//!
//! A jump back of more than [`RESTART_JUMP`] frames may be Tracker restarting (its frame
//! numbers start again): the new numbering is followed, and the restart counted, once
//! [`RESTART_CONFIRM`] of its frames came in a row, with no newer frame of the old numbering
//! among them; until then the old numbering's frames go on being used and the new one's are
//! dropped (counted as old). A smaller jump back is an old frame, which the slot drops.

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
                "'{n}' cannot be a Vicon object's name (1 to {} bytes): map it in the scenario's [mocap] names",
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
    /// Frames of a new numbering not (yet) confirmed as a restart.
    unconfirmed: Counter,
}

/// Frames of a new numbering, in a row, that make a restart of Tracker's frame numbers: a
/// restart is followed only once this many frames of the new numbering have come, each a
/// little after the one before ([`RESTART_STEP`]). At 100 Hz that is 50 ms of Tracker's
/// stream, at 1 kHz 5 ms: a real restart costs the loop that long (frames of the old
/// numbering no longer come, so the poses age, within `--stale` at the defaults), while a stray
/// datagram, or the same old frame sent again and again, never makes five frames in a row.
pub const RESTART_CONFIRM: u32 = 5;

/// Largest step between two frames of a new numbering that still counts them as in a row (a
/// few lost datagrams).
pub const RESTART_STEP: u32 = 10;

/// What became of a datagram's frame number.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Numbered {
    /// Its stamp in the numbering followed (the slot drops it if not newer than the newest).
    Stamp(u64),
    /// The frame confirmed a restart: its stamp in the new numbering.
    Restart(u64),
    /// A frame of a new numbering not yet confirmed: dropped.
    Unconfirmed,
}

/// Tracker's frame numbers as the slot's stamps: the number in the low 32 bits, the restarts
/// followed so far above it, so that the stamps of a new numbering are newer than every old
/// one.
#[derive(Debug, Default)]
struct Numbering {
    restarts: u64,
    /// The last frame of a new numbering and how many came in a row, until it is confirmed.
    candidate: Option<(u32, u32)>,
}

impl Numbering {
    /// What frame number `frame` is, given the slot's newest stamp: a jump back of more than
    /// [`RESTART_JUMP`] frames from the newest frame used of the current numbering begins a
    /// new numbering, followed once [`RESTART_CONFIRM`] frames of it came in a row.
    fn stamp(&mut self, frame: u32, newest: Option<u64>) -> Numbered {
        let current = newest
            .filter(|n| n >> 32 == self.restarts)
            .map(|n| n as u32);
        let jump_back = current.is_some_and(|n| frame <= n && n - frame > RESTART_JUMP);
        if !jump_back {
            // A frame newer than the newest of the numbering followed: Tracker has not
            // restarted, and a new numbering's frames so far were not in a row with a restart.
            if current.is_some_and(|n| frame > n) {
                self.candidate = None;
            }
            return Numbered::Stamp((self.restarts << 32) | u64::from(frame));
        }
        let in_row = match self.candidate {
            Some((last, count)) if frame > last && frame - last <= RESTART_STEP => count + 1,
            _ => 1,
        };
        if in_row < RESTART_CONFIRM {
            self.candidate = Some((frame, in_row));
            return Numbered::Unconfirmed;
        }
        self.candidate = None;
        self.restarts += 1;
        Numbered::Restart((self.restarts << 32) | u64::from(frame))
    }
}

/// The receiver's rules apart from its socket: each datagram from a sender, as it arrives,
/// into the slot (parsed whole, other senders dropped, Tracker's restarts followed once
/// confirmed). The receiver's thread runs one; a test or a fuzz target can feed one any
/// sequence of datagrams.
#[derive(Debug)]
pub struct ViconStream {
    index: HashMap<Vec<u8>, usize>,
    from: Option<IpAddr>,
    numbering: Numbering,
    counters: Arc<Counters>,
    slot: Arc<PoseSlot>,
}

impl ViconStream {
    /// The stream of `options`' robots (its `bind` unused) into `slot`.
    pub fn new(options: &ViconOptions, slot: Arc<PoseSlot>) -> Self {
        let index = options
            .names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.as_bytes().to_vec(), i))
            .collect();
        Self {
            index,
            from: options.from,
            numbering: Numbering::default(),
            counters: Arc::new(Counters::default()),
            slot,
        }
    }

    /// One datagram `bytes` from `source`, arrived at `arrival`.
    pub fn take(&mut self, bytes: &[u8], source: IpAddr, arrival: Instant) {
        let (c, slot) = (&self.counters, &self.slot);
        c.received.bump();
        if self.from.is_some_and(|ip| ip != source) {
            c.foreign.bump();
            return;
        }
        let index = &self.index;
        match Datagram::parse(bytes, |name| index.contains_key(name)) {
            Ok(d) => {
                let poses = d.objects().filter_map(|o| {
                    index
                        .get(o.name)
                        .map(|&i| (i, Pose::new(o.x, o.y, o.theta)))
                });
                match self.numbering.stamp(d.frame, slot.newest_stamp()) {
                    Numbered::Stamp(stamp) => {
                        slot.offer(stamp, poses, arrival);
                    }
                    Numbered::Restart(stamp) => {
                        c.restarts.bump();
                        slot.offer(stamp, poses, arrival);
                    }
                    // Counted with the old frames: a numbering not followed.
                    Numbered::Unconfirmed => c.unconfirmed.bump(),
                }
            }
            Err(_) => c.malformed.bump(),
        }
    }
}

impl PoseSource for ViconStream {
    fn newest(&self, out: &mut [Pose<f64>]) -> Option<Used> {
        self.slot.newest(out)
    }

    fn counts(&self) -> Counts {
        counts(&self.counters, &self.slot)
    }
}

/// The receiver's counts and its slot's, together.
fn counts(c: &Counters, slot: &PoseSlot) -> Counts {
    let mut slot_counts = slot.counts();
    // Frames of a numbering not followed are dropped as old frames are.
    slot_counts.old += c.unconfirmed.get();
    Counts {
        received: c.received.get(),
        malformed: c.malformed.get(),
        foreign: c.foreign.get(),
        restarts: c.restarts.get(),
        ..slot_counts
    }
}

impl ViconReceiver {
    /// Binds the socket (an error names the address) and starts receiving into `slot`.
    pub fn start(options: &ViconOptions, slot: Arc<PoseSlot>) -> io::Result<Self> {
        let socket = UdpSocket::bind(options.bind)?;
        socket.set_read_timeout(Some(Duration::from_millis(50)))?;
        let local = socket.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let stream = ViconStream::new(options, Arc::clone(&slot));
        let counters = Arc::clone(&stream.counters);
        let flag = Arc::clone(&stop);
        let thread = std::thread::Builder::new()
            .name("lf-vicon".into())
            .spawn(move || receive(&socket, stream, &flag))?;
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
        counts(&self.counters, &self.slot)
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

fn receive(socket: &UdpSocket, mut stream: ViconStream, stop: &AtomicBool) {
    let mut buf = vec![0u8; 65_536];
    while !stop.load(Ordering::Relaxed) {
        let Ok((len, source)) = socket.recv_from(&mut buf) else {
            continue;
        };
        let arrival = Instant::now();
        stream.take(buf.get(..len).unwrap_or_default(), source.ip(), arrival);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Feeds frame numbers to a numbering and a one-robot slot, the pose `x` each; returns
    /// what each became.
    fn feed(frames: &[(u32, f64)]) -> (PoseSlot, Vec<Numbered>) {
        let slot = PoseSlot::new(1);
        let mut numbering = Numbering::default();
        let now = Instant::now();
        let out = frames
            .iter()
            .map(|&(frame, x)| {
                let n = numbering.stamp(frame, slot.newest_stamp());
                if let Numbered::Stamp(s) | Numbered::Restart(s) = n {
                    slot.offer(s, [(0, Pose::new(x, 0.0, 0.0))].into_iter(), now);
                }
                n
            })
            .collect();
        (slot, out)
    }

    #[test]
    fn a_newer_frame_of_the_numbering_followed_breaks_a_new_numberings_row() {
        // Three frames of another numbering, Tracker's next frame, two more of the other: five
        // of them, but not in a row, so no restart.
        let frames = [
            (20_000, 1.0),
            (5, 9.0),
            (6, 9.0),
            (7, 9.0),
            (20_001, 1.0),
            (8, 9.0),
            (9, 9.0),
        ];
        let (slot, out) = feed(&frames);
        assert!(
            !out.iter().any(|n| matches!(n, Numbered::Restart(_))),
            "{out:?}"
        );
        let mut p = [Pose::default(); 1];
        assert_eq!(slot.newest(&mut p).map(|u| u.stamp), Some(20_001));
    }

    #[test]
    fn a_restart_is_followed_once_confirmed() {
        let mut frames = vec![(5_000, 1.0), (4_999, 9.0), (5_000, 9.0)];
        // Tracker restarted: frame numbers begin again near 0, five of them in a row.
        frames.extend((3..8).map(|f| (f, f64::from(f))));
        frames.push((8, 8.0));
        let (slot, out) = feed(&frames);
        assert!(matches!(out[0], Numbered::Stamp(_)));
        // Within RESTART_JUMP back: old frames, stamped but dropped by the slot.
        assert_eq!(slot.counts().old, 2);
        assert_eq!(&out[3..7], &[Numbered::Unconfirmed; 4]);
        assert_eq!(out[7], Numbered::Restart((1 << 32) | 7));
        assert_eq!(out[8], Numbered::Stamp((1 << 32) | 8));
        let mut p = [Pose::default(); 1];
        assert_eq!(slot.newest(&mut p).map(|u| u.stamp), Some((1 << 32) | 8));
        assert_eq!(p[0].x, 8.0);
    }

    #[test]
    fn a_stray_old_frame_sent_again_and_again_is_never_followed() {
        // Tracker's stream at frames 20,000 on, and beside it the same old frame 7 each time.
        let mut frames = Vec::new();
        for k in 0..100 {
            frames.push((20_000 + k, 1.0));
            frames.push((7, 99.0));
        }
        let (slot, out) = feed(&frames);
        assert!(out.iter().all(|n| !matches!(n, Numbered::Restart(_))));
        assert_eq!(
            out.iter().filter(|n| **n == Numbered::Unconfirmed).count(),
            100
        );
        let mut p = [Pose::default(); 1];
        assert_eq!(slot.newest(&mut p).map(|u| u.stamp), Some(20_099));
        assert_eq!(p[0].x, 1.0);
    }
}
