"""The safety filter on its built-ins (docs/safety.md, BENCHMARKS.md "Safety"): `swap4` and
`overtake` at the paper's 117 ms and at 10 ms, without the filter and with each of its two
problems, noise on, seeds 0-4 (and `overtake` noise off, where nothing but the deadlock
rule frees the deadlock, with `deadlock = "wait"` beside it). Per row the smallest
closest approach of the true poses over the seeds, the median settling time of the slowest
edge (every component of its true error inside the bands to the end), the median samples
the filter acted in and the deadlocks declared. Prints a Markdown table.

    .venv/bin/python benches/python/safety_table.py
"""

from __future__ import annotations

import numpy as np

import leader_follower as lf

SEEDS = range(5)


def settling(run) -> float:
    worst = 0.0
    for e in run.summary["edges"]:
        if any(s is None for s in e["settling_secs"]):
            return float("inf")
        worst = max(worst, *e["settling_secs"])
    return worst


def row(name: str, period: float, mode: str | None, noise: bool, **extra) -> str:
    closest, settle, active, deadlocks = [], [], [], []
    for seed in SEEDS if noise else [0]:
        kw = dict(period=period, seed=seed, noise=noise, **extra)
        run = lf.simulate(name, safety=False, **kw) if mode is None else lf.simulate(name, safety__mode=mode, **kw)
        closest.append(run.summary["closest_approach"]["distance_m"])
        settle.append(settling(run))
        seen = run.summary.get("safety")
        active.append(seen["active_samples"] if seen else 0)
        deadlocks.append(seen["deadlocks"] if seen else 0)
    s = float(np.median(settle))
    return (f"| {name} | {period * 1e3:g} ms | {'on' if noise else 'off'} | {mode or 'none'}{' (wait)' if extra else ''} | "
            f"{min(closest) * 100:.1f} | {'never' if s == float('inf') else f'{s:.1f}'} | "
            f"{int(np.median(active))} | {int(np.median(deadlocks))} |")


def main() -> None:
    print("| scenario | period | noise | filter | closest approach, cm (min over seeds) | slowest edge settles, s (median) | samples filtered (median) | deadlocks (median) |")
    print("|---|---|---|---|---|---|---|---|")
    for name in ("swap4", "overtake"):
        for period in (0.117, 0.01):
            for mode in (None, "decentralized", "centralized"):
                print(row(name, period, mode, True))
    for mode in ("decentralized", "centralized"):
        print(row("overtake", 0.117, mode, False))
        print(row("overtake", 0.117, mode, False, safety__deadlock="wait"))


if __name__ == "__main__":
    main()
