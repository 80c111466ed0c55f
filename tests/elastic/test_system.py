"""Tests of isostat.elastic: assembly, solvers, trust detection, stress response (model §4)."""

from __future__ import annotations

import sys

import numpy as np
import pytest
import scipy.sparse as sp

from isostat.elastic.linalg import FloppyNetworkError, compatibility_matrix, maxwell_count
from isostat.elastic.solvers import available_direct_backends
from isostat.elastic.system import FORWARD_ERROR_TOL, assemble, bond_elongations, load_vector, solve_elastic, stiffness_matrix
from isostat.lattice.solve import EXACT_AGREEMENT_TOL, lattice_response, perturbation_arrays
from isostat.lattice.stress import decay_profile, stress_response
from isostat.elastic import system as elastic_system
from isostat.elastic import solvers
from isostat.elastic.framework import Framework
from isostat.lattice.network import generate_network
from isostat.lattice.perturbation import BondStretch, BoundaryShift, default_perturbation

EPS = np.finfo(float).eps
#: Agreement between two trusted solves: both within FORWARD_ERROR_TOL of the truth.
AGREE = 2 * FORWARD_ERROR_TOL


def energy(fw: Framework, u: np.ndarray, eps: np.ndarray | None = None) -> float:
    """E = 1/2 sum k (dl - eps)^2 from the bond geometry directly (independent of K)."""
    d = fw.unit_vectors()
    dl = np.einsum("ij,ij->i", d, u[fw.bonds[:, 1]] - u[fw.bonds[:, 0]])
    e = 0.0 if eps is None else eps
    return 0.5 * float(np.sum(fw.stiffness * (dl - e) ** 2))


def triangulated_patch(nx: int = 4, ny: int = 3, fixed_row: bool = False,
                       periodic: bool = False) -> Framework:
    """A rigid triangulated strip (generic positions perturbed slightly)."""
    rng = np.random.default_rng(7)
    pos, idx = [], {}
    for j in range(ny):
        for i in range(nx):
            idx[i, j] = len(pos)
            pos.append([i + 0.5 * (j % 2), 0.87 * j])
    pos = np.array(pos) + (0 if periodic else 0.05 * rng.standard_normal((len(pos), 2)))
    bonds = set()
    for (i, j), a in idx.items():
        for (di, dj) in ((1, 0), (0, 1), (-1 + (j % 2), 1) if (j % 2) == 0 else (1, 1)):
            ii, jj = i + di, j + dj
            if periodic:
                ii %= nx
            if (ii, jj) in idx:
                bonds.add(tuple(sorted((a, idx[ii, jj]))))
        if (j % 2) == 0 and (i - 1, j + 1) in idx:
            bonds.add(tuple(sorted((a, idx[i - 1, j + 1]))))
        if (j % 2) == 1 and (i + 1, j + 1) in idx:
            bonds.add(tuple(sorted((a, idx[i + 1, j + 1]))))
    fixed = np.zeros(len(pos), dtype=bool)
    if fixed_row:
        fixed[:nx] = True
    return Framework(pos, np.array(sorted(bonds)), fixed=fixed,
                     period_x=float(nx) if periodic else None)


# ------------------------------------------------------------------ assembly

@pytest.mark.parametrize("ov", [0.0, 0.3, 1.0])
def test_stiffness_equals_At_k_A(ov):
    net = generate_network(7, 9, ov=ov, seed=4)
    rng = np.random.default_rng(1)
    fw = net.framework(stiffness=rng.uniform(0.5, 2.0, net.bond_arrays().n_bonds))
    K = stiffness_matrix(fw)
    A = compatibility_matrix(fw)
    ref = (A.T @ sp.diags(fw.stiffness) @ A).toarray()
    np.testing.assert_allclose(K.toarray(), ref, atol=10 * EPS)
    assert abs(K - K.T).max() == 0.0


def test_assembly_merges_duplicate_bonds_and_matches_dense_reference():
    rng = np.random.default_rng(3)
    pos = rng.random((6, 2))
    bonds = np.array([[0, 1], [1, 0], [1, 2], [2, 3], [3, 4], [4, 5], [5, 0], [0, 3], [2, 3]])
    fw = Framework(pos, bonds, fixed=np.array([True, False, False, False, False, True]),
                   stiffness=rng.uniform(1, 2, len(bonds)))
    # dense reference from the definition E = 1/2 sum k (d . (u_b - u_a))^2
    n = 2 * int((~fw.fixed).sum())
    dof = -np.ones(6, dtype=int)
    dof[~fw.fixed] = np.arange(n // 2)
    Kref = np.zeros((n, n))
    d = fw.unit_vectors()
    for (a, b), k, dd in zip(bonds, fw.stiffness, d):
        row = np.zeros(n)
        if dof[b] >= 0:
            row[2 * dof[b]:2 * dof[b] + 2] += dd
        if dof[a] >= 0:
            row[2 * dof[a]:2 * dof[a] + 2] -= dd
        Kref += k * np.outer(row, row)
    np.testing.assert_allclose(stiffness_matrix(fw).toarray(), Kref, atol=10 * EPS)


def test_load_vector_is_gradient_of_energy():
    """b = -dE/du at u = 0 (finite differences of the independent energy)."""
    net = generate_network(5, 6, ov=0.5, seed=2)
    fw = net.framework()
    ub, _ = perturbation_arrays(net, BoundaryShift(2))
    eps = np.random.default_rng(0).standard_normal(fw.n_bonds)
    b = load_vector(fw, ub, eps)
    free = np.flatnonzero(~fw.fixed)
    h = 1e-6
    for f in (0, 3, 7):
        for c in (0, 1):
            up, um = ub.copy(), ub.copy()
            up[free[f], c] += h
            um[free[f], c] -= h
            grad = (energy(fw, up, eps) - energy(fw, um, eps)) / (2 * h)
            assert abs(-grad - b[2 * f + c]) < 1e-6


# ------------------------------------------------------------------ solvers

def test_energy_is_minimal_at_the_solution():
    net = generate_network(8, 8, ov=0.2, seed=5)
    fw = net.framework()
    ub, _ = perturbation_arrays(net, default_perturbation(8))
    sol = solve_elastic(fw, boundary_displacement=ub, method="direct")
    assert sol.trusted
    e0 = energy(fw, sol.displacements)
    rng = np.random.default_rng(2)
    for _ in range(5):
        du = np.zeros_like(sol.displacements)
        du[~fw.fixed] = 1e-3 * rng.standard_normal(((~fw.fixed).sum(), 2))
        assert energy(fw, sol.displacements + du) > e0


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("size", [6, 15, 40])
def test_elastic_equals_exact_at_ov0(seed, size):
    """The paper's cross-check, to a tolerance derived from the solve's own error estimate."""
    net = generate_network(size, size, seed=seed)
    exact = lattice_response(net, solver="exact")
    r = lattice_response(net, solver="direct", check_exact=False)
    assert r.trusted, r.reason
    scale = max(np.abs(exact.dx).max(), np.abs(exact.dy).max())
    err = max(np.abs(r.dx - exact.dx).max(), np.abs(r.dy - exact.dy).max()) / scale
    sol_tol = FORWARD_ERROR_TOL  # trusted means the estimate x safety is below this
    assert err <= sol_tol


@pytest.mark.parametrize("seed", range(3))
def test_elastic_equals_exact_for_bond_stretch(seed):
    net = generate_network(10, 12, seed=seed)
    b = net.bond_arrays()
    site = int(b.upper[len(b.upper) // 3])
    kind = int(b.kind[len(b.upper) // 3])
    pert = BondStretch(site % 10, site // 10, kind, eps=1.0)
    exact = lattice_response(net, pert, solver="exact")
    r = lattice_response(net, pert, solver="direct")
    assert r.trusted and r.exact_difference <= EXACT_AGREEMENT_TOL
    np.testing.assert_allclose(r.dy, exact.dy, atol=1e-8 * max(1, np.abs(exact.dy).max()))
    # isostatic: only the stretched bond changes length, by exactly eps
    u = np.column_stack([r.dx.ravel(), r.dy.ravel()])
    dl = bond_elongations(net.framework(), u)
    expect = np.zeros_like(dl)
    expect[len(b.upper) // 3] = 1.0
    np.testing.assert_allclose(dl, expect, atol=1e-9)


def test_auto_uses_exact_engine_when_isostatic():
    net = generate_network(6, 7, seed=1)
    assert lattice_response(net).method == "exact"
    net2 = generate_network(6, 7, ov=0.3, seed=1)
    assert lattice_response(net2).method.startswith("direct")
    forced = lattice_response(net, solver="direct")
    assert forced.method.startswith("direct") and forced.trusted
    assert forced.exact_difference <= EXACT_AGREEMENT_TOL


@pytest.mark.parametrize("seed", range(3))
def test_all_methods_agree_at_ov_positive(seed):
    net = generate_network(14, 14, ov=0.1, seed=seed)
    fw = net.framework()
    ub, _ = perturbation_arrays(net, default_perturbation(14))
    ref = solve_elastic(fw, boundary_displacement=ub, method="direct", backend="superlu")
    assert ref.trusted, ref.reason
    scale = np.abs(ref.displacements).max()
    runs = [("direct", {"backend": b}) for b in available_direct_backends()]
    runs += [("pcg", {}), ("cg", {}), ("dense", {})]
    for method, kw in runs:
        s = solve_elastic(fw, boundary_displacement=ub, method=method, **kw)
        assert s.trusted, (method, kw, s.reason)
        assert s.residual <= 1e-10
        assert np.abs(s.displacements - ref.displacements).max() <= AGREE * scale, (method, kw)


def test_untrusted_near_isostatic_limit_is_flagged_not_silent():
    """Tall O_v = 0 networks: K's conditioning is beyond float64; every answer that
    disagrees with the exact engine must be flagged (by the solve itself)."""
    flagged = 0
    for seed in range(4):
        net = generate_network(10, 260, seed=seed)
        exact = lattice_response(net, solver="exact")
        r = lattice_response(net, solver="direct", check_exact=False)
        scale = max(np.abs(exact.dx).max(), np.abs(exact.dy).max())
        err = max(np.abs(r.dx - exact.dx).max(), np.abs(r.dy - exact.dy).max()) / scale
        if err > FORWARD_ERROR_TOL:
            assert not r.trusted
        flagged += not r.trusted
        # with the exact check on, a disagreement is always reported
        r2 = lattice_response(net, solver="direct")
        assert r2.trusted == (r.trusted and r2.exact_difference <= EXACT_AGREEMENT_TOL)
    assert flagged >= 1  # the regime exists at this height


def test_zero_modes_of_unpinned_framework():
    fw = triangulated_patch()
    assert maxwell_count(fw).excess >= 0
    eps = np.zeros(fw.n_bonds)
    eps[3] = 1.0
    sol = solve_elastic(fw, rest_length_change=eps, method="direct")
    assert sol.zero_modes is not None and sol.zero_modes.shape == (3, fw.n_joints, 2)
    K = stiffness_matrix(fw)
    for z in sol.zero_modes:
        assert np.linalg.norm(K @ z.ravel()) < 1e-12
        assert abs(np.sum(z * sol.displacements)) < 1e-12     # solution orthogonal to modes
    assert sol.trusted and sol.residual < 1e-10
    # adding a rigid motion does not change the energy: it is a zero mode
    e0 = energy(fw, sol.displacements, eps)
    for z in sol.zero_modes:
        assert energy(fw, sol.displacements + 0.1 * z, eps) == pytest.approx(e0, abs=1e-12)


def test_periodic_unpinned_framework_has_two_zero_modes():
    fw = triangulated_patch(nx=6, ny=4, periodic=True)
    eps = np.zeros(fw.n_bonds)
    eps[0] = 1.0
    sol = solve_elastic(fw, rest_length_change=eps, method="direct")
    assert sol.zero_modes.shape[0] == 2
    assert sol.trusted, sol.reason


def test_pinned_framework_reports_no_zero_modes():
    sol = solve_elastic(generate_network(5, 5, ov=0.5, seed=0).framework(),
                        rest_length_change=np.ones(generate_network(5, 5, ov=0.5, seed=0)
                                                      .bond_arrays().n_bonds))
    assert sol.zero_modes is None


def test_floppy_network_gets_a_clear_error():
    net = generate_network(6, 6, seed=0)
    fw = net.framework()
    fewer = Framework(fw.positions, fw.bonds[1:], fixed=fw.fixed, period_x=fw.period_x)
    assert maxwell_count(fewer).excess == -1
    with pytest.raises(FloppyNetworkError, match="Maxwell count -1"):
        solve_elastic(fewer, boundary_displacement=np.zeros((fw.n_joints, 2)))
    # enough bonds in total but a dangling free joint
    pos = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 1.0], [2.0, 1.0], [0.5, 2.0]])
    bonds = np.array([[2, 0], [2, 1], [3, 1], [4, 2], [2, 3], [0, 3]])
    fw2 = Framework(pos, bonds, fixed=np.array([True, True, False, False, False]))
    with pytest.raises(FloppyNetworkError, match="fewer than 2 bonds"):
        solve_elastic(fw2, rest_length_change=np.ones(6))


def test_singular_stiffness_is_an_error_with_superlu():
    # four collinear-ish free joints on a line: Maxwell count fine but a floppy mode
    pos = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    bonds = np.array([[0, 1], [1, 2], [2, 3], [1, 3], [0, 2]])
    fw = Framework(pos, bonds, fixed=np.array([True, False, False, True]))
    with pytest.raises(FloppyNetworkError):
        solve_elastic(fw, rest_length_change=np.ones(5), method="direct", backend="superlu")


# ------------------------------------------------------------------ stress response

def test_stress_uncorrelated_at_ov0():
    net = generate_network(12, 12, seed=3)
    fw = net.framework()
    for bond in (5, fw.n_bonds // 2, fw.n_bonds - 3):
        sr = stress_response(fw, bond)
        assert sr.solution.trusted
        assert np.abs(sr.force_change).max() < 1e-9     # no force changes anywhere


def test_stress_correlated_at_ov_positive():
    net = generate_network(16, 16, ov=0.3, seed=3)
    fw = net.framework()
    b = net.bond_arrays()
    over = net.overconstrained.reshape(-1)[b.upper]
    bond = int(np.flatnonzero(over & (b.upper > 8 * 16))[0])
    sr = stress_response(fw, bond)
    assert sr.solution.trusted
    prof = decay_profile(fw, sr, bin_width=2.0)
    far = prof.distance > 4
    assert np.nanmax(prof.force_change[far]) > 1e-4 * abs(sr.force_change[bond])
    # self-stress balances: the net force change on every free joint is zero
    net_force = elastic_system._force_vector(assemble(fw), sr.force_change)
    assert np.abs(net_force).max() < 1e-9


# ------------------------------------------------------------------ inputs and backends

def test_bad_arguments_are_named():
    fw = generate_network(4, 4, ov=0.5, seed=0).framework()
    with pytest.raises(ValueError, match="method"):
        solve_elastic(fw, method="gauss")
    with pytest.raises(ValueError, match="rtol"):
        solve_elastic(fw, rtol=0)
    with pytest.raises(ValueError, match="rtol"):
        solve_elastic(fw, rtol=2)
    with pytest.raises(ValueError, match="rest_length_change"):
        solve_elastic(fw, rest_length_change=np.ones(3))
    with pytest.raises(ValueError, match="boundary_displacement"):
        solve_elastic(fw, boundary_displacement=np.ones((fw.n_joints, 2)))
    with pytest.raises(ValueError, match="backend"):
        solve_elastic(fw, method="direct", backend="mumps")
    with pytest.raises(ValueError, match="not in this network"):
        net = generate_network(4, 4, seed=0)
        kinds = net.has_bond()[2, 0]
        lattice_response(net, BondStretch(0, 2, int(np.flatnonzero(~kinds)[0])))


def _hide_modules(monkeypatch, *names):
    """Make ``import name`` fail as if the package were not installed."""
    for name in names:
        for key in [k for k in sys.modules if k == name or k.startswith(name + ".")]:
            monkeypatch.delitem(sys.modules, key)
        monkeypatch.setitem(sys.modules, name, None)


def test_missing_optional_backend_gives_clear_message(monkeypatch):
    _hide_modules(monkeypatch, "pypardiso", "cholespy", "cvxopt")
    assert available_direct_backends() == ("superlu",)
    fw = generate_network(4, 4, ov=0.5, seed=0).framework()
    with pytest.raises(ValueError, match="pypardiso"):
        solve_elastic(fw, rest_length_change=np.ones(fw.n_bonds), method="direct",
                      backend="pardiso")
    sol = solve_elastic(fw, rest_length_change=np.ones(fw.n_bonds), method="direct")
    assert sol.method == "direct:superlu" and sol.backend == "superlu" and sol.trusted


def test_without_pypardiso_everything_degrades_to_the_other_backends(monkeypatch):
    """The pardiso extra is optional: with pypardiso absent, auto picks the first of the
    others at every size, the report says why pardiso is missing, and large solves run."""
    _hide_modules(monkeypatch, "pypardiso")
    rep = solvers.direct_backends(10**7)
    assert "pardiso" in rep.missing and "pardiso" not in rep.available
    want = rep.available[0]
    assert rep.auto == want and solvers.choose_direct_backend(10**7) == want
    assert want in ("cholmod", "cholespy", "superlu")
    net = generate_network(20, 20, ov=0.1, seed=1)
    ub, _ = perturbation_arrays(net, default_perturbation(20))
    sol = solve_elastic(net.framework(), boundary_displacement=ub)
    assert sol.backend == want and sol.trusted


def test_backend_report_names_what_auto_picks():
    rep = solvers.direct_backends(1000)
    assert rep.available[-1] == "superlu"
    assert set(rep.available) | set(rep.missing) == {"cholmod", "pardiso", "cholespy", "superlu"}
    small = next(b for b in (*solvers.SMALL_PREFERENCE, "superlu") if b in rep.available)
    assert solvers.direct_backends(1000).auto == small
    big = next(b for b in (*solvers.LARGE_PREFERENCE, "superlu") if b in rep.available)
    assert solvers.direct_backends(solvers.SMALL_DIRECT_DOF + 1).auto == big
    net = generate_network(8, 8, ov=0.2, seed=0)
    ub, _ = perturbation_arrays(net, default_perturbation(8))
    sol = solve_elastic(net.framework(), boundary_displacement=ub, method="direct")
    assert sol.backend == rep.auto and sol.method == f"direct:{rep.auto}"


def test_cg_time_limit_reports_not_converged():
    net = generate_network(30, 30, ov=0.02, seed=0)
    fw = net.framework()
    ub, _ = perturbation_arrays(net, default_perturbation(30))
    s = solve_elastic(fw, boundary_displacement=ub, method="cg", maxiter=5)
    assert not s.converged and not s.trusted and "converge" in s.reason


def test_auto_does_not_import_the_backends_after_its_choice(monkeypatch):
    """``auto`` stops at the first importable preference: with ``cholmod`` importable, the
    1-s import of pypardiso (and cholespy's) is never paid."""
    pytest.importorskip("cvxopt")
    imported = []
    real = solvers._importable

    def spy(module):
        imported.append(module)
        return real(module)

    monkeypatch.setattr(solvers, "_importable", spy)
    assert solvers.choose_direct_backend(10**7) == "cholmod"
    assert imported == ["cvxopt"]
    imported.clear()
    _hide_modules(monkeypatch, "cvxopt")
    big = solvers.choose_direct_backend(10**7)
    assert imported[0] == "cvxopt" and big == next(
        (b for b in solvers.LARGE_PREFERENCE[1:]
         if real(solvers._IMPORT_NAME[b])[0]), "superlu")
