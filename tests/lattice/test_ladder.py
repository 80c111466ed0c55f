"""Tests of the ladder toy model (model §6) and its CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from isostat.ensemble.engine import EnsembleOptions
from isostat.elastic.linalg import maxwell_count
from isostat.lattice import ladder as ld
from isostat.cli import main


def test_isostatic_ladder_shifts_every_top_site_by_delta_l():
    for L in (1, 5, 40):
        r = ld.ladder_realisation(L, 0.0, np.random.default_rng(0), delta_l=0.7)
        np.testing.assert_allclose(r.u, 0.7, atol=1e-12)
        np.testing.assert_allclose(r.v, 0.0, atol=1e-12)
        assert r.susceptibility == pytest.approx(0.49 * L)
        assert r.trusted


def test_each_diagonal_is_one_overconstraint():
    rng = np.random.default_rng(4)
    diag = rng.random(30) < 0.4
    fw = ld.ladder_framework(diag)
    assert maxwell_count(fw).excess == int(diag.sum())
    assert maxwell_count(ld.ladder_framework(np.zeros(30, bool))).excess == 0


def test_homogeneous_ladder_decays_with_the_exact_discrete_length():
    """O_v = 1 has no disorder: u_k ~ exp(-k / xi) with 2 cosh(1/xi) - 2 = kappa^2, where
    kappa^2 = 1/3 follows from eliminating v at each site (rung + diagonal)."""
    r = ld.ladder_realisation(120, 1.0, np.random.default_rng(0))
    ratio = r.u[11:60] / r.u[10:59]
    xi = -1.0 / np.log(ratio)
    np.testing.assert_allclose(xi, ld.mean_field_decay_length_discrete(1.0), rtol=1e-6)
    # elimination of v independently: v = u / 3 at every site with a diagonal
    np.testing.assert_allclose(r.v[:60], r.u[:60] / 3, rtol=1e-6)


def test_realisation_is_a_pure_function_of_params_and_generator():
    a = ld.ladder_realisation(50, 0.2, np.random.default_rng(11))
    b = ld.ladder_realisation(50, 0.2, np.random.default_rng(11))
    c = ld.ladder_realisation(50, 0.2, np.random.default_rng(12))
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.diagonals, b.diagonals)
    assert not np.array_equal(a.diagonals, c.diagonals)


def test_response_is_positive_and_decreasing():
    r = ld.ladder_realisation(200, 0.1, np.random.default_rng(3))
    assert np.all(r.u > 0)
    assert np.all(np.diff(r.u) <= 1e-15)


def test_ensemble_decay_lengths_and_mean_field_comparison():
    lengths = {}
    for ov in (0.03, 0.1):
        e = ld.ladder_ensemble(300, ov, 60, 5, bootstrap=40)
        assert e.untrusted == 0 and e.max_residual < 1e-12
        assert e.mean_fit.window[1] - e.mean_fit.window[0] >= 5
        assert np.isfinite(e.mean_fit.uncertainty) and e.mean_fit.uncertainty > 0
        # typical <= mean (Jensen)
        assert np.all(e.u_typical <= e.u_mean * (1 + 1e-12))
        lengths[ov] = (e.mean_fit.decay_length, e.typical_fit.decay_length, e.mean_field)
        assert e.mean_field == pytest.approx(math.sqrt(3 / ov))
    # both decay lengths grow faster than the mean-field O_v^-1/2 as O_v falls
    mf_ratio = lengths[0.03][2] / lengths[0.1][2]
    assert lengths[0.03][0] / lengths[0.1][0] > mf_ratio
    assert lengths[0.03][1] / lengths[0.1][1] > mf_ratio


def test_ov0_ensemble_has_no_decay_and_D_equals_L():
    e = ld.ladder_ensemble(30, 0.0, 3, 0, bootstrap=0)
    assert math.isinf(e.mean_fit.decay_length) and math.isinf(e.typical_fit.decay_length)
    assert e.susceptibility_mean == pytest.approx(30)


def test_bad_input():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="length"):
        ld.ladder_realisation(0, 0.1, rng)
    with pytest.raises(ValueError, match="ov"):
        ld.ladder_realisation(5, 1.2, rng)
    with pytest.raises(ValueError, match="rng"):
        ld.ladder_realisation(5, 0.1, 42)
    with pytest.raises(ValueError, match="samples"):
        ld.ladder_ensemble(10, 0.1, 1, 0)
    with pytest.raises(ValueError, match="seed"):
        ld.ladder_ensemble(10, 0.1, 4, rng)
    with pytest.raises(ValueError, match="which"):
        ld.decay_exponent([], which="median")


def test_ensemble_realisation_k_is_the_ladder_of_sample_seed_k():
    """The task route gives exactly the realisations of the one seeding scheme."""
    from isostat._random import sample_seed

    e = ld.ladder_ensemble(25, 0.3, 4, 7, bootstrap=0, options=EnsembleOptions(executor="serial"))
    for k in range(4):
        r = ld.ladder_realisation(25, 0.3, np.random.default_rng(sample_seed(7, k)))
        assert np.array_equal(e.profiles[k], r.u)
    assert e.u_mean == pytest.approx(np.mean([e.profiles[k] for k in range(4)], axis=0),
                                     rel=1e-15)


def test_ensembles_of_one_seed_are_coupled_and_the_exponent_is_the_log_slope():
    a = ld.ladder_ensemble(120, 0.1, 16, 2, bootstrap=20)
    b = ld.ladder_ensemble(120, 0.2, 16, 2, bootstrap=20)
    ex = ld.decay_exponent([a, b], max_ov=0.2, n_boot=50)
    direct = (math.log(b.mean_fit.decay_length) - math.log(a.mean_fit.decay_length)) / (
        math.log(0.2) - math.log(0.1))
    assert ex.value == pytest.approx(direct, rel=1e-12)
    assert ex.err > 0 and ex.n_realisations == 16


def test_cli_json(capsys):
    rc = main(["ladder", "--length", "80", "--ov", "0.1", "--samples", "20", "--seed", "3",
               "--bootstrap", "20", "--json"])
    assert rc == 0
    rec = json.loads(capsys.readouterr().out)
    for key in ("decay_length_mean", "decay_length_typical", "fit_window_mean",
                "fit_window_typical", "decay_length_mean_uncertainty",
                "decay_length_typical_uncertainty", "D_mean", "mean_field_decay_length"):
        assert key in rec
    assert rec["mean_field_decay_length"] == pytest.approx(math.sqrt(30))
    again = main(["ladder", "--length", "80", "--ov", "0.1", "--samples", "20", "--seed", "3",
                  "--bootstrap", "20", "--json"])
    assert again == 0 and json.loads(capsys.readouterr().out) == rec


def test_cli_bad_input(capsys):
    assert main(["ladder", "--length", "10", "--ov", "2", "--samples", "5"]) == 2
    assert "ov" in capsys.readouterr().err


@pytest.mark.slow
def test_decay_length_error_is_the_scatter_of_repeated_ensembles():
    runs = [ld.ladder_ensemble(150, 0.1, 40, 50 + s, bootstrap=100,
                               options=EnsembleOptions(executor="serial"))
            for s in range(12)]
    xi = [r.mean_fit.decay_length for r in runs]
    ratio = np.mean([r.mean_fit.uncertainty for r in runs]) / np.std(xi, ddof=1)
    assert 0.5 < ratio < 1.8, ratio
