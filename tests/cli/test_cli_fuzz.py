"""Fuzzing the command line: every outcome is success (0) or one clear line and status 2.

Arguments are drawn from small valid values mixed with junk (negative, zero,
NaN, inf, 1e400, words, empty strings).  Sizes are capped so that every run
that succeeds is tiny; the process pool is never used (``--workers 1``).
"""

import contextlib
import io

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from isostat.cli import main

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
#: Options present in every draw (the rest are drawn at random).
REQUIRED = {"network": ["--width", "--height"], "susceptibility": ["--width", "--height"],
            "distribution": ["--width", "--height", "--heights"],
            "ladder": ["--length", "--ov"], "rigidity": ["--width", "--height"],
            "percolation": ["--size", "--p"]}
#: Options every run gets: JSON output (no progress bar), one worker, nothing written.
FIXED = {"susceptibility": ["--workers", "1", "--json"],
         "distribution": ["--workers", "1", "--json"]}


@st.composite
def argvs(draw):
    command = draw(st.sampled_from(sorted(COMMANDS)))
    options = COMMANDS[command]
    optional = sorted(set(options) - set(REQUIRED[command]))
    chosen = REQUIRED[command] + draw(st.lists(st.sampled_from(optional), unique=True,
                                               max_size=3))
    argv = [command]
    for opt in chosen:
        argv.append(opt)
        if options[opt] is not None:
            argv.append(draw(options[opt]))
    return argv + FIXED.get(command, ["--json"])


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(argvs())
def test_cli_fails_cleanly_on_any_arguments(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code
    text = err.getvalue()
    assert "Traceback" not in text, (argv, text)
    assert code in (0, 2), (argv, code, text)
    if code != 0:
        assert text.count("\n") == 1 and "error" in text, (argv, text)
