"""Tests of isostat.elastic.direct: the back-ends and the nested-dissection order."""

from __future__ import annotations

import ctypes
import json
import sys

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import maximum_bipartite_matching

from isostat.elastic import direct, solvers
from isostat.elastic.direct import (_cut_separator, _factorize, _min_cover,
                                    nested_dissection_order, quiet_stdout)
from isostat.elastic.system import assemble, load_vector, solve_elastic
from isostat.lattice.network import generate_network
from isostat.lattice.perturbation import default_perturbation
from isostat.lattice.solve import perturbation_arrays
from tests.cli_helpers import run_cli

EPS = np.finfo(float).eps
needs_cvxopt = pytest.mark.skipif(not solvers._importable("cvxopt")[0],
                                  reason="cvxopt (isostat[elastic]) not installed")


def _lattice_system(width=40, height=40, ov=0.05, seed=3):
    net = generate_network(width, height, ov=ov, seed=seed)
    fw = net.framework()
    system = assemble(fw)
    ub, _ = perturbation_arrays(net, default_perturbation(width))
    return net, fw, system, ub


def test_nested_dissection_order_is_a_permutation_keeping_joint_pairs():
    _, fw, system, _ = _lattice_system()
    order = nested_dissection_order(fw.positions[system.free_joints], system.K, fw.period_x)
    assert np.array_equal(np.sort(order), np.arange(system.n_dof))
    assert np.array_equal(order[1::2], order[0::2] + 1) and np.all(order[0::2] % 2 == 0)


@pytest.mark.parametrize("axis", [0, 1])
def test_cut_separator_is_a_vertex_cover_of_the_cut(axis):
    """No bond may join the two sides once the separator is out (else the order is
    not a dissection and the fill grows); and the separator is no larger than the
    one-sided one of the former kernel (every side-1 joint with a side-2 neighbour)."""
    _, fw, system, _ = _lattice_system(60, 60, ov=0.02, seed=1)
    xy = fw.positions[system.free_joints].copy()
    xy[:, 0] = np.mod(xy[:, 0], fw.period_x)
    n = len(xy)
    side = np.zeros(n, dtype=np.int8)
    K = system.K
    nsep = _cut_separator(np.arange(n), 0, n, xy, axis, side, np.zeros(n, dtype=np.int64),
                          K.indptr.astype(np.int64), K.indices.astype(np.int64))
    G = K[::2, ::2].tocoo()
    assert nsep == int((side == 3).sum()) and set(np.unique(side)) == {1, 2, 3}
    a, b = side[G.row], side[G.col]
    assert not np.any((a == 1) & (b == 2))
    below = xy[:, axis] < np.median(xy[:, axis])
    one_sided = np.zeros(n, dtype=bool)
    one_sided[G.row[below[G.row] & ~below[G.col]]] = True
    assert 0 < nsep <= one_sided.sum()


@pytest.mark.parametrize("axis", [0, 1])
def test_min_cover_is_a_minimum_vertex_cover_of_the_cut(axis):
    """König's cover: no bond joins the sides once it is out, and its size is the maximum
    matching of the cut's bipartite graph (SciPy's Hopcroft-Karp, an independent route),
    never more than the one-sided separator."""
    _, fw, system, _ = _lattice_system(60, 60, ov=0.02, seed=1)
    xy = fw.positions[system.free_joints].copy()
    xy[:, 0] = np.mod(xy[:, 0], fw.period_x)
    n = len(xy)
    K = system.K
    ip, ix = K.indptr.astype(np.int64), K.indices.astype(np.int64)
    work = [np.full(n, -1, dtype=np.int64)] + [np.zeros(n, dtype=np.int64) for _ in range(4)]
    side = np.zeros(n, dtype=np.int8)
    one_sided = _cut_separator(np.arange(n), 0, n, xy, axis, side, np.zeros(n, dtype=np.int64),
                               ip, ix)
    side[:] = 0
    _cut_separator(np.arange(n), 0, n, xy, axis, side, np.zeros(n, dtype=np.int64), ip, ix,
                   2, False)
    G = K[::2, ::2].tocoo()
    cut = (side[G.row] == 1) & (side[G.col] == 2)
    B = sp.csr_matrix((np.ones(cut.sum()), (G.row[cut], G.col[cut])), shape=(n, n))
    matching = int((maximum_bipartite_matching(B, perm_type="column") >= 0).sum())
    size = _min_cover(np.arange(n), 0, n, side, ip, ix, 2, *work, np.zeros(1, dtype=np.int64))
    a, b = side[G.row], side[G.col]
    assert not np.any((a == 1) & (b == 2))
    assert size == int((side == 3).sum()) == matching
    assert 0 < size <= one_sided
    assert np.all(work[0] == -1)


@needs_cvxopt
def test_cholmod_falls_back_to_cvxopts_interface_where_the_binding_refuses(monkeypatch):
    _, fw, system, ub = _lattice_system(30, 30)
    K = system.K
    b = load_vector(fw, ub, None, system=system)
    order = nested_dissection_order(fw.positions[system.free_joints], K, fw.period_x)
    monkeypatch.setattr(direct._cholmod, "available", lambda: False)
    f = _factorize(K, "cholmod", order)
    assert f.backend == "cholmod" and f._C is None and f._F is not None
    x = f.solve(b)
    f.free()
    ref = spla.spsolve(K.tocsc(), b)
    assert np.abs(x - ref).max() <= 1e-8 * np.abs(ref).max()


def test_cholmod_and_pardiso_in_2d_get_the_hybrid_order():
    _, fw, system, _ = _lattice_system(30, 30)
    pos, K = fw.positions[system.free_joints], system.K
    plain = nested_dissection_order(pos, K, fw.period_x)
    hybrid = direct.fill_reducing_order(pos, K, "cholmod", fw.period_x)
    assert np.array_equal(np.sort(hybrid), np.arange(system.n_dof))
    assert np.array_equal(direct.fill_reducing_order(pos, K, "pardiso", fw.period_x), hybrid)
    if direct._cholmod.available():
        assert not np.array_equal(hybrid, plain)
    else:
        assert np.array_equal(hybrid, plain)


@needs_cvxopt
def test_cholmod_matches_scipy_spsolve_with_and_without_the_order():
    _, fw, system, ub = _lattice_system()
    K = system.K
    b = load_vector(fw, ub, None, system=system)
    ref = spla.spsolve(K.tocsc(), b)
    order = nested_dissection_order(fw.positions[system.free_joints], K, fw.period_x)
    for o in (order, None):
        f = _factorize(K, "cholmod", o)
        assert f.backend == "cholmod"
        x = f.solve(b)
        assert np.linalg.norm(K @ x - b) <= 1e3 * EPS * np.linalg.norm(b) * np.sqrt(len(b))
        assert np.abs(x - ref).max() <= 1e-8 * np.abs(ref).max()
        two = f.solve(np.column_stack([b, 2 * b]))
        assert two.shape == (len(b), 2) and np.array_equal(two[:, 0], x)
        f.free()


@needs_cvxopt
def test_cholmod_solve_is_bit_identical_run_to_run():
    net, fw, system, ub = _lattice_system(30, 30, ov=0.1, seed=5)
    a = solve_elastic(fw, boundary_displacement=ub, method="direct", backend="cholmod")
    b = solve_elastic(fw, boundary_displacement=ub, method="direct", backend="cholmod")
    assert a.backend == "cholmod" and a.trusted, a.reason
    assert np.array_equal(a.displacements, b.displacements)


@needs_cvxopt
def test_cholmod_not_positive_definite_falls_back_to_superlu():
    K = sp.csr_matrix(np.array([[1.0, 2.0], [2.0, 1.0]]))  # indefinite
    f = _factorize(K, "cholmod")
    assert f.backend == "superlu" and any("fell back" in n for n in f.notes)
    assert np.allclose(K @ f.solve(np.array([1.0, 0.0])), [1.0, 0.0])


def test_auto_prefers_cholmod_and_says_why_it_is_missing(monkeypatch):
    have = ("cholmod", "pardiso", "cholespy", "superlu")
    assert solvers.choose_direct_backend(1000, have) == "cholmod"
    assert solvers.choose_direct_backend(10**7, have) == "cholmod"
    assert solvers.choose_direct_backend(1000, ("pardiso", "cholespy", "superlu")) == "cholespy"
    assert solvers.choose_direct_backend(10**7, ("pardiso", "cholespy", "superlu")) == "pardiso"
    for key in [k for k in sys.modules if k == "cvxopt" or k.startswith("cvxopt.")]:
        monkeypatch.delitem(sys.modules, key)
    monkeypatch.setitem(sys.modules, "cvxopt", None)
    rep = solvers.direct_backends(1000)
    assert "cholmod" in rep.missing and "cholmod" not in rep.available
    fw = generate_network(4, 4, ov=0.5, seed=0).framework()
    with pytest.raises(ValueError, match="cvxopt"):
        solve_elastic(fw, rest_length_change=np.ones(fw.n_bonds), method="direct",
                      backend="cholmod")


def _c_puts(text: str) -> None:
    """Print through the C library's buffered stdout, as CHOLMOD or OpenBLAS would."""
    libc = ctypes.CDLL(None)
    libc.printf(text.encode() + b"\n")


def test_quiet_stdout_sends_what_c_code_prints_to_stderr(capfd):
    print("before", flush=True)
    with quiet_stdout():
        _c_puts("FROM-C-LIBRARY")
    print("after", flush=True)
    out, err = capfd.readouterr()
    assert "FROM-C-LIBRARY" not in out and "FROM-C-LIBRARY" in err
    assert out.splitlines() == ["before", "after"]


def test_a_printing_solver_library_cannot_corrupt_json_on_stdout(capfd, monkeypatch):
    loud = direct._factorize_loud

    def noisy(*args, **kwargs):
        _c_puts("CHOLMOD warning: not positive definite")
        return loud(*args, **kwargs)

    monkeypatch.setattr(direct, "_factorize_loud", noisy)
    code, out, _ = run_cli(["susceptibility", "--width", "12", "--height", "12", "--ov", "0.1",
                            "--samples", "1", "--solver", "direct", "--json", "--quiet"])
    fd_out, fd_err = capfd.readouterr()
    assert code == 0
    assert json.loads(out)["samples"] == 1
    assert "not positive definite" not in fd_out + out
    assert "not positive definite" in fd_err
