"""The paper's figures: ``paper_figure(run)`` draws the four panels of Fig. 5 / Fig. 6 for a
pair; ``formation_figure(run)`` draws a formation of N robots."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ._run import Run

LEADER = "tab:red"
FOLLOWER = "tab:blue"


def _robot(ax, pose, footprint, color, label=None) -> None:
    """An oriented rectangle of the robot's footprint with a heading tick."""
    from matplotlib.patches import Polygon

    x, y, th = pose
    length, width = footprint
    c, s = np.cos(th), np.sin(th)
    corners = np.array([[length / 2, width / 2], [-length / 2, width / 2], [-length / 2, -width / 2], [length / 2, -width / 2]])
    world = corners @ np.array([[c, s], [-s, c]]) + [x, y]
    ax.add_patch(Polygon(world, closed=True, fill=False, edgecolor=color, linewidth=1.2, label=label))
    ax.plot([x, x + 0.6 * length * c], [y, y + 0.6 * length * s], color=color, linewidth=1.2)


def _wrapped(theta: np.ndarray) -> np.ndarray:
    """θ wrapped to (−π, π], with NaN where it jumps so that no vertical line is drawn."""
    w = np.pi - np.mod(np.pi - theta, 2 * np.pi)
    jumps = np.abs(np.diff(w)) > np.pi
    w = w.copy()
    w[1:][jumps] = np.nan
    return w


def paper_figure(run: "Run", *, instants: int = 4) -> "Figure":
    """The four panels of the paper's Fig. 5 / Fig. 6 for a run: (a) both trajectories in the
    plane with the robots drawn as oriented rectangles of their real footprint at ``instants``
    times (leader red, follower blue, the desired follower position marked ×); (b) x, y, θ of
    both robots against time; (c) the errors e_d, e_α, e_θ; (d) both robots' control inputs.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 9), layout="constrained")
    (ax_a, ax_b), (ax_c, ax_d) = fig.subplots(2, 2)
    t, L, F = run.t, run.leader, run.follower

    ax_a.plot(run.leader_target[:, 0], run.leader_target[:, 1], color="0.6", linestyle=":", linewidth=1, label="leader reference")
    ax_a.plot(L[:, 0], L[:, 1], color=LEADER, label="leader")
    ax_a.plot(F[:, 0], F[:, 1], color=FOLLOWER, label="follower")
    if len(t):
        # The start, then instants spread over the second half (after convergence); evenly
        # spaced instants would fall on the same point of a periodic path.
        later = np.linspace((len(t) - 1) / 2, len(t) - 1, max(instants - 1, 1)).round().astype(int)
        for i, k in enumerate([0, *later][:instants]):
            _robot(ax_a, L[k], run.footprint, LEADER)
            _robot(ax_a, F[k], run.footprint, FOLLOWER)
            ax_a.plot(*run.follower_desired[k, :2], marker="x", color="k", markersize=7, label="desired follower" if i == 0 else None)
    ax_a.set(xlabel="x [m]", ylabel="y [m]", title="(a) Trajectories in the plane", aspect="equal")
    ax_a.legend(loc="upper right", fontsize=7, framealpha=0.85)
    if len(t):
        ks = [0, *later][:instants]
        _label_instants(ax_a, [tuple(L[k, :2]) for k in ks], [f"t={t[k]:.0f} s" for k in ks])

    for i, (name, unit) in enumerate((("x", "m"), ("y", "m"), ("θ", "rad"))):
        style = ("-", "--", ":")[i]
        lv, fv = L[:, i], F[:, i]
        if i == 2:
            # Headings integrate continuously; shown wrapped to (−π, π], broken at each wrap.
            lv, fv = _wrapped(lv), _wrapped(fv)
        ax_b.plot(t, lv, color=LEADER, linestyle=style, label=f"{name}_L [{unit}]")
        ax_b.plot(t, fv, color=FOLLOWER, linestyle=style, label=f"{name}_F [{unit}]")
    ax_b.set(xlabel="t [s]", title="(b) States x_i, y_i, θ_i (θ wrapped)")
    ax_b.legend(loc="best", fontsize=8, ncol=3)

    for i, (label, color) in enumerate((("e_d [m]", "tab:green"), ("e_α [rad]", "tab:purple"), ("e_θ [rad]", "tab:orange"))):
        ax_c.plot(t, run.errors[:, i], color=color, label=label)
    ax_c.axhline(0.0, color="0.5", linewidth=0.8)
    ax_c.set(xlabel="t [s]", title="(c) Errors")
    ax_c.legend(loc="best", fontsize=8)

    for i, (name, style) in enumerate((("v_x", "-"), ("v_y", "--"), ("ω", ":"))):
        ax_d.plot(t, run.u_leader[:, i], color=LEADER, linestyle=style, label=f"{name},L")
        ax_d.plot(t, run.u_follower[:, i], color=FOLLOWER, linestyle=style, label=f"{name},F")
    ax_d.set(xlabel="t [s]", ylabel="[m/s], [rad/s]", title="(d) Control inputs")
    ax_d.legend(loc="best", fontsize=8, ncol=3)

    mode = "noise on" if not np.array_equal(run.measured_leader, run.leader) else "noise off"
    fig.suptitle(f"{run.name} ({mode}, seed {run.seed})")
    return fig


def closest_approach(poses: np.ndarray, max_pairs: int = 50_000_000) -> tuple[np.ndarray, np.ndarray]:
    """Per sample the smallest distance between any two robots, from (samples, N, 3) poses:
    returns the sample indices used and the distances. Past ``max_pairs`` pair evaluations the
    samples are thinned evenly (the first and last kept)."""
    s, n = poses.shape[:2]
    step = max(1, int(np.ceil(s * n * n / max_pairs)))
    ks = np.unique(np.r_[np.arange(0, s, step), s - 1]) if s else np.arange(0)
    xy = poses[ks, :, :2]
    d = np.linalg.norm(xy[:, :, None, :] - xy[:, None, :, :], axis=-1)
    d[:, np.arange(n), np.arange(n)] = np.inf
    return ks, d.reshape(len(ks), -1).min(axis=1)


def _label_instants(ax, points: list[tuple[float, float]], texts: list[str]) -> None:
    """Time labels beside ``points`` that do not overlap: each is placed above and right of its
    point, and moved up a line while it would touch a label placed before it (display space,
    so after the axes' limits are final)."""
    ax.figure.draw_without_rendering()
    placed: list[tuple[float, float]] = []
    for (x, y), text in zip(points, texts):
        px, py = ax.transData.transform((x, y))
        dy = 6.0
        while any(abs(px - qx) < 48 and abs(py + dy - qy) < 11 for qx, qy in placed):
            dy += 11.0
        placed.append((px, py + dy))
        ax.annotate(text, (x, y), textcoords="offset pixels", xytext=(6, dy), fontsize=8,
                    bbox={"boxstyle": "round,pad=0.15", "facecolor": "white", "edgecolor": "none", "alpha": 0.7})


def _rolling_rms(v: np.ndarray, window: int) -> np.ndarray:
    """The RMS of ``v`` over a centred window of ``window`` samples (shorter at the ends)."""
    if window <= 1 or len(v) == 0:
        return np.abs(v)
    sq = np.concatenate([[0.0], np.cumsum(np.nan_to_num(v) ** 2)])
    half = window // 2
    lo = np.clip(np.arange(len(v)) - half, 0, len(v))
    hi = np.clip(np.arange(len(v)) + half + 1, 0, len(v))
    return np.sqrt((sq[hi] - sq[lo]) / (hi - lo))


#: Beyond this many edges the error panels show a band over all of them and name the worst few.
NAMED_EDGES = 10

#: How many of the worst edges a band names.
WORST_NAMED = 4


def formation_figure(run, *, instants: int = 4, rms_secs: float = 2.0) -> "Figure":
    """A formation run of N robots in four panels: (a) every robot's trajectory in the plane,
    with the tree (a line from each follower to its parent) and the robots' footprints drawn
    at ``instants`` times; (b) each follower's |e_d| and (c) its angular error
    sqrt(e_α² + e_θ²) against time, log scale, as an RMS over ``rms_secs`` with the raw
    trace faint behind; (d) the closest approach of any two robots per sample, its minimum
    marked. Up to ten edges each robot and edge has its own colour (leader red); beyond, the
    error panels show the band of all edges (min to max of the RMS) and name the four worst
    (largest RMS over the last quarter), and the plane draws the others grey. Works for a
    two-robot ``Run`` too."""
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    names, follows = list(run.names), list(run.follows)
    poses, t, n = run.poses, run.t, len(run.names)
    errors = run.errors if run.errors.ndim == 3 else run.errors[:, None, :]
    index = {name: i for i, name in enumerate(names)}
    period = float(t[1] - t[0]) if len(t) > 1 else 1.0
    window = max(1, int(round(rms_secs / period)))
    dist = np.abs(errors[:, :, 0])
    ang = np.hypot(errors[:, :, 1], errors[:, :, 2])
    dist_rms = np.stack([_rolling_rms(dist[:, j], window) for j in range(n - 1)], axis=1) if n > 1 else dist
    ang_rms = np.stack([_rolling_rms(ang[:, j], window) for j in range(n - 1)], axis=1) if n > 1 else ang
    banded = n - 1 > NAMED_EDGES
    if banded:
        tail = slice(3 * len(t) // 4, None)
        score = np.nanmean(dist_rms[tail], axis=0) / max(np.nanmax(dist_rms[tail]), 1e-12) + np.nanmean(ang_rms[tail], axis=0) / max(np.nanmax(ang_rms[tail]), 1e-12)
        named = [int(j) + 1 for j in np.argsort(-score)[:WORST_NAMED]]
    else:
        named = list(range(1, n))
    # Qualitative colours, red kept for the leader: tab10 without its red, then tab20's.
    palette = [c for k, c in enumerate(colormaps["tab10"].colors) if k != 3] + list(colormaps["tab20"].colors[1::2])
    color = {0: LEADER, **{i: palette[k % len(palette)] for k, i in enumerate(named)}}
    grey = "0.75"

    fig = Figure(figsize=(12, 9), layout="constrained")
    (ax_a, ax_b), (ax_c, ax_d) = fig.subplots(2, 2)
    ax_a.plot(run.leader_target[:, 0], run.leader_target[:, 1], color="0.6", linestyle=":", linewidth=1, label="leader reference")
    order = [i for i in range(1, n) if i not in color] + [i for i in range(1, n) if i in color] + [0]
    for i in order:
        c = color.get(i, grey)
        ax_a.plot(poses[:, i, 0], poses[:, i, 1], color=c, linewidth=1.4 if i == 0 else 0.9, label=names[i] if i in color else None)
    if banded:
        ax_a.plot([], [], color=grey, linewidth=0.9, label=f"the other {n - 1 - len(named)} robots")
    if len(t):
        # The start, then instants over the second half at fractions that a periodic path of
        # a whole number of laps does not bring back to one place.
        later = (np.linspace(0.55, 0.95, max(instants - 1, 1)) * (len(t) - 1)).round().astype(int)
        ks = [0, *later][:instants]
        for k in ks:
            for i in range(1, n):
                p = index[follows[i]]
                ax_a.plot(poses[k, [p, i], 0], poses[k, [p, i], 1], color="0.25", linewidth=0.7)
            for i in range(n):
                _robot(ax_a, poses[k, i], run.footprint, color.get(i, grey))
    ax_a.set(xlabel="x [m]", ylabel="y [m]", title=f"(a) {n} robots in the plane, the tree at {instants} instants", aspect="equal")
    handles, labels = ax_a.get_legend_handles_labels()
    first = [labels.index(x) for x in ("leader reference", names[0]) if x in labels]
    keep = first + [k for k in range(len(labels)) if k not in first]
    ax_a.legend([handles[k] for k in keep], [labels[k] for k in keep], loc="best", fontsize=7, framealpha=0.85, ncol=2 if len(color) > 6 else 1)
    if len(t):
        _label_instants(ax_a, [tuple(poses[k, 0, :2]) for k in ks], [f"t={t[k]:.0f} s" for k in ks])

    def positive(v: np.ndarray) -> np.ndarray:
        # A measured error of (nearly) 0 on the 5 mm grid has no useful logarithm: a gap.
        return np.where(v > 1e-9, v, np.nan)

    for ax, raw, rms in ((ax_b, dist, dist_rms), (ax_c, ang, ang_rms)):
        if banded:
            ax.fill_between(t, positive(np.nanmin(rms, axis=1)), positive(np.nanmax(rms, axis=1)), color=grey, alpha=0.6, linewidth=0, label=f"all {n - 1} edges (min to max)")
        for i in named:
            j = i - 1
            ax.semilogy(t, positive(raw[:, j]), color=color[i], linewidth=0.5, alpha=0.2)
            ax.semilogy(t, positive(rms[:, j]), color=color[i], linewidth=1.3, label=f"{names[i]} → {follows[i]}")
        ax.set_yscale("log")
        ax.legend(loc="upper right", fontsize=7, ncol=2 if len(named) > 6 else 1)
    which = f"the {len(named)} worst of {n - 1} edges" if banded else "each edge"
    ax_b.set(xlabel="t [s]", ylabel=f"|e_d| [m], {rms_secs:g} s RMS (raw faint)", title=f"(b) Distance error, {which}")
    ax_c.set(xlabel="t [s]", ylabel=f"√(e_α² + e_θ²) [rad], {rms_secs:g} s RMS", title=f"(c) Angular error, {which}")

    ks, closest = closest_approach(poses)
    ax_d.plot(t[ks], closest, color="k", linewidth=1.0, label="closest two robots")
    if len(ks):
        m = int(np.argmin(closest))
        ax_d.plot(t[ks][m], closest[m], marker="o", color="tab:red", label=f"minimum {closest[m]:.3f} m at t = {t[ks][m]:.1f} s")
    ax_d.axhline(run.footprint[0], color="tab:red", linestyle="--", linewidth=0.8, label=f"robot length {run.footprint[0]:.3f} m")
    ax_d.set(xlabel="t [s]", ylabel="[m]", title="(d) Closest approach of any two robots (true poses)")
    ax_d.legend(loc="best", fontsize=8)

    noisy = not np.array_equal(run.measured, run.poses)
    fig.suptitle(f"{run.name}: {n} robots ({'noise on' if noisy else 'noise off'}, seed {run.seed})")
    return fig


def safety_figure(safe, bare, *, separation: float, duration: float | None = None) -> "Figure":
    """The safety filter's effect on one scenario in three panels: (a) the robots' paths in
    the plane without the filter (``bare``) and (b) with it (``safe``), each robot's body drawn
    as a circle of diameter ``separation`` at the sample where the two closest robots of the
    run met (those two bold); (c) the closest approach of any two robots against time for
    both runs, with the separation marked. ``duration`` (s) clips all three to the start."""
    from matplotlib import colormaps
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    fig = Figure(figsize=(12.5, 6.2), layout="constrained")
    mosaic = fig.subplot_mosaic([["a", "c"], ["b", "c"]], width_ratios=[1.5, 1])
    axes = [mosaic["a"], mosaic["b"], mosaic["c"]]
    colours = colormaps["tab10"].colors
    for ax, run, title in ((axes[0], bare, "(a) without the filter"), (axes[1], safe, "(b) with the filter")):
        poses, t = run.poses, run.t
        end = len(t) if duration is None else int(np.searchsorted(t, duration, side="right"))
        ks, d = closest_approach(poses[:end])
        k = int(ks[np.argmin(d)])
        xy = poses[k, :, :2]
        pair = np.linalg.norm(xy[:, None] - xy[None], axis=-1) + np.diag(np.full(len(xy), np.inf))
        i, j = np.unravel_index(np.argmin(pair), pair.shape)
        for r, name in enumerate(run.names):
            c = colours[r % len(colours)]
            ax.plot(poses[:end, r, 0], poses[:end, r, 1], color=c, linewidth=1.3, label=name)
            ax.plot(*poses[0, r, :2], "o", color=c, markersize=4)
            ax.add_patch(Circle(tuple(poses[k, r, :2]), separation / 2, fill=False, edgecolor=c,
                                linewidth=1.6 if r in (i, j) else 0.6, linestyle="-" if r in (i, j) else ":"))
        ax.set_title(f"{title}: closest {pair[i, j] * 100:.1f} cm at t = {t[k]:.1f} s", fontsize=10)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
    lim = [min(a.get_xlim()[0] for a in axes[:2]), max(a.get_xlim()[1] for a in axes[:2])]
    ylim = [min(a.get_ylim()[0] for a in axes[:2]), max(a.get_ylim()[1] for a in axes[:2])]
    for ax in axes[:2]:
        ax.set_xlim(lim)
        ax.set_ylim(ylim)
    ax = axes[2]
    for run, label, c in ((bare, "without", "tab:red"), (safe, "with", "tab:blue")):
        end = len(run.t) if duration is None else int(np.searchsorted(run.t, duration, side="right"))
        ks, d = closest_approach(run.poses[:end])
        ax.plot(run.t[ks], d, color=c, label=f"{label} the filter")
    ax.axhline(separation, color="k", linestyle="--", linewidth=1, label=f"separation {separation} m")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("closest approach, any two robots [m]")
    ax.set_title("(c) closest approach (true poses)", fontsize=10)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig
