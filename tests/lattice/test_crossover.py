"""The crossover study: the saturation length l(O_v) and its exponent nu (issue 27)."""

import math

import numpy as np
import pytest

from isostat.ensemble.engine import EnsembleOptions
from isostat.lattice.crossover import (CrossoverTask, check_study_memory, crossover_heights,
                                       crossover_study, saturation_fit, summarise_crossover)


def test_saturation_fit_recovers_the_plateau_and_the_length_of_its_own_form():
    h = np.array([6, 10, 20, 40, 80, 160, 320])
    for P, ell in ((3.0, 12.0), (8.0, 70.0)):
        p, l_ = saturation_fit(h, P * (1 - np.exp(-(h - 2) / ell)))
        assert p == pytest.approx(P, rel=1e-6) and l_ == pytest.approx(ell, rel=1e-6)


def test_saturation_fit_refuses_curves_it_cannot_fit():
    assert all(math.isnan(v) for v in saturation_fit([6, 10], [1.0, 2.0]))
    assert all(math.isnan(v) for v in saturation_fit([6, 10, 20], [-1.0, -2.0, -1.0]))


def _synthetic(ovs, nu, heights, samples, rng, noise=0.3):
    """log10 D_y samples from a known l = 3 O_v^-nu, plateau P = 0.04 l: the analysis must
    recover nu (an independent check of the fits and the bootstrap, not of the physics)."""
    data = []
    for ov in ovs:
        ell = 3.0 * ov ** -nu
        P = 0.04 * ell
        data.append([P * (1 - np.exp(-(H - 2) / ell)) + noise * rng.standard_normal(samples)
                     for H in heights])
    return data


def test_summary_recovers_a_known_exponent_within_its_error():
    rng = np.random.default_rng(5)
    ovs = [0.005, 0.01, 0.02, 0.05, 0.1]
    heights = crossover_heights(2000, 12)
    data = _synthetic(ovs, 0.7, heights, 40, rng)
    st = summarise_crossover(ovs, [heights] * 5, [heights] * 5, data, width_ratio=1.0,
                             n_boot=40)
    assert abs(st.nu - 0.7) <= 3 * st.nu_err and st.nu_err < 0.1
    assert st.nu_fit_range[0] <= st.nu <= st.nu_fit_range[1]
    # the half-plateau definition: l_1/2 = l ln 2 for this form, so the same exponent
    assert abs(st.nu_half - 0.7) <= 3 * st.nu_half_err + 0.05
    assert st.plateau_exponent == pytest.approx(0.7, abs=0.1)
    assert st.collapse_rms < 0.2
    for p, ov in zip(st.points, ovs):
        assert p.saturated
        assert abs(p.saturation_length - 3.0 * ov ** -0.7) <= 4 * p.saturation_length_err


def test_task_sample_is_reproducible_and_complete():
    t = CrossoverTask(8, 12, 0.2)
    a, b = t.sample(3), t.sample(3)
    assert a == b
    assert set(t.per_sample) <= set(a) and a["trusted"]


def test_study_runs_resumes_bit_for_bit_and_states_memory(tmp_path):
    opts = EnsembleOptions(executor="serial")
    kw = dict(heights=[5, 8, 12], options=opts, n_boot=10)
    st, facts = crossover_study([0.1, 0.3], 3, 2, resume_dir=tmp_path, **kw)
    st2, facts2 = crossover_study([0.1, 0.3], 3, 2, resume_dir=tmp_path, **kw)
    assert facts2["computed_blocks"] == 0 and facts2["resumed_blocks"] == facts["computed_blocks"]
    np.testing.assert_equal(st2.record(), st.record())
    assert facts["bytes_per_worker"] > 0
    assert [p.samples for p in st.points] == [3, 3]


def test_study_refuses_bad_input_before_any_work():
    with pytest.raises(ValueError, match="ov"):
        crossover_study([0.0, 0.1], 3, heights=[5, 8, 12])
    with pytest.raises(ValueError, match="distinct"):
        crossover_study([0.1, 0.1], 3, heights=[5, 8, 12])
    with pytest.raises(ValueError, match="heights"):
        crossover_study([0.1], 3, heights=[5, 8])
    with pytest.raises(ValueError, match="per worker"):
        check_study_memory([0.1], [10**6], 1.0, 4)


def test_half_length_below_the_first_height_is_interpolated_not_clipped():
    """Where T already reaches half its last value at the first height, ℓ_½ is interpolated
    from T = 0 at no free row (it used to be the first height itself: a bound, piled up on
    one number); it is continuous where the crossing moves below the first height."""
    from isostat.lattice.crossover import _half_length

    h = np.array([6, 9, 15, 24, 39, 62, 100])          # free rows 4, 7, ..., 98
    free = h - 2
    y = 1.0 - np.exp(-free / 3.0)                        # ℓ ln 2 ≈ 2.1 free rows < 4
    half = 0.5 * y[-1]
    assert _half_length(h, y) == pytest.approx(4 * half / y[0], rel=1e-12)
    assert _half_length(h, y) < 4
    # T(first) just above, at, and just below half: ℓ_½ moves through 4 without a jump
    for eps in (1e-9, 0.0, -1e-9):
        z = y.copy()
        z[0] = half * (1 + eps)
        assert _half_length(h, z) == pytest.approx(4.0, abs=1e-6)
    assert math.isnan(_half_length(h, np.r_[0.0, -y[1:]]))      # no growth: no length


def test_sd_of_replicates_is_the_plain_sd_and_drops_only_runaway_fits():
    """The plateau exponent's error is the replicates' SD (not half their 68 % interval);
    a runaway fit far outside the rest is left out, a normal sample loses nothing."""
    from isostat.lattice.crossover import RUNAWAY_SPREADS, _sd, _spread

    v = np.random.default_rng(1).standard_normal(200)
    assert _sd(v) == pytest.approx(np.std(v, ddof=1), rel=1e-12)
    far = np.r_[v, 1e6, np.nan]
    assert _sd(far) == pytest.approx(np.std(v, ddof=1), rel=1e-12)
    # just inside the runaway bound: kept (it is part of the distribution)
    edge = np.median(v) + 0.99 * RUNAWAY_SPREADS * _spread(np.r_[v, 0.0])
    assert _sd(np.r_[v, edge]) == pytest.approx(np.std(np.r_[v, edge], ddof=1), rel=1e-12)
    assert math.isnan(_sd(v[:9]))


def test_plateau_linear_error_matches_the_scatter_of_refits_with_known_noise():
    """Known answer: refit curves with Gaussian noise of known SD per height; the SD of the
    fitted plateaus is the linearised error (delta method) within 10 % (the Monte Carlo's own
    SD is 3 %)."""
    from isostat.lattice.crossover import plateau_linear_error

    rng = np.random.default_rng(7)
    h = np.array(crossover_heights(400, 9))
    P, ell = 2.0, 40.0
    truth = P * (1 - np.exp(-(h - 2) / ell))
    s = 0.02 + 0.02 * rng.random(h.size)
    fits = np.array([saturation_fit(h, truth + s * rng.standard_normal(h.size), s)[0]
                     for _ in range(600)])
    lin = plateau_linear_error(h, truth, s, P, ell)
    assert np.std(fits, ddof=1) == pytest.approx(lin, rel=0.1)
    assert math.isnan(plateau_linear_error(h, truth, s, math.nan, ell))


def _plateau_study(ovs, heights, samples, rng, *, mu=0.7, bend=0.0, noise=0.3):
    """log10 D_y samples with ℓ = 3 O_v^-0.7 and plateau P = 2.5 O_v^-μ (times
    ``1 + bend ln(O_v/0.03)^2``: off a power law), Gaussian noise per sample."""
    data = []
    for ov in ovs:
        ell = 3.0 * ov ** -0.7
        P = 0.25 * ov ** -mu * (1 + bend * math.log(ov / 0.03) ** 2)
        data.append([P * (1 - np.exp(-(H - 2) / ell)) + noise * rng.standard_normal(samples)
                     for H in heights])
    return data


def test_plateau_exponent_is_untrusted_where_the_plateaus_are_off_one_power_law():
    ovs = [0.01, 0.02, 0.05, 0.1]
    hs = crossover_heights(600, 9)
    ok = summarise_crossover(ovs, [hs] * 4, [hs] * 4,
                             _plateau_study(ovs, hs, 40, np.random.default_rng(3)),
                             width_ratio=1.0, n_boot=20)
    assert ok.plateau_exponent_trusted and ok.plateau_exponent_warnings == ()
    bent = summarise_crossover(ovs, [hs] * 4, [hs] * 4,
                               _plateau_study(ovs, hs, 40, np.random.default_rng(3), bend=0.5),
                               width_ratio=1.0, n_boot=20)
    assert not bent.plateau_exponent_trusted
    assert any("power law" in w for w in bent.plateau_exponent_warnings)
    rec = bent.record()
    assert rec["plateau_exponent_trusted"] is False and rec["plateau_exponent_warnings"]
    short = summarise_crossover(ovs, [hs[:4]] * 4, [hs[:4]] * 4,
                                [d[:4] for d in _plateau_study(ovs, hs, 40,
                                                               np.random.default_rng(3))],
                                width_ratio=1.0, n_boot=20)
    assert not short.plateau_exponent_trusted
    assert any("not saturated" in w for w in short.plateau_exponent_warnings)


def _linearised_mu_error(ovs, heights, samples, noise, mu=0.7):
    """The first-order SD of μ for :func:`_plateau_study`: each plateau's delta-method
    error from the true curve and the true per-height error, then weighted least squares."""
    from isostat.lattice.crossover import plateau_linear_error

    x, w = np.log(ovs), []
    h = np.asarray(heights)
    for ov in ovs:
        ell, P = 3.0 * ov ** -0.7, 0.25 * ov ** -mu
        s = np.full(h.size, noise / math.sqrt(samples))
        e = plateau_linear_error(h, P * (1 - np.exp(-(h - 2) / ell)), s, P, ell)
        w.append((P / e) ** 2)
    w = np.array(w)
    xm = np.sum(w * x) / np.sum(w)
    return 1.0 / math.sqrt(np.sum(w * (x - xm) ** 2))


@pytest.mark.slow
def test_plateau_exponent_error_matches_independent_synthetic_studies():
    """Known answer: 40 independent synthetic studies with a known μ.  Their observed SD of
    μ and the RMS error each quotes must both match the first-order SD (and so each other)
    within the ratio's own 68 % range at K = 40 (1 ± 0.11) times about 2.5."""
    ovs = [0.01, 0.02, 0.05, 0.1]
    hs = crossover_heights(600, 9)
    rng = np.random.default_rng(2025)
    mus, errs = [], []
    for _ in range(40):
        st = summarise_crossover(ovs, [hs] * 4, [hs] * 4, _plateau_study(ovs, hs, 24, rng),
                                 width_ratio=1.0, n_boot=100, seed=int(rng.integers(1 << 30)))
        mus.append(st.plateau_exponent), errs.append(st.plateau_exponent_err)
    mus, errs = np.array(mus), np.array(errs)
    ref = _linearised_mu_error(ovs, hs, 24, 0.3)
    rms = float(np.sqrt(np.mean(errs ** 2)))
    assert abs(mus.mean() - 0.7) < 3 * ref / math.sqrt(40)
    assert rms == pytest.approx(ref, rel=0.1)
    assert mus.std(ddof=1) / rms == pytest.approx(1.0, abs=0.28)


def test_nu_error_matches_the_linearised_slope_error_of_its_points():
    """Independent route: for small noise ν is, to first order, the weighted least-squares
    slope of ln ℓ on ln O_v with weights (ℓ/err)², whose standard error is
    1/sqrt(Σ w (x - x̄_w)²).  The quoted error (SD of replicates refitted with those weights,
    times sqrt(n/(n-1))) must match it within the 60 replicates' Monte Carlo noise (~10 %)
    and the per-point errors' own (the points' half-widths, 200 replicates)."""
    ovs = [0.01, 0.02, 0.05, 0.1]
    hs = [6, 9, 15, 24, 39, 62, 100]
    data = _synthetic(ovs, 0.45, hs, 24, np.random.default_rng(1), noise=0.08)
    st = summarise_crossover(ovs, [hs] * 4, [hs] * 4, data, width_ratio=1.0, n_boot=60, seed=3)
    ell = np.array([p.saturation_length for p in st.points])
    err = np.array([p.saturation_length_err for p in st.points])
    x, w = np.log(ovs), (ell / err) ** 2
    se = 1.0 / math.sqrt(np.sum(w * (x - np.sum(w * x) / np.sum(w)) ** 2))
    assert st.nu_err == pytest.approx(se * math.sqrt(24 / 23), rel=0.25)
    assert abs(st.nu - 0.45) < 3 * st.nu_err


def _skewed_study(ovs, hs, n, rng, noise=0.8):
    """Synthetic samples shaped as the quick preset's: log10 D_y = P (1 - exp(-(H-2)/ℓ))
    plus left-skewed noise (a reflected Gumbel, skew -1.14, as the data's -0.9) of SD
    ``noise`` at the plateau, and 5 % of realisations with D_y = 0 (as measured);
    ℓ = 2.7 O_v^-0.45 (21 to 7 free rows), P = 2 (O_v/0.01)^-0.45."""
    data = []
    for ov in ovs:
        ell, P = 2.7 * ov ** -0.45, 2.0 * (ov / 0.01) ** -0.45
        pts = []
        for H in hs:
            g = -(rng.gumbel(size=n) - 0.5772156649) / (math.pi / math.sqrt(6))
            v = P * (1 - np.exp(-(H - 2) / ell)) + noise * (0.5 + 0.5 * min(H, 40) / 40) * g
            v[rng.random(n) < 0.05] = -np.inf
            pts.append(v)
        data.append(pts)
    return data


@pytest.mark.slow
def test_nu_and_plateau_errors_match_independent_synthetic_studies():
    """Known answer: 80 independent synthetic studies shaped as the quick preset's (skewed
    samples, zeros, 24 per point; :func:`_skewed_study`).  The observed SD of ν and of each
    plateau P over the studies must match the RMS error the studies quote: ν within the
    ratio's 68 % range at K = 80 (1 ± 0.08) times 2.5, the four plateaus pooled (320
    independent fits, 1 ± 0.04 for Gaussian estimates) within 0.15, since the skewed samples
    give the plateaus heavier tails: two batches of 40 studies read 1.20 and 0.95."""
    ovs = [0.01, 0.02, 0.05, 0.1]
    hs = [6, 9, 15, 24, 39, 62, 100]
    rng = np.random.default_rng(2026)
    nus, nu_errs, P, P_errs = [], [], [], []
    for _ in range(80):
        st = summarise_crossover(ovs, [hs] * 4, [hs] * 4, _skewed_study(ovs, hs, 24, rng),
                                 width_ratio=1.0, n_boot=100, seed=int(rng.integers(1 << 30)))
        nus.append(st.nu), nu_errs.append(st.nu_err)
        P.append([p.log10_Dy_plateau for p in st.points])
        P_errs.append([p.log10_Dy_plateau_err for p in st.points])
    nus, nu_errs, P, P_errs = map(np.array, (nus, nu_errs, P, P_errs))
    assert nus.std(ddof=1) / np.sqrt(np.mean(nu_errs ** 2)) == pytest.approx(1.0, abs=0.2)
    z = (P - P.mean(axis=0)) / np.sqrt(np.mean(P_errs ** 2, axis=0))
    pooled = math.sqrt(np.sum(z ** 2) / (z.size - P.shape[1]))
    print(f"nu ratio {nus.std(ddof=1) / np.sqrt(np.mean(nu_errs ** 2)):.3f}, plateaus pooled {pooled:.3f}")
    assert pooled == pytest.approx(1.0, abs=0.15)
