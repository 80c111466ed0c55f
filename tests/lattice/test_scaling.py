"""θ(h), ρ and the zero weight (isostat.lattice.scaling): each checked by an independent route."""

import json
import math

import numpy as np
import pytest

from isostat.cli import schemas
from isostat.lattice.exact import displacements
from isostat.lattice.geometry import Lattice
from isostat.lattice.network import generate_network
from isostat.lattice.scaling import (StudyBins, ThetaStudyTask, analyse_theta_study,
                                     rho_fixed_delta, study_bins)
from tests.cli_helpers import run_cli


def _histogram(values: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Counts of log10|values| on ``edges`` with under- and overflow columns (NumPy only)."""
    lg = np.log10(np.abs(values))
    out = np.zeros(len(edges) + 1, dtype=np.int64)
    idx = np.searchsorted(edges, lg, side="right")    # 0: below edges[0]; len(edges): above
    np.add.at(out, idx, 1)
    return out


def _synthetic_samples(theta: float, decades: float, n_real: int, per_real: int, seed: int):
    """|δy| drawn from P(δ) ∝ δ^-θ on [1, 10^decades] by inverting the CDF."""
    rng = np.random.default_rng(seed)
    u = rng.random((n_real, per_real))
    a = 1.0 - theta
    top = 10.0 ** (a * decades)
    return (1.0 + u * (top - 1.0)) ** (1.0 / a)      # δ with CDF (δ^a - 1) / (top - 1)


@pytest.mark.parametrize("theta", [0.75, 0.9])
def test_theta_fit_recovers_the_exponent_of_synthetic_power_law_samples(theta):
    decades, n_real, per = 12.0, 30, 4000
    v = _synthetic_samples(theta, decades, n_real, per, seed=3)
    edges = -4.0 + np.arange(int((decades + 10 + 4) * 8) + 1) / 8
    pos = np.array([_histogram(r, edges) for r in v])
    neg = np.zeros_like(pos)
    cone = np.array([2 * per])                         # half the sites are "zeros"
    zero = np.full((n_real, 1), per)
    cut = np.log10(v.max(axis=1))[:, None]
    s = analyse_theta_study([1000], [edges], [pos], [neg], zero, cone, cut, n_boot=100)
    r = s.heights[0]
    assert r.fit_window == pytest.approx((0.3 * cut.mean(), 0.9 * cut.mean()))
    assert r.theta_err > 0 and r.theta_err < 0.02
    assert abs(r.theta - theta) < 4 * r.theta_err, (r.theta, r.theta_err)
    assert r.zero_weight == pytest.approx(0.5) and r.zero_weight_err == 0.0


def test_rho_fit_recovers_a_known_h_exponent_at_fixed_delta():
    """Counts per decade ∝ h^-ρ 10^(-(θ-1) j) (Poisson), cutoff 0.02 h decades: ρ back."""
    rho, theta, n_real = 1.4, 0.85, 40
    heights = [400, 600, 900, 1350, 2000]
    rng = np.random.default_rng(7)
    edges, pos, lcs = [], [], []
    for h in heights:
        lc = 0.02 * h
        e = -4.0 + np.arange(int((lc + 14) * 2) + 1) / 2.0          # 2 bins per decade
        centre = 0.5 * (e[1:] + e[:-1])
        width = np.diff(10.0 ** e)
        mean = 2e6 * h ** -rho * (10.0 ** centre) ** -theta * width * (centre < lc)
        counts = rng.poisson(mean / n_real, size=(n_real, len(mean)))
        pos.append(np.concatenate([np.zeros((n_real, 1), int), counts,
                                   np.zeros((n_real, 1), int)], axis=1))
        edges.append(e)
        lcs.append(np.full(n_real, lc))
    k = len(heights)
    s = analyse_theta_study(heights, edges, pos, [np.zeros_like(p) for p in pos],
                            np.zeros((n_real, k), int), np.full(k, 10 ** 6),
                            np.array(lcs).T, n_boot=100)
    assert s.rho_decades >= 4 and len(s.rho_heights) == k
    assert abs(s.rho - rho) < 4 * s.rho_err and s.rho_err < 0.2, (s.rho, s.rho_err)
    # θ the same at every height: the prefactor's exponent is the same ρ
    assert abs(s.rho_prefactor - rho) < 4 * s.rho_prefactor_err, (s.rho_prefactor,
                                                                   s.rho_prefactor_err)
    for r in s.heights:
        assert abs(r.theta - theta) < 4 * r.theta_err + 0.01


def test_rho_at_fixed_delta_and_of_the_prefactor_differ_when_theta_depends_on_h():
    """P_h = A h^-ρ δ^-θ(h) with θ(h) = 1 − 60/h (noiseless): ``rho_prefactor`` is ρ, while
    P_h at fixed δ falls faster, by ≈ log10 δ · dθ/d log10 h."""
    rho, heights = 1.0, [500, 700, 1000, 1400, 2000]
    edges, pos, lcs = [], [], []
    for h in heights:
        theta, lc = 1.0 - 60.0 / h, 0.02 * h
        e = -4.0 + np.arange(int((lc + 14) * 4) + 1) / 4.0
        centre = 0.5 * (e[1:] + e[:-1])
        lo, hi = 10.0 ** e[:-1], 10.0 ** e[1:]
        a = 1.0 - theta
        mean = 1e15 * h ** -rho * (hi ** a - lo ** a) / a * (centre < lc)   # exact integral
        pos.append(np.concatenate([[0], np.rint(mean), [0]])[None, :].repeat(2, axis=0))
        edges.append(e)
        lcs.append(np.full(2, lc))
    k = len(heights)
    s = analyse_theta_study(heights, edges, pos, [np.zeros_like(p) for p in pos],
                            np.zeros((2, k), int), np.full(k, 10 ** 9), np.array(lcs).T,
                            n_boot=10)
    for h, r in zip(heights, s.heights):
        assert r.theta == pytest.approx(1.0 - 60.0 / h, abs=2e-3)
    assert s.rho_prefactor == pytest.approx(rho, abs=0.02)
    assert s.rho > rho + 0.5          # ≈ 1 + 0.6 lc ln10 (1 − θ) = 1 + 1.7 here


def test_rho_fixed_delta_is_exact_on_noiseless_power_laws():
    j = np.arange(0, 40)
    heights = [100, 200, 400]
    counts = [1e9 * h ** -1.0 * 10.0 ** (-0.1 * j) for h in heights]
    rho, nd, used = rho_fixed_delta(heights, [j] * 3, counts, [1, 1, 1],
                                    [(2.0, 12.0), (5.0, 20.0), (10.0, 35.0)])
    assert rho == pytest.approx(1.0, abs=1e-12)
    assert used == (100, 200, 400) and nd == 15              # decades 5..11 and 10..19
    assert math.isnan(rho_fixed_delta(heights, [j] * 3, counts, [1, 1, 1],
                                      [(2.0, 5.0), (6.0, 9.0), (10.0, 13.0)])[0])


def test_study_bins_follow_the_height_and_are_unions_of_the_fine_grid():
    b = study_bins([50, 400, 2000, 30000, 100000])
    assert b.bins_per_decade == (64, 16, 4, 1, 1)
    assert b.fine_bins_per_decade == 64
    for k, h in enumerate(b.heights):
        e = b.edges(k)
        # the default window (0.3..0.9 of the predicted cutoff) holds >= 48 bins, or 64/decade
        assert (0.6 * max(1.0, 0.018 * h) * b.bins_per_decade[k] >= 48
                or b.bins_per_decade[k] == 64)
        assert e[-1] >= 0.03 * h + 10 and e[0] == -4.0
    fine = np.arange(2 * (int((b.fine_top + 4) * 64) + 2)).reshape(2, -1)
    small = StudyBins((5, 6), (64, 8), (12.0, 12.0), 64)
    out = small.split(small.rebin(fine[:, :(12 + 4) * 64 + 2]))
    assert out[0].sum() == fine[0, :(16 * 64 + 2)].sum()
    assert out[1][1] == fine[1, 1:9].sum() and out[1].sum() == fine[1, :16 * 64 + 2].sum()


def _stored_field(W, H, seed):
    net = generate_network(W, H, seed=seed)
    f = displacements(net)                       # the full-field path (numba kernel)
    cone = Lattice(W, H).cone_mask(W // 2, apex_row=1)
    return f.dy, cone


@pytest.mark.parametrize("seed", [1, 4, 11])
def test_stream_histograms_and_zero_weight_equal_those_of_the_stored_field(seed):
    W, H = 40, 60
    heights = (3, 10, 25, 39, 58)
    task = ThetaStudyTask(W, H, heights)
    s = task.sample(seed)
    dy, cone = _stored_field(W, H, seed)
    b = task.bins
    pos, neg = b.split(s["positive"]), b.split(s["negative"])
    for k, h in enumerate(heights):
        v = dy[1 + h][cone[1 + h]]
        assert s["cone_sites"][k] == v.size
        assert s["zero"][k] == np.count_nonzero(v == 0.0)
        np.testing.assert_array_equal(pos[k], _histogram(v[v > 0], b.edges(k)))
        np.testing.assert_array_equal(neg[k], _histogram(v[v < 0], b.edges(k)))
        top = np.abs(v).max()
        assert s["log10_cutoff"][k] == (pytest.approx(math.log10(top)) if top > 0 else -math.inf)


def test_distribution_record_has_rho_and_the_per_height_study_fields(capsys):
    code, out, err = run_cli(["distribution", "--width", "202", "--height", "202", "--heights",
                              "120,160,200", "--samples", "6", "--workers", "1", "--json",
                              "--quiet"])
    assert code == 0, err
    rec = json.loads(out)
    assert schemas.validate(rec, schemas.schema_for("distribution")) == []
    assert schemas.unexplained_nulls(rec) == []
    for key in ("rho", "rho_err", "rho_window_syst", "rho_heights"):
        assert key in rec
    for row in rec["heights"]:
        for key in ("theta_bootstrap_err", "theta_window_syst", "zero_weight_err",
                    "zero_weight_moving", "rho_local", "rho_local_err"):
            assert key in row
    assert rec["heights"][0]["zero_weight_err"] > 0


def test_theta_extrapolation_recovers_the_limit_of_the_scaling_form():
    from isostat.lattice.scaling import HeightScaling, theta_extrapolation

    def point(h, lc, theta):
        nan = math.nan
        return HeightScaling(h, 10, h + 1, nan, nan, nan, nan, 10, lc, 0.1, theta, 0.002, nan,
                             0.001, (0.3 * lc, 0.9 * lc), "", 0.5, 0, 0)

    pts = [point(h, 0.0165 * h, 0.998 - 1.2 / (0.0165 * h)) for h in (1000, 2000, 4000, 8000)]
    out = theta_extrapolation(pts)
    assert out["theta_inf_heights"] == (2000, 4000, 8000)        # cutoff >= 10^30 only
    assert out["theta_inf"] == pytest.approx(0.998, abs=1e-9)
    assert out["theta_inf_kappa"] == pytest.approx(1.2, abs=1e-7)
    assert math.isnan(theta_extrapolation(pts[:3])["theta_inf"])  # two heights: no fit


def test_spread_beyond_float64_row_range_is_measured_and_not_flagged():
    """A realisation whose nonzero |δy| span ~300 decades (where one float64 scale per row
    flushed values to zero before per-value exponents) is measured and no longer flagged."""
    e = -4.0 + np.arange(400 * 2 + 1) / 2.0
    ok, wide = np.zeros((3, len(e) + 1), int), np.zeros((3, len(e) + 1), int)
    ok[:, 10:60] = 5                                  # 25 decades in every realisation
    wide[:, 10:60] = 5
    wide[1, 10 + 2 * 300] = 1                         # one realisation spans ~300 decades
    s = analyse_theta_study([1000, 1001], [e, e], [ok, wide], [ok * 0, wide * 0],
                            np.zeros((3, 2), int), [100, 100], np.full((3, 2), 20.0), n_boot=10)
    assert [q.range_exceeded for q in s.heights] == [False, False]
    assert s.heights[0].log10_spread == pytest.approx(25.0)
    assert s.heights[1].log10_spread == pytest.approx(300.5)


def test_the_window_systematic_is_a_stated_family_of_equal_width_windows():
    from isostat.lattice.scaling import WINDOW_FRACTION, WINDOW_SHIFTS, WINDOW_SYSTEMATIC_TEXT

    width = WINDOW_FRACTION[1] - WINDOW_FRACTION[0]
    assert all(abs((hi - lo) - width) < 1e-12 for lo, hi in WINDOW_SHIFTS)
    lows = [lo for lo, _ in WINDOW_SHIFTS]
    assert lows == sorted(lows) and lows[0] == 0.15 and WINDOW_SHIFTS[-1] == WINDOW_FRACTION
    # no window reaches closer to the cutoff than the default one
    assert max(hi for _, hi in WINDOW_SHIFTS) <= WINDOW_FRACTION[1]
    assert "0.15 to 0.30" in WINDOW_SYSTEMATIC_TEXT
