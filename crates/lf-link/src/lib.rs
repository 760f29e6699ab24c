//! The link between the PC running `lf drive` and a robot's chip (the paper's Bluetooth
//! serial port): framed messages, in a `no_std`, allocation-free, panic-free crate that the
//! host and the firmware share, so both ends encode and decode with the same code.
//!
//! A frame is
//!
//! | bytes | field |
//! |---|---|
//! | 2 | sync `0xA5 0x5A` |
//! | 1 | message type |
//! | 1 | payload length `n` (≤ [`MAX_PAYLOAD`]) |
//! | n | payload, little-endian, `f32` as IEEE 754 bits |
//! | 2 | CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF) of type, length and payload, little-endian |
//!
//! The [`Decoder`] takes bytes one at a time and yields each valid frame's [`Message`]; junk,
//! a bad CRC, an unknown type or a wrong length costs only the bytes it spans: the decoder
//! looks for the next sync inside what it had buffered, so a frame right after junk is found
//! (a false header in the junk can hold up to [`MAX_FRAME`] bytes before it is refused).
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

/// The frame's first two bytes.
pub const SYNC: [u8; 2] = [0xA5, 0x5A];
/// The largest payload of any message.
pub const MAX_PAYLOAD: usize = 48;
/// Sync, type, length and CRC around a payload.
pub const OVERHEAD: usize = 6;
/// The largest frame.
pub const MAX_FRAME: usize = MAX_PAYLOAD + OVERHEAD;

const CRC: crc::Crc<u16> = crc::Crc::<u16>::new(&crc::CRC_16_IBM_3740);

/// A message of the link. PC → chip: [`Message::Twist`], [`Message::Poses`],
/// [`Message::Halt`], [`Message::Config`]; chip → PC: [`Message::Ack`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Message {
    /// The PC ran the law: the robot's body twist `[v_x, v_y, ω]` (m/s, rad/s), which the chip
    /// saturates to its wheel limit, turns into Moving Speed registers and sends as one SYNC
    /// WRITE.
    Twist {
        /// Sequence number, echoed in the chip's [`Message::Ack`].
        seq: u16,
        /// `[v_x, v_y, ω]`.
        twist: [f32; 3],
    },
    /// The chip runs its own edge law (decentralized): its own measured pose, its parent's,
    /// the parent's commanded twist and the trajectory time.
    Poses {
        /// Sequence number.
        seq: u16,
        /// Trajectory time, s.
        t: f32,
        /// This robot's measured pose `[x, y, θ]`.
        own: [f32; 3],
        /// Its parent's measured pose.
        parent: [f32; 3],
        /// Its parent's commanded body twist.
        parent_twist: [f32; 3],
    },
    /// Zero speed now; with `torque_off`, torque off after it (the end of a run).
    Halt {
        /// Sequence number.
        seq: u16,
        /// Torque off too.
        torque_off: bool,
    },
    /// The chip's settings: its watchdog's period and, for [`Message::Poses`], its edge (a
    /// rigid-body formation at `distance`, `angle` with the law's gains and refusal distance).
    Config {
        /// Sequence number.
        seq: u16,
        /// The control period, µs: the watchdog zeroes the wheels after 3 without a valid
        /// frame.
        period_us: u32,
        /// `[k_d, k_α, k_θ]`.
        gains: [f32; 3],
        /// `d̄`, m.
        distance: f32,
        /// `ᾱ`, rad.
        angle: f32,
        /// The law refuses below this distance, m.
        min_distance: f32,
    },
    /// The chip's answer to each PC message it acted on.
    Ack {
        /// The message's sequence number.
        seq: u16,
        /// Instructions the chip spent on it (decode to the last servo byte queued).
        instructions: u32,
        /// Times the chip's watchdog zeroed the wheels since it started.
        watchdog_stops: u16,
        /// Frames the chip dropped (bad CRC, length or type) since it started, saturating.
        dropped: u16,
    },
}

const TWIST: u8 = 0x01;
const POSES: u8 = 0x02;
const HALT: u8 = 0x03;
const CONFIG: u8 = 0x04;
const ACK: u8 = 0x81;

/// Little-endian writer over a fixed buffer (every message fits [`MAX_PAYLOAD`]).
struct Writer<'a> {
    out: &'a mut [u8],
    at: usize,
}

impl Writer<'_> {
    fn bytes(&mut self, b: &[u8]) {
        if let Some(slot) = self.out.get_mut(self.at..self.at + b.len()) {
            slot.copy_from_slice(b);
        }
        self.at += b.len();
    }
    fn u16(&mut self, v: u16) {
        self.bytes(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.bytes(&v.to_le_bytes());
    }
    fn f32s(&mut self, v: &[f32]) {
        for x in v {
            self.bytes(&x.to_le_bytes());
        }
    }
}

/// Little-endian reader; `None` past the end.
struct Reader<'a> {
    data: &'a [u8],
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Option<[u8; N]> {
        let (head, rest) = self.data.split_first_chunk::<N>()?;
        self.data = rest;
        Some(*head)
    }
    fn u8(&mut self) -> Option<u8> {
        self.take::<1>().map(|[b]| b)
    }
    fn u16(&mut self) -> Option<u16> {
        self.take().map(u16::from_le_bytes)
    }
    fn u32(&mut self) -> Option<u32> {
        self.take().map(u32::from_le_bytes)
    }
    fn f32(&mut self) -> Option<f32> {
        self.take().map(f32::from_le_bytes)
    }
    fn f32x3(&mut self) -> Option<[f32; 3]> {
        Some([self.f32()?, self.f32()?, self.f32()?])
    }
}

impl Message {
    fn kind(&self) -> u8 {
        match self {
            Message::Twist { .. } => TWIST,
            Message::Poses { .. } => POSES,
            Message::Halt { .. } => HALT,
            Message::Config { .. } => CONFIG,
            Message::Ack { .. } => ACK,
        }
    }

    /// The sequence number.
    pub fn seq(&self) -> u16 {
        match *self {
            Message::Twist { seq, .. }
            | Message::Poses { seq, .. }
            | Message::Halt { seq, .. }
            | Message::Config { seq, .. }
            | Message::Ack { seq, .. } => seq,
        }
    }

    /// The same message with sequence number `seq`.
    pub fn with_seq(mut self, seq: u16) -> Message {
        match &mut self {
            Message::Twist { seq: s, .. }
            | Message::Poses { seq: s, .. }
            | Message::Halt { seq: s, .. }
            | Message::Config { seq: s, .. }
            | Message::Ack { seq: s, .. } => *s = seq,
        }
        self
    }

    fn payload(&self, w: &mut Writer<'_>) {
        w.u16(self.seq());
        match *self {
            Message::Twist { twist, .. } => w.f32s(&twist),
            Message::Poses {
                t,
                own,
                parent,
                parent_twist,
                ..
            } => {
                w.f32s(&[t]);
                w.f32s(&own);
                w.f32s(&parent);
                w.f32s(&parent_twist);
            }
            Message::Halt { torque_off, .. } => w.bytes(&[u8::from(torque_off)]),
            Message::Config {
                period_us,
                gains,
                distance,
                angle,
                min_distance,
                ..
            } => {
                w.u32(period_us);
                w.f32s(&gains);
                w.f32s(&[distance, angle, min_distance]);
            }
            Message::Ack {
                instructions,
                watchdog_stops,
                dropped,
                ..
            } => {
                w.u32(instructions);
                w.u16(watchdog_stops);
                w.u16(dropped);
            }
        }
    }

    /// The message as a frame in `out`; returns its length.
    pub fn encode(&self, out: &mut [u8; MAX_FRAME]) -> usize {
        let mut w = Writer {
            out: out.as_mut_slice(),
            at: 4,
        };
        self.payload(&mut w);
        let n = w.at - 4;
        let header = [SYNC[0], SYNC[1], self.kind(), n as u8];
        if let Some(h) = out.get_mut(..4) {
            h.copy_from_slice(&header);
        }
        let crc = CRC.checksum(out.get(2..4 + n).unwrap_or_default());
        if let Some(c) = out.get_mut(4 + n..6 + n) {
            c.copy_from_slice(&crc.to_le_bytes());
        }
        n + OVERHEAD
    }

    /// A message from its type and payload; `None` for an unknown type or a payload of the
    /// wrong length.
    pub fn decode(kind: u8, payload: &[u8]) -> Option<Message> {
        let mut r = Reader { data: payload };
        let seq = r.u16()?;
        let m = match kind {
            TWIST => Message::Twist {
                seq,
                twist: r.f32x3()?,
            },
            POSES => Message::Poses {
                seq,
                t: r.f32()?,
                own: r.f32x3()?,
                parent: r.f32x3()?,
                parent_twist: r.f32x3()?,
            },
            HALT => Message::Halt {
                seq,
                torque_off: match r.u8()? {
                    0 => false,
                    1 => true,
                    _ => return None,
                },
            },
            CONFIG => Message::Config {
                seq,
                period_us: r.u32()?,
                gains: r.f32x3()?,
                distance: r.f32()?,
                angle: r.f32()?,
                min_distance: r.f32()?,
            },
            ACK => Message::Ack {
                seq,
                instructions: r.u32()?,
                watchdog_stops: r.u16()?,
                dropped: r.u16()?,
            },
            _ => return None,
        };
        r.data.is_empty().then_some(m)
    }
}

/// What a [`Decoder`] has seen.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    /// Valid frames.
    pub frames: u32,
    /// Frames with the sync and a plausible length whose CRC, type or payload was wrong.
    pub dropped: u32,
    /// Bytes passed over looking for a sync.
    pub junk: u32,
}

/// Frames out of a byte stream, one byte at a time, resynchronizing after junk.
#[derive(Debug, Clone)]
pub struct Decoder {
    buf: [u8; MAX_FRAME],
    len: usize,
    /// What it has seen.
    pub counts: Counts,
}

impl Default for Decoder {
    fn default() -> Self {
        Self {
            buf: [0; MAX_FRAME],
            len: 0,
            counts: Counts::default(),
        }
    }
}

impl Decoder {
    /// Takes the next byte; returns a message when it completes a valid frame.
    pub fn push(&mut self, byte: u8) -> Option<Message> {
        if let Some(slot) = self.buf.get_mut(self.len) {
            *slot = byte;
            self.len += 1;
        }
        loop {
            match self.check() {
                Check::Wait => return None,
                Check::Frame(m, used) => {
                    self.counts.frames = self.counts.frames.saturating_add(1);
                    self.consume(used);
                    return Some(m);
                }
                Check::Junk => {
                    // Not a frame from the first byte: look for the next sync after it.
                    if self.starts_with_sync() {
                        self.counts.dropped = self.counts.dropped.saturating_add(1);
                    } else {
                        self.counts.junk = self.counts.junk.saturating_add(1);
                    }
                    let next = self
                        .buf
                        .get(1..self.len)
                        .and_then(|rest| rest.iter().position(|&b| b == SYNC[0]))
                        .map_or(self.len, |p| p + 1);
                    self.counts.junk = self
                        .counts
                        .junk
                        .saturating_add(next.saturating_sub(1) as u32);
                    self.consume(next);
                }
            }
        }
    }

    fn starts_with_sync(&self) -> bool {
        self.buf.get(..2) == Some(&SYNC[..])
    }

    fn consume(&mut self, n: usize) {
        let n = n.min(self.len);
        self.buf.copy_within(n..self.len, 0);
        self.len -= n;
    }

    fn check(&self) -> Check {
        let b = self.buf.get(..self.len).unwrap_or_default();
        match b {
            [] => Check::Wait,
            [first, ..] if *first != SYNC[0] => Check::Junk,
            [_] => Check::Wait,
            [_, second, ..] if *second != SYNC[1] => Check::Junk,
            [_, _] | [_, _, _] => Check::Wait,
            [_, _, kind, n, rest @ ..] => {
                let n = usize::from(*n);
                if n > MAX_PAYLOAD {
                    return Check::Junk;
                }
                if rest.len() < n + 2 {
                    return Check::Wait;
                }
                let (payload, crc) = rest.split_at(n);
                let want = CRC.checksum(b.get(2..4 + n).unwrap_or_default());
                let got = crc.first_chunk::<2>().map(|c| u16::from_le_bytes(*c));
                match (got == Some(want), Message::decode(*kind, payload)) {
                    (true, Some(m)) => Check::Frame(m, n + OVERHEAD),
                    _ => Check::Junk,
                }
            }
        }
    }
}

enum Check {
    Wait,
    Frame(Message, usize),
    Junk,
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::vec::Vec;

    extern crate std;

    fn samples() -> [Message; 5] {
        [
            Message::Twist {
                seq: 7,
                twist: [0.1, -0.2, 0.3],
            },
            Message::Poses {
                seq: 65535,
                t: 12.5,
                own: [1.0, 2.0, -3.0],
                parent: [0.5, 0.25, 0.125],
                parent_twist: [0.2, 0.0, 0.3],
            },
            Message::Halt {
                seq: 0,
                torque_off: true,
            },
            Message::Config {
                seq: 1,
                period_us: 117_000,
                gains: [0.4, 0.07, 0.07],
                distance: 0.35,
                angle: 0.0,
                min_distance: 0.05,
            },
            Message::Ack {
                seq: 9,
                instructions: 12_345,
                watchdog_stops: 2,
                dropped: 1,
            },
        ]
    }

    fn frame(m: &Message) -> Vec<u8> {
        let mut out = [0u8; MAX_FRAME];
        let n = m.encode(&mut out);
        out[..n].to_vec()
    }

    fn decode_all(bytes: &[u8], d: &mut Decoder) -> Vec<Message> {
        bytes.iter().filter_map(|&b| d.push(b)).collect()
    }

    #[test]
    fn a_twist_frame_byte_by_byte() {
        // Sync, type 1, 14 bytes: seq 7, then three f32; the CRC of type..payload.
        let bytes = frame(&samples()[0]);
        assert_eq!(&bytes[..4], &[0xA5, 0x5A, 0x01, 14]);
        assert_eq!(&bytes[4..6], &7u16.to_le_bytes());
        assert_eq!(&bytes[6..10], &0.1f32.to_le_bytes());
        assert_eq!(bytes.len(), 14 + OVERHEAD);
        // CRC-16/CCITT-FALSE's check value, the standard's "123456789" → 0x29B1.
        assert_eq!(CRC.checksum(b"123456789"), 0x29B1);
        let crc = CRC.checksum(&bytes[2..18]);
        assert_eq!(&bytes[18..], &crc.to_le_bytes());
    }

    #[test]
    fn with_seq_changes_the_sequence_number_only() {
        for m in samples() {
            let n = m.with_seq(4321);
            assert_eq!(n.seq(), 4321);
            assert_eq!(n.with_seq(m.seq()), m);
        }
    }

    #[test]
    fn every_message_round_trips_and_fits() {
        let mut d = Decoder::default();
        for m in samples() {
            let bytes = frame(&m);
            assert!(bytes.len() <= MAX_FRAME);
            assert_eq!(decode_all(&bytes, &mut d), [m]);
        }
        assert_eq!(
            d.counts,
            Counts {
                frames: 5,
                dropped: 0,
                junk: 0
            }
        );
    }

    #[test]
    fn the_decoder_resynchronizes_after_junk_a_bad_crc_and_a_cut_frame() {
        let [a, b, c, ..] = samples();
        let mut stream = std::vec![0x00, 0xA5, 0x13, 0xA5]; // junk, a false start
        stream.extend(frame(&a));
        let mut bad = frame(&b);
        let last = bad.len() - 1;
        bad[last] ^= 0xFF; // a wrong CRC
        stream.extend(&bad);
        stream.extend(&frame(&c)[..5]); // cut short
        stream.extend(frame(&c));
        let mut d = Decoder::default();
        assert_eq!(decode_all(&stream, &mut d), [a, c]);
        assert!(d.counts.dropped >= 1, "{:?}", d.counts);
        assert!(d.counts.junk >= 3, "{:?}", d.counts);
    }

    #[test]
    fn wrong_lengths_and_types_are_refused() {
        assert_eq!(Message::decode(0x01, &[0; 13]), None);
        assert_eq!(Message::decode(0x01, &[0; 15]), None);
        assert_eq!(Message::decode(0x7F, &[0; 2]), None);
        assert_eq!(Message::decode(0x03, &[0, 0, 2]), None); // torque_off must be 0 or 1
        // A length beyond the largest payload is junk at once, not a wait for 255 bytes.
        let mut d = Decoder::default();
        assert_eq!(decode_all(&[0xA5, 0x5A, 0x01, 200], &mut d), []);
        let good = frame(&samples()[2]);
        assert_eq!(decode_all(&good, &mut d), [samples()[2]]);
    }

    proptest! {
        #[test]
        fn any_junk_before_a_frame_never_hides_it(junk in proptest::collection::vec(any::<u8>(), 0..200), which in 0usize..5) {
            let m = samples()[which];
            let mut d = Decoder::default();
            let mut stream = junk.clone();
            // The frame repeated past one largest frame: a false header in the junk can claim
            // up to that many bytes and swallow the copies within them, never the last.
            let f = frame(&m);
            for _ in 0..MAX_FRAME / f.len() + 2 {
                stream.extend(&f);
            }
            let got = decode_all(&stream, &mut d);
            prop_assert!(got.last() == Some(&m), "{:?}", got);
        }
    }
}
