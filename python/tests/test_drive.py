"""`lf.drive` with libmotioncapture's mock backend against `lf plant`'s servos: the poses the
mock delivers are the poses the loop used, the commands are the law's on those poses (tick 0
recomputed here from the laws over arrays, every tick by `lf replay`), and the servos received
the bytes the log says were sent."""

from __future__ import annotations

import math
import socket
import struct
import subprocess

import numpy as np
import pytest

import leader_follower as lf
from conftest import ROOT, free_udp_port, lf_binary, start_plant

motioncapture = pytest.importorskip("motioncapture")

SCENARIO = ROOT / "crates" / "lf-cli" / "tests" / "data" / "drive_pair.toml"

#: The mock's bodies: the pair where drive_pair starts, as position and quaternion (w, x, y, z).
BODIES = {"leader": (0.46, -0.027, -0.3909), "follower": (0.349, -0.297, -0.7115)}


def quaternion(theta: float) -> tuple[float, float, float, float]:
    return math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2)


@pytest.fixture()
def plant(tmp_path):
    nobody = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    nobody.bind(("127.0.0.1", 0))
    p, buses = start_plant(str(SCENARIO), nobody.getsockname()[1], "--capture", str(tmp_path))
    yield buses
    p.terminate()
    p.wait(timeout=10)
    nobody.close()


def decode(path, topic: str) -> list:
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [m for _, _, _, m in reader.iter_decoded_messages(topics=[topic])]


def test_lf_drive_runs_the_law_on_the_poses_libmotioncapture_delivers(plant, tmp_path):
    spec = ";".join(f"{n}({x},{y},0,{','.join(str(c) for c in quaternion(t))})" for n, (x, y, t) in BODIES.items())
    mock = motioncapture.connect("mock", {"rigid_bodies": spec, "frequency": "100"})
    log = tmp_path / "drive.mcap"
    result = lf.drive(str(SCENARIO), mocap=mock, bus=plant, duration=1.0, mcap=log)
    assert result["ending"] == "done" and result["exit_code"] == 0, result
    assert result["timing"].startswith("timing: ticks=")
    controls = decode(log, "/drive/control")
    assert len(controls) >= 40  # 51 ticks in 1 s at 20 ms, a few may be missed
    # Poses in: the mock's positions (float32 in libmotioncapture) and the yaw of its quaternion.
    want = []
    for x, y, t in BODIES.values():
        w, _, _, z = (float(np.float32(c)) for c in quaternion(t))
        want += [float(np.float32(x)), float(np.float32(y)), math.atan2(2 * w * z, 1 - 2 * z * z)]
    for c in controls:
        assert list(c.measured) == pytest.approx(want, abs=1e-12)
    # Commands out, tick 0 from the laws over arrays: the leader law on the circle's start
    # (m = (0, 0.7), ṁ = (0.22, 0), heading −π/2 turning at −2π/20), then the follower law
    # with η* = (d̄, ᾱ, θ_L) = (0.35, 0, θ_L) and η̇* = (0, 0, ω_L) (Theorem 2).
    first = controls[0]
    assert first.k == 0
    m = np.array(want).reshape(2, 3)
    rate = 2 * math.pi / 20
    u_leader = lf.leader_law(m[:1], np.array([[0.0, 0.7, -math.pi / 2]]), np.array([[0.7 * rate, 0.0, -rate]]))
    u_follower = lf.follower_law(
        m[:1], m[1:], u_leader, np.array([[0.35, 0.0, m[0, 2]]]), np.array([[0.0, 0.0, u_leader[0, 2]]]), gains=(1.0, 1.0, 1.0)
    )
    assert list(first.commands) == pytest.approx([*u_leader[0], *u_follower[0]], abs=1e-12)
    # Every tick: lf replay recomputes the logged commands and bytes exactly.
    replay = subprocess.run([str(lf_binary()), "replay", str(log)], capture_output=True, text=True)
    assert replay.returncode == 0 and "max_twist_diff=0e0 max_register_diff=0" in replay.stdout, replay
    # The servos received what the log says was sent, tick by tick, then zero and torque off.
    sent = [bytes(l.bytes) for msg in decode(log, "/drive/links") for l in msg.links if l.robot == "follower"]
    received = (tmp_path / "follower.bin").read_bytes()
    assert b"".join(sent) in received
    # The end: a SYNC WRITE of zero speed (20 bytes), then one of Torque Enable (address 24) = 0.
    assert received[-36:-16] == bytes(lf.dynamixel.wheel_packet([0.0] * 4))
    assert received[-16:-9] == b"\xff\xff\xfe\x0c\x83\x18\x01" and received[-8:-1:2] == b"\x00\x00\x00\x00"


def test_a_bad_bus_is_a_value_error_before_anything_is_opened():
    mock = motioncapture.connect("mock", {"rigid_bodies": "", "frequency": "100"})
    with pytest.raises(ValueError, match=r"^bus: no link for follower \(every robot needs one\)$"):
        lf.drive(str(SCENARIO), mocap=mock, bus={"leader": "/dev/null"})
    with pytest.raises(ValueError, match=r"^bus: 'wand' is not a robot of drive_pair \(leader, follower\)$"):
        lf.drive(str(SCENARIO), mocap=mock, bus={"wand": "/dev/null"})


def test_lf_drive_live_serves_the_real_run_to_a_foxglove_client(plant):
    """`lf drive --live`: a WebSocket client, as the Foxglove app connects, receives `/tf` of
    the run (the drive's own channels are advertised once the links are up, after `lf run`'s,
    so a client that connects at once may not have seen them yet: not asserted here)."""
    import asyncio

    from test_foxglove import first_messages

    vicon = free_udp_port()
    tracker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    buses = [f"--bus={r}={p}" for r, p in plant.items()]
    p = subprocess.Popen(
        [str(lf_binary()), "drive", str(SCENARIO), "--vicon", f"127.0.0.1:{vicon}", *buses, "--live", "127.0.0.1:0", "--duration", "3"],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert p.stdout is not None
        url = next(line.split()[1] for line in p.stdout if line.startswith("live "))
        # The pair where drive_pair starts, as Tracker would send it, 100 times a second.
        frames = {"n": 1}

        def datagram() -> bytes:
            out = struct.pack("<IB", frames["n"], len(BODIES))
            for name, (x, y, t) in BODIES.items():
                out += bytes([0]) + struct.pack("<H", 72) + name.encode().ljust(24, b"\0") + struct.pack("<6d", x * 1e3, y * 1e3, 0, 0, 0, t)
            frames["n"] += 1
            return out

        async def watch():
            async def feed():
                while p.poll() is None:
                    tracker.sendto(datagram(), ("127.0.0.1", vicon))
                    await asyncio.sleep(0.01)

            feeder = asyncio.create_task(feed())
            try:
                return await asyncio.wait_for(first_messages(url, "/tf"), 20)
            finally:
                feeder.cancel()

        info, topics, got = asyncio.run(watch())
        assert {"/tf", "/scene", "/leader/command", "/formation/edges"} <= set(topics), topics
        names = [t.child_frame_id for t in got[0][0].transforms]
        assert names[:2] == ["leader", "follower"]
    finally:
        p.terminate()
        p.wait(timeout=10)
        tracker.close()
