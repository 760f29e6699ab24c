//! The chip link's decoder on any bytes: never a panic; every message it yields encodes back
//! to a frame that decodes, byte for byte, to the same message; and after any bytes, a valid
//! frame is found within one largest frame's worth of bytes (a false header can claim that
//! many).
use lf_link::{Decoder, MAX_FRAME, Message};

fn encoded(m: &Message) -> ([u8; MAX_FRAME], usize) {
    let mut out = [0u8; MAX_FRAME];
    let n = m.encode(&mut out);
    (out, n)
}

/// One input: what this target holds, checked on `data` (panics where it does not hold).
pub fn run(data: &[u8]) {
    let mut d = Decoder::default();
    for &b in data {
        if let Some(m) = d.push(b) {
            let (bytes, n) = encoded(&m);
            let mut again = Decoder::default();
            let back: Vec<Message> = bytes[..n].iter().filter_map(|&b| again.push(b)).collect();
            assert_eq!(back.len(), 1);
            assert_eq!(encoded(&back[0]).0[..n], bytes[..n]);
        }
    }
    // Repeated past one largest frame, so that a false header at the end of the input can
    // swallow only the copies within its claimed length.
    let probe = Message::Halt {
        seq: 4242,
        torque_off: false,
    };
    let (bytes, n) = encoded(&probe);
    let copies = MAX_FRAME / n + 2;
    let found: Vec<Message> = (0..copies)
        .flat_map(|_| bytes[..n].iter())
        .filter_map(|&b| d.push(b))
        .collect();
    assert_eq!(found.last(), Some(&probe));
}
