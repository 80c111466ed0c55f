"""``benchmarks/regrouped_errors.py`` (issue 25, part 2) regroups the units of independent runs
and re-runs the package's estimators, vectorised: they must be the package's estimators (the
crossover slope and its replicates' error; the jamming power law over its window)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from isostat.lattice import crossover as C
from isostat.packing import jamming as J
from tests.bench_helpers import BENCHMARKS, load_benchmark


@pytest.fixture(scope="module")
def bench():
    import sys

    sys.path.insert(0, str(BENCHMARKS))         # the script imports _seed_ranges
    try:
        yield load_benchmark("regrouped_errors")
    finally:
        sys.path.remove(str(BENCHMARKS))


def test_vectorised_slope_is_the_crossover_slope(bench):
    rng = np.random.default_rng(3)
    v = np.exp(rng.normal(2.0, 0.5, (50, 4)))
    rel = rng.uniform(0.05, 0.4, (50, 4))
    v[3, 1], rel[7, 2], v[9, 0] = np.nan, np.nan, -1.0      # points the fit leaves out
    got = bench._slopes(v, rel)
    want = [C._slope(bench.OVS, v[i], rel[i] * v[i])[0] for i in range(50)]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_crossover_errors_are_the_packages_replicate_sd(bench):
    """The regrouped studies' errors: the SD of the replicates refitted as the package does
    (ν: the data's relative errors held; μ: each replicate's own linearised errors), without
    runaways, times sqrt(24/23)."""
    rng = np.random.default_rng(4)
    res = {}
    for s in range(3):
        pts = [{"saturation_length": 10 * (ov / 0.01) ** -0.45 * math.exp(rng.normal(0, 0.1)),
                "saturation_length_mean": 8 * (ov / 0.01) ** -0.4,
                "log10_Dy_plateau": 2 * (ov / 0.01) ** -0.45} for ov in bench.OVS]
        reps = {}
        for key, rk in (("saturation_length", "ell"), ("saturation_length_mean", "ell_mean"),
                        ("log10_Dy_plateau", "P")):
            base = np.array([p[key] for p in pts])
            reps[rk] = np.column_stack([base, base[:, None] * np.exp(rng.normal(0, 0.1, (4, 200)))])
        reps["P_lin_err"] = 0.1 * reps["P"] * np.exp(rng.normal(0, 0.1, (4, 201)))
        res[s] = {"st": {"points": pts}, "reps": reps}
    got = bench.crossover_estimates(bench.crossover_arrays(res))
    x = bench.OVS
    for i, s in enumerate(sorted(res)):
        R = res[s]["reps"]
        rel = np.array([C._spread(R["ell"][j, 1:]) for j in range(4)]) / R["ell"][:, 0]
        rep = [C._slope(x, R["ell"][:, b], rel * R["ell"][:, b])[0] for b in range(1, 201)]
        assert got["nu"][1][i] == pytest.approx(C._sd(rep) * math.sqrt(24 / 23), rel=1e-10)
        rep = [C._slope(x, R["P"][:, b], R["P_lin_err"][:, b])[0] for b in range(1, 201)]
        assert got["mu"][1][i] == pytest.approx(C._sd(rep) * math.sqrt(24 / 23), rel=1e-10)
        assert got["mu"][0][i] == pytest.approx(C._slope(x, R["P"][:, 0], R["P_lin_err"][:, 0])[0],
                                                rel=1e-10)


def test_vectorised_power_law_is_the_jamming_fit_over_its_window(bench):
    rng = np.random.default_rng(5)
    p = np.array(bench.PRESSURES)
    for _ in range(20):
        e = np.round(60 * (p / 1e-2) ** 0.5 * np.exp(rng.normal(0, 0.3, (8, p.size))))
        y = p ** 0.5 * np.exp(rng.normal(0, 0.4, (8, p.size)))
        y[rng.random(y.shape) < 0.05] = np.nan                  # unconverged packings
        m = np.nanmean(e, axis=0) >= 4
        want = J._slope(p[m], np.nanmean(y[:, m], axis=0))
        assert bench._power_fits(y, e, np.log(p), 4.0) == pytest.approx(want, rel=1e-10)
