//! Plain CDR (XCDR1), little-endian, as ROS 2's middlewares and rosbag2 carry a message: the
//! 4-byte encapsulation header `00 01 00 00`, then the fields in `.msg` order, each aligned
//! to its size from the start of the payload (the `cdr-encoding` crate, RustDDS's).

use byteorder::LittleEndian;
use serde::{Serialize, de::DeserializeOwned};

/// The encapsulation header of a little-endian plain-CDR payload.
pub const ENCAPSULATION: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why a payload could not be encoded or decoded.
#[derive(Debug)]
pub struct CdrError(String);

impl std::fmt::Display for CdrError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "CDR: {}", self.0)
    }
}

impl std::error::Error for CdrError {}

/// `message` as a CDR payload into `out` (replacing what it held), encapsulation first.
pub fn encode<M: Serialize>(message: &M, out: &mut Vec<u8>) -> Result<(), CdrError> {
    out.clear();
    out.extend_from_slice(&ENCAPSULATION);
    cdr_encoding::to_writer::<M, LittleEndian, _>(&mut *out, message)
        .map_err(|e| CdrError(e.to_string()))
}

/// A message from a little-endian CDR payload (its encapsulation checked).
pub fn decode<M: DeserializeOwned>(payload: &[u8]) -> Result<M, CdrError> {
    let body = match payload.split_first_chunk::<4>() {
        Some((header, body)) if *header == ENCAPSULATION => body,
        Some((header, _)) => {
            return Err(CdrError(format!(
                "encapsulation {header:02x?}, expected little-endian plain CDR {ENCAPSULATION:02x?}"
            )));
        }
        None => return Err(CdrError("shorter than its encapsulation".into())),
    };
    cdr_encoding::from_bytes::<M, LittleEndian>(body)
        .map(|(m, _)| m)
        .map_err(|e| CdrError(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{Header, Time, Twist, TwistStamped, Vector3};

    #[test]
    fn a_twist_stamped_by_hand() {
        // Time (4 + 4), the frame's length and bytes with its NUL ("r\0"), two bytes of
        // padding to the next 8-byte boundary of the payload, then six float64.
        let m = TwistStamped {
            header: Header {
                stamp: Time { sec: 1, nanosec: 5 },
                frame_id: "r".into(),
            },
            twist: Twist {
                linear: Vector3 {
                    x: 1.0,
                    y: 2.0,
                    z: 0.0,
                },
                angular: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: 3.0,
                },
            },
        };
        let mut out = Vec::new();
        encode(&m, &mut out).unwrap();
        let mut expected = vec![
            0, 1, 0, 0, 1, 0, 0, 0, 5, 0, 0, 0, 2, 0, 0, 0, b'r', 0, 0, 0,
        ];
        for v in [1.0_f64, 2.0, 0.0, 0.0, 0.0, 3.0] {
            expected.extend_from_slice(&v.to_le_bytes());
        }
        assert_eq!(out, expected);
        assert_eq!(decode::<TwistStamped>(&out).unwrap(), m);
        assert!(decode::<TwistStamped>(&out[..3]).is_err());
        let mut big_endian = out.clone();
        big_endian[1] = 0;
        assert!(decode::<TwistStamped>(&big_endian).is_err());
    }
}
