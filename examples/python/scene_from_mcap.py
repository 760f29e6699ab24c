"""What Foxglove's 3D panel is sent, drawn from above with matplotlib: the `/scene` entities
(SceneUpdate: the reference path, trails, desired positions, the tree's edges, and each robot's
body locked to its frame) placed by the last `/tf` (FrameTransforms), decoded from an MCAP log
with `mcap-protobuf-support`. Not a Foxglove screenshot: a check, by eye, of what the log holds.

    .venv/bin/python examples/python/scene_from_mcap.py [LOG.mcap | SCENARIO] [--out docs/scene_wedge5.png]

With a scenario name (default `wedge5`, 30 s) it runs `lf.simulate(..., mcap=...)` first.
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Circle, FancyArrow, Polygon  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from mcap_protobuf.decoder import DecoderFactory  # noqa: E402

import leader_follower as lf  # noqa: E402

LINE_STRIP, LINE_LOOP, LINE_LIST = 0, 1, 2


def yaw(q) -> float:
    return 2.0 * math.atan2(q.z, q.w)


def compose(frame: tuple[float, float, float], pose) -> tuple[float, float, float]:
    """A primitive's planar pose in its entity's frame, in the world."""
    x, y, th = frame
    px, py = pose.position.x, pose.position.y
    c, s = math.cos(th), math.sin(th)
    return x + c * px - s * py, y + s * px + c * py, th + yaw(pose.orientation)


def color(c, alpha: float | None = None) -> tuple[float, float, float, float]:
    return (c.r, c.g, c.b, c.a if alpha is None else alpha)


def read(path: Path) -> tuple[dict[str, object], dict[str, tuple[float, float, float]], float]:
    """The entities alive at the end (a later entity with the same id replaces one) and the
    frames of the last /tf, with its time."""
    entities: dict[str, object] = {}
    frames: dict[str, tuple[float, float, float]] = {"world": (0.0, 0.0, 0.0)}
    t = 0.0
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(topics=["/scene", "/tf"]):
            if channel.topic == "/scene":
                for e in decoded.entities:
                    entities[e.id] = e
            else:
                t = message.log_time * 1e-9
                for tr in decoded.transforms:
                    frames[tr.child_frame_id] = (tr.translation.x, tr.translation.y, yaw(tr.rotation))
    return entities, frames, t


def draw(path: Path, out: Path, title: str) -> None:
    entities, frames, t = read(path)
    fig = Figure(figsize=(7.5, 6.5), layout="constrained")
    ax = fig.add_subplot()
    for e in entities.values():
        frame = frames.get(e.frame_id, frames["world"])
        for line in e.lines:
            x0, y0, th0 = compose(frame, line.pose)
            c, s = math.cos(th0), math.sin(th0)
            pts = [(x0 + c * p.x - s * p.y, y0 + s * p.x + c * p.y) for p in line.points]
            if line.type == LINE_LIST:
                for a, b in zip(pts[::2], pts[1::2]):
                    ax.plot([a[0], b[0]], [a[1], b[1]], color=color(line.color), lw=1.2)
            elif pts:
                if line.type == LINE_LOOP:
                    pts.append(pts[0])
                ax.plot(*zip(*pts), color=color(line.color), lw=1.0, ls="--")
        for cube in e.cubes:
            x, y, th = compose(frame, cube.pose)
            hx, hy = cube.size.x / 2, cube.size.y / 2
            c, s = math.cos(th), math.sin(th)
            corners = [(x + c * u - s * v, y + s * u + c * v) for u, v in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))]
            ax.add_patch(Polygon(corners, closed=True, fc=color(cube.color), ec=color(cube.color, 1.0)))
        for sphere in e.spheres:
            x, y, _ = compose(frame, sphere.pose)
            ax.add_patch(Circle((x, y), sphere.size.x / 2, fc=color(sphere.color), ec="none"))
        for arrow in e.arrows:
            x, y, th = compose(frame, arrow.pose)
            length = arrow.shaft_length + arrow.head_length
            ax.add_patch(
                FancyArrow(
                    x, y, length * math.cos(th), length * math.sin(th), width=arrow.shaft_diameter,
                    head_width=arrow.head_diameter, head_length=arrow.head_length,
                    length_includes_head=True, color=color(arrow.color),
                )
            )
        for text in e.texts:
            x, y, _ = compose(frame, text.pose)
            ax.annotate(text.text, (x, y), xytext=(4, 6), textcoords="offset points", fontsize=8, color=color(text.color))
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    ax.set_title(f"{title}: the log's /scene and /tf at t = {t:.1f} s\n(drawn with matplotlib, not a Foxglove screenshot)", fontsize=10)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"{out}: {len(entities)} entities, {len(frames) - 1} frames")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("source", nargs="?", default="wedge5", help="an MCAP log, or a scenario to run for 30 s")
    p.add_argument("--out", type=Path, default=Path("docs/scene_wedge5.png"))
    args = p.parse_args()
    if args.source.endswith(".mcap"):
        draw(Path(args.source), args.out, Path(args.source).name)
        return
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "run.mcap"
        lf.simulate(args.source, duration=30.0, mcap=log)
        draw(log, args.out, args.source)


if __name__ == "__main__":
    main()
