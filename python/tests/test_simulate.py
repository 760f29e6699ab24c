"""Python runs equal the CLI's, batches equal single runs, MCAP logs read back exactly."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import leader_follower as lf
from leader_follower._native import PAIR_ARRAYS3 as ARRAYS3

ARRAYS = ("t", *ARRAYS3, "errors_true", "wheels_leader", "wheels_follower", "saturated")


def test_noise_free_run_equals_the_cli_csv(cli_csv):
    run = lf.simulate("experiment1", noise=False)
    header, values = cli_csv("experiment1", "--no-noise")
    assert header == lf.CSV_COLUMNS
    assert values.shape == (513, 18)
    np.testing.assert_array_equal(run.csv_table(), values)


def test_noisy_run_with_a_seed_equals_the_cli_csv(cli_csv):
    run = lf.simulate("experiment2", seed=7, duration=30.0, period=0.05)
    _, values = cli_csv("experiment2", "--seed", "7", "--duration", "30", "--period", "0.05")
    assert len(run) == 601
    np.testing.assert_array_equal(run.csv_table(), values)
    # The noise is on: measured and true poses differ.
    assert not np.array_equal(run.measured_leader, run.leader)


def test_simulate_many_equals_separate_runs():
    batch = lf.simulate_many("experiment1", seeds=[1, 2, 3], duration=20.0)
    assert len(batch) == 3
    for i, seed in enumerate((1, 2, 3)):
        run = lf.simulate("experiment1", seed=seed, duration=20.0)
        for name in ARRAYS[1:-1]:
            np.testing.assert_array_equal(getattr(batch, name)[i], getattr(run, name), err_msg=name)
        assert batch.summaries[i] == run.summary
    np.testing.assert_array_equal(batch.t, run.t)
    assert not np.array_equal(batch.errors[0], batch.errors[1])
    metrics = batch.metrics
    assert list(metrics["seed"]) == [1, 2, 3]
    assert len(metrics["final_e_d"]) == 3


def test_simulate_many_releases_the_gil():
    counter = 0
    stop = False

    def spin() -> None:
        nonlocal counter
        while not stop:
            counter += 1

    thread = threading.Thread(target=spin)
    thread.start()
    time.sleep(0.05)
    before = counter
    lf.simulate_many("experiment1", seeds=range(3000), progress=False)
    during = counter - before
    stop = True
    thread.join()
    # With the GIL held for the whole batch the thread could not count at all meanwhile.
    assert during > 10_000, f"the Python thread advanced only {during} steps"


def test_progress_bar_goes_to_stderr(capsys):
    batch = lf.simulate_many("experiment1", seeds=range(600), duration=5.0, progress=True)
    assert len(batch) == 600
    err = capsys.readouterr().err
    assert "600" in err


def test_read_mcap_round_trip(cli_mcap):
    path = cli_mcap("experiment1", "--seed", "4", "--duration", "25")
    recorded = lf.read_mcap(path)
    run = lf.simulate("experiment1", seed=4, duration=25.0)
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(recorded, name), getattr(run, name), err_msg=name)
    assert recorded.summary == run.summary
    assert (recorded.name, recorded.seed, recorded.footprint) == (run.name, run.seed, run.footprint)
    assert recorded.scenario_toml == run.scenario_toml


def test_scenario_objects_and_overrides():
    s = lf.Scenario.load("experiment1").with_overrides(k_d=1, d_bar=0.5, sigma_xy=0.0)
    assert s.sample_count == 513
    run = lf.simulate(s, noise=False, duration=60.0)
    assert abs(run.eta_ref[0, 0] - 0.5) < 1e-15
    marching = lf.simulate("experiment1", noise=False, mode="marching", d_bar=0.3)
    np.testing.assert_allclose(marching.eta_ref[:, 1], marching.eta_ref[:, 2])
    assert lf.simulate("experiment1", noise__quantum=0.01).summary["samples"] == 513
    again = lf.Scenario.from_toml(s.to_toml())
    assert again.to_toml() == s.to_toml()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"scenario": "no-such-scenario"}, "unknown scenario 'no-such-scenario'"),
        ({"scenario": "experiment1", "k_d": -1.0}, "follower.gains.k_d: must be positive"),
        ({"scenario": "experiment1", "k_q": 1.0}, "unknown override 'k_q'"),
        ({"scenario": "experiment1", "mode": "flying"}, "unknown mode 'flying'"),
        ({"scenario": "experiment1", "leader_pose": [0.0, 0.0]}, "leader_pose"),
        ({"scenario": "experiment1", "d_bar": object()}, "override d_bar: cannot use a value of type object"),
        ({"scenario": "experiment1", "period": 0.0}, "period must be positive"),
        ({"scenario": "experiment1", "duration": -1.0}, "duration must be positive"),
        ({"scenario": 3}, "scenario: expected a built-in name"),
    ],
)
def test_bad_input_raises_value_error(kwargs, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        lf.simulate(**kwargs)


def test_bad_scenario_file_names_file_line_and_field(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(lf.Scenario.load("experiment1").to_toml().replace("k_alpha = 0.07", "k_alpha = -0.07"))
    with pytest.raises(ValueError, match=r"bad\.toml:\d+: follower\.gains\.k_alpha: must be positive"):
        lf.simulate(path)


def test_a_stopped_run_reports_why():
    run = lf.simulate("experiment1", noise=False, d_bar=0.06, min_distance=0.1)
    assert run.stop is not None and run.stop.startswith("controller refused at t = ")
    assert 0 < len(run) < 513
    assert run.summary["stop"] == run.stop


def test_the_true_error_is_the_true_poses_and_the_summary_uses_it():
    run = lf.simulate("experiment1", duration=30.0)
    # By hand from the true poses: d and alpha of the follower's bearing, eta* from the true
    # leader heading (Theorem 2: d* = 0.35, alpha* = 0, theta* = theta_L).
    dx, dy = (run.leader[:, :2] - run.follower[:, :2]).T
    d = np.hypot(dx, dy)
    alpha = np.angle(np.exp(1j * (run.follower[:, 2] - np.arctan2(dy, dx))))
    theta = np.angle(np.exp(1j * (run.follower[:, 2] - run.leader[:, 2])))
    np.testing.assert_allclose(run.errors_true, np.column_stack([d - 0.35, alpha, theta]), atol=1e-12)
    # Noise on: the measured error the law used is not the true one, by about the noise.
    noise = run.errors - run.errors_true
    assert 0.5e-3 < np.sqrt(np.mean(noise[:, 0] ** 2)) < 5e-3
    s = run.summary
    assert s["final_error"] == run.errors_true[-1].tolist()
    assert s["measured_final_error"] == run.errors[-1].tolist()
    np.testing.assert_allclose(s["noise"]["rms"], np.sqrt(np.mean(noise**2, axis=0)), rtol=1e-12)
    assert s["noise"]["count"] == len(run)
    quiet = lf.simulate("experiment1", duration=30.0, noise=False)
    np.testing.assert_allclose(quiet.errors_true, quiet.errors, rtol=0, atol=1e-14)
    assert max(quiet.summary["noise"]["rms"]) < 1e-14


@pytest.mark.parametrize("scenario", ["experiment1", "wedge5"])
def test_arrays_built_on_first_read_are_kept_and_pickle_whole(scenario):
    import copy
    import dataclasses
    import pickle

    run = lf.simulate(scenario, duration=5.0)
    names = [f.name for f in dataclasses.fields(run)]
    # Nothing but the small fields is built by the call itself.
    assert set(vars(run)) & set(names) == {"name", "seed", "footprint", "names", "follows", "stop"}
    first = run.poses
    assert run.poses is first  # kept, not rebuilt
    # A pickle (or a copy) carries every field, built, and equals a second run field by field.
    again = pickle.loads(pickle.dumps(run))
    other = lf.simulate(scenario, duration=5.0)
    for name in names:
        a, b = getattr(again, name), getattr(other, name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b, err_msg=name)
        else:
            assert a == b, name
    # Once every field has been read the native run is let go.
    assert "_native" not in vars(run)
    assert copy.deepcopy(run).summary == run.summary


def test_a_native_run_names_its_arrays_when_asked_for_another():
    native = lf._native.simulate("wedge5", duration=1.0)
    with pytest.raises(ValueError, match=r"no array 'nonsense' \(one of t, poses"):
        native.array("nonsense")
    with pytest.raises(ValueError, match="array 'leader' is the pair's, and this run has 5 robots"):
        native.array("leader")
