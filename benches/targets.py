"""The performance targets of BENCHMARKS.md ("Targets"), measured in one run: each figure beside
the baseline it is compared with, medians of `REPEATS` runs (ranges beside them), and the floor
of what one robot-sample and one follower law must compute at what this core does a second
(`examples/flops_floor.rs`). Prints a Markdown table for BENCHMARKS.md. Takes about ten minutes;
run it on an otherwise idle machine.

    .venv/bin/python benches/targets.py     # after scripts/check.sh (the Python rows need it)
    python3 benches/targets.py --no-python  # the Rust rows only
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RELEASE = ROOT / "target" / "release"
REPEATS = 5
SWEEP_RUNS = 2_000

# Operations of one robot-sample of the lattice and of one follower law, counted from the code
# they run (BENCHMARKS.md, "Formations", the floor): additions and multiplications, divisions
# and square roots. The law computes both headings' `sincos` (~52 operations each); the
# lattice's step keeps the parent's.
ROBOT_SAMPLE_OPS = (316, 6)
LAW_OPS = (221, 3)


def cargo(*args: str) -> str:
    done = subprocess.run(["cargo", *args], cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"cargo {' '.join(args)} failed:\n{done.stderr}")
    return done.stdout


def criterion_median_ns(group: str, bench: str) -> float:
    est = ROOT / "target" / "criterion" / group / bench / "new" / "estimates.json"
    return json.loads(est.read_text())["median"]["point_estimate"]


def scaling(n: int) -> dict:
    out = subprocess.run([str(RELEASE / "examples" / "formation_scaling"), str(n)], check=True,
                         capture_output=True, text=True).stdout
    return next(json.loads(line) for line in out.splitlines() if f'"n": {n},' in line)


def spread(values: list[float], fmt: str) -> str:
    med = statistics.median(values)
    return f"{med:{fmt}} ({min(values):{fmt}}–{max(values):{fmt}})"


def floor_ns(ops: tuple[int, int], flops: float, divisions: float) -> tuple[float, float]:
    """The arithmetic alone and the divisions alone, ns: the floor lies between the larger of the
    two (they overlap) and their sum."""
    return ops[0] / flops * 1e9, ops[1] / divisions * 1e9


def main() -> None:
    parser = argparse.ArgumentParser(description="The performance targets, each beside its baseline, in one run.")
    parser.add_argument("--no-python", action="store_true", help="leave out lf.simulate and lf.sweep")
    args = parser.parse_args()
    cargo("build", "--release", "-q", "-p", "lf-cli", "--bin", "lf")
    cargo("build", "--release", "-q", "--example", "formation_scaling", "--example", "flops_floor", "--example",
          "control_cost")
    rows = []

    # What this core does a second: the floor's denominators.
    floor = subprocess.run([str(RELEASE / "examples" / "flops_floor")], check=True, capture_output=True,
                           text=True).stdout
    rates = {}
    for line in floor.splitlines():
        m = re.match(r"(baseline \(SSE2\)|AVX2): ([\d.]+) GFLOP/s .*?, ([\d.]+) G divisions/s", line)
        if m:
            rates[m.group(1)] = (float(m.group(2)) * 1e9, float(m.group(3)) * 1e9)
    sse2 = rates["baseline (SSE2)"]

    # The follower law, criterion's fixed inputs and varying ones, against the direct transcription.
    law, direct = [], []
    for _ in range(REPEATS):
        cargo("bench", "-q", "--bench", "control_step", "--", "follower_law/closed_form_f64|follower_law/baseline_direct")
        law.append(criterion_median_ns("follower_law", "closed_form_f64"))
        direct.append(criterion_median_ns("follower_law", "baseline_direct_transcription"))
    varying, varying_direct = [], []
    for _ in range(REPEATS):
        out = subprocess.run([str(RELEASE / "examples" / "control_cost")], check=True, capture_output=True,
                             text=True).stdout
        ns = {line.split()[0]: float(line.split()[1]) for line in out.splitlines() if "ns/call" in line}
        varying.append(ns["closed_form"])
        varying_direct.append(ns["baseline_direct_transcription"])
    # One scalar lane of the SSE2 register: half its rates.
    arith, div = floor_ns(LAW_OPS, sse2[0] / 2, sse2[1] / 2)
    rows.append(("follower law, one edge, f64 (criterion, fixed inputs)", "≤ 25 ns", spread(law, ".1f") + " ns",
                 f"floor {max(arith, div):.0f}–{arith + div:.0f} ns (one lane)", statistics.median(law) <= 25))
    ratios = [d / w for d, w in zip(direct, law)]
    rows.append(("the law against the direct transcription, same run (fixed inputs)", "≥ 1.3×", spread(ratios, ".2f") + "×",
                 "", statistics.median(ratios) >= 1.3))
    ratios = [d / w for d, w in zip(varying_direct, varying)]
    rows.append(("the same, inputs varying (`control_cost`)", "≥ 1.3×", spread(ratios, ".2f") + "×",
                 f"{statistics.median(varying):.1f} ns against {statistics.median(varying_direct):.1f}",
                 statistics.median(ratios) >= 1.3))

    # The step at N = 1,000 with noise, its linearity to 10,000, and lf run's whole against it.
    big = [scaling(10_000) for _ in range(3)]
    thousand = [scaling(1_000) for _ in range(REPEATS)]
    step = [r["step_robot_samples_per_s"] for r in thousand]
    ns = 1e9 / statistics.median(step)
    arith, div = floor_ns(ROBOT_SAMPLE_OPS, *sse2)
    note = f"{ns:.0f} ns a robot-sample; floor {max(arith, div):.0f}–{arith + div:.0f} ns at SSE2"
    if "AVX2" in rates:
        avx = floor_ns(ROBOT_SAMPLE_OPS, *rates["AVX2"])
        note += f", {max(avx):.0f}–{sum(avx):.0f} at AVX2"
    rows.append(("the step, N = 1,000, noise on, robot-samples/s", "≥ 4e7", spread(step, ".3g"), note,
                 statistics.median(step) >= 4e7))
    per_robot = statistics.median(r["ns_per_robot_sample"] for r in big) / statistics.median(
        r["ns_per_robot_sample"] for r in thousand)
    rows.append(("its cost a robot-sample at N = 10,000 over N = 1,000", "linear", f"{per_robot:.2f}×", "",
                 per_robot <= 1.2))
    whole = [r["whole_over_step"] for r in big]
    rows.append(("`lf run --no-mcap`, N = 10,000, over the step (same run)", "≥ 0.8", spread(whole, ".2f"), "",
                 statistics.median(whole) >= 0.8))

    # Experiment 1 noise-free, the whole run in Rust.
    exp1 = []
    for _ in range(REPEATS):
        cargo("bench", "-q", "--bench", "simulate", "--", "simulate/experiment1_noise_free")
        exp1.append(criterion_median_ns("simulate", "experiment1_noise_free") / 1e3)
    rows.append(("experiment 1, noise-free, the whole run (criterion)", "≤ 50 µs", spread(exp1, ".0f") + " µs", "",
                 statistics.median(exp1) <= 50))

    # Sweeps of noisy experiment 1 on every core, from the CLI.
    sweep = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        subprocess.run([str(RELEASE / "lf"), "sweep", "experiment1", "--seeds", f"0..{SWEEP_RUNS}", "--out",
                        "/dev/null"], check=True, capture_output=True)
        sweep.append(SWEEP_RUNS / (time.perf_counter() - start))
    rows.append((f"`lf sweep experiment1`, {SWEEP_RUNS:,} noisy runs, runs/s", "≥ 20,000", spread(sweep, ",.0f"), "",
                 statistics.median(sweep) >= 20_000))

    if not args.no_python:
        import leader_follower as lf

        lf.sweep("experiment1", seeds=range(200))  # warm the extension
        py = []
        for _ in range(REPEATS):
            start = time.perf_counter()
            lf.sweep("experiment1", seeds=range(SWEEP_RUNS))
            py.append(SWEEP_RUNS / (time.perf_counter() - start))
        rows.append((f"`lf.sweep(\"experiment1\")`, {SWEEP_RUNS:,} runs, runs/s", "≥ 20,000", spread(py, ",.0f"), "",
                     statistics.median(py) >= 20_000))
        sys.path.insert(0, str(ROOT / "benches" / "python"))
        from bench_large import lf_simulate_secs

        calls = lf_simulate_secs(3)
        rate = 10_000 * 513 / statistics.median(calls)
        steps = [r["step_robot_samples_per_s"] for r in big]
        rows.append(("`lf.simulate` of the 10,000-robot lattice over the step", "≥ 0.8",
                     f"{rate / statistics.median(steps):.2f}", f"{statistics.median(calls):.2f} s a call", rate / statistics.median(steps) >= 0.8))

    print("| figure | target | median (range) | beside it | |")
    print("|---|---|---|---|---|")
    for what, target, measured, note, met in rows:
        print(f"| {what} | {target} | {measured} | {note} | {'met' if met else '**not met**'} |")
    core = f"\nThis core: {sse2[0] / 1e9:.1f} GFLOP/s and {sse2[1] / 1e9:.2f} G divisions/s at SSE2"
    if "AVX2" in rates:
        core += f", {rates['AVX2'][0] / 1e9:.1f} and {rates['AVX2'][1] / 1e9:.2f} at AVX2"
    print(core + ".")


if __name__ == "__main__":
    main()
