"""A run and a batch behave in a notebook: a short repr that builds nothing, comparison and
hashing that never raise, ``to_pandas`` equal to the CLI's CSV, ``Batch.metrics`` always the
sweep's DataFrame, and a batch's arrays as properties."""

from __future__ import annotations

import subprocess

import numpy as np
import pandas as pd
import pytest

import leader_follower as lf

from conftest import lf_binary


def built(run: object) -> set[str]:
    """The fields a lazily built run holds so far."""
    return {k for k in vars(run) if not k.startswith("_")}


@pytest.mark.parametrize("scenario", ["experiment1", "wedge5"])
def test_the_repr_is_one_line_and_builds_nothing(scenario):
    run = lf.simulate(scenario, noise=False, duration=3.0)
    before = built(run)
    text = repr(run)
    assert built(run) == before, "repr built a field"
    assert "_native" in vars(run)
    robots = 2 if scenario == "experiment1" else 5
    assert text == f"Run(name='{scenario}', seed=0, robots={robots}, samples={len(run.t)})"
    assert "\n" not in text and len(text) < 100


def test_a_stopped_run_says_why_in_its_repr():
    # A formation distance under the too-close stop's: the law refuses once the follower nears.
    run = lf.simulate("experiment1", noise=False, d_bar=0.06, min_distance=0.1)
    assert run.stop is not None
    assert repr(run).endswith(f", stop={run.stop!r})")


def test_runs_and_batches_compare_and_hash_without_raising():
    a = lf.simulate("experiment1", noise=False, duration=2.0)
    b = lf.simulate("experiment1", noise=False, duration=2.0)
    assert a == a and a != b and hash(a) == hash(a)
    assert len({a, b}) == 2
    batch = lf.simulate_many("experiment1", seeds=range(2), duration=1.0)
    assert batch == batch and hash(batch) == hash(batch)
    assert repr(batch).startswith("Batch(name='experiment1', runs=2, samples=")


def test_to_pandas_is_the_cli_csv(cli_csv):
    header, values = cli_csv("experiment1", "--seed", "3", "--duration", "6")
    df = lf.simulate("experiment1", seed=3, duration=6.0).to_pandas()
    assert list(df.columns) == header == lf.CSV_COLUMNS
    np.testing.assert_array_equal(df.to_numpy(), values)


def test_a_formation_to_pandas_is_the_cli_long_csv(tmp_path):
    path = tmp_path / "w.csv"
    subprocess.run(
        [str(lf_binary()), "run", "wedge5", "--seed", "2", "--duration", "4", "--csv", str(path), "--no-mcap"],
        check=True,
        capture_output=True,
    )
    cli = pd.read_csv(path, keep_default_na=False, na_values={c: [""] for c in lf.LONG_CSV_COLUMNS[3:]})
    df = lf.simulate("wedge5", seed=2, duration=4.0).to_pandas()
    assert list(df.columns) == list(cli.columns) == lf.LONG_CSV_COLUMNS
    assert list(df["robot"]) == list(cli["robot"]) and list(df["follows"]) == list(cli["follows"])
    numeric = ["t", *lf.LONG_CSV_COLUMNS[3:]]
    np.testing.assert_array_equal(df[numeric].to_numpy(dtype=float), cli[numeric].to_numpy(dtype=float))


@pytest.mark.parametrize(("scenario", "duration"), [("experiment1", 6.0), ("wedge5", 4.0), ("swap4", 8.0)])
def test_batch_metrics_are_the_sweeps_whatever_is_kept(scenario, duration):
    seeds = range(3)
    every = lf.simulate_many(scenario, seeds=seeds, duration=duration).metrics
    only = lf.simulate_many(scenario, seeds=seeds, duration=duration, keep="metrics").metrics
    swept = lf.sweep(scenario, points=[{}], seeds=seeds, duration=duration)
    assert isinstance(every, pd.DataFrame)
    pd.testing.assert_frame_equal(every, only)
    pd.testing.assert_frame_equal(every, swept)
    if scenario == "swap4":
        assert {"safety_active_samples", "safety_separation_m"} <= set(every.columns)


def test_a_batchs_arrays_are_properties():
    batch = lf.simulate_many("experiment1", seeds=range(2), duration=1.0)
    assert isinstance(lf.Batch.poses, property) and isinstance(lf.Batch.errors, property)
    assert batch.poses is batch.arrays["poses"] and batch.errors is batch.arrays["errors"]
    wedge = lf.simulate_many("wedge5", seeds=range(2), duration=1.0)
    with pytest.raises(AttributeError, match="leader: not an array of this batch"):
        wedge.leader
