"""The logs through the Foxglove SDK: Foxglove's typed messages satisfy Foxglove's official JSON
Schemas once decoded from protobuf, the live WebSocket server of `lf run --live` speaks the
Foxglove protocol to a plain `websockets` client and sends the run's first sample, and
`lf.simulate(..., mcap=...)` writes the CLI's bytes."""

from __future__ import annotations

import asyncio
import base64
import json
import signal
import struct
import subprocess
import time
import types
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

import leader_follower as lf
from leader_follower._mcap import _as_dict

from conftest import lf_binary

SCHEMAS = Path(__file__).resolve().parents[3] / "shared" / "foxglove-schemas"
TIMEOUT_S = 60.0
# What the logs of the JSON writer may differ from today's run by: the control path's
# trigonometry and operations changed once since, in the last bits (largest seen 3.6e-15).
LAST_BITS = 1e-12


def foxglove_json(message) -> object:
    """A decoded protobuf message in Foxglove's JSON form: every field, and time as
    ``{sec, nsec}`` where protobuf's well-known types say ``{seconds, nanos}``."""
    d = _as_dict(message)

    def fix(v):
        if isinstance(v, dict):
            if set(v) == {"seconds", "nanos"}:
                return {"sec": v["seconds"], "nsec": v["nanos"]}
            return {k: fix(x) for k, x in v.items()}
        if isinstance(v, list):
            return [fix(x) for x in v]
        return v

    return fix(d)


def test_foxglove_messages_satisfy_the_official_schemas(cli_mcap):
    import jsonschema

    if not SCHEMAS.is_dir():
        pytest.skip(f"Foxglove's schemas not found at {SCHEMAS} (../shared beside the repo)")
    path = cli_mcap("experiment1", "--duration", "12")
    factory, seen, checked = DecoderFactory(), {}, 0
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(topics=["/tf", "/scene"]):
            seen[channel.topic] = seen.get(channel.topic, 0) + 1
            # The static scene (t = 0), the first sample, and one late in the run.
            if seen[channel.topic] not in (1, 2, 50):
                continue
            assert schema.encoding == "protobuf" and channel.message_encoding == "protobuf"
            decoded = factory.decoder_for(channel.message_encoding, schema)(message.data)
            official = json.loads((SCHEMAS / f"{schema.name.removeprefix('foxglove.')}.json").read_text())
            errors = [e.message for e in jsonschema.Draft202012Validator(official).iter_errors(foxglove_json(decoded))]
            assert not errors, (channel.topic, seen[channel.topic], errors[:3])
            checked += 1
    assert set(seen) == {"/tf", "/scene"} and checked == 6


def test_simulate_writes_the_clis_mcap(cli_mcap, tmp_path):
    cli = cli_mcap("wedge5", "--duration", "5", "--seed", "3")
    run = lf.simulate("wedge5", duration=5.0, seed=3, mcap=tmp_path / "py.mcap")
    assert (tmp_path / "py.mcap").read_bytes() == cli.read_bytes()
    back = lf.read_mcap(tmp_path / "py.mcap")
    np.testing.assert_array_equal(back.poses, run.poses)
    np.testing.assert_array_equal(back.errors_true, run.errors_true)


async def first_messages(
    url: str, topic: str = "/tf", count: int = 1, status: list[dict] | None = None
) -> tuple[dict, list[str], list[tuple[object, int]]]:
    """Connects as the Foxglove app does, subscribes to `topic`, and returns serverInfo, the
    advertised topics, and the first `count` messages on it, decoded, with their log times;
    then, given a `status` list, reads on until the server publishes a status into it."""
    import websockets

    async with websockets.connect(url, subprotocols=["foxglove.sdk.v1"], close_timeout=1) as ws:
        assert ws.subprotocol == "foxglove.sdk.v1"
        info = json.loads(await ws.recv())
        assert info["op"] == "serverInfo", info
        channels: dict[str, dict] = {}
        while "/tf" not in channels or "/scene" not in channels:
            frame = await ws.recv()
            # A server with the "time" capability may send binary time frames (opcode 2) before
            # it has advertised every channel; only the JSON ops are read here.
            if isinstance(frame, bytes):
                continue
            msg = json.loads(frame)
            if msg["op"] == "advertise":
                channels.update({c["topic"]: c for c in msg["channels"]})
        ch = channels[topic]
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": ch["id"]}]}))
        schema = types.SimpleNamespace(
            id=ch["id"], name=ch["schemaName"], encoding=ch["schemaEncoding"], data=base64.b64decode(ch["schema"])
        )
        decode = DecoderFactory().decoder_for(ch["encoding"], schema)
        got: list[tuple[object, int]] = []
        while len(got) < count:
            frame = await ws.recv()
            # Binary "message data": opcode 1, subscription id (u32), log time (u64), payload.
            if isinstance(frame, bytes) and frame[0] == 1:
                sub, log_time = struct.unpack_from("<IQ", frame, 1)
                assert sub == 1
                got.append((decode(frame[13:]), log_time))
        while status is not None and not status:
            frame = await ws.recv()
            if isinstance(frame, str) and json.loads(frame)["op"] == "status":
                status.append(json.loads(frame))
        return info, sorted(channels), got


async def first_tf(url: str, status: list[dict] | None = None) -> tuple[dict, list[str], object, int]:
    """serverInfo, the advertised topics, and the first /tf message with its log time."""
    info, topics, got = await first_messages(url, status=status)
    return info, topics, got[0][0], got[0][1]


def test_live_view_serves_the_run_to_a_websocket_client(tmp_path):
    mcap = tmp_path / "live.mcap"
    proc = subprocess.Popen(
        [str(lf_binary()), "run", "experiment1", "--live", "127.0.0.1:0", "--speed", "max", "--mcap", str(mcap)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline()
        assert line.startswith("live"), line
        url = line.split()[1]
        assert proc.stdout.readline().split()[1].startswith("https://app.foxglove.dev")
        status: list[dict] = []
        info, topics, tf, log_time = asyncio.run(asyncio.wait_for(first_tf(url, status), TIMEOUT_S))
        assert info["name"] == "lf experiment1" and "time" in info["capabilities"]
        # The app is told how the run ended (level 0: info).
        assert status[0]["level"] == 0 and "the run is over (513 samples, t = 0 … 59.904 s)" in status[0]["message"]
        assert len(topics) == 15
        # The first message is the run's first sample, to the last bit.
        run = lf.simulate("experiment1")
        assert log_time == 0
        names = [t.child_frame_id for t in tf.transforms]
        assert names == ["leader", "follower", "leader_reference", "follower_desired"]
        for t, pose in zip(tf.transforms, run.poses[0]):
            assert (t.translation.x, t.translation.y) == (pose[0], pose[1])
            assert np.isclose(2 * np.arctan2(t.rotation.z, t.rotation.w), pose[2], atol=1e-12)
        # Unpaced, the run is over at once; the server waits for Ctrl-C and then ends cleanly.
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=TIMEOUT_S)
        assert proc.returncode == 0, err
        assert "samples           513" in out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    # The MCAP written beside the live view is the plain run's.
    plain = tmp_path / "plain.mcap"
    subprocess.run([str(lf_binary()), "run", "experiment1", "--mcap", str(plain)], check=True, capture_output=True)
    assert mcap.read_bytes() == plain.read_bytes()
    with open(plain, "rb") as f:
        assert sorted(c.topic for c in make_reader(f).get_summary().channels.values()) == topics


def test_a_late_viewer_is_sent_the_bodies_and_the_path():
    proc = subprocess.Popen(
        [str(lf_binary()), "run", "experiment1", "--live", "127.0.0.1:0", "--no-wait", "--speed", "20", "--no-mcap"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        url = proc.stdout.readline().split()[1]
        time.sleep(0.5)  # the run is under way: 60 s at 20x is 3 s
        _, _, got = asyncio.run(asyncio.wait_for(first_messages(url, "/scene", 3), TIMEOUT_S))
        # The static scene is sent to this client at the frame after it subscribed (or the
        # one after, if it subscribed while a frame was being logged), at the run's time.
        static = [(m, t) for m, t in got if [e.id for e in m.entities][:2] == ["leader_reference_path", "leader_body"]]
        assert len(static) == 1, [[e.id for e in m.entities] for m, _ in got]
        scene, log_time = static[0]
        assert log_time > 0 and [e.id for e in scene.entities][2:] == ["follower_body"]
        assert scene.entities[1].frame_locked
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=TIMEOUT_S)


def test_python_live_view_with_a_client_in_another_thread():
    import threading

    urls: list[str] = []
    got: dict[str, object] = {}

    def client() -> None:
        while not urls:
            threading.Event().wait(0.01)
        got["tf"] = asyncio.run(asyncio.wait_for(first_tf(urls[0]), TIMEOUT_S))

    thread = threading.Thread(target=client, daemon=True)
    thread.start()
    run = lf.simulate(
        "wedge5", duration=3.0, live="127.0.0.1:0", speed="max", on_live=lambda ws, app: urls.append(ws)
    )
    thread.join(TIMEOUT_S)
    _, topics, tf, log_time = got["tf"]
    assert "/formation/edges" in topics and log_time == 0
    for t, pose in zip(tf.transforms, run.poses[0]):
        assert (t.translation.x, t.translation.y) == (pose[0], pose[1])


def test_speed_without_live_and_a_busy_port_are_refused(tmp_path):
    # (The bad address and speed are in docs/testing.md's catalogue, test_catalogue.py.)
    r = subprocess.run([str(lf_binary()), "run", "experiment1", "--no-mcap", "--speed", "2"], capture_output=True, text=True)
    assert r.returncode == 2 and "--live" in r.stderr, r.stderr
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        r = subprocess.run(
            [str(lf_binary()), "run", "experiment1", "--no-mcap", "--live", f"127.0.0.1:{port}"],
            capture_output=True,
            text=True,
            timeout=TIMEOUT_S,
        )
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith(f"lf: live address 127.0.0.1:{port}: cannot start the server:"), r.stderr
    with pytest.raises(ValueError, match="live: True, False or 'HOST:PORT'"):
        lf.simulate("experiment1", live=42)


@pytest.mark.parametrize(
    "file, scenario, kwargs",
    [("experiment1_6s_seed2_json.mcap", "experiment1", {"duration": 6.0, "seed": 2}), ("wedge5_3s_json.mcap", "wedge5", {"duration": 3.0})],
)
def test_logs_of_the_json_writer_still_read(file, scenario, kwargs):
    """Logs written by `lf run` before the SDK (JSON messages, 7d6a74a) read to the same run:
    to the last bits, which moved once after they were written (tests/golden/README.md)."""
    path = Path(__file__).parent / "data" / file
    with open(path, "rb") as f:
        assert {c.message_encoding for c in make_reader(f).get_summary().channels.values()} == {"json"}
    back, run = lf.read_mcap(path), lf.simulate(scenario, **kwargs)
    assert back.poses.shape == run.poses.shape and back.t.tolist() == run.t.tolist()
    for got, want in [(back.poses, run.poses), (back.errors, run.errors), (back.twists, run.twists)]:
        np.testing.assert_allclose(got, want, rtol=0, atol=LAST_BITS)


@pytest.mark.parametrize("wait", [True, False])
def test_ctrl_c_ends_a_python_live_run_and_finishes_its_mcap(tmp_path, wait):
    """Waiting for a client, or paced at real time: SIGINT raises KeyboardInterrupt and the
    MCAP is a finished log of what ran, marked interrupted."""
    import sys

    mcap = tmp_path / "live.mcap"
    script = (
        "import sys, leader_follower as lf\n"
        "try:\n"
        f"    lf.simulate('experiment1', live='127.0.0.1:0', wait={wait}, mcap=sys.argv[1],"
        " on_live=lambda ws, app: print(ws, flush=True))\n"
        "except KeyboardInterrupt:\n"
        "    print('KeyboardInterrupt', flush=True)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script, str(mcap)], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().startswith("ws://127.0.0.1:")
        # Real time at 117 ms a sample: about five samples in 0.6 s (none while waiting).
        time.sleep(0.6)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=TIMEOUT_S)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert "KeyboardInterrupt" in out
    run = lf.read_mcap(mcap)
    assert run.summary["interrupted"] == "SIGINT"
    assert (len(run.t) == 0) if wait else (1 <= len(run.t) <= 20), len(run.t)
