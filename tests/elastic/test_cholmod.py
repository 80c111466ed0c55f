"""Tests of isostat.elastic._cholmod: CHOLMOD's C interface driven through ctypes."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from isostat.elastic import _cholmod
from isostat.elastic.direct import _hybrid_order, _joint_pattern, nested_dissection_order
from isostat.elastic.system import assemble
from isostat.lattice.network import generate_network

EPS = np.finfo(float).eps
pytestmark = pytest.mark.skipif(not _cholmod.available(),
                                reason="cvxopt's CHOLMOD (isostat[elastic]) not usable here")


def _system(width=40, height=40, ov=0.05, seed=3):
    fw = generate_network(width, height, ov=ov, seed=seed).framework()
    return fw, assemble(fw)


def _cvxopt_solve(K, order, b):
    """The same factorisation through cvxopt's own interface (an independent route to CHOLMOD:
    triplets of the upper triangle, 64-bit ``cholmod_l_*``), CHOLMOD's default parameters."""
    from cvxopt import cholmod, matrix, spmatrix

    U = sp.triu(K, format="csr")
    U.sort_indices()
    cols = np.repeat(np.arange(K.shape[0]), np.diff(U.indptr))
    A = spmatrix(matrix(U.data.copy()), matrix(U.indices.astype(np.int64)),
                 matrix(cols.astype(np.int64)), K.shape)
    saved = dict(cholmod.options)
    cholmod.options.clear()
    cholmod.options.update({"supernodal": 2, "postorder": True, "print": 0, "nmethods": 1})
    try:
        F = cholmod.symbolic(A, p=matrix(order.astype(np.int64)), uplo="L")
        cholmod.numeric(A, F)
        B = matrix(b.copy())
        cholmod.solve(F, B)
    finally:
        cholmod.options.clear()
        cholmod.options.update(saved)
    return np.asarray(B).ravel()


def test_factor_gives_cvxopts_bits_with_cholmods_default_parameters():
    fw, s = _system()
    order = nested_dissection_order(fw.positions[s.free_joints], s.K, fw.period_x)
    b = np.random.default_rng(1).standard_normal(s.n_dof)
    f = _cholmod.Factor(s.K.indptr, s.K.indices, s.K.data, order)
    try:
        x = f.solve(b)
    finally:
        f.free()
    assert np.array_equal(x, _cvxopt_solve(s.K, order, b))


def test_factor_solves_like_spsolve_and_reports_its_fill():
    fw, s = _system()
    order = _hybrid_order(fw.positions[s.free_joints], s.K, fw.period_x)
    b = np.random.default_rng(2).standard_normal(s.n_dof)
    f = _cholmod.Factor(s.K.indptr, s.K.indices, s.K.data, order, nrelax=(2, 8, 24),
                        zrelax=(0.5, 0.05, 0.02))
    try:
        x = f.solve(b)
        two = f.solve(np.column_stack([b, -b]))
        assert f.lnz > s.K.nnz / 2 and f.stored >= f.lnz and f.flops > f.lnz
    finally:
        f.free()
    ref = spla.spsolve(s.K.tocsc(), b)
    assert np.linalg.norm(s.K @ x - b) <= 1e3 * EPS * np.linalg.norm(b) * np.sqrt(len(b))
    assert np.abs(x - ref).max() <= 1e-8 * np.abs(ref).max()
    assert np.array_equal(two[:, 0], x) and np.array_equal(two[:, 1], -x)


def test_only_one_triangle_of_the_matrix_is_read():
    fw, s = _system(20, 20)
    K = s.K.copy()
    r, c = np.repeat(np.arange(K.shape[0]), np.diff(K.indptr)), K.indices
    garbled = K.data.copy()
    garbled[c > r] = 1e300          # CSR above the diagonal = CSC below it: must be ignored
    b = np.ones(K.shape[0])
    order = nested_dissection_order(fw.positions[s.free_joints], K, fw.period_x)
    xs = []
    for data in (K.data, garbled):
        f = _cholmod.Factor(K.indptr, K.indices, data, order)
        xs.append(f.solve(b))
        f.free()
    assert np.array_equal(xs[0], xs[1])


def _permuted_lower_scipy(K, q):
    """The lower triangle of ``K[q][:, q]`` as CSC, by SciPy (an independent route)."""
    L = sp.tril(K[q][:, q]).tocsc()
    L.sort_indices()
    return L.indptr.astype(np.int32), L.indices.astype(np.int32), L.data


def test_factorize_permuted_gives_the_bits_of_cholmods_own_permuted_copy():
    """A factor analysed from the pattern and given the values in its own order makes the
    same factor, to the bit, as CHOLMOD permuting the matrix itself; solves with the
    permutation (``SOLVE_A``) still apply it; a different matrix gives different bits."""
    fw, s = _system(30, 30)
    K = s.K
    order = _hybrid_order(fw.positions[s.free_joints], K, fw.period_x)
    b = np.random.default_rng(4).standard_normal(s.n_dof)
    relax = dict(nrelax=(2, 8, 24), zrelax=(0.5, 0.05, 0.02))
    ref = _cholmod.Factor(K.indptr, K.indices, K.data, order, **relax)
    new = _cholmod.Factor(K.indptr, K.indices, None, order, **relax)
    other = _cholmod.Factor(K.indptr, K.indices, None, order, **relax)
    try:
        assert new.cpu_numeric == 0.0 and new.stored == ref.stored
        q = new.perm()
        assert np.array_equal(q, ref.perm())
        new.factorize_permuted(*_permuted_lower_scipy(K, q))
        assert np.array_equal(new.perm(), q)
        x, x_ref = new.solve(b), ref.solve(b)
        assert np.array_equal(x, x_ref)
        assert np.array_equal(new.trailing_block(20), ref.trailing_block(20))
        assert np.linalg.norm(K @ x - b) <= 1e3 * EPS * np.linalg.norm(b) * np.sqrt(len(b))
        ip, ix, dx = _permuted_lower_scipy(K, q)
        other.factorize_permuted(ip, ix, dx * (1 + 2 * EPS))
        assert not np.array_equal(other.solve(b), x_ref)
    finally:
        for f in (ref, new, other):
            f.free()


def test_factorize_permuted_refuses_a_wrong_shape_and_a_non_definite_matrix():
    K = sp.csr_matrix(np.array([[2.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, -1.0]]))
    f = _cholmod.Factor(K.indptr, K.indices, None)
    with pytest.raises(ValueError, match="CSC"):
        f.factorize_permuted(np.array([0, 1]), np.array([0]), np.array([1.0]))
    with pytest.raises(_cholmod.NotPositiveDefinite, match="not positive definite"):
        f.factorize_permuted(*_permuted_lower_scipy(K, f.perm()))
    with pytest.raises(_cholmod.CholmodError, match="freed"):
        f.solve(np.ones(3))


def test_large_factors_get_less_amalgamation_and_store_less():
    """By size only (:func:`isostat.elastic.direct._amalgamation`); the large setting pads
    less: fewer stored entries for the same nnz(L)."""
    from isostat.elastic import direct

    small, large = direct._amalgamation(direct._LARGE_FACTOR_DOF - 1), \
        direct._amalgamation(direct._LARGE_FACTOR_DOF)
    assert small == {"nrelax": direct._NRELAX, "zrelax": direct._ZRELAX}
    assert large == {"nrelax": direct._NRELAX_LARGE, "zrelax": direct._ZRELAX_LARGE}
    fw, s = _system(60, 60)
    order = _hybrid_order(fw.positions[s.free_joints], s.K, fw.period_x)
    f = [_cholmod.Factor(s.K.indptr, s.K.indices, None, order, **a) for a in (small, large)]
    try:
        assert f[0].lnz == f[1].lnz and f[1].stored < f[0].stored
    finally:
        for g in f:
            g.free()


def test_not_positive_definite_raises():
    K = sp.csr_matrix(np.array([[2.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, -1.0]]))
    with pytest.raises(_cholmod.NotPositiveDefinite, match="not positive definite"):
        _cholmod.Factor(K.indptr, K.indices, K.data)


def test_camd_orders_within_its_constraint_sets():
    rng = np.random.default_rng(4)
    n = 300
    A = sp.random(n, n, density=0.02, random_state=5, format="csr")
    P = ((A + A.T) != 0).astype(float).tocsr()
    P.sort_indices()
    cmember = rng.integers(0, 7, size=n)
    order = _cholmod.camd(P.indptr, P.indices, cmember)
    assert np.array_equal(np.sort(order), np.arange(n))
    assert np.all(np.diff(cmember[order]) >= 0)


def test_hybrid_order_keeps_joint_pairs_and_beats_the_plain_dissection():
    fw, s = _system(60, 60, ov=0.02, seed=1)
    pos = fw.positions[s.free_joints]
    order = _hybrid_order(pos, s.K, fw.period_x)
    assert np.array_equal(np.sort(order), np.arange(s.n_dof))
    assert np.array_equal(order[1::2], order[0::2] + 1) and np.all(order[0::2] % 2 == 0)
    plain = nested_dissection_order(pos, s.K, fw.period_x)
    lnz = []
    for o in (order, plain):
        f = _cholmod.Factor(s.K.indptr, s.K.indices, s.K.data, o)
        lnz.append(f.lnz)
        f.free()
    assert lnz[0] < lnz[1]


def test_joint_pattern_is_the_block_pattern():
    _, s = _system(12, 12)
    jp, ji = _joint_pattern(s.K.indptr, s.K.indices, 2)
    B = s.K.tocoo()
    want = sp.csr_matrix((np.ones(B.nnz), (B.row // 2, B.col // 2)),
                         shape=(s.n_dof // 2,) * 2)
    want.sum_duplicates()
    want.sort_indices()
    assert np.array_equal(jp, want.indptr) and np.array_equal(ji, want.indices)
