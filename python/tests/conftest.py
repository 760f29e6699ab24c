"""Shared helpers: the `lf` binary's CSV for the same arguments as a Python run."""

from __future__ import annotations

import functools
import os
import importlib.util
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _free_udp_port():
    spec = importlib.util.spec_from_file_location("free_udp_port", ROOT / "scripts" / "free_udp_port.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.free_udp_port


# A UDP port free on loopback for `lf drive --vicon`, below the kernel's ephemeral range
# (scripts/free_udp_port.py says why).
free_udp_port = _free_udp_port()


@functools.cache
def lf_binary() -> Path:
    """The release `lf` binary as the README's first command builds it (without DDS), and the
    `lf-ros2` beside it that its `--ros2` commands run; brought up to date by cargo."""
    build = ["cargo", "build", "--release", "-q", "-p", "lf-cli"]
    subprocess.run([*build, "--features", "ros2", "--bin", "lf-ros2"], cwd=ROOT, check=True)
    subprocess.run([*build, "--bin", "lf"], cwd=ROOT, check=True)
    return Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "lf"


@pytest.fixture(scope="session")
def cli_csv(tmp_path_factory):
    """Runs `lf run ... --csv` and returns (header, values)."""

    def run(*args: str) -> tuple[list[str], np.ndarray]:
        out = tmp_path_factory.mktemp("cli")
        csv = out / "run.csv"
        subprocess.run(
            [str(lf_binary()), "run", *args, "--csv", str(csv), "--mcap", str(out / "run.mcap")],
            check=True,
            capture_output=True,
        )
        header = csv.read_text().splitlines()[0].split(",")
        return header, np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)

    return run


@pytest.fixture(scope="session")
def cli_mcap(tmp_path_factory):
    """Runs `lf run ... --mcap` and returns the MCAP path."""

    def run(*args: str) -> Path:
        out = tmp_path_factory.mktemp("mcap")
        path = out / "run.mcap"
        subprocess.run([str(lf_binary()), "run", *args, "--mcap", str(path)], check=True, capture_output=True)
        return path

    return run


def start_plant(scenario: str, vicon_to: int, *extra: str) -> tuple[subprocess.Popen, dict[str, str]]:
    """`lf plant SCENARIO --vicon-to 127.0.0.1:PORT ...` running, and its buses by robot (from
    the lines it prints before it starts)."""
    p = subprocess.Popen(
        [str(lf_binary()), "plant", scenario, "--vicon-to", f"127.0.0.1:{vicon_to}", *extra],
        stdout=subprocess.PIPE,
        text=True,
    )
    buses = {}
    assert p.stdout is not None
    for line in p.stdout:
        words = line.split()
        if words[0] == "bus":
            buses[words[1]] = words[2]
        if words[0] == "vicon":
            break
    return p, buses
