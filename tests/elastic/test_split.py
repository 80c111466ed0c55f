"""Tests of isostat.elastic._split: two halves and their interface, factorised in two threads."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from isostat.elastic import _cholmod, _split, direct, solvers, system as system_mod
from isostat.elastic._split import SplitFactor, _top_split_kernel, top_split
from isostat.elastic.direct import _factorize, fill_reducing_order
from isostat.elastic.system import FORWARD_ERROR_TOL, assemble, load_vector, solve_elastic
from isostat.lattice.network import generate_network
from isostat.lattice.perturbation import default_perturbation
from isostat.lattice.solve import lattice_response, perturbation_arrays

pytestmark = pytest.mark.skipif(not (solvers._importable("cvxopt")[0] and _cholmod.available()),
                                reason="cvxopt's CHOLMOD (isostat[elastic]) not usable")
EPS = np.finfo(float).eps


def _case(width=50, height=50, ov=0.02, seed=1):
    net = generate_network(width, height, ov=ov, seed=seed)
    fw = net.framework()
    system = assemble(fw)
    ub, _ = perturbation_arrays(net, default_perturbation(width))
    b = load_vector(fw, ub, None, system=system)
    return net, fw, system, ub, b


def _split_factor(fw, system):
    return SplitFactor(system.K, fw.positions[system.free_joints], fw.period_x)


def test_top_split_separates_the_halves_and_takes_the_smaller_cut():
    _, fw, system, _, _ = _case(60, 30)
    K = system.K
    side = top_split(fw.positions[system.free_joints], K, fw.period_x)
    assert set(np.unique(side)) == {1, 2, 3}
    G = K[::2, ::2].tocoo()
    a, b = side[G.row], side[G.col]
    assert not np.any((a == 1) & (b == 2)) and not np.any((a == 2) & (b == 1))
    xy = fw.positions[system.free_joints].copy()
    xy[:, 0] = np.mod(xy[:, 0], fw.period_x)
    sizes = [_top_split_kernel(xy, K.indptr, K.indices, axis)[1] for axis in (0, 1)]
    assert int((side == 3).sum()) == min(sizes)


def test_trailing_block_is_the_schur_complement_of_the_leading_block():
    """``L22 L22^T = K_SS - K_SA K_AA^-1 K_AS`` (dense LAPACK, an independent route) when
    the last m DOFs are ordered last."""
    _, fw, system, _, _ = _case(12, 12)
    K = system.K
    n, m = K.shape[0], 10
    F = _cholmod.Factor(K.indptr, K.indices, K.data, np.arange(n))
    try:
        p = F.perm()
        assert np.array_equal(np.sort(p[-m:]), np.arange(n - m, n))
        L22 = F.trailing_block(m)
        Kd = K.toarray()
        q = p[-m:]
        Kaa, Kas, Kss = Kd[:n - m, :n - m], Kd[:n - m][:, q], Kd[np.ix_(q, q)]
        schur = Kss - Kas.T @ sla.solve(Kaa, Kas, assume_a="pos")
        assert np.allclose(L22, np.tril(L22))
        np.testing.assert_allclose(L22 @ L22.T, schur, rtol=0, atol=1e-10 * np.abs(Kss).max())
    finally:
        F.free()


@pytest.mark.parametrize("seed", [1, 2])
def test_split_solve_matches_the_one_factor_solve_and_superlu(seed):
    _, fw, system, _, b = _case(seed=seed)
    K = system.K
    f = _split_factor(fw, system)
    assert f.separator_size > 0 and f.backend == "cholmod"
    x = f.solve(b)
    one = _factorize(K, "cholmod", fill_reducing_order(fw.positions[system.free_joints], K,
                                                        "cholmod", fw.period_x))
    x1 = one.solve(b)
    xs = _factorize(K, "superlu").solve(b)
    one.free()
    bnorm = np.linalg.norm(b)
    assert np.linalg.norm(K @ x - b) <= 1e2 * EPS * bnorm * np.sqrt(len(b))
    for ref in (x1, xs):
        assert np.linalg.norm(x - ref) <= 1e-9 * np.linalg.norm(ref)
    two = f.solve(np.column_stack([b, 2 * b]))
    assert two.shape == (len(b), 2) and np.array_equal(two[:, 0], x)
    f.free()


def test_split_bits_do_not_depend_on_the_threads_overlapping(monkeypatch):
    """Same input, same bits: twice in two threads, and once with the halves run one after
    the other in this thread."""
    _, fw, system, _, b = _case(40, 60, seed=3)
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.setattr(_split.os, "sched_getaffinity", lambda pid: {0, 1})
    assert _split._threads_allowed()
    x = [_split_factor(fw, system).solve(b), _split_factor(fw, system).solve(b)]
    monkeypatch.setattr(_split, "_run_both", lambda a, c: (a(), c()))
    x.append(_split_factor(fw, system).solve(b))
    monkeypatch.undo()
    monkeypatch.setenv("OMP_NUM_THREADS", "1")             # as in the ensemble pool's workers
    assert not _split._threads_allowed()
    x.append(_split_factor(fw, system).solve(b))
    assert all(np.array_equal(x[0], y) for y in x[1:])


def test_threads_follow_the_cores_and_omp_num_threads(monkeypatch):
    monkeypatch.setattr(_split.os, "sched_getaffinity", lambda pid: {0, 1})
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    assert _split._threads_allowed()
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    assert not _split._threads_allowed()
    monkeypatch.setenv("OMP_NUM_THREADS", "4")
    assert _split._threads_allowed()
    monkeypatch.setattr(_split.os, "sched_getaffinity", lambda pid: {0})
    assert not _split._threads_allowed()


def test_solve_elastic_takes_the_split_from_split_min_dof(monkeypatch):
    _, fw, system, ub, _ = _case(40, 40)
    one = solve_elastic(fw, boundary_displacement=ub, method="direct", backend="cholmod")
    assert system.n_dof < _split.SPLIT_MIN_DOF
    assert not any("two-half" in n for n in one.reason.split("; "))
    monkeypatch.setattr(system_mod, "SPLIT_MIN_DOF", 100)
    two = solve_elastic(fw, boundary_displacement=ub, method="direct", backend="cholmod")
    assert two.trusted and "two-half CHOLMOD factorisation" in two.reason, two.reason
    assert two.backend == "cholmod" and two.residual <= 1e-13
    assert two.forward_error <= 1e-10
    err = np.abs(two.displacements - one.displacements).max()
    assert err <= 1e-9 * np.abs(one.displacements).max()


def test_a_failed_split_falls_back_to_one_factor(monkeypatch):
    _, fw, _, ub, _ = _case(30, 30)
    monkeypatch.setattr(system_mod, "SPLIT_MIN_DOF", 100)

    def refuse(*a, **k):
        raise _cholmod.CholmodError("test refusal")

    monkeypatch.setattr(_split.SplitFactor, "__init__", refuse)
    sol = solve_elastic(fw, boundary_displacement=ub, method="direct", backend="cholmod")
    assert sol.trusted and sol.backend == "cholmod"
    assert "two-half factorisation not used (test refusal)" in sol.reason


@pytest.mark.parametrize("seed", range(3))
def test_split_equals_the_exact_engine_at_ov0(seed, monkeypatch):
    monkeypatch.setattr(system_mod, "SPLIT_MIN_DOF", 100)
    net = generate_network(40, 40, seed=seed)
    exact = lattice_response(net, solver="exact")
    r = lattice_response(net, solver="direct", check_exact=False)
    assert r.trusted, r.reason
    scale = max(np.abs(exact.dx).max(), np.abs(exact.dy).max())
    err = max(np.abs(r.dx - exact.dx).max(), np.abs(r.dy - exact.dy).max()) / scale
    assert err <= FORWARD_ERROR_TOL


def test_split_keeps_the_trust_flag_where_float64_fails(monkeypatch):
    """A tall isostatic strip (displacements over ~9 decades, where a float64 solve is
    wrong): the one-factor and the split solves give the same verdict from the same
    residual and forward-error checks, and similar error estimates."""
    _, fw, _, ub, _ = _case(40, 200, ov=0.0, seed=1)
    monkeypatch.setattr(system_mod, "SPLIT_MIN_DOF", 100)
    two = solve_elastic(fw, boundary_displacement=ub, method="direct", backend="cholmod")
    monkeypatch.setattr(system_mod, "SPLIT_MIN_DOF", 10**12)
    one = solve_elastic(fw, boundary_displacement=ub, method="direct", backend="cholmod")
    assert "two-half" in two.reason and "two-half" not in one.reason
    assert two.trusted == one.trusted
    assert np.isfinite(two.forward_error) and one.forward_error > 0
    assert 0.01 <= two.forward_error / one.forward_error <= 100


def test_a_not_positive_definite_half_raises_for_the_fallback():
    _, fw, system, _, _ = _case(20, 20)
    K = system.K.tolil()
    K[0, 0] = -1.0                                       # not positive definite
    with pytest.raises(direct._NotPositiveDefinite):
        SplitFactor(sp.csr_matrix(K), fw.positions[system.free_joints], fw.period_x)


def test_permuted_lower_is_the_extended_matrix_in_the_factors_order():
    """``_permuted_lower`` against SciPy: the lower triangle of ``K[old][:, old]`` permuted
    by ``q``, as CSC with sorted rows, the values of ``K``'s upper-triangle rows."""
    _, fw, system, _, _ = _case(20, 24)
    K = system.K
    n = K.shape[0]
    rng = np.random.default_rng(5)
    old = np.sort(rng.choice(n, size=n // 2, replace=False))
    newidx = np.full(n, -1, dtype=np.int64)
    newidx[old] = np.arange(len(old))
    q = rng.permutation(len(old))
    pos = np.empty(len(q), dtype=np.int64)
    pos[q] = np.arange(len(q))
    ip, ix, dx = _split._permuted_lower(K.indptr, K.indices, K.data, old, newidx, pos)
    E = K[old][:, old]
    ref = sp.tril(E[q][:, q]).tocsc()
    ref.sort_indices()
    assert ip.dtype == ix.dtype == np.int32
    assert np.array_equal(ip, ref.indptr) and np.array_equal(ix, ref.indices)
    assert np.array_equal(dx, ref.data)


def test_separator_last_moves_only_the_separator():
    q = np.array([0, 5, 1, 2, 6, 3, 4, 7])
    assert np.array_equal(_split._separator_last(q, 5), [0, 1, 2, 3, 4, 5, 6, 7])
    assert _split._separator_last(np.array([1, 0, 2, 3, 4]), 3) is None


def test_a_separator_the_postorder_moved_is_put_back_last(monkeypatch):
    """80², seed 3: CHOLMOD's postorder puts a separator column before a heavier subtree;
    the half is analysed again with the separator last, and solves as the one factor does."""
    seen = []
    orig = _split._separator_last
    monkeypatch.setattr(_split, "_separator_last", lambda q, na: seen.append(
        orig(q, na) is not None) or orig(q, na))
    _, fw, system, _, b = _case(80, 80, seed=3)
    f = _split_factor(fw, system)
    assert any(seen)
    x = f.solve(b)
    K = system.K
    ref = _factorize(K, "superlu").solve(b)
    assert np.linalg.norm(K @ x - b) <= 1e2 * EPS * np.linalg.norm(b) * np.sqrt(len(b))
    assert np.linalg.norm(x - ref) <= 1e-9 * np.linalg.norm(ref)
