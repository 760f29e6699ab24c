"""A type checker knows what the package returns: mypy --strict over code that uses a run's
attributes, the pair's and a formation's, without an ``isinstance`` — and flags a misspelt one
(so the check can fail)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

USES = """\
    from typing import assert_type

    import numpy as np
    from numpy.typing import NDArray

    import leader_follower as lf

    pair = lf.simulate("experiment1", noise=False, duration=2.0)
    assert_type(pair, lf.Run)
    final: NDArray[np.float64] = pair.errors[-1]
    u: NDArray[np.float64] = pair.u_follower
    wedge = lf.simulate("wedge5", duration=2.0)
    assert_type(wedge, lf.Run)
    poses: NDArray[np.float64] = wedge.poses
    robots: int = wedge.robots
    back = lf.read_mcap("run.mcap")
    assert_type(back, lf.Run)
    wheels: NDArray[np.float64] = back.wheels_leader
    batch = lf.simulate_many("wedge5", seeds=range(2), duration=1.0)
    stacked: NDArray[np.float64] = batch.poses
"""

MISSPELT = """\
    import leader_follower as lf

    run = lf.simulate("experiment1")
    print(run.u_folower)
"""


def test_mypy_strict_knows_every_runs_attributes_and_flags_a_misspelt_one(tmp_path):
    (tmp_path / "uses.py").write_text(textwrap.dedent(USES))
    (tmp_path / "misspelt.py").write_text(textwrap.dedent(MISSPELT))
    out = subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "--no-incremental", "--python-version", "3.11", "uses.py", "misspelt.py"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    errors = [line for line in out.stdout.splitlines() if ": error:" in line]
    assert errors and all(line.startswith("misspelt.py:4:") for line in errors), out.stdout + out.stderr
    assert '"Run" has no attribute "u_folower"' in errors[0]
