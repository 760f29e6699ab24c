"""No argv crashes `lf`: hypothesis builds command lines from each command's own flags (read
from its `--help`) with values of the right and the wrong kind (0, negative, NaN, ±inf, huge,
tiny, empty, text, lists, ranges, paths that are not there), and every scenario field set out
of range through `lf sweep --set` (files: the scenario_toml fuzz target), and every run returns
0; or 2, input refused, with a line that names the input (`names_its_input`); or 1, a run that
failed, with lf's line saying why; never a panic (exit 101), a signal or a hang. The flags that
wait for a person (`--live`, which serves until Ctrl-C) or for a lab (`lf drive`'s and
`lf plant`'s run time) are held to short runs so that every case ends."""

from __future__ import annotations

import os
import re
import subprocess
from functools import cache

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from conftest import ROOT, lf_binary  # noqa: E402

COMMANDS = ["run", "sweep", "drive", "plant", "replay", "list"]
# Flags set by the harness (a bounded run), not generated.
HELD = {
    "drive": ["--duration", "0.3", "--stale-exit", "0.3", "--start-timeout", "0.3"],
    "plant": ["--duration", "0.3"],
}
# Never generated: they wait for a person (--live serves until Ctrl-C) or are the harness's.
SKIPPED = {"live", "help", "version", "duration", "stale-exit", "start-timeout"}

VALUES = [
    "0", "-1", "1", "0.5", "-0.0", "nan", "NaN", "inf", "-inf", "1e308", "-1e308", "1e-308", "5e-324",
    "18446744073709551616", "4294967296", "", " ", "abc", "1,2", ",", "0..3", "3..0", "0..", "..",
    "k_d=0.1,0.2", "k_d=", "=1", "nope=1", "leader=missing-port", "leader", "127.0.0.1:0", ":", "[::1]:0",
    "missing/x.mcap", "out.csv", "wide", "long", "estimated", "max", "twist:/{robot}/cmd_vel", "tf:/tf",
    "pose:", "named:/poses", "world", "\u00e9\u00e9", "-", "--",
]
SCENARIOS = ["experiment1", "wedge5", "nope", "", str(ROOT / "scenarios" / "chain10.toml"), "missing.toml"]


# Values of the kind a flag's placeholder names, to get past the parser to the checks.
NUMBERS = ["0", "-1", "1", "0.5", "2", "-0.0", "nan", "inf", "-inf", "1e308", "1e-308", "5e-324", "1e9"]
INTEGERS = ["0", "1", "7", "-1", "4294967296", "18446744073709551616"]
# Relative only: each case runs in a folder of its own, and as root a flag like --capture would
# create an absolute path's folders (a run here once made /nonexistent/x.mcap, which broke the
# catalogue's "cannot be created" row for the next run on the machine).
PATHS = ["out.csv", "out.mcap", "bag", "missing/x", "", "."]
TYPED = {"S": NUMBERS, "X": NUMBERS, "HZ": NUMBERS, "N": INTEGERS, "PATH": PATHS, "DIR": PATHS, "FILE.csv": PATHS}


@cache
def flags(command: str) -> list[tuple[str, str | None]]:
    """Each `--flag` of `lf COMMAND --help`, and its value's placeholder (None: a switch)."""
    text = subprocess.run([str(lf_binary()), command, "--help"], capture_output=True, text=True, check=True).stdout
    found = []
    for m in re.finditer(r"^\s+(?:-\w, )?--([\w-]+)(?: [<\[]+([^>\]]+)[>\]]+)?", text, re.M):
        if m.group(1) not in SKIPPED:
            found.append((m.group(1), m.group(2)))
    return found


# What a command needs to get past clap: its poses' source, or where the lab's go.
NEEDED = {
    "drive": [["--vicon", "127.0.0.1:0"], ["--ros2"]],
    "plant": [["--vicon-to", "127.0.0.1:9"], ["--ros2"]],
}


@cache
def overrides() -> list[str]:
    """Every override `lf sweep --set` takes, as its refusal of an unknown one lists them."""
    p = subprocess.run([str(lf_binary()), "sweep", "experiment1", "--set", "nope=1"], capture_output=True, text=True)
    listed = p.stderr.split("use one of ")[1].split(", or a dotted path")[0]
    return [name.strip() for name in listed.split(",")] + ["noise__sigma_xy", "robot__wheel_radius", "leader__initial_pose"]


# Field values of every kind, TOML: out of range, of the wrong type, empty, arrays of the
# wrong length.
FIELD_VALUES = ["0", "-1", "nan", "inf", "-inf", "1e308", "1e-308", "0.5", "true", '"x"', "[]", "[1.0]", "[0.1, 0.1, 0.02]",
                "[nan, 0, 0]", "marching", "rigid_body", "{}", "{ k_d = -1 }", "", "1,2", "[1e308, 1e308, 1e308]"]


@st.composite
def argv(draw) -> list[str]:
    command = draw(st.sampled_from(COMMANDS))
    args = [command]
    if command == "list":
        return args + draw(st.lists(st.sampled_from(VALUES), max_size=2))
    if command != "replay" or draw(st.booleans()):
        args.append(draw(st.sampled_from(SCENARIOS if command != "replay" else ["missing.mcap", "", "x"])))
    known = flags(command)
    chosen = draw(st.lists(st.sampled_from(known), max_size=5, unique_by=lambda f: f[0])) if known else []
    given_names = {name for name, _ in chosen}
    if command in NEEDED and draw(st.integers(0, 4)) > 0:
        needed = draw(st.sampled_from(NEEDED[command]))
        if needed[0].lstrip("-") not in given_names:
            args += needed
    for name, placeholder in chosen:
        if placeholder is None:
            args.append(f"--{name}")
        else:
            pool = TYPED.get(placeholder, VALUES) if draw(st.booleans()) else VALUES
            # `--flag=value`: a value that starts with `-` is the flag's, not another flag.
            args.append(f"--{name}={draw(st.sampled_from(pool))}")
    if command == "run" and "no-mcap" not in given_names and draw(st.booleans()):
        args.append("--no-mcap")
    if command == "sweep" and "set" not in given_names:
        # Every scenario field, set out of range: the sweep's points check each.
        for _ in range(draw(st.integers(0, 2))):
            args.append(f"--set={draw(st.sampled_from(overrides()))}={draw(st.sampled_from(FIELD_VALUES))}")
    return args + HELD.get(command, [])


def said(stderr: str) -> str:
    """What went wrong, as lf says it: its last `lf: ` line, or clap's `error: ` paragraph (its
    usage errors name the argument on the line after, as in "required arguments were not
    provided:\n  <LOG>")."""
    lines = stderr.splitlines()
    ours = [line for line in lines if line.startswith("lf: ")]
    if ours:
        return ours[-1]
    for i, line in enumerate(lines):
        if line.startswith("error: "):
            block = [line]
            for more in lines[i + 1 :]:
                if not more.strip():
                    break
                block.append(more)
            return " ".join(block)
    return ""


def names_its_input(command: str, args: list[str], text: str) -> bool:
    """Whether a refusal says which input was wrong: it names a flag of the command (given or
    missing, `--bus`), a positional (`<LOG>`), a scenario field (`k_d`, `duration_secs`: every
    field the `--set` values name), or quotes or repeats a value that was given (clap's
    "unexpected argument '-i'" for `-inf`, "unknown scenario 'nope'")."""
    if any(f"--{name}" in text for name, _ in flags(command)) or re.search(r"<[A-Z_]+>", text):
        return True
    values = [a.partition("=")[2] if a.startswith("--") else a for a in args]
    fields = [v.partition("=")[0] for a, v in zip(args, values) if a.startswith("--set=")]
    if any(v and v in text for v in values + fields):
        return True
    return any(any(q in a for a in args) for q in re.findall(r"'([^']*)'", text))


@settings(max_examples=400, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(args=argv())
def test_no_command_line_crashes_lf(args, tmp_path_factory):
    cwd = tmp_path_factory.mktemp("argv")
    env = dict(os.environ, ROS_DOMAIN_ID="231", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    try:
        p = subprocess.run([str(lf_binary()), *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired:
        pytest.fail(f"lf {' '.join(args)}: still running after 60 s")
    assert p.returncode in (0, 1, 2), (args, p.returncode, p.stderr[-2000:])
    assert "panicked" not in p.stderr and "RUST_BACKTRACE" not in p.stderr, (args, p.stderr[-2000:])
    if p.returncode != 0:
        # What went wrong, said: lf's own line, or clap's usage error.
        text = said(p.stderr)
        assert text, (args, p.returncode, p.stderr[-2000:])
        if p.returncode == 2:
            assert names_its_input(args[0], args, text), (args, text)
