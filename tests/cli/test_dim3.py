"""``--dim 3`` of ``isostat susceptibility`` and ``isostat distribution`` (the 3D pile)."""

import json

import numpy as np
import pytest

from isostat import stats
from isostat._random import sample_seed
from isostat.cli import schemas
from isostat.lattice3d.exact import stream_realisation
from tests.cli_helpers import run_cli

TIMING = {"seconds", "executor", "computed_blocks", "resumed_blocks"}


def _json(argv):
    code, out, err = run_cli(argv + ["--json", "--quiet", "--workers", "1"])
    assert code == 0, err
    return json.loads(out)


def test_susceptibility_dim3_record_validates_and_matches_the_library():
    rec = _json(["susceptibility", "--dim", "3", "--width", "6", "--height", "14",
                 "--samples", "4", "--seed", "2"])
    assert rec["dim"] == 3 and "Dy_mean" not in rec
    assert schemas.validate(rec, schemas.schema_for("susceptibility", dim=3)) == []
    assert schemas.unexplained_nulls(rec) == []
    logs = [stream_realisation(6, 14, seed=sample_seed(2, k)).log10_Dz for k in range(4)]
    expect = stats.summarize_log_values(logs)
    assert rec["log10_Dz_mean"] == pytest.approx(expect.log10_mean, abs=1e-12)
    assert rec["zero_fraction"] == pytest.approx(expect.zero_fraction)
    assert 0 < rec["zero_force_share"] < 1 and rec["max_residual"] == 0.0


def test_distribution_dim3_record_validates():
    rec = _json(["distribution", "--dim", "3", "--width", "6", "--height", "14",
                 "--heights", "2,5,9", "--samples", "3"])
    assert rec["dim"] == 3
    assert schemas.validate(rec, schemas.schema_for("distribution", dim=3)) == []
    assert schemas.unexplained_nulls(rec) == []
    assert [h["cone_sites"] for h in rec["heights"]] == [3 * 9, 3 * 36, 3 * 36]


@pytest.mark.parametrize("command", ["susceptibility", "distribution"])
def test_dim3_refuses_what_it_cannot_do_before_any_work(command):
    argv = [command, "--dim", "3", "--width", "6", "--height", "10"]
    if command == "distribution":
        argv += ["--heights", "2"]
        code, _, err = run_cli(argv + ["--p-sym", "2"])
        assert code == 2 and "p_sym" in err
        return
    code, _, err = run_cli(argv + ["--ov", "0.1", "--solver", "exact"])
    assert code == 2 and "isostatic" in err and "elastic" in err


def test_susceptibility_dim3_overconstrained_runs_the_elastic_solve():
    """``--dim 3 --ov 0.05 --solver direct``: the record validates, every solve is trusted, and
    it matches the library's elastic response sample by sample."""
    from isostat.lattice3d.elastic import pile_response
    from isostat.lattice3d.network import generate_pile

    rec = _json(["susceptibility", "--dim", "3", "--width", "5", "--height", "8", "--ov", "0.05",
                 "--solver", "direct", "--samples", "3", "--seed", "4"])
    assert rec["dim"] == 3 and rec["solver"] == "direct" and rec["untrusted_samples"] == 0
    assert schemas.validate(rec, schemas.schema_for("susceptibility", dim=3)) == []
    assert 0 < rec["max_residual"] < 1e-10
    logs = [np.log10(pile_response(generate_pile(5, 8, ov=0.05, seed=sample_seed(4, k)),
                                   solver="direct").susceptibility_z) for k in range(3)]
    assert rec["log10_Dz_mean"] == pytest.approx(stats.summarize_log_values(logs).log10_mean,
                                                 abs=1e-12)


def test_susceptibility_dim3_elastic_at_ov_0_equals_the_exact_engine():
    base = ["susceptibility", "--dim", "3", "--width", "5", "--height", "8", "--samples", "3"]
    exact, direct = _json(base), _json(base + ["--solver", "direct"])
    assert exact["solver"] == "exact" and direct["solver"] == "direct"
    assert direct["untrusted_samples"] == 0
    assert direct["log10_Dz_mean"] == pytest.approx(exact["log10_Dz_mean"], abs=1e-9)


def test_default_dim_is_2_and_leaves_2d_records_as_they_were():
    base = ["susceptibility", "--width", "8", "--height", "10", "--samples", "3"]
    plain = _json(base)
    explicit = _json(base + ["--dim", "2"])
    assert "dim" not in plain
    assert {k: v for k, v in plain.items() if k not in TIMING} == \
        {k: v for k, v in explicit.items() if k not in TIMING}
    assert schemas.validate(plain, schemas.schema_for("susceptibility")) == []


def test_2d_and_3d_records_differ_where_they_should():
    two = _json(["susceptibility", "--width", "6", "--height", "10", "--samples", "2"])
    three = _json(["susceptibility", "--dim", "3", "--width", "6", "--height", "10",
                   "--samples", "2"])
    assert {k.replace("Dy", "Dz") for k in two if "Dy" in k} - {"log10_Dz_sem"} <= set(three)
    assert not np.isnan(three["log10_D_mean"])


def test_instability_dim3_record_validates_and_matches_the_library():
    from isostat.lattice3d import critical_overload

    rec = _json(["instability", "--dim", "3", "--width", "6", "--height", "10",
                 "--samples", "4", "--seed", "3"])
    assert rec["dim"] == 3 and rec["load_site"] == [3, 3] and rec["load_layer"] == 9
    assert schemas.validate(rec, schemas.schema_for("instability", dim=3)) == []
    assert schemas.unexplained_nulls(rec) == []
    logs = np.array([critical_overload(6, 10, seed=sample_seed(3, k)).log10 for k in range(4)])
    fin = logs[np.isfinite(logs)]
    assert rec["critical_overload_log10_median"] == pytest.approx(float(np.median(fin)))
    assert rec["critical_overload_none_fraction"] == pytest.approx(1 - fin.size / 4)


@pytest.mark.parametrize("extra,match", [(["--overload", "1"], "--overload"),
                                         (["--ov", "0.1"], "--ov"),
                                         (["--load-row", "4"], "--load-row")])
def test_instability_dim3_refuses_before_any_work(extra, match):
    code, _, err = run_cli(["instability", "--dim", "3", "--width", "6", "--height", "10",
                            "--quiet"] + extra)
    assert code != 0 and match in err


def test_instability_2d_still_needs_overload():
    code, _, err = run_cli(["instability", "--width", "6", "--height", "10", "--quiet"])
    assert code != 0 and "--overload" in err
