"""Dynamixel Protocol 1.0 packets and AX-12W wheel-mode commands (``lf-dynamixel``)."""

from typing import Any, Sequence

__all__ = [
    "BROADCAST_ID",
    "CW_ANGLE_LIMIT",
    "MOVING_SPEED",
    "PRESENT_SPEED",
    "TORQUE_ENABLE",
    "parse_status",
    "ping",
    "read",
    "setup_packets",
    "sync_write",
    "wheel_packet",
    "wheel_registers",
    "write",
]

BROADCAST_ID: int
MOVING_SPEED: int
TORQUE_ENABLE: int
CW_ANGLE_LIMIT: int
PRESENT_SPEED: int

def ping(id: int) -> bytes:
    """PING `id` (0-253): the instruction packet as bytes."""

def read(id: int, address: int, length: int) -> bytes:
    """READ `length` bytes from `address` of servo `id` (0-253)."""

def write(id: int, address: int, data: bytes) -> bytes:
    """WRITE `data` to `address` of servo `id` (0-253, or 254 to broadcast)."""

def sync_write(address: int, data_length: int, entries: Sequence[tuple[int, bytes]]) -> bytes:
    """SYNC WRITE `data_length` bytes from `address` to several servos."""

def wheel_registers(
    wheel_speeds: Sequence[float],
    *,
    ids: Sequence[int] = (1, 2, 3, 4),
    mounts: Sequence[str] = ("mirrored", "direct", "mirrored", "direct"),
    scales: Sequence[float] = (1.0, 1.0, 1.0, 1.0),
    no_load_speed: float = 49.21828490624009,
) -> dict[str, list[Any]]:
    """Moving Speed registers, the speeds they command and the quantization error."""

def wheel_packet(
    wheel_speeds: Sequence[float],
    *,
    ids: Sequence[int] = (1, 2, 3, 4),
    mounts: Sequence[str] = ("mirrored", "direct", "mirrored", "direct"),
    scales: Sequence[float] = (1.0, 1.0, 1.0, 1.0),
    no_load_speed: float = 49.21828490624009,
) -> bytes:
    """One robot's SYNC WRITE of Moving Speed (20 bytes)."""

def setup_packets(ids: Sequence[int] = (1, 2, 3, 4)) -> list[bytes]:
    """Wheel mode (both angle limits 0), then torque on."""

def parse_status(data: bytes) -> dict[str, Any] | None:
    """The first status packet in `data`; None without a whole one; ValueError on a bad checksum."""
