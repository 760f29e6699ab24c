"""Many runs of one scenario: ``simulate_many`` and its ``Batch`` of stacked arrays."""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np
from numpy.typing import NDArray

from . import _native
from ._native import Scenario
from ._checks import seeds_of, switch_of
from ._progress import _Progress
from ._run import _overrides
from ._sweep import _frame, _keep, sweep

@dataclass(frozen=True, repr=False, eq=False)
class Batch:
    """Runs of one scenario over many seeds: arrays stacked to (S, N, 3) / (S, N, 4), padded
    with NaN after a run that stopped early; ``summaries`` one dict per run."""

    name: str
    scenario_toml: str
    seeds: NDArray[np.uint64]
    t: NDArray[np.float64]
    arrays: dict[str, NDArray[np.float64]]
    summaries: list[dict[str, Any]]
    #: The metric table (``metrics``); with ``keep`` other than ``"all"`` no summaries are kept.
    table: Any = None

    def __getattr__(self, name: str) -> NDArray[np.float64]:
        # The arrays kept by name (``keep=("errors", …)``); the usual ones are properties below.
        arrays = object.__getattribute__(self, "arrays")
        if name in arrays:
            return arrays[name]
        if name.startswith("_"):
            raise AttributeError(name)
        raise AttributeError(f"{name}: not an array of this batch (kept: {', '.join(arrays) or 'none'})")

    def _array(self, name: str) -> NDArray[np.float64]:
        return self.__getattr__(name)

    def __repr__(self) -> str:
        kept = ", ".join(self.arrays) or "none"
        return f"Batch(name={self.name!r}, runs={len(self.seeds)}, samples={len(self.t)}, arrays=[{kept}])"

    @property
    def poses(self) -> NDArray[np.float64]:
        """True poses ``[x, y, theta]``, (S, samples, N, 3)."""
        return self._array("poses")

    @property
    def twists(self) -> NDArray[np.float64]:
        """Commands ``[vx, vy, omega]`` held over each sample, (S, samples, N, 3)."""
        return self._array("twists")

    @property
    def edge_errors(self) -> NDArray[np.float64]:
        """Each follower's measured error ``e``, (S, samples, N - 1, 3)."""
        return self._array("edge_errors")

    @property
    def leader(self) -> NDArray[np.float64]:
        """The pair's true leader pose, (S, samples, 3)."""
        return self._array("leader")

    @property
    def follower(self) -> NDArray[np.float64]:
        """The pair's true follower pose, (S, samples, 3)."""
        return self._array("follower")

    @property
    def measured_leader(self) -> NDArray[np.float64]:
        """The pair's measured leader pose, (S, samples, 3)."""
        return self._array("measured_leader")

    @property
    def measured_follower(self) -> NDArray[np.float64]:
        """The pair's measured follower pose, (S, samples, 3)."""
        return self._array("measured_follower")

    @property
    def leader_target(self) -> NDArray[np.float64]:
        """The leader's reference, (S, samples, 3)."""
        return self._array("leader_target")

    @property
    def follower_desired(self) -> NDArray[np.float64]:
        """Where the pair's formation wants the follower, (S, samples, 3)."""
        return self._array("follower_desired")

    @property
    def eta(self) -> NDArray[np.float64]:
        """The pair's ``eta = [d, alpha, theta_F]``, (S, samples, 3)."""
        return self._array("eta")

    @property
    def eta_ref(self) -> NDArray[np.float64]:
        """The pair's ``eta*``, (S, samples, 3)."""
        return self._array("eta_ref")

    @property
    def errors(self) -> NDArray[np.float64]:
        """The pair's measured error ``e = eta - eta*``, (S, samples, 3)."""
        return self._array("errors")

    @property
    def errors_true(self) -> NDArray[np.float64]:
        """The pair's true error (from the true poses), (S, samples, 3)."""
        return self._array("errors_true")

    @property
    def u_leader(self) -> NDArray[np.float64]:
        """The pair's leader twist, (S, samples, 3)."""
        return self._array("u_leader")

    @property
    def u_follower(self) -> NDArray[np.float64]:
        """The pair's follower twist, (S, samples, 3)."""
        return self._array("u_follower")

    @property
    def wheels_leader(self) -> NDArray[np.float64]:
        """The pair's leader wheel speeds, rad/s, (S, samples, 4)."""
        return self._array("wheels_leader")

    @property
    def wheels_follower(self) -> NDArray[np.float64]:
        """The pair's follower wheel speeds, rad/s, (S, samples, 4)."""
        return self._array("wheels_follower")

    def __len__(self) -> int:
        return len(self.seeds)

    @property
    def metrics(self) -> Any:
        """One row per run, a pandas DataFrame: ``point``, the overrides, ``seed``, every
        summary metric (the columns of ``lf sweep`` and ``lf.sweep``, computed once in Rust on
        each run's summary), ``stopped`` and ``stop``. A pair's metric columns are its edge's
        errors, settling times and residuals; a formation's the worst over its edges
        (``worst_final_e_d``, …, ``formation_spread_mm``); both have ``closest_approach_m``,
        and a scenario with ``[safety]`` the ``safety_*`` columns."""
        return self.table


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
    seeds = seeds_of(seeds)
    progress = switch_of(progress, "progress")
    if not (isinstance(keep, str) and keep == "all"):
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
    table = _frame([dict(overrides)], parts, [])
    arrays = {k: np.concatenate([p[k] for p in parts]) for k in first["arrays"]}
    return Batch(
        name=first["name"],
        scenario_toml=first["scenario_toml"],
        seeds=np.concatenate([p["seeds"] for p in parts]),
        t=first["t"],
        arrays=arrays,
        summaries=[s for p in parts for s in p["summaries"]],
        table=table,
    )


def _kept_batch(scenario: Any, seeds: list[int], noise: bool, duration: float | None, period: float | None, progress: bool | None, keep: Any, overrides: dict[str, Any]) -> Batch:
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
