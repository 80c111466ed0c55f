"""Generation of 3D isostatic piles (model §9): invariants, statistics, routes, frameworks."""

import numpy as np
import pytest

from isostat.lattice import _reference as ref2d
from isostat.lattice.geometry import BOND_UNIT_VECTORS as UNIT_2D
from isostat.lattice3d import _reference
from isostat.lattice3d.geometry import (BOND_UNIT_VECTORS, N_BOUNDARY_LAYERS, SPACING, SUPPORTS,
                                        Lattice3D)
from isostat.lattice3d.network import (framework_arrays, generate_pile, incoming_forces,
                                       to_framework)
from tests.tolerances import EPS

#: Force balance sums ~10 terms of magnitude up to the weight above a site: 1e-12 relative.
BALANCE = 1e-12


@pytest.mark.parametrize("seed, ov", [(0, 0.0), (1, 0.0), (2, 0.3), (3, 1.0)])
def test_forces_are_compressive_and_balance_every_free_site(seed, ov):
    pile = generate_pile(5, 14, ov=ov, seed=seed)
    assert (pile.forces >= 0).all()
    scale = pile.weight * pile.height
    assert np.abs(pile.force_residual()).max() <= BALANCE * scale


@pytest.mark.parametrize("width, height, weight", [(4, 9, 1.0), (6, 11, 0.37)])
def test_reactions_on_layers_0_1_add_up_to_the_total_weight(width, height, weight):
    pile = generate_pile(width, height, weight=weight, seed=5, ov=0.2)
    total = weight * width ** 2 * (height - 2)
    assert pile.total_weight() == pytest.approx(total, rel=EPS)
    assert pile.boundary_reaction() == pytest.approx(total, rel=BALANCE)


def test_unit_weights_give_exact_reaction():
    # forces are dyadic rationals: the reaction is the total weight exactly
    pile = generate_pile(6, 10, seed=2)
    assert pile.boundary_reaction() == 6 * 6 * 8


def test_vertical_triples_hold_their_wedge_and_oblique_triples_their_cone():
    pile = generate_pile(8, 16, seed=7)
    F = incoming_forces(pile, scaled=True)[N_BOUNDARY_LAYERS:]     # exact (dyadic)
    c = pile.config[N_BOUNDARY_LAYERS:]
    fx, fy, fz = F[..., 0], F[..., 1], F[..., 2]
    # model §9: the wedge around +x is F_x >= |F_y|, and so on
    assert (fx[c == 4] >= np.abs(fy[c == 4])).all()
    assert (-fx[c == 5] >= np.abs(fy[c == 5])).all()
    assert (fy[c == 6] >= np.abs(fx[c == 6])).all()
    assert (-fy[c == 7] >= np.abs(fx[c == 7])).all()
    # F strictly inside the square cone of the four Q directions (|g_x|, |g_y| < -f_z)
    assert (np.maximum(np.abs(fx), np.abs(fy)) < -fz).all()
    # unused bonds carry nothing, supports are three
    assert (pile.forces[N_BOUNDARY_LAYERS:][~SUPPORTS[c]] == 0).all()


def test_oblique_share_is_p_sym_within_errors():
    for p_sym in (0.5, 0.2):
        pile = generate_pile(24, 40, p_sym=p_sym, seed=11)
        n = pile.lattice.n_free_sites
        sigma = np.sqrt(p_sym * (1 - p_sym) / n)
        assert abs(pile.oblique_fraction - p_sym) < 4 * sigma
    counts = pile.configuration_counts()
    # the four oblique and the four vertical configurations are equally likely by symmetry
    obl = np.array([counts[f"O{q}"] for q in range(4)])
    vert = np.array([counts[k] for k in ("V+x", "V-x", "V+y", "V-y")])
    for group in (obl, vert):
        expected = group.sum() / 4
        assert np.all(np.abs(group - expected) < 5 * np.sqrt(expected))


def test_overconstraints_add_one_unused_zero_force_bond():
    pile = generate_pile(10, 20, ov=0.25, seed=3)
    free_extra = pile.extra[N_BOUNDARY_LAYERS:]
    over = free_extra >= 0
    n = over.size
    assert abs(over.mean() - 0.25) < 4 * np.sqrt(0.25 * 0.75 / n)
    c = pile.config[N_BOUNDARY_LAYERS:][over]
    kinds = free_extra[over].astype(int)
    assert not SUPPORTS[c, kinds].any()          # always one of the two unused bonds
    # both unused bonds are chosen
    assert len(np.unique(kinds)) == 5
    b = pile.bonds()
    assert (b.force[b.redundant] == 0).all()
    assert b.redundant.sum() == pile.n_overconstrained
    iso = generate_pile(10, 20, ov=0.0, seed=3)
    # overconstraints change no configuration and no force (zero length mismatch)
    assert np.array_equal(iso.config, pile.config) and np.array_equal(iso.forces, pile.forces)


def test_same_seed_same_pile_other_seed_other_pile():
    a = generate_pile(5, 9, seed=4, ov=0.1)
    b = generate_pile(5, 9, seed=4, ov=0.1)
    c = generate_pile(5, 9, seed=5, ov=0.1)
    assert np.array_equal(a.config, b.config) and np.array_equal(a.forces, b.forces)
    assert np.array_equal(a.extra, b.extra)
    assert not np.array_equal(a.config, c.config)


@pytest.mark.parametrize("seed", range(3))
def test_kernel_equals_numpy_reference_bit_for_bit(seed):
    a = generate_pile(7, 12, seed=seed, ov=0.3)
    b = generate_pile(7, 12, seed=seed, ov=0.3, method="numpy")
    for name in ("config", "extra", "forces"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


@pytest.mark.parametrize("seed", range(2))
def test_kernel_equals_rational_arithmetic(seed):
    a = generate_pile(4, 7, seed=seed)
    b = generate_pile(4, 7, seed=seed, method="rational")
    assert np.array_equal(a.config, b.config)
    assert np.array_equal(a.forces, b.forces)        # dyadic: exact in float64


def test_ties_at_the_top_are_resolved_among_valid_choices():
    # the top layer feels the weight alone (F_x = F_y = 0): every wedge is valid, and
    # an oblique triple leaves the bond opposite the missing one without force
    pile = generate_pile(20, 4, seed=9)
    top = pile.config[-1]
    assert set(np.unique(top[top >= 4])) == {4, 5, 6, 7}
    f = pile.forces[-1]
    obl = top < 4
    assert (f[obl][np.arange(obl.sum()), 1 + (top[obl] ^ 3)] == 0).all()
    assert (f[~obl][:, 0] == pile.weight).all()


def test_rule_reduces_to_the_2d_rule_on_the_diagonal_plane():
    """2D ⊂ 3D: the plane x = y of the lattice holds a triangular lattice (D, Q(-,-) as LL,
    Q(+,+) as LR, horizontal component a/sqrt(2) = sqrt(3)/2).  For a force F in that plane
    the 3D rule's in-plane outcomes -- the oblique triple of plane x = y (either side:
    a tie) and the vertical wedges -- give the 2D rule's forces (S; R if F_x > 0, L if
    F_x < 0) with zero force on the out-of-plane bond.  (The rule's *probabilities* do not
    reduce: the oblique triple of plane x = -y leaves the plane.)"""
    assert np.allclose(BOND_UNIT_VECTORS[4, :2].sum() / np.sqrt(2), UNIT_2D[2, 0])
    rng = np.random.default_rng(0)
    n = 400
    fz = -rng.uniform(1, 10, n)
    g = rng.uniform(-1, 1, n) * -fz * 0.999
    g[:5] = 0.0
    # the 2D G = F_h / sqrt(3), with F_h = sqrt(2) F_x = sqrt(2) a g_x = sqrt(3) g_x: G = g
    for h_bits, codes_3d in (("S", (1, 2)), ("V", (4, 5, 6, 7))):
        for code in codes_3d:
            c = np.full(n, code)
            f3 = _reference.support_forces(c, g, g, fz)
            # which outcomes the rule may give with this F: wedge code must hold F
            if h_bits == "V":
                valid = {4: g >= 0, 5: g <= 0, 6: g >= 0, 7: g <= 0}[code]
                c2d = np.where(np.isin(code, (4, 6)), 2, 1)       # R or L
            else:
                valid = np.ones(n, dtype=bool)
                c2d = 0                                           # S
            f2 = ref2d._support_forces(np.full(n, c2d), g, fz)
            in_plane = f3[:, [0, 1, 4]]                           # D, LL, LR
            out_plane = f3[:, [2, 3]]
            assert np.array_equal(in_plane[valid], f2[valid])
            assert (out_plane[valid] == 0).all()
    # the choice function: with F in the plane, vertical codes are +x/+y iff 2D picks R
    for gval, expect in ((0.5, {4, 6}), (-0.5, {5, 7})):
        h = np.arange(64, dtype=np.uint64) * np.uint64(0x9E3779B97F4A7C15)
        c = _reference.choose(np.full(64, gval), np.full(64, gval), h, 0.0)
        assert set(np.unique(c)) == expect


def test_framework_arrays_are_unit_bonds_with_three_noncoplanar_supports():
    pile = generate_pile(5, 9, seed=1)
    arr = framework_arrays(pile)
    n = pile.lattice.n_sites
    assert arr.positions.shape == (n, 3) and arr.bonds.shape[1] == 2
    assert arr.period_x == arr.period_y == pytest.approx(5 * SPACING)
    v = arr.positions[arr.bonds[:, 1]] - arr.positions[arr.bonds[:, 0]]
    v[:, :2] -= arr.period_x * np.round(v[:, :2] / arr.period_x)
    assert np.allclose(np.linalg.norm(v, axis=1), 1.0, atol=8 * EPS)
    b = pile.bonds()
    assert np.allclose(v, b.unit, atol=8 * EPS)
    assert arr.fixed.sum() == 2 * 25 and arr.fixed[: 2 * 25].all()
    per_site = np.bincount(arr.bonds[:, 0], minlength=n)
    assert (per_site[~arr.fixed] == 3).all() and (per_site[arr.fixed] == 0).all()
    # three non-coplanar supports: |det| of their unit vectors is bounded away from 0
    dets = np.abs(np.linalg.det(v.reshape(-1, 3, 3)))
    assert dets.min() > 0.1
    assert not arr.fixed[arr.bonds[:, 0]].any()


def test_to_framework_builds_a_3d_framework_when_elastic_supports_it():
    pile = generate_pile(3, 5, seed=0)
    try:
        fw = to_framework(pile)
    except ValueError as err:
        if "shape (n, 2)" in str(err):
            pytest.skip("isostat.elastic.Framework is two-dimensional here (h-elastic3d)")
        raise
    assert fw.positions.shape == (pile.lattice.n_sites, 3)
    assert fw.n_bonds == pile.bonds().n_bonds


@pytest.mark.parametrize("kwargs, match", [
    ({"width": 1, "height": 5}, "width"), ({"width": 4, "height": 2}, "height"),
    ({"width": 4, "height": 5, "ov": 1.5}, "ov"), ({"width": 4, "height": 5, "p_sym": -1}, "p_sym"),
    ({"width": 4, "height": 5, "weight": 0.0}, "weight"),
    ({"width": 4, "height": 5, "method": "fast"}, "method"),
    ({"width": 4, "height": 5, "ov": 0.1, "method": "rational"}, "ov"),
])
def test_bad_input_names_the_parameter(kwargs, match):
    with pytest.raises(ValueError, match=match):
        generate_pile(**kwargs)


def test_memory_is_checked_before_any_work():
    with pytest.raises(ValueError, match="memory"):
        generate_pile(100_000, 100_000)


def test_lattice_cone_is_the_square_pyramid_of_the_q_directions():
    lat = Lattice3D(9, 8)
    cone = lat.cone_mask(4, 4)
    for r in range(2, 8):
        assert cone[r].sum() == min(r, 9) ** 2       # (h + 1)^2 sites at height h = r - 1
    assert not cone[0].any() and cone[1].sum() == 1 and cone[1, 4, 4]
