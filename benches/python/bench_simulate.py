"""From Python: `lf.simulate("experiment1")` per call against the Rust run it wraps
(`examples/simulate_timing.rs`, `lf_sim::simulate` in a process of its own, run from here) and
against the pure-numpy loop of `numpy_loop.py`, timed in one run (medians over repeats; the
ratios are what to read). `lf.simulate` builds its arrays when they are first read: the call
is timed alone, and with every array read.

    .venv/bin/python benches/python/bench_simulate.py
"""

from __future__ import annotations

import json
import platform
import subprocess
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import leader_follower as lf  # noqa: E402
from leader_follower._run import ARRAYS3  # noqa: E402
from numpy_loop import simulate_numpy  # noqa: E402


def median_secs(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


ROOT = Path(__file__).resolve().parents[2]


def rust_run_us(repeats: int) -> dict[str, float]:
    """Medians (µs) of `lf_sim::simulate` of experiment 1, noise on and off, in Rust."""
    out = subprocess.run(
        ["cargo", "run", "--release", "-q", "--example", "simulate_timing", str(repeats)],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def read_all(run: lf.Run) -> None:
    for name in ARRAYS3 + ("wheels_leader", "wheels_follower", "saturated", "errors_true", "summary", "poses"):
        getattr(run, name)


def main() -> None:
    # They agree before they are compared.
    ours, theirs = lf.simulate("experiment1", noise=False), simulate_numpy("experiment1")
    worst = max(np.abs(getattr(ours, k) - theirs[k]).max() for k in ("leader", "follower", "errors", "u_follower"))
    for fn in (lambda: lf.simulate("experiment1"), lambda: lf.simulate("experiment1", noise=False), lambda: simulate_numpy()):
        fn()  # warm up
    rust = rust_run_us(300)
    rows = [
        ("lf.simulate('experiment1') (noise on)", median_secs(lambda: lf.simulate("experiment1"), 300)),
        ("lf.simulate('experiment1', noise=False)", median_secs(lambda: lf.simulate("experiment1", noise=False), 300)),
        ("pure-numpy loop, noise-free (baseline)", median_secs(simulate_numpy, 15)),
        ("lf.simulate(..., noise=False), every array read", median_secs(lambda: read_all(lf.simulate("experiment1", noise=False)), 300)),
        ("Rust lf_sim::simulate, noise on", rust["noise_on_us"] * 1e-6),
        ("Rust lf_sim::simulate, noise off", rust["noise_off_us"] * 1e-6),
    ]
    print(f"python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}")
    print(f"max |Rust - numpy| over states, errors and commands: {worst:.2e}")
    print(f"{'':50} {'median':>12}")
    for name, secs in rows:
        print(f"{name:50} {secs * 1e6:>9.1f} µs")
    print(f"lf.simulate / Rust run (noise on):      {rows[0][1] / rows[4][1]:.2f}x")
    print(f"lf.simulate / Rust run (noise-free):    {rows[1][1] / rows[5][1]:.2f}x")
    print(f"every array read / Rust run (noise-free): {rows[3][1] / rows[5][1]:.2f}x")
    print(f"numpy loop / lf.simulate (noise-free): {rows[2][1] / rows[1][1]:.0f}x")
    print(f"numpy loop / lf.simulate (noise on):   {rows[2][1] / rows[0][1]:.0f}x")


if __name__ == "__main__":
    main()
