"""Prints the medians of the last `cargo bench` run (criterion's estimates.json) with each
group's ratios against its baseline rows, as Markdown rows for BENCHMARKS.md.

    cargo bench --bench control_step --bench simulate && python3 benches/report.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "target" / "criterion"


def fmt(ns: float) -> str:
    return f"{ns:.1f} ns" if ns < 1e3 else f"{ns / 1e3:.2f} µs" if ns < 1e6 else f"{ns / 1e6:.2f} ms"


def main() -> int:
    if not ROOT.is_dir():
        print(f"no criterion results under {ROOT}; run cargo bench first", file=sys.stderr)
        return 1
    for group in sorted(p for p in ROOT.iterdir() if p.is_dir() and p.name != "report"):
        rows = {}
        for bench in sorted(p for p in group.iterdir() if (p / "new" / "estimates.json").exists()):
            est = json.loads((bench / "new" / "estimates.json").read_text())
            rows[bench.name] = est["median"]["point_estimate"]
        baselines = {k: v for k, v in rows.items() if k.startswith("baseline")}
        print(f"\n| {group.name} | median | " + " | ".join(f"× vs {b}" for b in baselines) + " |")
        print("|---|---|" + "---|" * len(baselines))
        for name, ns in rows.items():
            ratios = " | ".join(f"{base / ns:.2f}" for base in baselines.values())
            print(f"| {name} | {fmt(ns)} | {ratios} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
