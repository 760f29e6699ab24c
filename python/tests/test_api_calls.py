"""No call of the Python API crashes the process (python/tests/api_calls.py, hypothesis), run
in a child process under an address-space limit: a call that aborts, segfaults, panics or
asks for memory without bound fails this test instead of the suite."""

from __future__ import annotations

import resource
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("hypothesis")

# The child's address space: the interpreter, numpy, the extension and its threads' stacks
# fit in well under this; a call that tried to allocate without bound would hit it.
ADDRESS_SPACE = 6 << 30


def limit() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))


def test_no_call_of_the_api_crashes_the_process():
    script = Path(__file__).with_name("api_calls.py")
    p = subprocess.run(
        [sys.executable, "-W", "ignore", str(script), "--examples", "800"],
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=limit,
    )
    assert p.returncode == 0, (p.returncode, p.stdout[-2000:], p.stderr[-4000:])
    assert "naming its input" in p.stdout


def test_read_mcap_refuses_a_file_descriptor_and_leaves_it_open():
    """Found by the property: `read_mcap(1)` handed 1 to `open`, which took it for stdout's
    file descriptor and closed it."""
    import os

    import leader_follower as lf

    for fd in (1, 2):
        with pytest.raises(TypeError, match="PathLike"):
            lf.read_mcap(fd)
        os.fstat(fd)  # still open
