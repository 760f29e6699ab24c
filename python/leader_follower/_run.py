"""One run: typed wrappers over the native simulator's arrays, and ``simulate``."""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from . import _native
from ._checks import seed_of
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
    """A run of a formation of N robots (docs/formations.md), robots in index order (``names[0]`` is the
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
    seed = seed_of(seed)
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
