//! One robot's servo bus on a pseudo-terminal: a thread reads the instruction packets written
//! to the terminal (by `lf drive`, or ROBOTIS's SDK), lets each emulated servo answer, and
//! writes the status packets back. The terminal's path is what a serial port would be.

use crate::servo::Servo;
use lf_dynamixel::{StatusError, parse_packet};
use nix::poll::{PollFd, PollFlags, PollTimeout, poll};
use nix::pty::openpty;
use nix::sys::termios::{SetArg, cfmakeraw, tcgetattr, tcsetattr};
use std::fs::File;
use std::io::{self, Read, Write};
use std::os::fd::{AsFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;

/// A robot's bus: its servos, served on a pseudo-terminal until dropped or cut.
pub struct Bus {
    path: PathBuf,
    servos: Arc<Mutex<Vec<Servo>>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Bus {
    /// Opens a pseudo-terminal in raw mode with servos of `ids` on it; what arrives is also
    /// appended to `capture`, if given, and beside it, in `capture` with the extension
    /// `times`, a line `UNIX_SECONDS BYTES` after each read: when the bytes up to that count
    /// had arrived (to time what a chip sent without the PC).
    pub fn open(ids: &[u8], capture: Option<&Path>) -> io::Result<Self> {
        let pty = openpty(None, None).map_err(io::Error::from)?;
        let mut mode = tcgetattr(&pty.slave).map_err(io::Error::from)?;
        cfmakeraw(&mut mode);
        tcsetattr(&pty.slave, SetArg::TCSANOW, &mode).map_err(io::Error::from)?;
        let path = nix::unistd::ttyname(pty.slave.as_fd()).map_err(io::Error::from)?;
        let servos = Arc::new(Mutex::new(
            ids.iter().map(|&id| Servo::new(id)).collect::<Vec<_>>(),
        ));
        let stop = Arc::new(AtomicBool::new(false));
        let capture = match capture {
            Some(p) => Some((
                File::create(p)?,
                File::create(p.with_extension("times"))?,
                0,
            )),
            None => None,
        };
        let (s, flag) = (Arc::clone(&servos), Arc::clone(&stop));
        let (master, slave) = (pty.master, pty.slave);
        let thread = std::thread::Builder::new()
            .name("lf-plant-bus".into())
            .spawn(move || serve(master, slave, &s, &flag, capture))?;
        Ok(Self {
            path,
            servos,
            stop,
            thread: Some(thread),
        })
    }

    /// The terminal's path, to open as a serial port.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The Moving Speed register each servo turns at (0 unless in wheel mode with torque on),
    /// in the order of the IDs given to [`Bus::open`]; a missing servo reads 0.
    pub fn turning(&self, ids: &[u8]) -> Vec<u16> {
        let servos = self.servos.lock().unwrap_or_else(PoisonError::into_inner);
        ids.iter()
            .map(|id| {
                servos
                    .iter()
                    .find(|s| s.id() == *id)
                    .map_or(0, Servo::turning)
            })
            .collect()
    }

    /// Closes the terminal: the port is gone for whoever has it open.
    pub fn cut(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Bus {
    fn drop(&mut self) {
        self.cut();
    }
}

fn serve(
    master: OwnedFd,
    _slave: OwnedFd,
    servos: &Mutex<Vec<Servo>>,
    stop: &AtomicBool,
    mut capture: Option<(File, File, usize)>,
) {
    // The slave end stays open here so that the terminal lives between two openers.
    let mut file = File::from(master);
    let mut pending: Vec<u8> = Vec::with_capacity(1024);
    let mut buf = [0u8; 512];
    let mut answers = Vec::with_capacity(256);
    while !stop.load(Ordering::Relaxed) {
        let ready = {
            let mut fds = [PollFd::new(file.as_fd(), PollFlags::POLLIN)];
            poll(&mut fds, PollTimeout::from(20u16)).unwrap_or(0)
        };
        if ready == 0 {
            continue;
        }
        let n = match file.read(&mut buf) {
            Ok(0) | Err(_) => {
                std::thread::sleep(std::time::Duration::from_millis(5));
                continue;
            }
            Ok(n) => n,
        };
        let got = buf.get(..n).unwrap_or_default();
        if let Some((bytes, times, total)) = capture.as_mut() {
            let _ = bytes.write_all(got);
            *total += got.len();
            let now = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap_or_default();
            let _ = writeln!(times, "{:.6} {total}", now.as_secs_f64());
        }
        pending.extend_from_slice(got);
        answers.clear();
        let mut at = 0;
        loop {
            match parse_packet(pending.get(at..).unwrap_or_default()) {
                Ok((p, used)) => {
                    let mut all = servos.lock().unwrap_or_else(PoisonError::into_inner);
                    for s in all.iter_mut() {
                        s.handle(p.id, p.code, p.params, &mut answers);
                    }
                    at += used;
                }
                Err(StatusError::Incomplete { skipped }) => {
                    at += skipped;
                    break;
                }
                Err(e) => {
                    // A bad checksum: the servos ignore the packet, as an AX-12W does.
                    at += consumed(&e).max(1);
                }
            }
        }
        pending.drain(..at.min(pending.len()));
        if !answers.is_empty() {
            let _ = file.write_all(&answers);
        }
    }
}

fn consumed(e: &StatusError) -> usize {
    match e {
        StatusError::BadChecksum { consumed, .. } => *consumed,
        _ => 1,
    }
}
