"""`lf run --ros2-bag DIR`: a rosbag2 bag with MCAP storage, read back by two independent
readers (rosbags, and Foxglove's mcap-ros2-support decoder), its values those of the run's CSV and
of the same run from Python."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

import leader_follower as lf

from conftest import lf_binary

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def record(tmp_path: Path, *args: str) -> tuple[Path, Path]:
    """`lf run ARGS --csv … --ros2-bag …`: the bag's directory and the CSV."""
    bag, csv = tmp_path / "bag", tmp_path / "run.csv"
    subprocess.run(
        [str(lf_binary()), "run", *args, "--csv", str(csv), "--no-mcap", "--ros2-bag", str(bag)],
        check=True,
        capture_output=True,
    )
    return bag, csv


def by_topic(bag: Path) -> dict[str, list[tuple[int, object]]]:
    """Every message of the bag through rosbags, by topic, with its log time."""
    out: dict[str, list[tuple[int, object]]] = {}
    with Reader(bag) as reader:
        for connection, t, raw in reader.messages():
            out.setdefault(connection.topic, []).append((t, TYPESTORE.deserialize_cdr(raw, connection.msgtype)))
    return out


def wrapped(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def test_a_pairs_bag_holds_the_csvs_values(tmp_path):
    bag, csv = record(tmp_path, "experiment1", "--seed", "3", "--duration", "6")
    rows = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    columns = csv.read_text().splitlines()[0].split(",")
    col = {name: rows[:, i] for i, name in enumerate(columns)}
    run = lf.simulate("experiment1", seed=3, duration=6.0)
    topics = by_topic(bag)
    n = len(rows)
    assert set(topics) == {"/tf", "/leader/pose", "/leader/cmd_vel", "/follower/pose", "/follower/cmd_vel"}
    assert all(len(v) == n for v in topics.values())
    period_ns = round(run.t[1] * 1e9)
    for k, (t, tf) in enumerate(topics["/tf"]):
        assert t == k * period_ns
        assert [tr.child_frame_id for tr in tf.transforms] == ["leader", "follower"]
        for tr, robot in zip(tf.transforms, ("l", "f")):
            assert tr.header.frame_id == "world"
            assert (tr.header.stamp.sec * 10**9 + tr.header.stamp.nanosec) == t
            p, q = tr.transform.translation, tr.transform.rotation
            assert (p.x, p.y, p.z) == (col[f"x_{robot}"][k], col[f"y_{robot}"][k], 0.0)
            yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
            assert abs(wrapped(yaw - col[f"theta_{robot}"][k])) < 1e-12
    for robot, short in (("leader", "l"), ("follower", "f")):
        for k, (_, m) in enumerate(topics[f"/{robot}/cmd_vel"]):
            # The command held over the sample, in the robot's body frame (REP 103).
            assert m.header.frame_id == robot
            assert (m.twist.linear.x, m.twist.linear.y, m.twist.angular.z) == (
                col[f"vx_{short}"][k],
                col[f"vy_{short}"][k],
                col[f"w_{short}"][k],
            )
        measured = getattr(run, f"measured_{robot}")
        for k, (_, m) in enumerate(topics[f"/{robot}/pose"]):
            assert m.header.frame_id == "world"
            assert (m.pose.position.x, m.pose.position.y) == (measured[k, 0], measured[k, 1])
            q = m.pose.orientation
            assert abs(wrapped(2 * math.atan2(q.z, q.w) - measured[k, 2])) < 1e-12


def test_mcap_ros2_support_reads_the_same_bag(tmp_path):
    bag, csv = record(tmp_path, "wedge5", "--seed", "1", "--duration", "3")
    rows = csv.read_text().splitlines()[1:]
    names = lf.Scenario.load("wedge5").names
    with open(bag / "bag_0.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        decoded = list(reader.iter_decoded_messages())
    tf = [m for _, c, _, m in decoded if c.topic == "/tf"]
    assert len(tf) * len(names) == len(rows)
    assert {c.topic for _, c, _, _ in decoded} == {"/tf", *(f"/{r}/{t}" for r in names for t in ("pose", "cmd_vel"))}
    assert all(s.encoding == "ros2msg" and c.message_encoding == "cdr" for s, c, _, _ in decoded)
    # The long CSV's true pose and command of every robot at every sample.
    commands = {(c.topic, m.log_time): u for _, c, m, u in decoded if c.topic.endswith("/cmd_vel")}
    for i, row in enumerate(rows):
        k, r = divmod(i, len(names))
        fields = row.split(",")
        t, robot, x, y = float(fields[0]), fields[1], float(fields[3]), float(fields[4])
        tr = tf[k].transforms[r]
        assert tr.child_frame_id == robot == names[r]
        assert (tr.transform.translation.x, tr.transform.translation.y) == (x, y)
        u = commands[(f"/{robot}/cmd_vel", round(t * 1e9))].twist
        assert (u.linear.x, u.linear.y, u.angular.z) == (float(fields[11]), float(fields[12]), float(fields[13]))


def test_the_metadata_is_what_ros2_bag_info_reads(tmp_path):
    bag, _ = record(tmp_path, "experiment1", "--no-noise", "--duration", "1")
    with Reader(bag) as reader:
        assert reader.message_count == sum(c.msgcount for c in reader.connections) == 9 * 5
        assert {c.msgtype for c in reader.connections} == {
            "tf2_msgs/msg/TFMessage",
            "geometry_msgs/msg/PoseStamped",
            "geometry_msgs/msg/TwistStamped",
        }
        assert reader.duration == 8 * round(0.117e9) + 1
        assert reader.start_time == 0
    text = (bag / "metadata.yaml").read_text()
    assert "storage_identifier: mcap" in text and "serialization_format: cdr" in text


@pytest.mark.parametrize("bad", ["exists", "bad\\name"])
def test_a_bag_directory_that_cannot_be_one_is_refused_before_the_run(tmp_path, bad):
    target = tmp_path / bad
    if bad == "exists":
        target.mkdir()
    out = subprocess.run(
        [str(lf_binary()), "run", "experiment1", "--no-mcap", "--ros2-bag", str(target)],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2, out.stderr
    assert out.stderr.startswith("lf: --ros2-bag: ") and len(out.stderr.splitlines()) == 1
    assert "samples" not in out.stdout


def test_python_writes_the_same_bag(tmp_path):
    cli, _ = record(tmp_path, "experiment1", "--seed", "5", "--duration", "3")
    py = tmp_path / "py"
    lf.simulate("experiment1", seed=5, duration=3.0, ros2_bag=py)
    assert by_topic(py).keys() == by_topic(cli).keys()
    for topic, messages in by_topic(py).items():
        assert [(t, repr(m)) for t, m in messages] == [(t, repr(m)) for t, m in by_topic(cli)[topic]], topic
    with pytest.raises(ValueError, match="ros2_bag: .*already exists"):
        lf.simulate("experiment1", duration=1.0, ros2_bag=py)


def test_each_schema_is_the_msg_text_rosbags_generates(tmp_path):
    bag, _ = record(tmp_path, "experiment1", "--no-noise", "--duration", "1")
    with open(bag / "bag_0.mcap", "rb") as f:
        schemas = make_reader(f).get_summary().schemas.values()
    assert {s.name for s in schemas} == {"tf2_msgs/msg/TFMessage", "geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/TwistStamped"}
    for schema in schemas:
        text, _ = TYPESTORE.generate_msgdef(schema.name, ros_version=2)
        assert schema.encoding == "ros2msg"
        assert schema.data.decode().strip() == text.strip(), schema.name
