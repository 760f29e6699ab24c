"""An independent implementation of the sampled loop (plain numpy, benches/python) agrees
with the Rust simulator to 1e-9 on both of the paper's experiments (issue: lf-sim)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benches" / "python"))

import leader_follower as lf  # noqa: E402
from numpy_loop import simulate_numpy  # noqa: E402

AGREEMENT_TOL = 1e-9


@pytest.mark.parametrize("name", ["experiment1", "experiment2"])
def test_numpy_loop_agrees_with_the_simulator(name):
    ours, theirs = lf.simulate(name, noise=False), simulate_numpy(name)
    np.testing.assert_array_equal(ours.t, theirs["t"])
    for key in ("leader", "follower", "errors", "u_leader", "u_follower"):
        np.testing.assert_allclose(getattr(ours, key), theirs[key], rtol=0, atol=AGREEMENT_TOL, err_msg=key)
