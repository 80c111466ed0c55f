"""The accurate lattice solve: exact stiffness, double-double refinement (issue 27).

Checked against three independent routes: the exact rational elastic solve (any O_v, small
systems), the exact bottom-up engine at O_v = 0 (where the plain float64 solve is already
wrong), and the float assembly of :mod:`isostat.elastic` (the same matrix, rescaled).
"""

import numpy as np
import pytest

from isostat.elastic.system import assemble, load_vector
from isostat.lattice.accurate import accurate_response, exact_residual, exact_stiffness
from isostat.lattice.exact import displacements
from isostat.lattice.geometry import SQRT3
from isostat.lattice.network import generate_network
from isostat.lattice.perturbation import BondStretch, default_perturbation
from isostat.lattice.rational import elastic_displacements_exact
from isostat.lattice.solve import lattice_response, perturbation_arrays
from tests.tolerances import EPS


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_exact_stiffness_is_the_float_stiffness_in_the_scaled_variables():
    net = generate_network(7, 9, ov=0.3, seed=4)
    ex = exact_stiffness(net)
    system = assemble(net.framework())
    S = np.tile([1 / SQRT3, 1.0], system.n_dof // 2)
    K = system.K.toarray()
    assert np.allclose(ex.K.toarray(), S[:, None] * K * S[None, :], rtol=0, atol=8 * EPS)
    # every entry a multiple of 1/4: stored exactly
    assert np.array_equal(ex.K.data * 4, np.round(ex.K.data * 4))
    ub, eps = perturbation_arrays(net, default_perturbation(7))
    b = load_vector(net.framework(), ub, eps, system=system)
    assert np.allclose(ex.b, S * b, rtol=0, atol=8 * EPS)


def test_the_exact_engine_field_has_an_exactly_zero_residual():
    # at O_v = 0 the bottom-up engine is exact (dyadic): it must solve K' u = b' exactly
    net = generate_network(40, 100, seed=1)
    field = displacements(net)
    ex = exact_stiffness(net)
    x = np.empty(ex.K.shape[0])
    x[0::2] = field.X[2:].ravel()
    x[1::2] = field.dy[2:].ravel()
    rh, rl = exact_residual(ex.K, ex.b, x)
    assert np.max(np.abs(field.dy)) > 10
    assert not np.any(rh) and not np.any(rl)


@pytest.mark.parametrize("ov, seed", [(0.2, 1), (0.5, 2), (0.0, 3)])
def test_accurate_equals_the_rational_elastic_solve_to_rounding(ov, seed):
    W, H = 4, 10
    net = generate_network(W, H, ov=ov, seed=seed)
    b = net.bond_arrays()
    X, Y = elastic_displacements_exact(W, H, zip(b.upper, b.lower, b.kind), apex_i=W // 2)
    Yf = np.array([[float(v) for v in row] for row in Y])
    Xf = np.array([[float(v) for v in row] for row in X])
    a = accurate_response(net)
    assert a.trusted
    if not np.any(Yf[2:]):
        assert not np.any(a.dy[2:])
        return
    assert _rel(a.dy, Yf) <= 2 * EPS
    assert np.max(np.abs(SQRT3 * a.dx - Xf)) <= 4 * EPS * np.max(np.abs(Yf))


def test_accurate_matches_the_exact_engine_where_plain_float64_is_wrong():
    net = generate_network(40, 200, seed=1)            # log10 D_y ~ 8.6
    exact = displacements(net)
    a = accurate_response(net)
    plain = lattice_response(net, solver="direct", check_exact=False)
    assert a.trusted and a.steps >= 2
    assert _rel(a.dy, exact.dy) <= 16 * EPS
    assert _rel(plain.dy, exact.dy) > 1e-6               # what the refinement repairs
    assert a.first_correction > 1e-8                     # ... and measures


def test_accurate_bond_stretch_matches_the_exact_engine():
    net = generate_network(10, 40, seed=5)
    i, r = 5, 20
    kind = int(np.flatnonzero(net.has_bond()[r, i])[0])
    pert = BondStretch(i, r, kind)
    a = accurate_response(net, pert)
    exact = displacements(net, pert)
    assert a.trusted and _rel(a.dy, exact.dy) <= 16 * EPS


@pytest.mark.slow
def test_accurate_says_untrusted_when_the_float64_factor_cannot_contract():
    # O_v = 0, H = 400: cond(K') far beyond 1/eps; the answer is wrong and must say so
    net = generate_network(100, 400, seed=1)
    a = accurate_response(net)
    exact = displacements(net)
    assert _rel(a.dy, exact.dy) > 1e-3
    assert not a.trusted and "did not converge" in a.reason


@pytest.mark.slow
def test_accurate_equals_the_rational_solve_on_a_tall_narrow_system():
    # (narrow systems grow little: plain float64 is still good to ~1e-12 here; the
    # ill-conditioned checks are against the exact engine at O_v = 0, above)
    W, H = 4, 120
    net = generate_network(W, H, ov=0.01, seed=7)
    b = net.bond_arrays()
    X, Y = elastic_displacements_exact(W, H, zip(b.upper, b.lower, b.kind), apex_i=W // 2)
    Yf = np.array([[float(v) for v in row] for row in Y])
    a = accurate_response(net)
    assert a.trusted and _rel(a.dy, Yf) <= 16 * EPS


def test_lattice_response_refine_is_the_accurate_route_and_checks_the_exact_engine():
    net = generate_network(40, 200, seed=1)
    r = lattice_response(net, solver="direct", refine=True)
    assert r.method.startswith("accurate:") and r.trusted and r.iterations >= 2
    assert r.exact_difference <= 16 * EPS
    with pytest.raises(ValueError, match="refine"):
        lattice_response(generate_network(6, 6, ov=0.3, seed=1), solver="cg", refine=True)


def test_susceptibility_task_refine_changes_only_the_route():
    from isostat.lattice.observables import SusceptibilityTask
    plain, refined = SusceptibilityTask(10, 12, ov=0.2), SusceptibilityTask(10, 12, ov=0.2,
                                                                           refine=True)
    assert "refine" not in plain.params() and refined.params()["refine"] is True
    a, b = plain.sample(4), refined.sample(4)
    assert b["solver"].startswith("accurate:") and b["trusted"]
    assert abs(a["log10_Dy"] - b["log10_Dy"]) <= 1e-9
