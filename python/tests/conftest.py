"""Shared helpers: the `lf` binary's CSV for the same arguments as a Python run."""

from __future__ import annotations

import functools
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


@functools.cache
def lf_binary() -> Path:
    """The release `lf` binary, brought up to date by cargo once per session."""
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "lf-cli", "--bin", "lf"], cwd=ROOT, check=True)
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
