//! Dynamixel Protocol 1.0 for the paper's robots (docs/robot.md): instruction packets (PING, READ,
//! WRITE, SYNC WRITE) encoded into caller buffers, a resynchronizing status-packet parser,
//! the AX-12W control table, and wheel-mode commands from the wheel speeds of eq. (14).
//! `no_std`, no allocation, never panics: every function returns a typed error instead.
//!
//! Sources: the Protocol 1.0 page of the ROBOTIS e-manual
//! (<https://emanual.robotis.com/docs/en/dxl/protocol1/>) and the AX-12W page with its
//! control table (<https://emanual.robotis.com/docs/en/dxl/ax/ax-12w/>); the byte layout is
//! checked against ROBOTIS's own `dynamixel-sdk` Python package in `python/tests`.
#![no_std]
#![cfg_attr(
    not(test),
    deny(
        clippy::unwrap_used,
        clippy::expect_used,
        clippy::panic,
        clippy::indexing_slicing,
        clippy::unreachable
    )
)]

pub mod ax12w;
mod packet;
mod status;
mod wheels;

pub use packet::{
    BROADCAST_ID, Error, Instruction, MAX_ID, MAX_PACKET_LEN, checksum, ping, read, sync_write,
    write,
};
pub use status::{ErrorBits, Packet, StatusError, parse_packet, parse_status};
pub use wheels::{Mount, WHEEL_PACKET_LEN, WheelCommand, WheelServos};
