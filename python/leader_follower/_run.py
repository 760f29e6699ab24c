"""Runs and batches: typed wrappers over the native simulator, and MCAP reading."""

from __future__ import annotations

import json
import math
import os
import sys
from struct import error as struct_error
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Sequence

import numpy as np
from numpy.typing import NDArray

from . import _native
from ._native import Scenario

#: The (N, 3) arrays of a run, in the order of the paper's vectors.
ARRAYS3 = (
    "leader",
    "follower",
    "measured_leader",
    "measured_follower",
    "leader_target",
    "follower_desired",
    "eta",
    "eta_ref",
    "errors",
    "u_leader",
    "u_follower",
)


@dataclass(frozen=True)
class Run:
    """One simulated (or recorded) run: numpy arrays, one row per sample ``t_k = k T``.

    Poses are ``[x, y, theta]`` (m, m, rad) in the world frame: ``leader``/``follower`` the
    true ones, ``measured_*`` what the motion capture reported, ``leader_target`` the leader's
    reference, ``follower_desired`` where the formation wants the follower. ``eta``,
    ``eta_ref``, ``errors`` are ``[d, alpha, theta_F]``, their reference and ``e = eta - eta*``.
    ``u_*`` are the body twists ``[vx, vy, omega]`` held over ``[t_k, t_{k+1})``;
    ``wheels_*`` (N, 4) the wheel speeds in rad/s; ``saturated`` (N, 2) whether the wheel limit
    scaled the leader's / follower's twist. ``summary`` holds the CLI's metrics.
    """

    name: str
    seed: int
    scenario_toml: str
    footprint: tuple[float, float]
    t: NDArray[np.float64]
    leader: NDArray[np.float64]
    follower: NDArray[np.float64]
    measured_leader: NDArray[np.float64]
    measured_follower: NDArray[np.float64]
    leader_target: NDArray[np.float64]
    follower_desired: NDArray[np.float64]
    eta: NDArray[np.float64]
    eta_ref: NDArray[np.float64]
    errors: NDArray[np.float64]
    u_leader: NDArray[np.float64]
    u_follower: NDArray[np.float64]
    wheels_leader: NDArray[np.float64]
    wheels_follower: NDArray[np.float64]
    saturated: NDArray[np.bool_]
    summary: dict[str, Any] = field(default_factory=dict)
    stop: str | None = None
    #: The true formation error (N, 3): ``eta`` of the true poses minus ``eta*`` from the true
    #: leader heading; ``errors`` is the measured one the law used (and the paper plots).
    errors_true: NDArray[np.float64] | None = None
    #: The formation view of the pair (as in ``FormationRun``): ``names``, ``follows``,
    #: ``poses``/``measured``/``twists`` (N, 2, 3), ``wheels`` (N, 2, 4), ``desired`` (N, 1, 3).
    names: tuple[str, ...] = ("leader", "follower")
    follows: tuple[str, ...] = ("", "leader")
    poses: NDArray[np.float64] | None = None
    measured: NDArray[np.float64] | None = None
    twists: NDArray[np.float64] | None = None
    wheels: NDArray[np.float64] | None = None
    desired: NDArray[np.float64] | None = None

    @classmethod
    def _from_native(cls, d: dict[str, Any]) -> "Run":
        d = dict(d)
        d["footprint"] = tuple(d["footprint"])
        d["names"], d["follows"] = tuple(d["names"]), tuple(d["follows"])
        d["errors_true"] = d.pop("edge_errors_true")[:, 0, :]
        for k in ("edge_eta", "edge_eta_ref", "edge_errors"):
            d.pop(k, None)
        return cls(**d)

    def __len__(self) -> int:
        return len(self.t)

    def csv_table(self) -> NDArray[np.float64]:
        """The run as the CLI's CSV: (N, 18) in the order of ``CSV_COLUMNS``."""
        return np.column_stack(
            [self.t, self.leader, self.follower, self.eta[:, :2], self.errors, self.u_leader, self.u_follower]
        )


@dataclass(frozen=True)
class FormationRun:
    """A run of a formation of N robots (SPEC §7), robots in index order (``names[0]`` is the
    leader, ``follows[i]`` the parent's name, ``""`` for the leader).

    ``poses``/``measured`` (samples, N, 3) true and measured ``[x, y, theta]``; ``twists``
    (samples, N, 3) the commands held over ``[t_k, t_{k+1})``; ``wheels`` (samples, N, 4);
    ``saturated`` (samples, N); per follower (robot ``i`` at index ``i - 1``): ``eta``,
    ``eta_ref``, ``errors`` (measured, what the law used), ``errors_true`` (from the true
    poses) (samples, N - 1, 3) and ``desired`` (where its edge wants it);
    ``leader_target`` (samples, 3). ``summary`` holds the CLI's metrics.
    """

    name: str
    seed: int
    scenario_toml: str
    footprint: tuple[float, float]
    t: NDArray[np.float64]
    names: tuple[str, ...]
    follows: tuple[str, ...]
    poses: NDArray[np.float64]
    measured: NDArray[np.float64]
    twists: NDArray[np.float64]
    wheels: NDArray[np.float64]
    saturated: NDArray[np.bool_]
    eta: NDArray[np.float64]
    eta_ref: NDArray[np.float64]
    errors: NDArray[np.float64]
    errors_true: NDArray[np.float64]
    desired: NDArray[np.float64]
    leader_target: NDArray[np.float64]
    summary: dict[str, Any] = field(default_factory=dict)
    stop: str | None = None

    @classmethod
    def _from_native(cls, d: dict[str, Any]) -> "FormationRun":
        d = dict(d)
        d["footprint"] = tuple(d["footprint"])
        d["names"], d["follows"] = tuple(d["names"]), tuple(d["follows"])
        d["eta"], d["eta_ref"], d["errors"] = d.pop("edge_eta"), d.pop("edge_eta_ref"), d.pop("edge_errors")
        d["errors_true"] = d.pop("edge_errors_true")
        return cls(**d)

    def __len__(self) -> int:
        return len(self.t)

    @property
    def robots(self) -> int:
        """Number of robots, the leader included."""
        return len(self.names)


def _run_of(d: dict[str, Any]) -> "Run | FormationRun":
    return Run._from_native(d) if len(d["names"]) == 2 else FormationRun._from_native(d)


def _overrides(kw: dict[str, Any]) -> dict[str, Any] | None:
    return kw or None


def simulate(
    scenario: str | os.PathLike[str] | Scenario,
    *,
    noise: bool = True,
    seed: int = 0,
    duration: float | None = None,
    period: float | None = None,
    mcap: str | os.PathLike[str] | None = None,
    live: bool | str = False,
    speed: float | str = 1.0,
    wait: bool = True,
    on_live: Callable[[str, str], None] | None = None,
    **overrides: Any,
) -> "Run | FormationRun":
    """Runs a scenario: a built-in name (``"experiment1"``), a ``.toml`` path or a ``Scenario``.
    A two-robot scenario gives a ``Run`` (the paper's pair by name), a formation of more
    robots (``"wedge5"``) a ``FormationRun``.

    ``noise=False`` measures the true poses; ``seed`` drives the motion-capture noise;
    ``duration`` and ``period`` (s) replace the scenario's. Overrides change the scenario
    first: ``k_d``, ``k_alpha``, ``k_theta``, ``gains``, ``min_distance``, ``d_bar``,
    ``alpha_bar``, ``mode`` (``"rigid_body"``, ``"marching"``, ``"time_varying"``),
    ``formation``, ``leader_pose``, ``follower_pose``, ``leader_gains``, ``trajectory``,
    ``quantum``, ``sigma_xy``, ``sigma_theta``, ``delay_samples``, ``dropout_probability``,
    ``wheel_speed_limit``, ``saturate``, ``robot``, or any field as a path with ``__``
    (``noise__sigma_xy=0.0``). Bad input raises ``ValueError``.

    Logs, through the Foxglove SDK, as ``lf run`` writes them: ``mcap="run.mcap"`` writes the
    MCAP (byte for byte the CLI's); ``live=True`` (127.0.0.1:8765) or ``live="HOST:PORT"``
    serves the run to the Foxglove app while it runs, paced at ``speed`` simulated seconds
    per second (``"max"``: unpaced), after a client has subscribed if ``wait``.
    ``on_live(ws_url, app_url)`` is called once the server listens (default: print the link
    to stderr). The server stops when the call returns; Ctrl-C raises ``KeyboardInterrupt``
    and finishes the MCAP as an interrupted run's. The arrays returned are ``simulate``'s.
    """
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"seed: must be a non-negative integer (got {seed!r})")
    if mcap is None and live is False:
        d = _native.simulate(
            scenario, noise=noise, seed=int(seed), duration=duration, period=period, overrides=_overrides(overrides)
        )
        return _run_of(d)
    if live is True:
        live = "127.0.0.1:8765"
    elif live is not False and not isinstance(live, str):
        raise ValueError(f"live: True, False or 'HOST:PORT' (got {live!r})")
    if isinstance(speed, bool) or not isinstance(speed, (int, float, str)):
        raise ValueError(f"speed: a positive number or 'max' (got {speed!r})")

    def announce(ws_url: str, app_url: str) -> None:
        print(f"leader_follower: serving {ws_url}; open {app_url}", file=sys.stderr, flush=True)

    d = _native.simulate_logged(
        scenario,
        noise=noise,
        seed=int(seed),
        duration=duration,
        period=period,
        overrides=_overrides(overrides),
        mcap=None if mcap is None else os.fspath(mcap),
        live=None if live is False else live,
        speed=str(speed),
        wait=wait,
        ready=on_live or announce,
    )
    return _run_of(d)


@dataclass(frozen=True)
class Batch:
    """Runs of one scenario over many seeds: arrays stacked to (S, N, 3) / (S, N, 4), padded
    with NaN after a run that stopped early; ``summaries`` one dict per run."""

    name: str
    scenario_toml: str
    seeds: NDArray[np.uint64]
    t: NDArray[np.float64]
    arrays: dict[str, NDArray[np.float64]]
    summaries: list[dict[str, Any]]
    #: Set by ``simulate_many(keep=...)``: the sweep's metric table, no summaries kept.
    table: Any = None

    def __getattr__(self, name: str) -> NDArray[np.float64]:
        arrays = object.__getattribute__(self, "arrays")
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    def __len__(self) -> int:
        return len(self.seeds)

    @property
    def metrics(self) -> Any:
        """One row per run: a pandas DataFrame when pandas is installed, else a dict of arrays.
        A pair's columns are its edge's errors, settling times and residuals; a formation's
        the worst over its edges (``worst_final_e_d``, ``worst_settling_e_d``, …,
        ``formation_spread_mm``); both have ``closest_approach_m``."""
        if self.table is not None:
            return self.table
        columns: dict[str, list[Any]] = {"seed": [int(s) for s in self.seeds]}

        def put(key: str, value: Any) -> None:
            columns.setdefault(key, []).append(math.nan if value is None else value)

        for s in self.summaries:
            put("samples", s["samples"])
            put("stopped", s["stop"] is not None)
            closest = s.get("closest_approach")
            put("closest_approach_m", closest["distance_m"] if closest else None)
            if len(s["robots"]) == 2:
                for i, c in enumerate(("e_d", "e_alpha", "e_theta")):
                    put(f"final_{c}", s["final_error"][i])
                    put(f"settling_{c}", s["settling_secs"][i])
                keys: tuple[str, ...] = (
                    "rigid_body_spread_mm",
                    "rigid_body_offset_error_mm",
                    "marching_residual_mm",
                    "peak_wheel_leader",
                    "peak_wheel_follower",
                    "saturated_leader",
                    "saturated_follower",
                )
            else:
                for i, c in enumerate(("e_d", "e_alpha", "e_theta")):
                    put(f"worst_final_{c}", s["worst_final_error"][i])
                    put(f"worst_settling_{c}", s["worst_settling_secs"][i])
                put("peak_wheel", max(s["peak_wheel"]))
                put("saturated", sum(s["saturated"]))
                keys = ("edges_settled", "worst_rigid_body_spread_mm", "worst_marching_residual_mm", "formation_spread_mm")
            for key in keys:
                put(key, s[key])
        try:
            import pandas as pd
        except ImportError:
            return {k: np.asarray(v) for k, v in columns.items()}
        return pd.DataFrame(columns)


class _Progress:
    """A progress bar on stderr: tqdm when installed, else a plain text bar."""

    def __init__(self, total: int, enabled: bool, desc: str = "simulate_many") -> None:
        self.total, self.done, self.enabled, self.bar, self.desc = total, 0, enabled, None, desc
        if enabled:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, unit="run", desc=desc)
            except ImportError:
                self.bar = None

    def update(self, n: int) -> None:
        self.done += n
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.update(n)
        else:
            width = 30
            filled = width * self.done // max(self.total, 1)
            sys.stderr.write(f"\r{self.desc} [{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total}")
            sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            if self.bar is not None:
                self.bar.close()
            else:
                sys.stderr.write("\n")


def simulate_many(
    scenario: str | os.PathLike[str] | Scenario,
    *,
    seeds: Iterable[int],
    noise: bool = True,
    duration: float | None = None,
    period: float | None = None,
    progress: bool | None = None,
    keep: str | Sequence[str] = "all",
    **overrides: Any,
) -> Batch:
    """Runs ``scenario`` once per seed, in parallel in Rust with the GIL released; equal to
    separate ``simulate`` calls with the same seeds. ``progress`` shows a bar on stderr
    (default: for 2,000 seeds or more when stderr is a terminal). Overrides as in ``simulate``.

    ``keep="all"`` (the default) keeps every array of every run; ``keep="metrics"`` keeps no
    sample at all (``metrics`` only, as ``lf.sweep``), and a tuple of array names of
    ``lf.sweep`` keeps those, stacked to (S, samples, …) and NaN-padded after an early stop.
    """
    seeds = [int(s) for s in seeds]
    if any(s < 0 for s in seeds):
        raise ValueError("seeds: must be non-negative integers")
    if keep != "all":
        return _kept_batch(scenario, seeds, noise, duration, period, progress, keep, overrides)
    if progress is None:
        progress = len(seeds) >= 2000 and sys.stderr.isatty()
    chunk = max(256, 64 * (os.cpu_count() or 1)) if progress else max(len(seeds), 1)
    bar = _Progress(len(seeds), progress)
    parts: list[dict[str, Any]] = []
    try:
        for start in range(0, len(seeds), chunk):
            part = seeds[start : start + chunk]
            parts.append(
                _native.simulate_many(
                    scenario,
                    seeds=part,
                    noise=noise,
                    duration=duration,
                    period=period,
                    overrides=_overrides(overrides),
                )
            )
            bar.update(len(part))
    finally:
        bar.close()
    if not parts:
        parts.append(
            _native.simulate_many(
                scenario, seeds=[], noise=noise, duration=duration, period=period, overrides=_overrides(overrides)
            )
        )
    first = parts[0]
    keys = ["poses", "twists", "edge_errors"]
    if len(first["names"]) == 2:
        keys += [*ARRAYS3, "errors_true", "wheels_leader", "wheels_follower"]
    arrays = {k: np.concatenate([p[k] for p in parts]) for k in keys}
    return Batch(
        name=first["name"],
        scenario_toml=first["scenario_toml"],
        seeds=np.concatenate([p["seeds"] for p in parts]),
        t=first["t"],
        arrays=arrays,
        summaries=[s for p in parts for s in p["summaries"]],
    )


def _kept_batch(scenario: Any, seeds: list[int], noise: bool, duration: float | None, period: float | None, progress: bool | None, keep: Any, overrides: dict[str, Any]) -> Batch:
    from ._sweep import _keep, sweep

    names = _keep(keep)
    table = sweep(scenario, points=[overrides], seeds=seeds, keep=keep, noise=noise, duration=duration, period=period, progress=progress)
    configured = _native.sweep_points(scenario, [overrides], noise=noise, duration=duration, period=period)[0]
    n = configured.sample_count
    arrays: dict[str, NDArray[np.float64]] = {}
    for name in names:
        runs = list(table.pop(name))
        shape = next((r.shape[1:] for r in runs), ())
        stacked = np.full((len(runs), n, *shape), np.nan)
        for i, r in enumerate(runs):
            stacked[i, : len(r)] = r
        arrays[name] = stacked
    return Batch(
        name=configured.name,
        scenario_toml=configured.to_toml(),
        seeds=np.asarray(seeds, dtype=np.uint64),
        t=np.arange(n, dtype=np.float64) * configured.period,
        arrays=arrays,
        summaries=[],
        table=table,
    )


_POSES = {
    "leader": "/leader/true",
    "follower": "/follower/true",
    "measured_leader": "/leader/measured",
    "measured_follower": "/follower/measured",
    "leader_target": "/leader/target",
    "follower_desired": "/follower/desired",
}
_TWISTS = {"u_leader": "/leader/command", "u_follower": "/follower/command"}
_EDGE = "/follower/formation"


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


def _read_log(path: str | os.PathLike[str]) -> tuple[dict[str, dict[str, str]], dict[str, list[Any]]]:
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
    except OSError as e:
        raise ValueError(f"{os.fspath(path)}: not a readable MCAP log: {e}") from e
    if not magic:
        raise ValueError(f"{os.fspath(path)}: an empty file, not an MCAP log")
    if magic != b"\x89MCAP0\r\n":
        raise ValueError(f"{os.fspath(path)}: not an MCAP file (it does not start with the MCAP magic)")
    decoders = _Decoders()
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            # File order is time order within a topic (the writer logs sample by sample).
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                if channel.topic != "/scene":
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
                    if channel is not None and channel.topic != "/scene":
                        data = decoders.decode(channel, schemas.get(channel.schema_id), record.data)
                        topics.setdefault(channel.topic, []).append(data)
    except OSError as e:
        raise ValueError(f"{os.fspath(path)}: not a readable MCAP log: {e}") from e
    except Exception as e:  # the cut: a record or a chunk that ends early
        ended = f"a cut record ({type(e).__name__})"
    if "scenario" not in meta:
        raise ValueError(f"{os.fspath(path)}: not a readable MCAP log (no scenario metadata before {ended})")
    per_sample = [len(v) for k, v in topics.items()]
    n = min(per_sample) if per_sample else 0
    topics = {k: v[:n] for k, v in topics.items()}
    warnings.warn(
        f"{os.fspath(path)}: an incomplete log (no summary section; read up to {ended}): {n} whole samples",
        stacklevel=3,
    )
    return meta, topics


def read_mcap(path: str | os.PathLike[str]) -> "Run | FormationRun":
    """Reads a run back from an MCAP written by ``lf run`` or ``simulate(..., mcap=...)``
    (protobuf through the Foxglove SDK; the JSON logs of earlier versions too): for a pair a
    ``Run`` with the same arrays as ``simulate`` for the same arguments; for a formation a
    ``FormationRun`` (see ``_read_formation`` for what a large log leaves out). Raises
    ``ValueError`` for a file that is not such a log."""
    meta, topics = _read_log(path)
    if "scenario" not in meta:
        raise ValueError(f"{os.fspath(path)}: no scenario metadata; was it written by lf run?")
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
    wl, wf = topics.get("/leader/wheels", []), topics.get("/follower/wheels", [])
    arrays["wheels_leader"] = np.array([m["speeds"] for m in wl], dtype=np.float64).reshape(n, 4)
    arrays["wheels_follower"] = np.array([m["speeds"] for m in wf], dtype=np.float64).reshape(n, 4)
    arrays["saturated"] = np.array(
        [[a["saturated"], b["saturated"]] for a, b in zip(wl, wf)], dtype=np.bool_
    ).reshape(n, 2)
    period = float(scenario["period_secs"])
    footprint = tuple(float(x) for x in json.loads(scenario["footprint"]))
    name = Scenario.from_toml(scenario["toml"], origin=f"{os.fspath(path)} metadata").name
    poses = np.stack([arrays["leader"], arrays["follower"]], axis=1)
    return Run(
        poses=poses,
        measured=np.stack([arrays["measured_leader"], arrays["measured_follower"]], axis=1),
        twists=np.stack([arrays["u_leader"], arrays["u_follower"]], axis=1),
        wheels=np.stack([arrays["wheels_leader"], arrays["wheels_follower"]], axis=1),
        desired=arrays["follower_desired"][:, None, :],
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
) -> FormationRun:
    """A formation log as a ``FormationRun``. Every robot's true pose comes from its own
    ``/NAME/true`` channel where the log has one (the first 100 robots) and from ``/tf``
    otherwise (the heading then unwrapped from the quaternion, so continuous but only known up
    to whole turns); every follower's error, command, wheels and saturation from
    ``/formation/edges``. What only the per-robot channels carry (measured poses, ``eta``,
    ``eta_ref``) is NaN for robots past the first 100."""
    names = list(summary["robots"])
    n_robots, edges = len(names), topics.get("/formation/edges", [])
    n = len(edges)
    nan = lambda *shape: np.full(shape, np.nan)  # noqa: E731
    poses, measured = nan(n, n_robots, 3), nan(n, n_robots, 3)
    twists, wheels = nan(n, n_robots, 3), nan(n, n_robots, 4)
    saturated = np.zeros((n, n_robots), dtype=np.bool_)
    eta, eta_ref, errors, errors_true, desired = (nan(n, n_robots - 1, 3) for _ in range(5))
    index = {name: i for i, name in enumerate(names)}
    for k, msg in enumerate(topics.get("/tf", [])[:n]):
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
        put(poses, i, f"/{name}/true", pose)
        put(measured, i, f"/{name}/measured", pose)
        if i:
            put(eta, i - 1, f"/{name}/formation", rel("eta"))
            put(eta_ref, i - 1, f"/{name}/formation", rel("eta_ref"))
            put(desired, i - 1, f"/{name}/desired", pose)
    put(twists, 0, "/leader/command", lambda m: (m["vx"], m["vy"], m["omega"]))
    put(wheels, 0, "/leader/wheels", lambda m: m["speeds"])
    put(saturated, 0, "/leader/wheels", lambda m: m["saturated"])
    target = np.array([pose(m) for m in topics.get("/leader/target", [])[:n]], dtype=np.float64).reshape(-1, 3)
    footprint = tuple(float(x) for x in json.loads(scenario["footprint"]))
    return FormationRun(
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
