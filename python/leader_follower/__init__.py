"""leader-follower: formation control with rigid-body behaviour (González-Sierra et al., 2018).

Simulate the paper's experiments, sweep seeds and parameters in parallel, read MCAP logs,
apply the control laws to recorded data, and draw the paper's figures::

    import leader_follower as lf
    run = lf.simulate("experiment1", noise=False)
    lf.plot.paper_figure(run).savefig("fig5.png")
"""

from . import dynamixel, plot
from ._native import (
    AX12W_NO_LOAD_SPEED,
    CSV_COLUMNS,
    LONG_CSV_COLUMNS,
    Formation,
    Scenario,
    __version__,
    b_inverse,
    builtin_scenarios,
    follower_law,
    leader_law,
    relative,
    safety_filter,
    saturate,
    wheel_speeds,
)
from ._batch import Batch, simulate_many
from ._drive import drive
from ._mcap import read_mcap
from ._run import FormationRun, Run, simulate
from ._sweep import sweep

__all__ = [
    "AX12W_NO_LOAD_SPEED",
    "CSV_COLUMNS",
    "Batch",
    "Formation",
    "FormationRun",
    "LONG_CSV_COLUMNS",
    "Run",
    "Scenario",
    "__version__",
    "b_inverse",
    "builtin_scenarios",
    "drive",
    "dynamixel",
    "follower_law",
    "leader_law",
    "plot",
    "read_mcap",
    "relative",
    "safety_filter",
    "saturate",
    "simulate",
    "simulate_many",
    "sweep",
    "wheel_speeds",
]
