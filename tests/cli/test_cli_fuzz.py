"""Fuzzing the command line: every outcome is success (0) or one clear line and status 2.

Arguments are drawn from small valid values mixed with junk (negative, zero,
NaN, inf, 1e400, words, empty strings).  Sizes are capped so that every run
that succeeds is tiny; the process pool is never used (``--workers 1``).  Sizes
far beyond the caps are drawn too: the estimate before the run refuses them (status 2,
in milliseconds), so they cost nothing.  ``analyze`` reads small generated files, good
and corrupted; ``reproduce`` gets ``--list`` or invalid arguments only.
"""

import os
import tempfile

import pytest

from tests.cli_helpers import run_cli

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

JUNK = st.sampled_from(["-1", "0", "nan", "inf", "-inf", "1e400", "abc", "", " ", "1.5", "-0",
                        "1,2", "NaN", "0x10", "1e-400"])


def _mostly(valid):
    """Valid text four times in five, junk otherwise (so that many runs get to the work)."""
    return st.one_of(valid, valid, valid, valid, JUNK)


def _ints(lo, hi):
    return _mostly(st.integers(lo, hi).map(str))


def _reals(lo, hi):
    return _mostly(st.floats(lo, hi, allow_nan=False).map(repr))


#: Per command: option -> strategy of its text value (None: a flag).
COMMANDS = {
    "network": {"--width": _ints(1, 12), "--height": _ints(2, 12), "--ov": _reals(0, 1.1),
                "--p-sym": _reals(0, 1.1), "--weight-disorder": _reals(0, 1.1),
                "--seed": _ints(0, 5), "--i0": _ints(0, 13), "--displacement": None},
    "susceptibility": {"--width": _ints(1, 10), "--height": _ints(2, 10),
                       "--ov": _reals(0, 0.3), "--p-sym": _reals(0, 1.1),
                       "--samples": _ints(0, 3), "--seed": _ints(0, 5),
                       "--block-size": _ints(0, 3),
                       "--solver": st.sampled_from(["auto", "exact", "cg", "bogus"])},
    "distribution": {"--width": _ints(1, 10), "--height": _ints(4, 10),
                     "--heights": _mostly(st.lists(st.integers(0, 6), min_size=1,
                                                   max_size=3).map(
                         lambda v: ",".join(map(str, v)))),
                     "--samples": _ints(0, 3), "--p-sym": _reals(0, 1.1),
                     "--fit-window": _mostly(st.tuples(_reals(-30, 50), _reals(-30, 50)).map(
                         ",".join)),
                     "--bins-per-decade": _ints(0, 5)},
    "ladder": {"--length": _ints(3, 12), "--ov": _reals(0, 1.1), "--samples": _ints(1, 6),
               "--seed": _ints(0, 3), "--bootstrap": _ints(0, 5)},
    "rigidity": {"--width": _ints(1, 10), "--height": _ints(2, 10), "--ov": _reals(0, 1.1),
                 "--seed": _ints(0, 3), "--order": st.sampled_from(["auto", "index", "nope"]),
                 "--regions": None},
    "percolation": {"--size": _ints(1, 8), "--p": _mostly(st.lists(
        st.floats(0, 1.1, allow_nan=False), min_size=1, max_size=3).map(
        lambda v: ",".join(map(repr, v)))), "--samples": _ints(0, 3),
        "--seed": _ints(0, 3)},
}
#: Where the generated files go (one directory for the whole fuzz), and a plain file in it
#: (a directory below it cannot be created: a bad --out).
_FILES = tempfile.mkdtemp(prefix="isostat-fuzz-")
_BLOCKER = os.path.join(_FILES, "a-file")
open(_BLOCKER, "w").close()

COMMANDS.update({
    "packing": {"--grains": _mostly(st.one_of(st.integers(2, 12), st.integers(2, 12),
                                              st.integers(10**7, 10**9)).map(str)),
                "--stiffness": _reals(1e3, 1e6), "--polydispersity": _reals(0, 0.35),
                "--seed": _ints(0, 3), "--tol": _reals(1e-6, 1e-2),
                "--protocol": st.sampled_from(["gravity", "isotropic", "nope"]),
                "--perturb-weight": _reals(-0.5, 0.5)},
    "instability": {"--width": _mostly(st.one_of(st.integers(1, 12), st.integers(1, 12),
                                                 st.just(10**5)).map(str)),
                    "--height": _mostly(st.one_of(st.integers(2, 12), st.integers(2, 12),
                                                  st.sampled_from([10**5, 10**8])).map(str)),
                    "--overload": _reals(-1.5, 3), "--ov": _reals(0, 0.2),
                    "--samples": _ints(0, 3), "--seed": _ints(0, 3),
                    "--p-sym": _reals(0, 1.1), "--load-row": _ints(-1, 13)},
    "percolation --sweep": {"--size": _mostly(st.one_of(st.integers(1, 8),
                                                        st.just(10**5)).map(str)),
                            "--sizes": _mostly(st.lists(st.integers(1, 8), min_size=1,
                                                        max_size=3).map(
                                lambda v: ",".join(map(str, v)))),
                            "--samples": _ints(0, 3), "--seed": _ints(0, 3),
                            "--boundary": st.sampled_from(["open", "periodic", "twisted"])},
    "reproduce": {"--list": None, "--preset": st.sampled_from(["quick", "paper", "large",
                                                               "test", "huge", ""]),
                  "--workers": _ints(-1, 0), "--scheduler-timeout": JUNK,
                  "--out": st.sampled_from(["", os.path.join(_BLOCKER, "sub")]),
                  "figures": st.lists(st.sampled_from(["0", "99", "-3", "x", "1.5"]),
                                      min_size=1, max_size=3)},
    "analyze": {"--format": st.sampled_from(["auto", "csv", "npz", "lammps-dump", "xyz", "gsd",
                                             "lammps-data", "bogus"]),
                "--stiffness": _reals(1e2, 1e7), "--tol": _reals(1e-8, 1e-2),
                "--overlap-tol": _reals(0, 0.1), "--floor": _reals(-1, 1),
                "--regions": None, "--susceptibility": None,
                "--protocol": st.sampled_from(["gravity", "isotropic", "bogus"]),
                "--pressure": _reals(1e-8, 1e-1), "--contact": st.sampled_from(["hertz", "x"])},
})
#: Options present in every draw (the rest are drawn at random).
REQUIRED = {"network": ["--width", "--height"], "susceptibility": ["--width", "--height"],
            "distribution": ["--width", "--height", "--heights"],
            "ladder": ["--length", "--ov"], "rigidity": ["--width", "--height"],
            "percolation": ["--size", "--p"], "packing": ["--grains"],
            "instability": ["--width", "--height", "--overload"],
            "percolation --sweep": ["--size"], "reproduce": [], "analyze": []}
#: Options every run gets: JSON output (no progress bar), one worker, nothing written.
FIXED = {"susceptibility": ["--workers", "1", "--json"],
         "distribution": ["--workers", "1", "--json"],
         "instability": ["--workers", "1", "--json"],
         "percolation --sweep": ["--workers", "1", "--json"],
         "reproduce": ["--quiet"]}


def _packing_text() -> str:
    """A small packing in isostat's plain CSV format (the file ``analyze`` fuzzes start from)."""
    lines = ["# isostat packing v1", "# box = 0.0 4.0 0.0 3.0", "# periodic = x",
             "# floor = 0.0", "# stiffness = 1000000.0", "# force_tol = 1e-06",
             "x,y,radius,weight"]
    for k in range(8):     # two rows of touching disks on the floor
        x, y = 0.5 + (k % 4), 0.5 + (k // 4) * 0.9
        lines.append(f"{x!r},{y!r},0.5,1.0")
    return "\n".join(lines) + "\n"


#: Corruptions of a good file: what a bad file can look like.
FILE_EDITS = st.one_of(
    st.just(("keep", 0, "")),
    st.tuples(st.just("truncate"), st.integers(0, 400), st.just("")),
    st.tuples(st.just("drop_line"), st.integers(0, 14), st.just("")),
    st.tuples(st.just("replace_token"), st.integers(0, 60),
              st.sampled_from(["nan", "inf", "-1", "", "abc", "1e400", "0", ",", "#", "\x00"])),
    st.tuples(st.just("bytes"), st.integers(0, 3), st.binary(max_size=40).map(
        lambda b: b.decode("latin-1"))),
)


def _edited(edit) -> str:
    kind, k, text = edit
    good = _packing_text()
    if kind == "truncate":
        return good[:k]
    if kind == "drop_line":
        lines = good.splitlines(keepends=True)
        return "".join(lines[:k] + lines[k + 1:])
    if kind == "replace_token":
        tokens = good.replace(",", " , ").split(" ")
        tokens[k % len(tokens)] = text
        return " ".join(tokens).replace(" , ", ",")
    if kind == "bytes":
        return text if k == 0 else good[: 40 * k] + text
    return good



@st.composite
def argvs(draw):
    command = draw(st.sampled_from(sorted(COMMANDS)))
    options = COMMANDS[command]
    optional = sorted(set(options) - set(REQUIRED[command]))
    chosen = REQUIRED[command] + draw(st.lists(st.sampled_from(optional), unique=True,
                                               max_size=3))
    argv = command.split()
    if command == "analyze":
        suffix = draw(st.sampled_from([".csv", ".npz", ".dump", ".xyz", ".gsd", ".data", ""]))
        path = os.path.join(_FILES, f"f{len(os.listdir(_FILES))}{suffix}")
        with open(path, "w", encoding="latin-1", errors="replace") as fh:
            fh.write(_edited(draw(FILE_EDITS)))
        argv.append(path)
    for opt in chosen:
        if opt == "figures":                      # reproduce's positional figure numbers
            argv += draw(options[opt])
            continue
        argv.append(opt)
        if options[opt] is not None:
            argv.append(draw(options[opt]))
    if command == "reproduce" and "--list" not in argv:
        # nothing may reach the work: always an unknown figure (99), besides any bad
        # preset, --workers or --out drawn, so every such run is refused before it computes
        # or writes anything
        argv += ["99"]
    return argv + FIXED.get(command, ["--json"])


@settings(max_examples=120, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(argvs())
def test_cli_fails_cleanly_on_any_arguments(argv):
    code, _, text = run_cli(argv)
    assert "Traceback" not in text, (argv, text)
    assert code in (0, 2), (argv, code, text)
    if code != 0:
        assert text.count("\n") == 1 and "error" in text, (argv, text)
