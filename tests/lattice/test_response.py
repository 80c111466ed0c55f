"""Response-function identity, mean response versus H, and the force distribution."""

import math

import numpy as np
import pytest
from tests.tolerances import ROUNDING

from isostat.ensemble.engine import EnsembleOptions
from isostat.lattice.exact import displacements
from isostat.lattice.network import SUPPORTS, generate_network, network_from_config
from isostat.lattice.perturbation import BondStretch
from isostat.lattice.response import (cone_mean_response, fit_tail, force_distribution,
                                      mean_response_scaling, response_identity)
from isostat.stats import power_law_fit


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
    fit = power_law_fit(x, y, 0.01 * y)
    assert fit.exponent == pytest.approx(-1.25, abs=1e-12)
    assert fit.prefactor == pytest.approx(3.0, rel=1e-10)
    with pytest.raises(ValueError):
        power_law_fit([1.0], [1.0], [0.1])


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


# --- issue 12: the loops became ensemble tasks; the old loops are the slow reference ----------


def _loop_mean_response_scaling(heights, samples, seed, growth_h_min):
    """The pre-task implementation (one plain loop over samples per height), kept as an
    independent reference: same seeds, same bond choice, sequential accumulation."""
    import math

    from isostat.lattice.network import SUPPORTS, generate_network
    from isostat.stats import linear_slope, power_law_fit

    apex_row = 2
    out = {k: [] for k in ("mean", "mean_se", "force", "cone", "lm", "lse", "m2", "typ")}
    for H in heights:
        W, i0 = H, H // 2
        means, forces, cones = [], [], []
        lsum, lsq, lm2 = (np.zeros(H - apex_row) for _ in range(3))
        llog, lalive = np.zeros(H - apex_row), np.zeros(H - apex_row)
        for k in range(samples):
            rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(k,)))
            net = generate_network(W, H, seed=rng)
            kinds = np.flatnonzero(SUPPORTS[net.config[apex_row, i0]])
            kind = int(kinds[rng.integers(len(kinds))])
            cr = cone_mean_response(net, i0, apex_row, kind)
            means.append(cr.mean)
            forces.append(cr.force)
            cones.append(cr.cone_sites)
            per_layer = cr.layer_sum / cr.layer_sites
            lsum += per_layer
            lsq += per_layer**2
            lm2 += cr.layer_sum2 / cr.layer_sites
            moved = cr.layer_sum2 > 0
            llog[moved] += np.log10(cr.layer_sum2[moved] / cr.layer_sites[moved])
            lalive += moved
        means = np.array(means)
        out["mean"].append(means.mean())
        out["mean_se"].append(means.std(ddof=1) / math.sqrt(samples))
        out["force"].append(float(np.mean(forces)))
        out["cone"].append(float(np.mean(cones)))
        lm = lsum / samples
        out["lm"].append(lm)
        out["lse"].append(np.sqrt(np.maximum(lsq / samples - lm**2, 0.0) * samples
                                  / (samples - 1) / samples))
        out["m2"].append(lm2 / samples)
        with np.errstate(invalid="ignore", divide="ignore"):
            out["typ"].append(np.where(lalive > 0, llog / np.maximum(lalive, 1), np.nan))
    fit = power_law_fit(np.array(heights), np.array(out["mean"]), np.array(out["mean_se"]))
    growth = linear_slope(np.log10(np.where(out["m2"][-1] > 0, out["m2"][-1], np.nan)),
                          growth_h_min)
    return out, fit, growth


def test_mean_response_scaling_task_equals_the_plain_loop_bit_for_bit():
    heights, samples, seed = [8, 12], 7, 3
    ref, fit, growth = _loop_mean_response_scaling(heights, samples, seed, 2)
    ms = mean_response_scaling(heights, samples, seed, growth_h_min=2,
                               options=EnsembleOptions(executor="serial"))
    assert np.array_equal(ms.mean, ref["mean"]) and np.array_equal(ms.mean_se, ref["mean_se"])
    assert np.array_equal(ms.mean_force, ref["force"])
    assert np.array_equal(ms.mean_cone_sites, ref["cone"])
    for j in range(len(heights)):
        assert np.array_equal(ms.layer_mean[j], ref["lm"][j])
        assert np.array_equal(ms.layer_se[j], ref["lse"][j])
        assert np.array_equal(ms.layer_second_moment[j], ref["m2"][j])
        assert np.array_equal(ms.layer_log10_typical[j], ref["typ"][j], equal_nan=True)
    assert ms.fit.exponent == fit.exponent and ms.fit.exponent_se == fit.exponent_se
    assert (ms.growth_log10_per_layer, ms.growth_log10_se) == growth


def test_sign_statistics_come_from_the_same_realisations_as_the_cone_means():
    from isostat.lattice.geometry import Lattice

    ms = mean_response_scaling([8, 10], 5, 2, growth_h_min=1,
                               options=EnsembleOptions(executor="serial"))
    for H, rec in zip(ms.heights, ms.records):
        n_cone = int(Lattice(int(H), int(H)).cone_mask(int(H) // 2, 2).sum())
        assert np.all(rec["npos"] + rec["nneg"] + rec["nzero"] == n_cone)
        # Σ_cone δy in two summation orders: equal to rounding, and equal to f_b (identity).
        assert np.allclose(rec["sum"], rec["mean"] * rec["cone_sites"], rtol=1e-12, atol=1e-12)
        assert np.allclose(rec["sum"], rec["force"], rtol=1e-9, atol=1e-9)
        assert np.all(rec["abs"] >= np.abs(rec["sum"]) - 1e-12)
        assert np.all((rec["maxneg"] > 0) == (rec["nneg"] > 0))


def test_force_distribution_task_equals_the_plain_loop_bit_for_bit():
    from isostat.lattice.network import generate_network

    W, H, depths, samples, seed = 10, 14, [0, 6, 11], 4, 8
    fd = force_distribution(W, H, depths, samples, seed, weight_disorder=0.3,
                            options=EnsembleOptions(executor="serial"))
    pooled = [[] for _ in depths]
    for k in range(samples):
        net = generate_network(W, H, seed=np.random.default_rng(
            np.random.SeedSequence(seed, spawn_key=(k,))), weight_disorder=0.3)
        for j, d in enumerate(depths):
            r = H - 1 - d
            sel = net.has_bond()[r]
            pooled[j].append(net.forces[r][sel])
    for j in range(len(depths)):
        f = np.concatenate(pooled[j])
        assert np.array_equal(fd.q[j], f / f.mean())
        assert fd.mean_force[j] == f.mean()
        assert fd.sample_counts[:, j].tolist() == [len(p) for p in pooled[j]]


def test_engine_keywords_reach_the_ensemble_and_resume(tmp_path):
    a = mean_response_scaling([8, 10], 4, 1, growth_h_min=1, resume_dir=tmp_path / "ms",
                              options=EnsembleOptions(executor="serial"))
    assert sorted(p.name for p in (tmp_path / "ms").iterdir()) == ["H10_W10", "H8_W8"]
    b = mean_response_scaling([8, 10], 4, 1, growth_h_min=1, resume_dir=tmp_path / "ms",
                              options=EnsembleOptions(executor="serial"))
    assert np.array_equal(a.mean, b.mean)
    with pytest.raises(ValueError, match="executor"):
        force_distribution(8, 8, [1], 2, options=EnsembleOptions(executor="threads"))
