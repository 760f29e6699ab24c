//! Motion capture in: the newest complete frame (every robot's pose of one frame number),
//! shared between whoever receives frames (the Vicon socket's thread, or a caller pushing
//! them, as Python does with libmotioncapture) and the real-time loop, which copies it out at
//! each tick.
//!
//! Frames are complete or not used: a robot missing from a frame leaves the frame unused, so
//! a blind robot shows as a stale pose. A frame number older than the newest used is dropped;
//! a jump back of more than [`RESTART_JUMP`] frames is taken as Tracker restarting (its frame
//! numbers start again): it is counted and the new numbering followed.

use crate::vicon::{DEFAULT_PORT, Datagram};
use lf_core::Pose;
use std::collections::HashMap;
use std::io;
use std::net::{IpAddr, SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A jump back in frame numbers larger than this is a Tracker restart, not an old frame
/// (10 s at Tracker's 100 Hz).
pub const RESTART_JUMP: u32 = 1_000;

/// What arrived and what was dropped, counted.
#[derive(Debug, Default)]
pub struct Counters {
    /// Datagrams (or pushed frames) received.
    pub received: AtomicU64,
    /// Complete frames made available to the loop.
    pub complete: AtomicU64,
    /// Dropped whole: short, wrong sizes, non-finite values, unknown names.
    pub malformed: AtomicU64,
    /// Dropped: from a source other than `--vicon-from`.
    pub foreign: AtomicU64,
    /// Dropped: a frame number not newer than the newest used.
    pub old: AtomicU64,
    /// Frames left incomplete (a robot missing) when a newer frame began.
    pub incomplete: AtomicU64,
    /// Tracker restarts (a large jump back in frame numbers).
    pub restarts: AtomicU64,
}

/// A snapshot of the counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    /// See [`Counters::received`].
    pub received: u64,
    /// See [`Counters::complete`].
    pub complete: u64,
    /// See [`Counters::malformed`].
    pub malformed: u64,
    /// See [`Counters::foreign`].
    pub foreign: u64,
    /// See [`Counters::old`].
    pub old: u64,
    /// See [`Counters::incomplete`].
    pub incomplete: u64,
    /// See [`Counters::restarts`].
    pub restarts: u64,
}

impl Counters {
    /// The counts now.
    pub fn counts(&self) -> Counts {
        let get = |c: &AtomicU64| c.load(Ordering::Relaxed);
        Counts {
            received: get(&self.received),
            complete: get(&self.complete),
            malformed: get(&self.malformed),
            foreign: get(&self.foreign),
            old: get(&self.old),
            incomplete: get(&self.incomplete),
            restarts: get(&self.restarts),
        }
    }
}

fn bump(c: &AtomicU64) {
    c.fetch_add(1, Ordering::Relaxed);
}

/// The newest complete frame.
#[derive(Debug, Clone)]
struct Latest {
    /// Frame number of the newest complete frame, `None` before the first.
    frame: Option<u32>,
    poses: Vec<Pose<f64>>,
    arrival: Option<Instant>,
}

/// A frame being assembled from the objects of one frame number.
#[derive(Debug)]
struct Partial {
    frame: Option<u32>,
    poses: Vec<Pose<f64>>,
    seen: Vec<bool>,
}

/// The newest complete frame of N robots, in robot index order, and the counters.
#[derive(Debug)]
pub struct MocapSlot {
    latest: Mutex<Latest>,
    partial: Mutex<Partial>,
    /// What arrived and what was dropped.
    pub counters: Counters,
}

/// One frame copied out of the slot.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Used {
    /// Its frame number.
    pub frame: u32,
    /// When its last object arrived.
    pub arrival: Instant,
}

impl MocapSlot {
    /// An empty slot for `robots` robots.
    pub fn new(robots: usize) -> Self {
        Self {
            latest: Mutex::new(Latest {
                frame: None,
                poses: vec![Pose::default(); robots],
                arrival: None,
            }),
            partial: Mutex::new(Partial {
                frame: None,
                poses: vec![Pose::default(); robots],
                seen: vec![false; robots],
            }),
            counters: Counters::default(),
        }
    }

    /// Robots in a frame.
    pub fn robots(&self) -> usize {
        self.latest
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .poses
            .len()
    }

    /// Takes the poses `(robot index, pose)` of frame number `frame`, arrived at `arrival`:
    /// they complete the frame (with those of earlier calls for the same number) or wait for
    /// the rest. Returns whether a complete frame was published.
    pub fn offer(
        &self,
        frame: u32,
        poses: impl Iterator<Item = (usize, Pose<f64>)>,
        arrival: Instant,
    ) -> bool {
        let newest = self
            .latest
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .frame;
        if let Some(n) = newest
            && frame <= n
        {
            if n - frame > RESTART_JUMP {
                bump(&self.counters.restarts);
                self.latest
                    .lock()
                    .unwrap_or_else(PoisonError::into_inner)
                    .frame = None;
            } else {
                bump(&self.counters.old);
                return false;
            }
        }
        let mut guard = self.partial.lock().unwrap_or_else(PoisonError::into_inner);
        let p = &mut *guard;
        if p.frame != Some(frame) {
            if p.frame.is_some() && p.seen.iter().any(|&s| s) {
                bump(&self.counters.incomplete);
            }
            p.frame = Some(frame);
            p.seen.iter_mut().for_each(|s| *s = false);
        }
        for (i, pose) in poses {
            if let (Some(slot), Some(seen)) = (p.poses.get_mut(i), p.seen.get_mut(i)) {
                *slot = pose;
                *seen = true;
            }
        }
        if !p.seen.iter().all(|&s| s) {
            return false;
        }
        let mut l = self.latest.lock().unwrap_or_else(PoisonError::into_inner);
        l.poses.copy_from_slice(&p.poses);
        l.frame = Some(frame);
        l.arrival = Some(arrival);
        p.frame = None;
        bump(&self.counters.complete);
        true
    }

    /// Copies the newest complete frame into `out` (N poses); `None` before the first.
    /// Allocation-free.
    pub fn copy_newest(&self, out: &mut [Pose<f64>]) -> Option<Used> {
        let l = self.latest.lock().unwrap_or_else(PoisonError::into_inner);
        let (frame, arrival) = (l.frame?, l.arrival?);
        for (o, p) in out.iter_mut().zip(&l.poses) {
            *o = *p;
        }
        Some(Used { frame, arrival })
    }
}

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
        match names
            .iter()
            .find(|n| n.is_empty() || n.len() > crate::vicon::NAME_LEN)
        {
            Some(n) => Err(format!(
                "'{n}' cannot be a Vicon object's name (1 to {} bytes): map it in the scenario's [vicon] names",
                crate::vicon::NAME_LEN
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

/// The receiving thread of the Vicon stream: it fills a [`MocapSlot`] until dropped.
#[derive(Debug)]
pub struct ViconReceiver {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    local: SocketAddr,
}

impl ViconReceiver {
    /// Binds the socket (an error names the address) and starts receiving into `slot`.
    pub fn start(options: &ViconOptions, slot: Arc<MocapSlot>) -> io::Result<Self> {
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
        let thread = std::thread::Builder::new()
            .name("lf-vicon".into())
            .spawn(move || receive(&socket, &slot, &index, from, &flag))?;
        Ok(Self {
            stop,
            thread: Some(thread),
            local,
        })
    }

    /// The bound address (the port, if 0 was asked).
    pub fn local_addr(&self) -> SocketAddr {
        self.local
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
    slot: &MocapSlot,
    index: &HashMap<Vec<u8>, usize>,
    from: Option<IpAddr>,
    stop: &AtomicBool,
) {
    let mut buf = vec![0u8; 65_536];
    while !stop.load(Ordering::Relaxed) {
        let Ok((len, source)) = socket.recv_from(&mut buf) else {
            continue;
        };
        let arrival = Instant::now();
        bump(&slot.counters.received);
        if from.is_some_and(|ip| ip != source.ip()) {
            bump(&slot.counters.foreign);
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
                slot.offer(d.frame, poses, arrival);
            }
            Err(_) => bump(&slot.counters.malformed),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(x: f64) -> Pose<f64> {
        Pose::new(x, 0.0, 0.0)
    }

    #[test]
    fn a_frame_is_used_only_once_complete() {
        let slot = MocapSlot::new(2);
        let now = Instant::now();
        let mut out = [Pose::default(); 2];
        assert!(!slot.offer(5, [(0, pose(1.0))].into_iter(), now));
        assert_eq!(slot.copy_newest(&mut out), None);
        assert!(slot.offer(5, [(1, pose(2.0))].into_iter(), now));
        assert_eq!(slot.copy_newest(&mut out).map(|u| u.frame), Some(5));
        assert_eq!(out, [pose(1.0), pose(2.0)]);
        // A robot missing from frame 6, then frame 7 whole: 6 is counted incomplete.
        assert!(!slot.offer(6, [(0, pose(3.0))].into_iter(), now));
        assert!(slot.offer(7, [(0, pose(4.0)), (1, pose(5.0))].into_iter(), now));
        assert_eq!(slot.counters.counts().incomplete, 1);
        assert_eq!(slot.copy_newest(&mut out).map(|u| u.frame), Some(7));
    }

    #[test]
    fn old_frames_are_dropped_and_a_restart_followed() {
        let slot = MocapSlot::new(1);
        let now = Instant::now();
        let mut out = [Pose::default(); 1];
        assert!(slot.offer(5_000, [(0, pose(1.0))].into_iter(), now));
        assert!(!slot.offer(4_999, [(0, pose(9.0))].into_iter(), now));
        assert!(!slot.offer(5_000, [(0, pose(9.0))].into_iter(), now));
        assert_eq!(slot.counters.counts().old, 2);
        slot.copy_newest(&mut out);
        assert_eq!(out[0], pose(1.0));
        // Tracker restarted: frame numbers begin again near 0.
        assert!(slot.offer(3, [(0, pose(2.0))].into_iter(), now));
        assert_eq!(slot.counters.counts().restarts, 1);
        assert_eq!(slot.copy_newest(&mut out).map(|u| u.frame), Some(3));
        assert_eq!(out[0], pose(2.0));
    }
}
