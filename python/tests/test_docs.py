"""The docs cannot rot: every command and snippet shown in README.md and docs/*.md is run here.

Fenced blocks by their info string:
- ``sh``: each line a command (``\\`` continues it), run with bash, must exit 0. Lines with
  ``cargo`` run in the checkout (cargo needs the workspace; what they write is git-ignored);
  the others in a scratch folder that links the checkout's ``scenarios``, ``foxglove``,
  ``examples`` and holds copies of ``docs`` and ``tests`` (so a command that regenerates a
  figure writes the copy). ``lf`` is the release binary, ``python`` this interpreter. A
  ``--live`` command is watched as a person would: a WebSocket client subscribes (unless
  ``--no-wait``), and Ctrl-C (SIGINT) ends it once it says it is serving the finished run.
- ``python``: the page's snippets in one namespace, in order, in the scratch folder.
- ``toml``: a scenario file, which must validate (``Scenario.from_toml``).
- ``text``: output and usage synopses, shown only; two commands that the test command runs
  itself before this test: ``bash scripts/check.sh`` (it runs this test: here it would
  recurse) and the package's install (a second full build of the extension); and the lab's
  ``lf drive`` and ``lf.drive`` of docs/real-robots.md, which need the lab (its network and
  serial ports): the dry run against ``lf plant`` beside them is run, and ``lf.drive`` with
  libmotioncapture's mock backend is python/tests/test_drive.py.
"""

from __future__ import annotations

import asyncio
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import leader_follower as lf

from conftest import ROOT, lf_binary
from test_foxglove import first_messages

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)


def blocks(page: Path, kind: str) -> list[str]:
    return [body for info, body in FENCE.findall(page.read_text()) if info == kind]


def commands(body: str) -> list[str]:
    """The commands of an ``sh`` block: continuation lines joined, comments dropped."""
    joined = body.replace("\\\n", " ")
    out = []
    for line in joined.splitlines():
        line = re.sub(r"\s+#.*$", "", line).strip()
        if line and not line.startswith("#"):
            out.append(line)
    return out


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    """A folder laid out like the checkout for the docs' relative paths, and the PATH with
    ``lf`` and this Python's folder (its ``python``, with its packages) first."""
    d = tmp_path_factory.mktemp("docs")
    for name in ("scenarios", "foxglove", "examples"):
        (d / name).symlink_to(ROOT / name)
    shutil.copytree(ROOT / "docs", d / "docs")
    shutil.copytree(ROOT / "tests", d / "tests")
    bin_dir = d / "bin"
    bin_dir.mkdir()
    (bin_dir / "lf").symlink_to(lf_binary())
    env = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    return d, env


def run_live(command: str, cwd: Path, env: dict[str, str]) -> None:
    """Runs a ``--live`` command as a viewer would, then Ctrl-C; it must exit 0."""
    p = subprocess.Popen(["bash", "-c", f"exec {command}"], cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = None
        assert p.stdout is not None and p.stderr is not None
        for line in p.stdout:
            if line.startswith("live "):
                url = line.split()[1]
                break
        assert url and url.startswith("ws://"), f"{command}: no live address"
        if "--no-wait" not in command:
            asyncio.run(asyncio.wait_for(first_messages(url, "/tf"), 30))
        deadline = time.monotonic() + 120
        for line in p.stderr:
            if "serving it until Ctrl-C" in line or time.monotonic() > deadline:
                break
        p.send_signal(signal.SIGINT)
        assert p.wait(timeout=30) == 0, f"{command}: exit {p.returncode}"
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_shell_commands_run(page, scratch):
    cwd, env = scratch
    for body in blocks(page, "sh"):
        for command in commands(body):
            if "--live" in command:
                run_live(command, cwd, env)
                continue
            # Cargo and the project's scripts run from the checkout; the rest where a user is.
            where = ROOT if "cargo " in command or command.startswith("bash scripts/") else cwd
            done = subprocess.run(["bash", "-c", command], cwd=where, env=env, capture_output=True, text=True, timeout=600)
            assert done.returncode == 0, f"{page.name}: {command}\n{done.stderr[-2000:]}"
            if "scripts/hil.sh" in command:
                # The line the page shows, with this run's numbers.
                assert re.search(r"^hil: board=(m3|m4f) robots=2 chips=2 worst_true_e_d_mm=[0-9.]+ ", done.stdout, re.M), done.stdout


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_python_snippets_run(page, scratch, monkeypatch):
    cwd, _ = scratch
    monkeypatch.chdir(cwd)
    namespace: dict[str, object] = {"__name__": "__docs__"}
    for body in blocks(page, "python"):
        exec(compile(body, f"{page.name} snippet", "exec"), namespace)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.name)
def test_toml_snippets_are_valid_scenarios(page):
    for body in blocks(page, "toml"):
        assert lf.Scenario.from_toml(body, origin=f"{page.name} snippet").sample_count > 0


def test_every_block_is_of_a_known_kind():
    """A block with another info string (or none) would be neither run nor said to be output."""
    for page in PAGES:
        for info, body in FENCE.findall(page.read_text()):
            assert info in {"sh", "python", "toml", "text"}, f"{page.name}: a ```{info} block:\n{body}"


def test_the_only_commands_not_run_are_the_test_command_and_the_install():
    not_run = {
        body.strip()
        for page in PAGES
        for body in blocks(page, "text")
        if re.search(r"^\s*(bash|cargo|lf|python3?|pip|\.venv)\b(?!.*<)", body, re.M)
    }
    lab = next(b.strip() for b in not_run if b.startswith("lf drive experiment1 --vicon 192.168.10.2:51001"))
    assert not_run == {"bash scripts/check.sh", "python3 -m venv .venv && .venv/bin/pip install .", lab}, not_run
    # The lab's Python (a real Vicon and serial ports) is shown as text too; its mock run is
    # python/tests/test_drive.py.
    python_lab = [b for b in blocks(ROOT / "docs" / "real-robots.md", "text") if "motioncapture.connect(\"vicon\"" in b]
    assert len(python_lab) == 1 and (ROOT / "python" / "tests" / "test_drive.py").exists()
    dry_run = "".join(blocks(ROOT / "docs" / "real-robots.md", "sh"))
    assert "lf plant experiment1" in dry_run and "lf drive experiment1" in dry_run and "lf replay" in dry_run
    check = (ROOT / "scripts" / "check.sh").read_text()
    assert 'pip install -q ".[test,dask]"' in check and "python3 -m venv .venv" in check
