"""No call of `leader_follower` crashes the process: hypothesis calls every public function and
constructor, and the methods of a `Scenario`, with generated arguments of the right and the
wrong types (0, negative, NaN, ±inf, huge, tiny, empty, strings, None, lists, mismatched
shapes, wrong dtypes, non-contiguous arrays) and keyword mixes. Each call returns or raises
`ValueError`, `TypeError` or `OverflowError` (PyO3's for an integer that does not fit) that
names what was wrong (see `names_its_input`); a Rust panic surfacing as `PanicException`, any
other exception, a message that names nothing, a closed standard stream, an abort or a
segfault fails.

Run as a script so that it can run under an address-space limit (python/tests/test_api_calls.py
does, for about 30 s): `python python/tests/api_calls.py [--examples N]` (default 300; a longer
run: `--examples 20000`). Exits 0 when every call behaved, 1 with the first one that did not.
`lf.drive` is left out: it needs a motion capture and servo links (its refusals are in
python/tests/test_catalogue.py)."""

from __future__ import annotations

import argparse
import inspect
import math
import os
import re
import sys
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import leader_follower as lf

HERE = Path(__file__).resolve().parent
ALLOWED = (ValueError, TypeError, OverflowError)

SCALARS = [0, 1, -1, 2, 0.0, -0.0, 0.5, -0.5, 1e-308, 5e-324, 1e308, -1e308, math.nan, math.inf, -math.inf, 2**64, -(2**63) - 1, True, None]
STRINGS = ["", "experiment1", "wedge5", "nope", "k_d", "centralized", "decentralized", "rigid_body", "\x00", "é" * 3]


def arrays() -> st.SearchStrategy:
    """numpy arrays of every kind: shapes (0,), (2,), (3,), (2, 2), (2, 3), (3, 2); float64,
    float32, int64, bool, object, complex dtypes; edge values; non-contiguous views."""
    shapes = st.sampled_from([(0,), (2,), (3,), (4,), (2, 2), (2, 3), (3, 2), (1, 3), (0, 2)])
    dtypes = st.sampled_from([np.float64, np.float32, np.int64, np.bool_, np.complex128, object])
    fill = st.sampled_from([0.0, 1.0, -1.0, 0.3, math.nan, math.inf, 1e308])

    @st.composite
    def build(draw):
        shape, dtype, value = draw(shapes), draw(dtypes), draw(fill)
        try:
            a = np.full(shape, value).astype(dtype)
        except (OverflowError, ValueError):
            a = np.zeros(shape, dtype=dtype)
        if draw(st.booleans()) and a.ndim >= 1 and a.shape[0] > 0:
            a = np.repeat(a, 2, axis=0)[::2]  # a non-contiguous view of the same shape
        return a

    return build()


def values() -> st.SearchStrategy:
    leaf = st.one_of(
        st.sampled_from(SCALARS),
        st.sampled_from(STRINGS),
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(min_value=-(2**70), max_value=2**70),
        arrays(),
    )
    return st.one_of(
        leaf,
        st.lists(st.one_of(st.sampled_from(SCALARS), st.floats()), max_size=4),
        st.tuples(st.floats(), st.floats(), st.floats()),
        st.dictionaries(st.sampled_from(["k_d", "k_alpha", "nope", "", "leader"]), st.lists(st.sampled_from(SCALARS), max_size=3), max_size=2),
        st.lists(st.lists(st.floats(-2, 2), min_size=2, max_size=2), max_size=4),
    )


def paths(tmp: Path) -> list[str]:
    """Paths of every kind for `read_mcap` and `Scenario.load`, in `tmp`: none there, a folder,
    an empty file, text, a real log, a real scenario."""
    (tmp / "empty.mcap").write_bytes(b"")
    (tmp / "text.mcap").write_text("not a log")
    (tmp / "bad.toml").write_text("name = 1")
    return [str(tmp / "none.mcap"), str(tmp), str(tmp / "empty.mcap"), str(tmp / "text.mcap"), str(tmp / "bad.toml"),
            str(HERE / "data" / "wedge5_3s_json.mcap"), str(HERE.parent.parent / "scenarios" / "chain10.toml")]


def bounded(name: str, kwargs: dict) -> dict:
    """Runs short enough to call hundreds of times: a simulation's duration and period from
    values that are refused or small, seeds few."""
    out = dict(kwargs)
    if "duration" in out and isinstance(out["duration"], (int, float)) and not isinstance(out["duration"], bool):
        d = out["duration"]
        out["duration"] = d if (not math.isfinite(d) or d <= 0 or d > 1e6) else min(d, 3.0)
    if "period" in out and isinstance(out["period"], (int, float)) and not isinstance(out["period"], bool):
        p = out["period"]
        out["period"] = p if (not math.isfinite(p) or p <= 0) else max(p, 0.01)
    if name in ("simulate_many", "sweep") and "seeds" in out:
        s = out["seeds"]
        if isinstance(s, (list, tuple)) and len(s) > 4:
            out["seeds"] = s[:4]
    return out


def callables() -> list[tuple[str, object]]:
    found = []
    for name in ["b_inverse", "follower_law", "leader_law", "relative", "saturate", "wheel_speeds", "safety_filter",
                 "simulate", "simulate_many", "sweep", "read_mcap", "builtin_scenarios"]:
        found.append((name, getattr(lf, name)))
    for name in ["from_toml", "load"]:
        found.append((f"Scenario.{name}", getattr(lf.Scenario, name)))
    for name in ["lattice", "chain", "wedge", "from_edges"]:
        found.append((f"Formation.{name}", getattr(lf.Formation, name)))
    for name in ["wheel_packet", "wheel_registers", "sync_write", "ping", "read", "write", "parse_status", "setup_packets"]:
        found.append((f"dynamixel.{name}", getattr(lf.dynamixel, name)))
    return found


def parameters(f) -> list[inspect.Parameter]:
    try:
        return list(inspect.signature(f).parameters.values())
    except (TypeError, ValueError):
        return [inspect.Parameter(f"arg{i}", inspect.Parameter.POSITIONAL_ONLY) for i in range(4)]


@st.composite
def call(draw, targets, path_values):
    name, f = draw(st.sampled_from(targets))
    args, kwargs = [], {}
    for p in parameters(f):
        if p.kind is p.VAR_POSITIONAL or p.kind is p.VAR_KEYWORD:
            continue
        optional = p.default is not p.empty
        if optional and draw(st.booleans()):
            continue  # left at its default
        value = draw(st.one_of(values(), st.sampled_from(path_values)) if p.name in ("path", "scenario", "text", "name_or_path") else values())
        if p.name == "scenario" and draw(st.booleans()):
            value = draw(st.sampled_from(["experiment1", "wedge5", "chain10", "nope", ""]))
        if p.kind is p.POSITIONAL_ONLY or (p.kind is p.POSITIONAL_OR_KEYWORD and not optional and draw(st.booleans())):
            args.append(value)
        else:
            kwargs[p.name] = value
    if draw(st.integers(0, 9)) == 0:
        kwargs[draw(st.sampled_from(["nope", "seed", "noise", "gains"]))] = draw(values())
    return name, f, args, bounded(name, kwargs)


# Python's own refusal of a call's shape (too many positional arguments, an unexpected
# keyword): it names the function and what was wrong with the call, not one argument.
ARITY = re.compile(r"positional argument|keyword argument|takes no arguments")


def names_its_input(e: BaseException, f, args: list, kwargs: dict) -> bool:
    """Whether an error says which input was wrong: it names a parameter of the call (in its
    message, or in the note PyO3 adds, "while processing 'id'"), or quotes the text that was
    given (the unknown scenario 'nope', the path that is not a log), or is Python's refusal of
    the call's shape."""
    text = " ".join([str(e), *getattr(e, "__notes__", ())])
    if ARITY.search(text):
        return True
    names = {p.name for p in parameters(f)} | set(kwargs)
    if any(re.search(rf"(?<!\w){re.escape(n)}(?!\w)", text) for n in names):
        return True
    return any(isinstance(v, str) and (repr(v) in text or (v != "" and v in text)) for v in [*args, *kwargs.values()])


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--examples", type=int, default=300)
    examples = parser.parse_args().examples
    # What the calls write (a log named by a generated string) goes to a folder of its own,
    # removed at the end.
    work = tempfile.TemporaryDirectory()
    os.chdir(work.name)
    targets, path_values = callables(), paths(Path(work.name))
    bad: list[str] = []
    # stdin, stdout and stderr, kept to put back if a call closes one (a failure).
    saved = {fd: os.dup(fd) for fd in (0, 1, 2)}

    @settings(max_examples=examples, deadline=None, database=None, suppress_health_check=list(HealthCheck))
    @given(c=call(targets, path_values))
    def each(c):
        name, f, args, kwargs = c
        try:
            result = f(*args, **kwargs)
            if name == "Scenario.load" or name == "Scenario.from_toml":
                # A scenario's methods too, with generated overrides.
                result.with_overrides(**{"k_d": 0.1})
                result.to_toml()
        except ALLOWED as e:
            if not names_its_input(e, f, args, kwargs):
                bad.append(f"{name}(*{args!r}, **{kwargs!r}) raised {type(e).__name__} naming no input: {e}")
                raise AssertionError(bad[-1]) from None
        except BaseException as e:  # PanicException derives from BaseException
            bad.append(f"{name}(*{args!r}, **{kwargs!r}) raised {type(e).__name__}: {e}")
            raise
        for fd in (0, 1, 2):
            try:
                os.fstat(fd)
            except OSError:
                os.dup2(saved[fd], fd)
                bad.append(f"{name}(*{args!r}, **{kwargs!r}) closed the process's file descriptor {fd}")
                raise AssertionError(bad[-1]) from None

    try:
        each()
    except BaseException as e:
        print(bad[-1] if bad else f"the property itself failed: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    os.chdir(HERE)
    work.cleanup()
    print(f"api calls: {examples} examples, every call returned or raised {', '.join(e.__name__ for e in ALLOWED)} naming its input")
    return 0


if __name__ == "__main__":
    sys.exit(main())
