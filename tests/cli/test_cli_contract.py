"""The command line as a contract: defaults in help, versioned JSON, warnings, sweeps, info."""

import argparse
import importlib
import io
import json
import math
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pytest

from isostat import packing
from isostat.cli import schemas
from isostat.cli import build_parser, main

#: Fields that legitimately differ between two runs of the same computation.
TIMING = {"seconds", "executor", "computed_blocks", "resumed_blocks"}

#: One tiny invocation per command with --json (the sweep cases below add grids).
CASES = {
    "susceptibility": ["--width", "8", "--height", "10", "--samples", "3", "--seed", "1"],
    "crossover": ["--ov", "0.1,0.3", "--samples", "3", "--max-height", "10", "--n-heights", "3",
                  "--bootstrap", "10", "--workers", "1"],
    "distribution": ["--width", "12", "--height", "16", "--heights", "3,9", "--samples", "3"],
    "ladder": ["--length", "6", "--ov", "0.3", "--samples", "3", "--bootstrap", "5"],
    "percolation": ["--size", "4", "--p", "0.5,0.9", "--samples", "2"],
    "packing": ["--grains", "5", "--rigidity"],
    "network": ["--width", "6", "--height", "6", "--displacement"],
    "rigidity": ["--width", "6", "--height", "6", "--ov", "0.2", "--regions"],
    "instability": ["--width", "8", "--height", "10", "--overload", "0.5", "--samples", "2"],
    "info": [],
}


#: Further modes of a command, validated against the same schema.
MODES = [("percolation", ["--sweep", "--size", "6", "--samples", "3"])]


def run_json(capsys, argv, rc=0):
    assert main(argv) == rc
    captured = capsys.readouterr()
    return json.loads(captured.out), captured.err


def subparsers():
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


def without_timing(rec):
    if isinstance(rec, dict):
        return {k: without_timing(v) for k, v in rec.items() if k not in TIMING}
    if isinstance(rec, list):
        return [without_timing(v) for v in rec]
    return rec


# ---------------------------------------------------------------------------- help


def test_every_option_of_every_command_states_its_default():
    from isostat.cli._common import STATES_DEFAULT

    missing = []
    for name, p in subparsers().items():
        for action in p._actions:
            if (not action.option_strings or action.required
                    or isinstance(action, argparse._HelpAction)):
                continue
            text = " ".join(p._get_formatter()._format_action(action).split())
            if not STATES_DEFAULT.search(text):
                missing.append(f"{name} {action.option_strings[0]}: {text}")
    assert not missing, f"options whose help hides the default: {missing}"


def test_a_help_text_that_mentions_the_word_default_still_gets_its_value():
    text = " ".join(subparsers()["network"].format_help().split())
    assert "perturbation (exact engine; needs O_v = 0) (default: off)" in text
    assert "--seed SEED (default: 0)" in text


def test_help_shows_the_actual_default_value_and_units():
    text = subparsers()["susceptibility"].format_help()
    assert "disorder realisations (default: 10)" in " ".join(text.split())
    assert "lattice units" in text
    packing = " ".join(subparsers()["packing"].format_help().split())
    assert "units of w/d" in packing and "(default 1e6" in packing


def test_version_flag(capsys):
    from isostat import __version__

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and __version__ in capsys.readouterr().out


# ---------------------------------------------------------------------------- JSON contract


#: Commands that read a file: their contract is tested on a file written first.
FILE_COMMANDS = {"analyze"}


def test_every_command_with_json_has_a_case_and_a_schema():
    with_json = {n for n, p in subparsers().items() if "--json" in p._option_string_actions}
    covered = set(CASES) | FILE_COMMANDS
    assert with_json <= covered, f"add a CASES entry (and a schema) for {with_json - covered}"
    assert FILE_COMMANDS <= set(schemas.SCHEMAS)
    assert set(CASES) <= set(schemas.SCHEMAS)


@pytest.mark.parametrize("command, argv", sorted(CASES.items()) + MODES,
                         ids=sorted(CASES) + [" ".join(a[:2]) for _, a in MODES])
def test_json_of_every_command_validates_against_its_schema(capsys, command, argv):
    rec, _ = run_json(capsys, [command, *argv, "--json"])
    assert rec["schema_version"] == schemas.SCHEMA_VERSION and rec["command"] == command
    assert schemas.validate(rec, schemas.schema_for(command)) == []
    assert schemas.unexplained_nulls(rec) == []


def test_analyze_json_validates_and_agrees_with_the_packing_it_reads(capsys, tmp_path):
    path = tmp_path / "p.npz"
    packed, _ = run_json(capsys, ["packing", "--grains", "5", "--save", str(path), "--json"])
    rec, _ = run_json(capsys, ["analyze", str(path), "--json"])
    assert schemas.validate(rec, schemas.schema_for("analyze")) == []
    assert schemas.unexplained_nulls(rec) == []
    for key in ("grains", "contacts", "maxwell_count", "excess_contacts", "rattlers"):
        assert rec[key] == packed[key], key


def test_validator_rejects_what_the_schema_forbids():
    schema = schemas.schema_for("susceptibility")
    good = {"schema_version": "1.1", "command": "susceptibility", "warnings": [],
            "null_reasons": {}, **{k: 1 for k in schema["required"][4:]},
            "solver": "exact", "log10_Dy_mean_ci95": [0.0, 1.0], "zero_fraction": 0.5}
    assert schemas.validate(good, schema) == []
    assert schemas.validate({**good, "Dy_sem": None}, schema) == []   # numbers may be null
    assert schemas.validate({**good, "width": None}, schema)          # integers may not
    assert schemas.validate({**good, "width": 2.5}, schema)
    assert schemas.validate({k: v for k, v in good.items() if k != "Dy_sem"}, schema)
    assert schemas.validate({**good, "zero_fraction": 1.5}, schema)
    assert schemas.validate({**good, "log10_Dy_mean_ci95": [1.0]}, schema)
    assert schemas.validate({**good, "warnings": [{"code": "x"}]}, schema)
    assert schemas.unexplained_nulls({"a": None, "null_reasons": {}}) == ["/a"]
    assert schemas.unexplained_nulls({"a": [None], "null_reasons": {"/a/0": "why"}}) == []


def test_deprecated_names_are_aliases_with_their_successors(capsys):
    rec, _ = run_json(capsys, ["susceptibility", *CASES["susceptibility"], "--json"])
    # log10_Dy_sem is log10 of the standard error, not an uncertainty in decades.
    assert rec["log10_Dy_sem"] == pytest.approx(math.log10(rec["Dy_sem"]), rel=1e-12)
    # log10_Dy_mean_err is the tail-aware error (issue 25); the delta method is kept beside it.
    assert rec["log10_Dy_mean_err_delta"] == pytest.approx(
        rec["Dy_sem"] / (rec["Dy_mean"] * math.log(10)), rel=1e-12)
    assert rec["log10_Dy_mean_err"] >= rec["log10_Dy_mean_err_bootstrap"] > 0
    lo, hi = rec["log10_Dy_mean_ci95"]
    assert lo <= rec["log10_Dy_mean"] <= hi
    lad, _ = run_json(capsys, ["ladder", *CASES["ladder"], "--json"])
    assert lad["D_stderr"] == lad["D_sem"]
    for name, (command, successor, _) in schemas.DEPRECATED.items():
        props = schemas.SCHEMAS[command]["properties"]
        assert props[name]["deprecated"] is True and successor in props
        assert successor in props[name]["description"]


def test_the_cli_and_the_schemas_agree_on_the_version():
    from isostat.cli._common import SCHEMA_VERSION

    assert SCHEMA_VERSION == schemas.SCHEMA_VERSION


def test_docs_page_is_the_rendered_schemas():
    page = Path(__file__).resolve().parents[2] / "docs" / "cli-json.md"
    assert page.read_text() == schemas.markdown(), "regenerate: isostat.cli.schemas.markdown()"


def test_nan_is_null_with_a_reason_not_nan_pm_nan(capsys):
    rec, err = run_json(capsys, ["susceptibility", "--width", "8", "--height", "10",
                                 "--samples", "1", "--json"])
    assert rec["Dy_sem"] is None and "2 samples" in rec["null_reasons"]["/Dy_sem"]
    assert rec["log10_Dy_mean_ci95"] == [None, None]
    assert schemas.unexplained_nulls(rec) == []
    assert main(["distribution", *CASES["distribution"]]) == 0
    out = capsys.readouterr().out
    assert "theta is nan: no fit window" in out      # the text output explains its nan±nan


# ---------------------------------------------------------------------------- warnings


def codes(rec):
    return {w["code"] for w in rec["warnings"]}


def test_distribution_warns_exactly_when_the_cone_wraps(capsys):
    """Independent route: the kernel's cone counts fall short of h + 1 exactly when it wraps."""
    W = 8
    rec, err = run_json(capsys, ["distribution", "--width", str(W), "--height", "20",
                                 "--heights", "3,7,8,12", "--samples", "2", "--json"])
    capped = [r["h"] for r in rec["heights"] if r["cone_sites"] // 2 < r["h"] + 1]
    assert capped == [8, 12]
    (warning,) = [w for w in rec["warnings"] if w["code"] == "cone_wraps"]
    assert "h = 8, 12" in warning["message"] and "cone_wraps" not in err
    assert "wraps the periodic width" in err
    rec, _ = run_json(capsys, ["distribution", "--width", str(W), "--height", "20",
                               "--heights", "3,7", "--samples", "2", "--json"])
    assert "cone_wraps" not in codes(rec)


def test_distribution_warns_of_unreached_fit_windows_and_few_samples(capsys):
    rec, err = run_json(capsys, ["distribution", *CASES["distribution"], "--json"])
    assert {"fit_window_not_reached", "too_few_samples"} <= codes(rec)
    assert all(r["theta"] is None for r in rec["heights"])
    assert "fit window" in rec["null_reasons"]["/heights/0/theta"]
    assert err.count("warning:") == len(rec["warnings"])


def test_distribution_without_problems_warns_of_nothing(capsys):
    rec, err = run_json(capsys, ["distribution", "--width", "512", "--height", "400",
                                 "--heights", "390", "--samples", "5", "--json"])
    assert rec["warnings"] == [] and "warning" not in err
    assert rec["heights"][0]["theta"] is not None
    assert schemas.unexplained_nulls(rec) == []


# few_effective_samples: <D_y> rests on fewer than 10 effective samples (heavy tail; issue 25)
@pytest.mark.parametrize("samples, expected", [(1, {"too_few_samples"}),
                                               (4, {"too_few_samples", "few_effective_samples"}),
                                               (10, {"few_effective_samples"}), (40, set())])
def test_susceptibility_warns_when_samples_are_too_few(capsys, samples, expected):
    rec, err = run_json(capsys, ["susceptibility", "--width", "8", "--height", "10",
                                 "--samples", str(samples), "--json"])
    assert codes(rec) == expected
    assert ("warning" in err) == bool(expected)


def test_ladder_warns_when_the_fit_window_is_not_reached(capsys):
    rec, _ = run_json(capsys, ["ladder", "--length", "10", "--ov", "0.7", "--samples", "2",
                               "--bootstrap", "0", "--json"])
    assert codes(rec) == {"fit_window_not_reached"}
    assert rec["decay_length_mean"] is None and rec["fit_window_mean"][1] - \
        rec["fit_window_mean"][0] < 2
    rec, _ = run_json(capsys, ["ladder", "--length", "10", "--ov", "0.7", "--samples", "20",
                               "--bootstrap", "0", "--json"])
    assert rec["warnings"] == [] and rec["decay_length_mean"] is not None


# ---------------------------------------------------------------------------- sweeps


SWEEPS = [
    ("susceptibility", ["--width", "8", "--height", "8,12", "--ov", "0,0.1", "--samples", "3",
                        "--seed", "2"], {"height": [8, 12], "ov": [0.0, 0.1]}),
    ("distribution", ["--width", "8,16", "--height", "12", "--heights", "2,5", "--samples", "3"],
     {"width": [8, 16]}),
    ("ladder", ["--length", "6,8", "--ov", "0.2,0.4", "--samples", "3", "--bootstrap", "4"],
     {"length": [6, 8], "ov": [0.2, 0.4]}),
    ("percolation", ["--size", "3,4", "--p", "0.6,0.9", "--samples", "2"], {"size": [3, 4]}),
    ("packing", ["--grains", "4,5", "--seed", "0,1"], {"grains": [4, 5], "seed": [0, 1]}),
]


def _single_argv(argv, point):
    out = list(argv)
    for key, value in point.items():
        flag = "--" + key.replace("_", "-")
        out[out.index(flag) + 1] = str(value)
    return out


@pytest.mark.parametrize("command, argv, axes", SWEEPS, ids=[s[0] for s in SWEEPS])
def test_sweep_equals_the_individual_runs_bit_for_bit(capsys, command, argv, axes):
    doc, _ = run_json(capsys, [command, *argv, "--json"])
    assert schemas.validate(doc, schemas.SCHEMAS["sweep"]) == []
    assert doc["sweep"]["axes"] == axes and doc["command"] == command
    names = list(axes)
    import itertools

    points = [dict(zip(names, v)) for v in itertools.product(*axes.values())]
    assert len(doc["points"]) == len(points)
    for point, rec in zip(points, doc["points"]):
        single, _ = run_json(capsys, [command, *_single_argv(argv, point), "--json"])
        assert without_timing(rec) == without_timing(single), point
        assert schemas.validate(rec, schemas.schema_for(command)) == []
    assert schemas.unexplained_nulls(doc) == []


def test_sweep_csv_and_table(capsys):
    argv = ["distribution", "--width", "8,16", "--height", "12", "--heights", "2,5",
            "--samples", "3"]
    assert main(argv + ["--csv"]) == 0
    import csv

    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert [(r["width"], r["h"]) for r in rows] == [("8", "2"), ("8", "5"), ("16", "2"),
                                                   ("16", "5")]
    doc, _ = run_json(capsys, argv + ["--json"])
    assert float(rows[3]["zero_weight"]) == doc["points"][1]["heights"][1]["zero_weight"]
    assert main(argv) == 0
    table = capsys.readouterr().out.splitlines()
    assert table[0].split()[:3] == ["width", "h", "zero_weight"] and len(table) == 5


def test_single_run_csv_has_one_row_per_p(capsys):
    assert main(["percolation", "--size", "4", "--p", "0.5,0.9", "--samples", "2", "--csv"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("size,") and len(lines) == 3


def test_sweep_keeps_one_resume_directory_with_a_subdirectory_per_point(capsys, tmp_path):
    argv = ["susceptibility", "--width", "8", "--height", "8,10", "--samples", "4",
            "--resume", str(tmp_path), "--json"]
    first, _ = run_json(capsys, argv)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["height=10", "height=8"]
    again, _ = run_json(capsys, argv)
    assert [r["resumed_blocks"] for r in again["points"]] == \
        [r["computed_blocks"] for r in first["points"]]
    assert without_timing(again) == without_timing(first)


@pytest.mark.parametrize("argv, match", [
    (["susceptibility", "--width", "8", "--height", "8", "--p-sym", "0.5,2"], "p_sym"),
    (["susceptibility", "--width", "8", "--height", "8", "--ov", "0,1.5"], "ov"),
    (["distribution", "--width", "8", "--height", "20,6", "--heights", "2,9"], "heights"),
    (["ladder", "--length", "6,8", "--ov", "0.1,1.5"], "ov"),
    (["packing", "--grains", "4", "--polydispersity", "0.1,0.5"], "polydispersity"),
])
def test_sweep_refuses_a_bad_point_before_running_any(capsys, argv, match, monkeypatch):
    import isostat.cli._sweep as sweep

    ran = []
    monkeypatch.setattr(sweep, "run_point", lambda *a, **k: ran.append(a) or ({}, 0))
    assert main(argv) == 2
    assert match in capsys.readouterr().err and ran == []


def test_sweep_list_items_are_parsed_like_single_values():
    with pytest.raises(SystemExit):
        main(["susceptibility", "--width", "8", "--height", "8,x"])
    with pytest.raises(SystemExit):
        main(["susceptibility", "--width", "8", "--height", "8,-1"])
    with pytest.raises(SystemExit):         # the item's own minimum (H >= 3)
        main(["susceptibility", "--width", "8", "--height", "8,2"])


# ---------------------------------------------------------------------------- info, io


def _importable(module):
    try:
        importlib.import_module(module)
    except Exception:
        return False
    return True


def test_info_lists_the_backends_actually_importable(capsys):
    from numba.np.ufunc import parallel

    started = parallel._is_initialized
    rec, _ = run_json(capsys, ["info", "--json"])
    expected = [b for b, m in (("cholmod", "cvxopt"), ("pardiso", "pypardiso"),
                               ("cholespy", "cholespy")) if _importable(m)] + ["superlu"]
    assert rec["elastic_backends"] == expected
    assert set(rec["elastic_backends_missing"]) == {"cholmod", "pardiso", "cholespy"} - set(
        expected)
    assert rec["elastic_auto"]["small"] in expected and rec["elastic_auto"]["large"] in expected
    assert rec["dask"] == _importable("distributed")
    assert parallel._is_initialized == started        # info never starts numba's thread pool
    if not started:
        assert rec["numba_threading_layer"] == "not started (serial kernels)"
    assert Path(rec["kernel_cache_dir"]).is_dir()
    buf = io.StringIO()
    with redirect_stdout(buf):
        assert main(["info"]) == 0
    assert "numba_threading_layer" in buf.getvalue()


def test_io_load_reads_the_npz_and_its_sidecar(capsys, tmp_path):
    from isostat.io import load

    base = tmp_path / "dist"
    rec, _ = run_json(capsys, ["distribution", *CASES["distribution"], "--save", str(base),
                               "--json"])
    for path in (base, base.with_suffix(".npz"), base.with_suffix(".json")):
        res = load(path)
        assert res.metadata["task"] == "distribution" and res.metadata["samples"] == 3
        assert res["cone_sites"].tolist() == [r["cone_sites"] for r in rec["heights"]]
        assert not res["zero"].flags.writeable
    with pytest.raises(ValueError, match="no saved arrays"):
        load(tmp_path / "missing")


def test_io_load_reads_a_network_file(tmp_path):
    from isostat.io import load
    from isostat.lattice.io import save_network
    from isostat.lattice.network import generate_network

    net = generate_network(6, 7, seed=3)
    save_network(tmp_path / "n.npz", net, seed=3)
    res = load(tmp_path / "n.npz")
    assert res.format == "isostat.lattice.network/1" and res.metadata["seed"] == 3
    assert np.array_equal(res["config"], net.config)


@pytest.mark.slow
def test_sweep_on_one_dask_cluster_equals_the_serial_sweep(capsys):
    argv = ["susceptibility", "--width", "8", "--height", "8,10", "--samples", "4", "--json"]
    serial, _ = run_json(capsys, argv + ["--workers", "1"])
    dask, _ = run_json(capsys, argv + ["--dask", "--workers", "2"])
    assert [r["executor"] for r in dask["points"]] == ["dask", "dask"]
    # (the cluster itself may warn, e.g. of a busy port: that goes to the sweep's warnings)
    assert without_timing(dask["points"]) == without_timing(serial["points"])


@pytest.mark.slow
def test_sweep_on_one_worker_pool_equals_the_serial_sweep(capsys):
    argv = ["susceptibility", "--width", "8", "--height", "8,10", "--samples", "4",
            "--block-size", "1", "--json"]
    serial, _ = run_json(capsys, argv + ["--workers", "1"])
    from isostat.ensemble.executors import WorkerPool

    started = []
    real_executor = WorkerPool.executor

    def spy(self):
        started.append(id(self))
        return real_executor(self)

    WorkerPool.executor = spy
    try:
        import isostat.ensemble.executors as ens      # where _run_adaptive looks it up

        old = ens._pool_pays
        ens._pool_pays = lambda *a: True          # force the pool on this tiny work
        try:
            pooled, _ = run_json(capsys, argv + ["--workers", "2"])
        finally:
            ens._pool_pays = old
    finally:
        WorkerPool.executor = real_executor
    assert len(set(started)) == 1                 # one pool served both points
    assert without_timing(pooled) == without_timing(serial)


@pytest.mark.slow
def test_points_of_a_ladder_sweep_on_a_pool_equal_the_points_run_here(capsys, monkeypatch):
    import isostat.ensemble.executors as ens      # where _run_adaptive looks these up

    argv = ["ladder", "--length", "6,8", "--ov", "0.2,0.4", "--samples", "3", "--bootstrap",
            "4", "--json"]
    here, _ = run_json(capsys, argv)
    monkeypatch.setattr(ens, "_pool_pays", lambda *a: True)
    on_pool = []
    real = ens._run_on_pool
    monkeypatch.setattr(ens, "_run_on_pool", lambda task, seed, pending, *a: (
        on_pool.append(len(pending)), real(task, seed, pending, *a)))
    pooled, _ = run_json(capsys, argv)
    # The first point is timed here (its own ensemble's 3 samples go to the pool too, since
    # every pool decision is forced), then the other three points run on the pool.
    assert on_pool == [3, 3]
    assert without_timing(pooled) == without_timing(here)


def test_analyze_stress_and_chains_agree_with_the_library(capsys, tmp_path):
    pile = packing.generate_packing(60, stiffness=1e6, seed=4)
    path = packing.write_packing(tmp_path / "pile.npz", pile)
    rec, _ = run_json(capsys, ["analyze", str(path), "--stress", "--chains", "--json"])
    assert schemas.validate(rec, schemas.schema_for("analyze")) == []
    assert schemas.unexplained_nulls(rec) == []
    back = packing.read_packing(path)
    s = packing.packing_stress(back.packing, back.contacts)
    ch = packing.force_chains(back.packing, back.contacts, stress=s)
    for key, value in {**s.record(), **ch.record()}.items():
        assert rec[key] == pytest.approx(value, rel=1e-12, nan_ok=True), key
    assert rec["pressure"] > 0 and rec["stress_yy"] < 0
    plain, _ = run_json(capsys, ["analyze", str(path), "--json"])
    assert "pressure" not in plain and "chains" not in plain
