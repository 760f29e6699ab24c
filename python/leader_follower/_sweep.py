"""Sweeps: parameter grids × seeds at the Rust speed, locally or on a Dask cluster."""

from __future__ import annotations

import itertools
import os
import sys
from collections.abc import Set as AbstractSet
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from . import _native
from ._native import Scenario
from ._checks import seeds_of, switch_of
from ._progress import _Progress

#: Arrays a sweep can keep per run (``keep=("errors",)``); ``"all"`` keeps every one.
#: The arrays a sweep can keep (the native sweep's list).
ARRAYS = tuple(_native.SWEEP_ARRAYS)


def _points(grid: Mapping[str, Sequence[Any]] | None, points: Iterable[Mapping[str, Any]] | None) -> list[dict[str, Any]]:
    if grid is not None and points is not None:
        raise ValueError("give grid= or points=, not both")
    if grid is not None:
        if not isinstance(grid, Mapping) or not grid:
            raise ValueError("grid: a non-empty dict of override name -> list of values")
        for key, values in grid.items():
            if isinstance(values, (str, bytes)) or not hasattr(values, "__len__") or len(values) == 0:
                raise ValueError(f"grid[{key!r}]: a non-empty list of values (got {values!r})")
        keys = list(grid)
        return [dict(zip(keys, combo)) for combo in itertools.product(*(list(v) for v in grid.values()))]
    if points is not None:
        if isinstance(points, (str, bytes, Mapping)):
            raise TypeError(f"points: expected a list of dicts of overrides, got {type(points).__name__}")
        try:
            out = [dict(p) for p in points]
        except (TypeError, ValueError):
            raise TypeError(f"points: expected a list of dicts of overrides (got {points!r:.80})") from None
        if not out:
            raise ValueError("points: at least one point (a dict of overrides; {} for the scenario as it is)")
        return out
    return [{}]


def _keep(keep: str | Sequence[str]) -> list[str]:
    if isinstance(keep, str):
        if keep == "metrics":
            return []
        if keep == "all":
            return list(ARRAYS)
        keep = (keep,)
    if not isinstance(keep, (Sequence, AbstractSet)):
        raise TypeError(f"keep: 'metrics', 'all' or a tuple of array names, got {type(keep).__name__}")
    names = list(keep)
    for name in names:
        if not isinstance(name, str) or name not in ARRAYS:
            raise ValueError(f"keep: unknown array {name!r} (one of {', '.join(ARRAYS)}, or 'metrics', or 'all')")
    return names


def _chunk_sweep(tomls: list[str], runs: list[tuple[int, int]], keep: list[str]) -> dict[str, Any]:
    """A chunk of a sweep on a Dask worker: the scenarios from their TOML, the Rust batch."""
    scenarios = [Scenario.from_toml(t, origin=f"sweep point {i}") for i, t in enumerate(tomls)]
    return _native.sweep(scenarios, runs, keep)


def sweep(
    scenario: str | os.PathLike[str] | Scenario,
    *,
    grid: Mapping[str, Sequence[Any]] | None = None,
    points: Iterable[Mapping[str, Any]] | None = None,
    seeds: Iterable[int] = range(1),
    keep: str | Sequence[str] = "metrics",
    noise: bool = True,
    duration: float | None = None,
    period: float | None = None,
    client: Any = None,
    progress: bool | None = None,
    chunk_size: int | None = None,
) -> Any:
    """Runs ``scenario`` for every point of a parameter study and every seed, in Rust in
    parallel with the GIL released (or on a Dask cluster with ``client=``), and returns a
    pandas DataFrame with one row per run, points in order and seeds within each point:
    ``point``, the point's parameter values, ``seed``, every summary metric (the columns of
    ``lf sweep``), ``stopped`` and ``stop`` (why the controller stopped the run, or None).

    ``grid`` is a dict of override names (those of ``simulate``, or ``section__field``) to
    lists of values, run as their Cartesian product (the first key varying slowest);
    ``points`` an explicit list of override dicts. Every point is validated before anything
    runs: a bad one raises ``ValueError`` naming its index, its values and the field.
    ``keep="metrics"`` keeps no sample; a tuple of array names (``("errors",)``, see
    ``ARRAYS``) or ``"all"`` adds a column per array holding each run's numpy array, so memory
    is proportional to what is kept. ``progress`` shows a bar on stderr (default: for 2,000
    runs or more on a terminal). ``chunk_size`` runs go to each Rust call or Dask task
    (default 4,096 locally, 256 on Dask).
    """
    progress = switch_of(progress, "progress")
    if chunk_size is not None and (isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) or chunk_size < 1):
        raise ValueError(f"chunk_size: a positive integer or None (got {chunk_size!r:.80})")
    point_dicts = _points(grid, points)
    seed_list = seeds_of(seeds, per_seed=len(point_dicts))
    if not seed_list:
        raise ValueError("seeds: at least one seed")
    names = _keep(keep)
    scenarios = _native.sweep_points(scenario, point_dicts, noise=noise, duration=duration, period=period)
    runs = [(p, s) for p in range(len(scenarios)) for s in seed_list]
    if progress is None:
        progress = len(runs) >= 2000 and sys.stderr.isatty()
    bar = _Progress(len(runs), bool(progress), desc="sweep")
    try:
        if client is None:
            size = chunk_size or 4096
            parts = []
            for start in range(0, len(runs), size):
                chunk = runs[start : start + size]
                parts.append(_native.sweep(scenarios, chunk, names))
                bar.update(len(chunk))
        else:
            parts = _on_dask(client, scenarios, runs, names, chunk_size or 256, bar)
    finally:
        bar.close()
    return _frame(point_dicts, parts, names)


def _on_dask(client: Any, scenarios: list[Scenario], runs: list[tuple[int, int]], names: list[str], size: int, bar: _Progress) -> list[dict[str, Any]]:
    try:
        from dask.distributed import as_completed
    except ImportError as e:  # pragma: no cover - exercised without the extra
        raise ImportError("client= needs Dask: pip install 'leader-follower[dask]'") from e
    if not (hasattr(client, "map") and hasattr(client, "gather") and hasattr(client, "scatter")):
        raise TypeError(f"client: expected a dask.distributed.Client, got {type(client).__name__}")
    # One future for the whole list of TOMLs, on every worker; hash=False, so that a sweep
    # never shares (and loses) the key of an earlier one's identical data.
    [tomls] = client.scatter([[s.to_toml() for s in scenarios]], broadcast=True, hash=False)
    chunks = [runs[i : i + size] for i in range(0, len(runs), size)]
    futures = client.map(_chunk_sweep, [tomls] * len(chunks), chunks, [names] * len(chunks), pure=False)
    sizes = {f.key: len(c) for f, c in zip(futures, chunks)}
    for done in as_completed(futures):
        bar.update(sizes[done.key])
    return client.gather(futures)


def _frame(point_dicts: list[dict[str, Any]], parts: list[dict[str, Any]], names: list[str]) -> Any:
    first = parts[0]
    point = np.concatenate([p["point"] for p in parts])
    columns: dict[str, Any] = {"point": point}
    keys: list[str] = []
    for d in point_dicts:
        keys.extend(k for k in d if k not in keys)
    for key in keys:
        columns[key] = [point_dicts[i].get(key) for i in point]
    columns["seed"] = np.concatenate([p["seed"] for p in parts])
    counts = set(_native.SWEEP_COUNT_COLUMNS)
    for name in first["metric_names"]:
        values = np.concatenate([p[name] for p in parts])
        columns[name] = values.astype(np.int64) if name in counts and name != "stopped" else values
    columns["stopped"] = columns["stopped"].astype(bool)
    columns["stop"] = [s for p in parts for s in p["stop"]]
    for name in names:
        columns[name] = [a for p in parts for a in p[name]]
    try:
        import pandas as pd
    except ImportError as e:
        raise ImportError("lf.sweep returns a pandas DataFrame: pip install 'leader-follower[pandas]'") from e
    return pd.DataFrame(columns)
