"""Type stubs of the native module (built from crates/lf-py); the docstrings mirror the Rust."""

import os
import types
from typing import Any, Callable, final

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Scenario",
    "NativeRun",
    "Formation",
    "DriveSession",
    "simulate",
    "simulate_logged",
    "simulate_many",
    "sweep",
    "sweep_points",
    "SWEEP_COUNT_COLUMNS",
    "builtin_scenarios",
    "relative",
    "b_inverse",
    "follower_law",
    "leader_law",
    "wheel_speeds",
    "saturate",
    "safety_filter",
    "sincos",
    "atan2",
    "AX12W_NO_LOAD_SPEED",
    "CSV_COLUMNS",
    "LONG_CSV_COLUMNS",
    "MCAP_TOPICS",
    "PAIR_ARRAYS3",
    "SWEEP_ARRAYS",
    "dynamixel",
    "__version__",
]

#: The servo packets (`leader_follower.dynamixel` re-exports them, typed).
dynamixel: types.ModuleType

__version__: str
#: No-load speed of the Dynamixel AX-12W in wheel mode at 12 V, rad/s (470 rev/min).
AX12W_NO_LOAD_SPEED: float
#: The CSV columns of docs/scenarios.md, in order.
CSV_COLUMNS: list[str]
LONG_CSV_COLUMNS: list[str]
#: Every MCAP channel's topic by what it holds; a robot's with ``{robot}`` for its name.
MCAP_TOPICS: dict[str, str]
#: The pair's (samples, 3) arrays by name, as ``NativeRun.array`` builds them.
PAIR_ARRAYS3: list[str]
#: The arrays ``lf.sweep`` can keep.
SWEEP_ARRAYS: list[str]

@final
class Scenario:
    """A validated scenario: the paper's experiments by name, or any TOML scenario file."""

    @staticmethod
    def load(name_or_path: str) -> Scenario:
        """Loads a built-in scenario by name (see `builtin_scenarios()`) or a `.toml` file by
        path. Raises ValueError naming the file, line and field of a bad value."""
    @staticmethod
    def from_toml(text: str, origin: str = "<text>") -> Scenario:
        """Parses a scenario from TOML text; `origin` names it in error messages."""
    def to_toml(self) -> str:
        """The scenario as TOML (the file format of `scenarios/`)."""
    def with_overrides(self, **overrides: Any) -> Scenario:
        """A copy with overrides applied and validated, e.g. `with_overrides(k_d=0.5, d_bar=0.4)`."""
    @property
    def name(self) -> str:
        """Short name."""
    @property
    def names(self) -> list[str]:
        """The robots' names in index order (`leader` first)."""
    @property
    def period(self) -> float:
        """Control period T, s."""
    @property
    def duration(self) -> float:
        """Simulated time, s."""
    @property
    def sample_count(self) -> int:
        """Number of samples `k` with `k T <= duration`."""

_Gains = tuple[float, float, float] | dict[str, float]
_Reference = dict[str, Any] | tuple[str, float] | tuple[str, float, float]

@final
class Formation:
    """Builders of formations (docs/formations.md) as `Scenario`s. Every follower starts at its place in
    the tree plus a fixed error pattern of up to `start_error` (metres, radians)."""

    @staticmethod
    def chain(
        n: int,
        spacing: float = 0.3,
        mode: str = "marching",
        *,
        gains: _Gains | None = None,
        trajectory: dict[str, Any] | None = None,
        leader_pose: tuple[float, float, float] | None = None,
        start_error: tuple[float, float] = (0.03, 0.1),
        period: float = 0.117,
        duration: float = 60.0,
        noise: dict[str, Any] | None = None,
        name: str | None = None,
    ) -> Scenario:
        """`n` robots in a line (`m1`, `m2`, ...), each following the one before it:
        `"marching"` (Corollary 4) or `"rigid_body"` (Theorem 2, alpha* = 0)."""
    @staticmethod
    def wedge(
        n: int,
        spacing: float = 0.4,
        angle: float = 0.6,
        *,
        gains: _Gains | None = None,
        trajectory: dict[str, Any] | None = None,
        leader_pose: tuple[float, float, float] | None = None,
        start_error: tuple[float, float] = (0.03, 0.1),
        period: float = 0.117,
        duration: float = 60.0,
        noise: dict[str, Any] | None = None,
        name: str | None = None,
    ) -> Scenario:
        """A V of `n` robots (`left1`, `right1`, `left2`, ...), Theorem 2 at alpha* = +-angle."""
    @staticmethod
    def lattice(
        rows: int,
        cols: int,
        spacing: float = 0.4,
        *,
        gains: _Gains | None = None,
        trajectory: dict[str, Any] | None = None,
        leader_pose: tuple[float, float, float] | None = None,
        start_error: tuple[float, float] = (0.03, 0.1),
        period: float = 0.117,
        duration: float = 60.0,
        noise: dict[str, Any] | None = None,
        name: str | None = None,
    ) -> Scenario:
        """A rigid `rows x cols` grid (`r0c1`, ...), each robot following its neighbour toward
        the leader `r0c0`; by default on a straight line."""
    @staticmethod
    def from_edges(
        edges: list[tuple[str, str, _Reference, _Gains]],
        *,
        trajectory: dict[str, Any] | None = None,
        leader_pose: tuple[float, float, float] | None = None,
        start_error: tuple[float, float] = (0.03, 0.1),
        period: float = 0.117,
        duration: float = 60.0,
        noise: dict[str, Any] | None = None,
        name: str = "formation",
    ) -> Scenario:
        """Any tree from `(name, follows, reference, gains)` edges."""

@final
class DriveSession:
    """A real-time run being prepared: its scenario, its robots' links brought up, the frame
    slot Python feeds with `offer`. `run` runs it once. Use `lf.drive`, which feeds it from a
    libmotioncapture object in a thread of its own."""

    def __new__(
        cls,
        scenario: str | os.PathLike[str] | Scenario,
        *,
        bus: dict[str, str],
        period: float | None = None,
        duration: float | None = None,
        stale: float | None = None,
        stale_exit: float = 2.0,
        resume: bool = False,
        mcap: str | os.PathLike[str] | None = None,
        baud: int = 1000000,
    ) -> DriveSession:
        """Checks the scenario and the links (`bus`: robot name → serial port, one per robot),
        opens every link and brings its servos up (PING each, wheel mode, torque on). Raises
        ValueError for bad arguments, RuntimeError for a link or servo that fails (no wheel
        has been commanded then)."""
    @property
    def mocap_names(self) -> list[str]:
        """The motion capture's name of each robot, in robot index order."""
    def offer(self, frame: int, poses: list[tuple[int, float, float, float]]) -> bool:
        """The poses `(robot index, x, y, theta)` of frame number `frame`, just arrived;
        returns whether they completed a frame the loop can use (a robot's first pose is held
        until its next agrees with it, so the first frame is used at the second)."""
    def run(self) -> dict[str, Any]:
        """Runs the loop until the duration ends, a stop, or SIGINT; see `lf.drive`."""

SWEEP_COUNT_COLUMNS: list[str]

def sweep_points(
    scenario: str | os.PathLike[str] | Scenario,
    points: list[dict[str, Any]],
    *,
    noise: bool = True,
    duration: float | None = None,
    period: float | None = None,
) -> list[Scenario]:
    """The scenarios of a sweep, every point validated first (see `leader_follower.sweep`)."""

def sweep(scenarios: list[Scenario], runs: list[tuple[int, int]], keep: list[str] = ...) -> dict[str, Any]:
    """Runs `(point, seed)` pairs in parallel: metric columns, stops and kept arrays."""

@final
class NativeRun:
    """A finished run, held natively: its small fields at once, each array (and the summary and
    the scenario's TOML) built when Python first asks for it."""

    @property
    def name(self) -> str:
        """Short name of the scenario."""
    @property
    def seed(self) -> int:
        """The motion capture's seed."""
    @property
    def names(self) -> list[str]:
        """The robots' names in index order (`leader` first)."""
    @property
    def follows(self) -> list[str]:
        """Each robot's parent's name, `""` for the leader."""
    @property
    def footprint(self) -> tuple[float, float]:
        """The robots' wheel footprint (m)."""
    @property
    def stop(self) -> str | None:
        """Why the run ended early, or None."""
    def __len__(self) -> int:
        """Samples in the run."""
    def write_ros2_bag(self, dir: str | os.PathLike[str]) -> None:
        """Writes the run as a ROS 2 bag in the new directory `dir`, as `lf run --ros2-bag`."""
    def array(self, name: str) -> Any:
        """One of the run's arrays by name (the fields of `Run`, before their
        renaming; `"summary"` the CLI's metrics as a dict, `"scenario_toml"` the scenario),
        built anew on each call: the Python classes keep what they asked for."""

def builtin_scenarios() -> list[tuple[str, str]]:
    """The built-in scenarios as `(name, description)` pairs."""

def simulate(
    scenario: str | os.PathLike[str] | Scenario,
    *,
    noise: bool = True,
    seed: int = 0,
    duration: float | None = None,
    period: float | None = None,
    overrides: dict[str, Any] | None = None,
) -> NativeRun:
    """Runs a scenario; its arrays are built on demand (see `leader_follower.Run`)."""

def simulate_logged(
    scenario: str | os.PathLike[str] | Scenario,
    *,
    noise: bool = True,
    seed: int = 0,
    duration: float | None = None,
    period: float | None = None,
    overrides: dict[str, Any] | None = None,
    mcap: str | None = None,
    live: str | None = None,
    speed: str = "1",
    wait: bool = True,
    ready: Callable[[str, str], None] | None = None,
) -> NativeRun:
    """`simulate`, logged through the Foxglove SDK to an MCAP file and/or a live WebSocket
    server (see `leader_follower.simulate`)."""

def simulate_many(
    scenario: str | os.PathLike[str] | Scenario,
    *,
    seeds: list[int],
    noise: bool = True,
    duration: float | None = None,
    period: float | None = None,
    overrides: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Runs one scenario per seed in parallel with the GIL released: the arrays of `simulate`
    stacked to (S, N, 3) or (S, N, 4), NaN-padded after a run that stopped early, with `t`,
    `seeds` and `summaries` (one summary per run, in order)."""

def relative(leader: NDArray[np.float64], follower: NDArray[np.float64]) -> NDArray[np.float64]:
    """Relative coordinates `eta = [d, alpha, theta_F]`, eq. (2), of leader and follower poses
    (N, 3) each; alpha wrapped to (-pi, pi]."""

def b_inverse(alpha: NDArray[np.float64], distance: NDArray[np.float64]) -> NDArray[np.float64]:
    """The closed-form inverse of B(alpha, d), eq. (5), for arrays alpha and d (N,): (N, 3, 3)."""

def follower_law(
    leader: NDArray[np.float64],
    follower: NDArray[np.float64],
    u_leader: NDArray[np.float64],
    eta_ref: NDArray[np.float64],
    eta_ref_rate: NDArray[np.float64],
    *,
    gains: tuple[float, float, float],
    min_distance: float = 0.05,
) -> NDArray[np.float64]:
    """The follower law, eq. (6)-(7), row by row: poses, the leader's twist and the reference
    `eta_ref`, `eta_ref_rate` (N, 3) each, gains `(k_d, k_alpha, k_theta)`. Returns u_F (N, 3).
    A row the law refuses (too close, non-finite) raises ValueError naming the row."""

def leader_law(
    pose: NDArray[np.float64],
    target_pose: NDArray[np.float64],
    target_velocity: NDArray[np.float64],
    *,
    gains: tuple[float, float, float] = (0.1, 0.1, 0.02),
) -> NDArray[np.float64]:
    """The leader's tracking law, row by row: its pose, the target pose and the target's world
    velocity `[vx, vy, omega]` (N, 3) each, gains `(k_x, k_y, k_theta)`. Returns u_L (N, 3)."""

def sincos(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """`(sin x, cos x)` of a float64 array (N,) by `lf_core::trig` (one text for one
    robot and for lanes of many, within 1 ulp; not yet the laws', which use libm's)."""

def atan2(y: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
    """`atan2(y, x)` of float64 arrays (N,) by `lf_core::trig`."""

def wheel_speeds(
    twist: NDArray[np.float64], *, geometry: tuple[float, float, float] = (0.10, 0.05, 0.0275)
) -> NDArray[np.float64]:
    """Wheel speeds (N, 4), rad/s, of body twists (N, 3), eq. (14); `geometry = (L, l, r)` in m."""

def saturate(
    twist: NDArray[np.float64],
    *,
    limit: float = 49.21828490624009,
    geometry: tuple[float, float, float] = (0.10, 0.05, 0.0275),
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Scales each twist (N, 3) so that no wheel exceeds `limit` (rad/s), keeping its direction.
    Returns `(twists (N, 3), wheel speeds (N, 4), acted (N,) bool)`."""

def safety_filter(
    positions: NDArray[np.float64],
    velocities: NDArray[np.float64],
    *,
    separation: float,
    rate: float,
    sensing: float = ...,
    mode: str = "decentralized",
) -> NDArray[np.float64]:
    """The safety filter between robots (docs/safety.md): planar world `velocities` (N, 2) of
    robots at `positions` (N, 2), filtered so that `ḣ_ij ≥ −rate h_ij` with
    `h_ij = |p_i − p_j|² − separation²` for every pair within `sensing` (m): `mode =
    "decentralized"` each robot's own QP with half of each pair's responsibility (exact, by
    active sets), `"centralized"` one QP of all robots (Clarabel). A robot whose velocity
    already satisfies every constraint keeps it bit for bit. Returns (N, 2)."""
