"""`lf.safety_filter` against Clarabel's Python package solving the same QPs, formulated here
from their definitions (docs/safety.md): each robot's own QP (decentralized) and the one QP of
all robots (centralized), on random instances, to 1e-7."""

from __future__ import annotations

import numpy as np
import pytest

import leader_follower as lf

clarabel = pytest.importorskip("clarabel")
sparse = pytest.importorskip("scipy.sparse")

TOL = 1e-7
SEP = 0.3


def instance(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    p: list[np.ndarray] = []
    while len(p) < n:
        q = rng.uniform(0, 1.5, 2)
        if all(np.hypot(*(q - r)) >= SEP for r in p):
            p.append(q)
    return np.array(p), rng.uniform(-1, 1, (n, 2))


def qp(nominal: np.ndarray, rows: list[tuple[np.ndarray, float]]) -> np.ndarray:
    """min |x − x̂|² s.t. g · x ≥ h for each (g, h), by Clarabel."""
    n = nominal.size
    P = sparse.csc_matrix(2.0 * np.eye(n))
    q = -2.0 * nominal
    A = sparse.csc_matrix(np.array([-g for g, _ in rows]))
    b = np.array([-h for _, h in rows])
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-10
    solution = clarabel.DefaultSolver(P, q, A, b, [clarabel.NonnegativeConeT(len(rows))], settings).solve()
    assert str(solution.status) == "Solved"
    return np.array(solution.x)


def test_decentralized_is_each_robots_qp():
    rng = np.random.default_rng(3)
    for trial in range(60):
        n, rate = 2 + trial % 8, rng.uniform(1, 5)
        p, v = instance(rng, n)
        ours = lf.safety_filter(p, v, separation=SEP, rate=rate)
        for i in range(n):
            rows = []
            for j in range(n):
                if j != i:
                    d = p[i] - p[j]
                    rows.append((2 * d, min(-(rate / 2) * (d @ d - SEP**2), 0.0)))
            np.testing.assert_allclose(ours[i], qp(v[i], rows), atol=TOL, err_msg=f"trial {trial} robot {i}")


def test_centralized_is_the_one_qp_of_all_robots():
    rng = np.random.default_rng(4)
    for trial in range(30):
        n, rate = 2 + trial % 6, rng.uniform(1, 5)
        p, v = instance(rng, n)
        ours = lf.safety_filter(p, v, separation=SEP, rate=rate, mode="centralized")
        rows = []
        for i in range(n):
            for j in range(i + 1, n):
                d = p[i] - p[j]
                g = np.zeros(2 * n)
                g[2 * i : 2 * i + 2], g[2 * j : 2 * j + 2] = 2 * d, -2 * d
                rows.append((g, -rate * max(d @ d - SEP**2, 0.0)))
        np.testing.assert_allclose(ours.ravel(), qp(v.ravel(), rows), atol=TOL, err_msg=f"trial {trial}")


def test_a_safe_nominal_is_returned_bit_for_bit_and_sensing_limits_the_pairs():
    p = np.array([[0.0, 0.0], [0.5, 0.0]])
    v = np.array([[0.3, 0.1], [0.0, 0.0]])  # closing in on the other at 0.3 m/s
    for mode in ("decentralized", "centralized"):
        # Beyond sensing the other robot is not seen: nothing changes.
        np.testing.assert_array_equal(lf.safety_filter(p, v, separation=0.3, rate=1.0, sensing=0.4, mode=mode), v)
        slowed = lf.safety_filter(p, v, separation=0.3, rate=1.0, mode=mode)
        assert slowed[0, 0] < 0.3 and slowed[0, 1] == pytest.approx(0.1, abs=1e-9)
    far = np.array([[0.0, 0.0], [5.0, 5.0]])
    np.testing.assert_array_equal(lf.safety_filter(far, v, separation=0.3, rate=1.0), v)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(separation=0.0, rate=1.0), "separation must be positive"),
        (dict(separation=0.3, rate=-1.0), "rate must be positive"),
        (dict(separation=0.3, rate=1.0, sensing=0.1), "sensing must be at least the separation"),
        (dict(separation=0.3, rate=1.0, mode="pairwise"), "mode: 'decentralized' or 'centralized'"),
    ],
)
def test_bad_parameters_name_themselves(kwargs, message):
    with pytest.raises(ValueError, match=message):
        lf.safety_filter(np.zeros((2, 2)) + [[0, 0], [1, 0]], np.zeros((2, 2)), **kwargs)


def test_bad_arrays_name_themselves():
    with pytest.raises(ValueError, match=r"positions: expected shape \(N, 2\)"):
        lf.safety_filter(np.zeros((3, 3)), np.zeros((3, 2)), separation=0.3, rate=1.0)
    with pytest.raises(ValueError, match="velocities has 2 rows but positions has 3"):
        lf.safety_filter(np.zeros((3, 2)), np.zeros((2, 2)), separation=0.3, rate=1.0)
    with pytest.raises(ValueError, match="not finite"):
        lf.safety_filter(np.array([[np.nan, 0], [1, 0]]), np.zeros((2, 2)), separation=0.3, rate=1.0)


def test_a_scenario_with_safety_keeps_its_robots_apart_and_says_so():
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "crates/lf-sim/tests/data/cross.toml").read_text()
    bare = lf.simulate(lf.Scenario.from_toml(text))
    assert bare.summary["closest_approach"]["distance_m"] < 0.1
    assert "safety" not in bare.summary
    safe = lf.simulate(lf.Scenario.from_toml(text + "\n[safety]\nseparation = 0.3\nrate = 4.0\n"))
    seen = safe.summary["safety"]
    assert seen["active_samples"] > 0 and seen["separation_m"] == 0.3
    assert seen["closest_approach_m"] >= 0.298
    # The true poses say the same as the summary.
    poses = safe.poses[:, :, :2]
    gaps = np.hypot(*(poses[:, 1] - poses[:, 2]).T)
    assert gaps.min() == pytest.approx(seen["closest_approach_m"], abs=1e-12)


def test_through_the_neighbour_grid_sixty_robots_with_a_sensing_radius_are_each_robots_qp():
    """Past 32 robots with a finite sensing radius each robot meets only the robots of the
    cells around its own; the answer is still each robot's own QP over every robot within
    sensing, by Clarabel."""
    rng = np.random.default_rng(8)
    for trial in range(4):
        p: list[np.ndarray] = []
        while len(p) < 60:
            q = rng.uniform(0, 4.0, 2)
            if all(np.hypot(*(q - r)) >= SEP for r in p):
                p.append(q)
        pos, v = np.array(p), rng.uniform(-1, 1, (60, 2))
        sensing, rate = 0.45 + 0.05 * trial, 3.0
        ours = lf.safety_filter(pos, v, separation=SEP, rate=rate, sensing=sensing)
        bent = 0
        for i in range(60):
            rows = []
            for j in range(60):
                d = pos[i] - pos[j]
                if j != i and d @ d <= sensing**2:
                    rows.append((2 * d, min(-(rate / 2) * (d @ d - SEP**2), 0.0)))
            want = qp(v[i], rows) if rows else v[i]
            bent += int(not np.array_equal(ours[i], v[i]))
            np.testing.assert_allclose(ours[i], want, atol=TOL, err_msg=f"trial {trial} robot {i}")
        assert bent > 0


def test_swap4_with_and_without_the_filter_and_its_log_of_active_constraints(tmp_path):
    """The built-in `swap4`: `safety=False` drops its [safety] (two robots then pass about a
    centimetre apart); with it the closest approach is at least the separation less 2 mm. Its
    MCAP carries `/safety/active` a sample, read back with the `mcap` reader: the constraints
    name robots of the scenario, and a constraint is listed exactly in the samples the filter
    changed some robot."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    bare = lf.simulate("swap4", safety=False, duration=15.0)
    assert "safety" not in bare.summary and bare.summary["closest_approach"]["distance_m"] < 0.03
    path = tmp_path / "swap4.mcap"
    safe = lf.simulate("swap4", duration=15.0, mcap=path)
    seen = safe.summary["safety"]
    assert seen["closest_approach_m"] >= 0.3 - 0.002
    names = set(safe.names)
    samples, active, filtered = 0, 0, 0
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, _, _, m in reader.iter_decoded_messages(topics=["/safety/active"]):
            samples += 1
            filtered += m.filtered > 0
            active += len(m.constraints) > 0
            assert (len(m.constraints) > 0) == (m.filtered > 0)
            for c in m.constraints:
                assert {c.robot, c.neighbour} <= names and c.robot != c.neighbour
                assert c.distance_m < 1.0
    assert samples == len(safe.t)
    assert filtered == seen["active_samples"] > 0 and active == filtered
    # The scene draws them: an entity `safety_constraints` each update, with a line pair per
    # active constraint in some of them.
    drawn, updates = 0, 0
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, _, _, m in reader.iter_decoded_messages(topics=["/scene"]):
            for e in m.entities:
                if e.id == "safety_constraints":
                    updates += 1
                    drawn += sum(len(line.points) // 2 for line in e.lines)
    assert updates == len(safe.t) and drawn > 0


def test_overtake_deadlocks_waiting_and_breaks_keeping_right():
    """The built-in `overtake` without noise: `safety__deadlock="wait"` declares the deadlock
    and the formation never settles; the default (keep right) declares it, breaks it and both
    edges settle."""
    wait = lf.simulate("overtake", noise=False, safety__deadlock="wait")
    keep = lf.simulate("overtake", noise=False)
    assert wait.summary["safety"]["deadlocks"] == 2 and wait.summary["safety"]["breaking_samples"] == 0
    assert keep.summary["safety"]["deadlocks"] >= 1 and keep.summary["safety"]["breaking_samples"] > 0
    settled = lambda run: all(all(s is not None for s in e["settling_secs"]) for e in run.summary["edges"])
    assert not settled(wait) and settled(keep)


def test_a_sweep_over_the_safety_fields_has_its_columns():
    """`lf.sweep` of `swap4` over `safety__rate` and `safety__mode`: one row a point, the
    safety columns filled (integers where they count), every closest approach at least the
    separation less 2 mm."""
    table = lf.sweep("swap4", grid={"safety__rate": [2.0, 4.0], "safety__mode": ["decentralized", "centralized"]}, seeds=range(2), duration=15.0)
    assert len(table) == 8
    assert {"safety_active_samples", "safety_separation_m", "safety_deadlocks"} <= set(table.columns)
    assert (table["safety_separation_m"] == 0.3).all() and (table["safety_active_samples"] > 0).all()
    assert str(table["safety_deadlocks"].dtype).startswith(("int", "Int"))
    assert (table["closest_approach_m"] >= 0.298).all()
    # The rate shows: a smaller γ brakes earlier, so the filter acts in more samples.
    by_rate = table.groupby("safety__rate")["safety_active_samples"].median()
    assert by_rate[2.0] != by_rate[4.0]
