import math

import numpy as np
import pytest

from isostat.lattice.exact import histogram_edges
from isostat.lattice.observables import analyse_distribution
from isostat.stats import (bootstrap_log10_mean, growth_rate, log_bin_density, saturation,
                           summarize_log_values, weighted_linear_fit)
from isostat.stats import histogram_power_law as fit_power_law


def _binned(values, edges):
    lg = np.log10(values)
    b = np.clip(np.floor((lg - edges[0]) * (1 / (edges[1] - edges[0]))).astype(int) + 1, 0,
                len(edges))
    return np.bincount(b, minlength=len(edges) + 1)


@pytest.mark.parametrize("theta", [0.7, 1.0, 1.5])
def test_power_law_fit_recovers_known_exponent(theta):
    """Samples of density ∝ x^-θ on [1, 1e8]: the log-binned fit finds θ within 4σ."""
    rng = np.random.default_rng(int(theta * 10))
    a, b, n = 1.0, 1e8, 200_000
    u = rng.random(n)
    if theta == 1.0:
        x = a * (b / a) ** u
    else:
        k = 1 - theta
        x = (a**k + u * (b**k - a**k)) ** (1 / k)
    edges = histogram_edges(-2, 12, 4)
    counts = _binned(x, edges)
    fit, err, nbins = fit_power_law(edges, counts, (1, 7), total=n)
    assert nbins >= 20
    assert abs(fit - theta) < 4 * err + 1e-3
    assert err < 0.02


def test_log_bin_density_normalises_to_one():
    rng = np.random.default_rng(0)
    x = rng.lognormal(3, 2, 100_000)
    edges = histogram_edges(-6, 12, 8)
    counts = _binned(x, edges)
    centre, dens, c = log_bin_density(edges, counts, x.size)
    width = 10.0 ** edges[1:] - 10.0 ** edges[:-1]
    assert np.sum(10.0 ** dens[c > 0] * width[c > 0]) == pytest.approx(1.0, rel=1e-9)


def test_summary_matches_direct_computation():
    rng = np.random.default_rng(1)
    v = rng.lognormal(0, 3, 500)
    v[:50] = 0
    with np.errstate(divide="ignore"):
        s = summarize_log_values(np.log10(v))
    assert s.mean == pytest.approx(v.mean(), rel=1e-12)
    assert s.sem == pytest.approx(v.std(ddof=1) / np.sqrt(v.size), rel=1e-10)
    assert s.median == pytest.approx(np.median(v), rel=1e-12)
    assert s.zero_fraction == pytest.approx(0.1)
    assert s.mean_log10 == pytest.approx(np.log10(v[50:]).mean(), rel=1e-12)


def test_summary_far_beyond_float_range():
    s = summarize_log_values([1000.0, 1000.0 + math.log10(3), -np.inf])
    assert s.log10_mean == pytest.approx(1000 + math.log10(4 / 3), abs=1e-12)
    assert s.mean == math.inf


def test_bootstrap_interval_covers_the_mean():
    rng = np.random.default_rng(2)
    v = rng.exponential(1.0, 400)
    lo, hi = bootstrap_log10_mean(np.log10(v), seed=3)
    assert lo < np.log10(v.mean()) < hi
    assert hi - lo < 0.1


def test_weighted_linear_fit_recovers_line_and_error():
    rng = np.random.default_rng(4)
    x = np.linspace(0, 10, 50)
    slopes = []
    errs = []
    for _ in range(200):
        y = 2.0 + 0.5 * x + rng.normal(0, 0.3, x.size)
        f = weighted_linear_fit(x, y, np.full(x.size, 0.3))
        slopes.append(f.slope)
        errs.append(f.slope_err)
    # the stated error is the actual scatter of the estimate (within 20 %)
    assert np.std(slopes) == pytest.approx(np.mean(errs), rel=0.2)
    assert np.mean(slopes) == pytest.approx(0.5, abs=3 * np.std(slopes) / np.sqrt(200))


def test_saturation_detects_plateau():
    h = np.array([10, 20, 40, 80, 160])
    y = np.array([1.0, 1.8, 2.1, 2.15, 2.12])
    s = saturation(h, y, np.full(5, 0.02))
    assert s.saturated and s.saturation_height == 40
    g = saturation(h, np.array([1, 2, 3, 4, 5.0]), np.full(5, 0.02))
    assert not g.saturated
    assert growth_rate(h, 0.01 * h + 1).slope == pytest.approx(0.01)


def test_analyse_distribution_on_known_histograms():
    edges = histogram_edges(-2, 10, 4)
    nb = len(edges) + 1
    pos = np.zeros((1, nb), dtype=np.int64)
    neg = np.zeros((1, nb), dtype=np.int64)
    pos[0, 10] = 30
    neg[0, 12] = 10
    out = analyse_distribution([5], edges, np.array([60]), pos, neg, np.array([100]),
                               np.array([[2.0], [3.0]]))
    r = out[0]
    assert r.zero_weight == 0.6
    assert r.positive_fraction == 0.75
    assert r.log10_cutoff == 2.5
    assert math.isnan(r.theta)          # cutoff below 3 decades: no window, no fit
