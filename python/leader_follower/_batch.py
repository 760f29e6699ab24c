"""Many runs of one scenario: ``simulate_many`` and its ``Batch`` of stacked arrays."""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np
from numpy.typing import NDArray

from . import _native
from ._native import Scenario
from ._checks import seeds_of
from ._progress import _Progress
from ._run import ARRAYS3, _overrides
from ._sweep import _keep, sweep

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
