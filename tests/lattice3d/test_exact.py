"""The exact bottom-up engine of 3D piles (model §9): routes bit for bit, invariants, scales."""

import math

import numpy as np
import pytest

import isostat.lattice3d.exact as ex
from isostat.lattice3d.exact import displacements, stream_plan, stream_realisation
from isostat.lattice3d.geometry import N_BOUNDARY_LAYERS, SUPPORTS
from isostat.lattice3d.network import generate_pile
from isostat.lattice3d.observables import histogram_field
from tests.tolerances import EPS


@pytest.mark.parametrize("seed", range(3))
def test_kernel_equals_numpy_reference_bit_for_bit(seed):
    pile = generate_pile(6, 14, seed=seed)
    a = displacements(pile)
    b = displacements(pile, method="numpy")
    for name in ("X", "Y", "Z", "exponent"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


@pytest.mark.parametrize("seed", range(3))
def test_kernel_equals_rational_arithmetic(seed):
    pile = generate_pile(4, 8, seed=seed + 10)
    a = displacements(pile, i0=1, j0=2)
    c = displacements(pile, i0=1, j0=2, method="rational")
    for name in ("X", "Y", "Z"):
        assert np.array_equal(getattr(a, name), getattr(c, name)), name


def test_rescaled_layers_hold_the_same_numbers():
    # rescaling by powers of two is exact: the true field is unchanged, bit for bit
    for seed in range(40):
        pile = generate_pile(6, 40, seed=seed)
        plain = displacements(pile)
        if np.abs(plain.Z).max() > 2.0 ** 4:
            break
    assert np.abs(plain.Z).max() > 2.0 ** 4
    scaled = displacements(pile, rescale_log2=2)
    assert scaled.exponent.max() > 0
    assert np.array_equal(plain.dz, scaled.dz) and np.array_equal(plain.dx, scaled.dx)
    ref = displacements(pile, method="numpy", rescale_log2=2)
    for name in ("X", "Y", "Z", "exponent"):
        assert np.array_equal(getattr(scaled, name), getattr(ref, name)), name


def _moving_pile(W, H, start=0):
    """A seed whose perturbed site carries load (many piles do not move at all)."""
    for seed in range(start, start + 50):
        pile = generate_pile(W, H, seed=seed)
        field = displacements(pile)
        if field.susceptibility_z > 0:
            return seed, pile, field
    raise AssertionError("no moving pile in 50 seeds")


def test_every_support_keeps_its_length():
    _, pile, field = _moving_pile(7, 16)
    b = pile.bonds()
    u = np.stack([field.dx, field.dy, field.dz], axis=-1).reshape(-1, 3)
    dl = np.einsum("ij,ij->i", b.unit, u[b.lower] - u[b.upper])
    # the perturbed boundary site moves, every bond keeps its length to rounding
    assert np.abs(dl).max() <= 64 * EPS * np.abs(u).max()


def test_sum_of_dz_equals_the_load_on_the_perturbed_site():
    """Virtual work: with every bond length kept, the weights' work -w Σ δz equals the
    work of the load the pile puts on the shifted boundary site: Σ δz = R_z / w, an
    identity between the generation pass (forces) and the propagation (displacements)."""
    for start in (0, 60):
        _, pile, field = _moving_pile(6, 18, start)
        W = pile.width
        i0 = j0 = W // 2
        b = pile.bonds()
        site0 = (1 * W + j0) * W + i0
        load = float(np.sum(b.force[b.lower == site0] * -b.unit[b.lower == site0, 2]))
        total = float(np.sum(field.dz[N_BOUNDARY_LAYERS:]))
        assert load > 0
        assert total == pytest.approx(load / pile.weight,
                                      rel=64 * EPS * np.abs(field.dz).sum() / load)


def test_sites_outside_the_cone_do_not_move():
    _, pile, field = _moving_pile(9, 10)
    cone = pile.lattice.cone_mask(4, 4)
    assert (field.dz[~cone] == 0).all() and (field.dx[~cone] == 0).all()
    assert (field.dz[cone] != 0).any()


def test_stream_equals_full_field_and_numpy_reference():
    seed, pile, field = _moving_pile(8, 20)
    heights = (3, 10, 18)
    s = stream_realisation(8, 20, seed=seed, hist_heights=heights, bins_per_decade=3)
    assert s.log10_Dz == pytest.approx(math.log10(field.susceptibility_z), abs=1e-12)
    D = np.sum(field.dx[2:] ** 2 + field.dy[2:] ** 2 + field.dz[2:] ** 2)
    assert s.log10_D == pytest.approx(math.log10(D), abs=1e-12)
    cone = pile.lattice.cone_mask(4, 4)
    assert np.array_equal(s.layer_cone, cone.sum(axis=(1, 2)) * (np.arange(20) >= 2))
    assert np.array_equal(s.layer_zero[2:], ((field.dz == 0) & cone).sum(axis=(1, 2))[2:])
    zero, pos, neg = histogram_field(field.dz, 4, 4, heights, s.histograms.edges)
    assert np.array_equal(s.histograms.zero, zero)
    assert np.array_equal(s.histograms.positive, pos)
    assert np.array_equal(s.histograms.negative, neg)
    assert s.boundary_reaction == s.total_weight == 64 * 18
    counts = np.bincount(pile.config[2:].ravel(), minlength=8)
    assert np.array_equal(s.config_counts, counts)
    sup = SUPPORTS[pile.config[2:]]
    assert s.zero_force_bonds == int(((pile.forces[2:] == 0) & sup).sum())
    r = stream_realisation(8, 20, seed=seed, hist_heights=heights, bins_per_decade=3,
                           method="numpy")
    for name in ("log10_Dz", "log10_D", "layer_log10_sum_dz2", "layer_log10_max_dz",
                 "layer_zero", "layer_positive", "config_counts", "zero_force_bonds",
                 "boundary_reaction", "log2_scale"):
        assert np.array_equal(getattr(s, name), getattr(r, name)), name
    assert np.array_equal(s.histograms.positive, r.histograms.positive)


def test_stream_kernel_with_rescaling_equals_reference_bit_for_bit():
    s = stream_realisation(6, 60, seed=3, rescale_log2=3, hist_heights=(50,))
    r = stream_realisation(6, 60, seed=3, rescale_log2=3, hist_heights=(50,), method="numpy")
    assert s.log2_scale > 0
    for name in ("log10_Dz", "layer_log10_sum_dz2", "layer_log10_max_dz", "layer_zero"):
        assert np.array_equal(getattr(s, name), getattr(r, name)), name
    plain = stream_realisation(6, 60, seed=3, hist_heights=(50,))
    assert s.log10_Dz == pytest.approx(plain.log10_Dz, abs=1e-12)
    assert np.array_equal(s.histograms.positive, plain.histograms.positive)


def test_heights_beyond_float64_range_stay_finite():
    # D_z grows exponentially with H: at W = 6, H = 12000 it passes 10**308
    for seed in range(20):
        s = stream_realisation(6, 12000, seed=seed)
        if s.log10_Dz > 320:
            break
    assert math.isfinite(s.log10_Dz) and s.log10_Dz > 320 and s.log2_scale > 400
    assert np.isfinite(s.layer_log10_sum_dz2[-1])


def test_stream_plan_states_half_a_byte_per_site():
    plan = stream_plan(1000, 1000)
    assert plan.packed_bytes == 1000 * 500_000
    assert 0.5 < plan.bytes_per_site < 0.7
    with pytest.raises(ValueError, match="memory"):
        stream_realisation(30_000, 30_000)


def test_non_isostatic_piles_are_refused_with_a_reason():
    pile = generate_pile(4, 6, ov=0.5, seed=0)
    with pytest.raises(ValueError, match="isostatic"):
        displacements(pile)


@pytest.mark.parametrize("kwargs, match", [({"i0": 9}, "i0"), ({"j0": -1}, "j0"),
                                           ({"hist_heights": (0,)}, "hist_heights"),
                                           ({"bins_per_decade": 0}, "bins_per_decade"),
                                           ({"method": "gpu"}, "method")])
def test_stream_bad_input_names_the_parameter(kwargs, match):
    with pytest.raises(ValueError, match=match):
        stream_realisation(4, 8, **kwargs)


def test_cutting_the_layers_into_kernel_calls_changes_nothing(monkeypatch):
    kwargs = dict(seed=4, rescale_log2=3, hist_heights=(5, 30))
    whole = stream_realisation(6, 40, **kwargs)
    monkeypatch.setattr(ex, "_CHUNK_SITES", 3 * 36)          # three layers per kernel call
    cut = stream_realisation(6, 40, **kwargs)
    for name in ("log10_Dz", "layer_log10_sum_dz2", "layer_zero", "config_counts",
                 "zero_force_bonds", "boundary_reaction", "log2_scale"):
        assert np.array_equal(getattr(whole, name), getattr(cut, name)), name
    assert np.array_equal(whole.histograms.positive, cut.histograms.positive)
