"""Estimates before work (issue 23, row 8): memory always, time when long, refusal, --force-size.

The estimators live in the library next to what they estimate; the policy (refuse past the
available memory or :data:`isostat.cli._common.SIZE_TIME_LIMIT_S`, announce past
:data:`~isostat.cli._common.SIZE_NOTICE_S`) in :mod:`isostat.cli._common`, applied by
:func:`isostat.cli._sweep.check_resources` before any run or sweep point.
"""

import contextlib
import io
import json
import time

import pytest

from isostat import lattice, packing, rigidity
from isostat._validate import ResourceEstimate
from isostat.cli import _common, _sweep, build_parser
from tests.cli_helpers import run_cli

#: The commands of the issue's row 8 that must be refused (too much memory or time).
REFUSED = [
    (["packing", "--grains", "10000000"], "--grains"),
    (["instability", "--width", "100000", "--height", "100000", "--overload", "1"], "--height"),
    (["percolation", "--size", "100000", "--sweep"], "--size"),
    (["ladder", "--length", "10000000", "--ov", "0.1"], "--length"),
    (["susceptibility", "--width", "100000", "--height", "100000", "--samples", "1000"],
     "--height"),
]


@pytest.mark.parametrize("argv,parameter", REFUSED, ids=lambda v: " ".join(v)[:40])
def test_oversized_runs_are_refused_fast_with_the_estimate(argv, parameter):
    run_cli(argv[:1] + ["--help"])            # imports done: the refusal itself is timed
    t0 = time.perf_counter()
    code, out, err = run_cli(argv)
    seconds = time.perf_counter() - t0
    assert code == 2, err
    assert seconds < 3.0
    assert err.count("\n") == 1 and "error" in err and "Traceback" not in err
    assert "needs about" in err and "of memory and" in err and parameter in err
    assert "--force-size" in err


def test_the_row_instability_10_by_1e8_is_announced_before_it_starts(monkeypatch):
    # 10 x 10^8 x 10 samples: ~5 GiB and ~30 min at the measured rate: under the hour limit,
    # so announced (not refused).  Only the check is run here, not the half-hour run.
    args = build_parser().parse_args(["instability", "--width", "10", "--height", "100000000",
                                      "--overload", "1"])
    err = io.StringIO()
    with _common.run_context("instability") as ctx, contextlib.redirect_stderr(err):
        _sweep.check_resources(args, _sweep.grid(_sweep.sweep_axes(args)))
    assert [w["code"] for w in ctx.warnings] == ["long_run"]
    assert "needs about" in err.getvalue() and "min" in err.getvalue()


def test_force_size_lifts_the_refusal(monkeypatch):
    monkeypatch.setattr(_common, "SIZE_TIME_LIMIT_S", 0.0)    # everything is "too long"
    argv = ["instability", "--width", "6", "--height", "6", "--overload", "1", "--samples", "2",
            "--workers", "1", "--json"]
    code, _, err = run_cli(argv)
    assert code == 2 and "longer than" in err and "--force-size" in err
    code, out, err = run_cli(argv + ["--force-size"])
    assert code == 0, err
    assert json.loads(out)["width"] == 6


def test_force_size_lifts_the_memory_refusal_too(monkeypatch):
    monkeypatch.setattr(_common, "available_memory", lambda: 1.0)
    argv = ["percolation", "--size", "4", "--p", "0.5", "--samples", "2", "--workers", "1",
            "--json"]
    code, _, err = run_cli(argv)
    assert code == 2 and "more memory than" in err
    code, out, err = run_cli(argv + ["--force-size"])
    assert code == 0, err


def test_a_long_run_is_announced_on_stderr_or_only_in_the_json(monkeypatch):
    monkeypatch.setattr(_common, "SIZE_NOTICE_S", 0.0)        # everything is "long"
    base = ["ladder", "--length", "6", "--ov", "0.1", "--samples", "4"]
    code, out, err = run_cli(base + ["--json"])
    assert code == 0
    assert "needs about" not in err                          # --json: in the document only
    warnings = json.loads(out)["warnings"]
    assert [w["code"] for w in warnings] == ["long_run"]
    assert "ladder --length 6" in warnings[0]["message"]
    code, out, err = run_cli(base)
    assert code == 0 and "warning: ladder --length 6 --samples 4 needs about" in err


def test_a_sweep_is_estimated_as_a_whole_before_any_point_runs(monkeypatch):
    one = lattice.instability.estimated_resources(8, 8, 2).seconds
    # each point fits, the sum of the three does not
    monkeypatch.setattr(_common, "SIZE_TIME_LIMIT_S", 2.5 * one)
    code, _, err = run_cli(["instability", "--width", "8", "--height", "8,8,8", "--overload", "1",
                         "--samples", "2", "--workers", "1", "--json"])
    assert code == 2 and "the sweep of 3 points" in err


def test_every_sized_command_has_force_size():
    sub = next(a for a in build_parser()._actions if a.dest == "command").choices
    for name in ("packing", "instability", "percolation", "susceptibility", "distribution",
                 "ladder"):
        assert "--force-size" in sub[name]._option_string_actions, name


def test_estimators_return_bytes_and_seconds_that_grow_with_the_size():
    for small, large in [
        (packing.gravity.estimated_resources(100), packing.gravity.estimated_resources(10**6)),
        (packing.isotropic.estimated_resources(100),
         packing.isotropic.estimated_resources(10**6)),
        (lattice.instability.estimated_resources(10, 10),
         lattice.instability.estimated_resources(10, 10**6)),
        (lattice.instability.estimated_resources(10, 10, ov=0.1),
         lattice.instability.estimated_resources(100, 100, ov=0.1)),
        (lattice.observables.estimated_resources(10, 10),
         lattice.observables.estimated_resources(1000, 1000)),
        (lattice.ladder.estimated_resources(10, 10), lattice.ladder.estimated_resources(10**4, 10)),
        (rigidity.percolation.estimated_resources(8, 2),
         rigidity.percolation.estimated_resources(800, 2)),
    ]:
        assert isinstance(small, ResourceEstimate)
        assert 0 < small.bytes < large.bytes and 0 < small.seconds < large.seconds


def test_the_estimate_is_near_a_measured_run():
    # Rates are from measurements on the shared development machine; a factor of 10 either
    # way is the contract (an estimate to refuse hours, not a benchmark).
    t0 = time.perf_counter()
    code, _, err = run_cli(["instability", "--width", "300", "--height", "300", "--overload", "1",
                         "--samples", "4", "--workers", "1", "--json"])
    seconds = time.perf_counter() - t0
    assert code == 0, err
    est = lattice.instability.estimated_resources(300, 300, 4).seconds
    assert est / 10 < max(seconds, 0.05) < 10 * est + 1.0


@pytest.mark.parametrize("command", ["distribution", "susceptibility"])
def test_streaming_commands_count_one_layout_per_worker_and_refuse_what_will_not_fit(
        command, monkeypatch):
    """O_v = 0 runs stream realisations: the estimate is the streamed layout
    (``stream_plan``) of every sample held at once (one per worker) plus, for
    ``distribution``, its histograms; a run that will not fit is refused before any work."""
    argv = [command, "--width", "100000", "--height", "100000", "--samples", "4"]
    if command == "distribution":
        argv += ["--heights", "10,1000"]
    parser = build_parser()

    def estimate(extra):
        args = parser.parse_args(argv + extra)
        (point,) = _sweep.grid(_sweep.sweep_axes(args))
        for key, value in point.items():
            setattr(args, key, value)
        return args.estimate(args)[0]

    one, two = estimate(["--workers", "1"]), estimate(["--workers", "2"])
    assert one.bytes >= lattice.stream_plan(100000, 100000).nbytes
    assert 1.9 < two.bytes / one.bytes < 2.01
    if command == "distribution":
        many = estimate(["--heights", ",".join(str(h) for h in range(1, 1001)), "--workers", "1"])
        nbins = (0.03 * 100000 + 20) * 4
        assert many.bytes - one.bytes > 998 * 16 * nbins
    monkeypatch.setattr(_common, "available_memory", lambda: 1.5 * one.bytes)
    code, _, err = run_cli(argv + ["--workers", "2", "--json"])
    assert code == 2 and "more memory than" in err and "--width" in err
