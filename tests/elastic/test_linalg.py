"""Tests of isostat.elastic.linalg: one compatibility matrix, one Maxwell count, numerical and exact rank."""

from __future__ import annotations

import numpy as np
import pytest

from isostat import packing
from isostat.elastic import linalg
from isostat.elastic.framework import Framework
from isostat.elastic.linalg import compatibility_matrix, maxwell_count, rigid_body_modes
from isostat.elastic.system import stiffness_matrix
from isostat.lattice import pantograph
from isostat.lattice.network import generate_network
from isostat.rigidity import analysis as rigidity

EPS = np.finfo(float).eps
#: Finite-difference step of the length-change check, and its O(h) tolerance.
FD_STEP = 1e-7


def random_framework(n: int, m: int, seed: int, *, fixed: int = 0, period: float | None = None):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, 4, size=(n, 2))
    pairs = set()
    while len(pairs) < m:
        a, b = rng.choice(n, 2, replace=False)
        pairs.add((int(min(a, b)), int(max(a, b))))
    fx = np.zeros(n, bool)
    fx[:fixed] = True
    return Framework(pos, np.array(sorted(pairs)), fixed=fx, period_x=period)


def lengths(fw: Framework, pos: np.ndarray) -> np.ndarray:
    v = pos[fw.bonds[:, 1]] - pos[fw.bonds[:, 0]]
    if fw.period_x is not None:
        v[:, 0] -= fw.period_x * np.round(v[:, 0] / fw.period_x)
    return np.hypot(v[:, 0], v[:, 1])


# ------------------------------------------------------------------ compatibility matrix

@pytest.mark.parametrize("period", [None, 3.0])
def test_compatibility_matrix_is_the_derivative_of_the_bar_lengths(period):
    fw = random_framework(12, 25, 1, fixed=3, period=period)
    A_all = linalg.compatibility_matrix(fw, "all").toarray()
    u = np.random.default_rng(2).standard_normal((fw.n_joints, 2))
    fd = (lengths(fw, fw.positions + FD_STEP * u) - lengths(fw, fw.positions)) / FD_STEP
    np.testing.assert_allclose(A_all @ u.ravel(), fd, atol=1e3 * FD_STEP)
    # the free form is the all form without the fixed joints' columns
    A_free = linalg.compatibility_matrix(fw, "free").toarray()
    np.testing.assert_array_equal(A_free, A_all[:, np.repeat(~fw.fixed, 2)])


def test_former_duplicates_are_the_one_builder():
    fw = generate_network(6, 7, ov=0.3, seed=1).framework()
    assert compatibility_matrix is linalg.compatibility_matrix
    assert rigid_body_modes is linalg.rigid_body_modes
    np.testing.assert_array_equal(rigidity.rigidity_matrix(fw).toarray(),
                                  linalg.compatibility_matrix(fw, "all").toarray())
    for module, gone in ((packing, "_equilibrium_matrix"), (pantograph, "_compatibility_dense"),
                         (packing, "_susceptibility_scipy"),
                         (packing, "_susceptibility_elasticity")):
        assert not hasattr(module, gone), gone
    # K = A^T diag(k) A from the one compatibility matrix equals the assembly kernel's
    A = linalg.compatibility_matrix(fw)
    K = (A.T @ (fw.stiffness[:, None] * A.toarray()))
    np.testing.assert_allclose(stiffness_matrix(fw).toarray(), K, atol=1e3 * EPS)


# ------------------------------------------------------------------ Maxwell counting

def test_maxwell_count_conventions_table():
    assert linalg.degrees_of_freedom(10) == 17                      # free body 2n - 3
    assert linalg.degrees_of_freedom(10, periodic=True) == 18       # fixed period: 2n - 2
    assert linalg.degrees_of_freedom(10, 4) == 12                   # pinned: 2 n_free
    assert linalg.degrees_of_freedom(10, 4, slides_x=True) == 11    # floor: 2 n_free - 1
    assert linalg.degrees_of_freedom(1) == 0


def test_one_maxwell_count_for_elasticity_rigidity_and_packings(request):
    assert maxwell_count is linalg.maxwell_count
    # one home: rigidity uses linalg's count and does not offer it as its own
    assert not {"maxwell_count", "MaxwellCount", "Verdict"} & set(rigidity.__all__)
    # the periodic framework: one answer now, and it names its convention
    pos = np.array([[0.0, 0.0], [1.0, 0.1], [2.0, -0.1], [0.5, 0.9], [1.5, 1.0], [2.5, 0.8]])
    bonds = np.array([[0, 1], [1, 2], [2, 0], [3, 4], [4, 5], [5, 3], [0, 3], [1, 4], [2, 5],
                      [1, 3]])
    fw = Framework(pos, bonds, period_x=3.0)
    c = linalg.maxwell_count(fw)
    assert c.periodic and c.degrees_of_freedom == 10 and c.excess == 0
    assert linalg.maxwell_count(fw, periodic=False).degrees_of_freedom == 9
    # rigidity's pebble game answers the finite-graph count, and says so
    assert rigidity.analyze_rigidity(fw).maxwell.periodic is False


def test_packing_count_is_the_floor_convention():
    p = packing.generate_packing(30, stiffness=1e7, seed=3)
    cf = packing.contact_framework(p)
    c = linalg.maxwell_count(cf.framework)
    assert c.zero_modes == 1 and c.degrees_of_freedom == 2 * cf.n_grains - 1
    assert c.degrees_of_freedom == packing.count_contacts(p).maxwell_count


def test_slides_x_is_checked():
    pos = np.array([[0.0, 0.0], [0.3, 1.0]])
    with pytest.raises(ValueError, match="vertical"):
        Framework(pos, np.array([[1, 0]]), fixed=np.array([True, False]), slides_x=True)
    with pytest.raises(ValueError, match="fixed joints"):
        Framework(pos, np.array([[1, 0]]), slides_x=True)


# ------------------------------------------------------------------ rank

def test_one_numerical_rank_threshold():
    assert "RANK_RTOL" not in rigidity.__all__                # one home: linalg
    s = np.array([1.0, 0.5, 1e-15])
    assert linalg.numerical_rank_tolerance(s, (3, 7)) == pytest.approx(7 * linalg.RANK_RTOL)
    assert linalg.numerical_rank(np.diag(s)) == 2


@pytest.mark.parametrize("seed", range(6))
def test_exact_rank_equals_numerical_rank_at_generic_positions(seed):
    fw = random_framework(10, 8 + 3 * seed, seed, fixed=2 * (seed % 2))
    for joints in ("free", "all"):
        num = linalg.numerical_rank(linalg.compatibility_matrix(fw, joints))
        assert linalg.exact_rank(fw, joints=joints) == num
        # a random generic realisation of the same graph has the same (generic) rank
        assert linalg.exact_rank(fw, joints=joints, positions="generic", seed=seed) == num


@pytest.mark.parametrize("ov,seed", [(0.0, 1), (0.2, 2), (0.6, 3)])
def test_pebble_game_equals_the_exact_generic_rank(ov, seed):
    fw = generate_network(8, 10, ov=ov, seed=seed).framework()
    res = rigidity.analyze_rigidity(fw)
    assert res.n_independent == linalg.exact_rank(fw, positions="generic", seed=seed)


def test_exact_rank_sees_what_floating_point_cannot():
    """A triangle of height h: rank 3 for every h != 0, 2 when collinear -- at h = 1e-200 the
    SVD calls it collinear, the exact rank does not."""
    def tri(h):
        return Framework(np.array([[0.0, 0.0], [1.0, h], [2.0, 0.0]]),
                         np.array([[0, 1], [1, 2], [0, 2]]))

    assert linalg.exact_rank(tri(0.0), joints="all") == 2
    assert linalg.exact_rank(tri(1e-200), joints="all") == 3
    assert linalg.numerical_rank(linalg.compatibility_matrix(tri(1e-200), "all")) == 2
    # the lattice is non-generic (collinear D bonds): actual rank <= generic rank
    fw = generate_network(6, 8, ov=1.0, seed=0).framework()
    actual, generic = linalg.exact_rank(fw), linalg.exact_rank(fw, positions="generic")
    assert actual == linalg.numerical_rank(linalg.compatibility_matrix(fw)) <= generic


def test_exact_rank_keeps_the_floor_vertical_in_generic_positions():
    p = packing.generate_packing(30, stiffness=1e7, seed=3)
    fw = packing.contact_framework(p).framework
    # vertical floor bars leave the sideways translation free at any generic position
    assert linalg.exact_rank(fw, positions="generic") == linalg.exact_rank(fw)
    assert linalg.exact_rank(fw) <= 2 * packing.contact_framework(p).n_grains - 1


def test_declared_zero_modes_are_zero_modes():
    for fw in (random_framework(8, 13, 4), random_framework(8, 13, 4, period=3.0),
               packing.contact_framework(packing.generate_packing(20, stiffness=1e6,
                                                                  seed=1)).framework):
        Z = linalg.declared_zero_modes(fw)
        A = linalg.compatibility_matrix(fw, "all")
        for z in Z:
            assert np.abs(A @ z.ravel()).max() < 1e3 * EPS
        np.testing.assert_allclose(Z.reshape(len(Z), -1) @ Z.reshape(len(Z), -1).T,
                                   np.eye(len(Z)), atol=1e3 * EPS)
    assert linalg.declared_zero_modes(generate_network(5, 5, seed=0).framework()) is None


@pytest.mark.parametrize("seed", range(4))
def test_compiled_rank_mod_p_equals_the_numpy_reference(seed):
    rng = np.random.default_rng(seed)
    p = linalg.EXACT_RANK_PRIMES[seed % 3]
    # a product of thin random factors: rank known (r), entries large, with zero columns,
    # and a sparse banded block (the pattern exact_rank eliminates)
    r = int(rng.integers(1, 30))
    a = rng.integers(-1000, 1000, (60, r)) @ rng.integers(-1000, 1000, (r, 45))
    a[:, rng.integers(0, 45, 5)] = 0
    band = np.zeros((50, 50), dtype=np.int64)
    for i in range(50):
        for j in range(max(0, i - 3), min(50, i + 4)):
            if rng.random() < 0.5:
                band[i, j] = int(rng.integers(-(2**40), 2**40))
    for m in (a, band, np.zeros((3, 4), dtype=np.int64)):
        assert linalg._rank_mod_p(m, p) == linalg._rank_mod_p_numpy(m, p)
    assert linalg._rank_mod_p(a, p) == np.linalg.matrix_rank(a.astype(float)) == r
