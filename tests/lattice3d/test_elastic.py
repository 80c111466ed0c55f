"""The elastic response of the 3D pile (issue 28 part 3, model §9): at O_v = 0 it is the
exact engine's; O_v > 0 solves are trusted and agree across solvers; rigidity by exact rank."""

import numpy as np
import pytest

from isostat.elastic.linalg import exact_rank, maxwell_count
from isostat.elastic.system import bond_elongations, bond_force_changes
from isostat.ensemble import run_ensemble
from isostat.lattice3d.elastic import (EXACT_AGREEMENT_TOL, ElasticSusceptibilityTask3D,
                                       boundary_shift, pile_response)
from isostat.lattice3d.exact import displacements
from isostat.lattice3d.network import generate_pile, to_framework
from isostat.lattice3d.observables import SusceptibilityTask3D
from tests.tolerances import EPS


@pytest.mark.parametrize("seed, solver", [(0, "direct"), (1, "direct"), (2, "direct"),
                                          (0, "pcg"), (1, "cg"),
                                          # dense eigh: seconds on a loaded 2-core machine
                                          pytest.param(2, "dense", marks=pytest.mark.slow)])
def test_elastic_solve_equals_the_exact_engine_at_ov_0(seed, solver):
    pile = generate_pile(4, 8, ov=0.0, seed=seed)
    ex = displacements(pile)
    r = pile_response(pile, solver=solver, rtol=1e-13)
    assert r.trusted, r.reason
    assert r.exact_difference <= EXACT_AGREEMENT_TOL
    # and directly, independently of the flag
    for a, b in ((r.dx, ex.dx), (r.dy, ex.dy), (r.dz, ex.dz)):
        assert np.abs(a - b).max() <= 1e-8 * np.abs(ex.dz).max()


def test_auto_runs_the_exact_engine_when_isostatic_and_elastic_otherwise():
    assert pile_response(generate_pile(4, 6, seed=1)).method == "exact"
    r = pile_response(generate_pile(4, 8, ov=0.2, seed=1))
    assert r.method.startswith("direct:") and r.trusted, r.reason
    with pytest.raises(ValueError, match="isostatic"):
        pile_response(generate_pile(4, 8, ov=0.2, seed=1), solver="exact")


@pytest.mark.parametrize("ov", [0.05, 0.3])
def test_overconstrained_solves_are_trusted_and_agree(ov):
    pile = generate_pile(4, 9, ov=ov, seed=3)
    assert pile.n_overconstrained > 0
    # reference: SuperLU (minimum degree, LU); against CHOLMOD's Cholesky (nested
    # dissection) and the Krylov methods (the dense reference is exercised at O_v = 0 above)
    ref = pile_response(pile, solver="direct", backend="superlu")
    assert ref.trusted, ref.reason
    scale = np.abs(ref.dz).max()
    for solver in ("direct", "pcg", "cg"):
        r = pile_response(pile, solver=solver, rtol=1e-13)
        assert r.trusted, (solver, r.reason)
        for a, b in ((r.dx, ref.dx), (r.dy, ref.dy), (r.dz, ref.dz)):
            assert np.abs(a - b).max() <= 1e-9 * scale, solver
    assert np.isclose(ref.susceptibility_z, np.sum(ref.dz[2:] ** 2))


def test_overconstrained_response_balances_forces_at_every_free_site():
    pile = generate_pile(6, 10, ov=0.2, seed=4)
    fw = to_framework(pile)
    r = pile_response(pile, solver="direct")
    u = np.stack([r.dx, r.dy, r.dz], axis=-1).reshape(-1, 3)
    ub = boundary_shift(pile.lattice)
    assert np.array_equal(u[fw.fixed], ub[fw.fixed])
    t = -bond_force_changes(fw, u)
    d = fw.unit_vectors()
    net = np.zeros_like(u)
    np.add.at(net, fw.bonds[:, 0], t[:, None] * d)
    np.add.at(net, fw.bonds[:, 1], -t[:, None] * d)
    assert np.abs(net[~fw.fixed]).max() <= 1e3 * EPS * np.abs(t).max()
    # the redundant bonds are what make the response elastic: some carry force
    red = pile.bonds().redundant
    assert red.any() and np.abs(t[red]).max() > 0
    # virtual work: twice the energy equals the work of the reaction on the lifted site
    site = int(np.flatnonzero(ub[:, 2])[0])
    assert np.isclose(-net[site] @ ub[site], float(np.sum(t * bond_elongations(fw, u))),
                      rtol=1e-10, atol=0)


@pytest.mark.parametrize("ov", [0.0, 0.25])
def test_pile_is_rigid_with_the_base_by_exact_rank(ov):
    """Model §9: no counting theorem in 3D, so rigidity by the exact rank: rank 3 n_free
    (rigid with the base), one self-stress per overconstrained site."""
    pile = generate_pile(4, 7, ov=ov, seed=5)
    fw = to_framework(pile)
    n_free = int((~fw.fixed).sum())
    mc = maxwell_count(fw)
    assert mc.degrees_of_freedom == 3 * n_free and mc.excess == pile.n_overconstrained
    assert exact_rank(fw) == 3 * n_free == fw.n_bonds - pile.n_overconstrained
    assert exact_rank(fw, positions="generic") == 3 * n_free


def test_elastic_task_at_ov_0_matches_the_exact_task():
    a = run_ensemble(ElasticSusceptibilityTask3D(5, 8, ov=0.0, solver="direct"), 3, 11).data
    b = run_ensemble(SusceptibilityTask3D(5, 8), 3, 11).data
    np.testing.assert_allclose(a["log10_Dz"], b["log10_Dz"], rtol=0, atol=1e-9)
    # layer sums compared linearly: where the exact engine has exactly 0 (log -inf) the
    # elastic solve has rounding-size values
    la = 10.0 ** np.asarray(a["layer_log10_Dz"], dtype=float)[:, 2:]
    lb = 10.0 ** np.asarray(b["layer_log10_Dz"], dtype=float).reshape(3, 8)[:, 2:]
    np.testing.assert_allclose(la, lb, rtol=0, atol=1e-9 * lb.max())
    assert np.all(np.asarray(a["trusted"]).astype(bool))


@pytest.mark.parametrize("kwargs, match", [
    ({"solver": "fast"}, "solver"), ({"backend": "mumps"}, "backend"),
    ({"rtol": 0.0}, "rtol"), ({"i0": 9}, "i0"), ({"maxiter": 0}, "maxiter"),
])
def test_bad_input_names_the_parameter(kwargs, match):
    with pytest.raises(ValueError, match=match):
        pile_response(generate_pile(4, 5, seed=0), **kwargs)
