"""The vectorized core laws agree with the simulator and with hand-computed values."""

from __future__ import annotations

import numpy as np
import pytest

import leader_follower as lf

TOL = 1e-12


@pytest.fixture(scope="module")
def run() -> lf.Run:
    return lf.simulate("experiment1", seed=2, duration=30.0)


def test_relative_matches_the_simulators_eta(run):
    np.testing.assert_array_equal(lf.relative(run.measured_leader, run.measured_follower), run.eta)


def test_follower_law_reproduces_the_commands(run):
    # Theorem 2's reference: η* = [d̄, ᾱ, θ_L], η̇* = [0, 0, ω_L].
    rate = np.column_stack([np.zeros(len(run)), np.zeros(len(run)), run.u_leader[:, 2]])
    u_f = lf.follower_law(
        run.measured_leader, run.measured_follower, run.u_leader, run.eta_ref, rate, gains=(0.4, 0.07, 0.07)
    )
    assert not run.saturated.any()
    np.testing.assert_allclose(u_f, run.u_follower, rtol=0, atol=TOL)


def test_wheel_speeds_and_b_inverse(run):
    np.testing.assert_allclose(lf.wheel_speeds(run.u_leader), run.wheels_leader, rtol=0, atol=TOL)
    alpha, d = run.eta[:, 1], run.eta[:, 0]
    b = np.zeros((len(run), 3, 3))
    b[:, 0, 0], b[:, 0, 1] = np.cos(alpha), -np.sin(alpha)
    b[:, 1, 0], b[:, 1, 1], b[:, 1, 2] = -np.sin(alpha) / d, -np.cos(alpha) / d, -1.0
    b[:, 2, 2] = -1.0
    np.testing.assert_allclose(b @ lf.b_inverse(alpha, d), np.broadcast_to(np.eye(3), b.shape), atol=TOL)


def test_leader_law_by_hand():
    # On target with heading π/2: the world velocity (1, 0) is the body velocity (0, −1).
    pose = np.array([[1.0, 2.0, np.pi / 2]])
    u = lf.leader_law(pose, pose, np.array([[1.0, 0.0, 0.5]]))
    np.testing.assert_allclose(u, [[0.0, -1.0, 0.5]], atol=TOL)


def test_saturation_keeps_direction():
    twists = np.array([[0.0, 2.0, 0.5], [0.1, 0.0, 0.0]])
    scaled, wheels, acted = lf.saturate(twists)
    assert acted.tolist() == [True, False]
    assert np.abs(wheels[0]).max() == pytest.approx(lf.AX12W_NO_LOAD_SPEED, abs=1e-9)
    np.testing.assert_allclose(scaled[0] / scaled[0, 2], twists[0] / twists[0, 2])
    np.testing.assert_array_equal(scaled[1], twists[1])


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: lf.relative(np.zeros((3, 2)), np.zeros((3, 3))), r"leader: expected shape \(N, 3\)"),
        (lambda: lf.relative(np.zeros((3, 3)), np.zeros((3, 3), dtype=np.int64)), "follower: expected a float64"),
        (lambda: lf.relative(np.zeros((3, 3)), np.ones((2, 3))), "follower has 2 rows but leader has 3"),
        (lambda: lf.relative([[0.0, 0.0, 0.0]], np.ones((1, 3))), "leader: expected a float64 numpy array"),
        (lambda: lf.relative(np.zeros((1, 3)), np.zeros((1, 3))), "row 0 of leader, follower: robots are 0 m apart"),
        (lambda: lf.wheel_speeds(np.zeros((2, 3)), geometry=(0.1, -0.05, 0.03)), "geometry: half width l must be positive"),
        (lambda: lf.saturate(np.zeros((1, 3)), limit=0.0), "wheel speed limit must be positive"),
        (lambda: lf.b_inverse(np.zeros((2, 2)), np.ones(2)), r"alpha: expected a float64 numpy array of shape \(N,\)"),
        (
            lambda: lf.follower_law(*[np.ones((1, 3))] * 5, gains=(0.4, -0.07, 0.07)),
            "gains: gain k_alpha must be positive",
        ),
    ],
)
def test_bad_arrays_raise_value_error(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_the_defaults_help_shows_are_the_defaults():
    """The defaults in each signature (what `help()` and the stubs show, written out for PyO3)
    are the ones the call uses: passing them explicitly changes nothing."""
    import inspect

    def defaults(f):
        return {k: p.default for k, p in inspect.signature(f).parameters.items() if p.default is not inspect.Parameter.empty}

    speeds = [1.0, -2.0, 0.5, 3.0]
    for f in (lf.dynamixel.wheel_packet, lf.dynamixel.wheel_registers):
        assert f(speeds, **defaults(f)) == f(speeds)
    assert lf.dynamixel.setup_packets(**defaults(lf.dynamixel.setup_packets)) == lf.dynamixel.setup_packets()
    twist = np.array([[0.3, -0.2, 5.0], [40.0, 0.0, 0.0]])
    for f in (lf.wheel_speeds, lf.saturate):
        got, want = f(twist, **defaults(f)), f(twist)
        for a, b in zip(got if isinstance(got, tuple) else (got,), want if isinstance(want, tuple) else (want,)):
            assert np.array_equal(a, b)
    pose, target, velocity = np.zeros((1, 3)), np.array([[0.1, 0.2, 0.3]]), np.array([[0.1, 0.0, 0.05]])
    assert np.array_equal(lf.leader_law(pose, target, velocity, **defaults(lf.leader_law)), lf.leader_law(pose, target, velocity))
    for build, args in ((lf.Formation.chain, (4,)), (lf.Formation.wedge, (5,)), (lf.Formation.lattice, (2, 3))):
        assert build(*args, **defaults(build)).to_toml() == build(*args).to_toml()
    edges = [("a", "leader", ("marching", 0.3), (0.25, 0.07, 0.07))]
    assert lf.Formation.from_edges(edges, **defaults(lf.Formation.from_edges)).to_toml() == lf.Formation.from_edges(edges).to_toml()
    assert defaults(lf.saturate)["limit"] == lf.AX12W_NO_LOAD_SPEED
