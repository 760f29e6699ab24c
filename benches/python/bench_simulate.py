"""From Python: `lf.simulate("experiment1")` per call against the pure-numpy loop of
`numpy_loop.py`, timed in one run (medians over repeats; the ratio is what to read).

    .venv/bin/python benches/python/bench_simulate.py
"""

from __future__ import annotations

import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import leader_follower as lf  # noqa: E402
from numpy_loop import simulate_numpy  # noqa: E402


def median_secs(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    # They agree before they are compared.
    ours, theirs = lf.simulate("experiment1", noise=False), simulate_numpy("experiment1")
    worst = max(np.abs(getattr(ours, k) - theirs[k]).max() for k in ("leader", "follower", "errors", "u_follower"))
    for fn in (lambda: lf.simulate("experiment1"), lambda: lf.simulate("experiment1", noise=False), lambda: simulate_numpy()):
        fn()  # warm up
    rows = [
        ("lf.simulate('experiment1') (noise on)", median_secs(lambda: lf.simulate("experiment1"), 300)),
        ("lf.simulate('experiment1', noise=False)", median_secs(lambda: lf.simulate("experiment1", noise=False), 300)),
        ("pure-numpy loop, noise-free (baseline)", median_secs(simulate_numpy, 15)),
    ]
    print(f"python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}")
    print(f"max |Rust - numpy| over states, errors and commands: {worst:.2e}")
    print(f"{'':44} {'median':>12}")
    for name, secs in rows:
        print(f"{name:44} {secs * 1e6:>9.1f} µs")
    print(f"numpy loop / lf.simulate (noise-free): {rows[2][1] / rows[1][1]:.0f}x")
    print(f"numpy loop / lf.simulate (noise on):   {rows[2][1] / rows[0][1]:.0f}x")


if __name__ == "__main__":
    main()
