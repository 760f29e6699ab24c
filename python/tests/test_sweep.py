"""lf.sweep: equal to separate runs, to the CLI's lf sweep, and to itself on a Dask cluster."""

from __future__ import annotations

import math
import subprocess

import numpy as np
import pandas as pd
import pytest

import leader_follower as lf
from conftest import lf_binary

GRID = {"k_d": [0.25, 0.5], "alpha_bar": [0.0, 0.4]}


def summary_value(summary: dict, column: str) -> float:
    """A metric column of lf.sweep from the summary dict of lf.simulate."""
    components = {"e_d": 0, "e_alpha": 1, "e_theta": 2}
    for prefix, key in (("final_", "final_error"), ("settling_", "settling_secs")):
        if column.startswith(prefix) and column[len(prefix):] in components:
            v = summary[key][components[column[len(prefix):]]]
            return math.nan if v is None else v
    if column == "closest_approach_m":
        return summary["closest_approach"]["distance_m"]
    if column == "stopped":
        return summary["stop"] is not None
    v = summary[column]
    return math.nan if v is None else v


def test_every_row_equals_a_separate_run():
    df = lf.sweep("experiment1", grid=GRID, seeds=range(3), duration=30.0)
    assert len(df) == 4 * 3
    assert list(df.columns[:4]) == ["point", "k_d", "alpha_bar", "seed"]
    metrics = [c for c in df.columns if c not in ("point", "k_d", "alpha_bar", "seed", "stop")]
    assert len(metrics) > 12
    for _, row in df.iterrows():
        run = lf.simulate("experiment1", seed=int(row.seed), duration=30.0, k_d=row.k_d, alpha_bar=row.alpha_bar)
        for column in metrics:
            want, got = summary_value(run.summary, column), row[column]
            assert (math.isnan(want) and math.isnan(got)) or want == got, (column, want, got)
    # Input order: points in grid order (first key slowest), seeds within each point.
    assert df.k_d.tolist() == [0.25] * 6 + [0.5] * 6
    assert df.alpha_bar.tolist()[:6] == [0.0] * 3 + [0.4] * 3
    assert df.seed.tolist() == [0, 1, 2] * 4


def test_kept_arrays_are_the_runs_arrays():
    df = lf.sweep("wedge5", points=[{}, {"k_d": 0.8}], seeds=[4], keep=("errors", "poses"), duration=10.0)
    for point, k_d in ((0, None), (1, 0.8)):
        kw = {} if k_d is None else {"k_d": k_d}
        run = lf.simulate("wedge5", seed=4, duration=10.0, **kw)
        np.testing.assert_array_equal(df.errors[point], run.errors)
        np.testing.assert_array_equal(df.poses[point], run.poses)
    assert "worst_final_e_d" in df.columns and "formation_spread_mm" in df.columns
    assert pd.isna(df.k_d[0]) and df.k_d[1] == 0.8  # a point without the key: missing


def test_the_cli_writes_the_same_rows(tmp_path):
    out = tmp_path / "sweep.csv"
    subprocess.run(
        [str(lf_binary()), "sweep", "experiment2", "--set", "k_d=0.25,0.5", "--set", "sigma_xy=0.0,0.002", "--seeds", "0..3", "--duration", "20", "--out", str(out)],
        check=True,
        capture_output=True,
    )
    cli = pd.read_csv(out)
    py = lf.sweep("experiment2", grid={"k_d": [0.25, 0.5], "sigma_xy": [0.0, 0.002]}, seeds=range(3), duration=20.0)
    assert list(cli.columns) == list(py.columns)
    cli["stopped"] = cli["stopped"].astype(bool)
    cli["stop"] = pd.Series([None if pd.isna(v) else v for v in cli["stop"]], dtype=object)
    pd.testing.assert_frame_equal(cli, py, check_dtype=False, rtol=0, atol=0)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"grid": {"k_q": [1.0]}}, r"point 0 \(k_q=1.0\): unknown override 'k_q'"),
        ({"grid": {"k_d": [0.4, -1.0]}}, r"point 1 \(k_d=-1.0\): .*k_d: must be positive and finite \(got -1\)"),
        ({"grid": {"k_d": []}}, r"grid\['k_d'\]: a non-empty list"),
        ({"grid": {"k_d": "0.4"}}, r"grid\['k_d'\]: a non-empty list"),
        ({"grid": {"mode": ["zigzag"]}}, r"point 0 \(mode='zigzag'\): .*unknown mode 'zigzag'"),
        ({"points": []}, r"points: at least one point"),
        ({"seeds": []}, r"seeds: at least one seed"),
        ({"seeds": [-1]}, r"seeds: must be a non-negative integer \(got -1\)"),
        ({"keep": ("nope",)}, r"keep: unknown array 'nope'"),
        ({"grid": {"k_d": [1.0]}, "points": [{}]}, r"give grid= or points=, not both"),
    ],
)
def test_bad_sweeps_raise_value_error(kwargs, message):
    with pytest.raises(ValueError, match=message):
        lf.sweep("experiment1", **kwargs)


def test_the_cli_refuses_bad_fields_values_and_ranges():
    for args, message in (
        (["--set", "k_q=1"], "point 0 (k_q=1): unknown override 'k_q'"),
        (["--set", "k_d=0.4,-1"], "point 1 (k_d=-1): follower.gains.k_d: must be positive and finite (got -1)"),
        (["--set", "k_d"], "--set k_d: expected FIELD=V1,V2,..."),
        (["--seeds", "3..1"], "--seeds 3..1: expected A..B with 0 <= A < B, or one seed"),
    ):
        done = subprocess.run([str(lf_binary()), "sweep", "experiment1", *args], capture_output=True, text=True)
        assert done.returncode == 2, done
        line = done.stderr.strip()
        assert line.count("\n") == 0 and line.startswith(f"lf: {message}"), line


def test_dask_gives_the_local_frame_number_for_number():
    distributed = pytest.importorskip("dask.distributed")
    cluster = distributed.LocalCluster(n_workers=2, processes=True, threads_per_worker=1, host="127.0.0.1", dashboard_address=None)
    try:
        with distributed.Client(cluster) as client:
            kw = dict(grid={"k_d": [0.25, 0.5], "delay_samples": [0, 2]}, seeds=range(40), duration=20.0)
            remote = lf.sweep("experiment1", client=client, chunk_size=25, **kw)
            local = lf.sweep("experiment1", **kw)
            pd.testing.assert_frame_equal(remote, local, rtol=0, atol=0)
            with pytest.raises(TypeError, match="dask.distributed.Client"):
                lf.sweep("experiment1", client=object())
    finally:
        cluster.close()


def test_simulate_many_keeps_what_it_is_asked():
    full = lf.simulate_many("experiment1", seeds=range(3), duration=8.0)
    errors = lf.simulate_many("experiment1", seeds=range(3), duration=8.0, keep=("errors",))
    np.testing.assert_array_equal(errors.errors, full.errors)
    assert set(errors.arrays) == {"errors"}
    metrics = lf.simulate_many("experiment1", seeds=range(3), duration=8.0, keep="metrics")
    assert metrics.arrays == {}
    assert metrics.metrics.final_e_d.tolist() == [s["final_error"][0] for s in full.summaries]
