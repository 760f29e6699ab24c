"""Reading a run's MCAP log back into a run: ``read_mcap``."""

from __future__ import annotations

import json
import math
import os
import sys
from struct import error as struct_error
from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from ._checks import path_of, shown
from ._native import MCAP_TOPICS, Scenario
from ._run import Run


def _topic(what: str, robot: str = "") -> str:
    """The log's topic of ``what`` (a key of ``MCAP_TOPICS``, the log's own list) for ``robot``."""
    return MCAP_TOPICS[what].replace("{robot}", robot)


_POSES = {
    "leader": _topic("true", "leader"),
    "follower": _topic("true", "follower"),
    "measured_leader": _topic("measured", "leader"),
    "measured_follower": _topic("measured", "follower"),
    "leader_target": _topic("target", "leader"),
    "follower_desired": _topic("desired", "follower"),
}
_TWISTS = {"u_leader": _topic("command", "leader"), "u_follower": _topic("command", "follower")}
_EDGE = _topic("formation", "follower")


def _as_dict(message: Any) -> Any:
    """A decoded protobuf message as the dict its JSON would be, every field present (proto3
    leaves out fields at their default, which the readers below expect)."""
    out: dict[str, Any] = {}
    for field in message.DESCRIPTOR.fields:
        value = getattr(message, field.name)
        repeated = field.is_repeated if hasattr(field, "is_repeated") else field.label == field.LABEL_REPEATED
        if field.message_type is not None:
            out[field.name] = [_as_dict(v) for v in value] if repeated else _as_dict(value)
        else:
            out[field.name] = list(value) if repeated else value
    return out


class _View:
    """A decoded protobuf message read like the dict its JSON would be (``m["field"]``),
    converted only where read: a 1,000-robot ``/tf`` is 2,000 transforms a sample."""

    __slots__ = ("_m",)

    def __init__(self, message: Any) -> None:
        self._m = message

    def __getitem__(self, key: str) -> Any:
        value = getattr(self._m, key)
        if hasattr(value, "DESCRIPTOR"):
            return _View(value)
        if hasattr(value, "add"):  # a repeated message field
            return [_View(v) for v in value]
        if hasattr(value, "append"):  # a repeated scalar field
            return list(value)
        return value


class _Decoders:
    """Message decoders by channel: protobuf (what ``lf run`` writes, through the Foxglove
    SDK) with the schema the log embeds, or JSON (logs written before it)."""

    def __init__(self) -> None:
        from mcap_protobuf.decoder import DecoderFactory

        self._factory = DecoderFactory()
        self._by_channel: dict[int, Any] = {}

    def decode(self, channel: Any, schema: Any, data: bytes) -> Any:
        decode = self._by_channel.get(channel.id)
        if decode is None:
            if channel.message_encoding == "json":
                decode = json.loads
            else:
                proto = self._factory.decoder_for(channel.message_encoding, schema)
                if proto is None:
                    raise ValueError(f"{channel.topic}: cannot decode {channel.message_encoding!r} messages")
                decode = lambda data, proto=proto: _View(proto(data))  # noqa: E731
            self._by_channel[channel.id] = decode
        return decode(data)


def _read_log(path: str) -> tuple[dict[str, dict[str, str]], dict[str, list[Any]]]:
    """Metadata and the decoded messages by topic (no `/scene`). A complete log is read
    through its index; one cut short (a killed `lf run`: no summary section, maybe half a
    chunk) is read record by record up to where it ends, with a warning, and every topic is
    trimmed to the samples that all of them reached."""
    import warnings

    from google.protobuf.message import DecodeError
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap.records import Channel, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader

    meta: dict[str, dict[str, str]] = {}
    topics: dict[str, list[Any]] = {}
    try:
        with open(path, "rb") as f:
            magic = f.read(8)
    except (OSError, ValueError) as e:  # ValueError: a NUL in the path
        raise ValueError(f"{shown(path)}: not a readable MCAP log: {e}") from e
    if not magic:
        raise ValueError(f"{shown(path)}: an empty file, not an MCAP log")
    if magic != b"\x89MCAP0\r\n":
        raise ValueError(f"{shown(path)}: not an MCAP file (it does not start with the MCAP magic)")
    decoders = _Decoders()
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            # File order is time order within a topic (the writer logs sample by sample).
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                if channel.topic != _topic("scene"):
                    topics.setdefault(channel.topic, []).append(decoders.decode(channel, schema, message.data))
        return meta, topics
    except (OSError, McapError, json.JSONDecodeError, DecodeError, ValueError, EOFError, KeyError, struct_error):
        # No usable index (the file opened: its magic was read above): read it record by record.
        pass
    meta, topics, channels, schemas = {}, {}, {}, {}
    ended = "the end"
    try:
        with open(path, "rb") as f:
            for record in StreamReader(f).records:
                if isinstance(record, Metadata):
                    meta[record.name] = dict(record.metadata)
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    channel = channels.get(record.channel_id)
                    if channel is not None and channel.topic != _topic("scene"):
                        data = decoders.decode(channel, schemas.get(channel.schema_id), record.data)
                        topics.setdefault(channel.topic, []).append(data)
    except OSError as e:
        raise ValueError(f"{shown(path)}: not a readable MCAP log: {e}") from e
    except Exception as e:  # the cut: a record or a chunk that ends early
        ended = f"a cut record ({type(e).__name__})"
    if "scenario" not in meta:
        raise ValueError(f"{shown(path)}: not a readable MCAP log (no scenario metadata before {ended})")
    per_sample = [len(v) for k, v in topics.items()]
    n = min(per_sample) if per_sample else 0
    topics = {k: v[:n] for k, v in topics.items()}
    warnings.warn(
        f"{shown(path)}: an incomplete log (no summary section; read up to {ended}): {n} whole samples",
        stacklevel=3,
    )
    return meta, topics


def read_mcap(path: str | os.PathLike[str]) -> Run:
    """Reads a run back from an MCAP written by ``lf run`` or ``simulate(..., mcap=...)``
    (protobuf through the Foxglove SDK; the JSON logs of earlier versions too), as a ``Run``:
    for a pair the same arrays as ``simulate`` gives for the same arguments; for a formation of
    more robots see ``_read_formation`` for what a large log leaves out. Raises
    ``ValueError`` for a file that is not such a log, ``TypeError`` for a path that is not one
    (an integer would be taken by ``open`` as a file descriptor, and closed)."""
    path = path_of(path, "path")
    meta, topics = _read_log(path)
    if "scenario" not in meta:
        raise ValueError(f"{shown(path)}: no scenario metadata; was it written by lf run?")
    scenario = meta["scenario"]
    if "summary" in meta:
        summary = json.loads(meta["summary"]["json"])
    else:
        summary = {}
    robots = summary.get("robots") or Scenario.from_toml(scenario["toml"], origin=f"{os.fspath(path)} metadata").names
    if len(robots) > 2:
        summary.setdefault("robots", list(robots))
        return _read_formation(path, scenario, summary, topics)
    n = len(topics.get(_EDGE, []))

    def rows(topic: str, keys: Sequence[str]) -> NDArray[np.float64]:
        msgs = topics.get(topic, [])
        return np.array([[m[k] for k in keys] for m in msgs], dtype=np.float64).reshape(len(msgs), len(keys))

    formation = topics.get(_EDGE, [])
    arrays: dict[str, Any] = {name: rows(topic, ("x", "y", "theta")) for name, topic in _POSES.items()}
    arrays.update({name: rows(topic, ("vx", "vy", "omega")) for name, topic in _TWISTS.items()})
    for name, key, keys in (
        ("eta", "eta", ("d", "alpha", "theta_f")),
        ("eta_ref", "eta_ref", ("d", "alpha", "theta_f")),
        ("errors", "error", ("e_d", "e_alpha", "e_theta")),
        ("errors_true", "error_true", ("e_d", "e_alpha", "e_theta")),
    ):
        arrays[name] = np.array([[m[key][k] for k in keys] for m in formation], dtype=np.float64).reshape(n, 3)
    wl, wf = topics.get(_topic("wheels", "leader"), []), topics.get(_topic("wheels", "follower"), [])
    arrays["wheels_leader"] = np.array([m["speeds"] for m in wl], dtype=np.float64).reshape(n, 4)
    arrays["wheels_follower"] = np.array([m["speeds"] for m in wf], dtype=np.float64).reshape(n, 4)
    arrays["saturated"] = np.array(
        [[a["saturated"], b["saturated"]] for a, b in zip(wl, wf)], dtype=np.bool_
    ).reshape(n, 2)
    period = float(scenario["period_secs"])
    footprint = tuple(float(x) for x in json.loads(scenario["footprint"]))
    name = Scenario.from_toml(scenario["toml"], origin=f"{os.fspath(path)} metadata").name
    pair = lambda a, b: np.stack([arrays.pop(a), arrays.pop(b)], axis=1)  # noqa: E731
    return Run(
        names=("leader", "follower"),
        follows=("", "leader"),
        poses=pair("leader", "follower"),
        measured=pair("measured_leader", "measured_follower"),
        twists=pair("u_leader", "u_follower"),
        wheels=pair("wheels_leader", "wheels_follower"),
        desired=arrays.pop("follower_desired")[:, None, :],
        name=name,
        seed=int(scenario["seed"]),
        scenario_toml=scenario["toml"],
        footprint=(footprint[0], footprint[1]),
        # t_k = k T, as the simulator computes it (the log time is the same in whole ns).
        t=np.arange(n, dtype=np.float64) * period,
        summary=summary,
        stop=summary.get("stop"),
        **arrays,
    )


def _read_formation(
    path: str | os.PathLike[str], scenario: dict[str, str], summary: dict[str, Any], topics: dict[str, list[Any]]
) -> Run:
    """A formation log as a ``Run``. Every robot's true pose comes from its own
    ``/NAME/true`` channel where the log has one (the first 100 robots) and from ``/tf``
    otherwise (the heading then unwrapped from the quaternion, so continuous but only known up
    to whole turns); every follower's error, command, wheels and saturation from
    ``/formation/edges``. What only the per-robot channels carry (measured poses, ``eta``,
    ``eta_ref``) is NaN for robots past the first 100."""
    names = list(summary["robots"])
    n_robots, edges = len(names), topics.get(_topic("edges"), [])
    n = len(edges)
    nan = lambda *shape: np.full(shape, np.nan)  # noqa: E731
    poses, measured = nan(n, n_robots, 3), nan(n, n_robots, 3)
    twists, wheels = nan(n, n_robots, 3), nan(n, n_robots, 4)
    saturated = np.zeros((n, n_robots), dtype=np.bool_)
    eta, eta_ref, errors, errors_true, desired = (nan(n, n_robots - 1, 3) for _ in range(5))
    index = {name: i for i, name in enumerate(names)}
    for k, msg in enumerate(topics.get(_topic("tf"), [])[:n]):
        for tr in msg["transforms"]:
            i = index.get(tr["child_frame_id"])
            q, p = tr["rotation"], tr["translation"]
            yaw = 2.0 * math.atan2(q["z"], q["w"])
            if i is not None:
                poses[k, i] = (p["x"], p["y"], yaw)
            elif tr["child_frame_id"].endswith("_desired") and (j := index.get(tr["child_frame_id"][:-8])):
                desired[k, j - 1] = (p["x"], p["y"], yaw)
    poses[:, :, 2] = np.unwrap(poses[:, :, 2], axis=0)
    follows = [""] * n_robots
    for k, msg in enumerate(edges):
        for j, e in enumerate(msg["edges"]):
            i = j + 1
            follows[i] = e["follows"]
            errors[k, j] = (e["error"]["e_d"], e["error"]["e_alpha"], e["error"]["e_theta"])
            errors_true[k, j] = (e["error_true"]["e_d"], e["error_true"]["e_alpha"], e["error_true"]["e_theta"])
            twists[k, i] = (e["command"]["vx"], e["command"]["vy"], e["command"]["omega"])
            wheels[k, i], saturated[k, i] = e["wheels"], e["saturated"]

    def put(array: NDArray[Any], i: int, topic: str, read: Any) -> None:
        msgs = topics.get(topic, [])[:n]
        if msgs:
            array[: len(msgs), i] = [read(m) for m in msgs]

    pose = lambda m: (m["x"], m["y"], m["theta"])  # noqa: E731
    rel = lambda key: lambda m: (m[key]["d"], m[key]["alpha"], m[key]["theta_f"])  # noqa: E731
    for i, name in enumerate(names):
        put(poses, i, _topic("true", name), pose)
        put(measured, i, _topic("measured", name), pose)
        if i:
            put(eta, i - 1, _topic("formation", name), rel("eta"))
            put(eta_ref, i - 1, _topic("formation", name), rel("eta_ref"))
            put(desired, i - 1, _topic("desired", name), pose)
    leader = names[0]
    put(twists, 0, _topic("command", leader), lambda m: (m["vx"], m["vy"], m["omega"]))
    put(wheels, 0, _topic("wheels", leader), lambda m: m["speeds"])
    put(saturated, 0, _topic("wheels", leader), lambda m: m["saturated"])
    target = np.array([pose(m) for m in topics.get(_topic("target", leader), [])[:n]], dtype=np.float64).reshape(-1, 3)
    footprint = tuple(float(x) for x in json.loads(scenario["footprint"]))
    return Run(
        name=Scenario.from_toml(scenario["toml"], origin=f"{os.fspath(path)} metadata").name,
        seed=int(scenario["seed"]),
        scenario_toml=scenario["toml"],
        footprint=(footprint[0], footprint[1]),
        t=np.arange(n, dtype=np.float64) * float(scenario["period_secs"]),
        names=tuple(names),
        follows=tuple(follows),
        poses=poses,
        measured=measured,
        twists=twists,
        wheels=wheels,
        saturated=saturated,
        eta=eta,
        eta_ref=eta_ref,
        errors=errors,
        errors_true=errors_true,
        desired=desired,
        leader_target=target,
        summary=summary,
        stop=summary.get("stop"),
    )
