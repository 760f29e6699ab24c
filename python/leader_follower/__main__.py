"""``python -m leader_follower plot <scenario|run.mcap> -o fig.png``: the paper's figure for a
pair of robots, the formation figure for more."""

from __future__ import annotations

import argparse
import sys

from . import plot
from ._mcap import read_mcap
from ._run import simulate


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m leader_follower", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("plot", help="draw the four-panel figure of a scenario or an MCAP log (the paper's for a pair)")
    p.add_argument("source", help="built-in scenario name, scenario .toml, or a .mcap written by lf run")
    p.add_argument("-o", "--output", required=True, help="image file to write (.png, .pdf, .svg)")
    p.add_argument("--no-noise", action="store_true", help="measure the true poses (scenarios only)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (scenarios only)")
    p.add_argument("--duration", type=float, default=None, help="simulated time, s (scenarios only)")
    p.add_argument("--safety", action="store_true",
                   help="for a scenario with [safety]: the paths with and without the filter and the closest approach of both")
    args = parser.parse_args(argv)
    try:
        if args.safety:
            if args.source.endswith(".mcap"):
                raise ValueError("--safety runs the scenario twice: give a scenario, not an .mcap")
            options = dict(noise=not args.no_noise, seed=args.seed, duration=args.duration)
            safe = simulate(args.source, **options)
            if "safety" not in safe.summary:
                raise ValueError(f"{args.source} has no [safety] to compare")
            bare = simulate(args.source, safety=False, **options)
            figure = plot.safety_figure(safe, bare, separation=safe.summary["safety"]["separation_m"])
            figure.savefig(args.output, dpi=120)
            print(args.output)
            return 0
        if args.source.endswith(".mcap"):
            run = read_mcap(args.source)
        else:
            run = simulate(args.source, noise=not args.no_noise, seed=args.seed, duration=args.duration)
        figure = plot.formation_figure if len(run.names) > 2 else plot.paper_figure
        figure(run).savefig(args.output, dpi=120)
    except (ValueError, OSError) as e:
        print(f"leader_follower: {e}", file=sys.stderr)
        return 2
    print(args.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
