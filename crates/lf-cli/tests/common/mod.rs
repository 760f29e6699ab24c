//! What the tests that run `lf plant` and `lf drive` as processes share.

use std::net::UdpSocket;

/// A UDP port free on loopback now, for the emulated Vicon stream, and below the kernel's
/// ephemeral range. A port the kernel hands out for port 0 is handed out again, once released,
/// to whatever socket binds port 0 next (another test's `lf plant` sending its stream, tests
/// running in parallel), and `lf drive` then cannot listen on it; no socket is given a port
/// below the range unless it asks for that port.
pub fn free_udp_port() -> u16 {
    let low = std::fs::read_to_string("/proc/sys/net/ipv4/ip_local_port_range")
        .ok()
        .and_then(|range| range.split_whitespace().next()?.parse::<u16>().ok())
        .unwrap_or(32768);
    let first = low.saturating_sub(12_000).max(1024).min(low);
    let span = u32::from(low - first);
    assert!(
        span > 0,
        "no unprivileged port below the ephemeral range (from {low})"
    );
    // Where to start looking: parallel tests and processes start in different places.
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |t| t.subsec_nanos());
    let start = (nanos ^ std::process::id().wrapping_mul(2_654_435_761)) % span;
    (0..span)
        .map(|k| first + ((start + k * 7_919) % span) as u16)
        .find(|&port| UdpSocket::bind(("127.0.0.1", port)).is_ok())
        .expect("a free UDP port below the ephemeral range")
}
