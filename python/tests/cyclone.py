"""A peer on the ROS 2 graph for the tests, on Eclipse Cyclone DDS (the DDS that ROS 2 ships as
rmw_cyclonedds) through its Python binding: the ROS 2 messages written from their `.msg`
definitions with the DDS names ROS 2 gives them (`pkg::msg::dds_::Type_` on `rt/<topic>`), its
writers and readers pinned to plain CDR (XCDR1), discovery on the loopback interface only.

`CmdVel` records what a robot's `cmd_vel` received; `Lab` is a lab of omnidirectional bases
taking their `cmd_vel` and a motion capture publishing their poses, written here from eq. (1)
of the paper, independently of the Rust code.
"""

# No `from __future__ import annotations`: cyclonedds reads the field types at class creation.

import itertools
import math
import os
import threading
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int32, sequence, uint8, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@dataclass
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header
    pose: Pose


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3
    angular: Vector3


@dataclass
class TwistStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TwistStamped_"):
    header: Header
    twist: Twist


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3
    rotation: Quaternion


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header
    child_frame_id: str
    transform: Transform


@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: sequence[TransformStamped]


@dataclass
class NamedPose(IdlStruct, typename="motion_capture_tracking_interfaces::msg::dds_::NamedPose_"):
    name: str
    pose: Pose


@dataclass
class NamedPoseArray(IdlStruct, typename="motion_capture_tracking_interfaces::msg::dds_::NamedPoseArray_"):
    header: Header
    poses: sequence[NamedPose]


@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str
    value: str


@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: uint8
    name: str
    message: str
    hardware_id: str
    values: sequence[KeyValue]


@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header
    status: sequence[DiagnosticStatus]


# Discovery by unicast to this host's participants only, on the loopback interface.
CONFIG = (
    "<CycloneDDS><Domain id='any'><General><Interfaces><NetworkInterface name='lo'/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General><Discovery><Peers><Peer address='127.0.0.1'/>"
    "</Peers><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>40</MaxAutoParticipantIndex>"
    "</Discovery></Domain></CycloneDDS>"
)

XCDR1 = Policy.DataRepresentation(use_cdrv0_representation=True)
# What lf reads poses with and what vrpn_mocap publishes them with: best effort.
SENSOR = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(5), XCDR1)
# Every cmd_vel message kept, so that the tests see each one the drive sent.
RELIABLE = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepAll, XCDR1)
LATCHED = Qos(
    Policy.Reliability.Reliable(duration(seconds=1)),
    Policy.Durability.TransientLocal,
    Policy.History.KeepLast(1),
    XCDR1,
)

# A domain of its own for each test: apart from other runs on this machine by the process ID.
_domains = itertools.count(10 + (os.getpid() % 20) * 10)


def new_domain() -> int:
    return next(_domains)


def ros_env(domain: int) -> dict[str, str]:
    """The environment of an `lf` process on `domain`, localhost only, as ROS 2 says it."""
    return dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


class Peer:
    """A Cyclone DDS participant on a domain."""

    def __init__(self, domain: int):
        self.domain = Domain(domain, CONFIG)
        self.participant = DomainParticipant(domain)
        self._topics: dict[str, Topic] = {}

    def topic(self, name: str, kind: type) -> Topic:
        """The DDS topic of ROS topic `name` (`/a/b` is `rt/a/b`)."""
        if name not in self._topics:
            self._topics[name] = Topic(self.participant, "rt" + name, kind)
        return self._topics[name]

    def writer(self, name: str, kind: type, qos: Qos = SENSOR) -> DataWriter:
        return DataWriter(self.participant, self.topic(name, kind), qos=qos)

    def reader(self, name: str, kind: type, qos: Qos = RELIABLE) -> DataReader:
        return DataReader(self.participant, self.topic(name, kind), qos=qos)


def now_stamp() -> Time:
    ns = time.time_ns()
    return Time(ns // 1_000_000_000, ns % 1_000_000_000)


def pose(x: float, y: float, theta: float) -> Pose:
    """A planar pose; the quaternion of a turn about z."""
    return Pose(Point(x, y, 0.0), Quaternion(0.0, 0.0, math.sin(theta / 2), math.cos(theta / 2)))


def advance(p: tuple[float, float, float], u: tuple[float, float, float], h: float) -> tuple[float, float, float]:
    """Eq. (1) integrated exactly over `h` for the body twist `u = (v_x, v_y, ω)` held: the body
    velocity rotated to the mid-heading, scaled by h·sinc(ωh/2)."""
    x, y, theta = p
    vx, vy, omega = u
    half = omega * h / 2
    k = h * (math.sin(half) / half if abs(half) > 1e-12 else 1.0)
    s, c = math.sin(theta + half), math.cos(theta + half)
    return x + k * (c * vx - s * vy), y + k * (s * vx + c * vy), theta + omega * h


def valid(samples) -> list:
    """The data samples of a take (not the instance-state notices)."""
    return [s for s in samples if getattr(s, "sample_info", None) is None or s.sample_info.valid_data]


class CmdVel:
    """Every message each robot's `cmd_vel` topic received, in order."""

    def __init__(self, peer: Peer, robots: list[str], kind: type = Twist, template: str = "/{robot}/cmd_vel"):
        self.kind = kind
        self.readers = {r: peer.reader(template.format(robot=r), kind) for r in robots}
        self.got: dict[str, list] = {r: [] for r in robots}
        self._lock = threading.Lock()

    def poll(self) -> dict[str, object]:
        """Takes what came; returns each robot's newest twist of this take."""
        newest = {}
        with self._lock:
            for robot, reader in self.readers.items():
                for m in valid(reader.take(N=1000)):
                    self.got[robot].append(m)
                    newest[robot] = m.twist if self.kind is TwistStamped else m
        return newest

    def twists(self, robot: str) -> list[tuple[float, float, float]]:
        self.poll()
        out = []
        for m in self.got[robot]:
            t = m.twist if self.kind is TwistStamped else m
            out.append((t.linear.x, t.linear.y, t.angular.z))
        return out


class Lab(threading.Thread):
    """Bases that hold their newest `cmd_vel` and move by eq. (1), and a motion capture that
    publishes their poses at `rate` Hz as `source` says (`pose`: a PoseStamped topic each at
    /vrpn_mocap/<robot>/pose; `tf`: /tf; `named`: /poses), in frame `frame`. `silent` robots
    stop being published after `silent_after` s; `extra(robot)` may add messages to a frame."""

    def __init__(
        self,
        peer: Peer,
        starts: dict[str, tuple[float, float, float]],
        source: str = "pose",
        rate: float = 100.0,
        frame: str = "world",
        silent: tuple[str, ...] = (),
        silent_after: float = math.inf,
        writer_qos: Qos = SENSOR,
    ):
        super().__init__(daemon=True)
        self.truth = dict(starts)
        self.held = {r: (0.0, 0.0, 0.0) for r in starts}
        self.cmd = CmdVel(peer, list(starts))
        self.source, self.rate, self.frame = source, rate, frame
        self.silent, self.silent_after = silent, silent_after
        self.frames = 0
        self.error: BaseException | None = None
        self._halt = threading.Event()
        if source == "pose":
            self.writers = {r: peer.writer(f"/vrpn_mocap/{r}/pose", PoseStamped, writer_qos) for r in starts}
        elif source == "tf":
            self.writer = peer.writer("/tf", TFMessage, writer_qos)
        elif source == "named":
            self.writer = peer.writer("/poses", NamedPoseArray, writer_qos)
        else:
            raise ValueError(source)

    def publish(self, elapsed: float) -> None:
        header = Header(now_stamp(), self.frame)
        shown = {r: p for r, p in self.truth.items() if not (r in self.silent and elapsed >= self.silent_after)}
        if self.source == "pose":
            for r, p in shown.items():
                self.writers[r].write(PoseStamped(header, pose(*p)))
        elif self.source == "tf":
            transforms = []
            for r, p in shown.items():
                q = pose(*p)
                transforms.append(TransformStamped(header, r, Transform(Vector3(q.position.x, q.position.y, 0.0), q.orientation)))
            # A transform to another child (a base's laser) is not a robot's pose.
            transforms.append(TransformStamped(header, "laser", Transform(Vector3(9.0, 9.0, 0.0), Quaternion(0, 0, 0, 1))))
            self.writer.write(TFMessage(transforms))
        else:
            self.writer.write(NamedPoseArray(header, [NamedPose(r, pose(*p)) for r, p in shown.items()]))
        self.frames += 1

    def run(self) -> None:
        try:
            self._run()
        except BaseException as e:  # kept for stop() to raise: a lab that died must fail its test
            self.error = e
            raise

    def _run(self) -> None:
        period = 1.0 / self.rate
        start = last = time.monotonic()
        k = 0
        while not self._halt.is_set():
            k += 1
            time.sleep(max(0.0, start + k * period - time.monotonic()))
            now = time.monotonic()
            for r, p in self.truth.items():
                self.truth[r] = advance(p, self.held[r], now - last)
            last = now
            for r, t in self.cmd.poll().items():
                self.held[r] = (t.linear.x, t.linear.y, t.angular.z)
            self.publish(now - start)

    def stop(self) -> None:
        self._halt.set()
        self.join(timeout=5)
        if self.error is not None:
            raise RuntimeError("the Cyclone lab's thread failed") from self.error
