"""Parameter studies with lf.sweep, the two of the README:

1. Gains: a k_d × k_alpha grid × 100 seeds of experiment 1 (noise on, 120 s), heat maps of
   the mean settling time of e_alpha and of the p95 rigid-body spread (Theorem 2), written to
   docs/gain_sweep.png.
2. Robustness: motion-capture quantization 0 / 5 / 10 mm × delay 0-3 samples × dropouts
   0 / 10 / 20 %, 100 seeds each, 180 s, median and p95 of the Theorem 2 spread over the
   last lap, printed as the README's Markdown table.

    .venv/bin/python examples/python/gain_sweep.py [--out docs/gain_sweep.png]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

import leader_follower as lf  # noqa: E402

K_D = [0.1, 0.2, 0.4, 0.8, 1.6]
K_ALPHA = [0.02, 0.04, 0.07, 0.15, 0.3, 0.6]
SEEDS = range(100)


def gains(out: Path) -> None:
    start = time.perf_counter()
    df = lf.sweep("experiment1", grid={"k_d": K_D, "k_alpha": K_ALPHA}, seeds=SEEDS, duration=120.0)
    secs = time.perf_counter() - start
    by = df.groupby(["k_d", "k_alpha"])
    settle = by.settling_e_alpha.mean().unstack().loc[K_D, K_ALPHA].to_numpy()
    settled = by.settling_e_alpha.apply(lambda s: s.notna().mean()).unstack().loc[K_D, K_ALPHA].to_numpy()
    spread = by.rigid_body_spread_mm.quantile(0.95).unstack().loc[K_D, K_ALPHA].to_numpy()

    fig = Figure(figsize=(12, 4.8), layout="constrained")
    ax1, ax2 = fig.subplots(1, 2)
    for ax, data, title, unit in (
        (ax1, settle, "Mean settling time of the true e_α (|e_α| ≤ 0.05 rad)", "s"),
        (ax2, spread, "p95 rigid-body spread over the last lap (Theorem 2)", "mm"),
    ):
        cmap = matplotlib.colormaps["viridis"].copy()
        cmap.set_bad("0.8")  # never settled in any run: grey
        im = ax.imshow(np.ma.masked_invalid(data), origin="lower", cmap=cmap, aspect="auto")
        fig.colorbar(im, ax=ax, label=unit)
        ax.set_xticks(range(len(K_ALPHA)), [str(k) for k in K_ALPHA])
        ax.set_yticks(range(len(K_D)), [str(k) for k in K_D])
        ax.set(xlabel="k_α [1/s]", ylabel="k_d [1/s]", title=title)
        for i in range(len(K_D)):
            for j in range(len(K_ALPHA)):
                v = data[i, j]
                label = "never" if np.isnan(v) else f"{v:.1f}"
                if ax is ax1 and settled[i, j] < 1:
                    label += f"\n{settled[i, j]:.0%} settle"
                # Dark text on the bright end of the colour map (and on grey), light on the dark.
                dark = np.isnan(v) or im.norm(v) > 0.6
                ax.text(j, i, label, ha="center", va="center", fontsize=7, color="k" if dark else "w")
    fig.suptitle(f"experiment 1, noise on, 120 s: {len(df):,} runs ({len(K_D)} × {len(K_ALPHA)} gains × {len(SEEDS)} seeds) in {secs:.2f} s")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"{out}: {len(df)} runs in {secs:.2f} s")


def robustness() -> None:
    grid = {"quantum": [0.0, 0.005, 0.01], "delay_samples": [0, 1, 2, 3], "dropout_probability": [0.0, 0.1, 0.2]}
    # 180 s: the last lap (160-180 s) is past the transient (exp(-0.07 t) < 2e-5), so the
    # spread is what the measurements leave.
    df = lf.sweep("experiment1", grid=grid, seeds=SEEDS, duration=180.0)
    stats = df.groupby(list(grid)).rigid_body_spread_mm.agg(median="median", p95=lambda s: s.quantile(0.95))
    stopped = df.groupby(list(grid)).stopped.sum()
    print("\n| quantum | delay | dropouts | median spread, mm | p95 spread, mm |")
    print("|---|---|---|---|---|")
    for (q, d, p), row in stats.iterrows():
        note = f" ({stopped[(q, d, p)]} stopped)" if stopped[(q, d, p)] else ""
        print(f"| {q * 1000:.0f} mm | {d} | {p:.0%} | {row['median']:.1f} | {row['p95']:.1f}{note} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[2] / "docs" / "gain_sweep.png")
    args = parser.parse_args()
    gains(args.out)
    robustness()


if __name__ == "__main__":
    main()
