"""N-robot formations from Python: shapes, equality with the CLI's long CSV, batches, TOML."""

from __future__ import annotations

import csv
import subprocess

import numpy as np
import pytest

import leader_follower as lf

from conftest import lf_binary


def test_wedge5_arrays_have_the_formation_shapes():
    run = lf.simulate("wedge5", noise=False, duration=12.0)
    assert type(run) is lf.Run and not run.is_pair
    n = len(run)
    assert n == 103 and run.robots == 5
    assert run.names == ("leader", "left1", "left2", "right1", "right2")
    assert run.follows == ("", "leader", "left1", "leader", "right1")
    assert run.poses.shape == (n, 5, 3) and run.measured.shape == (n, 5, 3)
    assert run.twists.shape == (n, 5, 3) and run.wheels.shape == (n, 5, 4)
    assert run.errors.shape == (n, 4, 3) and run.eta.shape == (n, 4, 3)
    assert run.saturated.shape == (n, 5)
    # Noise off: measured poses are the true ones, and e = eta - eta* per edge.
    np.testing.assert_array_equal(run.measured, run.poses)
    np.testing.assert_allclose(run.errors[:, :, 0], run.eta[:, :, 0] - run.eta_ref[:, :, 0], atol=1e-15)
    assert run.summary["robots"] == list(run.names)
    assert len(run.summary["edges"]) == 4
    assert run.summary["formation_spread_mm"] is not None


def test_a_formation_run_equals_the_cli_long_csv(tmp_path):
    path = tmp_path / "w.csv"
    subprocess.run(
        [str(lf_binary()), "run", "wedge5", "--seed", "4", "--duration", "8", "--csv", str(path), "--mcap", str(tmp_path / "w.mcap")],
        check=True,
        capture_output=True,
    )
    rows = list(csv.DictReader(path.open()))
    run = lf.simulate("wedge5", seed=4, duration=8.0)
    assert len(rows) == len(run) * run.robots
    for k, row in enumerate(rows):
        sample, robot = divmod(k, run.robots)
        assert row["robot"] == run.names[robot] and row["follows"] == run.follows[robot]
        assert float(row["t"]) == run.t[sample]
        for col, value in zip(("x", "y", "theta"), run.poses[sample, robot]):
            assert float(row[col]) == value
        for col, value in zip(("vx", "vy", "w"), run.twists[sample, robot]):
            assert float(row[col]) == value
        if robot:
            for col, value in zip(("e_d", "e_alpha", "e_theta"), run.errors[sample, robot - 1]):
                assert float(row[col]) == value
        else:
            assert row["e_d"] == ""


def test_the_pair_is_a_formation_of_two_and_its_named_arrays_are_the_papers():
    # One run type: the pair's named arrays are views of the formation's, and hold what the
    # simulator's pair samples (the wide CSV's source, built apart from the formation arrays) do.
    run = lf.simulate("experiment1", seed=4, duration=5.0)
    assert type(run) is lf.Run and run.is_pair and run.robots == 2
    native = lf._native.simulate("experiment1", seed=4, duration=5.0)
    for name in lf._native.PAIR_ARRAYS3:
        np.testing.assert_array_equal(getattr(run, name), native.array(name), err_msg=name)
    for name in ("wheels_leader", "wheels_follower"):
        np.testing.assert_array_equal(getattr(run, name), native.array(name), err_msg=name)
    assert run.eta.shape == (len(run), 3) and run.desired.shape == (len(run), 1, 3)


def test_a_formation_has_no_pair_arrays_and_says_where_its_robots_are():
    run = lf.simulate("wedge5", noise=False, duration=1.0)
    assert not run.is_pair and not hasattr(run, "u_follower")
    with pytest.raises(AttributeError, match=r"^leader: .* 5 robots .*poses\[:, i\]"):
        run.leader
    with pytest.raises(ValueError, match="^csv_table: "):
        run.csv_table()


def test_simulate_many_runs_formations():
    batch = lf.simulate_many("chain10", seeds=range(3), duration=6.0)
    assert batch.poses.shape == (3, 52, 10, 3)
    assert batch.edge_errors.shape == (3, 52, 9, 3)
    one = lf.simulate("chain10", seed=2, duration=6.0)
    np.testing.assert_array_equal(batch.poses[2], one.poses)


def test_a_formation_scenario_round_trips_through_toml(tmp_path):
    s = lf.Scenario.load("lattice3x3")
    path = tmp_path / "lattice.toml"
    path.write_text(s.to_toml())
    a = lf.simulate("lattice3x3", duration=5.0)
    b = lf.simulate(path, duration=5.0)
    np.testing.assert_array_equal(a.poses, b.poses)


@pytest.mark.parametrize(
    "edit, message",
    [
        (('follows = "left1"', 'follows = "nobody"'), "followers[1].follows: unknown robot 'nobody'"),
        (('name = "left2"', 'name = "left1"'), "duplicate name 'left1'"),
    ],
)
def test_bad_trees_raise_value_error(tmp_path, edit, message):
    source = lf.Scenario.load("wedge5").to_toml().replace(*edit, 1)
    path = tmp_path / "bad.toml"
    path.write_text(source)
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        lf.simulate(path)


def test_read_mcap_of_a_formation(cli_mcap):
    path = cli_mcap("lattice3x3", "--seed", "2", "--duration", "15")
    recorded = lf.read_mcap(path)
    run = lf.simulate("lattice3x3", seed=2, duration=15.0)
    assert type(recorded) is lf.Run
    assert (recorded.names, recorded.follows) == (run.names, run.follows)
    for name in ("poses", "measured", "twists", "wheels", "saturated", "eta", "eta_ref", "errors", "errors_true", "desired", "leader_target"):
        np.testing.assert_array_equal(getattr(recorded, name), getattr(run, name), err_msg=name)
    np.testing.assert_array_equal(recorded.t, run.t)
    assert recorded.summary == run.summary


def test_builders_run_and_round_trip_through_lf_run(tmp_path):
    chain = lf.Formation.chain(6, 0.3, "marching", duration=20.0)
    wedge = lf.Formation.wedge(7, duration=20.0, trajectory={"type": "figure_eight", "half_width": 1.0, "half_height": 0.5, "period_secs": 40.0})
    grid = lf.Formation.lattice(3, 4, 0.5, duration=20.0)
    tree = lf.Formation.from_edges(
        [
            ("b", "a", ("marching", 0.3), (0.25, 0.07, 0.07)),
            ("a", "leader", {"mode": "rigid_body", "distance": 0.4, "angle": 0.5}, {"k_d": 0.4, "k_alpha": 0.07, "k_theta": 0.07}),
        ],
        duration=20.0,
        name="custom",
    )
    for s, n in ((chain, 6), (wedge, 7), (grid, 12), (tree, 3)):
        run = lf.simulate(s, noise=False)
        assert run.stop is None and len(run.names) == n, s
        # Every edge closes in on its reference: the distance error shrinks.
        e = np.abs(run.errors[:, :, 0])
        assert np.all(e[-1] <= e[0] + 1e-9), s.name
        path = tmp_path / f"{s.name}.toml"
        path.write_text(s.to_toml())
        csv_path = tmp_path / f"{s.name}.csv"
        subprocess.run([str(lf_binary()), "run", str(path), "--no-noise", "--csv", str(csv_path), "--mcap", str(tmp_path / "x.mcap")], check=True, capture_output=True)
        rows = list(csv.DictReader(csv_path.open()))
        last = rows[-n:]
        np.testing.assert_array_equal([[float(r["x"]), float(r["y"]), float(r["theta"])] for r in last], run.poses[-1])
    assert grid.name == "lattice3x4" and tree.name == "custom"


def test_bad_builder_input_raises_value_error():
    with pytest.raises(ValueError, match=r"followers\[0\]\.follows: unknown robot 'ghost'"):
        lf.Formation.from_edges([("a", "ghost", ("marching", 0.3), (1.0, 1.0, 1.0))])
    with pytest.raises(ValueError, match="mode: 'zigzag'"):
        lf.Formation.chain(3, mode="zigzag")
    with pytest.raises(ValueError, match="reference"):
        lf.Formation.from_edges([("a", "leader", ("rigid_body", 0.3), (1.0, 1.0, 1.0))])
    with pytest.raises(ValueError, match="k_d: must be positive"):
        lf.Formation.chain(3, gains=(-1.0, 0.1, 0.1))


def test_formation_metrics_are_the_worst_over_the_edges():
    batch = lf.simulate_many("wedge5", seeds=range(2), duration=30.0)
    m = batch.metrics
    row = {k: (m[k][1] if isinstance(m, dict) else m[k].iloc[1]) for k in m.keys()}
    s = batch.summaries[1]
    assert row["worst_final_e_d"] == max(abs(e["final_error"][0]) for e in s["edges"])
    assert row["closest_approach_m"] == s["closest_approach"]["distance_m"]
    assert s["final_error"] is None and s["peak_wheel_leader"] is None  # the pair's keys
    assert row["edges_settled"] == sum(all(x is not None for x in e["settling_secs"]) for e in s["edges"])
