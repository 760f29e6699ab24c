"""The sampled loop of docs/simulation.md in plain numpy, noise-free: the baseline a researcher would
otherwise write, and an independent implementation that the Rust simulator must match.

It follows the paper's equations directly (A and B built as matrices, B solved with numpy),
one Python iteration per sample.
"""

from __future__ import annotations

import math

import numpy as np

#: The paper's two experiments (docs/scenarios.md).
EXPERIMENTS = {
    "experiment1": dict(
        leader=(0.460, -0.027, -0.3909), follower=(0.349, -0.297, -0.7115), gains=(0.4, 0.07, 0.07), mode="rigid_body"
    ),
    "experiment2": dict(
        leader=(0.445, -0.032, -0.02), follower=(0.367, -0.418, -0.5157), gains=(0.25, 0.07, 0.07), mode="marching"
    ),
}


def wrap(a):
    """Wraps to (−π, π]."""
    return np.pi - np.mod(np.pi - a, 2 * np.pi)


def rotation(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def advance(pose: np.ndarray, u: np.ndarray, h: float) -> np.ndarray:
    """Exact integration of eq. (1) with u held for h seconds (docs/simulation.md)."""
    x, y, th0 = pose
    vx, vy, w = u
    th1 = th0 + w * h
    if abs(w * h) > 1e-9:
        dx = (vx * (math.sin(th1) - math.sin(th0)) + vy * (math.cos(th1) - math.cos(th0))) / w
        dy = (-vx * (math.cos(th1) - math.cos(th0)) + vy * (math.sin(th1) - math.sin(th0))) / w
    else:
        dx = h * (vx * math.cos(th0) - vy * math.sin(th0))
        dy = h * (vx * math.sin(th0) + vy * math.cos(th0))
    return np.array([x + dx, y + dy, th1])


def simulate_numpy(
    name: str = "experiment1",
    *,
    period: float = 0.117,
    duration: float = 60.0,
    d_bar: float = 0.35,
    alpha_bar: float = 0.0,
    radius: float = 0.7,
    lap: float = 20.0,
    k_leader=(0.1, 0.1, 0.02),
    geometry=(0.10, 0.05, 0.0275),
    wheel_limit: float = 470 * 2 * math.pi / 60,
) -> dict[str, np.ndarray]:
    """Runs one of the paper's experiments without noise; returns t, leader, follower,
    errors, u_leader, u_follower like `leader_follower.Run`."""
    cfg = EXPERIMENTS[name]
    kd, ka, kt = cfg["gains"]
    K = np.array([kd, ka, kt])
    kL = np.asarray(k_leader)
    L, l, r = geometry
    M = np.array([[1, 1, -(L + l)], [-1, 1, L + l], [-1, 1, -(L + l)], [1, 1, L + l]], dtype=float)
    xl, xf = np.array(cfg["leader"]), np.array(cfg["follower"])
    n = 0
    while n * period <= duration:
        n += 1
    out = {k: np.zeros((n, 3)) for k in ("leader", "follower", "errors", "u_leader", "u_follower")}
    out["t"] = np.arange(n) * period
    w = 2 * math.pi / lap

    def saturate(u: np.ndarray) -> np.ndarray:
        peak = np.abs(M @ u / r).max()
        return u * (wheel_limit / peak) if peak > wheel_limit else u

    for k in range(n):
        t = k * period
        # Leader reference: the 0.7 m circle, heading along the velocity minus π/2.
        m = np.array([radius * math.sin(w * t), radius * math.cos(w * t)])
        md = np.array([radius * w * math.cos(w * t), -radius * w * math.sin(w * t)])
        mdd = np.array([-radius * w * w * math.sin(w * t), -radius * w * w * math.cos(w * t)])
        ref = np.array([m[0], m[1], math.atan2(md[1], md[0]) - math.pi / 2])
        ref_rate = np.array([md[0], md[1], (md[0] * mdd[1] - md[1] * mdd[0]) / (md @ md)])
        e_l = xl - ref
        e_l[2] = wrap(e_l[2])
        u_l = saturate(rotation(xl[2]).T @ (ref_rate - kL * e_l))
        # Follower: eq. (2), (5)-(7).
        dx, dy = xl[0] - xf[0], xl[1] - xf[1]
        d = math.hypot(dx, dy)
        alpha = wrap(xf[2] - math.atan2(dy, dx))
        gamma = xl[2] - xf[2] + alpha
        A = np.array(
            [[math.cos(gamma), -math.sin(gamma), 0], [-math.sin(gamma) / d, -math.cos(gamma) / d, 0], [0, 0, 0]]
        )
        B = np.array(
            [[math.cos(alpha), -math.sin(alpha), 0], [-math.sin(alpha) / d, -math.cos(alpha) / d, -1], [0, 0, -1]]
        )
        if cfg["mode"] == "rigid_body":
            eta_ref = np.array([d_bar, alpha_bar, xl[2]])
            eta_rate = np.array([0.0, 0.0, u_l[2]])
        else:
            eta_ref = np.array([d_bar, xl[2], xl[2]])
            eta_rate = np.array([0.0, u_l[2], u_l[2]])
        e = np.array([d, alpha, xf[2]]) - eta_ref
        e[1:] = wrap(e[1:])
        u_f = saturate(np.linalg.solve(B, A @ u_l - (eta_rate - K * e)))
        for key, v in (("leader", xl), ("follower", xf), ("errors", e), ("u_leader", u_l), ("u_follower", u_f)):
            out[key][k] = v
        xl, xf = advance(xl, u_l, period), advance(xf, u_f, period)
    return out
