"""The paper's figures: ``paper_figure(run)`` draws the four panels of Fig. 5 / Fig. 6."""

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
            ax_a.annotate(f"t={t[k]:.0f} s", L[k, :2], textcoords="offset points", xytext=(6, 6), fontsize=8)
    ax_a.set(xlabel="x [m]", ylabel="y [m]", title="(a) Trajectories in the plane", aspect="equal")
    ax_a.legend(loc="upper right", fontsize=7, framealpha=0.85)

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
