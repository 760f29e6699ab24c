"""`lf plant`'s emulated servos against ROBOTIS's own SDK (dynamixel-sdk, PortHandler on the
printed pseudo-terminal, PacketHandler(1.0)): ping, read, write and sync write, and the robot
moving by what was written, seen in the plant's Vicon datagrams."""

from __future__ import annotations

import socket
import struct
import time

import pytest

from conftest import start_plant

dynamixel_sdk = pytest.importorskip("dynamixel_sdk")


@pytest.fixture()
def plant():
    """A running `lf plant experiment1` (noise off), its buses and its Vicon socket."""
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(2.0)
    port = rx.getsockname()[1]
    p, buses = start_plant("experiment1", port, "--no-noise", "--duration", "30")
    yield buses, rx
    p.terminate()
    p.wait(timeout=10)
    rx.close()


def leader_position(rx: socket.socket) -> tuple[float, float]:
    """The leader's position from the newest Vicon datagram (its first object): the ones
    queued on the socket are read past."""
    data, _ = rx.recvfrom(65536)
    rx.setblocking(False)
    try:
        while True:
            data, _ = rx.recvfrom(65536)
    except BlockingIOError:
        pass
    finally:
        rx.settimeout(2.0)
    # u32 frame, u8 items; item: u8 id, u16 size, char[24] name, f64 x, y, z (mm), ...
    x, y = struct.unpack_from("<dd", data, 5 + 3 + 24)
    assert data[8:14] == b"leader"
    return x / 1000.0, y / 1000.0


def test_robotis_sdk_pings_reads_writes_and_sync_writes_the_emulated_servos(plant):
    buses, rx = plant
    sdk = dynamixel_sdk
    port = sdk.PortHandler(buses["leader"])
    assert port.openPort()
    assert port.setBaudRate(1_000_000)
    ph = sdk.PacketHandler(1.0)
    try:
        for dxl in (1, 2, 3, 4):
            model, result, error = ph.ping(port, dxl)
            assert (model, result, error) == (44, sdk.COMM_SUCCESS, 0)
        _, result, _ = ph.ping(port, 9)
        assert result != sdk.COMM_SUCCESS  # no servo 9 on this bus
        value, result, error = ph.read2ByteTxRx(port, 1, 0)
        assert (value, result, error) == (44, sdk.COMM_SUCCESS, 0)
        for dxl in (1, 2, 3, 4):
            for address in (6, 8):  # wheel mode: both angle limits 0
                assert ph.write2ByteTxRx(port, dxl, address, 0)[0] == sdk.COMM_SUCCESS
            assert ph.write1ByteTxRx(port, dxl, 24, 1)[0] == sdk.COMM_SUCCESS
        assert ph.read1ByteTxRx(port, 3, 24)[0] == 1
        before = leader_position(rx)
        # Every wheel forward at 300 steps (left servos mirrored: bit 10), one SYNC WRITE.
        group = sdk.GroupSyncWrite(port, ph, 32, 2)
        for dxl, register in ((1, 1024 + 300), (2, 300), (3, 1024 + 300), (4, 300)):
            assert group.addParam(dxl, [register & 0xFF, register >> 8])
        assert group.txPacket() == sdk.COMM_SUCCESS
        assert ph.read2ByteTxRx(port, 2, 38)[0] == 300  # present speed follows
        time.sleep(0.5)
        after = leader_position(rx)
        # 300 steps is 300/1023 of 49.2 rad/s = 14.4 rad/s a wheel, 0.40 m/s forward (body
        # y): in 0.5 s about 0.2 m. At least half of it, wherever the heading points.
        moved = ((after[0] - before[0]) ** 2 + (after[1] - before[1]) ** 2) ** 0.5
        assert 0.1 < moved < 0.4, moved
    finally:
        port.closePort()
