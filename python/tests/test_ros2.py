"""`lf drive --ros2` and `lf plant --ros2` on the ROS 2 graph, tested against an independent DDS:
Eclipse Cyclone DDS (`cyclonedds` on PyPI, ROS 2's rmw_cyclonedds), its ROS 2 types written from
their `.msg` definitions (cyclone.py). No ROS 2 installation is involved (none installs here).
Each test on a domain of its own, discovery on the loopback interface only."""

from __future__ import annotations

import math
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest

pytest.importorskip("cyclonedds")

from cyclone import (  # noqa: E402
    LATCHED,
    CmdVel,
    DiagnosticArray,
    Header,
    Lab,
    Peer,
    PoseStamped,
    Time,
    TwistStamped,
    new_domain,
    now_stamp,
    pose,
    ros_env,
    valid,
)

import leader_follower as lf  # noqa: E402
from conftest import ROOT, lf_binary  # noqa: E402

# Experiment 1's pair with gains that settle in seconds, 20 ms period, 12 s.
PAIR = ROOT / "crates" / "lf-cli" / "tests" / "data" / "drive_pair.toml"
STARTS = {"leader": (0.460, -0.027, -0.3909), "follower": (0.349, -0.297, -0.7115)}
# How long a run may take beyond its duration on a loaded machine (discovery, the first pose).
SLACK_S = 30.0
# How late after the drive's first command Cyclone's reader may match its cmd_vel writer
# (discovery on loopback takes milliseconds; a loaded 2-core machine, more).
LATE_MATCH_S = 0.5
# The stale guard for the formation runs against the Python lab: its thread shares the GIL
# with Cyclone's listener threads, and on a loaded 2-core machine it can publish nothing for
# longer than the drive's default of 3 periods (60 ms): a CI run here took a stale stop at
# 7.6 s of 12 (and another at 2.7 s of the silent parent's 6). Half a second covers such a
# hold-up; the stale stop itself is tested with a silent robot below.
LAB_STALE = ("--stale", "0.5")


def lab(domain: int, scenario: Path, *args: str) -> subprocess.Popen:
    """lf plant --ros2 on `domain`, its first line (where its node is) read."""
    plant = subprocess.Popen(
        [str(lf_binary()), "plant", str(scenario), "--ros2", *args],
        env=ros_env(domain),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert plant.stdout is not None
    ready = plant.stdout.readline()
    assert ready.startswith(f"ros2 domain={domain} poses=pose:/vrpn_mocap/{{robot}}/pose cmd=twist:/{{robot}}/cmd_vel"), ready
    return plant


def drive(domain: int, *args: str, scenario: Path = PAIR) -> subprocess.Popen:
    return subprocess.Popen(
        [str(lf_binary()), "drive", str(scenario), "--ros2", *args],
        env=ros_env(domain),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def finished(p: subprocess.Popen, within: float) -> tuple[int, str, str]:
    out, err = p.communicate(timeout=within)
    return p.returncode, out, err


def summary_value(text: str, line: str, key: str) -> float:
    """`key = value` on the first line starting with `line`."""
    row = next(r for r in text.splitlines() if r.startswith(line))
    return float(row.split(f"{key} = ")[1].split()[0])


def simulated_final_error(key: str) -> float:
    run = subprocess.run([str(lf_binary()), "run", str(PAIR), "--no-noise", "--no-mcap"], capture_output=True, text=True, check=True)
    return summary_value(run.stdout, "final error", key)


def ros2_counts(out: str) -> dict[str, int]:
    """The summary's counts of the poses received."""
    m = re.search(
        r"ros2 poses +(\d+) received, (\d+) taken; dropped: (\d+) malformed, (\d+) in another frame, (\d+) not newer"
        r" than the robot's newest, (\d+) stamped ahead of this clock, (\d+) too far from the robot's newest",
        out,
    )
    assert m, out
    keys = ["received", "taken", "malformed", "foreign", "old", "future", "implausible"]
    return dict(zip(keys, map(int, m.groups())))


def assert_zero_last(cmd: CmdVel, robots) -> None:
    """The last message on every robot's cmd_vel is a zero twist, after moving ones."""
    for r in robots:
        twists = cmd.twists(r)
        assert len(twists) > 10, (r, len(twists))
        assert twists[-1] == (0.0, 0.0, 0.0), (r, twists[-3:])
        assert any(t != (0.0, 0.0, 0.0) for t in twists), r


# Tolerances against `lf run` of the same pair (no noise), from what differs between this lab
# and the simulator: the lab's poses are up to a frame (10 ms) old when a tick reads them, and
# its bases take a command at their next 10 ms step, so the law acts up to ~25 ms late (Python's
# sleeps on a loaded machine); the rigid pair turns at ω = 2π/20 s, a 25 ms lag is 8 mrad in α and
# θ, and the velocity error it leaves is held at e = error / k (k = 1/s): ≤ 0.3 m/s · 0.025 s ·
# ω = 2.4 mm in d. So 5 mm in e_d and 25 mrad in the angles (2× and 3× those).
TOLERANCES = {"e_d": 0.005, "e_alpha": 0.025, "e_theta": 0.025}


@pytest.mark.parametrize("source", ["pose", "tf", "named"])
def test_lf_drive_holds_the_formation_of_a_cyclone_lab(source):
    domain = new_domain()
    peer = Peer(domain)
    lab = Lab(peer, STARTS, source=source)
    lab.start()
    flag = {"pose": "pose:/vrpn_mocap/{robot}/pose", "tf": "tf:/tf", "named": "named:/poses"}[source]
    try:
        p = drive(domain, "--ros2-poses", flag, *LAB_STALE)
        code, out, err = finished(p, 12 + SLACK_S)
    finally:
        lab.stop()
    assert code == 0, f"exit {code}\n{out}\n{err}"
    assert "ros2 domain=" in out and f"poses={flag}" in out
    counts = ros2_counts(out)
    # Every pose the lab published reached the law's source (best effort on loopback may lose
    # a few); none was dropped.
    assert counts["taken"] > 0.9 * 2 * 12 * 100 * 0.95, counts
    assert counts["malformed"] == counts["foreign"] == counts["old"] == 0, counts
    for key, tol in TOLERANCES.items():
        got = summary_value(out, "final error", key)
        want = simulated_final_error(key)
        assert abs(got - want) <= tol, (source, key, got, want)
    assert_zero_last(lab.cmd, STARTS)


def test_poses_in_another_frame_not_newer_ahead_or_out_of_reach_are_dropped_and_counted(tmp_path):
    domain = new_domain()
    peer = Peer(domain)
    lab = Lab(peer, STARTS)
    stray = peer.writer("/vrpn_mocap/follower/pose", PoseStamped)
    lab.start()
    try:
        log = tmp_path / "strays.mcap"
        p = drive(domain, "--duration", "4", "--mcap", str(log))
        # Once the drive is up and the lab's poses flow, 20 times a second each: a pose in the
        # map frame, one stamped in 2001, one stamped an hour ahead, and one stamped now in the
        # world frame 3 m away (a swapped body). None may move the follower (it would jump to
        # the origin, next to nothing, or be driven 3 m off).
        time.sleep(1.0)
        sent = 0
        while p.poll() is None:
            stray.write(PoseStamped(Header(now_stamp(), "map"), pose(0.0, 0.0, 0.0)))
            stray.write(PoseStamped(Header(Time(1_000_000_000, 0), "world"), pose(0.0, 0.0, 0.0)))
            ahead = now_stamp()
            stray.write(PoseStamped(Header(Time(ahead.sec + 3600, ahead.nanosec), "world"), pose(0.0, 0.0, 0.0)))
            x, y, theta = lab.truth["follower"]
            stray.write(PoseStamped(Header(now_stamp(), "world"), pose(x + 3.0, y, theta)))
            sent += 1
            time.sleep(0.05)
        code, out, err = finished(p, 10)
    finally:
        lab.stop()
    sent_map = sent_old = sent_future = sent_far = sent
    assert code == 0, f"exit {code}\n{out}\n{err}"
    counts = ros2_counts(out)
    # Sent before the drive was up are not counted; most of them reached it.
    assert 0.5 * sent_map <= counts["foreign"] <= sent_map, (counts, sent_map)
    # A far pose is out of reach, or "not newer" when the lab's next pose overtook it on the
    # way (its stamp was taken first): dropped either way, counted as one or the other.
    assert 0.5 * sent_old <= counts["old"] <= sent_old + sent_far, (counts, sent_old)
    assert 0.5 * sent_future <= counts["future"] <= sent_future, (counts, sent_future)
    assert 0.5 * sent_far <= counts["implausible"] <= sent_far, (counts, sent_far)
    # The follower held its place in the formation (a far pose taken would have thrown e_d
    # by metres).
    assert abs(summary_value(out, "final error", "e_d")) <= 0.01, out
    # /drive/timing counts every kind of drop as it happens: never less from tick to tick,
    # and by the last tick most of the summary's (strays go on coming while the run ends:
    # 20 a second of each kind over the end's half second or so).
    from test_drive import decode

    timing = decode(log, "/drive/timing")
    kinds = {"foreign": "dropped_foreign", "old": "dropped_old", "future": "dropped_future", "implausible": "dropped_implausible"}
    for kind, field in kinds.items():
        seen = [getattr(m, field) for m in timing]
        assert seen == sorted(seen), (kind, seen)
        assert counts[kind] - 20 <= seen[-1] <= counts[kind], (kind, seen[-5:], counts)
    # The follower never jumped to the origin: the robots never came closer than they start.
    closest = float(next(r for r in out.splitlines() if r.startswith("closest approach")).split()[2])
    assert closest >= 0.29, out


def test_lf_drive_against_lf_plant_over_dds_and_the_bag_holds_what_cyclone_received(tmp_path):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    domain = new_domain()
    peer = Peer(domain)
    watch = CmdVel(peer, list(STARTS))
    plant = lab(domain, PAIR, "--no-noise")
    try:
        bag, log = tmp_path / "bag", tmp_path / "drive.mcap"
        code, out, err = finished(drive(domain, "--ros2-bag", str(bag), "--mcap", str(log), *LAB_STALE), 12 + SLACK_S)
        assert code == 0, f"exit {code}\n{out}\n{err}"
    finally:
        plant.send_signal(signal.SIGINT)
        rest, perr = plant.communicate(timeout=10)
    line = next(r for r in rest.splitlines() if r.startswith("true error follower -> leader"))
    values = dict(kv.split("=") for kv in line.split()[5:8])
    for key, tol in TOLERANCES.items():
        assert abs(float(values[key]) - simulated_final_error(key)) <= tol, (key, line)
    assert_zero_last(watch, STARTS)
    # The bag's cmd_vel (the twist of every tick the law ran) is what Cyclone received, value
    # for value, then the zero twist of the end. cmd_vel is volatile, as ROS 2's is: a reader
    # matched after the drive's writer had sent its first twists never gets those, and on a
    # loaded machine Cyclone's match can come a few ticks after the drive's first command (a
    # CI run here missed one). So what Cyclone got is the bag's from some tick on, no later
    # than LATE_MATCH_S in.
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        bagged = {r: [] for r in STARTS}
        for connection, _, raw in reader.messages():
            if connection.topic.endswith("/cmd_vel"):
                t = store.deserialize_cdr(raw, connection.msgtype).twist
                bagged[connection.topic.split("/")[1]].append((t.linear.x, t.linear.y, t.angular.z))
    for r in STARTS:
        got, sent = watch.twists(r), bagged[r] + [(0.0, 0.0, 0.0)]
        late = len(sent) - len(got)
        assert 0 <= late <= LATE_MATCH_S / lf.Scenario.load(str(PAIR)).period and got == sent[late:], (r, late, got[:3], sent[:3])
    # Every tick recomputed from the log, the twists it wrote on each cmd_vel bit for bit.
    replay = subprocess.run([str(lf_binary()), "replay", str(log)], capture_output=True, text=True, timeout=60)
    assert replay.returncode == 0 and "max_twist_diff=0e0 max_register_diff=0" in replay.stdout, replay


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_sends_every_robot_a_zero_twist_delivered_then_exits(sig, code):
    domain = new_domain()
    peer = Peer(domain)
    lab = Lab(peer, STARTS)
    lab.start()
    try:
        p = drive(domain, "--duration", "60")
        deadline = time.monotonic() + SLACK_S
        # Until the robots are moving.
        while time.monotonic() < deadline and not any(t != (0.0, 0.0, 0.0) for t in lab.cmd.twists("leader")):
            time.sleep(0.1)
        time.sleep(1.0)
        p.send_signal(sig)
        got, out, err = finished(p, 10)
        time.sleep(0.2)
    finally:
        lab.stop()
    assert got == code, (out, err)
    assert "every robot sent a zero twist on its cmd_vel" in err, err
    assert_zero_last(lab.cmd, STARTS)


def test_a_silent_robot_stops_every_robot_and_ends_the_run():
    domain = new_domain()
    peer = Peer(domain)
    # The follower's mocap goes silent 3 s in; the leader's poses keep coming.
    lab = Lab(peer, STARTS, silent=("follower",), silent_after=3.0)
    lab.start()
    try:
        start = time.monotonic()
        code, out, err = finished(drive(domain, "--duration", "60", "--stale-exit", "1"), SLACK_S + 10)
        took = time.monotonic() - start
    finally:
        lab.stop()
    assert code == 1, (out, err)
    assert "stale motion capture" in err and "was sent a zero twist on its cmd_vel" in err, err
    assert took < 3.0 + 1.0 + SLACK_S
    assert_zero_last(lab.cmd, STARTS)


def test_twist_stamped_commands_carry_the_robots_name_and_wall_time(tmp_path):
    domain = new_domain()
    peer = Peer(domain)
    lab = Lab(peer, STARTS)
    stamped = CmdVel(peer, list(STARTS), kind=TwistStamped, template="/{robot}/cmd_vel_stamped")
    lab.start()
    try:
        before = time.time()
        log = tmp_path / "stamped.mcap"
        code, out, err = finished(
            drive(domain, "--duration", "3", "--ros2-cmd", "twist_stamped:/{robot}/cmd_vel_stamped", "--mcap", str(log)), SLACK_S
        )
        after = time.time()
    finally:
        lab.stop()
    assert code == 0, f"exit {code}\n{out}\n{err}"
    stamped.poll()
    for r in STARTS:
        msgs = stamped.got[r]
        assert len(msgs) > 50
        assert {m.header.frame_id for m in msgs} == {r}
        stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in msgs]
        assert before - 1 <= stamps[0] <= stamps[-1] <= after + 1
        assert stamps == sorted(stamps)
        last = msgs[-1].twist
        assert (last.linear.x, last.linear.y, last.angular.z) == (0.0, 0.0, 0.0)
    replay = subprocess.run([str(lf_binary()), "replay", str(log)], capture_output=True, text=True, timeout=60)
    assert replay.returncode == 0 and "max_twist_diff=0e0" in replay.stdout, replay


def test_bad_ros2_flags_are_refused_before_anything_starts():
    for args, says in [
        (["--ros2-poses", "odom:/odom"], "not a pose source"),
        (["--ros2-cmd", "twist:/cmd_vel"], "put {robot} in it"),
        (["--ros2-domain", "240"], "0 to 232"),
        (["--vicon", "51001"], "cannot be used with"),
    ]:
        p = subprocess.run([str(lf_binary()), "drive", str(PAIR), "--ros2", *args], capture_output=True, text=True, timeout=30)
        assert p.returncode == 2, (args, p.stderr)
        assert says in p.stderr, (args, p.stderr)


def test_the_safety_filter_keeps_the_crossing_robots_apart_over_dds(tmp_path):
    # [safety] on ROS 2: lf drive --ros2 against lf plant --ros2 on the crossing that, unfiltered,
    # brings the two followers within 6 cm (crates/lf-cli/tests/drive.rs holds the Vicon path
    # to the same bound). The plant's true poses, a row per robot and mocap frame, must stay the
    # separation apart, less the 2 mm the Vicon path allows and 1 mm for DDS's added pose delay
    # (near the barrier the filter's rate, 4/s, leaves a closing speed of 4 h: millimetres a
    # second, a few microns over a millisecond's delay).
    import csv as csv_module

    cross = ROOT / "crates" / "lf-cli" / "tests" / "data" / "drive_cross.toml"
    domain = new_domain()
    table = tmp_path / "plant.csv"
    plant = lab(domain, cross, "--no-noise", "--csv", str(table))
    try:
        code, out, err = finished(drive(domain, *LAB_STALE, scenario=cross), 8 + SLACK_S)
        assert code == 0, f"exit {code}\n{out}\n{err}"
    finally:
        plant.send_signal(signal.SIGINT)
        plant.communicate(timeout=10)
    assert any(line.startswith("safety: active in ") for line in out.splitlines()), out
    at: dict[str, dict[str, tuple[float, float]]] = {}
    with open(table) as f:
        for row in csv_module.DictReader(f):
            if row["robot"] in ("left", "right"):
                at.setdefault(row["t"], {})[row["robot"]] = (float(row["x"]), float(row["y"]))
    gaps = [math.dist(p["left"], p["right"]) for p in at.values() if len(p) == 2]
    assert len(gaps) > 200, len(gaps)
    assert min(gaps) >= 0.3 - 0.003, min(gaps)
    assert min(gaps) < 0.34, f"they never met: {min(gaps)}"


def test_an_lf_without_dds_runs_lf_ros2_beside_it_for_ros2_and_says_how_to_build_one_if_none(tmp_path):
    # The README's first command builds lf without DDS (conftest builds it so too); --ros2
    # runs the lf-ros2 beside it in its place, with the same arguments and exit code.
    built = lf_binary()
    assert built.with_name("lf-ros2").is_file()
    alone = tmp_path / "alone"
    alone.mkdir()
    (alone / "lf").write_bytes(built.read_bytes())
    (alone / "lf").chmod(0o755)
    env = {**ros_env(new_domain()), "PATH": "/usr/bin:/bin"}
    p = subprocess.run([str(alone / "lf"), "plant", str(PAIR), "--ros2", "--duration", "0.3"], capture_output=True, text=True, env=env, timeout=60)
    assert p.returncode == 1, p.stderr
    assert p.stderr.startswith("lf: --ros2: this lf is built without DDS"), p.stderr
    assert "cargo build --release -p lf-cli --features ros2" in p.stderr
    assert p.stdout == "", "nothing runs before the hand-over fails"
    (alone / "lf-ros2").write_bytes(built.with_name("lf-ros2").read_bytes())
    (alone / "lf-ros2").chmod(0o755)
    p = subprocess.run([str(alone / "lf"), "plant", str(PAIR), "--ros2", "--duration", "0.3"], capture_output=True, text=True, env=env, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.startswith("ros2 domain="), p.stdout
    # Bad input is still refused with exit 2, by lf-ros2 after the hand-over.
    p = subprocess.run([str(alone / "lf"), "drive", str(PAIR), "--ros2", "--ros2-domain", "240"], capture_output=True, text=True, env=env, timeout=60)
    assert p.returncode == 2 and "0 to 232" in p.stderr, p.stderr


def test_diagnostics_every_second_and_the_followers_desired_pose_are_on_the_graph():
    domain = new_domain()
    peer = Peer(domain)
    lab = Lab(peer, STARTS)
    diagnostics = peer.reader("/diagnostics", DiagnosticArray)
    desired = peer.reader("/follower/desired_pose", PoseStamped)
    lab.start()
    try:
        code, out, err = finished(drive(domain, "--duration", "8"), 8 + SLACK_S)
        time.sleep(0.3)
    finally:
        lab.stop()
    assert code == 0, f"exit {code}\n{out}\n{err}"
    reports = [s for m in valid(diagnostics.take(N=100)) for s in m.status]
    assert {s.name for s in reports} == {"lf_drive: loop"}
    # One a second over 8 s, then the ending's.
    assert 6 <= len(reports) <= 10, len(reports)
    assert reports[-1].message == "ended: done" and reports[-1].level == 0
    running = reports[1:-1]
    assert all(r.level in (0, 1) for r in running), [(r.level, r.message) for r in running]
    values = [{kv.key: kv.value for kv in r.values} for r in running]
    # A second of 20 ms ticks is 50 of them (give or take the second's edges).
    assert all(45 <= int(v["ticks_this_second"]) <= 55 for v in values), values
    assert all(v["stale_robots"] == "" and v["stale_stops"] == "0" for v in values), values
    # Converged, the desired pose is where the follower is (the leader's measured pose, d* and
    # the reference's angles put it there): within the tolerances of the formation.
    want = valid(desired.take(N=1000))
    assert len(want) > 300
    x, y, theta = lab.truth["follower"]
    last = want[-1].pose
    assert want[-1].header.frame_id == "world"
    assert math.hypot(last.position.x - x, last.position.y - y) <= TOLERANCES["e_d"] + 0.005
    heading = 2 * math.atan2(last.orientation.z, last.orientation.w)
    assert abs(math.remainder(heading - theta, math.tau)) <= TOLERANCES["e_theta"]


# A chain of three, each edge the pair's (rigid body at 0.35 m, k = 1/s), for one process a robot.
CHAIN = ROOT / "crates" / "lf-cli" / "tests" / "data" / "drive_chain3.toml"
CHAIN_STARTS = {**STARTS, "tail": (0.10, -0.45, -0.9)}


def edge_errors(out: str) -> dict[str, dict[str, float]]:
    """The summary's table of final errors: each follower's e_d, e_alpha, e_theta."""
    rows = {}
    for row in out.splitlines():
        parts = row.split()
        if len(parts) >= 5 and parts[0] in CHAIN_STARTS and parts[1] in CHAIN_STARTS:
            rows[parts[0]] = dict(zip(["e_d", "e_alpha", "e_theta"], map(float, parts[2:5])))
    return rows


def test_one_process_a_robot_holds_the_chain_as_one_process_does(tmp_path):
    domain = new_domain()
    peer = Peer(domain)
    lab = Lab(peer, CHAIN_STARTS)
    lab.start()
    try:
        # The followers' processes first: they wait for the leader's process to say when t = 0 is.
        log = tmp_path / "tail.mcap"
        procs = {"tail": drive(domain, "--only", "tail", "--mcap", str(log), *LAB_STALE, scenario=CHAIN)}
        procs["follower"] = drive(domain, "--only", "follower", *LAB_STALE, scenario=CHAIN)
        time.sleep(1.0)
        procs["leader"] = drive(domain, "--only", "leader", *LAB_STALE, scenario=CHAIN)
        results = {r: finished(p, 12 + SLACK_S) for r, p in procs.items()}
        time.sleep(0.2)
    finally:
        lab.stop()
    for r, (code, out, err) in results.items():
        assert code == 0, (r, out, err)
        assert f"cmd          {r} on /{r}/cmd_vel" in out, out
    # Each follower's process feeds forward its parent's twist as the parent's process sent it.
    assert "ros2 feed-forward /follower/cmd_vel" in results["tail"][1]
    assert "ros2 feed-forward /leader/cmd_vel" in results["follower"][1]
    assert "feed-forward" not in results["leader"][1]
    # One start for all three.
    starts = {re.search(r"ros2 start +(\S+)", out).group(1) for _, out, _ in results.values()}
    assert len(starts) == 1, starts
    # Every robot was driven by its own process alone: a twist a tick (601 over 12 s at 20 ms,
    # fewer if a process joined late), then the zero of its end.
    for r in CHAIN_STARTS:
        assert 500 <= len(lab.cmd.twists(r)) <= 602, (r, len(lab.cmd.twists(r)))
    assert_zero_last(lab.cmd, CHAIN_STARTS)
    # Each edge within the tolerances of one simulated process (the heard twist is up to a tick
    # older than the one a single process computes: 20 ms more lag than the pair's 25 ms, which
    # the pair's tolerances, 2× to 3× the lag's effect, still hold).
    run = subprocess.run([str(lf_binary()), "run", str(CHAIN), "--no-noise", "--no-mcap"], capture_output=True, text=True, check=True)
    want = edge_errors(run.stdout)
    assert set(want) == {"follower", "tail"}, run.stdout
    for r, (_, out, _) in results.items():
        got = edge_errors(out)
        for edge, errors in want.items():
            for key, tol in TOLERANCES.items():
                assert abs(got[edge][key] - errors[key]) <= tol, (r, edge, key, got[edge], errors)
    # One process's log cannot be recomputed alone (its parents' twists were heard, not logged).
    replay = subprocess.run([str(lf_binary()), "replay", str(log)], capture_output=True, text=True, timeout=60)
    assert replay.returncode == 2 and "lf drive --only" in replay.stderr, replay


def test_a_follower_process_without_the_leaders_commands_nothing_and_says_why():
    domain = new_domain()
    peer = Peer(domain)
    lab = Lab(peer, STARTS)
    lab.start()
    try:
        start = time.monotonic()
        code, out, err = finished(drive(domain, "--only", "follower", "--start-timeout", "1"), SLACK_S)
        took = time.monotonic() - start
        time.sleep(0.2)
    finally:
        lab.stop()
    assert code == 1, (out, err)
    assert "no run start on /lf/start" in err and "--only leader" in err and "nothing was commanded" in err, err
    assert took < 1 + SLACK_S
    assert lab.cmd.twists("follower") == [] and lab.cmd.twists("leader") == []


def test_only_is_refused_for_a_robot_not_in_the_scenario_or_with_the_safety_filter():
    safety = ROOT / "crates" / "lf-cli" / "tests" / "data" / "drive_cross.toml"
    for args, scenario, says in [
        (["--only", "nobody"], PAIR, "'nobody' is not a robot of drive_pair (leader, follower)"),
        (["--only", "leader", "--start-timeout", "0"], PAIR, "start-timeout"),
        (["--only", "leader"], safety, "[safety]"),
    ]:
        p = subprocess.run([str(lf_binary()), "drive", str(scenario), "--ros2", *args], capture_output=True, text=True, timeout=30)
        assert p.returncode == 2, (args, p.stderr)
        assert says in p.stderr, (args, p.stderr)
    p = subprocess.run([str(lf_binary()), "drive", str(PAIR), "--only", "leader"], capture_output=True, text=True, timeout=30)
    assert p.returncode == 2 and "--ros2" in p.stderr, p.stderr


def test_a_follower_whose_parent_is_silent_feeds_forward_the_twist_of_its_poses_and_says_so_once():
    domain = new_domain()
    peer = Peer(domain)
    lab = Lab(peer, STARTS)
    # The run's start as the leader's process would publish it; no leader process runs, so
    # nothing commands the leader, which stays where it is.
    start = peer.writer("/lf/start", Time, LATCHED)
    lab.start()
    try:
        ns = time.time_ns() + 1_000_000_000
        start.write(Time(ns // 1_000_000_000, ns % 1_000_000_000))
        code, out, err = finished(drive(domain, "--only", "follower", "--duration", "6", *LAB_STALE), 6 + SLACK_S)
        time.sleep(0.2)
    finally:
        lab.stop()
    assert code == 0, f"exit {code}\n{out}\n{err}"
    assert err.count("nothing heard on /leader/cmd_vel") == 1, err
    assert lab.cmd.twists("leader") == []
    assert_zero_last(lab.cmd, ["follower"])
    # Fed forward the leader's law's twist (the circle), the follower would chase a leader
    # that is not moving; fed forward the twist of the leader's poses (zero), it holds its
    # place: e_d 0.058 m at the start, e^-6 of that after 6 s at k_d = 1.
    assert abs(summary_value(out, "final error", "e_d")) <= 0.005, out
