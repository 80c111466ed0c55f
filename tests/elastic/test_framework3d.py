"""Three-dimensional bar-joint frameworks in the linear-algebra core (issue 28 part 3, model §9).

Every quantity is checked against an independent route: ranks against dense
``numpy.linalg.matrix_rank`` and against Gaussian elimination in exact rational arithmetic
(``fractions.Fraction``); the stiffness matrix against finite differences of the true bar
energy ``Σ k/2 (|r_a - r_b| - L)²``; solutions against force balance joint by joint and
virtual work; the Krylov solvers against the direct one.
"""

from fractions import Fraction

import numpy as np
import pytest

from isostat.elastic import linalg
from isostat.elastic.direct import nested_dissection_order
from isostat.elastic.framework import Framework
from isostat.elastic.linalg import (compatibility_matrix, degrees_of_freedom, exact_rank,
                                    maxwell_count, rigid_body_modes)
from isostat.elastic.system import (assemble, bond_elongations, bond_force_changes, load_vector,
                                    solve_elastic)
from isostat.rigidity import analysis
from tests.tolerances import EPS

A_BCC = np.sqrt(1.5)          # the layer spacing of model §9: every lower bond has unit length


def _rank_fraction(framework: Framework, joints="all") -> int:
    """Rank over Q of the compatibility matrix, rows scaled to bar vectors (exact dyadic
    rationals of the float64 positions, minimum image), by fraction-exact elimination."""
    d = framework.dim
    P = [[Fraction(float(x)) for x in row] for row in framework.positions]
    per = [framework.period_x, framework.period_y]
    if joints == "all":
        col = {j: j for j in range(framework.n_joints)}
    else:
        free = [j for j in range(framework.n_joints) if not framework.fixed[j]]
        col = {j: k for k, j in enumerate(free)}
    ncol = d * len(col)
    rows = []
    for a, b in framework.bonds:
        v = [P[b][c] - P[a][c] for c in range(d)]
        for c in range(2):
            if per[c] is not None:
                L = Fraction(float(per[c]))
                v[c] -= L * round(v[c] / L)
        row = [Fraction(0)] * ncol
        for j, s in ((a, -1), (b, 1)):
            if j in col:
                for c in range(d):
                    row[d * col[j] + c] += s * v[c]
        rows.append(row)
    rank, r = 0, 0
    for c in range(ncol):
        piv = next((i for i in range(r, len(rows)) if rows[i][c] != 0), None)
        if piv is None:
            continue
        rows[r], rows[piv] = rows[piv], rows[r]
        for i in range(r + 1, len(rows)):
            if rows[i][c] != 0:
                f = rows[i][c] / rows[r][c]
                rows[i] = [x - f * y for x, y in zip(rows[i], rows[r])]
        r += 1
        rank += 1
    return rank


def _all_edges(faces_or_edges):
    return np.array(sorted({tuple(sorted(e)) for e in faces_or_edges}), dtype=np.int64)


def tetrahedron():
    P = np.array([[0, 0, 0], [1, 0, 0], [0.5, 0.875, 0], [0.5, 0.25, 0.75]])
    return Framework(P, _all_edges([(a, b) for a in range(4) for b in range(a + 1, 4)]))


def octahedron():
    P = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    P += np.array([0.125, -0.0625, 0.25])
    edges = [(a, b) for a in range(6) for b in range(a + 1, 6) if not (a // 2 == b // 2)]
    return Framework(P, _all_edges(edges))


def cube(diagonals: bool):
    P = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], float)
    edges = [(a, b) for a in range(8) for b in range(a + 1, 8)
             if np.abs(P[a] - P[b]).sum() == 1]
    if diagonals:        # one diagonal per face: a triangulated convex polyhedron
        edges += [(0, 3), (4, 7), (0, 5), (2, 7), (0, 6), (1, 7)]
    return Framework(P, _all_edges(edges))


def pinned_pyramid():
    P = np.array([[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0], [1, 1, 1.5]], float)
    edges = [(4, 0), (4, 1), (4, 2), (4, 3), (0, 1), (1, 2), (2, 3), (3, 0)]
    return Framework(P, np.array(edges), fixed=np.array([1, 1, 1, 1, 0], bool))


def bcc_lattice(W, H, *, periodic=(True, True), fixed_layers=2, jitter=0.0, seed=0):
    """The full body-centred lattice of model §9 (every site with all five lower bonds),
    built here from the table of §9, periodic in x and/or y."""
    rng = np.random.default_rng(seed)
    idx = lambda i, j, r: (r * W + j) * W + i  # noqa: E731
    P = np.array([[A_BCC * (i + (r % 2) / 2), A_BCC * (j + (r % 2) / 2), r / 2]
                  for r in range(H) for j in range(W) for i in range(W)])
    P += jitter * rng.standard_normal(P.shape)
    bonds = []
    for r in range(H):
        p = r % 2
        for j in range(W):
            for i in range(W):
                if r >= 2:
                    bonds.append((idx(i, j, r), idx(i, j, r - 2)))
                if r >= 1:
                    for sx in (-1, 1):
                        for sy in (-1, 1):
                            ii = i + p + (sx - 1) // 2
                            jj = j + p + (sy - 1) // 2
                            if (not periodic[0] and not 0 <= ii < W) or (
                                    not periodic[1] and not 0 <= jj < W):
                                continue
                            bonds.append((idx(i, j, r), idx(ii % W, jj % W, r - 1)))
    fixed = np.zeros(len(P), bool)
    fixed[: fixed_layers * W * W] = True
    return Framework(P, np.array(bonds), fixed=fixed,
                     period_x=W * A_BCC if periodic[0] else None,
                     period_y=W * A_BCC if periodic[1] else None)


# --------------------------------------------------------------------------- the record

def test_framework_takes_two_or_three_dimensions_and_refuses_others():
    assert tetrahedron().dim == 3 and Framework(np.zeros((2, 2)) + [[0, 0], [1, 0]],
                                                np.array([[0, 1]])).dim == 2
    with pytest.raises(ValueError, match=r"\(n, 2\) or \(n, 3\)"):
        Framework(np.zeros((3, 4)), np.array([[0, 1]]))
    with pytest.raises(ValueError, match="two-dimensional"):
        Framework(np.array([[0, 0, 0], [0, 0, 1.]]), np.array([[0, 1]]),
                  fixed=np.array([True, False]), slides_x=True)


def test_bar_vectors_take_the_minimum_image_in_x_and_y():
    """A bar across both seams of a 3D box has its short length: the same vector as the
    bar to the translated image in a framework without periods."""
    L = 4.0
    P = np.array([[0.25, 3.875, 1.0], [3.75, 0.125, 1.5], [2.0, 2.0, 0.0]])
    per = Framework(P, np.array([[0, 1], [1, 2]]), period_x=L, period_y=L)
    img = P.copy()
    img[1] += [-L, L, 0]
    plain = Framework(img, np.array([[0, 1], [1, 2]]))
    np.testing.assert_allclose(per.bond_vectors()[0], [-0.5, 0.25, 0.5], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(per.bond_vectors()[0], plain.bond_vectors()[0])
    np.testing.assert_allclose(np.linalg.norm(per.unit_vectors(), axis=1), 1.0, rtol=0,
                               atol=4 * EPS)
    A_per = compatibility_matrix(per, "all").toarray()
    A_img = compatibility_matrix(plain, "all").toarray()
    np.testing.assert_allclose(A_per[0], A_img[0], rtol=0, atol=4 * EPS)
    assert A_per.shape == (2, 9)


# --------------------------------------------------------------------------- ranks

CASES = {
    # name: (framework, expected rank from the structure, degrees of freedom)
    "tetrahedron": (tetrahedron, 6, 6),
    "octahedron": (octahedron, 12, 12),
    "cube": (lambda: cube(False), 12, 18),
    "triangulated cube": (lambda: cube(True), 18, 18),
    "pinned pyramid": (pinned_pyramid, 3, 3),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_rank_of_small_3d_frameworks_three_routes(name):
    """Modular exact rank (numba kernel), rational elimination and the dense SVD rank agree,
    and give the rank rigidity theory predicts: tetrahedron, octahedron and the triangulated
    cube are rigid (Cauchy–Dehn: triangulated convex polyhedra), the plain cube is floppy,
    the pyramid pinned to its base is rigid with one redundant bar."""
    make, want, dof = CASES[name]
    fw = make()
    joints = "free" if fw.fixed.any() else "all"
    A = compatibility_matrix(fw, joints).toarray()
    assert A.shape == (fw.n_bonds, 3 * (int((~fw.fixed).sum()) if fw.fixed.any() else fw.n_joints))
    r_np = int(np.linalg.matrix_rank(A))
    r_q = _rank_fraction(fw, joints)
    r_mod = exact_rank(fw, joints=joints)
    r_gen = exact_rank(fw, joints=joints, positions="generic", seed=4)
    assert r_np == r_q == r_mod == r_gen == want
    mc = maxwell_count(fw)
    assert mc.degrees_of_freedom == dof and mc.dim == 3
    nr = analysis.numerical_rigidity(fw)
    assert nr.rank == want
    assert nr.floppy_modes == dof - want
    assert nr.n_redundant == fw.n_bonds - want


def test_modular_kernel_matches_its_numpy_reference_on_a_3d_matrix():
    fw = bcc_lattice(3, 5, jitter=0.01, seed=2)
    rng = np.random.default_rng(0)
    for p in linalg.EXACT_RANK_PRIMES[:2]:
        v = linalg._bar_vectors_mod_p(fw, "generic", p, rng)
        _, jd = linalg.free_numbering(fw)
        M = np.zeros((fw.n_bonds, 3 * int((~fw.fixed).sum())), dtype=np.int64)
        for end, sign in ((0, -1), (1, 1)):
            f = jd[fw.bonds[:, end]]
            ok = f >= 0
            for c in range(3):
                M[np.flatnonzero(ok), 3 * f[ok] + c] += sign * v[ok, c]
        assert linalg._rank_mod_p(M, p) == linalg._rank_mod_p_numpy(M, p)


def test_exact_rank_of_a_periodic_3d_lattice_matches_rational_elimination():
    fw = bcc_lattice(3, 4, jitter=0.0)
    free = int((~fw.fixed).sum())
    assert exact_rank(fw) == _rank_fraction(fw, "free") == 3 * free    # rigid with the base
    assert fw.n_bonds > 3 * free                                         # and hyperstatic


# --------------------------------------------------------------------------- counts, modes

def test_degrees_of_freedom_in_3d():
    assert [degrees_of_freedom(n, dim=3) for n in (1, 2, 3, 4, 10)] == [0, 1, 3, 6, 24]
    assert degrees_of_freedom(10, 4, dim=3) == 18
    assert degrees_of_freedom(10, dim=3, periodic=1) == 26
    assert degrees_of_freedom(10, dim=3, periodic=2) == 27
    with pytest.raises(ValueError, match="dim"):
        degrees_of_freedom(4, dim=4)
    with pytest.raises(ValueError, match="slides_x"):
        degrees_of_freedom(4, 2, dim=3, slides_x=True)


@pytest.mark.parametrize("periodic, n_modes", [((False, False), 6), ((True, False), 4),
                                               ((False, True), 4), ((True, True), 3)])
def test_rigid_body_modes_span_the_kernel_of_a_rigid_free_body(periodic, n_modes):
    """For a generic complete graph on 10 joints (rigid), with the periods given, the
    kernel of the compatibility matrix is exactly the rigid motions the periods allow: 3
    translations and the rotations about periodic axes only; its dimension is the Maxwell
    count's trivial motions."""
    rng = np.random.default_rng(11)
    n = 10
    fw0 = Framework(rng.random((n, 3)) * 3.0,
                    np.array([(a, b) for a in range(n) for b in range(a + 1, n)]),
                    period_x=3.0 if periodic[0] else None, period_y=3.0 if periodic[1] else None)
    Z = rigid_body_modes(fw0)
    assert Z.shape == (n_modes, fw0.n_joints, 3)
    np.testing.assert_allclose(Z.reshape(n_modes, -1) @ Z.reshape(n_modes, -1).T,
                               np.eye(n_modes), atol=1e-12)
    A = compatibility_matrix(fw0, "all")
    assert np.abs(A @ Z.reshape(n_modes, -1).T).max() <= 1e3 * EPS
    A = A.toarray()
    s = np.linalg.svd(A, compute_uv=False)
    nullity = A.shape[1] - int((s > linalg.numerical_rank_tolerance(s, A.shape)).sum())
    assert nullity == n_modes
    assert maxwell_count(fw0).degrees_of_freedom == 3 * fw0.n_joints - n_modes


def test_pebble_game_refuses_3d_and_names_the_rank_tools():
    for call in (lambda fw: analysis.analyze_rigidity(fw),
                 lambda fw: analysis.backbone(fw, [0], [1])):
        with pytest.raises(ValueError, match="no Laman theorem.*exact_rank"):
            call(tetrahedron())


# --------------------------------------------------------------------------- stiffness

def _bar_energy(fw: Framework, u_free: np.ndarray) -> float:
    """``Σ k/2 (|r_b + u_b - r_a - u_a| - L)²``, ``L`` the current (minimum-image) length."""
    u = np.zeros((fw.n_joints, 3))
    u[~fw.fixed] = u_free.reshape(-1, 3)
    v = fw.bond_vectors()
    L = np.linalg.norm(v, axis=1)
    w = v + u[fw.bonds[:, 1]] - u[fw.bonds[:, 0]]
    return float(0.5 * np.sum(fw.stiffness * (np.linalg.norm(w, axis=1) - L) ** 2))


def _random_3d_framework(seed=0, n=9):
    rng = np.random.default_rng(seed)
    P = rng.random((n, 3)) * 3.0
    edges = [(a, b) for a in range(n) for b in range(a + 1, n) if rng.random() < 0.6]
    fixed = np.zeros(n, bool)
    fixed[:3] = True
    return Framework(P, np.array(edges), fixed=fixed, period_x=3.0, period_y=3.0,
                     stiffness=0.5 + rng.random(len(edges)))


def test_stiffness_matrix_is_the_hessian_of_the_true_bar_energy():
    fw = _random_3d_framework()
    K = assemble(fw).K.toarray()
    n = K.shape[0]
    assert n == 3 * 6 and np.array_equal(K, K.T)
    h = 1e-4
    I = np.eye(n)
    H = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            e = h * (I[i] + I[j]), h * (I[i] - I[j])
            H[i, j] = H[j, i] = (_bar_energy(fw, e[0]) - _bar_energy(fw, e[1])
                                 - _bar_energy(fw, -e[1]) + _bar_energy(fw, -e[0])) / (4 * h * h)
    # truncation O(h^2) ~ 1e-8 relative, rounding ~ eps L h / h^2 ~ 1e-12
    assert np.abs(H - K).max() <= 1e-6 * np.abs(K).max()


def test_bond_elongations_are_the_first_order_length_changes():
    fw = _random_3d_framework(seed=1)
    rng = np.random.default_rng(1)
    u = rng.standard_normal((fw.n_joints, 3))
    h = 1e-5
    v = fw.bond_vectors()
    length = lambda s: np.linalg.norm(v + s * (u[fw.bonds[:, 1]] - u[fw.bonds[:, 0]]), axis=1)  # noqa: E731
    fd = (length(h) - length(-h)) / (2 * h)
    np.testing.assert_allclose(bond_elongations(fw, u), fd, rtol=0, atol=1e-8)


# --------------------------------------------------------------------------- solutions

@pytest.mark.parametrize("method", ["direct", "dense", "cg", "pcg"])
def test_loaded_3d_framework_balances_forces_and_virtual_work(method):
    fw = bcc_lattice(3, 5, jitter=0.02, seed=3)
    rng = np.random.default_rng(5)
    F = rng.standard_normal((fw.n_joints, 3))
    F[fw.fixed] = 0.0
    # the Krylov solves are trusted only when their forward-error estimate is 100x below 1e-6
    sol = solve_elastic(fw, loads=F, method=method, rtol=1e-13)
    assert sol.trusted, sol.reason
    u = sol.displacements
    assert u.shape == (fw.n_joints, 3) and np.all(u[fw.fixed] == 0)
    t = -bond_force_changes(fw, u)                    # tensions
    d = fw.unit_vectors()
    net = F.copy()                                    # a bar in tension pulls its ends together
    np.add.at(net, fw.bonds[:, 0], t[:, None] * d)
    np.add.at(net, fw.bonds[:, 1], -t[:, None] * d)
    scale = np.abs(F).max() + np.abs(t).max()
    tol = 1e-8 if method in ("cg", "pcg") else 1e3 * EPS
    assert np.abs(net[~fw.fixed]).max() <= tol * scale
    work = float(np.sum(F * u))
    assert abs(float(np.sum(t * bond_elongations(fw, u))) - work) <= tol * abs(work)


def test_boundary_shift_virtual_work_equals_the_work_of_the_reaction():
    fw = bcc_lattice(4, 6, jitter=0.01, seed=4)
    ub = np.zeros((fw.n_joints, 3))
    site = 1 * 16 + 2 * 4 + 1
    ub[site, 2] = 1.0
    sol = solve_elastic(fw, boundary_displacement=ub, method="direct")
    assert sol.trusted, sol.reason
    u = sol.displacements
    assert np.all(u[fw.fixed] == ub[fw.fixed])
    t = -bond_force_changes(fw, u)
    d = fw.unit_vectors()
    force_by_bars = np.zeros((fw.n_joints, 3))
    np.add.at(force_by_bars, fw.bonds[:, 0], t[:, None] * d)
    np.add.at(force_by_bars, fw.bonds[:, 1], -t[:, None] * d)
    assert np.abs(force_by_bars[~fw.fixed]).max() <= 1e3 * EPS * np.abs(t).max()
    reaction = -force_by_bars[site]                   # what holds the moved site in place
    energy2 = float(np.sum(t * bond_elongations(fw, u)))
    assert energy2 > 0
    assert abs(reaction @ ub[site] - energy2) <= 1e-12 * energy2
    b = load_vector(fw, ub, None)
    assert b.shape == (3 * int((~fw.fixed).sum()),)


def test_free_3d_body_projects_its_six_rigid_motions_out():
    fw = octahedron()
    rng = np.random.default_rng(2)
    F = rng.standard_normal((6, 3))
    F -= F.mean(axis=0)                               # no net force
    c = fw.positions - fw.positions.mean(axis=0)
    # remove the net torque with the rotation modes (a balanced load)
    Z = rigid_body_modes(fw)
    F -= np.einsum("k,kij->ij", np.einsum("kij,ij->k", Z, F), Z)
    assert np.abs(np.cross(c, F).sum(axis=0)).max() <= 1e-12
    for method in ("direct", "dense", "pcg"):
        sol = solve_elastic(fw, loads=F, method=method)
        assert sol.trusted, (method, sol.reason)
        assert sol.zero_modes.shape == (6, 6, 3)
        assert np.abs(np.einsum("kij,ij->k", Z, sol.displacements)).max() <= 1e-12
        t = -bond_force_changes(fw, sol.displacements)
        net = F.copy()
        np.add.at(net, fw.bonds[:, 0], t[:, None] * fw.unit_vectors())
        np.add.at(net, fw.bonds[:, 1], -t[:, None] * fw.unit_vectors())
        assert np.abs(net).max() <= 1e-9


def test_floppy_3d_framework_is_refused_before_the_solve():
    from isostat.elastic.linalg import FloppyNetworkError

    fw = Framework(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.3, 0.3, 1]]),
                   np.array([[3, 0], [3, 1]]), fixed=np.array([1, 1, 1, 0], bool))
    with pytest.raises(FloppyNetworkError, match="fewer than 3 bonds|Maxwell"):
        solve_elastic(fw, loads=np.ones((4, 3)), method="direct")


def test_nested_dissection_order_in_3d_keeps_joint_triples_and_solves_the_same():
    fw = bcc_lattice(6, 8, jitter=0.0)
    sys3 = assemble(fw)
    order = nested_dissection_order(fw.positions[sys3.free_joints], sys3.K, fw.period_x,
                                    period_y=fw.period_y)
    assert np.array_equal(np.sort(order), np.arange(sys3.n_dof))
    assert np.array_equal(order[1::3], order[0::3] + 1) and np.array_equal(
        order[2::3], order[0::3] + 2) and np.all(order[0::3] % 3 == 0)


@pytest.mark.slow
def test_amg_and_direct_agree_on_a_3d_lattice_of_thousands_of_joints():
    """The full bcc lattice, 12 x 12 x 20 = 2880 joints, jittered, one site lifted: pcg (AMG
    with the 3D rigid modes as near-null space), plain cg and the direct solvers agree."""
    fw = bcc_lattice(12, 20, jitter=0.01, seed=7)
    ub = np.zeros((fw.n_joints, 3))
    ub[1 * 144 + 6 * 12 + 6, 2] = 1.0
    ref = solve_elastic(fw, boundary_displacement=ub, method="direct", backend="cholmod"
                        if "cholmod" in __import__("isostat.elastic.solvers", fromlist=["x"])
                        .available_direct_backends() else "superlu")
    assert ref.trusted and ref.n_dof == 3 * 12 * 12 * 18
    scale = np.abs(ref.displacements).max()
    for kw in ({"method": "pcg"}, {"method": "cg"}, {"method": "direct", "backend": "superlu"}):
        sol = solve_elastic(fw, boundary_displacement=ub, rtol=1e-12, **kw)
        assert sol.trusted, (kw, sol.reason)
        assert np.abs(sol.displacements - ref.displacements).max() <= 1e-8 * scale, kw
    pcg = solve_elastic(fw, boundary_displacement=ub, method="pcg")
    cg = solve_elastic(fw, boundary_displacement=ub, method="cg")
    assert pcg.iterations < cg.iterations
