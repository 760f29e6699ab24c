"""One run: typed wrappers over the native simulator's arrays, and ``simulate``."""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field, fields
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from . import _native
from ._checks import path_of, seed_of
from ._native import Scenario

@dataclass(frozen=True, repr=False, eq=False)
class Run:
    """One simulated (or recorded) run of a formation of N robots (docs/formations.md; the
    paper's pair is N = 2): numpy arrays, one row per sample ``t_k = k T``, robots in index
    order (``names[0]`` is the leader, ``follows[i]`` the parent's name, ``""`` for the leader).

    Poses are ``[x, y, theta]`` (m, m, rad) in the world frame. ``poses``/``measured``
    (samples, N, 3) are the true and the measured poses, ``twists`` (samples, N, 3) the body
    twists ``[vx, vy, omega]`` held over ``[t_k, t_{k+1})``, ``wheels`` (samples, N, 4) the
    wheel speeds in rad/s, ``saturated`` (samples, N) whether the wheel limit scaled a robot's
    twist; ``leader_target`` (samples, 3) the leader's reference, ``desired`` (samples, N - 1,
    3) where each follower's edge wants it. ``eta``, ``eta_ref``, ``errors`` are ``[d, alpha,
    theta_F]``, its reference and ``e = eta - eta*`` (measured, what the law used, what the
    paper plots); ``errors_true`` the same from the true poses. They are per follower,
    (samples, N - 1, 3), follower ``i`` at index ``i - 1``; for the pair, the paper's single
    edge, (samples, 3). ``summary`` holds the CLI's metrics, ``stop`` why the run ended early.

    The pair's named arrays (``leader``, ``follower``, ``measured_leader``, ``u_follower``,
    ``wheels_leader``, ``follower_desired``, ...) are views of these, as the paper names
    them; a formation of more robots has none (``AttributeError``).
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
    def _from_native(cls, native: _native.NativeRun) -> "Run":
        return _lazy(cls, native, _PAIR_RENAMED if len(native.names) == 2 else _FORMATION_RENAMED)

    def __len__(self) -> int:
        return len(self.t)

    @property
    def robots(self) -> int:
        """Number of robots, the leader included."""
        return len(self.names)

    @property
    def is_pair(self) -> bool:
        """Whether this is the paper's pair (two robots): its named arrays are there."""
        return len(self.names) == 2

    def __repr__(self) -> str:
        return _repr(self)

    def _pair(self, name: str, field: str, robot: int) -> NDArray[Any]:
        """Robot `robot`'s part of the array `field`, the pair's view `name`: checked first,
        so that a formation's refusal builds nothing."""
        if not self.is_pair:
            raise AttributeError(
                f"{name}: one of the paper's pair's arrays; this run has {self.robots} robots "
                "(poses[:, i], measured[:, i], twists[:, i], wheels[:, i] are robot i's)"
            )
        array: NDArray[Any] = getattr(self, field)
        return array[:, robot]

    @property
    def leader(self) -> NDArray[np.float64]:
        """The pair's true leader pose (samples, 3): ``poses[:, 0]``."""
        return self._pair("leader", "poses", 0)

    @property
    def follower(self) -> NDArray[np.float64]:
        """The pair's true follower pose (samples, 3): ``poses[:, 1]``."""
        return self._pair("follower", "poses", 1)

    @property
    def measured_leader(self) -> NDArray[np.float64]:
        """The leader's pose as the motion capture gave it (samples, 3): ``measured[:, 0]``."""
        return self._pair("measured_leader", "measured", 0)

    @property
    def measured_follower(self) -> NDArray[np.float64]:
        """The follower's pose as the motion capture gave it (samples, 3): ``measured[:, 1]``."""
        return self._pair("measured_follower", "measured", 1)

    @property
    def follower_desired(self) -> NDArray[np.float64]:
        """Where the formation wants the follower (samples, 3): ``desired[:, 0]``."""
        return self._pair("follower_desired", "desired", 0)

    @property
    def u_leader(self) -> NDArray[np.float64]:
        """The leader's twist held over ``[t_k, t_{k+1})`` (samples, 3): ``twists[:, 0]``."""
        return self._pair("u_leader", "twists", 0)

    @property
    def u_follower(self) -> NDArray[np.float64]:
        """The follower's twist held over ``[t_k, t_{k+1})`` (samples, 3): ``twists[:, 1]``."""
        return self._pair("u_follower", "twists", 1)

    @property
    def wheels_leader(self) -> NDArray[np.float64]:
        """The leader's wheel speeds, rad/s (samples, 4): ``wheels[:, 0]``."""
        return self._pair("wheels_leader", "wheels", 0)

    @property
    def wheels_follower(self) -> NDArray[np.float64]:
        """The follower's wheel speeds, rad/s (samples, 4): ``wheels[:, 1]``."""
        return self._pair("wheels_follower", "wheels", 1)

    def csv_table(self) -> NDArray[np.float64]:
        """The pair as the CLI's wide CSV: (samples, 18) in the order of ``CSV_COLUMNS``
        (``ValueError`` for a formation of more robots: its CSV is long, ``to_pandas()``)."""
        if not self.is_pair:
            raise ValueError(f"csv_table: the pair's wide CSV; this run has {self.robots} robots (to_pandas gives its long CSV)")
        return np.column_stack(
            [self.t, self.leader, self.follower, self.eta[:, :2], self.errors, self.u_leader, self.u_follower]
        )

    def to_pandas(self) -> Any:
        """The run as ``lf run --csv`` writes it (docs/scenarios.md): a pandas DataFrame. For
        the pair, the wide CSV: one row a sample, the columns ``CSV_COLUMNS``. For a formation
        of more robots, the long CSV: one row a robot a sample in index order, the columns
        ``LONG_CSV_COLUMNS``; the leader's ``follows`` is empty and its edge columns NaN."""
        if self.is_pair:
            return _pandas().DataFrame(self.csv_table(), columns=list(_native.CSV_COLUMNS))
        samples, n = len(self.t), self.robots
        edge = np.full((samples, n, 5), np.nan)
        edge[:, 1:, :2] = self.eta[:, :, :2]
        edge[:, 1:, 2:] = self.errors
        columns: dict[str, Any] = {
            "t": np.repeat(self.t, n),
            "robot": np.tile(np.asarray(self.names, dtype=object), samples),
            "follows": np.tile(np.asarray(self.follows, dtype=object), samples),
        }
        flat = np.concatenate([self.poses, edge, self.twists], axis=2).reshape(samples * n, 11)
        for name, values in zip(_native.LONG_CSV_COLUMNS[3:], flat.T):
            columns[name] = values
        return _pandas().DataFrame(columns)


#: A formation's run is a ``Run``: the name is kept for code written when the two differed.
FormationRun = Run


def _pandas() -> Any:
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - pandas is a dependency
        raise ImportError("to_pandas needs pandas: pip install pandas") from e
    return pd


def _repr(run: Any) -> str:
    """A run in one line, from what it holds already: nothing is built to show it."""
    state = run.__dict__
    native = state.get("_native")
    samples = len(native) if native is not None else len(state["t"])
    stop = "" if run.stop is None else f", stop={run.stop!r}"
    return (
        f"Run(name={run.name!r}, seed={run.seed}, robots={len(run.names)}, "
        f"samples={samples}{stop})"
    )


#: Fields read from the native run under another name, and how: ``(native name, index)``.
_PAIR_RENAMED: dict[str, tuple[str, Any]] = {"errors_true": ("edge_errors_true", (slice(None), 0, slice(None)))}
_FORMATION_RENAMED: dict[str, tuple[str, Any]] = {
    "eta": ("edge_eta", None),
    "eta_ref": ("edge_eta_ref", None),
    "errors": ("edge_errors", None),
    "errors_true": ("edge_errors_true", None),
}
#: Fields set when the run is wrapped; every other field is built on first access.
_EAGER = ("name", "seed", "footprint", "names", "follows", "stop")


class _FromNative:
    """A field of a run built by the native run on first access, then kept on the instance.

    A non-data descriptor: once the instance's ``__dict__`` holds the field, Python finds it
    there and never calls this again, so the second access is a plain attribute read. Runs
    built with all their fields (``read_mcap``) never call it at all. When the last lazy field
    has been built, the native run is let go.
    """

    def __init__(self, name: str) -> None:
        self.name = name

    def __get__(self, obj: Any, objtype: Any = None) -> Any:
        if obj is None:
            raise AttributeError(self.name)
        state = obj.__dict__
        native, renamed = state["_native"], state["_renamed"]
        source, index = renamed.get(self.name, (self.name, None))
        value = native.array(source)
        if index is not None:
            value = value[index]
        object.__setattr__(obj, self.name, value)
        state["_pending"].discard(self.name)
        if not state["_pending"]:
            object.__delattr__(obj, "_native")
        return value


def _lazy(cls: Any, native: _native.NativeRun, renamed: dict[str, tuple[str, Any]]) -> Any:
    run = object.__new__(cls)
    for name in _EAGER:
        object.__setattr__(run, name, tuple(getattr(native, name)) if name in ("names", "follows") else getattr(native, name))
    object.__setattr__(run, "_native", native)
    object.__setattr__(run, "_renamed", renamed)
    object.__setattr__(run, "_pending", {f.name for f in fields(cls)} - set(_EAGER))
    return run


def _state(run: Any) -> dict[str, Any]:
    """Every field of a run, built (for pickling: the native run does not pickle)."""
    return {f.name: getattr(run, f.name) for f in fields(run)}


def _restore(run: Any, state: dict[str, Any]) -> None:
    for name, value in state.items():
        object.__setattr__(run, name, value)


for _field in fields(Run):
    if _field.name not in _EAGER:
        setattr(Run, _field.name, _FromNative(_field.name))
Run.__getstate__ = _state  # type: ignore[attr-defined]
Run.__setstate__ = _restore  # type: ignore[attr-defined]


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
    ros2_bag: str | os.PathLike[str] | None = None,
    **overrides: Any,
) -> Run:
    """Runs a scenario: a built-in name (``"experiment1"``), a ``.toml`` path or a ``Scenario``.
    Any formation gives a ``Run``; a two-robot one has the paper's pair's named arrays too.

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

    ``ros2_bag="DIR"`` also writes the run as a ROS 2 bag in that new directory, as ``lf run
    --ros2-bag`` does (``/tf``, each robot's ``pose`` and ``cmd_vel``; docs/ros2.md):
    ``ValueError`` if it cannot be one (it exists, a robot's name is no ROS name).
    """
    seed = seed_of(seed)
    mcap = None if mcap is None else path_of(mcap, "mcap")
    ros2_bag = None if ros2_bag is None else path_of(ros2_bag, "ros2_bag")
    if mcap is None and live is False:
        d = _native.simulate(
            scenario, noise=noise, seed=int(seed), duration=duration, period=period, overrides=_overrides(overrides)
        )
        if ros2_bag is not None:
            d.write_ros2_bag(ros2_bag)
        return Run._from_native(d)
    if live is True:
        live = "127.0.0.1:8765"
    elif live is not False and not isinstance(live, str):
        raise ValueError(f"live: True, False or 'HOST:PORT' (got {live!r})")
    if on_live is not None and not callable(on_live):
        raise TypeError(f"on_live: expected a callable (ws_url, app_url) or None, got {type(on_live).__name__}")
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
        mcap=mcap,
        live=None if live is False else live,
        speed=str(speed),
        wait=wait,
        ready=announce if on_live is None else on_live,
    )
    if ros2_bag is not None:
        d.write_ros2_bag(ros2_bag)
    return Run._from_native(d)
