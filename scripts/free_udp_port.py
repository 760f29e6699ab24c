"""A UDP port free on loopback now, for the emulated Vicon stream, and below the kernel's
ephemeral range; printed when run as a script (scripts/lab.sh), imported by python/tests.

A port the kernel hands out for port 0 is handed out again, once released, to whatever socket
binds port 0 next (another lab's `lf plant` sending its stream, in tests run in parallel), and
`lf drive` then cannot listen on it; no socket is given a port below the range unless it asks
for that port. crates/lf-cli/tests/common/mod.rs does the same for the Rust tests.
"""

from __future__ import annotations

import random
import socket


def free_udp_port() -> int:
    try:
        with open("/proc/sys/net/ipv4/ip_local_port_range") as f:
            low = int(f.read().split()[0])
    except (OSError, ValueError, IndexError):
        low = 32768
    candidates = list(range(max(1024, low - 12000), low))
    random.shuffle(candidates)
    for port in candidates[:200]:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
        return port
    raise SystemExit("free_udp_port: no free UDP port below the ephemeral range")


if __name__ == "__main__":
    print(free_udp_port())
