"""Response-function identity, mean response versus H, and the force distribution."""

import math

import numpy as np
import pytest

from conftest import ROUNDING
from isostat.isostatic import displacements
from isostat.network import SUPPORTS, generate_network, network_from_config
from isostat.perturbation import BondStretch
from isostat.response import (
    cone_mean_response, fit_power_law, fit_tail, force_distribution, mean_response_scaling,
    response_identity,
)


@pytest.mark.parametrize("seed", [0, 5, 9])
def test_identity_is_bit_exact_with_unit_weights(seed):
    """Unit weights: forces and displacements are dyadic, so both sides are exact."""
    net = generate_network(9, 11, seed=seed)
    ri = response_identity(net)
    assert ri.n_bonds == net.bond_arrays().n_bonds
    assert ri.exact_matches == ri.n_bonds
    assert ri.max_abs_deviation == 0.0


def test_identity_holds_to_rounding_with_random_weights():
    net = generate_network(10, 12, seed=4, weight_disorder=0.7)
    ri = response_identity(net)
    assert ri.max_rel_deviation <= ROUNDING
    assert np.all(ri.force >= 0)


def test_identity_with_the_rational_engine_and_a_non_unit_stretch():
    net = generate_network(5, 7, seed=2)
    exact = response_identity(net, method="rational")
    scaled = response_identity(net, eps=-0.25)
    assert np.array_equal(exact.virtual_work, exact.force)
    assert np.array_equal(scaled.virtual_work, exact.force)


def test_identity_per_layer_against_a_load_increment():
    """Σ_row δy_i^(b) = ∂f_b / ∂(load on the row): top-down stresses vs bottom-up field."""
    net = generate_network(8, 10, seed=6, weight_disorder=0.5)
    b = net.bond_arrays()
    k = int(np.argmax(b.upper >= 3 * net.width))          # a bond below a row-3 site
    r, i = divmod(int(b.upper[k]), net.width)
    dy = displacements(net, BondStretch(i, r, int(b.kind[k]))).dy
    delta = 1e-3
    for row in (r, r + 2, net.height - 1):
        w = net.weights.copy()
        w[row] += delta
        loaded = network_from_config(net.config, weights=w)
        df = (loaded.bond_arrays().force[k] - b.force[k]) / delta
        assert df == pytest.approx(dy[row].sum(), abs=1e-8 * max(1.0, b.force.max()))


def test_cone_mean_is_force_over_weight_times_cone_size():
    for w in (1.0, 2.5):
        net = generate_network(12, 12, seed=8, weight=w)
        kind = int(np.flatnonzero(SUPPORTS[net.config[2, 6]])[0])
        cr = cone_mean_response(net, 6, 2, kind)
        assert cr.weighted_sum == pytest.approx(cr.force, rel=ROUNDING)
        assert cr.mean == pytest.approx(cr.force / (w * cr.cone_sites), rel=ROUNDING)
        assert cr.layer_sites[0] == 1 and cr.layer_sites.sum() == cr.cone_sites


def test_mean_response_scaling_is_consistent_with_the_identity():
    ms = mean_response_scaling([8, 12, 16], 20, seed=1)
    # W = H: the cone of a bond at row 2 never wraps, N_cone = (H - 2)(H - 1) / 2.
    H = ms.heights
    assert np.array_equal(ms.mean_cone_sites, (H - 2) * (H - 1) / 2)
    assert np.allclose(ms.mean, ms.mean_force / ms.mean_cone_sites, rtol=1e-12)
    assert ms.fit.exponent < 0
    # Layer means: the apex layer of a unit stretch always has |δy| <= 1.
    for lm, m2 in zip(ms.layer_mean, ms.layer_second_moment):
        assert abs(lm[0]) <= 1.0 and np.all(m2 >= lm**2 - 1e-12)


def test_same_seed_same_samples():
    a = mean_response_scaling([8, 10], 6, seed=3)
    b = mean_response_scaling([8, 10], 6, seed=3)
    assert np.array_equal(a.mean, b.mean)


def test_power_law_fit_recovers_a_known_exponent():
    x = np.array([10.0, 20, 40, 80, 160])
    y = 3.0 * x**-1.25
    fit = fit_power_law(x, y, 0.01 * y)
    assert fit.exponent == pytest.approx(-1.25, abs=1e-12)
    assert fit.prefactor == pytest.approx(3.0, rel=1e-10)
    with pytest.raises(ValueError):
        fit_power_law([1.0], [1.0], [0.1])


def test_tail_fit_tells_exponential_from_gaussian():
    rng = np.random.default_rng(0)
    q_exp = rng.exponential(0.7, 20000)
    q_gauss = np.abs(rng.normal(0.0, 1.0, 20000))
    te = fit_tail(q_exp, 0.5)
    tg = fit_tail(q_gauss, 0.5)
    assert abs(te.exp_scale - 0.7) <= 4 * te.exp_scale_se
    assert te.preferred == "exponential" and tg.preferred == "gaussian"
    assert abs(te.stretch_beta - 1.0) < 0.15 and tg.stretch_beta > 1.5


def test_force_distribution_is_normalised_and_mean_grows_with_depth():
    fd = force_distribution(32, 40, [5, 20, 35], 6, seed=2)
    dq = np.diff(fd.edges)
    for j in range(len(fd.depths)):
        assert np.sum(fd.density[j] * dq) + fd.overflow[j] == pytest.approx(1.0, abs=1e-12)
        assert fd.q[j].mean() == pytest.approx(1.0, rel=1e-12)
        assert fd.q[j].min() >= 0.0
    # Each row carries the weight above it: <f> grows about linearly with depth.
    ratio = fd.mean_force[2] / fd.mean_force[0]
    assert 0.5 * (36 / 6) < ratio < 1.5 * (36 / 6)


def test_bad_input_is_rejected_before_work():
    with pytest.raises(ValueError, match="isostatic"):
        response_identity(generate_network(6, 6, ov=0.5, seed=0))
    with pytest.raises(ValueError, match="eps"):
        response_identity(generate_network(6, 6, seed=0), eps=0.0)
    with pytest.raises(ValueError, match="depths"):
        force_distribution(8, 8, [7], 2)
    with pytest.raises(ValueError, match="heights"):
        mean_response_scaling([8], 4)
    with pytest.raises(ValueError, match="q_min"):
        fit_tail(np.ones(5), q_min=2.0)


@pytest.mark.slow
def test_mean_response_decays_like_one_over_H():
    """Paper eq. "deltav": <δy^(b)>_H ~ 1/H (square systems, bond at the bottom)."""
    ms = mean_response_scaling([16, 32, 64, 128], 200, seed=7)
    assert abs(ms.fit.exponent + 1.0) < 4 * ms.fit.exponent_se + 0.1
    assert ms.growth_log10_per_layer > 0
    assert math.isfinite(ms.growth_log10_se)
