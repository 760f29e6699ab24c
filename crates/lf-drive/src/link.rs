//! Each robot's servo link: a serial port (a U2D2, or the robot's Bluetooth serial port)
//! through the `serialport` crate, and what is said on it: PING at start, wheel mode and torque
//! on (the packets of each tick and of the end are `crate::sink`'s).

use lf_dynamixel::{WheelServos, parse_status, ping};
use std::io::{self, Read, Write};
use std::time::{Duration, Instant};

/// Bytes to a robot's servos and their answers.
pub trait Link: Send {
    /// Writes every byte (handed to the OS) or fails.
    fn send(&mut self, bytes: &[u8]) -> io::Result<()>;
    /// Reads what arrives within `timeout` into `buf` (0 when nothing came).
    fn receive(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize>;
    /// The port's name, for messages.
    fn port(&self) -> &str;
}

/// A serial port.
pub struct SerialLink {
    port: Box<dyn serialport::SerialPort>,
    path: String,
}

impl SerialLink {
    /// Opens `path` at `baud` (8N1, no flow control).
    pub fn open(path: &str, baud: u32) -> io::Result<Self> {
        let port = serialport::new(path, baud)
            .timeout(Duration::from_millis(20))
            .open()
            .map_err(io::Error::other)?;
        Ok(Self {
            port,
            path: path.to_string(),
        })
    }
}

impl Link for SerialLink {
    fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        // Handed to the OS is enough: the port is unbuffered here, and `flush` would be a
        // tcdrain, waiting until the bytes are on the wire (200 µs for 20 bytes at 1 Mbps).
        self.port.write_all(bytes)
    }

    fn receive(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        self.port.set_timeout(timeout).map_err(io::Error::other)?;
        match self.port.read(buf) {
            Ok(n) => Ok(n),
            Err(e) if e.kind() == io::ErrorKind::TimedOut => Ok(0),
            Err(e) => Err(e),
        }
    }

    fn port(&self) -> &str {
        &self.path
    }
}

/// Why a robot's servos could not be brought up.
#[derive(Debug)]
pub enum BringUpError {
    /// A servo did not answer its PING.
    NoAnswer {
        /// The servo ID.
        id: u8,
    },
    /// The link failed.
    Link(io::Error),
}

impl std::fmt::Display for BringUpError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            BringUpError::NoAnswer { id } => write!(f, "servo ID {id} does not answer PING"),
            BringUpError::Link(e) => write!(f, "{e}"),
        }
    }
}

/// How long a servo has to answer a PING.
pub const PING_TIMEOUT: Duration = Duration::from_millis(100);

/// Times a PING is sent before a servo is declared missing.
pub const PING_TRIES: usize = 3;

/// PINGs every servo (up to [`PING_TRIES`] times each), then sets wheel mode and torque on.
pub fn bring_up(link: &mut dyn Link, servos: &WheelServos<f64>) -> Result<(), BringUpError> {
    let mut out = [0u8; 64];
    for id in servos.ids() {
        let mut answered = false;
        for _ in 0..PING_TRIES {
            let n = ping(&mut out, id)
                .map_err(|e| BringUpError::Link(io::Error::other(e.to_string())))?;
            link.send(out.get(..n).unwrap_or_default())
                .map_err(BringUpError::Link)?;
            if answer_from(link, id)? {
                answered = true;
                break;
            }
        }
        if !answered {
            return Err(BringUpError::NoAnswer { id });
        }
    }
    let (a, b) = servos
        .setup(&mut out)
        .map_err(|e| BringUpError::Link(io::Error::other(e.to_string())))?;
    link.send(out.get(..a + b).unwrap_or_default())
        .map_err(BringUpError::Link)
}

/// Reads until a status packet of `id` with a good checksum arrives or [`PING_TIMEOUT`] ends.
fn answer_from(link: &mut dyn Link, id: u8) -> Result<bool, BringUpError> {
    let deadline = Instant::now() + PING_TIMEOUT;
    let mut got = Vec::with_capacity(64);
    let mut buf = [0u8; 64];
    while let Some(left) = deadline.checked_duration_since(Instant::now()) {
        let n = link.receive(&mut buf, left).map_err(BringUpError::Link)?;
        got.extend_from_slice(buf.get(..n).unwrap_or_default());
        let mut at = 0;
        while let Some(rest) = got.get(at..) {
            match parse_status(rest) {
                Ok((from, _, _, used)) => {
                    if from == id {
                        return Ok(true);
                    }
                    at += used;
                }
                Err(_) => break,
            }
        }
        if n == 0 && left.is_zero() {
            break;
        }
    }
    Ok(false)
}
