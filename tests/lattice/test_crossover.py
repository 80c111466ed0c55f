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
