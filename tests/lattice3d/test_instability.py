"""The 3D critical overload against an independent route: the pile's equilibrium matrix
solved with NumPy (dense), and a brute-force minimum over its bonds."""

import math

import numpy as np
import pytest

from isostat.lattice3d import critical_overload, force_response, generate_pile
from isostat.lattice3d.geometry import N_BOUNDARY_LAYERS


def _equilibrium_response(pile, r0, i0, j0):
    """φ per bond from ``A φ = -load`` (A: force balance of every free site), dense solve."""
    b = pile.bonds()
    W, H = pile.width, pile.height
    nfix = N_BOUNDARY_LAYERS * W * W
    nfree = pile.lattice.n_sites - nfix
    A = np.zeros((3 * nfree, b.n_bonds))
    for m in range(b.n_bonds):
        u, lo, d = b.upper[m], b.lower[m], b.unit[m]
        A[3 * (u - nfix):3 * (u - nfix) + 3, m] -= d      # the support pushes its site up
        if lo >= nfix:
            A[3 * (lo - nfix):3 * (lo - nfix) + 3, m] += d  # and its lower site down
    rhs = np.zeros(3 * nfree)
    s = (r0 * W + j0) * W + i0
    rhs[3 * (s - nfix) + 2] = 1.0                          # minus the extra weight (0, 0, -1)
    assert np.linalg.matrix_rank(A) == b.n_bonds == 3 * nfree   # isostatic: square, full rank
    phi = np.linalg.solve(A, rhs)
    out = np.zeros((H, W, W, 5))
    out.reshape(-1, 5)[b.upper, b.kind] = phi
    # the same matrix carries the pile's own forces under the unit weights
    w = np.zeros(3 * nfree)
    w[2::3] = 1.0
    assert np.allclose(A @ b.force, w, atol=1e-9)
    return out


@pytest.mark.parametrize("W,H,seed", [(4, 6, 0), (5, 7, 3), (6, 8, 11), (4, 9, 5), (6, 10, 2)])
def test_response_and_minimum_match_equilibrium_solve(W, H, seed):
    pile = generate_pile(W, H, seed=seed)
    r0, i0, j0 = H - 1, W // 2, W // 2
    phi = force_response(pile)
    ref = _equilibrium_response(pile, r0, i0, j0)
    scale = np.abs(ref).max()
    assert np.abs(phi - ref).max() <= 1e-10 * scale
    # brute force over all bonds with f > 0 and φ < 0
    f = pile.forces
    driven = (ref < -1e-12 * scale)
    cand = driven & (f > 0)
    ratios = np.where(cand, f / np.where(cand, -ref, 1.0), np.inf)
    c = critical_overload(pile)
    want = ratios.min()
    assert math.isclose(c.value, want, rel_tol=1e-9)
    if want == math.inf:
        assert not c.found and c.depth == -1
    else:
        assert math.isclose(ratios[c.layer, c.j, c.i, c.kind], want, rel_tol=1e-9)
        assert c.depth == r0 - c.layer and c.depth >= 0
    assert c.n_marginal == int((driven & (f == 0)).sum())
    for layer in range(N_BOUNDARY_LAYERS, H):
        m = ratios[layer].min()
        assert (c.layer_log10[layer] == math.inf) if m == math.inf else \
            math.isclose(c.layer_log10[layer], math.log10(m), rel_tol=1e-9, abs_tol=1e-12)


def test_response_lives_in_downward_cone_and_is_exact_dyadic():
    pile = generate_pile(8, 12, seed=4)
    phi = force_response(pile)
    H, W = 12, 8
    for r in range(N_BOUNDARY_LAYERS, H):
        depth = H - 1 - r
        js, is_ = np.nonzero(np.abs(phi[r]).sum(axis=-1))
        for j, i in zip(js, is_):
            dx = ((2 * i + r % 2 - 2 * (W // 2) - (H - 1) % 2) % (2 * W))
            dx = dx - 2 * W if dx > W else dx
            assert abs(dx) <= depth
    # unit load: φ * 2**k is an integer for modest k (only halvings and sums)
    assert np.all(np.mod(phi * 2.0 ** 40, 1.0) == 0.0)


def test_inputs_refused():
    with pytest.raises(ValueError, match="isostatic"):
        critical_overload(generate_pile(4, 6, ov=0.5, seed=1))
    with pytest.raises(ValueError, match="load_layer"):
        critical_overload(4, 6, load_layer=1)
    with pytest.raises(ValueError, match="height"):
        critical_overload(4)
