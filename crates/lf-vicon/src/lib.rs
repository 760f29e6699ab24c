//! `lf-vicon`: Vicon Tracker's UDP Object Stream, the paper's motion capture, as the real-time
//! loop reads it and the emulated lab writes it: one datagram a frame, little-endian and packed
//! (`docs/real-robots.md`, "The Vicon stream"):
//!
//! ```text
//! u32 FrameNumber, u8 ItemsInBlock, then per item:
//!   u8 ItemID (0: an object), u16 ItemDataSize (bytes after this 3-byte header; 72 for an object),
//!   char ItemName[24] (NUL-padded), f64 TransX, TransY, TransZ (mm), f64 RotX, RotY, RotZ (rad, Euler XYZ)
//! ```
//!
//! A robot on the floor is at `(TransX, TransY) / 1000` m with heading `RotZ`. Items of other
//! IDs are skipped by their size; zero bytes after the last item (Tracker pads to a fixed
//! buffer) are not an error. Written by hand: a 30-line fixed layout, for which no crate is
//! kept (the Vicon DataStream SDK is another protocol, and C++).

use core::fmt;

/// Tracker's default port for the UDP Object Stream.
pub const DEFAULT_PORT: u16 = 51001;

/// The item ID of an object.
pub const OBJECT_ITEM: u8 = 0;

/// Bytes of an object item after its 3-byte header.
pub const OBJECT_DATA_SIZE: u16 = 72;

/// Bytes of an object's name field.
pub const NAME_LEN: usize = 24;

/// Bytes before the first item.
const HEADER_LEN: usize = 5;

/// Why a datagram is dropped (whole: nothing of it is used).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViconError {
    /// Fewer bytes than the header or an item needs.
    Short {
        /// The datagram's length.
        len: usize,
    },
    /// An object item whose size is not 72.
    WrongSize {
        /// The item's index in the datagram.
        item: usize,
        /// The size it gave.
        size: u16,
    },
    /// An object whose position or rotation is NaN or infinite.
    NotFinite {
        /// The item's index.
        item: usize,
    },
    /// An object whose name is not a robot's.
    UnknownName {
        /// The item's index.
        item: usize,
    },
}

impl fmt::Display for ViconError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ViconError::Short { len } => write!(f, "a datagram of {len} bytes ends inside an item"),
            ViconError::WrongSize { item, size } => {
                write!(
                    f,
                    "item {item}: an object of {size} bytes (not {OBJECT_DATA_SIZE})"
                )
            }
            ViconError::NotFinite { item } => write!(f, "item {item}: a pose that is not finite"),
            ViconError::UnknownName { item } => write!(f, "item {item}: not a robot's name"),
        }
    }
}

impl std::error::Error for ViconError {}

/// One object of a datagram: its name (NUL padding removed) and its planar pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Object<'a> {
    /// The name as sent.
    pub name: &'a [u8],
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading θ = RotZ, rad.
    pub theta: f64,
}

/// A datagram checked whole: every item's size and every object's numbers are good.
#[derive(Debug, Clone, Copy)]
pub struct Datagram<'a> {
    /// Tracker's frame number.
    pub frame: u32,
    items: u8,
    bytes: &'a [u8],
}

fn f64_at(bytes: &[u8], at: usize) -> f64 {
    let mut b = [0u8; 8];
    if let Some(s) = bytes.get(at..at + 8) {
        b.copy_from_slice(s);
    }
    f64::from_le_bytes(b)
}

fn name_of(field: &[u8]) -> &[u8] {
    let end = field.iter().position(|&c| c == 0).unwrap_or(field.len());
    field.get(..end).unwrap_or_default()
}

impl<'a> Datagram<'a> {
    /// Checks a whole datagram; `known` says whether an object's name is a robot's.
    pub fn parse(bytes: &'a [u8], known: impl Fn(&[u8]) -> bool) -> Result<Self, ViconError> {
        let short = ViconError::Short { len: bytes.len() };
        let head = bytes.get(..HEADER_LEN).ok_or(short)?;
        let frame = u32::from_le_bytes([head[0], head[1], head[2], head[3]]);
        let items = head[4];
        let mut at = HEADER_LEN;
        for item in 0..usize::from(items) {
            let h = bytes.get(at..at + 3).ok_or(short)?;
            let (id, size) = (h[0], u16::from_le_bytes([h[1], h[2]]));
            let body = bytes.get(at + 3..at + 3 + usize::from(size)).ok_or(short)?;
            if id == OBJECT_ITEM {
                if size != OBJECT_DATA_SIZE {
                    return Err(ViconError::WrongSize { item, size });
                }
                let numbers = (0..6).map(|k| f64_at(body, NAME_LEN + 8 * k));
                if numbers.clone().any(|v| !v.is_finite()) {
                    return Err(ViconError::NotFinite { item });
                }
                if !known(name_of(body.get(..NAME_LEN).unwrap_or_default())) {
                    return Err(ViconError::UnknownName { item });
                }
            }
            at += 3 + usize::from(size);
        }
        Ok(Self {
            frame,
            items,
            bytes,
        })
    }

    /// The objects, in the datagram's order (other items skipped).
    pub fn objects(&self) -> impl Iterator<Item = Object<'a>> + 'a {
        let bytes = self.bytes;
        let mut at = HEADER_LEN;
        (0..self.items).filter_map(move |_| {
            let h = bytes.get(at..at + 3)?;
            let (id, size) = (h[0], usize::from(u16::from_le_bytes([h[1], h[2]])));
            let body = bytes.get(at + 3..at + 3 + size)?;
            at += 3 + size;
            (id == OBJECT_ITEM).then(|| Object {
                name: name_of(body.get(..NAME_LEN).unwrap_or_default()),
                x: f64_at(body, NAME_LEN) / 1000.0,
                y: f64_at(body, NAME_LEN + 8) / 1000.0,
                theta: f64_at(body, NAME_LEN + 40),
            })
        })
    }
}

/// Appends one object item: `name` (at most 24 bytes), position in metres, heading in
/// radians (RotX = RotY = 0, TransZ = 0).
pub fn push_object(out: &mut Vec<u8>, name: &str, x: f64, y: f64, theta: f64) {
    out.push(OBJECT_ITEM);
    out.extend_from_slice(&OBJECT_DATA_SIZE.to_le_bytes());
    let mut field = [0u8; NAME_LEN];
    for (slot, c) in field.iter_mut().zip(name.bytes()) {
        *slot = c;
    }
    out.extend_from_slice(&field);
    for v in [x * 1000.0, y * 1000.0, 0.0, 0.0, 0.0, theta] {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// A whole datagram of `objects` `(name, x, y, θ)` for frame `frame` into `out` (cleared).
pub fn encode<'n>(
    out: &mut Vec<u8>,
    frame: u32,
    objects: impl ExactSizeIterator<Item = (&'n str, f64, f64, f64)>,
) {
    out.clear();
    out.extend_from_slice(&frame.to_le_bytes());
    out.push(u8::try_from(objects.len()).unwrap_or(u8::MAX));
    for (name, x, y, theta) in objects.take(usize::from(u8::MAX)) {
        push_object(out, name, x, y, theta);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn known(name: &[u8]) -> bool {
        name == b"leader" || name == b"follower"
    }

    #[test]
    fn a_datagram_round_trips_to_the_millimetre_and_radian() {
        let mut d = Vec::new();
        encode(
            &mut d,
            7,
            [
                ("leader", 0.46, -0.027, -0.39),
                ("follower", 0.35, -0.3, 1.0),
            ]
            .into_iter(),
        );
        // Header 5 bytes, then 3 + 72 per object (the layout, by hand).
        assert_eq!(d.len(), 5 + 2 * 75);
        assert_eq!(&d[..5], &[7, 0, 0, 0, 2]);
        assert_eq!(&d[5..8], &[0, 72, 0]);
        let g = Datagram::parse(&d, known).unwrap();
        assert_eq!(g.frame, 7);
        let o: Vec<Object> = g.objects().collect();
        assert_eq!(o.len(), 2);
        assert_eq!(o[0].name, b"leader");
        assert!((o[0].x - 0.46).abs() < 1e-15 && (o[0].y + 0.027).abs() < 1e-15);
        assert_eq!(o[1].theta, 1.0);
    }

    #[test]
    fn padding_and_other_items_are_not_errors() {
        let mut d = Vec::new();
        encode(&mut d, 1, [("leader", 1.0, 2.0, 0.5)].into_iter());
        // An item of another ID (4 bytes of data) before the object, and zero padding after.
        d[4] = 2;
        let other = [9u8, 4, 0, 1, 2, 3, 4];
        d.splice(5..5, other);
        d.extend_from_slice(&[0; 64]);
        let g = Datagram::parse(&d, known).unwrap();
        let o: Vec<Object> = g.objects().collect();
        assert_eq!(o.len(), 1);
        assert_eq!((o[0].x, o[0].y, o[0].theta), (1.0, 2.0, 0.5));
    }

    #[test]
    fn a_bad_datagram_is_refused_whole() {
        let mut d = Vec::new();
        encode(
            &mut d,
            1,
            [("leader", 1.0, 2.0, 0.5), ("follower", 0.0, 0.0, 0.0)].into_iter(),
        );
        assert_eq!(
            Datagram::parse(&d[..4], known).unwrap_err(),
            ViconError::Short { len: 4 }
        );
        assert_eq!(
            Datagram::parse(&d[..100], known).unwrap_err(),
            ViconError::Short { len: 100 }
        );
        let mut wrong = d.clone();
        wrong[6] = 71;
        assert!(matches!(
            Datagram::parse(&wrong, known),
            Err(ViconError::WrongSize { item: 0, size: 71 })
        ));
        let mut nan = d.clone();
        let second_x = 5 + 75 + 3 + NAME_LEN;
        nan[second_x..second_x + 8].copy_from_slice(&f64::NAN.to_le_bytes());
        assert_eq!(
            Datagram::parse(&nan, known).unwrap_err(),
            ViconError::NotFinite { item: 1 }
        );
        let mut stranger = Vec::new();
        encode(
            &mut stranger,
            1,
            [("leader", 1.0, 2.0, 0.5), ("wand", 0.0, 0.0, 0.0)].into_iter(),
        );
        assert_eq!(
            Datagram::parse(&stranger, known).unwrap_err(),
            ViconError::UnknownName { item: 1 }
        );
    }
}
