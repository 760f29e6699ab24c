"""`lf.simulate` of a 10,000-robot lattice from Python, what a user runs, against the step it
wraps, measured in the same script: `examples/formation_scaling.rs` (its step alone, and the
whole of `lf run --no-mcap`, for N = 10,000) and then `lf.simulate(lf.Formation.lattice(100,
100, 0.4))` (513 samples, noise on), the medians of 5 calls. Prints both rates and the ratio.

    .venv/bin/python benches/python/bench_large.py
"""

from __future__ import annotations

import json
import statistics
import subprocess
import time
from pathlib import Path

import leader_follower as lf

ROOT = Path(__file__).resolve().parents[2]


def lf_simulate_secs(calls: int) -> list[float]:
    """Seconds of each of `calls` calls of `lf.simulate` of the lattice, after one to warm up."""
    scenario = lf.Formation.lattice(100, 100, 0.4)
    lf.simulate(scenario)  # warm: the scenario's validation, the first faults
    secs = []
    for _ in range(calls):
        t0 = time.perf_counter()
        run = lf.simulate(scenario)
        secs.append(time.perf_counter() - t0)
        del run
    return secs


def main() -> None:
    out = subprocess.run(["cargo", "run", "-q", "--release", "--example", "formation_scaling", "10000"],
                         cwd=ROOT, check=True, capture_output=True, text=True).stdout
    rust = json.loads(out.strip().splitlines()[-1])
    secs = lf_simulate_secs(5)
    rate = 10_000 * 513 / statistics.median(secs)
    step = rust["step_robot_samples_per_s"]
    print(f"step alone (Rust, a part): {step:.3g} robot-samples/s; lf run --no-mcap per sample: {rust['whole_robot_samples_per_s']:.3g} ({rust['whole_over_step']:.2f} of the step)")
    print(f"lf.simulate, 10,000 robots, 513 samples: median {statistics.median(secs):.3f} s a call, {rate:.3g} robot-samples/s, {rate / step:.2f} of the step")


if __name__ == "__main__":
    main()
