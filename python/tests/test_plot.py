"""The paper's figure: four panels with the run's data, written as PNG."""

from __future__ import annotations

import subprocess
import sys

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402

import leader_follower as lf  # noqa: E402


def test_paper_figure_has_four_panels_with_the_runs_data(tmp_path):
    run = lf.simulate("experiment1", noise=False)
    fig = lf.plot.paper_figure(run)
    axes = fig.get_axes()
    assert len(axes) == 4
    for ax in axes:
        full = [line for line in ax.get_lines() if len(line.get_xdata()) == len(run)]
        assert len(full) >= 3, ax.get_title()
    # (c) holds the three errors exactly.
    errors = [line for line in axes[2].get_lines() if len(line.get_xdata()) == len(run)]
    for i, line in enumerate(errors):
        assert (line.get_ydata() == run.errors[:, i]).all()
    # (a) draws 4 instants × 2 robots as rectangles.
    assert len(axes[0].patches) == 8
    out = tmp_path / "fig.png"
    fig.savefig(out)
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000


def test_module_cli_plots_scenarios_and_logs(tmp_path, cli_mcap):
    out = tmp_path / "a.png"
    done = subprocess.run([sys.executable, "-m", "leader_follower", "plot", "experiment2", "-o", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert out.read_bytes()[:4] == b"\x89PNG"
    log = cli_mcap("experiment1", "--duration", "20")
    out2 = tmp_path / "b.png"
    done = subprocess.run([sys.executable, "-m", "leader_follower", "plot", str(log), "-o", str(out2)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    bad = subprocess.run([sys.executable, "-m", "leader_follower", "plot", "nope", "-o", str(out2)], capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown scenario 'nope'" in bad.stderr


def test_formation_figure_draws_every_robot_and_edge(tmp_path):
    run = lf.simulate("wedge5", noise=False, duration=30.0)
    fig = lf.plot.formation_figure(run)
    ax_a, ax_b, ax_c, ax_d = fig.get_axes()
    # (a): a trajectory per robot; at 4 instants a footprint per robot and a line per edge.
    full = [line for line in ax_a.get_lines() if len(line.get_xdata()) == len(run)]
    assert len(full) == 1 + 5  # the leader's reference and the five robots
    assert len(ax_a.patches) == 4 * 5
    short = [line for line in ax_a.get_lines() if len(line.get_xdata()) == 2]
    edges = [line for line in short if line.get_color() == "0.25"]
    assert len(edges) == 4 * 4 and len(short) == 4 * 4 + 4 * 5  # and a heading tick per body
    # (b) holds each edge's raw |e_d| (faint, exactly where it is not a gap) and its 2 s
    # rolling RMS, each edge in a colour of its own.
    lines = [line for line in ax_b.get_lines() if len(line.get_xdata()) == len(run)]
    assert len(lines) == 2 * 4
    raw, rms = lines[2], lines[3]  # the second edge
    y = np.asarray(raw.get_ydata(), dtype=float)
    shown = ~np.isnan(y)
    assert shown.sum() > len(run) // 2
    assert (y[shown] == np.abs(run.errors[shown, 1, 0])).all()
    window = round(2.0 / 0.117)
    e = np.abs(run.errors[:, 1, 0])
    k = 100
    lo, hi = max(0, k - window // 2), min(len(e), k + window // 2 + 1)
    assert np.isclose(np.asarray(rms.get_ydata(), dtype=float)[k], np.sqrt(np.mean(e[lo:hi] ** 2)), rtol=1e-12)
    colours = {tuple(np.round(matplotlib.colors.to_rgba(line.get_color()), 6)) for line in lines}
    assert len(colours) == 4
    # (d): the closest approach, its minimum that of the summary (true poses both).
    ks, closest = lf.plot.closest_approach(run.poses)
    assert np.isclose(closest.min(), run.summary["closest_approach"]["distance_m"], rtol=0, atol=1e-12)
    out = tmp_path / "f.png"
    fig.savefig(out)
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_module_cli_picks_the_formation_figure(tmp_path):
    out = tmp_path / "w.png"
    done = subprocess.run([sys.executable, "-m", "leader_follower", "plot", "chain10", "--duration", "10", "-o", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert out.read_bytes()[:4] == b"\x89PNG"


def test_beyond_ten_edges_a_band_and_the_worst_four_named():
    run = lf.simulate(lf.Formation.lattice(4, 4, 0.4, duration=10.0))
    fig = lf.plot.formation_figure(run)
    ax_a, ax_b, ax_c, ax_d = fig.get_axes()
    for ax in (ax_b, ax_c):
        labels = ax.get_legend_handles_labels()[1]
        assert labels[0] == "all 15 edges (min to max)" and len(labels) == 1 + lf.plot.WORST_NAMED
        assert len(ax.collections) == 1  # the band
    # The plane: every robot drawn, the others grey and said so in the legend.
    labels = [text.get_text() for text in ax_a.get_legend().get_texts()]
    assert labels[:2] == ["leader reference", "leader"] and labels[-1] == "the other 11 robots"
    assert len(labels) == 2 + lf.plot.WORST_NAMED + 1


def test_the_safety_figure_of_swap4_draws_both_runs_and_the_module_cli_refuses_a_scenario_without_safety(tmp_path):
    safe = lf.simulate("swap4", duration=12.0)
    bare = lf.simulate("swap4", duration=12.0, safety=False)
    fig = lf.plot.safety_figure(safe, bare, separation=0.3)
    axes = {ax.get_label(): ax for ax in fig.get_axes()}
    ax_a, ax_b, ax_c = axes["a"], axes["b"], axes["c"]
    # A path a robot in each plane, and the two closest approaches against time.
    assert len(ax_a.get_lines()) == len(ax_b.get_lines()) == 2 * len(safe.names)
    (without, with_, sep) = ax_c.get_lines()
    assert np.min(without.get_ydata()) < 0.03 and np.min(with_.get_ydata()) >= 0.298
    assert np.allclose(sep.get_ydata(), 0.3)
    assert "closest 1." in ax_a.get_title() or "closest 0." in ax_a.get_title()
    out = tmp_path / "s.png"
    done = subprocess.run([sys.executable, "-m", "leader_follower", "plot", "swap4", "--safety", "--duration", "8", "-o", str(out)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert out.read_bytes()[:4] == b"\x89PNG"
    done = subprocess.run([sys.executable, "-m", "leader_follower", "plot", "experiment1", "--safety", "-o", str(out)], capture_output=True, text=True)
    assert done.returncode == 2 and "experiment1 has no [safety] to compare" in done.stderr
