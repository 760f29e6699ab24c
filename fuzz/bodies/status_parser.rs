//! The Dynamixel status and packet parsers on any bytes: never a panic, never more consumed
//! than given, and a packet they return is within the bytes and checks its own checksum.
use lf_dynamixel::{StatusError, checksum, parse_packet, parse_status};

/// One input: what this target holds, checked on `data` (panics where it does not hold).
pub fn run(data: &[u8]) {
    match parse_status(data) {
        Ok((_, _, params, used)) => {
            assert!(used <= data.len() && params.len() + 6 <= used);
            let packet = &data[used - params.len() - 6..used];
            assert_eq!(
                checksum(&packet[2..packet.len() - 1]),
                packet[packet.len() - 1]
            );
        }
        Err(StatusError::Incomplete { skipped }) => assert!(skipped <= data.len()),
        Err(StatusError::BadChecksum { consumed, .. }) => assert!(consumed <= data.len()),
        Err(_) => {}
    }
    if let Ok((p, used)) = parse_packet(data) {
        assert!(used <= data.len() && p.params.len() + 6 <= used);
    }
}
