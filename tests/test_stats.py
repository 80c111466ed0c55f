"""isostat.stats: the estimators every error bar comes from."""

import math

import numpy as np
import pytest

from isostat import stats


def _correlated_ensemble(rng, realisations=30, sites=50, between=1.0, within=1.0):
    """Sites of one realisation share an offset: correlated within, independent between."""
    offset = rng.normal(0.0, between, size=(realisations, 1))
    return offset + rng.normal(0.0, within, size=(realisations, sites))


def test_bootstrap_error_matches_scatter_of_repeated_runs():
    # The bootstrap over realisations must reproduce the actual scatter of the
    # statistic between independent repetitions of the whole ensemble.
    rng = np.random.default_rng(12)
    values, errs, naive = [], [], []
    for rep in range(150):
        data = _correlated_ensemble(rng)
        b = stats.bootstrap(lambda d: d.mean(), data, n_boot=300, seed=rep)
        values.append(b.value)
        errs.append(b.err)
        naive.append(data.std(ddof=1) / math.sqrt(data.size))   # sites as independent
    scatter = np.std(values, ddof=1)
    # 150 repetitions: the scatter itself is known to ~6 %; the bootstrap is biased low
    # by ~sqrt((n-1)/n) = 2 % at n = 30.
    assert np.mean(errs) == pytest.approx(scatter, rel=0.15)
    # Treating the correlated sites as independent underestimates the error several times.
    assert np.mean(naive) < scatter / 3


def test_bootstrap_keeps_rows_together_and_is_reproducible():
    x = np.arange(20.0)
    y = 2.0 * x
    # Resampling rows of (x, y) jointly: the ratio is exactly 2 in every replicate.
    b = stats.bootstrap(lambda a, c: np.sum(c) / np.sum(a), x + 1, 2 * (x + 1), n_boot=50)
    assert b.value == 2.0 and b.err == pytest.approx(0.0, abs=1e-15)
    b1 = stats.bootstrap(np.mean, y, seed=3)
    b2 = stats.bootstrap(np.mean, y, seed=3)
    assert b1 == b2 and b1.n_realisations == 20 and b1.low < b1.value < b1.high


def test_bootstrap_counts_failed_replicates_and_checks_input():
    data = np.array([0.0, 0.0, 0.0, 1.0])
    b = stats.bootstrap(lambda d: 1.0 / d.sum() if d.sum() else math.nan, data, n_boot=400)
    # P(no 1 in a resample of 4) = (3/4)^4 = 0.316.
    assert b.failed == pytest.approx(0.316, abs=0.07)
    with pytest.raises(ValueError, match="same number of realisations"):
        stats.bootstrap(np.mean, np.ones(3), np.ones(4))
    with pytest.raises(ValueError, match="level"):
        stats.bootstrap(np.mean, np.ones(3), level=1.5)


def test_bootstrap_vector_statistic():
    rng = np.random.default_rng(1)
    data = rng.normal(size=(40, 3)) * np.array([1.0, 2.0, 4.0])
    b = stats.bootstrap(lambda d: d.mean(axis=0), data, n_boot=500)
    assert b.err.shape == (3,)
    expected = data.std(axis=0, ddof=1) / math.sqrt(40)
    np.testing.assert_allclose(b.err, expected, rtol=0.2)


def test_power_law_fit_recovers_exponent_and_agrees_with_linear_fit():
    x = np.array([10.0, 20.0, 40.0, 80.0, 160.0])
    rng = np.random.default_rng(5)
    y = 3.0 * x**0.75 * np.exp(rng.normal(0, 0.01, x.size))
    f = stats.power_law_fit(x, y, 0.01 * y)
    assert f.exponent == pytest.approx(0.75, abs=4 * f.exponent_se)
    line = stats.weighted_linear_fit(np.log(x), np.log(y), np.full(x.size, 0.01))
    assert f.exponent == pytest.approx(line.slope, rel=1e-12)
    assert f.exponent_se == pytest.approx(line.slope_err, rel=1e-12)
    with pytest.raises(ValueError, match="y > 0"):
        stats.power_law_fit(x, -y, y)


def test_linear_slope_matches_polyfit_covariance():
    rng = np.random.default_rng(2)
    v = 0.3 * np.arange(30) + rng.normal(0, 1, 30)
    slope, se = stats.linear_slope(v, 5)
    coef, cov = np.polyfit(np.arange(5, 30), v[5:], 1, cov=True)
    assert slope == pytest.approx(coef[0], rel=1e-12)
    assert se == pytest.approx(math.sqrt(cov[0, 0]), rel=1e-10)
    assert all(math.isnan(t) for t in stats.linear_slope([1.0, 2.0], 0))


def test_mean_sem():
    m, s, n = stats.mean_sem([1.0, 2.0, 3.0, np.nan])
    assert (m, n) == (2.0, 3) and s == pytest.approx(1.0 / math.sqrt(3))
    assert math.isnan(stats.mean_sem([1.0])[1])


# --- added by issue-12-response


def test_jackknife_of_the_mean_is_the_standard_error():
    from isostat.stats import jackknife

    x = np.random.default_rng(3).normal(size=40)
    j = jackknife(lambda v: float(np.mean(v)), x, groups=40)
    assert abs(j.err - x.std(ddof=1) / np.sqrt(40)) < 1e-12
    assert j.value == float(np.mean(x)) and j.n_groups == 40


def test_jackknife_groups_keep_realisations_together():
    from isostat.stats import jackknife

    # Realisations contribute lists of different lengths; duplicating every value inside
    # a realisation changes nothing when whole realisations are left out together.
    rng = np.random.default_rng(4)
    parts = [rng.normal(size=rng.integers(1, 5)) + rng.normal() for _ in range(30)]
    twice = [np.repeat(p, 2) for p in parts]

    def stat(ps):
        return float(np.mean(np.concatenate(ps)))

    a, b = jackknife(stat, parts, groups=10), jackknife(stat, twice, groups=10)
    assert abs(a.err - b.err) < 1e-12 and a.err > 0


def test_jackknife_rejects_mismatched_lengths():
    from isostat.stats import jackknife

    with pytest.raises(ValueError, match="same number"):
        jackknife(lambda a, b: 0.0, np.zeros(3), np.zeros(4))


def test_jackknife_of_a_vector_statistic_matches_its_components():
    from isostat.stats import jackknife

    x = np.random.default_rng(5).normal(size=(25, 2))
    both = jackknife(lambda v: v.mean(axis=0), x, groups=5)
    first = jackknife(lambda v: float(v[:, 0].mean()), x, groups=5)
    assert both.err.shape == (2,) and abs(both.err[0] - first.err) < 1e-15


def test_pooled_count_error_matches_the_scatter_of_pooled_sums():
    from isostat.stats import pooled_count_error

    # Realisations whose counts are strongly correlated within a realisation: the
    # pooled error is far above Poisson and equals the scatter of independent pools.
    rng = np.random.default_rng(9)
    pools = []
    for _ in range(400):
        c = rng.poisson(rng.exponential(20.0, size=(30, 1)) * np.ones((1, 3)))
        pools.append(c.sum(axis=0))
    one = rng.poisson(rng.exponential(20.0, size=(30, 1)) * np.ones((1, 3)))
    est = pooled_count_error(one)
    true = np.std(pools, axis=0, ddof=1)
    assert np.all(np.abs(est / true - 1) < 0.5)
    assert np.all(true > 3 * np.sqrt(np.mean(pools, axis=0)))


# --- added by issue-12-networks: several ensembles and measured crossings


def test_first_crossing_interpolates_and_never_extrapolates():
    from isostat.stats import first_crossing

    x = np.linspace(0.0, 1.0, 11)
    assert first_crossing(x, x, 1.0 - x) == (pytest.approx(0.5), 1)
    # parallel curves: no crossing inside the grid, however close they come
    assert np.isnan(first_crossing(x, x, x + 1e-9)[0])
    assert first_crossing(x, x, x + 1e-9)[1] == 0


def test_curve_crossing_error_matches_the_scatter_of_repeated_ensembles():
    """Two distribution functions of different width cross at their common centre."""
    from isostat.stats import curve_crossing

    grid = np.linspace(-1.0, 1.0, 201)

    def cdf(t):
        return np.searchsorted(np.sort(t), grid, side="left") / len(t)

    rng = np.random.default_rng(3)
    xs, errs = [], []
    for _ in range(40):
        a, b = rng.normal(0.0, 1.0, 150), rng.normal(0.0, 0.3, 150)
        c = curve_crossing(grid, cdf, cdf, a, b, n_boot=100, seed=1)
        assert c.crosses
        xs.append(c.x)
        errs.append(c.err)
    assert abs(np.mean(xs)) < 4 * np.std(xs) / np.sqrt(len(xs))
    assert 0.6 < np.mean(errs) / np.std(xs, ddof=1) < 1.6
    shifted = curve_crossing(grid, cdf, cdf, rng.normal(0, 0.3, 150) - 0.5,
                             rng.normal(0, 0.3, 150) + 0.5, n_boot=20)
    assert not shifted.crosses and np.isnan(shifted.x) and np.isnan(shifted.err)
    assert shifted.bootstrap_fraction < 0.05


def test_bootstrap_groups_pairs_equal_ensembles_and_resamples_others_alone():
    from isostat.stats import bootstrap, bootstrap_groups

    rng = np.random.default_rng(0)
    a = rng.normal(size=50)
    b = a + rng.normal(scale=0.1, size=50)          # strongly correlated with a, sample by sample
    diff = bootstrap_groups(lambda x, y: y.mean() - x.mean(), a, b, seed=2)
    assert diff.err == bootstrap(lambda x, y: y.mean() - x.mean(), a, b, seed=2).err
    alone = bootstrap_groups(lambda x, y: y.mean() - x.mean(), a, b, paired=False, seed=2)
    assert alone.err > 5 * diff.err                 # pairing keeps the correlation
    short = bootstrap_groups(lambda x, y: y.mean() - x.mean(), a, b[:40], seed=2)
    assert short.n_realisations == 40 and short.err == pytest.approx(alone.err, rel=0.3)


# --------------------------------------------------------------------------- log10 <v> errors (issue 25)

def test_log10_mean_error_is_the_bootstrap_for_light_tails():
    rng = np.random.default_rng(3)
    lv = rng.normal(2.0, 0.2, 400)          # v within a factor of ~3: a light tail
    r = stats.log10_mean_error(lv, n_boot=400, seed=1)
    s = stats.summarize_log_values(lv)
    assert r.value == s.log10_mean
    assert r.delta_err == pytest.approx(10 ** (s.log10_sem - s.log10_mean) / math.log(10))
    assert r.err >= r.bootstrap_err
    assert r.err == pytest.approx(r.delta_err, rel=0.2)
    assert r.exponent == pytest.approx(0.5, abs=0.1)
    assert r.method == "m-out-of-n bootstrap extrapolation"


def test_log10_mean_error_needs_two_samples_and_a_nonzero_one():
    assert math.isnan(stats.log10_mean_error([1.0]).err)
    assert math.isnan(stats.log10_mean_error([-np.inf, -np.inf]).err)
    few = stats.log10_mean_error([0.0, 1.0, 2.0], seed=0)
    assert few.method == "bootstrap" and few.err == few.bootstrap_err


@pytest.mark.slow
def test_log10_mean_error_matches_the_scatter_of_independent_replicas_where_few_samples_dominate():
    # A broad, left-skewed log10 v bounded above (the shape of log10 D_y at 70 x 500): 300
    # independent replicas of n = 300; the quoted error of each against their scatter.
    rng = np.random.default_rng(11)
    recs = [stats.log10_mean_error(60.0 * rng.beta(3.0, 1.5, 300), n_boot=300, seed=k)
            for k in range(300)]
    sd = np.std([r.value for r in recs], ddof=1)

    def ratio(errs):
        return sd / math.sqrt(np.mean(np.square(errs)))

    # An honest error gives 1 within ~0.04 (300 replicas).  Measured: 0.71 (conservative:
    # on a tail bounded this sharply the subsamples over-weight it), the delta method
    # above 1.15 (optimistic).  The claim tested: never optimistic, at most 1.5x conservative.
    assert 0.67 < ratio([r.err for r in recs]) < 1.05
    assert ratio([r.delta_err for r in recs]) > 1.15
