"""Tests of the solver vocabulary (isostat.elastic.solvers), the one elastic solve and its reproducibility."""

from __future__ import annotations

import numpy as np
import pytest

from isostat.elastic.system import FORWARD_ERROR_TOL, bond_force_changes, solve_elastic
from isostat.lattice.solve import lattice_response, perturbation_arrays
from isostat.lattice.stress import stress_response
from isostat import packing
from isostat._validate import UnsupportedValueError
import isostat.elastic as elastic_face
from isostat.elastic import solvers
from isostat.cli import susceptibility as cli_susceptibility
from isostat.lattice.observables import DistributionTask, SusceptibilityTask
from isostat.ensemble.engine import EnsembleOptions, run_ensemble
from isostat.elastic.framework import Framework
from isostat.lattice.exact import displacements
from isostat.elastic.linalg import compatibility_matrix, exact_rank
from isostat.lattice.network import generate_network
from isostat.lattice.observables import susceptibility_sample
from isostat.lattice.stress import elastic_response
from isostat.lattice.perturbation import default_perturbation

#: Two trusted solves agree to this (each within FORWARD_ERROR_TOL of the truth).
AGREE = 2 * FORWARD_ERROR_TOL


# ------------------------------------------------------------------ vocabulary and errors

def test_cli_spells_the_one_vocabulary():
    assert cli_susceptibility.SOLVERS == solvers.SOLVERS


@pytest.mark.parametrize("call", [
    lambda: solve_elastic(generate_network(4, 4, ov=0.5, seed=0).framework(), method="lu"),
    lambda: solve_elastic(generate_network(4, 4, ov=0.5, seed=0).framework(), backend="mumps"),
    lambda: lattice_response(generate_network(4, 4, seed=0), solver="lu"),
    lambda: susceptibility_sample(6, 6, solver="lu"),
    lambda: SusceptibilityTask(6, 6, solver="lu"),
    lambda: DistributionTask(6, 6, (2,), solver="lu"),
    lambda: displacements(generate_network(4, 4, seed=0), method="lu"),
    lambda: compatibility_matrix(generate_network(4, 4, seed=0).framework(), joints="some"),
    lambda: solvers.plan("lu", isostatic=True),
], ids=["solve_elastic", "backend", "lattice_response", "observables", "task", "dist_task",
        "displacements", "compatibility", "plan"])
def test_unsupported_values_raise_the_shared_error(call):
    with pytest.raises(UnsupportedValueError) as info:
        call()
    err = info.value
    assert isinstance(err, ValueError)
    assert err.value in str(err) and err.parameter in str(err)
    assert all(repr(a) in str(err) for a in err.allowed)


def test_the_shared_error_is_offered_by_the_elastic_face():
    assert elastic_face.UnsupportedValueError is UnsupportedValueError
    assert "UnsupportedValueError" in elastic_face.__all__
    assert "UnsupportedValueError" in dir(elastic_face)


def test_packing_susceptibility_unsupported_solver(request):
    p = packing.generate_packing(12, stiffness=1e5, seed=1)
    with pytest.raises(UnsupportedValueError, match="solver"):
        packing.packing_susceptibility(p, solver="lu")


def test_plan_is_the_one_decision():
    assert solvers.plan("auto", isostatic=True).engine == "exact"
    assert solvers.plan("auto", isostatic=False) == solvers.Plan("elastic", "auto")
    assert solvers.plan("rational", isostatic=True).engine == "rational"
    for m in ("direct", "pcg", "cg", "dense"):
        assert solvers.plan(m, isostatic=True) == solvers.Plan("elastic", m)
    for exact in ("exact", "rational"):
        with pytest.raises(ValueError, match="isostatic"):
            solvers.plan(exact, isostatic=False)


def test_rational_route_has_its_own_name():
    net = generate_network(6, 8, seed=3)
    r = lattice_response(net, solver="rational")
    e = lattice_response(net, solver="exact")
    assert r.method == "rational" and e.method == "exact"
    np.testing.assert_array_equal(r.dy, e.dy)           # dyadic rationals: float64 is exact
    np.testing.assert_array_equal(displacements(net, method="rational").dy, r.dy)
    with pytest.raises(UnsupportedValueError, match="method"):
        displacements(net, method="exact")             # the old spelling is gone
    with pytest.warns(DeprecationWarning, match="solver"):
        lattice_response(net, method="exact")


# ------------------------------------------------------------------ dense reference

@pytest.mark.parametrize("seed", range(3))
def test_every_lattice_entry_matches_the_dense_reference(seed):
    net = generate_network(10, 10, ov=0.15, seed=seed)
    ref = lattice_response(net, solver="dense")
    assert ref.method == "dense" and ref.trusted, ref.reason
    scale = np.abs(ref.dy).max()
    for solver in ("auto", "direct", "pcg"):    # (plain cg: test_elasticity's agreement test)
        r = lattice_response(net, solver=solver)
        assert r.trusted, (solver, r.reason)
        assert np.abs(r.dy - ref.dy).max() <= AGREE * scale, solver
    iso = generate_network(10, 10, seed=seed)
    ex = lattice_response(iso, solver="exact")
    dn = lattice_response(iso, solver="dense")
    assert dn.trusted and np.abs(dn.dy - ex.dy).max() <= AGREE * np.abs(ex.dy).max()


def test_stress_and_pantograph_entries_match_the_dense_reference():
    net = generate_network(8, 9, ov=0.3, seed=4)
    fw = net.framework()
    a = stress_response(fw, 5, method="dense")
    b = stress_response(fw, 5, method="direct")
    np.testing.assert_allclose(a.force_change, b.force_change, atol=AGREE)
    eps = np.zeros(fw.n_bonds)
    eps[5] = 1.0
    d = elastic_response(fw, eps)
    assert d.solution.method == "dense" and d.trusted
    np.testing.assert_allclose(d.force_change, a.force_change, atol=AGREE)


def test_ladder_matches_the_dense_reference():
    from isostat.lattice.ladder import ladder_framework

    diag = np.random.default_rng(3).random(40) < 0.3
    fw = ladder_framework(diag)
    eps = np.zeros(fw.n_bonds)
    eps[0] = 1.0
    a = solve_elastic(fw, rest_length_change=eps, method="dense")
    b = solve_elastic(fw, rest_length_change=eps, method="direct")
    assert a.trusted and b.trusted
    np.testing.assert_allclose(a.displacements, b.displacements, atol=AGREE)


def test_loads_and_zero_modes_dense_equals_direct():
    """External loads on a free body: the rigid motions are declared, projected, reported;
    the load must be self-balanced (a net force has no equilibrium and is flagged)."""
    rng = np.random.default_rng(8)
    pos = rng.uniform(0, 3, size=(8, 2))
    free = Framework(pos, np.array([(a, b) for a in range(8) for b in range(a + 1, 8)]))
    # equal and opposite forces along the line of joints 0 and 1: no net force or moment
    d = (pos[1] - pos[0]) / np.linalg.norm(pos[1] - pos[0])
    F = np.zeros((8, 2))
    F[0], F[1] = -d, d
    a = solve_elastic(free, loads=F, method="dense")
    b = solve_elastic(free, loads=F, method="direct")
    assert a.trusted and b.trusted, (a.reason, b.reason)
    assert a.zero_modes.shape[0] == 3 and b.backend in solvers.available_direct_backends()
    np.testing.assert_allclose(a.displacements, b.displacements, atol=AGREE)
    F[1] = 0.0                                                     # net force: no equilibrium
    c = solve_elastic(free, loads=F, method="direct")
    assert not c.trusted and "zero mode" in c.reason


def test_declared_zero_modes_must_be_zero_modes():
    fw = generate_network(5, 5, ov=0.5, seed=1).framework()
    z = np.zeros((fw.n_joints, 2))
    z[~fw.fixed, 1] = 1.0                     # vertical translation: resisted by the boundary
    with pytest.raises(ValueError, match="zero modes of K"):
        solve_elastic(fw, rest_length_change=np.ones(fw.n_bonds), zero_modes=z)


def test_dense_method_refuses_large_systems():
    fw = generate_network(60, 60, ov=0.1, seed=0).framework()
    with pytest.raises(ValueError, match="DENSE_MAX_DOF"):
        solve_elastic(fw, rest_length_change=np.ones(fw.n_bonds), method="dense")


def test_force_decomposition_and_self_stresses_against_the_references():
    p = packing.generate_packing(30, stiffness=3e2, seed=5)
    cf = packing.contact_framework(p)
    fw = cf.framework
    d = packing.force_decomposition(p, scales=[1.0])
    F = np.zeros((fw.n_joints, 2))
    F[: cf.n_grains, 1] = -p.weights[cf.grain]
    ref = solve_elastic(fw, loads=F, method="dense")
    assert ref.trusted and ref.zero_modes.shape[0] == 1
    fl = bond_force_changes(fw, ref.displacements)
    np.testing.assert_allclose(d.load_part, fl, atol=1e-8 * np.abs(fl).max())
    # self-stresses: floating-point rank, exact rank and the contact count agree
    assert packing.self_stress_count(cf) == fw.n_bonds - exact_rank(fw)
    assert packing.self_stress_count(cf) == packing.count_contacts(p).excess_contacts


def test_exact_rank_reference_of_the_elastic_problem():
    """solve_elastic solves only when K has no undeclared zero mode: its rank deficiency
    (by exact rank) is the number of declared zero modes."""
    p = packing.generate_packing(25, stiffness=1e6, seed=2)
    fw = packing.contact_framework(p).framework
    n_dof = 2 * int((~fw.fixed).sum())
    assert n_dof - exact_rank(fw) == 1
    s = packing.packing_susceptibility(p)
    assert s.trusted and s.residual <= 1e-10


def test_instability_active_set_goes_through_the_one_elastic_solve():
    import inspect

    from isostat.lattice import instability

    src = inspect.getsource(instability.elastic_rearrangement)
    assert "solve_elastic" in src and "splu" not in src
    er = instability.elastic_rearrangement(generate_network(8, 10, ov=0.2, seed=1), 1.0)
    assert er.trusted and er.converged


# ------------------------------------------------------------------ reproducibility

def _pcg_problem():
    net = generate_network(24, 24, ov=0.1, seed=3)
    ub, _ = perturbation_arrays(net, default_perturbation(24))
    return net.framework(), ub


@pytest.mark.parametrize("method", ["pcg", "cg"])
def test_iterative_solvers_are_bit_identical_run_to_run(method):
    fw, ub = _pcg_problem()
    a = solve_elastic(fw, boundary_displacement=ub, method=method)
    np.random.rand(17)                       # a different global RNG state must not matter
    b = solve_elastic(fw, boundary_displacement=ub, method=method)
    assert a.trusted and a.iterations == b.iterations
    assert np.array_equal(a.displacements, b.displacements)


def test_amg_setup_leaves_the_global_random_state_alone():
    fw, ub = _pcg_problem()
    np.random.seed(5)
    expect = np.random.rand(3)
    np.random.seed(5)
    solve_elastic(fw, boundary_displacement=ub, method="pcg")
    assert np.array_equal(np.random.rand(3), expect)


@pytest.mark.slow  # starts a process pool (~2 s)
def test_pcg_is_bit_identical_across_worker_counts():
    task = SusceptibilityTask(12, 12, ov=0.1, solver="pcg")
    one = run_ensemble(task, 4, seed=2, options=EnsembleOptions(executor="serial"))
    two = run_ensemble(task, 4, seed=2,
                       options=EnsembleOptions(executor="processes", workers=2, block_size=1))
    assert np.array_equal(one.data["log10_Dy"], two.data["log10_Dy"])
    assert np.array_equal(one.data["residual"], two.data["residual"])
