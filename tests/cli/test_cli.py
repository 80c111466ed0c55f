"""The command line: JSON contract, bad input, start-up cost."""

import json
import subprocess
import sys
import time

import numpy as np
import pytest

from isostat.cli import main


def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


SUSCEPTIBILITY_FIELDS = {"width", "height", "ov", "samples", "seed", "Dy_mean", "Dy_median",
                         "log10_Dy_mean", "Dy_sem", "D_mean", "zero_fraction", "seconds"}


def test_susceptibility_json_contract(capsys):
    rec = run_json(capsys, ["susceptibility", "--width", "30", "--height", "30", "--samples", "6",
                            "--seed", "2", "--json"])
    assert SUSCEPTIBILITY_FIELDS <= rec.keys()
    assert rec["samples"] == 6 and rec["width"] == 30
    assert 0 <= rec["zero_fraction"] <= 1
    assert rec["Dy_mean"] <= rec["D_mean"]
    assert np.log10(rec["Dy_mean"]) == pytest.approx(rec["log10_Dy_mean"])


def test_susceptibility_matches_library(capsys):
    """The CLI average equals the mean over the ensemble's per-sample seeds."""
    from isostat.lattice.exact import stream_realisation
    from isostat._random import sample_seed

    rec = run_json(capsys, ["susceptibility", "--width", "20", "--height", "25", "--samples", "4",
                            "--seed", "9", "--json"])
    values = [stream_realisation(20, 25, seed=sample_seed(9, k)).Dy for k in range(4)]
    assert rec["Dy_mean"] == pytest.approx(np.mean(values), rel=1e-12)


@pytest.mark.parametrize("argv, match", [
    (["susceptibility", "--width", "5", "--height", "5", "--ov", "1.5"], "ov"),
    (["susceptibility", "--width", "5", "--height", "5", "--p-sym", "-1"], "p_sym"),
    (["susceptibility", "--width", "5", "--height", "5", "--solver", "exact", "--ov", "0.1"],
     "exact"),
    (["network", "--width", "5", "--height", "5", "--i0", "7"], "i0"),
])
def test_bad_input_is_a_clear_error(capsys, argv, match):
    assert main(argv) == 2
    assert match in capsys.readouterr().err


@pytest.mark.parametrize("argv", [
    ["susceptibility", "--width", "-3", "--height", "5"],
    ["susceptibility", "--width", "4.5", "--height", "5"],
    ["susceptibility", "--width", "5", "--height", "5", "--samples", "0"],
])
def test_argparse_rejects_non_integers(argv):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2


@pytest.mark.parametrize("argv, text", [
    (["susceptibility", "--width", "1", "--height", "5"], "--width: must be an integer >= 2"),
    (["susceptibility", "--width", "5", "--height", "2"], "--height: must be an integer >= 3"),
    (["network", "--width", "0", "--height", "5"], "--width: must be an integer >= 2"),
    (["packing", "--grains", "0"], "--grains: must be an integer >= 2"),
    (["ladder", "--length", "0", "--ov", "0.1"], "--length: must be an integer >= 4"),
    (["ladder", "--length", "5", "--ov", "0.1", "--samples", "0"],
     "--samples: must be an integer >= 2"),
    (["percolation", "--size", "0", "--p", "0.5"], "--size: must be an integer >= 2"),
])
def test_argparse_states_the_true_minimum_in_one_line(capsys, argv, text):
    """Messages used to say ">= 1" where the minimum is 2 (or 3, 4)."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    err = capsys.readouterr().err
    assert exc.value.code == 2 and text in err and err.count("\n") == 1, err


def test_network_command_writes_files(tmp_path, capsys):
    out, png = tmp_path / "n.npz", tmp_path / "n.png"
    rec = run_json(capsys, ["network", "--width", "8", "--height", "10", "--seed", "1",
                            "--displacement", "--out", str(out), "--png", str(png), "--json"])
    assert rec["total_weight"] == rec["boundary_reaction"] == 64.0
    assert png.stat().st_size > 10_000
    from isostat.lattice.io import load_network
    from isostat.lattice.network import generate_network

    net, meta = load_network(out)
    assert np.array_equal(net.config, generate_network(8, 10, seed=1).config)
    assert meta["seed"] == 1


def test_help_is_fast():
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "isostat.cli", "--help"], check=True,
                   capture_output=True)
    assert time.perf_counter() - t < 2.0       # generous for a loaded CI machine
    out = subprocess.run([sys.executable, "-X", "importtime", "-m", "isostat.cli", "--help"],
                         capture_output=True, text=True).stderr
    for heavy in ("numba", "matplotlib", "scipy"):
        assert f" {heavy}\n" not in out and f" {heavy}." not in out, f"--help imported {heavy}"


def test_susceptibility_at_finite_ov_uses_the_elastic_solver(capsys):
    rec = run_json(capsys, ["susceptibility", "--width", "16", "--height", "16", "--ov", "0.1",
                            "--samples", "3", "--seed", "1", "--workers", "1", "--json"])
    assert SUSCEPTIBILITY_FIELDS | {"solver", "max_residual", "untrusted_samples"} <= rec.keys()
    assert rec["solver"].startswith(("direct", "pcg", "exact"))
    assert rec["max_residual"] <= 1e-10 and rec["untrusted_samples"] == 0


def test_elastic_solver_reproduces_the_exact_engine_at_ov0(capsys):
    """The paper's cross-check, through the CLI: elastic D_y == exact D_y at O_v = 0."""
    args = ["susceptibility", "--width", "20", "--height", "20", "--samples", "3", "--seed", "4",
            "--workers", "1", "--json"]
    exact = run_json(capsys, args)
    elastic = run_json(capsys, args + ["--solver", "direct"])
    assert exact["solver"] == "exact" and elastic["solver"] != "exact"
    assert elastic["Dy_mean"] == pytest.approx(exact["Dy_mean"], rel=1e-8)
    assert elastic["untrusted_samples"] == 0


def test_script_exit_skips_teardown_but_keeps_status_and_output():
    """console_main leaves with os._exit: the status and everything printed must survive."""
    import json
    import subprocess
    import sys

    ok = subprocess.run([sys.executable, "-m", "isostat.cli", "susceptibility", "--width", "8",
                         "--height", "10", "--samples", "2", "--json"],
                        capture_output=True, text=True)
    assert ok.returncode == 0
    assert json.loads(ok.stdout)["samples"] == 2
    bad = subprocess.run([sys.executable, "-m", "isostat.cli", "susceptibility", "--width", "1",
                          "--height", "10"], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stdout == ""
    assert len(bad.stderr.strip().splitlines()) == 1
