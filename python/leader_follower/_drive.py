"""Real robots from Python: ``drive`` runs a formation in real time from any motion capture
system libmotioncapture supports (Vicon DataStream, OptiTrack, Qualisys, VRPN, …) to each
robot's servo link, through the same loop as ``lf drive`` (docs/real-robots.md)."""

from __future__ import annotations

import math
import os
import threading
from typing import Any

from . import _native
from ._checks import path_of
from ._native import Scenario


def _planar(body: Any) -> tuple[float, float, float]:
    """A libmotioncapture rigid body's planar pose: x, y (m) and the yaw of its quaternion."""
    p, q = body.position, body.rotation
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    return float(p[0]), float(p[1]), yaw


def drive(
    scenario: str | os.PathLike[str] | Scenario,
    *,
    mocap: Any,
    bus: dict[str, str],
    period: float | None = None,
    duration: float | None = None,
    stale: float | None = None,
    stale_exit: float = 2.0,
    resume: bool = False,
    mcap: str | os.PathLike[str] | None = None,
    baud: int = 1_000_000,
) -> dict[str, Any]:
    """Runs ``scenario`` on real robots: ``mocap`` is a libmotioncapture object
    (``motioncapture.connect(...)``) whose rigid bodies are named as the robots (or as the
    scenario's ``[mocap] names``), ``bus`` maps each robot to its serial port. Each frame it
    delivers, in a thread of its own, goes to the loop of ``lf drive``: the same ticks, the
    same stops (stale poses, Ctrl-C, a failed link, the law's too-close stop), zero speed and
    torque off at the end. Returns a dict: ``ending`` (``"done"``, ``"stopped"``,
    ``"stale"``, ``"no_frame"``, ``"link_failed"``, ``"refused"``), ``message``,
    ``exit_code`` (as ``lf drive``'s), ``summary``, ``timing``, ``counts``. ``mcap`` writes
    the log ``lf replay`` reads."""
    session = _native.DriveSession(
        scenario,
        bus=dict(bus),
        period=period,
        duration=duration,
        stale=stale,
        stale_exit=stale_exit,
        resume=resume,
        mcap=None if mcap is None else path_of(mcap, "mcap"),
        baud=baud,
    )
    index = {name: i for i, name in enumerate(session.mocap_names)}
    done = threading.Event()

    def feed() -> None:
        frame = 0
        while not done.is_set():
            mocap.waitForNextFrame()
            frame += 1
            poses = [(index[name], *_planar(body)) for name, body in mocap.rigidBodies.items() if name in index]
            session.offer(frame, poses)

    thread = threading.Thread(target=feed, name="lf-mocap", daemon=True)
    thread.start()
    try:
        result: dict[str, Any] = session.run()
    finally:
        done.set()
        thread.join(timeout=1.0)
    if result["ending"] == "stopped":
        raise KeyboardInterrupt(result["message"])
    return result
