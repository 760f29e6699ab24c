"""Arguments checked before anything is allocated or opened, each error naming its argument:
paths, switches, seeds and run counts."""

from __future__ import annotations

import itertools
import os
from typing import Any, Iterable

import numpy as np

#: The largest seed (the simulator's seed is an unsigned 64-bit integer).
MAX_SEED = 2**64 - 1

#: The most runs one call returns: a sweep's table row, or a batch's arrays, per run.
MAX_RUNS = 10_000_000


def seed_of(seed: Any, name: str = "seed") -> int:
    """``seed`` as an int in 0 ..= MAX_SEED, or ValueError naming ``name``."""
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"{name}: must be a non-negative integer (got {seed!r})")
    if seed > MAX_SEED:
        raise ValueError(f"{name}: must be at most 2**64 - 1 = {MAX_SEED} (got {seed})")
    return int(seed)


def path_of(value: Any, name: str) -> str:
    """``value`` as a path string (``str`` or ``os.PathLike``), or TypeError naming ``name``.
    An integer is refused: ``open`` would take it for a file descriptor, and close it."""
    if not isinstance(value, (str, os.PathLike)):
        raise TypeError(f"{name}: expected a path (str or os.PathLike), got {type(value).__name__}")
    path = os.fspath(value)
    if not isinstance(path, str):
        raise TypeError(f"{name}: expected a path that is text, got {type(path).__name__}")
    return path


def switch_of(value: Any, name: str) -> bool | None:
    """``value`` as True, False or None (a bool, or 0 / 1), or TypeError naming ``name``."""
    if value is None or isinstance(value, (bool, np.bool_)):
        return None if value is None else bool(value)
    if isinstance(value, (int, np.integer)) and value in (0, 1):
        return bool(value)
    raise TypeError(f"{name}: expected True, False or None, got {type(value).__name__}")


def shown(path: str) -> str:
    """A path for the start of an error message: as it is, or quoted when empty."""
    return path if path else "''"


def seeds_of(seeds: Iterable[Any], per_seed: int = 1) -> list[int]:
    """The seeds as ints, refused before they are listed when ``per_seed`` runs each would be
    more than MAX_RUNS."""
    try:
        iter(seeds)
    except TypeError:
        raise TypeError(f"seeds: expected an iterable of integers (a range or a list), got {type(seeds).__name__}") from None
    limit = MAX_RUNS // max(per_seed, 1)
    try:
        count = len(seeds)  # type: ignore[arg-type]
    except TypeError:
        count = None
    listed = None if count is not None else list(itertools.islice(seeds, limit + 1))
    n = count if count is not None else len(listed or [])
    if n * max(per_seed, 1) > MAX_RUNS:
        what = f"{per_seed} points × {n} seeds is {per_seed * n} runs" if per_seed > 1 else f"{n} seeds"
        shown = what if count is not None else f"more than {limit} seeds"
        raise ValueError(f"seeds: {shown}, more than one call runs ({MAX_RUNS}); split it")
    return [seed_of(s, "seeds") for s in (seeds if listed is None else listed)]
