//! One robot's chip between the PC and its servos, as the paper wires it: frames of the
//! `lf-link` protocol in on the second UART (the PC's Bluetooth serial link), the robot's AX-12W
//! SYNC WRITE packets out on the first (the servo bus), an `Ack` back on the PC's link for
//! every frame acted on. The same code on either board (`board.rs`).
//!
//! - `Twist`: the PC ran the law; the chip saturates the twist to the wheel limit (eq. (14)),
//!   turns it into Moving Speed registers and sends them.
//! - `Poses`: the chip runs its own edge law (eq. (6)-(7), a rigid-body formation from its
//!   `Config`) on its pose, its parent's and the parent's twist: decentralized.
//! - `Halt`: zero speed now (and torque off, at the end of a run).
//! - `Config`: the control period (and the edge for `Poses`).
//!
//! It guards itself: no valid frame for 3 of its periods and it zeroes the wheels on its own,
//! whatever the PC does, and counts it; the next valid frame moves them again.
//!
//! Clocks: SysTick interrupts every 250 µs of the chip's time and the core sleeps (`wfi`)
//! between them. Under QEMU's `-icount shift=0` (`sleep=on`, the default) the chip's time
//! advances one nanosecond per instruction while it runs and with the host's clock while it
//! sleeps, so its watchdog keeps wall-clock periods (it runs for tens of microseconds a frame)
//! and the SysTick ticks spent on a frame, times the instructions-per-tick ratio calibrated at
//! start, are the instructions it took. Without icount the watchdog still holds; the
//! instruction figure is then a time.
#![no_std]
#![no_main]

#[path = "../board.rs"]
mod board;

use board::{PC_LINK, SERVO_BUS, fail, known_loop, now, uart_read, uart_write};
use core::sync::atomic::{AtomicU32, Ordering};
use cortex_m_rt::{entry, exception};
use lf_core::{AX12W_NO_LOAD_SPEED, Drive, Follower, Formation, Gains, Mecanum, Pose, Twist};
use lf_dynamixel::{WHEEL_PACKET_LEN, WheelServos};
use lf_link::{Decoder, MAX_FRAME, Message};

/// SysTick ticks in 250 µs of the core clock.
const TICKS_PER_WAKE: u32 = board::CORE_HZ / 4_000;
/// Wakes since start.
static WAKES: AtomicU32 = AtomicU32::new(0);

#[exception]
fn SysTick() {
    WAKES.fetch_add(1, Ordering::Relaxed);
}

/// The chip's time in microseconds (wraps after 71 minutes; only differences are used).
fn micros() -> u32 {
    WAKES.load(Ordering::Relaxed).wrapping_mul(250)
}

/// The edge a `Poses` frame runs, from `Config`.
struct Edge {
    follower: Follower<f32>,
    formation: Formation<f32>,
}

struct Chip {
    servos: WheelServos<f32>,
    drive: Drive<f32>,
    edge: Option<Edge>,
    period_us: u32,
    last_valid: u32,
    stopped: bool,
    watchdog_stops: u16,
    packet: [u8; 32],
    frame: [u8; MAX_FRAME],
}

impl Chip {
    fn send_wheels(&mut self, wheels: &[f32; 4]) -> bool {
        let mut packet = [0u8; WHEEL_PACKET_LEN];
        match self.servos.sync_write(wheels, &mut packet) {
            Ok((n, _)) => {
                uart_write(SERVO_BUS, packet.get(..n).unwrap_or_default());
                true
            }
            Err(_) => false,
        }
    }

    fn zero(&mut self) {
        self.send_wheels(&[0.0; 4]);
    }

    fn drive(&mut self, twist: &Twist<f32>) -> bool {
        match self.drive.apply(twist) {
            Ok(s) => self.send_wheels(&s.wheels),
            Err(_) => false,
        }
    }

    /// Acts on a message; `false` if it was refused (and the wheels zeroed).
    fn act(&mut self, m: &Message) -> bool {
        match *m {
            Message::Twist {
                twist: [vx, vy, w], ..
            } => self.drive(&Twist::new(vx, vy, w)),
            Message::Poses {
                t,
                own,
                parent,
                parent_twist,
                ..
            } => {
                let Some(edge) = &self.edge else {
                    return false;
                };
                let [px, py, pt] = parent;
                let [ox, oy, ot] = own;
                let [ux, uy, uw] = parent_twist;
                let reference = edge.formation.reference(t, pt, uw);
                match edge.follower.control(
                    &Pose::new(px, py, pt),
                    &Pose::new(ox, oy, ot),
                    &Twist::new(ux, uy, uw),
                    &reference,
                ) {
                    Ok(u) => self.drive(&u),
                    Err(_) => false,
                }
            }
            Message::Halt { torque_off, .. } => {
                self.zero();
                if torque_off {
                    let n = self.servos.torque_off(&mut self.packet).unwrap_or(0);
                    let packet = self.packet;
                    uart_write(SERVO_BUS, packet.get(..n).unwrap_or_default());
                }
                true
            }
            Message::Config {
                period_us,
                gains: [kd, ka, kt],
                distance,
                angle,
                min_distance,
                ..
            } => {
                self.period_us = period_us.max(1_000);
                let edge = Gains::new(kd, ka, kt)
                    .and_then(|g| Follower::new(g, min_distance))
                    .and_then(|f| Formation::rigid_body(distance, angle).map(|r| (f, r)));
                self.edge = edge.ok().map(|(follower, formation)| Edge {
                    follower,
                    formation,
                });
                true
            }
            Message::Ack { .. } => false,
        }
    }

    fn ack(&mut self, seq: u16, instructions: u32, dropped: u32) {
        let ack = Message::Ack {
            seq,
            instructions,
            watchdog_stops: self.watchdog_stops,
            dropped: dropped.min(u32::from(u16::MAX)) as u16,
        };
        let n = ack.encode(&mut self.frame);
        let frame = self.frame;
        uart_write(PC_LINK, frame.get(..n).unwrap_or_default());
    }
}

#[entry]
fn main() -> ! {
    let mut cp = cortex_m::Peripherals::take().unwrap_or_else(|| fail("no peripherals"));
    board::start(&mut cp.SYST, TICKS_PER_WAKE - 1);

    cp.SYST.enable_interrupt();
    // Instructions per SysTick tick, on a loop of a known count, timed as frames are.
    const LOOPS: u32 = 20_000;
    let t0 = now();
    known_loop(LOOPS);
    let calibration = span(t0).max(1);

    let servos = WheelServos::<f32>::paper();
    let drive = Drive::new(Mecanum::<f32>::paper(), Some(AX12W_NO_LOAD_SPEED as f32))
        .unwrap_or_else(|_| fail("drive"));
    let mut chip = Chip {
        servos,
        drive,
        edge: None,
        period_us: 117_000,
        last_valid: micros(),
        stopped: true,
        watchdog_stops: 0,
        packet: [0; 32],
        frame: [0; MAX_FRAME],
    };
    // Wheel mode and torque on, at zero speed.
    let mut buf = [0u8; 64];
    let (a, b) = chip
        .servos
        .setup(&mut buf)
        .unwrap_or_else(|_| fail("setup packets"));
    uart_write(SERVO_BUS, buf.get(..a + b).unwrap_or_default());
    chip.zero();

    let mut decoder = Decoder::default();
    loop {
        while let Some(byte) = uart_read(PC_LINK) {
            let t = now();
            let Some(m) = decoder.push(byte) else {
                continue;
            };
            if chip.act(&m) {
                chip.last_valid = micros();
                chip.stopped = matches!(m, Message::Halt { .. });
            } else {
                chip.zero();
            }
            let instructions =
                (u64::from(span(t)) * u64::from(2 * LOOPS) / u64::from(calibration)) as u32;
            chip.ack(m.seq(), instructions, decoder.counts.dropped);
        }
        // The watchdog: three periods without a valid frame stop the wheels, once.
        if !chip.stopped && micros().wrapping_sub(chip.last_valid) > 3 * chip.period_us {
            chip.zero();
            chip.stopped = true;
            chip.watchdog_stops = chip.watchdog_stops.saturating_add(1);
        }
        cortex_m::asm::wfi();
    }
}

/// SysTick ticks since the counter read `tick`, for spans shorter than one wake (a frame
/// takes tens of microseconds of the 250 between wakes). Counted on the counter alone: under
/// QEMU the counter reloads before the wake's interrupt has run, so a count of wakes read
/// beside it can lag by one.
fn span(tick: u32) -> u32 {
    let t = now();
    if tick >= t {
        tick - t
    } else {
        tick + TICKS_PER_WAKE - t
    }
}

#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    fail("panic")
}
