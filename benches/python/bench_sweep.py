"""Sweep throughput on this machine, all in one run so that the ratios compare like with like:
the Rust CLI (`lf sweep`), `lf.sweep` metrics-only, `keep=("errors",)`, and Dask on a 2-worker
LocalCluster against the local run. Noisy experiment 1 (513 samples a run). Medians of
`REPEATS` timings; prints a Markdown table for BENCHMARKS.md.

    .venv/bin/python benches/python/bench_sweep.py
"""

from __future__ import annotations

import statistics
import subprocess
import time
from pathlib import Path

import leader_follower as lf

ROOT = Path(__file__).resolve().parents[2]
LF = ROOT / "target" / "release" / "lf"
REPEATS = 5
RUNS = 2_000
DASK_RUNS = 20_000


def median_secs(f, repeats: int = REPEATS) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "lf-cli", "--bin", "lf"], cwd=ROOT, check=True)
    lf.sweep("experiment1", seeds=range(200))  # warm up the extension
    cli = median_secs(lambda: subprocess.run([str(LF), "sweep", "experiment1", "--seeds", f"0..{RUNS}", "--out", "/dev/null"], check=True, capture_output=True))
    metrics = median_secs(lambda: lf.sweep("experiment1", seeds=range(RUNS)))
    errors = median_secs(lambda: lf.sweep("experiment1", seeds=range(RUNS), keep=("errors",)))
    local_big = median_secs(lambda: lf.sweep("experiment1", seeds=range(DASK_RUNS)), repeats=3)
    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1", dashboard_address=None) as cluster, Client(cluster) as client:
        lf.sweep("experiment1", seeds=range(1000), client=client)  # warm the workers
        dask = median_secs(lambda: lf.sweep("experiment1", seeds=range(DASK_RUNS), client=client, chunk_size=500), repeats=3)
    rows = [
        ("`lf sweep` (Rust CLI), 2,000 runs", RUNS / cli, "baseline"),
        ("`lf.sweep`, metrics only, 2,000 runs", RUNS / metrics, f"{cli / metrics:.0%} of the CLI"),
        ('`lf.sweep(keep=("errors",))`, 2,000 runs', RUNS / errors, f"{metrics / errors:.0%} of metrics-only"),
        ("`lf.sweep`, metrics only, 20,000 runs", DASK_RUNS / local_big, "baseline for Dask"),
        ("`lf.sweep(client=…)`, 2-worker LocalCluster, 20,000 runs", DASK_RUNS / dask, f"{local_big / dask:.0%} of local"),
    ]
    print("| what | runs/s (median) | ratio |\n|---|---|---|")
    for what, rate, ratio in rows:
        print(f"| {what} | {rate:,.0f} | {ratio} |")


if __name__ == "__main__":
    main()
