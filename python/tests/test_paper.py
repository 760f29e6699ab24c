"""The paper's steady-state claims (the paper), checked from Python on the run's arrays."""

from __future__ import annotations

import numpy as np

import leader_follower as lf

#: Steady-state residual after 180 s, m (0.1 mm).
STEADY_STATE_TOL = 1e-4


def follower_in_leader_frame(run: lf.Run) -> np.ndarray:
    """R(θ_L)ᵀ (p_F − p_L) for every sample, (N, 2)."""
    d = run.follower[:, :2] - run.leader[:, :2]
    c, s = np.cos(run.leader[:, 2]), np.sin(run.leader[:, 2])
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]])


def test_theorem_2_rigid_body():
    for alpha_bar in (0.0, np.pi / 4):
        run = lf.simulate("experiment1", noise=False, duration=180.0, alpha_bar=alpha_bar)
        last_lap = run.t >= run.t[-1] - 20.0
        r = follower_in_leader_frame(run)[last_lap]
        target = np.array([-0.35 * np.cos(alpha_bar), 0.35 * np.sin(alpha_bar)])
        assert np.linalg.norm(r.mean(axis=0) - target) < STEADY_STATE_TOL
        assert np.max(np.linalg.norm(r - r.mean(axis=0), axis=1)) < STEADY_STATE_TOL
        # ω_F = ω_L and θ_F = θ_L in steady state (11c).
        assert abs(run.u_follower[-1, 2] - run.u_leader[-1, 2]) < 1e-6
        assert abs(run.follower[-1, 2] - run.leader[-1, 2]) < 1e-4
        # It did not start there.
        assert np.linalg.norm(follower_in_leader_frame(run)[0] - target) > 0.1


def test_corollary_4_marching():
    run = lf.simulate("experiment2", noise=False, duration=180.0)
    offset = run.follower[-1, :2] - (run.leader[-1, :2] - [0.35, 0.0])
    assert np.linalg.norm(offset) < STEADY_STATE_TOL
    # The follower copies the leader's world velocity.
    def world(u, th):
        return np.array([np.cos(th) * u[0] - np.sin(th) * u[1], np.sin(th) * u[0] + np.cos(th) * u[1]])

    v_l = world(run.u_leader[-1], run.leader[-1, 2])
    v_f = world(run.u_follower[-1], run.follower[-1, 2])
    np.testing.assert_allclose(v_f, v_l, atol=1e-5)
