"""The bad-input catalogue: every refused input of docs/testing.md, with the exact message a user
sees, checked here one by one; and docs/testing.md lists every message of this file verbatim."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

import leader_follower as lf
from conftest import ROOT, lf_binary

PAIR = """name = "x"
{head}
[leader]
initial_pose = [0.0, 0.0, 0.0]
[follower]
initial_pose = [1.0, 0.0, 0.0]
gains = {{ k_d = {k_d}, k_alpha = 1.0, k_theta = 1.0 }}
[formation]
mode = "marching"
distance = {distance}
"""

#: (surface, what, command or TOML, exact message; `FILE` stands for the file's path).
CLI = [
    ("CLI flags", "negative duration", ["run", "experiment1", "--duration", "-1"], "lf: --duration must be non-negative and finite (got -1)"),
    ("CLI flags", "zero period", ["run", "experiment1", "--period", "0"], "lf: --period must be positive and finite (got 0)"),
    ("CLI flags", "a period longer than the duration", ["run", "experiment1", "--period", "100", "--duration", "10"], "lf: period_secs: 100 s is longer than duration_secs = 10 s: the run would hold t = 0 only"),
    ("CLI flags", "more than 10⁹ samples", ["run", "experiment1", "--duration", "1e9", "--period", "0.001"], "lf: duration_secs: 1000000000 s at period_secs = 0.001 s is 1000000000001 samples, more than this program runs (1000000000)"),
    ("CLI flags", "an unknown scenario", ["run", "nope"], "lf: unknown scenario 'nope': not a built-in (experiment1, experiment2, flexible, wedge5, chain10, lattice3x3, swap4, overtake) nor a .toml file"),
    ("CLI flags", "an output that cannot be created", ["run", "experiment1", "--mcap", "/nonexistent/x.mcap"], "lf: cannot create /nonexistent/x.mcap: No such file or directory (os error 2)"),
    ("CLI flags", "a ROS 2 bag's directory that exists", ["run", "experiment1", "--no-mcap", "--ros2-bag", "/tmp"], "lf: --ros2-bag: /tmp: already exists (a bag is a new directory)"),
    ("CLI flags", "the wide CSV of a formation", ["run", "wedge5", "--csv", "/tmp/lf-catalogue.csv", "--csv-format", "wide"], "lf: --csv-format wide is the two-robot layout; wedge5 has 5 robots (use long)"),
    ("CLI flags", "a seed range backwards", ["sweep", "experiment1", "--seeds", "3..1"], "lf: --seeds 3..1: expected A..B with 0 <= A < B, or one seed"),
    ("CLI flags", "a --set without values", ["sweep", "experiment1", "--set", "k_d"], "lf: --set k_d: expected FIELD=V1,V2,..."),
    ("CLI flags", "a bad value in a sweep", ["sweep", "experiment1", "--set", "k_d=0.4,-1"], "lf: point 1 (k_d=-1): follower.gains.k_d: must be positive and finite (got -1)"),
    ("CLI flags", "a live port out of range", ["run", "experiment1", "--no-mcap", "--live", "localhost:99999"], "lf: live address localhost:99999: the port is not a number from 0 to 65535 (expected HOST:PORT, e.g. 127.0.0.1:8765)"),
    ("CLI flags", "a --set field given twice", ["sweep", "experiment1", "--set", "k_d=0.1,0.2", "--set", "k_d=0.3"], "lf: --set k_d is given twice: list all its values in one --set k_d=V1,V2,..."),
    ("CLI flags", "a grid of more than 100,000 points", ["sweep", "experiment1", "--set", "k_d=" + ",".join(["0.4"] * 400), "--set", "k_alpha=" + ",".join(["0.07"] * 400)], "lf: --set: the grid has 400 × 400 points, more than a sweep takes (100000); sweep it in parts"),
    ("CLI flags", "a drive without a link for every robot", ["drive", "experiment1", "--vicon", "127.0.0.1:0", "--bus", "leader=/dev/null"], "lf: --bus: no link for follower (every robot needs --bus ROBOT=PATH)"),
    ("CLI flags", "a chip running its own law with [safety]", ["drive", "swap4", "--vicon", "127.0.0.1:0", "--bus", "front_left=mcu-edge:/dev/null"], "lf: --bus front_left=mcu-edge:/dev/null: a chip on mcu-edge runs its own law, outside the safety filter of swap4's [safety]; use mcu:/dev/null (the PC filters every robot's twist)"),
    ("CLI flags", "a link for a robot that is not there", ["drive", "experiment1", "--vicon", "127.0.0.1:0", "--bus", "left1=/dev/null"], "lf: --bus left1=/dev/null: 'left1' is not a robot of experiment1 (leader, follower)"),
    ("CLI flags", "a Vicon address that is not one", ["drive", "experiment1", "--vicon", "tracker:51001", "--bus", "leader=/dev/null", "--bus", "follower=/dev/null"], "lf: --vicon tracker:51001: expected [HOST:]PORT with HOST an IP address (Tracker's port is 51001)"),
    ("CLI flags", "a stale limit of zero", ["drive", "experiment1", "--vicon", "127.0.0.1:0", "--stale", "0", "--bus", "leader=/dev/null", "--bus", "follower=/dev/null"], "lf: --stale must be positive and finite (got 0)"),
    ("CLI flags", "a stale limit no clock holds", ["drive", "experiment1", "--vicon", "127.0.0.1:0", "--stale", "1e308", "--bus", "leader=/dev/null", "--bus", "follower=/dev/null"], "lf: --stale 1e308 s: too long for the real-time loop (at most 4294967296 s)"),
    ("CLI flags", "a live speed of zero", ["run", "experiment1", "--no-mcap", "--live", "127.0.0.1:0", "--speed", "0"], "lf: speed: a positive number of simulated seconds per second, or max (got 0)"),
]

TOML = [
    ("TOML", "`period_secs = nan`", {"head": "period_secs = nan", "k_d": "1.0", "distance": "0.5"}, "lf: FILE:2: period_secs: must be positive and finite (got NaN)"),
    ("TOML", "a negative duration", {"head": "duration_secs = -5.0", "k_d": "1.0", "distance": "0.5"}, "lf: FILE:2: duration_secs: must be non-negative and finite (got -5)"),
    ("TOML", "`distance = inf`", {"head": "", "k_d": "1.0", "distance": "inf"}, "lf: FILE:10: formation.distance: formation distance is not finite"),
    ("TOML", "`k_d = -inf`", {"head": "", "k_d": "-inf", "distance": "0.5"}, "lf: FILE:7: follower.gains.k_d: must be positive and finite (got -inf)"),
    ("TOML", "a follower closer than its min_distance", {"head": "", "k_d": "1.0", "distance": "0.5", "pose": "[0.01, 0.0, 0.0]"}, "lf: FILE:6: follower.initial_pose: the robots start 0.01 m apart, closer than follower.min_distance = 0.05 m"),
]


def toml_file(tmp_path: Path, fields: dict[str, str]) -> Path:
    text = PAIR.format(**{k: v for k, v in fields.items() if k != "pose"})
    if "pose" in fields:
        text = text.replace("initial_pose = [1.0, 0.0, 0.0]", f"initial_pose = {fields['pose']}")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("surface, what, args, message", CLI, ids=[c[1] for c in CLI])
def test_cli_refusals(surface, what, args, message):
    done = subprocess.run([str(lf_binary()), *args], capture_output=True, text=True)
    assert done.returncode == 2, done
    assert done.stderr.strip() == message


@pytest.mark.parametrize("surface, what, fields, message", TOML, ids=[c[1] for c in TOML])
def test_toml_refusals(tmp_path, surface, what, fields, message):
    path = toml_file(tmp_path, fields)
    done = subprocess.run([str(lf_binary()), "run", str(path), "--mcap", str(tmp_path / "x.mcap")], capture_output=True, text=True)
    assert done.returncode == 2, done
    assert done.stderr.strip() == message.replace("FILE", str(path))
    with pytest.raises(ValueError) as e:
        lf.simulate(path)
    assert str(e.value) == message.removeprefix("lf: ").replace("FILE", str(path))


def _mcap(tmp_path: Path, content: bytes) -> Path:
    path = tmp_path / "bad.mcap"
    path.write_bytes(content)
    return path


PYTHON = [
    ("Python arguments", "an override of the wrong type", lambda _: lf.simulate("experiment1", k_d="fast"), 'override k_d: follower.gains.k_d: invalid type: string "fast", expected f64'),
    ("Python arguments", "a negative duration", lambda _: lf.simulate("experiment1", duration=-1), "duration must be positive and finite (got -1)"),
    ("Python arguments", "a negative seed", lambda _: lf.simulate("experiment1", seed=-1), "seed: must be a non-negative integer (got -1)"),
    ("Python arguments", "a scenario of the wrong type", lambda _: lf.simulate(42), "scenario: expected a built-in name, a .toml path or a Scenario, got int"),
    ("Python arguments", "an empty grid list", lambda _: lf.sweep("experiment1", grid={"k_d": []}), "grid['k_d']: a non-empty list of values (got [])"),
    ("Python arguments", "an unknown deadlock rule", lambda _: lf.simulate("overtake", safety__deadlock="push"), "safety.deadlock: 'keep_right' or 'wait' (got 'push')"),
    ("Python arguments", "safety on for a scenario without it", lambda _: lf.simulate("experiment1", safety=True), "override safety: true needs the scenario's own [safety] (separation, rate)"),
    ("Python arguments", "safety neither true nor false", lambda _: lf.simulate("swap4", safety="off"), "override safety: false (drop the scenario's [safety]) or true (keep it)"),
    ("Python arguments", "a chain of one robot", lambda _: lf.Formation.chain(1), "n: a chain needs 2 robots or more (got 1)"),
    ("Python arguments", "a lattice of 10¹⁰ robots", lambda _: lf.Formation.lattice(100000, 100000, 0.4), "rows, cols: a lattice of at most 100000 robots, the leader included (got 100000 x 100000)"),
    ("Python arguments", "a wedge with a NaN spacing", lambda _: lf.Formation.wedge(5, float("nan"), 0.5), "spacing: must be positive and finite (got NaN)"),
    ("Python arguments", "a wedge with an infinite angle", lambda _: lf.Formation.wedge(5, 0.4, float("inf")), "angle: must be finite (got inf)"),
    ("Python arguments", "a seed of 2**70", lambda _: lf.simulate("experiment1", seed=2**70), "seed: must be at most 2**64 - 1 = 18446744073709551615 (got 1180591620717411303424)"),
    ("Python arguments", "a sweep of 10¹¹ seeds", lambda _: lf.sweep("experiment1", seeds=range(10**11)), "seeds: 100000000000 seeds, more than one call runs (10000000); split it"),
    ("Python arguments", "a sweep of 2 points × 10⁷ seeds", lambda _: lf.sweep("experiment1", points=[{}, {"k_d": 0.5}], seeds=range(10**7)), "seeds: 2 points × 10000000 seeds is 20000000 runs, more than one call runs (10000000); split it"),
    ("numpy arrays", "a wrong shape", lambda _: lf.relative(np.zeros((3, 2)), np.zeros((3, 3))), "leader: expected shape (N, 3), got [3, 2]"),
    ("numpy arrays", "a wrong dtype", lambda _: lf.relative(np.zeros((3, 3), dtype=np.int64), np.ones((3, 3))), "leader: expected a float64 numpy array of shape (N, 3), got ndarray of dtype int64 and shape (3, 3)"),
    ("numpy arrays", "a non-positive gain", lambda _: lf.follower_law(np.zeros((2, 3)), np.ones((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)), gains=(0.4, -1, 0.07)), "gains: gain k_alpha must be positive"),
    ("MCAP files", "an empty file", lambda tmp: lf.read_mcap(_mcap(tmp, b"")), "FILE: an empty file, not an MCAP log"),
    ("MCAP files", "not MCAP", lambda tmp: lf.read_mcap(_mcap(tmp, b"hello, world")), "FILE: not an MCAP file (it does not start with the MCAP magic)"),
    ("MCAP files", "MCAP magic and nothing else", lambda tmp: lf.read_mcap(_mcap(tmp, b"\x89MCAP0\r\n")), "FILE: not a readable MCAP log (no scenario metadata before a cut record (EndOfFile))"),
    ("Packets", "a servo ID out of range", lambda _: lf.dynamixel.ping(254), "id: servo ID 254 is out of range (0-253)"),
    ("Packets", "a status packet with a bad checksum", lambda _: lf.dynamixel.parse_status(b"\xff\xff\x01\x02\x00\x00"), "bad checksum 0x00 (the bytes give 0xFC)"),
    ("Packets", "two wheels on one servo", lambda _: lf.dynamixel.wheel_packet([0.0] * 4, ids=(1, 1, 2, 3)), "ids: bad wheel configuration: two wheels share a servo ID"),
]


@pytest.mark.parametrize("surface, what, call, message", PYTHON, ids=[c[1] for c in PYTHON])
def test_python_refusals(tmp_path, surface, what, call, message):
    with pytest.raises(ValueError) as e:
        call(tmp_path)
    assert str(e.value) == message.replace("FILE", str(tmp_path / "bad.mcap"))


def test_testing_md_lists_every_refusal():
    text = (ROOT / "docs" / "testing.md").read_text()
    for surface, what, _, message in [*CLI, *TOML, *PYTHON]:
        row = re.compile(re.escape(f"| {what} |") + r".*" + re.escape(f"`{message}`"))
        assert any(row.search(line) for line in text.splitlines()), f"docs/testing.md lacks: {surface}, {what}: {message}"
