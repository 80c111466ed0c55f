"""The fast path of isotropic packings (issue 24): the enthalpy Hessian of the Newton polish
against finite differences of the compiled forces, the polish against FIRE, the ladder."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from isostat.packing import _isotropic_kernels as kern
from isostat.packing.isotropic import generate_isotropic_packing, relax_isotropic

#: Central differences of the gradient with step 1e-7 (pair overlaps ≫ 1e-7 at p = 1e-2).
FD_RTOL = 1e-6


def _gradient(s, box, radii, alpha, p, pairs):
    """∂H/∂(x, L) from the force kernel, at real positions ``x = L s``."""
    F = np.empty_like(s)
    _, _, virial, _ = kern.box_forces(np.ascontiguousarray(s), box, radii, 1.0, alpha, *pairs, F)
    return np.concatenate([-F.ravel(), [(2.0 * p * box * box - virial) / box]])


@pytest.mark.parametrize("contact, alpha", [("harmonic", 2.0), ("hertz", 2.5)])
def test_enthalpy_hessian_equals_finite_differences_of_the_forces(contact, alpha):
    pk = generate_isotropic_packing(24, 1e-2, contact=contact, seed=3)
    n, L0, p = pk.n_grains, pk.box, 2e-2          # off balance: the box term matters
    s0 = np.ascontiguousarray(pk.positions / L0)
    radii = 0.5 * pk.diameters
    pairs = kern.build_pairs_box(s0, L0, radii, 0.3)
    rows, cols, vals, grad, _, ne = kern.enthalpy_system(s0, L0, radii, 1.0, alpha, p, *pairs)
    H = sp.csc_matrix((vals[:ne], (rows[:ne], cols[:ne])), shape=(2 * n + 1,) * 2).toarray()

    def g(q):   # gradient in the kernel's variables u = L0 s, λ = L / L0
        u, lam = q[:2 * n].reshape(n, 2), q[2 * n]
        gx = _gradient(u / L0, L0 * lam, radii, alpha, p, pairs)
        return np.concatenate([lam * gx[:2 * n], [L0 * gx[2 * n]]])

    q0 = np.concatenate([(s0 * L0).ravel(), [1.0]])
    assert np.allclose(g(q0), grad, rtol=0, atol=1e-12 * np.abs(grad).max())
    h = 1e-7
    fd = np.array([(g(q0 + h * e) - g(q0 - h * e)) / (2 * h) for e in np.eye(2 * n + 1)])
    assert np.abs(fd - H).max() <= FD_RTOL * np.abs(H).max()
    assert np.abs(H - H.T).max() <= 8 * np.finfo(float).eps * np.abs(H).max()


def test_newton_polish_converges_after_a_small_pressure_change():
    # the polish sits in the FIRE loop (with minimiser="lbfgs" it is reached only when FIRE
    # takes over), so both relaxations are FIRE's
    pk = generate_isotropic_packing(64, 1e-3, seed=1)
    polished = relax_isotropic(pk, 1.01e-3, polish=True, minimiser="fire")
    fire = relax_isotropic(pk, 1.01e-3, minimiser="fire")
    assert polished.converged and fire.converged
    assert polished.newton_iterations > 0 and polished.steps - pk.steps < fire.steps - pk.steps
    # the same minimum: the contact network does not change under a 1 % pressure step
    assert polished.box == pytest.approx(fire.box, rel=1e-6)
    assert np.abs(polished.positions - fire.positions).max() < 1e-4


def test_ladder_is_the_default_path_and_its_history_is_recorded():
    a = generate_isotropic_packing(32, 1e-4, seed=2)
    b = generate_isotropic_packing(32, 1e-4, seed=2, ladder=False)
    c = generate_isotropic_packing(32, 1e-4, seed=2, minimiser="fire")
    # the L-BFGS path takes the last decade in LADDER_FINAL_SUBSTAGES equal ratios; FIRE's
    # ladder is the decades alone
    third = 10.0 ** (1.0 / 3.0)
    assert a.pressures == pytest.approx((1e-2, 1e-3, 1e-4 * third**2, 1e-4 * third, 1e-4),
                                        rel=1e-12)
    assert b.pressures == (1e-4,) and c.pressures == (1e-2, 1e-3, 1e-4)
    assert a.converged and b.converged and c.converged
    for pk in (a, b, c):
        assert pk.pressure_residual <= pk.pressure_tol
        assert pk.max_force_residual <= pk.force_tol * pk.pressure
